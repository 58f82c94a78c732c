"""windd's MAVLink dialect: ``ardupilotmega`` + ``ESC_STATUS`` (id 291) + MAV_CMD 43004.

pymavlink 2.4.50's bundled dialects lack PX4's ESC telemetry message ESC_STATUS and the
development command MAV_CMD_EXTERNAL_WIND_ESTIMATE. ``windd.xml`` (next to this file)
includes ``ardupilotmega.xml`` and adds both, copied from the upstream MAVLink specs.

How it is built — chosen for robustness over the last few kB saved: the XML is run
through pymavlink's own ``mavgen`` (Python 3, MAVLink 2). Every encoder, decoder,
CRC_EXTRA and length table then comes from mavparse exactly as for the bundled dialects;
nothing is patched by hand and nothing global in pymavlink's own dialect modules changes.

Where it comes from, in order (:func:`loaded_from` says which):

1. *shipped*: the wheel carries the module, generated at build time by ``setup.py``
   (:func:`build_shipped`) next to this file in ``generated/``, with the key it was built
   for (the XML, the pymavlink version and its ardupilotmega.xml). It is used when the key
   matches the installed pymavlink: nothing is generated on a vehicle, nothing written.
2. *cache*: otherwise (a source checkout, an editable install, pymavlink upgraded after
   installing windd) the module is generated once into a cache directory keyed the same
   way (plus the interpreter's bytecode tag) and loaded from there afterwards. Generation
   takes a few seconds on a slow computer; the daemon does it before it reports READY,
   never on its running event loop.

The module is registered as ``pymavlink.dialects.v20.windd`` (and the v10 name, since
mavutil picks the package from the MAVLINK20 environment variable) so
``mavutil.mavlink_connection(url, dialect="windd")`` works for sockets and .tlog files.

The dialect is MAVLink 2 only (ESC_STATUS's id does not fit MAVLink 1).
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.abc
import importlib.machinery
import importlib.util
import os
import py_compile
import sys
import tempfile
import threading
import time
from pathlib import Path
from types import ModuleType
from typing import Any

import pymavlink
from pymavlink import mavutil

DIALECT_NAME = "windd"
XML_PATH = Path(__file__).with_name("windd.xml")
SHIPPED_DIR = Path(__file__).with_name("generated")
"""The module generated at build time (``windd.py``) and its key (``KEY``), if shipped."""
MAV_CMD_EXTERNAL_WIND_ESTIMATE = 43004
ESC_STATUS_ID = 291
ESC_STATUS_CRC_EXTRA = 10
"""CRC_EXTRA of ESC_STATUS in the MAVLink C library (mavlink_msg_esc_status.h)."""

_lock = threading.Lock()
_module: ModuleType | None = None
_origin: tuple[str, str, float] = ("", "", 0.0)


def _ardupilotmega_xml() -> Path:
    return Path(pymavlink.__file__).parent / "dialects" / "v20" / "ardupilotmega.xml"


def cache_dir() -> Path:
    """Where generated dialect modules live: ``$WINDD_CACHE_DIR`` or the XDG cache."""
    env = os.environ.get("WINDD_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "windd"


def _source_xml() -> str:
    """Our XML with the include pointing at the installed pymavlink's ardupilotmega.xml."""
    text = XML_PATH.read_text(encoding="utf-8")
    return text.replace(
        "<include>ardupilotmega.xml</include>", f"<include>{_ardupilotmega_xml()}</include>"
    )


def _pymavlink_version() -> str:
    try:
        from importlib.metadata import version

        return version("pymavlink")
    except Exception:  # not installed as a distribution (a source tree on sys.path)
        return getattr(pymavlink, "__version__", "")


def source_key() -> str:
    """What a generated module depends on: windd.xml, pymavlink's version and its
    ardupilotmega.xml, wherever they are installed (16 hex digits)."""
    h = hashlib.sha256()
    h.update(XML_PATH.read_bytes())
    h.update(_pymavlink_version().encode())
    h.update(_ardupilotmega_xml().read_bytes())
    return h.hexdigest()[:16]


def _cache_key() -> str:
    h = hashlib.sha256()
    h.update(source_key().encode())
    h.update(sys.implementation.cache_tag.encode())  # the cached .pyc is version-bound
    return h.hexdigest()[:16]


def build_shipped(dest: Path) -> Path:
    """Generate the module into ``dest`` (``windd.py`` and ``KEY``) for a wheel; returns
    ``dest``. Called by ``setup.py`` at build time."""
    import shutil

    xml_text = _source_xml()
    shutil.rmtree(dest, ignore_errors=True)
    _generate(dest, xml_text)
    (dest / "KEY").write_text(source_key() + "\n", encoding="utf-8")
    return dest


