"""`python -m services.tracking`: one tracking instance on REDIS_URL until SIGTERM."""

from services.tracking.main import main

raise SystemExit(main())
