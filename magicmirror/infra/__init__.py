"""Infrastructure for the services: embedded Redis, connections with backoff, the job model and
queue (Redis Streams consumer group), artifact storage, avatar records, tenants and API keys.

No science here and no service settings: callers pass URLs, folders and limits explicitly.
"""
