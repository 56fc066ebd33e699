apiVersion: apps/v1
kind: Deployment
metadata:
  name: slopesteer
  labels: { app: slopesteer }
spec:
  replicas: 2
  selector:
    matchLabels: { app: slopesteer }
  template:
    metadata:
      labels: { app: slopesteer }
    spec:
      terminationGracePeriodSeconds: 30   # > SLOPESTEER_DRAIN_TIMEOUT_MS (20 s)
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
      containers:
        - name: slopesteer
          image: slopesteer:latest
          args: ["serve"]
          env:
            - { name: SLOPESTEER_LISTEN, value: "0.0.0.0:8080" }
            - { name: SLOPESTEER_LOG_FORMAT, value: "json" }
            - { name: SLOPESTEER_WORKERS, value: "2" }
            - { name: SLOPESTEER_DRAIN_TIMEOUT_MS, value: "20000" }
          ports:
            - { name: http, containerPort: 8080, protocol: TCP }
          # Sized from `slopesteer loadtest` (README "Load tests"): RSS ~225 MB with the default
          # caches full after a minute of mixed and uncached load, flat under 3x overload.
          resources:
            requests: { cpu: "1", memory: "256Mi" }
            limits: { cpu: "2", memory: "512Mi" }
          readinessProbe:
            httpGet: { path: /readyz, port: 8080 }
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            httpGet: { path: /healthz, port: 8080 }
            periodSeconds: 10
            failureThreshold: 3
          startupProbe:
            grpc: { port: 8080 }
            periodSeconds: 2
            failureThreshold: 15
