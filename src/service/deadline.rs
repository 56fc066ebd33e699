//! The one deadline mechanism of every use case: a future or a stream of answers ends with
//! `deadline_exceeded` once the request's deadline (counted from its arrival) has passed.

use std::time::Duration;

use futures::StreamExt;

use crate::wire::{ErrorKind, ServiceError};

/// The HTTP header of a request's own deadline, whole milliseconds (terrain §8).
pub const TIMEOUT_HEADER: &str = "x-request-timeout-ms";

/// A request's own deadline (`x-request-timeout-ms` on HTTP, `grpc-timeout` on gRPC) within
/// the server's largest, `max_ms`; a larger or empty one is an error naming `header`.
pub fn asked_deadline(
    asked: Duration,
    max_ms: u64,
    header: &str,
) -> Result<Duration, ServiceError> {
    if asked.is_zero() || asked > Duration::from_millis(max_ms) {
        return Err(ServiceError::field(
            header,
            format!(
                "must be a deadline in (0, {max_ms}] ms (--max-request-timeout-ms), got {} ms",
                asked.as_millis()
            ),
        ));
    }
    Ok(asked)
}

/// Runs `fut` with a deadline; past it the answer is `deadline_exceeded`.
pub async fn with_deadline<T>(
    deadline: Duration,
    fut: impl std::future::Future<Output = Result<T, ServiceError>>,
) -> Result<T, ServiceError> {
    // A deadline already spent (the body arrived too late) answers at once: a zero timeout
    // would otherwise race a fast solve against the timer's 1 ms tick.
    let fut = async {
        if deadline.is_zero() {
            std::future::pending::<()>().await;
        }
        fut.await
    };
    match tokio::time::timeout(deadline, fut).await {
        Ok(r) => r,
        Err(_) => {
            crate::metrics::deadline();
            Err(ServiceError::new(
                ErrorKind::DeadlineExceeded,
                format!("no answer within {} ms", deadline.as_millis()),
            ))
        }
    }
}

/// Ends `s` with a `deadline_exceeded` item once `deadline` has passed, also while an item is
/// being computed.
pub fn until<T: Send + 'static>(
    s: impl futures::Stream<Item = Result<T, ServiceError>> + Send + 'static,
    deadline: std::time::Duration,
) -> impl futures::Stream<Item = Result<T, ServiceError>> + Send + 'static {
    let end = tokio::time::Instant::now() + deadline;
    futures::stream::unfold(Some(Box::pin(s)), move |state| async move {
        let mut s = state?;
        match tokio::time::timeout_at(end, s.next()).await {
            Ok(Some(item)) => Some((item, Some(s))),
            Ok(None) => None,
            Err(_) => {
                crate::metrics::deadline();
                let e = ServiceError::new(
                    ErrorKind::DeadlineExceeded,
                    format!("no answer within {} ms", deadline.as_millis()),
                );
                Some((Err(e), None))
            }
        }
    })
}
