//! The external generators the suite checks itself against: `wrk` (HTTP/1.1) and
//! `h2load` (HTTP/2, here gRPC over h2c), run with the suite's own pinning (children inherit
//! its CPU affinity), the same connections and the same duration, when they are installed
//! (Debian `wrk`, `nghttp2-client`). Their rates say whether the suite's ratios measure the
//! server or the generator.

use std::process::{Command, Stdio};
use std::time::Duration;

use bytes::Bytes;

/// One external measurement.
#[derive(Debug, Clone, serde::Serialize)]
pub struct External {
    /// `wrk` or `h2load`.
    pub tool: &'static str,
    /// What was loaded (`HTTP ceiling`, `HTTP uncached solve`, `gRPC ceiling`).
    pub what: &'static str,
    /// The tool's command line.
    pub command: String,
    /// Requests per second the tool reached (2xx answers).
    pub rate: f64,
}

fn installed(tool: &str) -> bool {
    Command::new(tool)
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok()
}

/// Runs a command bounded in time; its standard output, if it ended well.
fn run(cmd: &mut Command, limit: Duration) -> Option<String> {
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .ok()?;
    let until = std::time::Instant::now() + limit;
    loop {
        match child.try_wait() {
            Ok(Some(_)) => break,
            Ok(None) if std::time::Instant::now() < until => {
                std::thread::sleep(Duration::from_millis(50))
            }
            _ => {
                let _ = child.kill();
                let _ = child.wait();
                return None;
            }
        }
    }
    let out = child.wait_with_output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).into_owned())
}

/// `Requests/sec:` of wrk's report, when no request failed (non-2xx or socket errors).
pub fn parse_wrk(out: &str) -> Option<f64> {
    if out.contains("Non-2xx") || out.contains("Socket errors") {
        return None;
    }
    out.lines()
        .find_map(|l| l.trim().strip_prefix("Requests/sec:"))
        .and_then(|v| v.trim().parse().ok())
}

/// The `req/s` of h2load's `finished in …` line, when every request succeeded with 2xx.
pub fn parse_h2load(out: &str) -> Option<f64> {
    let ok = out
        .lines()
        .any(|l| l.trim_start().starts_with("status codes:") && l.contains(" 0 3xx, 0 4xx, 0 5xx"))
        && out
            .lines()
            .any(|l| l.trim_start().starts_with("requests:") && l.contains(" 0 failed, 0 errored"));
    if !ok {
        return None;
    }
    let line = out.lines().find(|l| l.starts_with("finished in"))?;
    let rate = line.split(", ").nth(1)?.strip_suffix(" req/s")?;
    rate.trim().parse().ok()
}

/// A Lua string literal.
fn lua_string(s: &[u8]) -> String {
    let mut out = String::from("\"");
    for &b in s {
        match b {
            b'"' => out.push_str("\\\""),
            b'\\' => out.push_str("\\\\"),
            0x20..=0x7e => out.push(b as char),
            _ => out.push_str(&format!("\\{b}")),
        }
    }
    out.push('"');
    out
}

