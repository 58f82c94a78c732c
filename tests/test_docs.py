"""The manual builds and the front page stays a front page.

``mkdocs build --strict`` (mkdocs.yml at the root, pages in docs/) turns every warning into
a failure: a link to a missing page or anchor, a page left out of the navigation. README.md
is the repository's front page: at most 8 KB, and every link from it into docs/ points at a
page (and heading) that exists."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.subproc import kill_group

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
BUILD_TIMEOUT_S = 300
README_MAX_BYTES = 8192

_LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
_HEADING = re.compile(r"^#{1,6}\s+(.*?)\s*#*\s*$")


def test_mkdocs_build_strict(tmp_path: Path) -> None:
    pytest.importorskip("mkdocs", reason="mkdocs is part of the test extra")
    pytest.importorskip("material", reason="mkdocs-material is part of the test extra")
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    cmd = [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path)]
    p = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        out, _ = p.communicate(timeout=BUILD_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        kill_group(p)
        out, _ = p.communicate()
        pytest.fail(f"mkdocs build took over {BUILD_TIMEOUT_S} s:\n{out}")
    finally:
        if p.poll() is None:
            kill_group(p)
    warnings = [ln for ln in out.splitlines() if ln.startswith(("WARNING", "ERROR"))]
    assert p.returncode == 0 and not warnings, out
    assert (tmp_path / "index.html").is_file(), out


def test_readme_is_short() -> None:
    size = README.stat().st_size
    assert size <= README_MAX_BYTES, (
        f"README.md is {size} bytes (at most {README_MAX_BYTES}): move the detail into docs/")


def _anchors(page: Path) -> set[str]:
    """The heading ids MkDocs gives ``page`` (Python-Markdown's toc slugify)."""
    from markdown.extensions.toc import slugify

    ids: set[str] = set()
    fence = False
    for line in page.read_text(encoding="utf-8").splitlines():
        if line.lstrip().startswith(("```", "~~~")):
            fence = not fence
            continue
        m = None if fence else _HEADING.match(line)
        if m:
            text = re.sub(r"[`*_]", "", m.group(1))
            ids.add(slugify(text, "-"))
    return ids


def test_readme_links_into_docs_resolve() -> None:
    pytest.importorskip("markdown", reason="Markdown comes with mkdocs (the test extra)")
    links = [t for t in _LINK.findall(README.read_text(encoding="utf-8"))
             if t.startswith("docs/")]
    assert links, "README.md links into docs/ nowhere"
    broken = []
    for target in links:
        path, _, anchor = target.partition("#")
        page = ROOT / path
        if not page.is_file():
            broken.append(f"{target}: no such file")
        elif anchor and anchor not in _anchors(page):
            broken.append(f"{target}: no heading with id {anchor!r}")
    assert not broken, "README.md: broken links into docs/:\n" + "\n".join(broken)


def test_every_page_is_linked_from_readme() -> None:
    """The front page's table reaches every page of the manual."""
    linked = {Path(t.partition("#")[0]).name
              for t in _LINK.findall(README.read_text(encoding="utf-8"))
              if t.startswith("docs/")}
    pages = {p.name for p in DOCS.glob("*.md")} - {"index.md"}
    assert pages <= linked, f"pages not linked from README.md: {sorted(pages - linked)}"
