"""`python -m services.translation`: one translation instance on REDIS_URL until SIGTERM."""

import os

# Before numpy loads: single-threaded BLAS per frame (see services/tracking/__main__.py).
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from services.translation.main import main  # noqa: E402

raise SystemExit(main())
