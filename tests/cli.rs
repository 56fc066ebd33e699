//! Black-box tests of the `slopesteer` binary: solve, sweep, exit codes and error JSON.

mod common;

use serde_json::Value;
use std::io::Write;
use std::process::{Command, Stdio};

fn run(args: &[&str], stdin: &str) -> (i32, Value, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_slopesteer"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(stdin.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8(out.stdout).unwrap();
    let v = serde_json::from_str(&stdout).unwrap_or(Value::Null);
    (
        out.status.code().unwrap(),
        v,
        String::from_utf8(out.stderr).unwrap(),
    )
}

#[test]
fn solve_answers_the_api_example() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/solve_request.json");
    let (code, v, _) = run(&["solve", path], "");
    assert_eq!(code, 0);
    assert_eq!(v["status"], "ok");
    assert_eq!(v["feasible"], true);
    let ft: Vec<f64> = v["tracks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["tractive_force_n"].as_f64().unwrap())
        .collect();
    for (g, w) in ft.iter().zip([8421.4, -3075.4, 6242.6, -1406.0]) {
        assert!((g - w).abs() < 5.0, "{g} vs {w}");
    }
    assert!((v["vehicle"]["steering_moment_n_m"].as_f64().unwrap() - 3249.4).abs() < 5.0);
    assert_eq!(v["tracks"][0]["track"], "front_inner");
    assert_eq!(v["units"][1]["unit"], "rear");
}

#[test]
fn infeasible_turn_exits_zero() {
    let req = r#"{"vehicle":{"preset":"bv206_class"},"terrain":{"slope_deg":40,"soil":{"preset":"dry_sand"}},
                 "operating_point":{"heading_deg":0,"articulation_deg":20},"model":{"preset":"paper"}}"#;
    let (code, v, _) = run(&["solve", "-"], req);
    assert_eq!(code, 0);
    assert_eq!(v["status"], "slide");
    assert_eq!(v["feasible"], false);
}

#[test]
fn invalid_input_exits_two_with_error_json() {
    let req = r#"{"vehicle":{"preset":"bv206_class","front":{"mass_kg":-1}},"terrain":{"slope_deg":10,"soil":{"preset":"dry_sand"}},
                 "operating_point":{"heading_deg":90,"articulation_deg":20},"model":{"preset":"paper"}}"#;
    let (code, v, stderr) = run(&["solve"], req);
    assert_eq!(code, 2);
    assert_eq!(v, Value::Null, "nothing on stdout");
    let e: Value = serde_json::from_str(&stderr).unwrap();
    assert_eq!(e["error"], "invalid_argument");
    assert_eq!(e["violations"][0]["field"], "vehicle.front.mass_kg");
}

#[test]
fn sweep_streams_points_in_order() {
    let req = r#"{"vehicle":{"preset":"bv206_class"},"terrain":{"slope_deg":10,"soil":{"preset":"dry_sand"}},
                 "operating_point":{"articulation_deg":20},"model":{"preset":"paper"},
                 "sweep":{"parameter":"heading_deg","from":0,"to":360,"step":30}}"#;
    let (code, v, _) = run(&["sweep"], req);
    assert_eq!(code, 0);
    let pts = v["points"].as_array().unwrap();
    assert_eq!(pts.len(), 13, "360 is on the grid and included");
    for (k, p) in pts.iter().enumerate() {
        assert_eq!(p["value"].as_f64().unwrap(), 30.0 * k as f64);
        assert_eq!(p["result"]["status"], "ok");
    }
    // θ = 0 and 360 are the same turn (solved cold and warm: equal to solver tolerance).
    let r = |i: usize| pts[i]["result"]["vehicle"]["radius_m"].as_f64().unwrap();
    assert!((r(0) - r(12)).abs() < 1e-9 * r(0));
    let soils = r#"{"vehicle":{"preset":"bv206_class"},"terrain":{"slope_deg":10,"soil":{"preset":"dry_sand"}},
                 "operating_point":{"heading_deg":0,"articulation_deg":20},"model":{"preset":"paper"},
                 "sweep":{"parameter":"soil_preset","values":["hard_surface","snow_us"]}}"#;
    let (code, v, _) = run(&["sweep"], soils);
    assert_eq!(code, 0);
    assert_eq!(v["points"][1]["value"], "snow_us");
}

