//! The web page in a real browser: headless Chromium driven through WebDriver
//! (chromedriver, with fantoccini) against the real server on an ephemeral port. For each view
//! it loads the page, submits the example and checks what a person would: the status text, the
//! number of plotted points and series, and a value on the page equal to the API's answer for
//! the same request. A bad input (slope 70°) shows the message naming `terrain.slope_deg` next
//! to its input. Screenshots of every view (and the solve view at phone width) go to
//! `target/ui-screenshots/`. No request of the page leaves the service's origin.
//!
//! Chromium and chromedriver come from Debian (`chromium`, `chromium-driver`). The test is
//! `#[ignore]`d so that `cargo test` runs on a machine without them (listed as ignored, never
//! passed by skipping); `.ci/run` installs them when missing and runs it with `--ignored`.

mod common;

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::server::{post, spawn, url};
use fantoccini::key::Key;
use fantoccini::{Client, ClientBuilder, Locator};
use serde_json::{Value, json};

struct Driver(Child);

impl Drop for Driver {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .expect("bind")
        .local_addr()
        .expect("addr")
        .port()
}

async fn browser() -> (Driver, Client, PathBuf) {
    let port = free_port();
    let driver = Driver(
        Command::new("chromedriver")
            .arg(format!("--port={port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("chromedriver (Debian package chromium-driver) starts"),
    );
    let profile = std::env::temp_dir().join(format!("slopesteer-chromium-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&profile);
    let caps = json!({
        "browserName": "chrome",
        "goog:chromeOptions": {
            "binary": "/usr/bin/chromium",
            "args": [
                "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic",
                "--no-first-run", "--disable-background-networking", "--disable-component-update",
                "--disable-sync", "--disable-dev-shm-usage", "--window-size=1280,800",
                format!("--user-data-dir={}", profile.display()),
            ]
        }
    });
    let caps = caps.as_object().expect("object").clone();
    let start = Instant::now();
    let client = loop {
        let connector = hyper_util::client::legacy::connect::HttpConnector::new();
        match ClientBuilder::new(connector)
            .capabilities(caps.clone())
            .connect(&format!("http://127.0.0.1:{port}"))
            .await
        {
            Ok(c) => break c,
            Err(e) if start.elapsed() < Duration::from_secs(20) => {
                let _ = e;
                tokio::time::sleep(Duration::from_millis(200)).await;
            }
            Err(e) => panic!("no WebDriver session within 20 s: {e}"),
        }
    };
    (driver, client, profile)
}

/// Waits (at most 60 s) until `script` returns a truthy value; returns it.
async fn until(c: &Client, script: &str, what: &str) -> Value {
    let start = Instant::now();
    loop {
        let v = c.execute(script, vec![]).await.expect("script runs");
        let truthy = match &v {
            Value::Null | Value::Bool(false) => false,
            Value::String(s) => !s.is_empty(),
            _ => true,
        };
        if truthy {
            return v;
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "waited 60 s for {what}"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

async fn text(c: &Client, id: &str) -> String {
    c.find(Locator::Id(id))
        .await
        .unwrap_or_else(|e| panic!("#{id}: {e}"))
        .text()
        .await
        .expect("text")
}

async fn click(c: &Client, id: &str) {
    c.find(Locator::Id(id))
        .await
        .unwrap_or_else(|e| panic!("#{id}: {e}"))
        .click()
        .await
        .expect("click");
}

async fn set(c: &Client, id: &str, value: &str) {
    let e = c.find(Locator::Id(id)).await.expect("input");
    e.clear().await.expect("clear");
    e.send_keys(value).await.expect("type");
}

/// A screenshot of the whole page at `width` (the window is made tall enough, then restored).
async fn screenshot_at(c: &Client, name: &str, width: u32, height: u32) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/ui-screenshots");
    std::fs::create_dir_all(&dir).expect("dir");
    let full = c
        .execute("return document.documentElement.scrollHeight", vec![])
        .await
        .expect("script")
        .as_u64()
        .expect("height") as u32;
    c.set_window_size(width, full.clamp(height, 4000) + 120)
        .await
        .expect("resize");
    tokio::time::sleep(Duration::from_millis(400)).await;
    let png = c.screenshot().await.expect("screenshot");
    c.set_window_size(width, height).await.expect("resize");
    assert!(png.starts_with(b"\x89PNG"), "a PNG");
    std::fs::write(dir.join(format!("{name}.png")), png).expect("write");
}

async fn screenshot(c: &Client, name: &str) {
    screenshot_at(c, name, 1280, 800).await;
}

/// Series lengths of the chart in `id` (ECharts' own option, what is drawn).
async fn series_lengths(c: &Client, id: &str) -> Vec<usize> {
    let v = c
        .execute(
            &format!(
                "const c = echarts.getInstanceByDom(document.getElementById('{id}'));\
                 return c ? c.getOption().series.map(s => s.data.length) : null;"
            ),
            vec![],
        )
        .await
        .expect("script");
    serde_json::from_value(v).unwrap_or_else(|e| panic!("#{id} has no chart: {e}"))
}

fn solve_request(slope: f64) -> Value {
    json!({
        "vehicle": { "preset": "bv206_class" },
        "terrain": { "slope_deg": slope, "soil": { "preset": "dry_sand" } },
        "operating_point": { "heading_deg": 60, "articulation_deg": 20, "speed_m_per_s": 2, "turn": "left" },
        "model": { "preset": "paper" }
    })
}

fn cli(args: &[&str]) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_slopesteer"))
        .args(args)
        .output()
        .expect("the CLI runs");
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs Debian's chromium and chromium-driver (.ci/run installs them)"]
async fn every_view_shows_the_apis_answers_in_a_real_browser() {
    let s = spawn(|_| {}).await;
    let (_driver, c, profile) = browser().await;
    let origin = format!("http://{}", s.addr);
    c.goto(&url(&s, "/")).await.expect("page loads");
    until(
        &c,
        "return document.body.dataset.ready === 'true'",
        "the page",
    )
    .await;

    // ---- Solve: the example (the defaults) ----
    click(&c, "solve-submit").await;
    let status = until(
        &c,
        "return document.getElementById('solve-status').textContent",
        "a status",
    )
    .await;
    let api: Value = post(&s, "/v1/solve", &solve_request(10.0))
        .await
        .json()
        .await
        .expect("JSON");
    assert_eq!(status, api["status"], "status on the page");
    let pressure = text(&c, "solve-pressure").await;
    let want = api["vehicle"]["steering_pressure_pa"]
        .as_f64()
        .expect("pressure")
        / 1e6;
    assert_eq!(
        pressure,
        format!("{want:.3}"),
        "steering pressure (MPa) on the page"
    );
    assert_eq!(
        series_lengths(&c, "chart-tracks").await,
        vec![4, 4],
        "track bars"
    );
    assert_eq!(
        series_lengths(&c, "chart-pressure").await.len(),
        4,
        "pressure lines"
    );
    let margins = c
        .find_all(Locator::Css("#solve-margins meter"))
        .await
        .expect("meters");
    assert_eq!(
        margins.len(),
        api["margins"].as_object().expect("margins").len(),
        "one gauge per margin"
    );
    let polygons = c
        .find_all(Locator::Css("#topview polygon"))
        .await
        .expect("svg");
    assert_eq!(
        polygons.len(),
        6,
        "two units and four tracks in the top view"
    );
    screenshot(&c, "solve").await;

    // ---- a bad input: the violation next to its input ----
    set(&c, "slope", "70").await;
    click(&c, "solve-submit").await;
    let msg = until(
        &c,
        "const p = document.querySelector('#solve-errors [data-field=\"terrain.slope_deg\"]'); return p && p.textContent",
        "the slope violation",
    )
    .await;
    assert!(
        msg.as_str()
            .unwrap_or("")
            .starts_with("terrain.slope_deg: must be in"),
        "{msg}"
    );
    let marked = c
        .execute(
            "return document.getElementById('slope').getAttribute('aria-invalid')",
            vec![],
        )
        .await
        .expect("script");
    assert_eq!(marked, "true");
    screenshot(&c, "solve-error").await;
    set(&c, "slope", "10").await;

    // ---- Sweep over heading (NDJSON) ----
    click(&c, "tab-sweep").await;
    click(&c, "sweep-submit").await;
    let sweep_status = until(
        &c,
        "const t = document.getElementById('sweep-status').textContent; return t.startsWith('73 points') && t",
        "73 swept points",
    )
    .await;
    let mut req = solve_request(10.0);
    req["operating_point"]
        .as_object_mut()
        .expect("op")
        .remove("heading_deg");
    req["sweep"] = json!({ "parameter": "heading_deg", "from": 0, "to": 360, "step": 5 });
    let api: Value = post(&s, "/v1/sweep", &req)
        .await
        .json()
        .await
        .expect("JSON");
    let points = api["points"].as_array().expect("points");
    let feasible = points
        .iter()
        .filter(|p| p["result"]["feasible"] == true)
        .count();
    assert_eq!(
        sweep_status,
        format!("{} points, {feasible} feasible", points.len())
    );
    let lengths = series_lengths(&c, "chart-sweep").await;
    assert_eq!(
        lengths.len(),
        7,
        "moment, pressure, relief pressure, four tractive forces"
    );
    assert_eq!(lengths[0], 73);
    assert_eq!(lengths[3], 73);
    screenshot(&c, "sweep").await;
    // A sweep over every soil preset (values, not a grid): one point per preset.
    let presets: Value = reqwest::get(url(&s, "/v1/presets"))
        .await
        .expect("presets")
        .json()
        .await
        .expect("JSON");
    let soils = presets["soil"].as_object().expect("soils").len();
    c.execute(
        "const p = document.getElementById('sweep-parameter'); p.value = 'soil_preset';",
        vec![],
    )
    .await
    .expect("select");
    click(&c, "sweep-submit").await;
    until(
        &c,
        &format!(
            "const t = document.getElementById('sweep-status').textContent; return t.startsWith('{soils} points') && t"
        ),
        "the soil sweep",
    )
    .await;
    assert_eq!(series_lengths(&c, "chart-sweep").await[0], soils);

    // ---- Envelope ----
    click(&c, "tab-envelope").await;
    click(&c, "envelope-submit").await;
    let env_status = until(
        &c,
        "return document.getElementById('envelope-status').textContent",
        "the envelope",
    )
    .await;
    let api: Value = post(
        &s,
        "/v1/envelope",
        &json!({
            "vehicle": { "preset": "bv206_class" }, "terrain": { "soil": { "preset": "dry_sand" } },
            "model": { "preset": "paper" }, "articulation_deg": 20, "speed_m_per_s": 2, "turn": "left",
            "headings": { "from": 0, "to": 345, "step": 15 }
        }),
    )
    .await
    .json()
    .await
    .expect("JSON");
    let pts = api["points"].as_array().expect("points");
    let worst = pts
        .iter()
        .filter(|p| p["max_slope_deg"].is_number())
        .min_by(|a, b| {
            a["max_slope_deg"]
                .as_f64()
                .partial_cmp(&b["max_slope_deg"].as_f64())
                .expect("finite")
        })
        .expect("a bounded heading");
    let want = format!(
        "{} headings; least max slope {:.1}° at heading {}° ({} beyond)",
        pts.len(),
        worst["max_slope_deg"].as_f64().expect("slope"),
        worst["heading_deg"].as_f64().expect("heading"),
        worst["limiting_factor"].as_str().expect("factor")
    );
    assert_eq!(env_status.as_str().expect("text"), want);
    let polar: usize = series_lengths(&c, "chart-envelope")
        .await
        .iter()
        .skip(1)
        .sum();
    assert_eq!(polar, pts.len(), "one coloured point per heading");
    assert!(!series_lengths(&c, "chart-radius").await.is_empty());
    screenshot(&c, "envelope").await;

    // ---- Terrain: the bundled example DEM, its map and the example route ----
    click(&c, "tab-terrain").await;
    click(&c, "terrain-submit").await;
    let map_status = until(
        &c,
        "return document.getElementById('terrain-status').textContent",
        "the map",
    )
    .await;
    let dir = std::env::temp_dir().join(format!("slopesteer-ui-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let dem = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/terrain/dem.tif");
    let map_req = dir.join("map.json");
    std::fs::write(
        &map_req,
        json!({
            "vehicle": { "preset": "bv206_class" }, "soil": { "preset": "dry_sand" },
            "model": { "preset": "paper", "shear_law": "fjh" }, "directions": { "count": 8 },
            "motion": { "curvature_per_m": 0 }, "outputs": ["summary", "layers", "geometry"]
        })
        .to_string(),
    )
    .expect("write");
    let map = cli(&["map", dem, "--request", map_req.to_str().expect("utf-8")]);
    let want = format!(
        "{} × {} cells, 8 directions: {} passable in some direction, {} in all",
        map["grid"]["rows"],
        map["grid"]["cols"],
        map["summary"]["passable_any_direction"],
        map["summary"]["passable_all_directions"]
    );
    assert!(
        map_status.as_str().expect("text").starts_with(&want),
        "{map_status} vs {want}"
    );
    // Hover a cell: its slope and aspect as the API gives them.
    let hovered = c
        .execute(
            "const cv = document.getElementById('terrain-canvas'); const b = cv.getBoundingClientRect();\
             const g = window.slopesteer.map.grid, r = Math.floor(g.rows / 2), c = Math.floor(g.cols / 2);\
             cv.dispatchEvent(new MouseEvent('mousemove', { clientX: b.left + b.width * (c + 0.5) / g.cols, clientY: b.top + b.height * (r + 0.5) / g.rows }));\
             return document.getElementById('terrain-hover').textContent",
            vec![],
        )
        .await
        .expect("hover");
    let (rows, cols) = (
        map["grid"]["rows"].as_u64().expect("rows"),
        map["grid"]["cols"].as_u64().expect("cols"),
    );
    let i = (rows / 2 * cols + cols / 2) as usize;
    assert!(
        hovered.as_str().expect("text").contains(&format!(
            "slope {:.2}°",
            map["slope_deg"][i].as_f64().expect("slope")
        )),
        "{hovered} vs slope {}",
        map["slope_deg"][i]
    );
    click(&c, "route-example").await;
    click(&c, "route-check").await;
    let route_status = until(
        &c,
        "return document.getElementById('route-status').textContent",
        "the route",
    )
    .await;
    let route_req = dir.join("route.json");
    let example: Value =
        serde_json::from_str(include_str!("../examples/terrain/route_request.json"))
            .expect("example");
    std::fs::write(
        &route_req,
        json!({
            "vehicle": { "preset": "bv206_class" }, "soil": { "preset": "dry_sand" },
            "model": { "preset": "paper", "shear_law": "fjh" }, "route": example["route"],
            "speed_m_per_s": 2
        })
        .to_string(),
    )
    .expect("write");
    let route = cli(&[
        "route",
        dem,
        "--request",
        route_req.to_str().expect("utf-8"),
    ]);
    let features = route["features"].as_array().expect("features");
    let summary = &features.last().expect("line")["properties"];
    let samples = features.len() - 1;
    let tail = match summary["first_infeasible_distance_m"].as_f64() {
        None => "feasible all the way".to_string(),
        Some(d) => format!(
            "first infeasible at {d:.0} m ({})",
            summary["worst_limiting_factor"].as_str().expect("factor")
        ),
    };
    assert!(
        route_status
            .as_str()
            .expect("text")
            .starts_with(&format!("{samples} samples over"))
            && route_status.as_str().expect("text").ends_with(&tail),
        "{route_status} vs {samples} samples, {tail}"
    );
    assert_eq!(series_lengths(&c, "chart-route").await, vec![samples; 3]);
    screenshot(&c, "terrain").await;
    let _ = std::fs::remove_dir_all(&dir);

    // ---- keyboard: the arrow keys move between the tabs ----
    let tab = c.find(Locator::Id("tab-terrain")).await.expect("tab");
    tab.send_keys(&char::from(Key::Left).to_string())
        .await
        .expect("key");
    let selected = c
        .execute(
            "return document.querySelector('[role=tab][aria-selected=true]').id",
            vec![],
        )
        .await
        .expect("script");
    assert_eq!(selected, "tab-envelope");

    // ---- phone width: no sideways scrolling ----
    click(&c, "tab-solve").await;
    c.set_window_size(390, 844).await.expect("resize");
    tokio::time::sleep(Duration::from_millis(300)).await;
    let overflow = c
        .execute(
            "return document.documentElement.scrollWidth - document.documentElement.clientWidth",
            vec![],
        )
        .await
        .expect("script");
    assert!(
        overflow.as_i64().expect("number") <= 1,
        "{overflow} px wider than the phone"
    );
    screenshot_at(&c, "solve-phone", 390, 844).await;

    // ---- every request of the page stayed on the service's origin ----
    let resources = c
        .execute(
            "return performance.getEntriesByType('resource').map(e => e.name).concat([location.href])",
            vec![],
        )
        .await
        .expect("script");
    let resources = resources.as_array().expect("list");
    assert!(resources.len() > 8, "the page fetched {resources:?}");
    for r in resources {
        let r = r.as_str().expect("url");
        assert!(r.starts_with(&origin), "{r} leaves {origin}");
    }
    c.close().await.expect("close");
    let _ = std::fs::remove_dir_all(&profile);
    s.shutdown();
}
