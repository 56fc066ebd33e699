//! Load drivers: closed loop (N clients, each sends its next request when the last is answered)
//! and open loop (requests released at a fixed rate, latency measured from each request's
//! intended start, so a slow server cannot hide its queueing: no coordinated omission). Both are
//! bounded in time and in request count and stop by themselves.

use std::future::Future;
use std::pin::Pin;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use hdrhistogram::Histogram;

/// How one request ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Outcome {
    /// A valid answer.
    Ok,
    /// Shed: HTTP 503 with `retry-after`, or gRPC RESOURCE_EXHAUSTED.
    Shed,
    /// HTTP 504 or gRPC DEADLINE_EXCEEDED.
    Deadline,
    /// Anything else: another status, an invalid body, a transport error, a client time-out.
    Other(String),
}

/// A request maker: the `k`-th request of a run.
pub type Call = Arc<dyn Fn(u64) -> Pin<Box<dyn Future<Output = Outcome> + Send>> + Send + Sync>;

/// A duration in whole µs within the histograms' range.
fn us(d: Duration) -> u64 {
    (d.as_micros() as u64).clamp(1, 120_000_000)
}

/// Counters and latency histograms of one run.
#[derive(Debug, Clone)]
pub struct Stats {
    /// Valid answers.
    pub ok: u64,
    /// Shed answers.
    pub shed: u64,
    /// Deadline answers.
    pub deadline: u64,
    /// Unexpected outcomes.
    pub other: u64,
    /// The first few unexpected outcomes.
    pub other_examples: Vec<String>,
    /// Latency of valid answers, µs.
    pub ok_us: Histogram<u64>,
    /// Latency of shed answers, µs.
    pub shed_us: Histogram<u64>,
    /// Open loop: latency of valid answers from the moment the request was sent (the server's
    /// and the transport's share, without the wait for a free sender), µs.
    pub ok_sent_us: Histogram<u64>,
    /// Open loop: how late requests were sent after their due time, µs (the generator's lag).
    pub lag_us: Histogram<u64>,
    /// Wall time of the run, s.
    pub seconds: f64,
}

impl Stats {
    fn new() -> Stats {
        let h = || Histogram::new_with_bounds(1, 120_000_000, 3).expect("valid bounds");
        Stats {
            ok: 0,
            shed: 0,
            deadline: 0,
            other: 0,
            other_examples: Vec::new(),
            ok_us: h(),
            shed_us: h(),
            ok_sent_us: h(),
            lag_us: h(),
            seconds: 0.0,
        }
    }

    fn record(&mut self, o: Outcome, latency: Duration) {
        let us = us(latency);
        match o {
            Outcome::Ok => {
                self.ok += 1;
                let _ = self.ok_us.record(us);
            }
            Outcome::Shed => {
                self.shed += 1;
                let _ = self.shed_us.record(us);
            }
            Outcome::Deadline => self.deadline += 1,
            Outcome::Other(why) => {
                self.other += 1;
                if self.other_examples.len() < 5 {
                    self.other_examples.push(why);
                }
            }
        }
    }

    fn merge(&mut self, o: &Stats) {
        self.ok += o.ok;
        self.shed += o.shed;
        self.deadline += o.deadline;
        self.other += o.other;
        for e in &o.other_examples {
            if self.other_examples.len() < 5 {
                self.other_examples.push(e.clone());
            }
        }
        let _ = self.ok_us.add(&o.ok_us);
        let _ = self.shed_us.add(&o.shed_us);
        let _ = self.ok_sent_us.add(&o.ok_sent_us);
        let _ = self.lag_us.add(&o.lag_us);
    }

    /// Requests answered (any outcome).
    pub fn answered(&self) -> u64 {
        self.ok + self.shed + self.deadline + self.other
    }
}

