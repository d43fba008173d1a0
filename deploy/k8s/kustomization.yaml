apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - namespace.yaml
  - config.yaml
  - redis.yaml
  - storage.yaml
  - gateway.yaml
  - worker.yaml
  - tracking.yaml
  - translation.yaml