def _generate(target: Path, xml_text: str) -> None:
    """Run mavgen into a temporary directory, then move it into place atomically."""
    from pymavlink.generator import mavgen, mavparse

    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".gen-", dir=target.parent))
    xml_file = tmp / f"{DIALECT_NAME}.xml"
    xml_file.write_text(xml_text, encoding="utf-8")
    opts = mavgen.Opts(
        str(tmp / f"{DIALECT_NAME}.py"),
        wire_protocol=mavparse.PROTOCOL_2_0,
        language="Python3",
        validate=False,
    )
    # mavgen prints progress to stdout; keep the caller's output clean.
    with open(os.devnull, "w") as sink, contextlib.redirect_stdout(sink):
        ok = mavgen.mavgen(opts, [str(xml_file)])
    if not ok:
        raise RuntimeError(f"mavgen failed for {XML_PATH}")
    xml_file.unlink()
    try:
        os.replace(tmp, target)
    except OSError:  # another process won the race (or it exists): its copy is identical
        if not (target / f"{DIALECT_NAME}.py").exists():
            raise
        import shutil

        shutil.rmtree(tmp, ignore_errors=True)


def _load(path: Path, compiled: bool = True) -> ModuleType:
    """Load the module at ``path``: from a .pyc compiled next to it (the cache), or
    (``compiled=False``, the shipped module in a read-only install) through Python's own
    source loader and its __pycache__ (pip byte-compiles it at install)."""
    name = f"pymavlink.dialects.v20.{DIALECT_NAME}"
    loader: importlib.abc.Loader
    if compiled:
        # Byte-compile next to the source ourselves: environments with
        # PYTHONDONTWRITEBYTECODE would otherwise recompile the 2 MB module in every
        # process (~0.5 s).
        pyc = path.with_suffix(".pyc")
        if not pyc.exists():
            tmp = pyc.with_name(f".{os.getpid()}.pyc")
            py_compile.compile(str(path), cfile=str(tmp), doraise=True)
            os.replace(tmp, pyc)
        loader = importlib.machinery.SourcelessFileLoader(name, str(pyc))
    else:
        loader = importlib.machinery.SourceFileLoader(name, str(path))
    spec = importlib.util.spec_from_loader(name, loader, origin=str(path))
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot load generated dialect {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def _shipped() -> Path | None:
    """The shipped module's path when its key matches what is installed, else None."""
    py, key = SHIPPED_DIR / f"{DIALECT_NAME}.py", SHIPPED_DIR / "KEY"
    try:
        ok = key.read_text(encoding="utf-8").strip() == source_key()
    except OSError:
        return None
    return py if ok and py.exists() else None


def loaded_from() -> tuple[str, str, float]:
    """(``"shipped"`` | ``"cache"`` | ``"generated"``, the module's path, seconds it took)
    of the loaded dialect; ``("", "", 0.0)`` before :func:`dialect` was first called."""
    return _origin


def dialect() -> ModuleType:
    """The windd dialect module (shipped, cached, or generated now), registered with
    pymavlink."""
    global _module, _origin
    if _module is not None:  # the hot path (every message encoded): no lock
        return _module
    with _lock:
        if _module is not None:
            return _module
        t0 = time.perf_counter()
        py = _shipped()
        how = "shipped"
        if py is None:
            target = cache_dir() / f"dialect-{_cache_key()}"
            py = target / f"{DIALECT_NAME}.py"
            how = "cache"
            if not py.exists():
                _generate(target, _source_xml())
                how = "generated"
        module = _load(py, compiled=how != "shipped")
        from pymavlink.dialects import v10, v20

        for pkg in (v20, v10):
            setattr(pkg, DIALECT_NAME, module)
            sys.modules[f"{pkg.__name__}.{DIALECT_NAME}"] = module
        _module = module
        _origin = (how, str(py), time.perf_counter() - t0)
        return module


def connect(url: str, **kwargs: Any) -> mavutil.mavfile:
    """``mavutil.mavlink_connection(url, dialect="windd", ...)`` speaking MAVLink 2.

    ``url`` is any pymavlink connection string (``tcpin:127.0.0.1:5760``,
    ``udpout:127.0.0.1:14550``, a .tlog path, ...). Sets ``MAVLINK20=1`` in the
    environment, as MAVProxy does, because mavutil reads it to choose the protocol.
    """
    os.environ["MAVLINK20"] = "1"
    dialect()
    return mavutil.mavlink_connection(url, dialect=DIALECT_NAME, **kwargs)


def encoder(system_id: int, component_id: int) -> Any:
    """A ``MAVLink`` packer (no file) for building MAVLink 2 frames with ``msg.pack``."""
    mod = dialect()
    return mod.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
