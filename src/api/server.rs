//! Assembles both transports on one port (HTTP/1.1 JSON and h2c gRPC, optional separate gRPC
//! port), health, reflection, grpc-web with CORS, OpenAPI + Swagger UI, and graceful shutdown.

use crate::wire::ServiceError;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use axum::extract::DefaultBodyLimit;
use axum::http::{HeaderName, Request, header};
use axum::response::{IntoResponse, Response};
use axum::{Router, middleware};
use tokio::net::TcpListener;
use tokio::sync::watch;
use tonic_health::ServingStatus;
use tower_http::cors::CorsLayer;
use utoipa_swagger_ui::SwaggerUi;

use super::auth::{ApiKeys, require_key};
use super::grpc::Grpc;
use super::{Service, http};
use crate::config::ServeConfig;
use crate::pb;
use crate::pb::slopesteer_server::SlopesteerServer;
use crate::wire::ErrorKind;

/// Name of our gRPC service for health checks.
pub const SERVICE_NAME: &str = "slopesteer.v1.Slopesteer";

async fn fallback(req: Request<axum::body::Body>) -> Response {
    let grpc = req
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|c| c.starts_with("application/grpc"));
    if grpc {
        tonic::Status::unimplemented(format!("no method {}", req.uri().path())).into_http()
    } else {
        ServiceError::new(
            ErrorKind::NotFound,
            format!("no route {}", req.uri().path()),
        )
        .into_response()
    }
}

async fn method_not_allowed(req: Request<axum::body::Body>) -> Response {
    ServiceError::new(
        ErrorKind::MethodNotAllowed,
        format!(
            "method {} not allowed on {}",
            req.method(),
            req.uri().path()
        ),
    )
    .into_response()
}

/// gRPC routes: our service, health, reflection v1 and v1alpha, each behind grpc-web.
fn grpc_routes<H>(svc: Arc<Service>, health: H) -> tonic::service::Routes
where
    H: tower::Service<
            axum::http::Request<tonic::body::Body>,
            Response = axum::http::Response<tonic::body::Body>,
            Error = std::convert::Infallible,
        > + tonic::server::NamedService
        + Clone
        + Send
        + Sync
        + 'static,
    H::Future: Send + 'static,
{
    use tower::Layer;
    let web = tonic_web::GrpcWebLayer::new();
    let svc_ceiling = svc.config.loadtest_ceiling;
    // Reflection lists what this server serves: the Ceiling service only when it is on.
    let mut served = vec![
        "slopesteer.v1.Slopesteer",
        "grpc.health.v1.Health",
        "grpc.reflection.v1.ServerReflection",
        "grpc.reflection.v1alpha.ServerReflection",
    ];
    if svc_ceiling {
        served.push("slopesteer.v1.Ceiling");
    }
    let reflection = || {
        served.iter().fold(
            tonic_reflection::server::Builder::configure()
                .register_encoded_file_descriptor_set(pb::FILE_DESCRIPTOR_SET)
                .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET),
            |b, name| b.with_service_name(*name),
        )
    };
    let reflection_v1 = reflection().build_v1().expect("descriptor set is valid");
    let reflection_v1alpha = reflection()
        .build_v1alpha()
        .expect("descriptor set is valid");
    // Batch requests and answers (100 000 cells) and DEMs exceed tonic's 4 MiB default.
    let limit = svc
        .config
        .max_batch_body_bytes
        .max(svc.config.max_body_bytes)
        .max(svc.config.max_map_body_bytes);
    let server = SlopesteerServer::new(Grpc::new(svc))
        .max_decoding_message_size(limit)
        .max_encoding_message_size(limit);
    let ceiling = svc_ceiling;
    let routes = tonic::service::Routes::new(web.layer(server))
        .add_service(web.layer(reflection_v1))
        .add_service(web.layer(reflection_v1alpha))
        .add_service(web.layer(health));
    if ceiling {
        routes.add_service(web.layer(pb::ceiling_server::CeilingServer::new(
            super::ceiling::CeilingGrpc::default(),
        )))
    } else {
        routes
    }
}

