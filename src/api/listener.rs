//! The accept loop (issue 10): hyper-util's auto (HTTP/1.1 + h2c) connection builder with the
//! limits `axum::serve` does not expose.
//!
//! - a cap on concurrent connections: past it a new connection is closed at once (and counted),
//!   so floods of idle or half-open sockets cannot exhaust memory or descriptors;
//! - a header-read time-out: hyper arms it whenever it waits for a request head, so it also
//!   closes slowloris connections, connections that never send a byte, and idle HTTP/1.1
//!   keep-alive connections;
//! - HTTP/2: concurrent streams per connection, header-list size, pending-reset cap, and
//!   keep-alive pings that close dead peers;
//! - optional TLS ([`super::tls`]): the handshake runs in the connection's own task under the
//!   header-read time-out, so a client that stalls it holds only its own connection slot;
//! - graceful shutdown: stop accepting, let open connections finish, within the caller's drain.

use std::convert::Infallible;
use std::future::Future;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::extract::Request;
use hyper::body::Incoming;
use hyper_util::rt::{TokioExecutor, TokioIo, TokioTimer};
use hyper_util::server::conn::auto::Builder;
use hyper_util::server::graceful::GracefulShutdown;
use tokio::net::TcpListener;
use tokio::sync::Semaphore;
use tower::ServiceExt;

/// Connection limits (flags in [`crate::config::ServeConfig`]).
#[derive(Debug, Clone, Copy)]
pub struct ConnLimits {
    /// Most connections open at once.
    pub max_connections: usize,
    /// Time for a request head to arrive (also the HTTP/1.1 idle keep-alive time).
    pub header_read_timeout: Duration,
    /// HTTP/2 streams per connection.
    pub max_streams: u32,
    /// HTTP/2 keep-alive ping interval; a peer that does not answer within it is closed.
    pub ping_interval: Duration,
    /// Largest request header list, bytes (both protocols).
    pub max_header_bytes: usize,
}

/// Serves `router` on `listener` (over TLS when `tls` is given) until `shutdown` resolves, then
/// waits for open connections.
pub async fn serve(
    listener: TcpListener,
    router: Router,
    limits: ConnLimits,
    tls: Option<Arc<super::tls::Tls>>,
    shutdown: impl Future<Output = ()>,
) {
    let mut builder = Builder::new(TokioExecutor::new());
    builder
        .http1()
        .timer(TokioTimer::new())
        .header_read_timeout(limits.header_read_timeout)
        .max_buf_size(limits.max_header_bytes.max(8192))
        .keep_alive(true);
    builder
        .http2()
        .timer(TokioTimer::new())
        .max_concurrent_streams(limits.max_streams)
        .max_header_list_size(limits.max_header_bytes as u32)
        .max_pending_accept_reset_streams(Some(20))
        .keep_alive_interval(Some(limits.ping_interval))
        .keep_alive_timeout(limits.ping_interval);
    let builder = Arc::new(builder);
    let open = Arc::new(Semaphore::new(limits.max_connections));
    let graceful = GracefulShutdown::new();
    tokio::pin!(shutdown);
    loop {
        let (tcp, _peer) = tokio::select! {
            r = listener.accept() => match r {
                Ok(x) => x,
                Err(e) => {
                    // EMFILE and friends: back off instead of spinning.
                    tracing::warn!(error = %e, "accept failed");
                    tokio::time::sleep(Duration::from_millis(50)).await;
                    continue;
                }
            },
            _ = &mut shutdown => break,
        };
        let Ok(permit) = open.clone().try_acquire_owned() else {
            crate::metrics::connection_refused();
            drop(tcp);
            continue;
        };
        // Small gRPC frames must not wait for Nagle/delayed-ACK (~40 ms on loopback).
        let _ = tcp.set_nodelay(true);
        let router = router.clone();
        let service = hyper::service::service_fn(move |req: Request<Incoming>| {
            let router = router.clone();
            async move {
                Ok::<_, Infallible>(
                    router
                        .oneshot(req.map(axum::body::Body::new))
                        .await
                        .unwrap_or_else(|e| match e {}),
                )
            }
        });
        let builder = builder.clone();
        let watcher = graceful.watcher();
        let tls = tls.as_ref().map(|t| t.acceptor());
        crate::metrics::connections(1.0);
        tokio::spawn(async move {
            let _permit = permit;
            match tls {
                None => {
                    let conn = builder.serve_connection_with_upgrades(TokioIo::new(tcp), service);
                    let _ = watcher.watch(conn.into_owned()).await;
                }
                Some(acceptor) => {
                    let handshake =
                        tokio::time::timeout(limits.header_read_timeout, acceptor.accept(tcp));
                    match handshake.await {
                        Ok(Ok(stream)) => {
                            let conn = builder
                                .serve_connection_with_upgrades(TokioIo::new(stream), service);
                            let _ = watcher.watch(conn.into_owned()).await;
                        }
                        Ok(Err(e)) => {
                            crate::metrics::tls_handshake_failed();
                            tracing::debug!(error = %e, "TLS handshake failed");
                        }
                        Err(_) => {
                            crate::metrics::tls_handshake_failed();
                            tracing::debug!("TLS handshake timed out");
                        }
                    }
                }
            }
            crate::metrics::connections(-1.0);
        });
    }
    drop(listener);
    graceful.shutdown().await;
}
