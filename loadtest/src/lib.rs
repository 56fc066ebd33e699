//! The load-test suite of the slopesteer service: bounded scenarios sized for a 2-core machine,
//! on the project's own HTTP and gRPC clients, with a ceiling measured in the same run.
//!
//! Without `--target` it starts the service binary (`--server-bin`, by default `slopesteer`
//! beside this executable) as `serve --loadtest-ceiling` on an ephemeral loopback port
//! (optionally pinned with `taskset`), runs every scenario on both transports, checks the
//! server's health, stops it with SIGTERM and writes `report.json` and `report.md`. A target
//! must be a loopback address unless `--allow-remote` is given. It talks to the server only
//! through the public HTTP and gRPC API.

pub mod drive;
pub mod external;
pub mod report;
pub mod scenario;

use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use clap::Args;

use drive::Stats;
use report::{Report, Row, Target};
use scenario::{Clients, Scenario, Transport};

/// The gRPC service whose health the suite checks (`proto/slopesteer/v1/slopesteer.proto`).
const GRPC_SERVICE: &str = "slopesteer.v1.Slopesteer";

/// `slopesteer-loadtest` settings.
#[derive(Debug, Clone, Args)]
pub struct LoadtestConfig {
    /// The service binary the suite starts when no `--target` is given; by default
    /// `slopesteer` in this executable's directory (where cargo builds both).
    #[arg(long, env = "SLOPESTEER_BIN")]
    pub server_bin: Option<PathBuf>,
    /// Base URL of a running server (`http://127.0.0.1:8080`, started with
    /// `--loadtest-ceiling`); without it the suite starts and stops its own.
    #[arg(long)]
    pub target: Option<String>,
    /// Allow a target that is not a loopback address.
    #[arg(long)]
    pub allow_remote: bool,
    /// Short correctness-only run (well under 60 s): exits 1 on any unexpected error, invalid
    /// answer, dropped request, missing shedding under overload or unhealthy server; asserts no
    /// timing. Its server runs with one solver thread and a queue of 2, so overload sheds.
    #[arg(long)]
    pub smoke: bool,
    /// Seconds per scenario and transport (default 3; 0.4 with --smoke).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Most requests per scenario and transport.
    #[arg(long, default_value_t = 200_000)]
    pub max_requests: u64,
    /// Concurrent clients of the closed-loop solve scenarios (sweeps and batches use a quarter).
    #[arg(long, default_value_t = 16)]
    pub concurrency: usize,
    /// CPUs for the server the suite starts (`taskset -c` list, e.g. `0`); default unpinned.
    #[arg(long)]
    pub server_cpus: Option<String>,
    /// CPUs for the generator itself (e.g. `1`); default unpinned.
    #[arg(long)]
    pub client_cpus: Option<String>,
    /// Transports, comma separated.
    #[arg(long, value_delimiter = ',', default_values = ["http", "grpc"])]
    pub transports: Vec<Transport>,
    /// Scenarios, comma separated (default all).
    #[arg(long, value_delimiter = ',')]
    pub scenarios: Vec<Scenario>,
    /// Directory of report.json and report.md.
    #[arg(long, default_value = "target/loadtest")]
    pub out: PathBuf,
    /// Client time-out of one request, ms.
    #[arg(long, default_value_t = 5_000)]
    pub request_timeout_ms: u64,
}

/// The service binary to start: `--server-bin`, else `slopesteer` beside this executable (or
/// beside its directory, for a test binary under `deps/`).
fn server_bin(cfg: &LoadtestConfig) -> Result<PathBuf, String> {
    if let Some(p) = &cfg.server_bin {
        return Ok(p.clone());
    }
    let me = std::env::current_exe().map_err(|e| format!("own executable: {e}"))?;
    let name = format!("slopesteer{}", std::env::consts::EXE_SUFFIX);
    me.ancestors()
        .skip(1)
        .take(2)
        .map(|dir| dir.join(&name))
        .find(|p| p.is_file())
        .ok_or_else(|| {
            format!(
                "no {name} beside {}: build it (`cargo build --release -p slopesteer`) or give --server-bin",
                me.display()
            )
        })
}

/// The server the suite started.
struct OwnServer {
    child: Child,
    addr: SocketAddr,
}