/// The whole application router.
pub fn app(svc: Arc<Service>, grpc: tonic::service::Routes, keys: Arc<ApiKeys>) -> Router {
    let cors = cors_layer(&svc.config.cors_origins);
    let mut http = http::routes(svc.clone());
    if svc.config.loadtest_ceiling {
        http = http.merge(super::ceiling::http_routes());
    }
    let http = http
        .layer(DefaultBodyLimit::max(svc.config.max_body_bytes))
        .merge(
            SwaggerUi::new("/docs")
                .external_url_unchecked("/openapi.json", super::openapi::document().clone()),
        );
    http.merge(super::web::routes())
        .merge(grpc.prepare().into_axum_router())
        .fallback(fallback)
        .method_not_allowed_fallback(method_not_allowed)
        .layer(middleware::from_fn_with_state(keys, require_key))
        .layer(middleware::from_fn(super::observe::observe))
        .layer(middleware::map_response_with_state(
            svc.config.tls_cert.is_some(),
            security_headers,
        ))
        .layer(cors)
}

/// Headers on every answer: `x-content-type-options: nosniff` (no browser reads a JSON, NDJSON
/// or TIFF answer as something else), and with TLS on `strict-transport-security` for a year
/// (RFC 6797; sent over TLS only, where it counts).
async fn security_headers(
    axum::extract::State(tls): axum::extract::State<bool>,
    mut r: axum::response::Response,
) -> axum::response::Response {
    let h = r.headers_mut();
    h.insert(
        axum::http::header::X_CONTENT_TYPE_OPTIONS,
        axum::http::HeaderValue::from_static("nosniff"),
    );
    if tls {
        h.insert(
            axum::http::header::STRICT_TRANSPORT_SECURITY,
            axum::http::HeaderValue::from_static("max-age=31536000"),
        );
    }
    r
}

/// CORS for browsers (grpc-web, the JSON API): `*` for any origin, else the listed origins
/// only. Headers a client needs to read (gRPC status, cache) are exposed.
fn cors_layer(origins: &str) -> CorsLayer {
    use tower_http::cors::{AllowHeaders, AllowMethods, AllowOrigin};
    let expose = [
        HeaderName::from_static("grpc-status"),
        HeaderName::from_static("grpc-message"),
        HeaderName::from_static("grpc-status-details-bin"),
        HeaderName::from_static("retry-after"),
        HeaderName::from_static("x-cache"),
        HeaderName::from_static("x-request-id"),
    ];
    // Browsers may keep a preflight's answer this long instead of asking before every call.
    let max_age = Duration::from_secs(600);
    if origins.trim() == "*" {
        return CorsLayer::permissive()
            .expose_headers(expose)
            .max_age(max_age);
    }
    let list: Vec<axum::http::HeaderValue> = origins
        .split(',')
        .map(str::trim)
        .filter(|o| !o.is_empty())
        .filter_map(|o| o.parse().ok())
        .collect();
    CorsLayer::new()
        .allow_origin(AllowOrigin::list(list))
        .allow_methods(AllowMethods::mirror_request())
        .allow_headers(AllowHeaders::mirror_request())
        .expose_headers(expose)
        .max_age(max_age)
}

/// A running server.
#[derive(Debug)]
pub struct Running {
    /// Main (HTTP + gRPC) address actually bound.
    pub addr: SocketAddr,
    /// Separate gRPC address, when configured.
    pub grpc_addr: Option<SocketAddr>,
    /// Operations (health and metrics) address, when configured.
    pub ops_addr: Option<SocketAddr>,
    /// The shared service state.
    pub service: Arc<Service>,
    stop: watch::Sender<bool>,
    done: tokio::task::JoinHandle<()>,
}

impl Running {
    /// Starts draining: readiness and gRPC health go NOT_SERVING at once while requests are
    /// still served for the grace period (`--drain-grace-ms`), then the listeners stop
    /// accepting, and in-flight requests and streams finish within the drain deadline.
    pub fn shutdown(&self) {
        let _ = self.stop.send(true);
    }

