apiVersion: v1
kind: ConfigMap
metadata:
  name: magicmirror-config
  namespace: magicmirror
data:
  MM_ENV: production
  MM_DATA_DIR: /data
  MM_PORT: "8000"
  REDIS_URL: redis://redis:6379/0
  # Optional: a memory-only Redis for the live session streams (camera frames need no
  # persistence); unset, they share REDIS_URL.
  # LIVE_REDIS_URL: redis://redis-live:6379/0
  MM_HEARTBEAT_FILE: /tmp/magicmirror-heartbeat
---
apiVersion: v1
kind: Secret
metadata:
  name: magicmirror-api-keys
  namespace: magicmirror
type: Opaque
stringData:
  # "key:tenant" pairs, comma separated. Replace before deploying: production refuses the development key.
  MM_API_KEYS: "change-me-key:tenant-a"
