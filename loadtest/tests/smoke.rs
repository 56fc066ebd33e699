//! The load-test suite's smoke run, black box: the real binary starts its own server
//! on a loopback port, drives every scenario over HTTP and gRPC for a moment, checks every
//! answer, and exits 0 only when nothing unexpected happened (asserts no timing).

use std::process::Command;

#[test]
fn loadtest_smoke_passes_and_writes_its_report() {
    let out = std::env::temp_dir().join(format!("slopesteer-loadtest-{}", std::process::id()));
    let status = Command::new(env!("CARGO_BIN_EXE_slopesteer-loadtest"))
        .args(["--smoke", "--out"])
        .arg(&out)
        .status()
        .expect("the binary runs");
    assert!(status.success(), "loadtest --smoke failed: {status}");
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).expect("report.json"))
            .expect("JSON report");
    let _ = std::fs::remove_dir_all(&out);
    let rows = report["rows"].as_array().expect("rows");
    assert_eq!(rows.len(), 16, "8 scenarios × 2 transports");
    for r in rows {
        assert_eq!(r["other"], 0, "{r}");
    }
    // Overload was shed, not dropped: every sent request got an answer.
    for r in rows.iter().filter(|r| r["scenario"] == "overload") {
        assert!(r["shed"].as_u64().unwrap() > 0, "{r}");
    }
    assert_eq!(report["healthy_after"], true);
    // The server's peak RSS is read (its own server): at least the largest RSS of any row.
    let peak = report["server_peak_rss_kb"]
        .as_u64()
        .expect("peak RSS read");
    let largest = rows
        .iter()
        .filter_map(|r| r["rss_kb_after"].as_u64())
        .max()
        .expect("rows have RSS");
    assert!(peak >= largest, "peak {peak} kB below a row's {largest} kB");
    // Every row says how much the hypervisor stole during it (Linux: /proc/stat), in whole
    // clock ticks of 10 ms, and no more than the row lasted.
    if cfg!(target_os = "linux") {
        for r in rows {
            let ms = r["steal_ms"]
                .as_f64()
                .unwrap_or_else(|| panic!("steal_ms: {r}"));
            let seconds = r["seconds"].as_f64().expect("seconds");
            assert!(ms >= 0.0 && ms <= seconds * 1e3 + 10.0, "{r}");
            assert!((ms / 10.0 - (ms / 10.0).round()).abs() < 1e-6, "{r}");
        }
    }
}
