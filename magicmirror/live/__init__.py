"""The live path: webcam frames -> tracking -> translation -> results, over Redis.

wire: parse/validate client messages, build server messages, vertex bytes (proto/ schema).
dropping: which frames to process (the newest) and how many were dropped.
steps: the per-frame named steps; pipeline: one session's processing loop and state.
bus: Redis keys and streams; ownership: session leases; runtime: a service instance.
See docs/architecture-live.md.
"""
