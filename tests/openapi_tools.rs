//! The OpenAPI document against tools we did not write:
//! - `openapi-spec-validator` checks it against the OpenAPI 3.1 meta-schema;
//! - `openapi-python-client` generates a Python client from it, which then calls `/v1/solve`
//!   (a good and a bad request) and the preset route on the real server; what the typed client
//!   parsed equals the service's own HTTP answer;
//! - `schemathesis` sends schema-derived positive and negative inputs to every operation and
//!   finds no 5xx, no answer that breaks its declared schema, status or content type, no
//!   schema-violating request accepted and no schema-valid request refused (its hooks,
//!   `tests/openapi/schemathesis_hooks.py`, keep positive cases within the rules the schema
//!   states in words: between a vehicle's fields, a DEM that is a grid, a route on its DEM).
//!
//! The tools come from PyPI. These tests are `#[ignore]`d so that a plain `cargo test` runs on
//! a machine without them (listed as ignored, never passed by skipping); `.ci/run` installs
//! pinned versions into a virtualenv and runs them with `--ignored`, with `SLOPESTEER_PYTOOLS`
//! naming its `bin` folder, where a missing tool is a failure. Everything stays on loopback.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::server::{post, spawn};
use serde_json::Value;
use slopesteer::api::openapi::{document, example};

fn temp(name: &str) -> common::TempDir {
    common::temp("openapi", name)
}

/// The tool `name` from `$SLOPESTEER_PYTOOLS`, else from `PATH`.
fn tool(name: &str) -> PathBuf {
    match std::env::var_os("SLOPESTEER_PYTOOLS") {
        Some(dir) => Path::new(&dir).join(name),
        None => PathBuf::from(name),
    }
}

