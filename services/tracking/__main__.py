"""`python -m services.tracking`: one tracking instance on REDIS_URL until SIGTERM."""

import os

# Before numpy loads: a multi-threaded BLAS turns the tracker's small products into thread
# hand-offs; on a busy 2-core machine that measured 124 ms a frame against 6 ms single-threaded.
# Parallelism comes from sessions (threads) and instances (processes), never inside one frame.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from services.tracking.main import main  # noqa: E402

raise SystemExit(main())
