"""Suite-wide: one BLAS thread (windd's matrices are small; see windd/__init__), and tools/ on
sys.path once, so tests import the benchmark tools by their module names (``import
bench_accuracy``) without path edits of their own."""

import sys
from pathlib import Path

from windd.cli import single_blas_thread

TOOLS = str(Path(__file__).resolve().parents[1] / "tools")
if TOOLS not in sys.path:
    sys.path.insert(0, TOOLS)

single_blas_thread()
