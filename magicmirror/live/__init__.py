"""One live session's processing, without Redis: webcam frame -> tracking -> translation -> result.

wire: parse/validate client messages, build server messages, vertex bytes (proto/ schema).
dropping: which frames to process (the newest) and how many were dropped.
steps: the per-frame named steps; pipeline: one session's processing loop and state.
The services side moves the bytes: services.platform.bus (Redis keys and streams),
services.platform.ownership (session leases), services.platform.runtime (a service instance),
services.gateway.bridge (a WebSocket to the bus). See docs/architecture-live.md.
"""
