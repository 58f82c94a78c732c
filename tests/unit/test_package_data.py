"""Files the package reads at run time live inside the installed package (``pip install .``
copies ``windd/`` only, not the repository's ``configs/``)."""

from pathlib import Path

import windd
from windd.commands import demo
from windd.sim.airframes import AIRFRAMES

PACKAGE = Path(windd.__file__).resolve().parent


def _inside_package(p: Path) -> bool:
    # not resolved: windd/data/vehicles is a symlink to configs/vehicles in the repository,
    # and a real directory in an installed wheel
    return Path(p).absolute().is_relative_to(PACKAGE)


def test_simulated_airframes_read_their_vehicle_file_from_the_package() -> None:
    for name, af in AIRFRAMES.items():
        assert _inside_package(af.vehicle_file), (name, af.vehicle_file)
        assert Path(af.vehicle_file).is_file(), af.vehicle_file


def test_the_demo_reads_its_vehicle_and_model_from_the_package() -> None:
    for p in (demo.VEHICLES / "sim-m300.yaml", demo.DATA / "sim-m300.npz"):
        assert _inside_package(p) and p.is_file(), p


def test_no_module_reaches_out_of_the_package_by_its_own_path() -> None:
    """``Path(__file__).parents[k]`` with k ≥ the module's depth in windd/ is the repository
    (or site-packages), not the package: nothing there is installed."""
    import re

    bad = []
    for py in PACKAGE.rglob("*.py"):
        depth = len(py.relative_to(PACKAGE).parts) - 1   # windd/x.py: 0, windd/sub/x.py: 1
        for k in re.findall(r"__file__\)\.resolve\(\)\.parents\[(\d+)\]", py.read_text("utf-8")):
            if int(k) > depth:
                bad.append(f"{py.relative_to(PACKAGE)}: parents[{k}]")
        if depth == 0 and re.search(r"__file__\)\.resolve\(\)\.parent\.parent", py.read_text(
                "utf-8")):
            bad.append(str(py.relative_to(PACKAGE)))
    assert not bad, bad
