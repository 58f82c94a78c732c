"""Build hook: the wheel ships windd's generated MAVLink dialect (windd/mavlink/generated/),
so an installed windd never generates it at run time (windd/mavlink/dialect.py). Everything
else about the package is in pyproject.toml."""

from __future__ import annotations

import importlib.util
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent


class BuildWithDialect(build_py):
    """build_py, then mavgen into the build's windd/mavlink/generated/."""

    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return  # an editable install generates it into the cache on first use
        spec = importlib.util.spec_from_file_location(
            "_windd_dialect_build", HERE / "windd" / "mavlink" / "dialect.py")
        assert spec is not None and spec.loader is not None
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)  # stdlib and pymavlink only: no windd import
        out = mod.build_shipped(Path(self.build_lib) / "windd" / "mavlink" / "generated")
        self.announce(f"generated the MAVLink dialect into {out}", level=2)


setup(cmdclass={"build_py": BuildWithDialect})