    /// Waits until the server has stopped.
    pub async fn stopped(self) {
        let _ = self.done.await;
    }
}

/// At most this much of the drain deadline is kept to answer the requests cancelled at its
/// end (with 503 and `retry-after`) before their connections are dropped.
const DRAIN_FLUSH: Duration = Duration::from_secs(1);

/// Binds and starts serving in the background.
pub async fn start(config: ServeConfig) -> std::io::Result<Running> {
    crate::metrics::handle();
    let drain = Duration::from_millis(config.drain_timeout_ms);
    let grace = Duration::from_millis(config.drain_grace_ms);
    // The end of the drain deadline kept for answering the requests its cancellation cut short.
    let flush = (drain / 4).min(DRAIN_FLUSH);
    let listener = TcpListener::bind(config.listen).await?;
    let addr = listener.local_addr()?;
    let grpc_listener = match config.grpc_listen {
        Some(a) => Some(TcpListener::bind(a).await?),
        None => None,
    };
    let grpc_addr = grpc_listener.as_ref().map(|l| l.local_addr()).transpose()?;
    let ops_listener = match config.ops_listen {
        Some(a) => Some(TcpListener::bind(a).await?),
        None => None,
    };
    let ops_addr = ops_listener.as_ref().map(|l| l.local_addr()).transpose()?;
    let tls = super::tls::TlsFiles::of(&config)
        .map(super::tls::Tls::new)
        .transpose()?;
    let config_keys = (
        config.api_keys.clone(),
        config.api_keys_file.clone(),
        config.public_metrics,
    );
    let svc = Service::new(config);
    let (reporter, health_service) = tonic_health::server::health_reporter();
    reporter.set_serving::<SlopesteerServer<Grpc>>().await;
    let grpc = grpc_routes(svc.clone(), health_service.clone());
    let keys = Arc::new(ApiKeys::load(
        config_keys.0.as_deref(),
        config_keys.1.as_deref(),
        config_keys.2,
    )?);
    if !addr.ip().is_loopback() && !keys.enabled() {
        tracing::warn!(
            %addr,
            "listening beyond loopback without API keys: anyone who reaches it can use it \
             (set SLOPESTEER_API_KEYS_FILE)"
        );
    }
    match svc.memory.target() {
        Some(t) => tracing::info!(target_mib = t >> 20, "RSS target"),
        None => tracing::info!("no RSS target (no container memory limit, none set)"),
    }
    let router = app(svc.clone(), grpc.clone(), keys.clone());
    // `stop`: draining begins (readiness 503); `close`: the grace period is over and the
    // listeners stop accepting.
    let (stop, stop_rx) = watch::channel(false);
    let (close, closed) = watch::channel(false);
    let wait = |mut rx: watch::Receiver<bool>| async move {
        let _ = rx.wait_for(|s| *s).await;
    };
    let limits = super::listener::ConnLimits::of(&svc.config);
    let main = super::listener::serve(listener, router, limits, tls.clone(), wait(closed.clone()));
    let second = grpc_listener.map(|l| {
        let r = Router::new()
            .merge(grpc.prepare().into_axum_router())
            .fallback(fallback)
            .layer(middleware::from_fn_with_state(keys.clone(), require_key))
            .layer(middleware::from_fn(super::observe::observe));
        super::listener::serve(l, r, limits, tls.clone(), wait(closed.clone()))
    });
    // Probes and scrapes: plain text, no keys, not counted as requests.
    let ops = ops_listener.map(|l| {
        let r = http::ops_routes(svc.clone())
            .merge(
                tonic::service::Routes::new(health_service)
                    .prepare()
                    .into_axum_router(),
            )
            .fallback(fallback);
        super::listener::serve(l, r, limits, None, wait(closed.clone()))
    });
    let reload = tls.clone().map(|t| {
        tokio::spawn(async move {
            let mut tick = tokio::time::interval(super::tls::Tls::RELOAD_EVERY);
            tick.tick().await;
            loop {
                tick.tick().await;
                t.reload_if_changed();
            }
        })
    });
    // install_recorder spawns no upkeep: without it, histogram samples pile up between scrapes
    // (memory grows with the request count when nobody scrapes /metrics).
    let upkeep = tokio::spawn(async {
        let mut tick = tokio::time::interval(Duration::from_secs(5));
        loop {
            tick.tick().await;
            crate::metrics::handle().run_upkeep();
        }
    });
    let sampled = svc.clone();
    let sampler = tokio::spawn(async move {
        use crate::service::memory::{MemoryGuard, return_freed_memory};
        let mut tick = tokio::time::interval(MemoryGuard::SAMPLE_EVERY);
        let every = (MemoryGuard::COLLECT_EVERY.as_millis() / MemoryGuard::SAMPLE_EVERY.as_millis())
            .max(1) as u64;
        for n in 0u64.. {
            tick.tick().await;
            if n % every == 0 {
                return_freed_memory();
            }
            let rss = sampled.memory.sample();
            crate::metrics::memory(rss, sampled.memory.target().unwrap_or(0));
        }
    });
    let svc2 = svc.clone();
    let svc3 = svc.clone();
    let mut on_stop = stop_rx;
    let done = tokio::spawn(async move {
        let drainer = async {
            let _ = on_stop.wait_for(|s| *s).await;
            svc2.set_draining();
            reporter
                .set_service_status("", ServingStatus::NotServing)
                .await;
            reporter.set_not_serving::<SlopesteerServer<Grpc>>().await;
            if !grace.is_zero() {
                // Load balancers see readiness 503 and stop sending; what still comes is served.
                tracing::info!(
                    grace_ms = grace.as_millis() as u64,
                    "draining: not ready, still serving"
                );
                tokio::time::sleep(grace).await;
            }
            let _ = close.send(true);
            tracing::info!("draining: listeners closed");
        };
        let serve = async {
            let second = async {
                if let Some(s) = second {
                    s.await
                }
            };
            let ops = async {
                if let Some(o) = ops {
                    o.await
                }
            };
            tokio::join!(main, second, ops);
            Ok::<(), std::io::Error>(())
        };
        let serve = async {
            tokio::pin!(serve);
            // Serve until stopped; then give in-flight work the drain deadline.
            tokio::select! {
                r = &mut serve => r,
                _ = drainer => match tokio::time::timeout(drain - flush, &mut serve).await {
                    Ok(r) => r,
                    Err(_) => {
                        // Whatever still runs stops within one solve and frees its thread; its
                        // request is answered 503 (gRPC UNAVAILABLE) in the flush time that is
                        // left, rather than reset.
                        tracing::warn!("drain deadline passed; cancelling running work");
                        svc3.cancel_all();
                        tokio::time::timeout(flush, &mut serve)
                            .await
                            .unwrap_or(Ok(()))
                    }
                },
            }
        };
        if let Err(e) = serve.await {
            tracing::error!(error = %e, "server error");
        }
        upkeep.abort();
        sampler.abort();
        if let Some(r) = reload {
            r.abort();
        }
    });
    Ok(Running {
        addr,
        grpc_addr,
        ops_addr,
        service: svc,
        stop,
        done,
    })
}

/// Runs until SIGTERM or SIGINT, then drains (`slopesteer serve`).
pub async fn run(config: ServeConfig) -> std::io::Result<()> {
    let running = start(config).await?;
    let tls = running.service.config.tls_cert.is_some();
    tracing::info!(addr = %running.addr, grpc = ?running.grpc_addr, ops = ?running.ops_addr, tls, "listening");
    eprintln!(
        "slopesteer listening on {}://{} (HTTP/JSON and gRPC)",
        if tls { "https" } else { "http" },
        running.addr
    );
    shutdown_signal().await;
    running.shutdown();
    running.stopped().await;
    Ok(())
}

async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! { _ = ctrl_c => {}, _ = term => {} }
}
