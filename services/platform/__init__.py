"""The platform the services share: embedded Redis, connections with backoff, the job model and
queue (Redis Streams consumer group), artifact storage, avatar records, tenants and API keys, and
the live sessions' bus, leases and runtime.

No science here and no service settings: callers pass URLs, folders and limits explicitly.
services.common holds what each service process wires on top (settings, logging, the live
services' main loop).
"""
