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
      annotations:
        # Prometheus scrapes the plain operations port (no key, no TLS).
        prometheus.io/scrape: "true"
        prometheus.io/port: "9090"
        prometheus.io/path: /metrics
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
            # Secret below (secret.example.yaml), except health. Browsers may call only from the
            # planner's origin.
            - { name: SLOPESTEER_API_KEYS_FILE, value: "/etc/slopesteer/keys/api-keys" }
            - { name: SLOPESTEER_CORS_ORIGINS, value: "https://planner.example.org" }
            # TLS on the API port from the cert-manager Certificate (certificate.yaml); the files
            # are re-read within 30 s of a renewal. For mutual TLS add
            #   { name: SLOPESTEER_TLS_CLIENT_CA, value: "/etc/slopesteer/tls/ca.crt" }
            # (and SLOPESTEER_TLS_CLIENT_OPTIONAL=true to let key-only clients in as well).
            - { name: SLOPESTEER_TLS_CERT, value: "/etc/slopesteer/tls/tls.crt" }
            - { name: SLOPESTEER_TLS_KEY, value: "/etc/slopesteer/tls/tls.key" }
            # Probes and Prometheus on their own plain port (kubelet gRPC probes speak no TLS);
            # keep it unexposed by the Service.
            - { name: SLOPESTEER_OPS_LISTEN, value: "0.0.0.0:9090" }
            # Limits sized for the 512 MiB limit (README "Limits").
            - { name: SLOPESTEER_MAX_INFLIGHT_CELLS, value: "100000" }
            - { name: SLOPESTEER_MAX_CONCURRENT_BATCHES, value: "4" }
            - { name: SLOPESTEER_MAX_CONNECTIONS, value: "1024" }
          volumeMounts:
            - { name: api-keys, mountPath: /etc/slopesteer/keys, readOnly: true }
            - { name: tls, mountPath: /etc/slopesteer/tls, readOnly: true }
          ports:
            - { name: https, containerPort: 8080, protocol: TCP }
            - { name: ops, containerPort: 9090, protocol: TCP }
          # Sized from `slopesteer loadtest` (README "Load tests"): RSS ~225 MB with the default
          # caches full after a minute of mixed and uncached load, flat under 3x overload.
          resources:
            requests: { cpu: "1", memory: "256Mi" }
            limits: { cpu: "2", memory: "512Mi" }
          readinessProbe:
            httpGet: { path: /readyz, port: 9090 }
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            httpGet: { path: /healthz, port: 9090 }
            periodSeconds: 10
            failureThreshold: 3
          startupProbe:
            grpc: { port: 9090 }
            periodSeconds: 2
            failureThreshold: 15
      volumes:
        - name: api-keys
          secret: { secretName: slopesteer-api-keys }
        - name: tls
          secret: { secretName: slopesteer-tls }