/// Closed loop: `clients` concurrent clients for `duration` or `max_requests` requests.
pub async fn closed(clients: usize, duration: Duration, max_requests: u64, call: Call) -> Stats {
    let started = Instant::now();
    let end = started + duration;
    let next = Arc::new(AtomicU64::new(0));
    let mut tasks = Vec::new();
    for _ in 0..clients.max(1) {
        let next = next.clone();
        let call = call.clone();
        tasks.push(tokio::spawn(async move {
            let mut s = Stats::new();
            while Instant::now() < end {
                let k = next.fetch_add(1, Ordering::Relaxed);
                if k >= max_requests {
                    break;
                }
                let t0 = Instant::now();
                let o = call(k).await;
                s.record(o, t0.elapsed());
            }
            s
        }));
    }
    let mut total = Stats::new();
    for t in tasks {
        match t.await {
            Ok(s) => total.merge(&s),
            Err(e) => total.record(Outcome::Other(format!("client task: {e}")), Duration::ZERO),
        }
    }
    total.seconds = started.elapsed().as_secs_f64();
    total
}

/// Open loop: requests are due every `1/rate` s for `duration` (at most `max_requests`), and
/// each is sent at its due time as a task of its own, whatever the answers to the earlier
/// ones, with at most `in_flight` requests outstanding (like that many connections). Every
/// latency runs from the due time, so a slow answer or a full window delays what follows and
/// that wait counts (no coordinated omission). The lag (send − due) and the latency from the
/// actual send are recorded apart. Stops by itself after the last due time (each request
/// bounded by the client's time-out).
///
/// One dispatcher rather than a fixed set of sequential senders: a sender can only send its
/// next request after its last answer, so at tens of thousands of requests per second the
/// senders whose answers were a little slow fell hundreds of ms behind their schedule while
/// the generator's core was half idle.
pub async fn open(
    rate: f64,
    duration: Duration,
    max_requests: u64,
    in_flight: usize,
    call: Call,
) -> Stats {
    let started = Instant::now();
    let period = Duration::from_secs_f64(1.0 / rate.max(1e-3));
    let n = ((duration.as_secs_f64() * rate).ceil() as u64).min(max_requests);
    let window = Arc::new(tokio::sync::Semaphore::new(in_flight.max(1)));
    let total = Arc::new(std::sync::Mutex::new(Stats::new()));
    let mut tasks = tokio::task::JoinSet::new();
    // The schedule is kept by a thread of its own that sleeps to each due time
    // (`nanosleep`, tens of µs late) and hands the request's number over. tokio's timers
    // fire on a 1 ms tick and round a deadline up to it, so sleeping in the runtime sent
    // every request up to a ms late and in bursts of a tick's worth (the median
    // lag was about 1 ms, which alone took half of the 2 ms p99 target).
    // The schedule starts when the thread does, so that its start-up is not a backlog.
    let (tx, mut due_now) = tokio::sync::mpsc::unbounded_channel::<(u64, Instant)>();
    let clock = std::thread::Builder::new()
        .name("loadtest-clock".into())
        .spawn(move || {
            // Best effort: without the permission the clock stays a normal thread.
            let _ = realtime_if_permitted();
            let start = Instant::now();
            for k in 0..n {
                let due = start + period.mul_f64(k as f64);
                let now = Instant::now();
                if now < due {
                    std::thread::sleep(due - now);
                }
                // The receiver is gone only when the dispatcher stopped (window closed).
                if tx.send((k, due)).is_err() {
                    break;
                }
            }
        });
    if let Err(e) = &clock {
        let mut s = total.lock().unwrap_or_else(|e| e.into_inner());
        s.record(Outcome::Other(format!("clock thread: {e}")), Duration::ZERO);
    }
    while let Some((k, due)) = due_now.recv().await {
        let Ok(permit) = window.clone().acquire_owned().await else {
            break;
        };
        let (call, shared) = (call.clone(), total.clone());
        tasks.spawn(async move {
            let sent = Instant::now();
            let o = call(k).await;
            let sent_latency = sent.elapsed();
            drop(permit);
            let mut s = shared.lock().unwrap_or_else(|e| e.into_inner());
            let _ = s.lag_us.record(us(sent - due));
            if o == Outcome::Ok {
                let _ = s.ok_sent_us.record(us(sent_latency));
            }
            s.record(o, due.elapsed());
        });
        // Reap finished tasks as we go, so the set stays as small as the window.
        while let Some(done) = tasks.try_join_next() {
            if let Err(e) = done {
                let mut s = total.lock().unwrap_or_else(|e| e.into_inner());
                s.record(Outcome::Other(format!("request task: {e}")), Duration::ZERO);
            }
        }
    }
    while let Some(done) = tasks.join_next().await {
        if let Err(e) = done {
            let mut s = total.lock().unwrap_or_else(|e| e.into_inner());
            s.record(Outcome::Other(format!("request task: {e}")), Duration::ZERO);
        }
    }
    let mut out = total.lock().unwrap_or_else(|e| e.into_inner()).clone();
    out.seconds = started.elapsed().as_secs_f64();
    out
}

