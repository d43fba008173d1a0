"""The static-modeling worker: claims jobs from the Redis Streams queue and runs their handlers
(avatar builds, offline video translation, the canary job), acking only when complete."""