/// wrk on the HTTP ceiling with `body` (the suite's first hot request) and on `/v1/solve`
/// with a new problem per request (slopes on a 0.0001° lattice offset by 0.00005°, so never one
/// the suite asks), `clients` connections for `seconds`; scripts go to `dir`.
pub fn wrk(
    base: &str,
    body: &Bytes,
    clients: usize,
    seconds: f64,
    dir: &std::path::Path,
) -> Vec<External> {
    if !installed("wrk") {
        return Vec::new();
    }
    let fixed = format!(
        "wrk.method = \"POST\"\nwrk.headers[\"content-type\"] = \"application/json\"\nwrk.body = {}\n",
        lua_string(body)
    );
    let unique = r#"-- a new problem per request; the clock offsets runs against one server
local n = (os.time() * 200000) % 600000000
wrk.method = "POST"
wrk.headers["content-type"] = "application/json"
request = function()
  n = n + 1
  local slope = 2.00005 + (n % 180000) * 0.0001
  local heading = (math.floor(n / 180000) % 3600) * 0.1
  local body = string.format('{"vehicle":{"preset":"bv206_class"},"terrain":{"slope_deg":%.5f,"soil":{"preset":"dry_sand"}},"operating_point":{"heading_deg":%.1f,"articulation_deg":20},"model":{"preset":"paper"}}', slope, heading)
  return wrk.format(nil, nil, nil, body)
end
"#;
    let mut out = Vec::new();
    let secs = seconds.ceil().max(1.0) as u64;
    for (what, path, script, name) in [
        (
            "HTTP ceiling",
            "/v1/ceiling",
            fixed.as_str(),
            "wrk_ceiling.lua",
        ),
        (
            "HTTP uncached solve",
            "/v1/solve",
            unique,
            "wrk_uncached.lua",
        ),
    ] {
        let file = dir.join(name);
        if std::fs::write(&file, script).is_err() {
            continue;
        }
        let args = [
            "-t1".to_string(),
            format!("-c{clients}"),
            format!("-d{secs}s"),
            "-s".into(),
            file.display().to_string(),
            format!("{base}{path}"),
        ];
        let text = run(
            Command::new("wrk").args(&args),
            Duration::from_secs(secs + 20),
        );
        if let Some(rate) = text.as_deref().and_then(parse_wrk) {
            out.push(External {
                tool: "wrk",
                what,
                command: format!("wrk {}", args.join(" ")),
                rate,
            });
        }
    }
    out
}

/// h2load on the gRPC ceiling: `message` (a protobuf SolveRequest) in gRPC framing, 4
/// connections of `clients / 4` streams each (the suite's 4 channels), for `seconds`.
pub fn h2load(
    base: &str,
    message: &[u8],
    clients: usize,
    seconds: f64,
    dir: &std::path::Path,
) -> Vec<External> {
    if !installed("h2load") {
        return Vec::new();
    }
    let mut framed = vec![0u8];
    framed.extend_from_slice(&(message.len() as u32).to_be_bytes());
    framed.extend_from_slice(message);
    let file = dir.join("h2load_ceiling.bin");
    if std::fs::write(&file, &framed).is_err() {
        return Vec::new();
    }
    let secs = seconds.ceil().max(1.0) as u64;
    let args = [
        "-c4".to_string(),
        format!("-m{}", (clients / 4).max(1)),
        format!("-D{secs}"),
        "-d".into(),
        file.display().to_string(),
        "-H".into(),
        "content-type: application/grpc".into(),
        "-H".into(),
        "te: trailers".into(),
        format!("{base}/slopesteer.v1.Ceiling/Solve"),
    ];
    let text = run(
        Command::new("h2load").args(&args),
        Duration::from_secs(secs + 20),
    );
    text.as_deref()
        .and_then(parse_h2load)
        .map(|rate| External {
            tool: "h2load",
            what: "gRPC ceiling",
            command: format!("h2load {}", args.join(" ")),
            rate,
        })
        .into_iter()
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reports_of_the_tools_are_read_and_failures_refused() {
        let wrk = "Running 3s test @ http://127.0.0.1:1/v1/ceiling\n  1 threads and 16 connections\n\
                   Requests/sec:  82147.66\nTransfer/sec:    560.47MB\n";
        assert_eq!(parse_wrk(wrk), Some(82147.66));
        assert_eq!(
            parse_wrk(&format!("{wrk}  Non-2xx or 3xx responses: 5\n")),
            None
        );
        let h2 = "finished in 3.00s, 41234.50 req/s, 300.12MB/s\n\
                  requests: 123703 total, 123703 started, 123703 done, 123703 succeeded, 0 failed, 0 errored, 0 timeout\n\
                  status codes: 123703 2xx, 0 3xx, 0 4xx, 0 5xx\n";
        assert_eq!(parse_h2load(h2), Some(41234.5));
        assert_eq!(parse_h2load(&h2.replace(" 0 5xx", " 3 5xx")), None);
        assert_eq!(lua_string(b"{\"a\":\"b\\\"}"), r#""{\"a\":\"b\\\"}""#);
    }
}
