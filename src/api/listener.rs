//! The accept loop: hyper-util's auto (HTTP/1.1 + h2c) connection builder with the
//! limits `axum::serve` does not expose.
//!
//! - a cap on concurrent connections: past it a new connection is closed at once (and counted),
//!   so floods of idle or half-open sockets cannot exhaust memory or descriptors;
//! - a header-read time-out: hyper arms it whenever it waits for a request head, so it also
//!   closes slowloris connections, connections that never send a byte, and idle HTTP/1.1
//!   keep-alive connections;
//! - a cap on connections per peer address, so one client (or a flood from one address) cannot
//!   take every slot;
//! - an idle time-out for connections with no request in flight (an HTTP/2 connection that
//!   only answers pings holds no slot past it: it gets a GOAWAY and is closed);
//! - HTTP/2: concurrent streams per connection, header-list size, pending-reset cap, and
//!   keep-alive pings that close dead peers;
//! - optional TLS ([`super::tls`]): the handshake runs in the connection's own task under the
//!   header-read time-out, so a client that stalls it holds only its own connection slot;
//! - graceful shutdown: stop accepting, let open connections finish, within the caller's drain.

use crate::config::ServeConfig;
use std::collections::HashMap;
use std::convert::Infallible;
use std::future::Future;
use std::net::IpAddr;
use std::pin::Pin;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use std::time::{Duration, Instant};

use axum::Router;
use axum::extract::Request;
use hyper::body::Incoming;
use hyper_util::rt::{TokioExecutor, TokioIo, TokioTimer};
use hyper_util::server::conn::auto::Builder;
use hyper_util::server::graceful::GracefulConnection;
use tokio::net::TcpListener;
use tokio::sync::{Semaphore, watch};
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
    /// Most connections open at once from one peer address (0: no cap).
    pub max_connections_per_peer: usize,
    /// A connection with no request in flight for this long is closed (HTTP/2: GOAWAY).
    pub idle_timeout: Duration,
}

impl ConnLimits {
    /// The accept loop's limits from the service's flags.
    pub fn of(c: &ServeConfig) -> ConnLimits {
        ConnLimits {
            max_connections: c.max_connections.max(1),
            header_read_timeout: Duration::from_millis(c.header_read_timeout_ms.max(1)),
            max_streams: c.max_streams_per_connection.max(1),
            ping_interval: Duration::from_millis(c.http2_ping_ms.max(1)),
            max_header_bytes: c.max_header_bytes.max(1024),
            max_connections_per_peer: c.max_connections_per_peer,
            idle_timeout: Duration::from_millis(c.idle_timeout_ms.max(1)),
        }
    }
}

/// Open connections by peer address (the per-peer cap).
#[derive(Debug, Default)]
struct Peers(Mutex<HashMap<IpAddr, usize>>);

impl Peers {
    /// Counts a connection from `ip` unless it already has `cap` open (0: no cap).
    fn admit(self: &Arc<Self>, ip: IpAddr, cap: usize) -> Option<PeerSlot> {
        let mut m = self.0.lock().unwrap_or_else(|e| e.into_inner());
        let n = m.entry(ip).or_insert(0);
        if cap > 0 && *n >= cap {
            return None;
        }
        *n += 1;
        Some(PeerSlot {
            peers: self.clone(),
            ip,
        })
    }
}

/// One counted connection of a peer; uncounted when dropped.
struct PeerSlot {
    peers: Arc<Peers>,
    ip: IpAddr,
}

impl Drop for PeerSlot {
    fn drop(&mut self) {
        let mut m = self.peers.0.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(n) = m.get_mut(&self.ip) {
            *n -= 1;
            if *n == 0 {
                m.remove(&self.ip);
            }
        }
    }
}

/// Requests in flight on one connection and when the last one ended (for the idle time-out).
/// A request counts from its head until its response body is done or dropped, so a long
/// stream (an NDJSON sweep, a gRPC server stream) keeps its connection busy.
#[derive(Debug)]
struct Activity {
    in_flight: AtomicUsize,
    /// Milliseconds since `epoch` when a request last ended.
    last_ms: AtomicU64,
    epoch: Instant,
}

impl Activity {
    fn new() -> Arc<Self> {
        Arc::new(Activity {
            in_flight: AtomicUsize::new(0),
            last_ms: AtomicU64::new(0),
            epoch: Instant::now(),
        })
    }

    fn begin(self: &Arc<Self>) -> Busy {
        self.in_flight.fetch_add(1, Ordering::Relaxed);
        Busy(self.clone())
    }

