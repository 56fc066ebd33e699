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
      # Shutdown: preStop sleeps 2 s (endpoint removal reaches every kube-proxy), SIGTERM starts
      # the grace period (SLOPESTEER_DRAIN_GRACE_MS, 5 s: /readyz 503, still serving), then the
      # listener closes and in-flight work has SLOPESTEER_DRAIN_TIMEOUT_MS (20 s). 2 + 5 + 20 s
      # plus a margin: 35 s.
      terminationGracePeriodSeconds: 35
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile: { type: RuntimeDefault }
      # Spread the replicas over nodes and zones so that one node or zone going down leaves
      # capacity.
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector: { matchLabels: { app: slopesteer } }
        - maxSkew: 1
          topologyKey: topology.kubernetes.io/zone
          whenUnsatisfiable: ScheduleAnyway
          labelSelector: { matchLabels: { app: slopesteer } }
      containers:
        - name: slopesteer
          # Fully qualified and pinned: push the image built by deploy/Dockerfile to your
          # registry under this name (or change it to yours).
          image: registry.example.org/slopesteer/slopesteer:0.1.0
          imagePullPolicy: IfNotPresent
          args: ["serve"]
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities: { drop: ["ALL"] }
          lifecycle:
            preStop:
              sleep: { seconds: 2 }
          env:
            - { name: SLOPESTEER_LISTEN, value: "0.0.0.0:8080" }
            - { name: SLOPESTEER_LOG_FORMAT, value: "json" }
            - { name: SLOPESTEER_WORKERS, value: "2" }
            - { name: SLOPESTEER_DRAIN_GRACE_MS, value: "5000" }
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
            # Limits sized for the 512 MiB limit (README "Configuration").
            - { name: SLOPESTEER_MAX_INFLIGHT_CELLS, value: "100000" }
            - { name: SLOPESTEER_MAX_CONCURRENT_BATCHES, value: "4" }
            - { name: SLOPESTEER_MAX_CONNECTIONS, value: "1024" }
          volumeMounts:
            - { name: api-keys, mountPath: /etc/slopesteer/keys, readOnly: true }
            - { name: tls, mountPath: /etc/slopesteer/tls, readOnly: true }
            # The root file system is read-only; the service writes nothing, /tmp is for
            # whatever a library may want.
            - { name: tmp, mountPath: /tmp }
          ports:
            - { name: https, containerPort: 8080, protocol: TCP }
            - { name: ops, containerPort: 9090, protocol: TCP }
          # Sized from `slopesteer-loadtest` (docs/performance.md): RSS ~225 MB with the default
          # caches full after a minute of mixed and uncached load, flat under 3x overload.
          resources:
            requests: { cpu: "1", memory: "256Mi" }
            limits: { cpu: "2", memory: "512Mi" }
          # Fails within 2 × 2 s of SIGTERM: inside the 5 s grace period, while still serving.
          readinessProbe:
            httpGet: { path: /readyz, port: 9090 }
            periodSeconds: 2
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
        - name: tmp
          emptyDir: { medium: Memory, sizeLimit: 16Mi }
        - name: api-keys
          secret: { secretName: slopesteer-api-keys }
        - name: tls
          secret: { secretName: slopesteer-tls }
