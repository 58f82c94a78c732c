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
