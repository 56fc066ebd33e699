# Multi-stage build: Rust builder, then a small non-root runtime.
# Build from the repository root:  docker build -f deploy/Dockerfile -t slopesteer .
FROM docker.io/library/rust:1.95-slim-bookworm AS builder
WORKDIR /src
# Dependencies first, for layer caching.
COPY Cargo.toml Cargo.lock build.rs ./
COPY proto ./proto
COPY src ./src
# The workspace's other member (the load-test suite): cargo reads its manifest, the image
# does not build it.
COPY loadtest ./loadtest
COPY benches ./benches
COPY examples ./examples
# The web page's files, embedded in the binary.
COPY web ./web
# The service only (the load-test suite is a development tool), without debug info, symbols stripped (the repository's release profile keeps line tables
# for profiling; the image needs none).
ENV CARGO_PROFILE_RELEASE_DEBUG=0 CARGO_PROFILE_RELEASE_STRIP=symbols
RUN cargo build --release --locked -p slopesteer --bin slopesteer

FROM docker.io/library/debian:bookworm-slim AS runtime
RUN apt-get update && apt-get install -y --no-install-recommends curl ca-certificates \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --system --uid 10001 --no-create-home slopesteer
COPY --from=builder /src/target/release/slopesteer /usr/local/bin/slopesteer
USER 10001
# 8080: the API (HTTP/JSON + gRPC; TLS when SLOPESTEER_TLS_CERT/KEY are set). 9090: plain
# health and metrics only, so the health check works whether or not the API port has TLS.
ENV SLOPESTEER_LISTEN=0.0.0.0:8080 \
    SLOPESTEER_OPS_LISTEN=0.0.0.0:9090 \
    SLOPESTEER_LOG_FORMAT=json
EXPOSE 8080 9090
HEALTHCHECK --interval=10s --timeout=2s --retries=3 CMD curl -fsS http://127.0.0.1:9090/healthz || exit 1
ENTRYPOINT ["/usr/local/bin/slopesteer"]
CMD ["serve"]
