//! The load-test report: one row per scenario and transport, printed as a table and written as
//! JSON (`report.json`) and a markdown summary (`report.md`).

use serde::Serialize;

use super::drive::Stats;
use super::scenario::{Scenario, Transport};

/// Latency percentiles, µs.
#[derive(Debug, Clone, Copy, Serialize, Default)]
pub struct Percentiles {
    /// Median.
    pub p50: u64,
    /// 90th.
    pub p90: u64,
    /// 99th.
    pub p99: u64,
    /// Largest.
    pub max: u64,
}

fn percentiles(h: &hdrhistogram::Histogram<u64>) -> Option<Percentiles> {
    (!h.is_empty()).then(|| Percentiles {
        p50: h.value_at_quantile(0.50),
        p90: h.value_at_quantile(0.90),
        p99: h.value_at_quantile(0.99),
        max: h.max(),
    })
}

/// One scenario on one transport.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// Scenario.
    pub scenario: Scenario,
    /// Transport.
    pub transport: Transport,
    /// `closed` (N clients) or `open` (fixed arrival rate).
    pub mode: &'static str,
    /// Closed loop: concurrent clients.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clients: Option<usize>,
    /// Open loop: arrival rate asked, requests/s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target_rate: Option<f64>,
    /// Wall time, s.
    pub seconds: f64,
    /// Requests answered.
    pub requests: u64,
    /// Valid answers.
    pub ok: u64,
    /// Shed (503 + retry-after / RESOURCE_EXHAUSTED).
    pub shed: u64,
    /// Deadline exceeded.
    pub deadline: u64,
    /// Anything else (unexpected).
    pub other: u64,
    /// Valid answers per second.
    pub ok_rate: f64,
    /// `ok_rate` over the ceiling's on the same transport in this run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ratio_to_ceiling: Option<f64>,
    /// Latency of valid answers, µs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub latency_us: Option<Percentiles>,
    /// Latency of shed answers, µs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shed_latency_us: Option<Percentiles>,
    /// Open loop: latency of valid answers from their actual send, µs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sent_latency_us: Option<Percentiles>,
    /// Open loop: generator lag (send time − due time), µs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub generator_lag_us: Option<Percentiles>,
    /// Server RSS before, kB (when the suite started the server).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rss_kb_before: Option<u64>,
    /// Server RSS after, kB.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rss_kb_after: Option<u64>,
    /// Hypervisor steal during the scenario, the most of any one CPU, ms (`/proc/stat`, 10 ms
    /// steps): time a shared VM's host took the CPU away, which no tail latency can beat.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steal_ms: Option<f64>,
    /// The first unexpected outcomes.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub other_examples: Vec<String>,
}

impl Row {
    /// A row from a run's statistics.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        scenario: Scenario,
        transport: Transport,
        clients: Option<usize>,
        target_rate: Option<f64>,
        s: &Stats,
        rss: (Option<u64>, Option<u64>),
    ) -> Row {
        Row {
            scenario,
            transport,
            mode: if target_rate.is_some() {
                "open"
            } else {
                "closed"
            },
            clients,
            target_rate,
            seconds: s.seconds,
            requests: s.answered(),
            ok: s.ok,
            shed: s.shed,
            deadline: s.deadline,
            other: s.other,
            ok_rate: s.ok as f64 / s.seconds.max(1e-9),
            ratio_to_ceiling: None,
            latency_us: percentiles(&s.ok_us),
            shed_latency_us: percentiles(&s.shed_us),
            sent_latency_us: percentiles(&s.ok_sent_us),
            generator_lag_us: percentiles(&s.lag_us),
            rss_kb_before: rss.0,
            rss_kb_after: rss.1,
            steal_ms: None,
            other_examples: s.other_examples.clone(),
        }
    }
}

/// A target of the suite and whether this run met it (figures, not assertions).
#[derive(Debug, Clone, Serialize)]
pub struct Target {
    /// What is compared.
    pub what: String,
    /// The figure of this run.
    pub value: f64,
    /// The target.
    pub target: String,
    /// Met.
    pub met: bool,
}

