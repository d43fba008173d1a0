# Avatars and job artifacts, shared by the gateway (reads) and the workers (write).
# ReadWriteMany needs a storage class that offers it (NFS, CephFS, EFS...); the S3 backend avoids it.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: magicmirror-data
  namespace: magicmirror
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 50Gi