fn example(name: &str) -> String {
    format!("{}/examples/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn traverse_envelope_and_costmap_answer_their_examples() {
    let (code, v, _) = run(&["traverse", &example("traverse_request.json")], "");
    assert_eq!(code, 0);
    let factors: Vec<&str> = v["cells"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["limiting_factor"].as_str().unwrap())
        .collect();
    assert_eq!(
        factors,
        ["none", "slide", "slide", "steer_angle_limit", "none"]
    );

    let (code, v, _) = run(&["envelope", &example("envelope_request.json")], "");
    assert_eq!(code, 0);
    assert_eq!(v["quantity"], "max_slope");
    assert_eq!(v["points"].as_array().unwrap().len(), 72);

    let out = std::env::temp_dir().join(format!("slopesteer-cli-{}.bin", std::process::id()));
    let out_s = out.to_str().unwrap();
    let (code, v, _) = run(
        &[
            "costmap",
            &example("costmap_request.json"),
            "--binary",
            out_s,
        ],
        "",
    );
    assert_eq!(code, 0);
    let bytes = std::fs::read(&out).unwrap();
    let _ = std::fs::remove_file(&out);
    assert_eq!(v["bytes"].as_u64(), Some(bytes.len() as u64));
    let (header, costs) = slopesteer::wire::costgrid::read_costgrid_binary(&bytes).unwrap();
    assert_eq!(costs.len(), 72 * 31);
    assert_eq!(header["cost"], "traction_effort");
}

#[test]
fn traverse_rejects_a_bad_cell_with_exit_2() {
    let body = r#"{"vehicle":{"preset":"bv206_class"},"terrain":{"soil":{"preset":"dry_sand"}},
        "model":{"preset":"paper"},"cells":[{"slope_deg":5,"heading_deg":0}]}"#;
    let (code, _, err) = run(&["traverse"], body);
    assert_eq!(code, 2);
    let e: Value = serde_json::from_str(&err).unwrap();
    assert_eq!(e["violations"][0]["field"], "cells[0]");
}

/// Exit codes: 0 answered, 2 invalid input, 1 anything else. A cost layer
/// whose output file cannot be written is not invalid input; and the panic that a tight radius
/// used to cause (exit 101) is an answer.
#[test]
fn exit_codes_tell_invalid_input_from_other_failures() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/costmap_request.json");
    let (code, _, err) = run(
        &["costmap", path, "--binary", "/nonexistent-dir/grid.bin"],
        "",
    );
    assert_eq!(code, 1, "{err}");
    let e: Value = serde_json::from_str(&err).expect("error JSON on stderr");
    assert_eq!(e["error"], "internal", "{err}");
    let (code, v, err) = run(
        &["solve"],
        r#"{"vehicle":{"preset":"bv206_class"},"terrain":{"slope_deg":0,"soil":{"preset":"dry_sand"}},"operating_point":{"heading_deg":0,"radius_m":1.5},"model":{"preset":"paper"}}"#,
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(v["status"], "steer_angle_limit");
    let (code, _, _) = run(&["solve", "/nonexistent-dir/request.json"], "");
    assert_eq!(code, 1);
}

/// The command line is a third face of the same use cases: for every example request it
/// prints exactly what the running server answers over HTTP.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_command_line_answers_what_the_server_answers() {
    let s = common::server::spawn(|_| {}).await;
    let http = reqwest::Client::new();
    let mut sweep: Value =
        serde_json::from_str(&std::fs::read_to_string(example("solve_request.json")).unwrap())
            .unwrap();
    sweep["operating_point"]
        .as_object_mut()
        .unwrap()
        .remove("heading_deg");
    sweep["sweep"] =
        serde_json::json!({ "parameter": "heading_deg", "from": 0, "to": 350, "step": 10 });
    let sweep_path =
        std::env::temp_dir().join(format!("slopesteer-cli-sweep-{}.json", std::process::id()));
    std::fs::write(&sweep_path, sweep.to_string()).unwrap();
    let cases = [
        ("solve", example("solve_request.json"), "/v1/solve"),
        ("sweep", sweep_path.display().to_string(), "/v1/sweep"),
        (
            "traverse",
            example("traverse_request.json"),
            "/v1/traversability",
        ),
        ("envelope", example("envelope_request.json"), "/v1/envelope"),
        ("costmap", example("costmap_request.json"), "/v1/costmap"),
    ];
    for (cmd, path, route) in cases {
        let (code, cli, err) = tokio::task::spawn_blocking({
            let path = path.clone();
            move || run(&[cmd, &path], "")
        })
        .await
        .unwrap();
        assert_eq!(code, 0, "{cmd}: {err}");
        let body = std::fs::read(&path).unwrap();
        let served: Value = http
            .post(common::server::url(&s, route))
            .header("content-type", "application/json")
            .body(body)
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        assert_eq!(cli, served, "{cmd}: the CLI and the server differ");
    }
    std::fs::remove_file(&sweep_path).unwrap();
}