/// Asks for `SCHED_FIFO` (lowest real-time priority) for the calling thread, where the
/// process may (root or `CAP_SYS_NICE`); otherwise leaves it as it is. The clock thread shares
/// the generator's core with the runtime's thread, and the fair scheduler lets a running
/// thread finish its slice (a few ms) before a woken one runs, so each due time could be
/// passed by that much. The clock thread sleeps between due times and only hands a
/// number over, so as a real-time thread it takes no more of the core than before.
fn realtime_if_permitted() -> bool {
    #[cfg(target_os = "linux")]
    {
        let param = libc::sched_param { sched_priority: 1 };
        // SAFETY: `param` is a valid sched_param that outlives the call; pid 0 = this thread.
        unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) == 0 }
    }
    #[cfg(not(target_os = "linux"))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn call(o: Outcome, delay_ms: u64) -> Call {
        Arc::new(move |_k| {
            let o = o.clone();
            Box::pin(async move {
                tokio::time::sleep(Duration::from_millis(delay_ms)).await;
                o
            })
        })
    }

    #[tokio::test]
    async fn closed_loop_stops_at_the_request_bound() {
        let s = closed(4, Duration::from_secs(10), 40, call(Outcome::Ok, 1)).await;
        assert_eq!(s.ok, 40);
        assert_eq!(s.ok_us.len(), 40);
        assert!(s.seconds < 5.0);
    }

    #[tokio::test]
    async fn open_loop_sends_rate_times_duration_and_counts_kinds() {
        let s = open(
            200.0,
            Duration::from_millis(100),
            1000,
            8,
            call(Outcome::Shed, 1),
        )
        .await;
        assert_eq!(s.shed, 20);
        assert_eq!(s.answered(), 20);
        // A window of two 200 ms requests at 100/s for 50 ms: 5 requests; the 3rd is due at
        // 20 ms but waits for a free place until 200 ms, the 5th until 400 ms: that wait is in
        // their latency from due, not in the latency from the send.
        let s = open(
            100.0,
            Duration::from_millis(50),
            1000,
            2,
            call(Outcome::Ok, 200),
        )
        .await;
        assert_eq!(s.ok, 5);
        assert!(s.ok_us.max() >= 500_000, "{}", s.ok_us.max());
        assert!(s.ok_sent_us.max() < 400_000, "{}", s.ok_sent_us.max());
        assert!(s.lag_us.max() >= 300_000, "{}", s.lag_us.max());
        // With room for all, every request goes at its due time whatever the answers take.
        let s = open(
            100.0,
            Duration::from_millis(50),
            1000,
            16,
            call(Outcome::Ok, 200),
        )
        .await;
        assert_eq!(s.ok, 5);
        assert!(s.lag_us.max() < 100_000, "{}", s.lag_us.max());
        assert!(s.ok_us.max() < 400_000, "{}", s.ok_us.max());
    }
}