impl OwnServer {
    fn start(cfg: &LoadtestConfig) -> Result<OwnServer, String> {
        let exe = server_bin(cfg)?;
        let mut args: Vec<String> = vec![
            "serve".into(),
            "--listen".into(),
            "127.0.0.1:0".into(),
            "--loadtest-ceiling".into(),
            "--log".into(),
            "warn".into(),
        ];
        if cfg.smoke {
            args.extend(["--workers", "1", "--queue-depth", "2"].map(String::from));
        }
        let mut cmd = match &cfg.server_cpus {
            Some(cpus) => {
                let mut c = Command::new("taskset");
                c.arg("-c").arg(cpus).arg(&exe);
                c
            }
            None => Command::new(&exe),
        };
        let mut child = cmd
            .args(&args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| format!("starting the server: {e}"))?;
        let stderr = child.stderr.take().ok_or("no server stderr")?;
        let (tx, rx) = std::sync::mpsc::channel();
        // Reads the address line, then keeps draining the pipe so the server never blocks on it.
        std::thread::spawn(move || {
            let mut lines = BufReader::new(stderr).lines();
            let mut sent = false;
            for line in lines.by_ref().map_while(Result::ok) {
                if !sent && let Some(rest) = line.split("listening on http://").nth(1) {
                    let addr = rest.split_whitespace().next().unwrap_or("").to_string();
                    let _ = tx.send(addr);
                    sent = true;
                } else if !sent {
                    eprintln!("server: {line}");
                }
            }
        });
        let addr = rx
            .recv_timeout(Duration::from_secs(30))
            .map_err(|_| "the server did not report its address within 30 s".to_string())?
            .parse()
            .map_err(|e| format!("server address: {e}"))?;
        Ok(OwnServer { child, addr })
    }

    fn rss_kb(&self) -> Option<u64> {
        self.status()?.vmrss
    }

    /// The server's peak resident set so far (`VmHWM`), kB.
    fn peak_rss_kb(&self) -> Option<u64> {
        self.status()?.vmhwm
    }

    /// The server's `/proc/PID/status`.
    fn status(&self) -> Option<procfs::process::Status> {
        let pid = i32::try_from(self.child.id()).ok()?;
        procfs::process::Process::new(pid).ok()?.status().ok()
    }

