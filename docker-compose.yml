# The same processes `make run` starts (services/launcher.py), one container each, plus Redis:
# a persistent one for jobs and avatars, a memory-only one for the live session streams.
# `docker compose up --scale worker=3 --scale tracking=2` scales the workers on the shared queue.
x-service: &service
  image: magicmirror:latest
  build: .
  restart: unless-stopped
  environment: &env
    MM_ENV: development
    MM_DATA_DIR: /data
    MM_CACHE_DIR: /cache
    REDIS_URL: redis://redis:6379/0
    LIVE_REDIS_URL: redis://redis-live:6379/0
    MM_API_KEYS: ${MM_API_KEYS:-dev-key:dev}
  volumes:
    - data:/data
  depends_on:
    - redis
    - redis-live

services:
  redis:
    image: redis:7.2
    command: ["redis-server", "--appendonly", "yes", "--dir", "/data"]
    volumes:
      - redis:/data

  redis-live:
    image: redis:7.2
    command: ["redis-server", "--appendonly", "no", "--save", ""]

  gateway:
    <<: *service
    command: ["python", "-m", "services.gateway"]
    environment:
      <<: *env
      MM_HOST: 0.0.0.0
      MM_PORT: "8000"
    ports:
      - "8000:8000"

  worker:
    <<: *service
    command: ["python", "-m", "services.worker"]

  tracking:
    <<: *service
    command: ["python", "-m", "services.tracking"]

  translation:
    <<: *service
    command: ["python", "-m", "services.translation"]

volumes:
  data:
  redis:
