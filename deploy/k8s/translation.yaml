apiVersion: apps/v1
kind: Deployment
metadata:
  name: translation
  namespace: magicmirror
  labels: {app: translation}
spec:
  replicas: 2
  selector:
    matchLabels: {app: translation}
  template:
    metadata:
      labels: {app: translation}
    spec:
      terminationGracePeriodSeconds: 30
      containers:
        - name: translation
          image: magicmirror:latest
          command: ['python', '-m', 'services.translation']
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
            requests: {cpu: "500m", memory: 512Mi}
            limits: {memory: 512Mi}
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
  name: translation
  namespace: magicmirror
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: translation
  minReplicas: 2
  maxReplicas: 20
  metrics:
    - type: Resource
      resource:
        name: cpu
        target: {type: Utilization, averageUtilization: 70}