    /// SIGTERM, then up to 30 s for the drain, then SIGKILL.
    fn stop(mut self) {
        let _ = Command::new("kill")
            .arg("-TERM")
            .arg(self.child.id().to_string())
            .status();
        let until = Instant::now() + Duration::from_secs(30);
        while Instant::now() < until {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Every address of `base`'s host is loopback.
async fn is_loopback(base: &str) -> Result<bool, String> {
    let url = reqwest::Url::parse(base).map_err(|e| format!("--target: {e}"))?;
    let host = url.host_str().ok_or("--target has no host")?;
    let port = url.port_or_known_default().unwrap_or(80);
    let host = host.trim_start_matches('[').trim_end_matches(']');
    let addrs: Vec<SocketAddr> = tokio::net::lookup_host((host, port))
        .await
        .map_err(|e| format!("resolving {host}: {e}"))?
        .collect();
    Ok(!addrs.is_empty() && addrs.iter().all(|a| a.ip().is_loopback()))
}

fn machine() -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let n = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!("{n} × {model}")
}

async fn healthy(c: &Clients) -> bool {
    let http = matches!(
        c.http.get(format!("{}/healthz", c.base)).send().await,
        Ok(r) if r.status() == 200
    );
    let mut h = tonic_health::pb::health_client::HealthClient::new(c.grpc[0].clone());
    let grpc = matches!(
        h.check(tonic_health::pb::HealthCheckRequest {
            service: GRPC_SERVICE.into(),
        })
        .await,
        Ok(r) if r.get_ref().status == tonic_health::pb::health_check_response::ServingStatus::Serving as i32
    );
    http && grpc
}

/// How much this machine pauses a busy thread: a 1 s spin that records every gap of more than
/// 5 ms between two clock reads (a shared VM's steal time, the scheduler). These pauses bound
/// what any tail latency measured here can mean.
pub fn machine_pauses(spin: Duration) -> report::Pauses {
    let start = Instant::now();
    let mut last = start;
    let mut p = report::Pauses::default();
    // Bounded by `spin`.
    while last - start < spin {
        let now = Instant::now();
        let gap = now - last;
        if gap > Duration::from_millis(5) {
            p.count += 1;
            p.longest_ms = p.longest_ms.max(gap.as_secs_f64() * 1e3);
            p.total_ms += gap.as_secs_f64() * 1e3;
        }
        last = now;
    }
    p.seconds = spin.as_secs_f64();
    p
}

/// Each CPU's hypervisor steal time so far (`/proc/stat`, the 8th number of a `cpuN` line),
/// in clock ticks; `None` where the file is not there (not Linux).
fn steal_ticks() -> Option<Vec<u64>> {
    parse_steal_ticks(&std::fs::read_to_string("/proc/stat").ok()?)
}

/// The per-CPU steal of a `/proc/stat` text (see [`steal_ticks`]).
fn parse_steal_ticks(stat: &str) -> Option<Vec<u64>> {
    let per_cpu: Vec<u64> = stat
        .lines()
        .filter(|l| l.starts_with("cpu") && !l.starts_with("cpu "))
        .filter_map(|l| l.split_whitespace().nth(8)?.parse().ok())
        .collect();
    (!per_cpu.is_empty()).then_some(per_cpu)
}

/// The most steal of any one CPU between two readings of [`steal_ticks`], ms (a tick is
/// `1 / sysconf(_SC_CLK_TCK)` s, 10 ms on Linux). On a shared VM, steal is the time the host ran
/// something else on a virtual CPU: a tail latency cannot be shorter than such a pause
/// (each HTTP half-rate p99 miss, 5–17 ms, came with 20–30 ms of steal).
fn steal_ms(before: Option<&[u64]>, after: Option<&[u64]>, tick_s: f64) -> Option<f64> {
    let (b, a) = (before?, after?);
    (b.len() == a.len()).then(|| {
        b.iter()
            .zip(a)
            .map(|(b, a)| a.saturating_sub(*b))
            .max()
            .unwrap_or(0) as f64
            * tick_s
            * 1e3
    })
}

/// Seconds per `/proc/stat` tick.
fn clock_tick_s() -> f64 {
    // SAFETY: sysconf takes an integer name and touches no memory of ours.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if hz > 0 { 1.0 / hz as f64 } else { 0.01 }
}

/// Runs the suite; returns the process exit code.
pub fn run(cfg: LoadtestConfig) -> i32 {
    if let Some(cpus) = &cfg.client_cpus {
        // Before any thread exists, so that every thread of the generator inherits it.
        let ok = Command::new("taskset")
            .args(["-a", "-p", "-c", cpus, &std::process::id().to_string()])
            .stdout(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if !ok {
            eprintln!("loadtest: cannot pin the generator to CPUs {cpus} (taskset)");
            return 1;
        }
    }
    // On one CPU (pinned), one thread: the suite, its clients and their connections then share
    // it without cross-thread wake-ups (with a worker thread beside the main thread
    // on one core, the open-loop senders fell hundreds of ms behind their schedule).
    let one_cpu = std::thread::available_parallelism().is_ok_and(|n| n.get() == 1);
    let built = if one_cpu {
        tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
    } else {
        tokio::runtime::Builder::new_multi_thread()
            .enable_all()
            .build()
    };
    let rt = match built {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("loadtest: runtime: {e}");
            return 1;
        }
    };
    let pauses = machine_pauses(Duration::from_secs(1));
    match rt.block_on(suite(&cfg)) {
        Ok(mut report) => {
            report.pauses = pauses;
            println!(
                "machine pauses of a busy thread: {} gaps > 5 ms in {} s, longest {:.1} ms, {:.0} ms in all",
                pauses.count, pauses.seconds, pauses.longest_ms, pauses.total_ms
            );
            println!("{}", report.table());
            for e in &report.external {
                println!("{} by {}: {:.0}/s ({})", e.what, e.tool, e.rate, e.command);
            }
            for t in &report.targets {
                println!(
                    "{}: {:.3} (target {}) {}",
                    t.what,
                    t.value,
                    t.target,
                    if t.met { "met" } else { "not met" }
                );
            }
            if let Err(e) = write_report(&cfg.out, &report) {
                eprintln!("loadtest: {e}");
                return 1;
            }
            println!(
                "report: {} and {}",
                cfg.out.join("report.json").display(),
                cfg.out.join("report.md").display()
            );
            match smoke_failures(&cfg, &report) {
                failures if failures.is_empty() => 0,
                failures => {
                    for f in failures {
                        eprintln!("loadtest: FAILED: {f}");
                    }
                    1
                }
            }
        }
        Err(e) => {
            eprintln!("loadtest: {e}");
            1
        }
    }
}

fn write_report(dir: &PathBuf, r: &Report) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let json = serde_json::to_string_pretty(r).map_err(|e| e.to_string())?;
    std::fs::write(dir.join("report.json"), json).map_err(|e| e.to_string())?;
    std::fs::write(dir.join("report.md"), r.markdown()).map_err(|e| e.to_string())
}

/// The correctness checks (every run reports them; `--smoke` fails on them).
pub fn smoke_failures(cfg: &LoadtestConfig, r: &Report) -> Vec<String> {
    let mut f = Vec::new();
    for row in &r.rows {
        let what = format!("{} over {:?}", row.scenario.name(), row.transport);
        if row.other > 0 {
            f.push(format!(
                "{what}: {} unexpected outcomes, e.g. {:?}",
                row.other, row.other_examples
            ));
        }
        if row.ok == 0 && row.scenario != Scenario::Overload {
            f.push(format!("{what}: no valid answer at all"));
        }
        if cfg.smoke && row.scenario == Scenario::Overload && row.shed == 0 {
            f.push(format!("{what}: nothing shed at 3× capacity"));
        }
    }
    if !r.healthy_after {
        f.push("the server is not healthy after the run".into());
    }
    if !cfg.smoke {
        // A full run reports; only a broken server fails it.
        f.retain(|m| m.contains("not healthy"));
    }
    f
}

async fn suite(cfg: &LoadtestConfig) -> Result<Report, String> {
    let seconds = cfg.seconds.unwrap_or(if cfg.smoke { 0.4 } else { 3.0 });
    if !(seconds > 0.0 && seconds <= 600.0) {
        return Err("--seconds must be in (0, 600]".into());
    }
    let duration = Duration::from_secs_f64(seconds);
    let concurrency = if cfg.smoke {
        cfg.concurrency.min(4)
    } else {
        cfg.concurrency
    }
    .max(1);
    let own = match &cfg.target {
        Some(_) => None,
        None => Some(OwnServer::start(cfg)?),
    };
    let base = match (&cfg.target, &own) {
        (Some(t), _) => t.trim_end_matches('/').to_string(),
        (None, Some(s)) => format!("http://{}", s.addr),
        (None, None) => unreachable!("own server started above"),
    };
    let result = async {
        if !cfg.allow_remote && !is_loopback(&base).await? {
            return Err(format!(
                "--target {base} is not a loopback address; pass --allow-remote to load it"
            ));
        }
        let timeout = Duration::from_millis(cfg.request_timeout_ms);
        let http = reqwest::Client::builder()
            .http1_only()
            .tcp_nodelay(true)
            .pool_max_idle_per_host(concurrency * 2)
            .timeout(timeout)
            .build()
            .map_err(|e| e.to_string())?;
        let mut channels = Vec::new();
        for _ in 0..4 {
            channels.push(scenario::channel(&base, timeout).await?);
        }
        let clients = Clients::new(
            base.clone(),
            http,
            channels,
            cfg.smoke,
            timeout,
            // Idle connections kept: every open-loop sender's (256 under overload); a smaller
            // pool closed and reopened connections on every burst.
            256.max(concurrency * 2),
        )?;
        // Ready (bounded wait), and the ceiling must be there.
        let until = Instant::now() + Duration::from_secs(10);
        while !healthy(&clients).await {
            if Instant::now() > until {
                return Err(format!("{base} is not healthy"));
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        let rss = || own.as_ref().and_then(|s| s.rss_kb());
        let scenarios: Vec<Scenario> = if cfg.scenarios.is_empty() {
            Scenario::ALL.to_vec()
        } else {
            Scenario::ALL
                .iter()
                .copied()
                .filter(|s| cfg.scenarios.contains(s))
                .collect()
        };
        let mut rows = Vec::new();
        for &t in &cfg.transports {
            clients.warm(t).await?;
            let mut rate_of = std::collections::HashMap::new();
            for &s in &scenarios {
                let before = rss();
                let mut steal_before = steal_ticks();
                let call = clients.call(s, t);
                let (stats, clients_n, target): (Stats, Option<usize>, Option<f64>) = match s {
                    Scenario::CachedHalfRate | Scenario::Overload => {
                        let (of, factor) = if s == Scenario::Overload {
                            (Scenario::UncachedSolve, 3.0)
                        } else {
                            (Scenario::CachedSolve, 0.5)
                        };
                        let base_rate = match rate_of.get(&of) {
                            Some(r) => *r,
                            None => {
                                // Measure the capacity it is relative to, briefly.
                                let st = drive::closed(
                                    concurrency,
                                    duration / 2,
                                    cfg.max_requests,
                                    clients.call(of, t),
                                )
                                .await;
                                st.ok as f64 / st.seconds.max(1e-9)
                            }
                        };
                        let rate = (base_rate * factor).max(10.0);
                        // At most 256 requests in flight (connections): more than the server
                        // admits (workers + queue), so that overload has something to shed,
                        // and room for the half rate's bursts (Little: 40 000/s × 2 ms = 80).
                        if t == Transport::Http {
                            // Open the window's connections first, as wrk2 does: otherwise a
                            // backlog of a few ms made hyper open a hundred connections at
                            // once in the measured run, and the storm of connects fed the
                            // backlog (connections went from 22 to 262 within the half-rate
                            // run; its lag p99 was 13–38 ms in three of five runs).
                            drive::closed(
                                256,
                                Duration::from_secs(2),
                                512,
                                clients.call(Scenario::Ceiling, t),
                            )
                            .await;
                        }
                        // Steal of the measured run only, not of the warm-up's.
                        steal_before = steal_ticks();
                        let st = drive::open(rate, duration, cfg.max_requests, 256, call).await;
                        (st, None, Some(rate))
                    }
                    Scenario::SweepStream | Scenario::Batch => {
                        let n = (concurrency / 4).max(1);
                        (
                            drive::closed(n, duration, cfg.max_requests, call).await,
                            Some(n),
                            None,
                        )
                    }
                    _ => (
                        drive::closed(concurrency, duration, cfg.max_requests, call).await,
                        Some(concurrency),
                        None,
                    ),
                };
                let mut row = Row::new(s, t, clients_n, target, &stats, (before, rss()));
                row.steal_ms = steal_ms(
                    steal_before.as_deref(),
                    steal_ticks().as_deref(),
                    clock_tick_s(),
                );
                rate_of.insert(s, row.ok_rate);
                rows.push(row);
            }
        }
        // Ratios to the ceiling of the same transport.
        let ceilings: Vec<(Transport, f64)> = rows
            .iter()
            .filter(|r| r.scenario == Scenario::Ceiling)
            .map(|r| (r.transport, r.ok_rate))
            .collect();
        for r in &mut rows {
            if let Some((_, c)) = ceilings.iter().find(|(t, _)| *t == r.transport)
                && *c > 0.0
            {
                r.ratio_to_ceiling = Some(r.ok_rate / c);
            }
        }
        let healthy_after = healthy(&clients).await;
        // The peak over the scenarios, before wrk and h2load add load of their own.
        // VmHWM misses a peak that the allocator handed back with madvise before it was read
        // (the kernel updates the high-water mark lazily): at least every row's RSS.
        let rows_rss = rows
            .iter()
            .flat_map(|r| [r.rss_kb_before, r.rss_kb_after])
            .flatten()
            .max();
        let server_peak_rss_kb = own
            .as_ref()
            .and_then(|s| s.peak_rss_kb())
            .map(|p| p.max(rows_rss.unwrap_or(0)));
        let whole_suite = cfg.scenarios.is_empty() && !cfg.smoke;
        let solve_us = scenario::solve_time_us(500);
        // The external generators on the same endpoints, same pinning and duration.
        let external = if cfg.smoke {
            Vec::new()
        } else {
            let (base, dir, secs) = (base.clone(), cfg.out.clone(), seconds);
            let (http_body, grpc_msg) = clients.ceiling_requests();
            let (http, grpc) = (
                cfg.transports.contains(&Transport::Http),
                cfg.transports.contains(&Transport::Grpc),
            );
            let _ = std::fs::create_dir_all(&dir);
            tokio::task::spawn_blocking(move || {
                let mut v = Vec::new();
                if http {
                    v.extend(external::wrk(&base, &http_body, concurrency, secs, &dir));
                }
                if grpc {
                    v.extend(external::h2load(&base, &grpc_msg, concurrency, secs, &dir));
                }
                v
            })
            .await
            .unwrap_or_default()
        };
        Ok(Report {
            machine: machine(),
            server: match (&cfg.target, &cfg.server_cpus) {
                (Some(t), _) => format!("external {t}"),
                (None, Some(c)) => format!(
                    "own, taskset -c {c}{}",
                    if cfg.smoke {
                        ", --workers 1 --queue-depth 2"
                    } else {
                        ""
                    }
                ),
                (None, None) => format!(
                    "own, unpinned{}",
                    if cfg.smoke {
                        ", --workers 1 --queue-depth 2"
                    } else {
                        ""
                    }
                ),
            },
            client: cfg
                .client_cpus
                .as_ref()
                .map_or("unpinned".into(), |c| format!("taskset -c {c}")),
            smoke: cfg.smoke,
            targets: {
                let mut t = targets(&rows, solve_us, server_cores(cfg), &external);
                if let (Some(kb), true) = (server_peak_rss_kb, whole_suite) {
                    // Issue 12: the whole suite, the default 64 MiB cache.
                    t.push(Target {
                        what: "server peak RSS over the whole suite (VmHWM, at least every row's RSS), MB (10^6 B)".into(),
                        value: kb as f64 * 1024.0 / 1e6,
                        target: "<= 160".into(),
                        met: kb * 1024 <= 160_000_000,
                    });
                }
                t
            },
            server_peak_rss_kb,
            rows,
            external,
            healthy_after,
            pauses: report::Pauses::default(),
        })
    }
    .await;
    if let Some(s) = own {
        s.stop();
    }
    result
}

/// CPUs the server may use: its `taskset` list, else the machine's.
fn server_cores(cfg: &LoadtestConfig) -> usize {
    let all = std::fs::read_to_string("/proc/cpuinfo")
        .map(|s| s.lines().filter(|l| l.starts_with("processor")).count())
        .unwrap_or(2)
        .max(1);
    let Some(list) = &cfg.server_cpus else {
        return all;
    };
    list.split(',')
        .map(|part| match part.split_once('-') {
            Some((a, b)) => match (a.trim().parse::<usize>(), b.trim().parse::<usize>()) {
                (Ok(a), Ok(b)) if b >= a => b - a + 1,
                _ => 1,
            },
            None => 1,
        })
        .sum::<usize>()
        .max(1)
}

/// Issue 5's targets, from the rows of this run; `solve_us` is the mean in-process solve time
/// of the uncached scenario's problems, measured here.
fn targets(
    rows: &[Row],
    solve_us: f64,
    server_cores: usize,
    external: &[external::External],
) -> Vec<Target> {
    let mut out = Vec::new();
    let find =
        |s: Scenario, t: Transport| rows.iter().find(|r| r.scenario == s && r.transport == t);
    let cores = server_cores as f64;
    // Issue 12: the generator keeps up with wrk / h2load on the ceiling, and uncached solves
    // reach 25 000/s per server core, by the suite and by wrk.
    for e in external {
        let (t, scenario) = match e.what {
            "HTTP ceiling" => (Transport::Http, Scenario::Ceiling),
            "gRPC ceiling" => (Transport::Grpc, Scenario::Ceiling),
            _ => {
                out.push(Target {
                    what: format!("{} per server core by {}, /s", e.what, e.tool),
                    value: e.rate / cores,
                    target: ">= 25000".into(),
                    met: e.rate / cores >= 25_000.0,
                });
                continue;
            }
        };
        if let Some(r) = find(scenario, t) {
            let x = r.ok_rate / e.rate.max(1e-9);
            out.push(Target {
                what: format!("suite / {} on the {} ({:.0}/s)", e.tool, e.what, e.rate),
                value: x,
                target: ">= 0.80".into(),
                met: x >= 0.8,
            });
        }
    }
    for t in [Transport::Http, Transport::Grpc] {
        if let Some(r) = find(Scenario::UncachedSolve, t) {
            let per_core = r.ok_rate / cores;
            out.push(Target {
                what: format!("{t:?} uncached solve per server core by the suite, /s"),
                value: per_core,
                target: ">= 25000".into(),
                met: per_core >= 25_000.0,
            });
        }
    }
    for t in [Transport::Http, Transport::Grpc] {
        if let Some(r) = find(Scenario::UncachedSolve, t) {
            let bound = cores * 1e6 / solve_us.max(1e-3);
            out.push(Target {
                what: format!(
                    "{t:?} uncached solve rate / {cores} cores of pure solving ({bound:.0}/s at {solve_us:.1} µs a solve)"
                ),
                value: r.ok_rate / bound,
                target: "close to 1 (informational)".into(),
                met: r.ok_rate / bound >= 0.5,
            });
        }
        if let Some(r) = find(Scenario::CachedSolve, t)
            && let Some(x) = r.ratio_to_ceiling
        {
            out.push(Target {
                what: format!("{t:?} cached solve rate / ceiling rate"),
                value: x,
                target: ">= 0.60".into(),
                met: x >= 0.6,
            });
        }
        if let Some(r) = find(Scenario::CachedHalfRate, t)
            && let Some(l) = r.latency_us
        {
            // From the due time (open loop, no coordinated omission).
            let ms = l.p99 as f64 / 1000.0;
            out.push(Target {
                what: format!("{t:?} cached solve p99 at half the maximum rate, ms"),
                value: ms,
                target: "<= 2".into(),
                met: ms <= 2.0,
            });
        }
        if let Some(r) = find(Scenario::Overload, t) {
            // From the actual send: under overload the generator shares the cores and lags
            // its schedule (reported apart as the lag); the server's handling is this.
            let ms = r.sent_latency_us.map_or(0.0, |l| l.p99 as f64 / 1000.0);
            out.push(Target {
                what: format!("{t:?} accepted p99 under 3× overload (from send), ms"),
                value: ms,
                target: "< 50".into(),
                met: ms < 50.0 && r.other == 0,
            });
            if let (Some(a), Some(b)) = (r.rss_kb_before, r.rss_kb_after) {
                let growth = b as f64 / a.max(1) as f64;
                out.push(Target {
                    what: format!("{t:?} server RSS after / before overload"),
                    value: growth,
                    target: "bounded (< 2)".into(),
                    met: growth < 2.0,
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const STAT: &str = "cpu  100 0 50 900 0 0 7 30 0 0
cpu0 50 0 25 450 0 0 3 10 0 0
cpu1 50 0 25 450 0 0 4 20 0 0
intr 12345
ctxt 678
";

    #[test]
    fn steal_is_read_per_cpu_without_the_total_line() {
        assert_eq!(parse_steal_ticks(STAT), Some(vec![10, 20]));
        assert_eq!(parse_steal_ticks("intr 1\n"), None);
    }

    #[test]
    fn steal_ms_is_the_largest_per_cpu_increase() {
        let later = STAT
            .replace("cpu0 50 0 25 450 0 0 3 10", "cpu0 60 0 25 450 0 0 3 11")
            .replace("cpu1 50 0 25 450 0 0 4 20", "cpu1 60 0 25 450 0 0 4 23");
        let (b, a) = (parse_steal_ticks(STAT), parse_steal_ticks(&later));
        // cpu1: 3 ticks of 10 ms, more than cpu0's one.
        let ms = steal_ms(b.as_deref(), a.as_deref(), 0.01).unwrap();
        assert!((ms - 30.0).abs() < 1e-9, "{ms}");
        assert_eq!(steal_ms(b.as_deref(), b.as_deref(), 0.01), Some(0.0));
        // CPUs came or went between the readings, or no readings: no figure.
        assert_eq!(steal_ms(b.as_deref(), Some(&[1, 2, 3][..]), 0.01), None);
        assert_eq!(steal_ms(None, a.as_deref(), 0.01), None);
    }

    #[test]
    fn this_machine_has_a_clock_tick_and_a_steal_reading() {
        let tick = clock_tick_s();
        assert!(tick > 0.0 && tick <= 0.1, "{tick}");
        #[cfg(target_os = "linux")]
        {
            let n = steal_ticks().expect("/proc/stat on Linux").len();
            assert!(n >= 1);
        }
    }
}