/// Pauses of a busy thread on this machine, measured before the run.
#[derive(Debug, Clone, Copy, Serialize, Default)]
pub struct Pauses {
    /// Spin time, s.
    pub seconds: f64,
    /// Gaps longer than 5 ms.
    pub count: u64,
    /// Longest gap, ms.
    pub longest_ms: f64,
    /// Sum of the gaps, ms.
    pub total_ms: f64,
}

/// The whole report.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Machine: CPU model and count.
    pub machine: String,
    /// Server placement (`taskset` CPUs or `unpinned`) and arguments.
    pub server: String,
    /// Generator placement.
    pub client: String,
    /// Smoke run (correctness only).
    pub smoke: bool,
    /// Rows in run order.
    pub rows: Vec<Row>,
    /// Targets.
    pub targets: Vec<Target>,
    /// wrk / h2load on the same endpoints, when installed (not in smoke runs).
    pub external: Vec<super::external::External>,
    /// `/healthz` and gRPC health after the run.
    pub healthy_after: bool,
    /// The server's peak resident set over the scenarios (`VmHWM`, read before wrk and
    /// h2load run), kB; when the suite started the server.
    pub server_peak_rss_kb: Option<u64>,
    /// Machine pauses (see [`super::machine_pauses`]).
    pub pauses: Pauses,
}

fn p(x: Option<Percentiles>, f: impl Fn(Percentiles) -> u64) -> String {
    x.map_or("-".into(), |v| format!("{:.2}", f(v) as f64 / 1000.0))
}

impl Report {
    /// The table (markdown, also printed).
    pub fn table(&self) -> String {
        let mut s = String::from(
            "| scenario | transport | mode | ok/s | × ceiling | p50 ms | p90 ms | p99 ms | max ms | p99 from send ms | lag p99 ms | ok | shed | deadline | other | RSS kB before→after | steal ms |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        );
        for r in &self.rows {
            let mode = match (r.clients, r.target_rate) {
                (_, Some(rate)) => format!("open {rate:.0}/s"),
                (Some(c), None) => format!("closed ×{c}"),
                _ => r.mode.into(),
            };
            s.push_str(&format!(
                "| {} | {:?} | {} | {:.0} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
                r.scenario.name(),
                r.transport,
                mode,
                r.ok_rate,
                r.ratio_to_ceiling.map_or("-".into(), |x| format!("{x:.2}")),
                p(r.latency_us, |v| v.p50),
                p(r.latency_us, |v| v.p90),
                p(r.latency_us, |v| v.p99),
                p(r.latency_us, |v| v.max),
                p(r.sent_latency_us, |v| v.p99),
                p(r.generator_lag_us, |v| v.p99),
                r.ok,
                r.shed,
                r.deadline,
                r.other,
                match (r.rss_kb_before, r.rss_kb_after) {
                    (Some(a), Some(b)) => format!("{a}→{b}"),
                    _ => "-".into(),
                },
                r.steal_ms.map_or("-".into(), |ms| format!("{ms:.0}")),
            ));
        }
        s
    }

    /// The markdown summary.
    pub fn markdown(&self) -> String {
        let mut s = format!(
            "# slopesteer load test{}\n\nMachine: {}. Server: {}. Generator: {}.\nA busy thread on this machine was paused {} times for more than 5 ms in {} s (longest {:.1} ms): tail latencies below that are not measurable here.\n\n",
            if self.smoke { " (smoke)" } else { "" },
            self.machine,
            self.server,
            self.client,
            self.pauses.count,
            self.pauses.seconds,
            self.pauses.longest_ms
        );
        s.push_str(&self.table());
        s.push_str("\nsteal ms: the most time the hypervisor took any one CPU away during the row (`/proc/stat`, 10 ms steps); a p99 of a row with steal is bounded below by it.\n");
        s.push_str("\nTargets (figures of this run, not assertions):\n\n");
        for t in &self.targets {
            s.push_str(&format!(
                "- {}: {:.3} (target {}) — {}\n",
                t.what,
                t.value,
                t.target,
                if t.met { "met" } else { "not met" }
            ));
        }
        if let Some(kb) = self.server_peak_rss_kb {
            s.push_str(&format!(
                "\nServer peak RSS over the scenarios (VmHWM): {:.1} MB (10^6 B).\n",
                kb as f64 * 1024.0 / 1e6
            ));
        }
        s.push_str(&format!(
            "\nServer healthy after the run: {}.\n",
            self.healthy_after
        ));
        s
    }
}