/// Runs a command to completion within `limit` (killed beyond it), capturing its output.
fn run(mut cmd: Command, limit: Duration) -> Output {
    let what = format!("{cmd:?}");
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{what}: {e} (the Python tools come from PyPI; see .ci/run)"));
    let start = Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            return child.wait_with_output().expect("output");
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let out = child.wait_with_output().expect("output");
            panic!(
                "{what} ran longer than {limit:?}:\n{}\n{}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn assert_success(out: &Output, what: &str) {
    assert!(
        out.status.success(),
        "{what} failed ({}):\n{}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn write_document(dir: &Path) -> PathBuf {
    let path = dir.join("openapi.json");
    std::fs::write(
        &path,
        serde_json::to_vec_pretty(document()).expect("serialises"),
    )
    .expect("write");
    path
}

#[test]
#[ignore = "needs openapi-spec-validator from PyPI (.ci/run installs it)"]
fn the_document_validates_against_the_openapi_3_1_meta_schema() {
    let dir = temp("validator");
    let doc = write_document(&dir.0);
    let mut cmd = Command::new(tool("openapi-spec-validator"));
    cmd.arg(&doc);
    let out = run(cmd, Duration::from_secs(120));
    assert_success(&out, "openapi-spec-validator");
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("OK"),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    // The validator can fail: a document whose operation has no `responses` is refused.
    let mut broken = document().clone();
    broken["paths"]["/v1/solve"]["post"]["responses"] = "none".into();
    std::fs::write(&doc, serde_json::to_vec(&broken).expect("serialises")).expect("write");
    let mut cmd = Command::new(tool("openapi-spec-validator"));
    cmd.arg(&doc);
    let out = run(cmd, Duration::from_secs(120));
    assert!(!out.status.success(), "a broken $ref passed the validator");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs openapi-python-client from PyPI (.ci/run installs it)"]
async fn a_generated_python_client_calls_solve() {
    let dir = temp("client");
    let doc = write_document(&dir.0);
    let out_dir = dir.0.join("generated");
    std::fs::create_dir_all(&out_dir).expect("dir");
    let mut cmd = Command::new(tool("openapi-python-client"));
    cmd.args(["generate", "--meta", "none", "--overwrite", "--path"])
        .arg(&doc)
        .arg("--output-path")
        .arg(out_dir.join("slopesteer_client"));
    // The generator formats its output with ruff, which the same virtualenv provides.
    if let Some(bin) = std::env::var_os("SLOPESTEER_PYTOOLS") {
        let path = std::env::var_os("PATH").unwrap_or_default();
        let mut paths = vec![PathBuf::from(bin)];
        paths.extend(std::env::split_paths(&path));
        cmd.env("PATH", std::env::join_paths(paths).expect("PATH"));
    }
    let out = tokio::task::spawn_blocking(move || run(cmd, Duration::from_secs(300)))
        .await
        .expect("joins");
    assert_success(&out, "openapi-python-client generate");
    let generated =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert!(
        !generated.contains("Warning"),
        "the generator skipped parts of the document:\n{generated}"
    );

    let s = spawn(|_| {}).await;
    let body = example("/v1/solve").expect("example");
    let example_file = dir.0.join("solve_request.json");
    std::fs::write(&example_file, serde_json::to_vec(&body).expect("json")).expect("write");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/openapi/client_check.py");
    let mut cmd = Command::new(tool("python3"));
    cmd.arg(script)
        .arg(&out_dir)
        .arg(format!("http://{}", s.addr))
        .arg(&example_file);
    let out = tokio::task::spawn_blocking(move || run(cmd, Duration::from_secs(120)))
        .await
        .expect("joins");
    assert_success(&out, "the generated client");
    let parsed: Value = serde_json::from_slice(&out.stdout).expect("the script prints JSON");

    let direct: Value = post(&s, "/v1/solve", &body)
        .await
        .json()
        .await
        .expect("JSON");
    assert_eq!(parsed["status"], direct["status"]);
    assert_eq!(parsed["feasible"], direct["feasible"]);
    assert_eq!(
        parsed["steering_moment_n_m"],
        direct["vehicle"]["steering_moment_n_m"]
    );
    assert_eq!(parsed["iterations"], direct["solver"]["iterations"]);
    let tracks = direct["tracks"].as_array().expect("tracks");
    assert_eq!(tracks.len(), 4);
    for (i, t) in tracks.iter().enumerate() {
        assert_eq!(
            parsed["tractive_force_n"][i], t["tractive_force_n"],
            "track {i}"
        );
        assert_eq!(parsed["track_names"][i], t["track"], "track {i}");
    }
    assert_eq!(parsed["bad_status"], 400);
    assert_eq!(parsed["bad_error"], "invalid_argument");
    assert_eq!(parsed["bad_field"], "terrain.slope_deg");
    assert_eq!(parsed["preset_status"], 200);
    assert_eq!(parsed["missing_status"], 404);
    s.shutdown();
}

/// A 5 × 5 float32 GeoTIFF of 10 m cells on a 5° plane, and its extent as the hooks read it
/// (`x_west,x_east,y_south,y_north`).
fn small_dem() -> (Vec<u8>, String) {
    use slopesteer::terrain::{geotiff_out, grid};
    let g = grid::Grid {
        rows: 5,
        cols: 5,
        cell_size: [10.0, 10.0],
        origin: [431_000.0, 5_251_000.0],
        crs: Some("EPSG:32633".into()),
        units: grid::Units::Metres,
        elevation: Vec::new(),
    };
    let rise = 5f32.to_radians().tan() * 10.0;
    let band = vec![(0..25).map(|i| 100.0 + rise * (i / 5) as f32).collect()];
    let tiff = geotiff_out::encode(&g, geotiff_out::Bands::F32(&band), None).expect("encodes");
    let [x0, x1, y0, y1] = g.extent();
    (tiff, format!("{x0},{x1},{y0},{y1}"))
}

/// schemathesis' configuration: 504 is the request deadline answering, a declared outcome (a
/// valid request too heavy for the 10 s default: a 72 × 31 cost layer with FJH and DIFF takes
/// about 13 s on one core), not a fault. 500 (a bug) and 503 stay failures, and the test also
/// reads them from the server's own request counters.
const SCHEMATHESIS_TOML: &str = r#"
[checks.not_a_server_error]
expected-statuses = ["2xx", "3xx", "4xx", "504"]
"#;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs schemathesis from PyPI (.ci/run installs it)"]
async fn schemathesis_finds_no_server_error_and_no_schema_breach() {
    let s = spawn(|_| {}).await;
    let dir = temp("schemathesis");
    std::fs::write(dir.0.join("schemathesis.toml"), SCHEMATHESIS_TOML).expect("write");
    // The DEM the hooks put into positive multipart cases: 5 × 5 cells of 10 m on a 5° plane.
    let (grid, extent) = small_dem();
    let dem = dir.0.join("dem.tif");
    std::fs::write(&dem, grid).expect("write");
    // Two runs: every phase (the schema's examples, its boundaries, fuzzing) with the checks of
    // answers and of schema-violating requests; then fuzzing (where the hooks keep positive
    // cases within the rules the schema states in words) with the check that no schema-valid
    // request is refused.
    for (phases, checks) in [
        (
            "examples,coverage,fuzzing,stateful",
            "not_a_server_error,response_schema_conformance,content_type_conformance,\
             status_code_conformance,negative_data_rejection",
        ),
        ("fuzzing", "not_a_server_error,positive_data_acceptance"),
    ] {
        let mut cmd = Command::new(tool("schemathesis"));
        cmd.current_dir(&dir.0)
            .env(
                "SCHEMATHESIS_HOOKS",
                Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/openapi/schemathesis_hooks.py"),
            )
            .env("SLOPESTEER_BASE_URL", format!("http://{}", s.addr))
            .env("SLOPESTEER_DEM_TIFF", &dem)
            .env("SLOPESTEER_DEM_EXTENT", &extent)
            .arg("run")
            .arg(format!("http://{}/openapi.json", s.addr))
            .args([
                "--phases",
                phases,
                "--checks",
                checks,
                "--max-examples",
                "25",
                "--seed",
                "14",
                "--workers",
                "1",
                "--request-timeout",
                "30",
                "--generation-database",
                "none",
                "--no-color",
            ]);
        let out = tokio::task::spawn_blocking(move || run(cmd, Duration::from_secs(900)))
            .await
            .expect("joins");
        assert_success(&out, &format!("schemathesis ({checks})"));
        let text = String::from_utf8_lossy(&out.stdout);
        println!("{text}");
        eprintln!(
            "{}",
            text.lines()
                .filter(|l| l.contains("passed") || l.contains(" in "))
                .collect::<Vec<_>>()
                .join("\n")
        );
        // It did test every operation (a run that reached nothing would also exit 0).
        assert!(
            text.contains("Tested: 12"),
            "schemathesis did not test all 12 operations:\n{text}"
        );
    }
    // The server's own counters: many requests, every one answered, none with 500 or 503.
    let metrics = reqwest::get(format!("http://{}/metrics", s.addr))
        .await
        .expect("metrics")
        .text()
        .await
        .expect("text");
    let mut answered = 0u64;
    for line in metrics
        .lines()
        .filter(|l| l.starts_with("slopesteer_requests_total{transport=\"http\""))
    {
        let n: u64 = line
            .rsplit(' ')
            .next()
            .and_then(|n| n.parse().ok())
            .unwrap_or(0);
        answered += n;
        assert!(
            !line.contains("status=\"500\"") && !line.contains("status=\"503\""),
            "{line}"
        );
    }
    assert!(
        answered > 1000,
        "only {answered} requests reached the server"
    );
    s.shutdown();
}