/// `slopesteer map` and `slopesteer route` on a GeoTIFF DEM print what the server answers for
/// the same grid sent inline (the map's `stats` aside: its timing and cache counts are the
/// run's own).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn map_and_route_commands_answer_what_the_server_answers() {
    use slopesteer::terrain::geotiff_out::{Bands, encode};
    use slopesteer::terrain::grid::{Grid, Units};
    let s = common::server::spawn(|_| {}).await;
    let (rows, cols) = (12, 14);
    let z: Vec<f64> = (0..rows * cols)
        .map(|k| {
            let (r, c) = ((k / cols) as f64, (k % cols) as f64);
            (100.0 + 1.5 * c - 0.8 * r + 2.0 * (0.5 * c).sin() * (0.4 * r).cos()) as f32 as f64
        })
        .collect();
    let grid = Grid {
        rows,
        cols,
        cell_size: [10.0, 10.0],
        origin: [300_000.0, 5_000_120.0],
        crs: Some("EPSG:32633".into()),
        units: Units::Metres,
        elevation: z.iter().map(|v| Some(*v)).collect(),
    };
    let band = vec![z.iter().map(|v| *v as f32).collect::<Vec<f32>>()];
    let dir = std::env::temp_dir().join(format!("slopesteer-cli-terrain-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let dem = dir.join("dem.tif");
    std::fs::write(&dem, encode(&grid, Bands::F32(&band), None).unwrap()).unwrap();
    let inline = serde_json::json!({ "rows": rows, "cols": cols, "cell_size_m": [10, 10],
        "origin": [300000, 5000120], "crs": "EPSG:32633", "elevation_m": z });
    let common = serde_json::json!({
        "vehicle": { "preset": "bv206_class" },
        "soil": { "preset": "dry_sand" },
        "model": { "preset": "physical", "shear_law": "fjh" }
    });
    let mut map_req = common.clone();
    map_req["directions"] = serde_json::json!({ "count": 4 });
    let mut route_req = common;
    route_req["route"] = serde_json::json!({ "type": "LineString",
        "coordinates": [[300020, 5000100], [300070, 5000060], [300110, 5000030]] });
    route_req["sample_spacing_m"] = serde_json::json!(5);
    for (cmd, req, path) in [
        ("map", map_req, "/v1/terrain/map"),
        ("route", route_req, "/v1/terrain/route"),
    ] {
        let req_path = dir.join(format!("{cmd}.json"));
        std::fs::write(&req_path, req.to_string()).unwrap();
        let args = [
            cmd.to_string(),
            dem.display().to_string(),
            "--request".into(),
            req_path.display().to_string(),
        ];
        let (code, mut cli, err) = tokio::task::spawn_blocking(move || {
            let a: Vec<&str> = args.iter().map(String::as_str).collect();
            run(&a, "")
        })
        .await
        .unwrap();
        assert_eq!(code, 0, "{cmd}: {err}");
        let mut with_dem = req.clone();
        with_dem["dem"] = inline.clone();
        let mut served: Value = common::server::post(&s, path, &with_dem)
            .await
            .json()
            .await
            .unwrap();
        if cmd == "map" {
            assert_eq!(
                cli["stats"]["lattice_points"],
                served["stats"]["lattice_points"]
            );
            cli.as_object_mut().unwrap().remove("stats");
            served.as_object_mut().unwrap().remove("stats");
        } else {
            assert_eq!(cli["type"], "FeatureCollection");
            assert!(cli["features"].as_array().unwrap().len() > 10);
        }
        assert_eq!(cli, served, "{cmd}: the CLI and the server differ");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
