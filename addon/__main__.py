import os
import sys

# numpy's BLAS threads (set before numpy loads it): on the recogniser's small matrices
# they spin against the pass's own threads and the recogniser's forked processes (a
# 1,000-object stride-64 run: 1.9 s with one, 2.2-2.5 s with two, on 2 cores).
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")
# And no huge pages for its arrays (memory.own_process; the workers it spawns inherit it).
os.environ.setdefault("NUMPY_MADVISE_HUGEPAGE", "0")

from .cli import main  # noqa: E402

sys.exit(main())
