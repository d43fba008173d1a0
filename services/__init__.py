"""The services: gateway (HTTP/WebSocket), static-modeling worker, live tracking and translation,
and the launcher that starts them together (`python -m services.launcher`, what `make run` runs).
Each is a thin process wiring the library (magicmirror/) to the platform (services/platform/:
Redis, jobs, storage, live bus and runtime); services/common/ holds settings and logging."""
