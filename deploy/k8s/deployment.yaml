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
            # Open by default only on loopback: here every request needs an API key from the
            # Secret below (secret.example.yaml), except health; Prometheus scrapes /metrics
            # without one inside the cluster. Browsers may call only from the planner's origin.
            - { name: SLOPESTEER_API_KEYS_FILE, value: "/etc/slopesteer/keys/api-keys" }
            - { name: SLOPESTEER_PUBLIC_METRICS, value: "true" }
            - { name: SLOPESTEER_CORS_ORIGINS, value: "https://planner.example.org" }
            # Limits sized for the 512 MiB limit (README "Limits").
            - { name: SLOPESTEER_MAX_INFLIGHT_CELLS, value: "100000" }
            - { name: SLOPESTEER_MAX_CONCURRENT_BATCHES, value: "4" }
            - { name: SLOPESTEER_MAX_CONNECTIONS, value: "1024" }
          volumeMounts:
            - { name: api-keys, mountPath: /etc/slopesteer/keys, readOnly: true }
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
      volumes:
        - name: api-keys
          secret: { secretName: slopesteer-api-keys }
# TLS: the service speaks plain HTTP/h2c; terminate TLS at the ingress (for example with a
# cert-manager Certificate on the Ingress host) until the server's own TLS (issue 10) lands.
