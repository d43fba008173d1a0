"""The services: gateway (HTTP/WebSocket), static-modeling worker, live tracking and translation,
and the launcher that starts them together. Each is a thin process wiring the library to Redis."""
