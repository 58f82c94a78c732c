"""windd: a MAVLink companion-computer daemon that turns a multirotor into a flying anemometer."""

import os as _os

# windd's linear algebra is small (TPS systems of ≤ 600 centres, 3 × 3 rotations): one BLAS
# thread is fastest, and a companion computer or a loaded machine makes OpenBLAS's spinning
# worker threads 30× slower than one thread (measured: a 600-centre solve 0.24 s against
# 0.008 s with another process on the second core). Only where the user has not chosen.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_var, "1")

__version__ = "0.1.0"
