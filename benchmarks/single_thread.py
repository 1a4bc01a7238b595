"""Imported first by every benchmark: one BLAS thread, as the ``micron-cov`` CLI runs.

The matrices are small (45 × 45); a multi-threaded BLAS only adds
synchronisation, and on a loaded 2-core machine it makes timings scatter by a
factor of ten. Set the variables yourself to measure with threads.
"""

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
