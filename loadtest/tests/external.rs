//! The suite's check of its own generator against wrk and h2load, black box: the
//! real binary starts its own server, runs the ceiling and the uncached solves on both
//! transports for a second, then wrk (HTTP ceiling and uncached solves) and h2load (gRPC
//! ceiling) with the same connections and duration, and writes their rates beside its own.
//! Ignored by a plain `cargo test` (it needs Debian's `wrk` and `nghttp2-client`, which
//! `.ci/run` installs); asserts no timing, only that both measurements exist and the targets
//! that compare them are reported.

use std::process::Command;

#[test]
#[ignore = "needs wrk and h2load (Debian wrk, nghttp2-client); .ci/run installs them"]
fn the_suite_measures_wrk_and_h2load_beside_itself() {
    let out = std::env::temp_dir().join(format!("slopesteer-loadtest-ext-{}", std::process::id()));
    let status = Command::new(env!("CARGO_BIN_EXE_slopesteer-loadtest"))
        .args([
            "--scenarios",
            "ceiling,uncached_solve",
            "--seconds",
            "1",
            "--out",
        ])
        .arg(&out)
        .status()
        .expect("the binary runs");
    // Exit 0 or 1 (1: a timing target not met on this machine); anything else is a failure.
    assert!(
        matches!(status.code(), Some(0 | 1)),
        "loadtest failed: {status}"
    );
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).expect("report.json"))
            .expect("JSON report");
    let _ = std::fs::remove_dir_all(&out);
    let external = report["external"]
        .as_array()
        .expect("external measurements");
    for (tool, what) in [
        ("wrk", "HTTP ceiling"),
        ("wrk", "HTTP uncached solve"),
        ("h2load", "gRPC ceiling"),
    ] {
        let e = external
            .iter()
            .find(|e| e["tool"] == tool && e["what"] == what)
            .unwrap_or_else(|| panic!("{tool} on the {what} in {external:?}"));
        assert!(e["rate"].as_f64().unwrap() > 0.0, "{e}");
    }
    let targets = report["targets"].as_array().expect("targets");
    for what in [
        "suite / wrk on the HTTP ceiling",
        "suite / h2load on the gRPC ceiling",
    ] {
        let t = targets
            .iter()
            .find(|t| t["what"].as_str().unwrap().starts_with(what))
            .unwrap_or_else(|| panic!("{what} in {targets:?}"));
        assert!(t["value"].as_f64().unwrap() > 0.0, "{t}");
    }
    for r in report["rows"].as_array().expect("rows") {
        assert_eq!(r["other"], 0, "{r}");
    }
}
