"""Suite-wide: one BLAS thread (windd's matrices are small; see windd/__init__)."""

from windd.cli import single_blas_thread

single_blas_thread()
