"""The package's one-way layers hold: the import-linter contracts in pyproject.toml
([tool.importlinter]), what importing the daemon loads, and tools/ using windd's public API."""

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_import_contracts_are_kept() -> None:
    lint = shutil.which("lint-imports") or str(Path(sys.executable).parent / "lint-imports")
    if not Path(lint).exists():
        pytest.skip("import-linter is not installed (it is part of the test extra)")
    res = subprocess.run([lint, "--no-cache"], cwd=ROOT, capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr


def test_daemon_imports_no_offline_tooling() -> None:
    """Importing the daemon loads nothing of calibration, evaluation, the simulator or the
    overlay (checked in a fresh interpreter: sys.modules after the import)."""
    code = ("import sys; import windd.service.daemon; "
            "print('\\n'.join(sorted(m for m in sys.modules if m.startswith('windd.'))))")
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr
    loaded = res.stdout.split()
    banned = ("windd.calib", "windd.evaluation", "windd.sim", "windd.overlay")
    bad = [m for m in loaded if m.startswith(tuple(b + "." for b in banned)) or m in banned]
    assert not bad, bad


def _private_imports(path: Path, tools: set[str]) -> list[str]:
    """Imports in ``path`` that reach past a public API: ``from windd... import _name`` or
    ``from <another tool> import _name``, and any module path with a ``_part``."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom) and node.module and not node.level:
            parts = node.module.split(".")
            if parts[0] != "windd" and parts[0] not in tools:
                continue
            names = [a.name for a in node.names]
            if any(p.startswith("_") for p in parts[1:] + names):
                out.append(f"{path.name}:{node.lineno}: from {node.module} import {names}")
        elif isinstance(node, ast.Import):
            for a in node.names:
                parts = a.name.split(".")
                if parts[0] == "windd" and any(p.startswith("_") for p in parts[1:]):
                    out.append(f"{path.name}:{node.lineno}: import {a.name}")
    return out


def test_tools_use_public_names_only() -> None:
    files = sorted((ROOT / "tools").glob("*.py"))
    tools = {f.stem for f in files}
    bad = [x for f in files for x in _private_imports(f, tools)]
    assert not bad, bad


def test_tools_do_not_import_the_tests() -> None:
    """tools/ sit on windd's public API; tests may use tools, never the other way round."""
    bad = []
    for f in sorted((ROOT / "tools").glob("*.py")):
        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            bad += [f"{f.name}: {n}" for n in names if n == "tests" or n.startswith("tests.")]
    assert not bad, bad