    /// Time since the connection last had a request in flight (zero while one is).
    fn idle_for(&self) -> Duration {
        if self.in_flight.load(Ordering::Relaxed) > 0 {
            return Duration::ZERO;
        }
        let last = Duration::from_millis(self.last_ms.load(Ordering::Relaxed));
        self.epoch.elapsed().saturating_sub(last)
    }
}

/// One request in flight; ends when dropped.
struct Busy(Arc<Activity>);

impl Drop for Busy {
    fn drop(&mut self) {
        let a = &self.0;
        a.last_ms
            .store(a.epoch.elapsed().as_millis() as u64, Ordering::Relaxed);
        a.in_flight.fetch_sub(1, Ordering::Relaxed);
    }
}

/// A response body that keeps its request counted as in flight until it is done or dropped.
struct Tracked {
    inner: axum::body::Body,
    _busy: Busy,
}

impl http_body::Body for Tracked {
    type Data = axum::body::Bytes;
    type Error = axum::Error;

    fn poll_frame(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<http_body::Frame<Self::Data>, Self::Error>>> {
        Pin::new(&mut self.inner).poll_frame(cx)
    }

    fn is_end_stream(&self) -> bool {
        self.inner.is_end_stream()
    }

    fn size_hint(&self) -> http_body::SizeHint {
        self.inner.size_hint()
    }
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
    let peers = Arc::new(Peers::default());
    // Stop: every open connection shuts down gracefully (HTTP/2 GOAWAY, HTTP/1.1 after the
    // request in flight), and `serve` returns once all have closed.
    let (stop, stopped) = watch::channel(false);
    tokio::pin!(shutdown);
    loop {
        let (tcp, peer) = tokio::select! {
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
        let Some(slot) = peers.admit(peer.ip(), limits.max_connections_per_peer) else {
            crate::metrics::connection_refused();
            drop(tcp);
            continue;
        };
        let Ok(permit) = open.clone().try_acquire_owned() else {
            crate::metrics::connection_refused();
            drop(tcp);
            continue;
        };
        // Small gRPC frames must not wait for Nagle/delayed-ACK (~40 ms on loopback).
        let _ = tcp.set_nodelay(true);
        let router = router.clone();
        let activity = Activity::new();
        let seen = activity.clone();
        let service = hyper::service::service_fn(move |req: Request<Incoming>| {
            let router = router.clone();
            let busy = seen.begin();
            async move {
                let resp = router
                    .oneshot(req.map(axum::body::Body::new))
                    .await
                    .unwrap_or_else(|e| match e {});
                Ok::<_, Infallible>(
                    resp.map(|inner| axum::body::Body::new(Tracked { inner, _busy: busy })),
                )
            }
        });
        let builder = builder.clone();
        let mut stopped = stopped.clone();
        let tls = tls.as_ref().map(|t| t.acceptor());
        crate::metrics::connections(1.0);
        tokio::spawn(async move {
            let _permit = permit;
            let _slot = slot;
            // One connection over plain TCP or TLS: a macro, not a function, because hyper's
            // bounds on the service and the IO would have to be spelt out for each.
            macro_rules! serve {
                ($io:expr) => {
                    drive(
                        builder
                            .serve_connection_with_upgrades(TokioIo::new($io), service)
                            .into_owned(),
                        &activity,
                        limits.idle_timeout,
                        &mut stopped,
                    )
                    .await
                };
            }
            match tls {
                None => serve!(tcp),
                Some(acceptor) => {
                    let handshake =
                        tokio::time::timeout(limits.header_read_timeout, acceptor.accept(tcp));
                    match handshake.await {
                        Ok(Ok(stream)) => serve!(stream),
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
    let _ = stop.send(true);
    // Every connection task holds a permit until its connection has closed.
    let _ = open
        .acquire_many(u32::try_from(limits.max_connections).unwrap_or(u32::MAX))
        .await;
}

/// Runs one connection to its end: shut down gracefully when the server stops, or when no
/// request has been in flight on it for `idle` (checked a few times per `idle`).
async fn drive<C: GracefulConnection>(
    conn: C,
    activity: &Activity,
    idle: Duration,
    stopped: &mut watch::Receiver<bool>,
) {
    tokio::pin!(conn);
    let check = (idle / 4).max(Duration::from_millis(10));
    let mut closing = *stopped.borrow();
    if closing {
        conn.as_mut().graceful_shutdown();
    }
    loop {
        tokio::select! {
            _ = conn.as_mut() => return,
            r = stopped.wait_for(|s| *s), if !closing => {
                let _ = r;
                conn.as_mut().graceful_shutdown();
                closing = true;
            }
            _ = tokio::time::sleep(check), if !closing => {
                if activity.idle_for() >= idle {
                    crate::metrics::connection_idle_closed();
                    conn.as_mut().graceful_shutdown();
                    closing = true;
                }
            }
        }
    }
}
