//! The real server on an ephemeral loopback port, and clients for it.

use serde_json::Value;
use slopesteer::api::server::{Running, start};
use slopesteer::config::ServeConfig;
use slopesteer::pb::slopesteer_client::SlopesteerClient;
use tonic::transport::Channel;

/// Starts a server with the test defaults changed by `f`.
pub async fn spawn(f: impl FnOnce(&mut ServeConfig)) -> Running {
    let mut c = ServeConfig::default_for_tests();
    f(&mut c);
    start(c).await.expect("server starts")
}

/// `http://addr/path`.
pub fn url(s: &Running, path: &str) -> String {
    format!("http://{}{}", s.addr, path)
}

/// A gRPC client on the main port.
pub async fn grpc(s: &Running) -> SlopesteerClient<Channel> {
    SlopesteerClient::connect(format!("http://{}", s.addr))
        .await
        .expect("gRPC connects")
}

/// POSTs JSON.
pub async fn post(s: &Running, path: &str, body: &Value) -> reqwest::Response {
    reqwest::Client::new()
        .post(url(s, path))
        .json(body)
        .send()
        .await
        .expect("HTTP answers")
}

/// The real `slopesteer serve` binary as a child process (for what must be measured or
/// signalled from outside: RSS, SIGTERM). Killed when dropped.
pub struct ServerProcess {
    /// The child.
    pub child: std::process::Child,
    /// `host:port` it listens on.
    pub addr: String,
    /// The largest `VmRSS` sampled every 10 ms since the start or the last [`Self::reset_peak`],
    /// KiB, and the flag that stops the sampler.
    sampled: std::sync::Arc<(std::sync::atomic::AtomicU64, std::sync::atomic::AtomicBool)>,
}

impl ServerProcess {
    /// Starts `slopesteer serve --listen 127.0.0.1:0 --log warn ARGS…` and waits (bounded by the
    /// child's own output) for the address it prints.
    pub fn start(args: &[&str]) -> Self {
        use std::io::{BufRead, BufReader};
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_slopesteer"))
            .args(["serve", "--listen", "127.0.0.1:0", "--log", "warn"])
            .args(args)
            .stderr(std::process::Stdio::piped())
            .stdout(std::process::Stdio::null())
            .spawn()
            .expect("the binary starts");
        let stderr = child.stderr.take().expect("piped");
        let mut lines = BufReader::new(stderr).lines();
        let addr = loop {
            let line = lines
                .next()
                .expect("the server prints its address")
                .expect("utf-8");
            if let Some(rest) = line.split("listening on http://").nth(1) {
                break rest.split_whitespace().next().expect("address").to_string();
            }
        };
        // Drain stderr so the child never blocks on a full pipe.
        std::thread::spawn(move || for _ in lines {});
        // VmHWM misses a peak that the allocator hands back with madvise before it is read
        // (the kernel updates the high-water mark lazily), so the resident set is also sampled.
        let sampled = std::sync::Arc::new((
            std::sync::atomic::AtomicU64::new(0),
            std::sync::atomic::AtomicBool::new(false),
        ));
        let (s, pid) = (sampled.clone(), child.id());
        std::thread::spawn(move || {
            use std::sync::atomic::Ordering;
            // Bounded: until the server is dropped, or an hour.
            for _ in 0..360_000 {
                if s.1.load(Ordering::Relaxed) {
                    break;
                }
                if let Some(kib) = std::fs::read_to_string(format!("/proc/{pid}/status"))
                    .ok()
                    .and_then(|t| {
                        t.lines()
                            .find(|l| l.starts_with("VmRSS:"))
                            .and_then(|l| l[6..].trim().trim_end_matches("kB").trim().parse().ok())
                    })
                {
                    s.0.fetch_max(kib, Ordering::Relaxed);
                }
                std::thread::sleep(std::time::Duration::from_millis(10));
            }
        });
        ServerProcess {
            child,
            addr,
            sampled,
        }
    }

    /// Resets the peak resident set (`VmHWM` and the sampled peak) to the current one
    /// (`/proc/PID/clear_refs`).
    pub fn reset_peak(&self) {
        std::fs::write(format!("/proc/{}/clear_refs", self.child.id()), "5")
            .expect("/proc clear_refs");
        self.sampled
            .0
            .store(0, std::sync::atomic::Ordering::Relaxed);
    }

    /// The peak resident set since the start or the last [`Self::reset_peak`], KiB: the larger
    /// of `VmHWM` and the sampled `VmRSS`.
    pub fn peak_kib(&self) -> u64 {
        self.status_kib("VmHWM:")
            .max(self.sampled.0.load(std::sync::atomic::Ordering::Relaxed))
    }

    /// A `/proc/PID/status` field in KiB (`VmHWM:`, `VmRSS:`).
    pub fn status_kib(&self, field: &str) -> u64 {
        let text = std::fs::read_to_string(format!("/proc/{}/status", self.child.id()))
            .expect("/proc status");
        let line = text
            .lines()
            .find(|l| l.starts_with(field))
            .expect("field present");
        line[field.len()..]
            .trim()
            .trim_end_matches("kB")
            .trim()
            .parse()
            .expect("a number")
    }
}

impl Drop for ServerProcess {
    fn drop(&mut self) {
        self.sampled
            .1
            .store(true, std::sync::atomic::Ordering::Relaxed);
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
