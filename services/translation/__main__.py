"""`python -m services.translation`: one translation instance on REDIS_URL until SIGTERM."""

from services.translation.main import main

raise SystemExit(main())
