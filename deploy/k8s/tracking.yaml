apiVersion: apps/v1
kind: Deployment
metadata:
  name: tracking
  namespace: magicmirror
  labels: {app: tracking}
spec:
  replicas: 2
  selector:
    matchLabels: {app: tracking}
  template:
    metadata:
      labels: {app: tracking}
    spec:
      terminationGracePeriodSeconds: 30
      containers:
        - name: tracking
          image: magicmirror:latest
          command: ['python', '-m', 'services.tracking']
          envFrom:
            - configMapRef: {name: magicmirror-config}
            - secretRef: {name: magicmirror-api-keys}
          # The service touches its heartbeat file every loop; stale for 30 s means stuck.
          livenessProbe:
            exec:
              command: ["sh", "-c", "test $(( $(date +%s) - $(stat -c %Y $MM_HEARTBEAT_FILE) )) -lt 30"]
            initialDelaySeconds: 20
            periodSeconds: 10
          readinessProbe:
            exec:
              command: ["sh", "-c", "test -f $MM_HEARTBEAT_FILE"]
            periodSeconds: 5
          resources:
            requests: {cpu: "1", memory: 1Gi}
            limits: {memory: 1Gi}
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: magicmirror-data}
---
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: tracking
  namespace: magicmirror
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: tracking
  minReplicas: 2
  maxReplicas: 20
  metrics:
    - type: Resource
      resource:
        name: cpu
        target: {type: Utilization, averageUtilization: 70}
