services:
  slopesteer:
    build:
      context: ..
      dockerfile: deploy/Dockerfile
    image: localhost/slopesteer:0.1.0
    ports:
      # Published on the host's loopback only; put TLS in front (or set SLOPESTEER_TLS_CERT and
      # SLOPESTEER_TLS_KEY to mounted PEM files) before publishing it wider.
      - "127.0.0.1:8080:8080"
    environment:
      SLOPESTEER_LISTEN: "0.0.0.0:8080"
      SLOPESTEER_OPS_LISTEN: "0.0.0.0:9090"
      SLOPESTEER_LOG_FORMAT: "json"
      SLOPESTEER_CACHE_MIB: "64"
      # Bound to all interfaces in the container: require API keys (./api-keys, one per line).
      SLOPESTEER_API_KEYS_FILE: "/run/secrets/slopesteer_api_keys"
      SLOPESTEER_CORS_ORIGINS: "http://localhost:8080"
      SLOPESTEER_DRAIN_GRACE_MS: "2000"
    secrets:
      - slopesteer_api_keys
    healthcheck:
      test: ["CMD", "curl", "-fsS", "http://127.0.0.1:9090/healthz"]
      interval: 10s
      timeout: 2s
      retries: 3
    read_only: true
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    tmpfs: ["/tmp:size=16m"]
    stop_grace_period: 25s
secrets:
  slopesteer_api_keys:
    file: ./api-keys
