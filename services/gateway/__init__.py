"""The HTTP gateway: REST under /v1 (avatars, photos, jobs, videos), health, metrics, docs and
the browser client. `create_app(settings)` builds it; `python -m services.gateway` serves it."""
