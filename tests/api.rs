//! Black-box tests of the running service: the real server on an ephemeral loopback port, real
//! HTTP (reqwest) and gRPC (generated tonic client) calls.

mod common;

use std::time::Duration;

use common::server::{grpc, post, spawn, url};

use serde_json::{Value, json};
use slopesteer::pb;
use tonic::transport::Channel;
use tonic_types::StatusExt;

fn request(slope: f64, heading: f64) -> Value {
    json!({
        "vehicle": { "preset": "bv206_class" },
        "terrain": { "slope_deg": slope, "soil": { "preset": "dry_sand" } },
        "operating_point": { "heading_deg": heading, "articulation_deg": 20 },
        "model": { "preset": "paper" }
    })
}

fn pb_request(slope: f64, heading: f64) -> pb::SolveRequest {
    slopesteer::api::grpc::preset_request("bv206_class", "dry_sand", "paper", slope, heading, 20.0)
}

/// A long uncached job: a 3000-point FJH sweep (each point a quadrature solve).
fn slow_sweep() -> Value {
    let mut r = request(10.0, 0.0);
    r["model"]["shear_law"] = json!("fjh");
    r["operating_point"]
        .as_object_mut()
        .unwrap()
        .remove("heading_deg");
    r["sweep"] = json!({ "parameter": "heading_deg", "from": 0.0, "to": 359.0, "step": 0.12 });
    r
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn http_solve_then_cache_hit() {
    let s = spawn(|_| {}).await;
    // Arrange / Act
    let r1 = post(&s, "/v1/solve", &request(10.0, 60.0)).await;
    assert_eq!(r1.status(), 200);
    assert_eq!(r1.headers()["x-cache"], "miss");
    let b1: Value = r1.json().await.unwrap();
    let r2 = post(&s, "/v1/solve", &request(10.0, 60.0)).await;
    assert_eq!(r2.headers()["x-cache"], "hit");
    let b2: Value = r2.json().await.unwrap();
    // Assert
    assert_eq!(b1, b2);
    assert_eq!(b1["status"], "ok");
    assert!((b1["tracks"][0]["tractive_force_n"].as_f64().unwrap() - 8421.4).abs() < 5.0);
    // The same meaning written out in full shares the entry.
    let full: Value = serde_json::from_str(include_str!("../examples/solve_request.json")).unwrap();
    assert_eq!(
        post(&s, "/v1/solve", &full).await.headers()["x-cache"],
        "hit"
    );
    let m = reqwest::get(url(&s, "/metrics"))
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert!(
        m.contains("slopesteer_cache_requests_total{result=\"hit\"}"),
        "{m}"
    );
    assert!(m.contains("slopesteer_request_duration_seconds"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn grpc_and_http_give_identical_numbers() {
    let s = spawn(|_| {}).await;
    let mut c = grpc(&s).await;
    for (slope, heading) in [(10.0, 60.0), (15.0, 200.0), (40.0, 0.0)] {
        let g = c.solve(pb_request(slope, heading)).await.unwrap();
        let cache = g
            .metadata()
            .get("x-cache")
            .unwrap()
            .to_str()
            .unwrap()
            .to_string();
        let g = g.into_inner();
        let h: Value = post(&s, "/v1/solve", &request(slope, heading))
            .await
            .json()
            .await
            .unwrap();
        assert_eq!(h["status"], g.status.as_str());
        assert_eq!(h["feasible"], g.feasible);
        // Each (slope, heading) is new to this server: gRPC solves it, HTTP then hits.
        assert_eq!(cache, "miss");
        if g.status == "ok" {
            for (i, t) in g.tracks.iter().enumerate() {
                assert_eq!(
                    h["tracks"][i]["tractive_force_n"].as_f64(),
                    t.tractive_force_n
                );
                assert_eq!(
                    h["tracks"][i]["lateral_force_n"].as_f64(),
                    t.lateral_force_n
                );
            }
            let v = g.vehicle.unwrap();
            assert_eq!(
                h["vehicle"]["steering_moment_n_m"].as_f64(),
                v.steering_moment_n_m
            );
            assert_eq!(h["vehicle"]["radius_m"].as_f64(), v.radius_m);
        } else {
            assert!(g.tracks[0].tractive_force_n.is_none());
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sweeps_keep_order_on_both_transports() {
    let s = spawn(|_| {}).await;
    let mut r = request(10.0, 0.0);
    r["sweep"] = json!({ "parameter": "heading_deg", "from": 0, "to": 360, "step": 15 });
    let b: Value = post(&s, "/v1/sweep", &r).await.json().await.unwrap();
    let pts = b["points"].as_array().unwrap();
    assert_eq!(pts.len(), 25);
    // NDJSON, streamed point by point; overlapping points now come from the cache.
    let resp = reqwest::Client::new()
        .post(url(&s, "/v1/sweep"))
        .header("accept", "application/x-ndjson")
        .json(&r)
        .send()
        .await
        .unwrap();
    assert_eq!(resp.headers()["content-type"], "application/x-ndjson");
    let text = resp.text().await.unwrap();
    let lines: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 25);
    for (k, l) in lines.iter().enumerate() {
        assert_eq!(l["value"].as_f64().unwrap(), 15.0 * k as f64);
        assert_eq!(l["result"], pts[k]["result"]);
    }
    let mut c = grpc(&s).await;
    let req = pb::SweepRequest::of(
        pb_request(10.0, 0.0),
        pb::SweepSpec {
            parameter: "heading_deg".into(),
            from: Some(0.0),
            to: Some(360.0),
            step: Some(15.0),
            ..Default::default()
        },
    );
    let mut stream = c.sweep(req).await.unwrap().into_inner();
    let mut k = 0;
    while let Some(p) = stream.message().await.unwrap() {
        assert_eq!(p.index, k);
        // `value` as in HTTP: a google.protobuf.Value holding the number.
        assert_eq!(
            p.value.and_then(|v| v.kind),
            Some(prost_types::value::Kind::NumberValue(15.0 * k as f64))
        );
        let res = p.result.unwrap();
        assert_eq!(
            pts[k as usize]["result"]["vehicle"]["radius_m"].as_f64(),
            res.vehicle.unwrap().radius_m
        );
        k += 1;
    }
    assert_eq!(k, 25);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn presets_health_and_reflection() {
    let s = spawn(|_| {}).await;
    let p: Value = reqwest::get(url(&s, "/v1/presets"))
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(p["vehicle"]["bv206_class"]["front"]["mass_kg"], 3000.0);
    assert_eq!(p["soil"].as_object().unwrap().len(), 15);
    let one = reqwest::get(url(&s, "/v1/presets/soil/snow_us"))
        .await
        .unwrap();
    assert_eq!(one.status(), 200);
    let missing = reqwest::get(url(&s, "/v1/presets/soil/mud")).await.unwrap();
    assert_eq!(missing.status(), 404);
    assert_eq!(missing.json::<Value>().await.unwrap()["error"], "not_found");
    assert_eq!(
        reqwest::get(url(&s, "/healthz")).await.unwrap().status(),
        200
    );
    assert_eq!(
        reqwest::get(url(&s, "/readyz")).await.unwrap().status(),
        200
    );
    let docs = reqwest::get(url(&s, "/docs/")).await.unwrap();
    assert_eq!(docs.status(), 200);
    assert!(docs.text().await.unwrap().contains("swagger"));
    let api: Value = reqwest::get(url(&s, "/openapi.json"))
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(api["openapi"], "3.1.0");
    assert!(api["paths"]["/v1/solve"]["post"].is_object());

    let mut c = grpc(&s).await;
    let l = c
        .list_presets(pb::ListPresetsRequest {
            kind: "model".into(),
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(l.presets.len(), 2);
    // Each preset's values as a protobuf Struct equal to the HTTP preset answer.
    fn json_of(v: &prost_types::Value) -> Value {
        use prost_types::value::Kind;
        match v.kind.as_ref().unwrap() {
            Kind::NullValue(_) => Value::Null,
            Kind::BoolValue(b) => json!(b),
            Kind::NumberValue(n) => json!(n),
            Kind::StringValue(s) => json!(s),
            Kind::ListValue(l) => Value::Array(l.values.iter().map(json_of).collect()),
            Kind::StructValue(st) => Value::Object(
                st.fields
                    .iter()
                    .map(|(k, v)| (k.clone(), json_of(v)))
                    .collect(),
            ),
        }
    }
    for p in &l.presets {
        let http: Value = reqwest::get(url(&s, &format!("/v1/presets/model/{}", p.name)))
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        let fields = &p.values.as_ref().expect("values").fields;
        let got = Value::Object(
            fields
                .iter()
                .map(|(k, v)| (k.clone(), json_of(v)))
                .collect(),
        );
        // The Struct holds doubles: numbers compare as f64, everything else as it is.
        fn same(a: &Value, b: &Value) -> bool {
            match (a, b) {
                (Value::Number(x), Value::Number(y)) => x.as_f64() == y.as_f64(),
                (Value::Array(x), Value::Array(y)) => {
                    x.len() == y.len() && x.iter().zip(y).all(|(a, b)| same(a, b))
                }
                (Value::Object(x), Value::Object(y)) => {
                    x.len() == y.len()
                        && x.iter().all(|(k, v)| y.get(k).is_some_and(|w| same(v, w)))
                }
                _ => a == b,
            }
        }
        assert!(got.as_object().unwrap().len() >= 3, "{got}");
        assert!(same(&got, &http), "{got} vs {http}");
    }

    let ch = Channel::from_shared(format!("http://{}", s.addr))
        .unwrap()
        .connect()
        .await
        .unwrap();
    let mut health = tonic_health::pb::health_client::HealthClient::new(ch.clone());
    for service in ["", "slopesteer.v1.Slopesteer"] {
        let r = health
            .check(tonic_health::pb::HealthCheckRequest {
                service: service.into(),
            })
            .await
            .unwrap()
            .into_inner();
        assert_eq!(
            r.status,
            tonic_health::pb::health_check_response::ServingStatus::Serving as i32
        );
    }
    use tonic_reflection::pb::v1::server_reflection_client::ServerReflectionClient;
    use tonic_reflection::pb::v1::{
        ServerReflectionRequest, server_reflection_request::MessageRequest,
        server_reflection_response::MessageResponse,
    };
    let mut refl = ServerReflectionClient::new(ch);
    let req = ServerReflectionRequest {
        host: String::new(),
        message_request: Some(MessageRequest::ListServices(String::new())),
    };
    let mut resp = refl
        .server_reflection_info(futures::stream::iter([req]))
        .await
        .unwrap()
        .into_inner();
    let msg = resp.message().await.unwrap().unwrap();
    let Some(MessageResponse::ListServicesResponse(list)) = msg.message_response else {
        panic!("list")
    };
    let names: Vec<String> = list.service.into_iter().map(|s| s.name).collect();
    assert!(
        names.contains(&"slopesteer.v1.Slopesteer".to_string()),
        "{names:?}"
    );
    assert!(
        names.contains(&"grpc.health.v1.Health".to_string()),
        "{names:?}"
    );
    // Only what is served: the load-test Ceiling service is not.
    let mut sorted = names.clone();
    sorted.sort();
    assert_eq!(
        sorted,
        [
            "grpc.health.v1.Health",
            "grpc.reflection.v1.ServerReflection",
            "grpc.reflection.v1alpha.ServerReflection",
            "slopesteer.v1.Slopesteer"
        ]
    );
    let with_ceiling = spawn(|c| c.loadtest_ceiling = true).await;
    let ch = tonic::transport::Channel::from_shared(format!("http://{}", with_ceiling.addr))
        .unwrap()
        .connect()
        .await
        .unwrap();
    let mut refl = ServerReflectionClient::new(ch);
    let req = ServerReflectionRequest {
        host: String::new(),
        message_request: Some(MessageRequest::ListServices(String::new())),
    };
    let msg = refl
        .server_reflection_info(futures::stream::iter([req]))
        .await
        .unwrap()
        .into_inner()
        .message()
        .await
        .unwrap()
        .unwrap();
    let Some(MessageResponse::ListServicesResponse(list)) = msg.message_response else {
        panic!("list")
    };
    assert!(
        list.service
            .iter()
            .any(|s| s.name == "slopesteer.v1.Ceiling")
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_error_class_on_both_transports() {
    let s = spawn(|c| c.max_body_bytes = 4096).await;
    let client = reqwest::Client::new();
    // 400 with the violated field.
    let mut bad = request(10.0, 0.0);
    bad["terrain"]["slope_deg"] = json!(75);
    let r = post(&s, "/v1/solve", &bad).await;
    assert_eq!(r.status(), 400);
    let e: Value = r.json().await.unwrap();
    assert_eq!(e["error"], "invalid_argument");
    assert_eq!(e["violations"][0]["field"], "terrain.slope_deg");
    // Malformed JSON: 400, a position, no violations.
    let r = client
        .post(url(&s, "/v1/solve"))
        .header("content-type", "application/json")
        .body("{\"vehicle\":")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 400);
    let e: Value = r.json().await.unwrap();
    assert!(e["message"].as_str().unwrap().contains("line 1"));
    assert_eq!(e["violations"], json!([]));
    // 415, 413, 404, 405: all in the error shape.
    let r = client
        .post(url(&s, "/v1/solve"))
        .header("content-type", "text/plain")
        .body("{}")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 415);
    assert_eq!(
        r.json::<Value>().await.unwrap()["error"],
        "unsupported_media_type"
    );
    let big = json!({ "pad": "x".repeat(8000) });
    let r = post(&s, "/v1/solve", &big).await;
    assert_eq!(r.status(), 413);
    assert_eq!(
        r.json::<Value>().await.unwrap()["error"],
        "payload_too_large"
    );
    let r = client.get(url(&s, "/v2/nothing")).send().await.unwrap();
    assert_eq!(r.status(), 404);
    assert_eq!(r.json::<Value>().await.unwrap()["error"], "not_found");
    let r = client.delete(url(&s, "/v1/solve")).send().await.unwrap();
    assert_eq!(r.status(), 405);
    assert_eq!(
        r.json::<Value>().await.unwrap()["error"],
        "method_not_allowed"
    );
    // gRPC: INVALID_ARGUMENT with BadRequest field violations.
    let mut c = grpc(&s).await;
    let mut req = pb_request(75.0, 0.0);
    req.operating_point.as_mut().unwrap().radius_m = Some(10.0);
    let st = c.solve(req).await.unwrap_err();
    assert_eq!(st.code(), tonic::Code::InvalidArgument);
    let br = st.get_details_bad_request().expect("BadRequest details");
    let fields: Vec<&str> = br
        .field_violations
        .iter()
        .map(|v| v.field.as_str())
        .collect();
    assert_eq!(fields, ["operating_point"], "both modes given");
    let st = c.solve(pb_request(75.0, 0.0)).await.unwrap_err();
    let br = st.get_details_bad_request().unwrap();
    assert_eq!(br.field_violations[0].field, "terrain.slope_deg");
    assert!(br.field_violations[0].description.contains("[0, 60)"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn saturated_pool_sheds_with_503_and_resource_exhausted() {
    let s = spawn(|c| {
        c.workers = 1;
        c.queue_depth = 0;
    })
    .await;
    let slow = tokio::spawn({
        let u = url(&s, "/v1/sweep");
        async move {
            reqwest::Client::new()
                .post(u)
                .json(&slow_sweep())
                .send()
                .await
                .unwrap()
                .status()
        }
    });
    // Wait (bounded) until the slow sweep holds the only solver slot, then ask something new.
    for _ in 0..500 {
        if s.service.admitted() > 0 {
            break;
        }
        tokio::time::sleep(Duration::from_millis(2)).await;
    }
    assert_eq!(s.service.admitted(), 1, "the slow sweep is running");
    let r = post(&s, "/v1/solve", &request(11.0, 33.0)).await;
    assert_eq!(r.status(), 503);
    assert_eq!(r.headers()["retry-after"], "1");
    assert_eq!(r.json::<Value>().await.unwrap()["error"], "overloaded");
    let mut c = grpc(&s).await;
    let st = c.solve(pb_request(11.5, 34.0)).await.unwrap_err();
    assert_eq!(st.code(), tonic::Code::ResourceExhausted);
    assert_eq!(
        slow.await.unwrap(),
        200,
        "the accepted request still gets its answer"
    );
    // And the service recovers.
    assert_eq!(
        post(&s, "/v1/solve", &request(11.0, 33.0)).await.status(),
        200
    );
}

/// A request's own deadline (terrain §8): `x-request-timeout-ms` replaces the server's default
/// up to `--max-request-timeout-ms`; outside `[1, max]`, or not a number, it is 400 naming the
/// header; `grpc-timeout` beyond the largest is INVALID_ARGUMENT naming it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn requests_ask_for_their_own_deadline_within_the_largest() {
    let s = spawn(|c| {
        c.request_timeout_ms = 50;
        c.max_request_timeout_ms = 120_000;
    })
    .await;
    let asked = |ms: &'static str| {
        reqwest::Client::new()
            .post(url(&s, "/v1/sweep"))
            .header("x-request-timeout-ms", ms)
            .json(&slow_sweep())
            .send()
    };
    // The default cuts the slow sweep, and so does a short deadline of its own; asking for two
    // minutes lets it finish.
    assert_eq!(post(&s, "/v1/sweep", &slow_sweep()).await.status(), 504);
    assert_eq!(asked("20").await.unwrap().status(), 504);
    assert_eq!(asked("120000").await.unwrap().status(), 200);
    for bad in ["0", "120001", "soon", "-5", "1.5"] {
        let r = asked(bad).await.unwrap();
        assert_eq!(r.status(), 400, "{bad}");
        let e: Value = r.json().await.unwrap();
        assert_eq!(
            e["violations"][0]["field"], "x-request-timeout-ms",
            "{bad}: {e}"
        );
        assert!(
            e["violations"][0]["reason"]
                .as_str()
                .unwrap()
                .contains("120000"),
            "{e}"
        );
    }
    let mut c = grpc(&s).await;
    let mut req = tonic::Request::new(pb_request(10.0, 0.0));
    req.set_timeout(Duration::from_secs(121));
    let st = c.solve(req).await.unwrap_err();
    assert_eq!(st.code(), tonic::Code::InvalidArgument);
    let br = st.get_details_bad_request().expect("BadRequest details");
    assert_eq!(br.field_violations[0].field, "grpc-timeout");
    let mut req = tonic::Request::new(pb_request(10.0, 0.0));
    req.set_timeout(Duration::from_secs(119));
    assert!(c.solve(req).await.is_ok(), "within the largest deadline");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn deadlines_give_504_and_deadline_exceeded() {
    let s = spawn(|c| c.request_timeout_ms = 50).await;
    let r = post(&s, "/v1/sweep", &slow_sweep()).await;
    assert_eq!(r.status(), 504);
    assert_eq!(
        r.json::<Value>().await.unwrap()["error"],
        "deadline_exceeded"
    );
    let s2 = spawn(|_| {}).await;
    let mut c = grpc(&s2).await;
    let mut req = tonic::Request::new(pb::SweepRequest::of(
        pb_request(10.0, 0.0),
        pb::SweepSpec {
            parameter: "speed_m_per_s".into(),
            from: Some(0.0),
            to: Some(10.0),
            step: Some(0.002),
            ..Default::default()
        },
    ));
    req.get_mut().model.as_mut().unwrap().shear_law = pb::ShearLaw::Fjh as i32;
    req.set_timeout(Duration::from_millis(50));
    let res = c.sweep(req).await;
    let code = match res {
        Err(st) => st.code(),
        Ok(stream) => {
            let mut stream = stream.into_inner();
            loop {
                match stream.message().await {
                    Ok(Some(_)) => continue,
                    Ok(None) => panic!("a 5000-point FJH sweep cannot finish in 50 ms"),
                    Err(st) => break st.code(),
                }
            }
        }
    };
    assert_eq!(code, tonic::Code::DeadlineExceeded);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_lets_in_flight_requests_finish() {
    let s = spawn(|c| c.drain_timeout_ms = 20_000).await;
    let u = url(&s, "/v1/sweep");
    let mut inflight = Vec::new();
    for k in 0..3 {
        let u = u.clone();
        let mut body = slow_sweep();
        let step = 1.0 + k as f64 * 0.01;
        body["sweep"]["step"] = json!(step);
        let expected = (359.0f64 / step + 1e-9).floor() as usize + 1;
        inflight.push(tokio::spawn(async move {
            let r = reqwest::Client::new()
                .post(u)
                .json(&body)
                .send()
                .await
                .unwrap();
            let status = r.status();
            let v: Value = r.json().await.unwrap();
            (
                status,
                v["points"].as_array().map(|a| a.len()).unwrap_or(0),
                expected,
            )
        }));
    }
    tokio::time::sleep(Duration::from_millis(100)).await;
    let svc = s.service.clone();
    s.shutdown();
    tokio::time::sleep(Duration::from_millis(20)).await;
    assert!(!svc.is_ready(), "readiness goes false while draining");
    for h in inflight {
        let (status, n, expected) = h.await.unwrap();
        assert_eq!(status, 200);
        assert_eq!(n, expected, "the full answer");
    }
    tokio::time::timeout(Duration::from_secs(30), s.stopped())
        .await
        .expect("stops after draining");
}

/// The drain a load balancer sees: after SIGTERM (`shutdown`), for the grace period
/// `/readyz` answers 503 and gRPC health NOT_SERVING while new requests on new connections are
/// still answered; after it the listener refuses connections; a stream in flight throughout
/// finishes with every point.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_drain_grace_period_keeps_serving_while_not_ready() {
    let grace = Duration::from_millis(1500);
    let s = spawn(|c| {
        c.drain_grace_ms = grace.as_millis() as u64;
        c.drain_timeout_ms = 20_000;
    })
    .await;
    let addr = s.addr;
    let mut body = slow_sweep();
    body["sweep"]["step"] = json!(0.2);
    let points = (359.0f64 / 0.2 + 1e-9).floor() as usize + 1;
    let u = url(&s, "/v1/sweep");
    let inflight = tokio::spawn(async move {
        let r = reqwest::Client::new()
            .post(u)
            .json(&body)
            .send()
            .await
            .unwrap();
        let status = r.status();
        let v: Value = r.json().await.unwrap();
        (status, v["points"].as_array().map_or(0, |a| a.len()))
    });
    tokio::time::sleep(Duration::from_millis(100)).await;
    let started = std::time::Instant::now();
    s.shutdown();
    tokio::time::sleep(Duration::from_millis(50)).await;
    // Fresh clients: new connections, as a load balancer's would be.
    let fresh = || {
        reqwest::Client::builder()
            .pool_max_idle_per_host(0)
            .build()
            .unwrap()
    };
    let r = fresh()
        .get(format!("http://{addr}/readyz"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 503, "not ready during the grace period");
    let mut health = tonic_health::pb::health_client::HealthClient::new(
        tonic::transport::Channel::from_shared(format!("http://{addr}"))
            .unwrap()
            .connect()
            .await
            .unwrap(),
    );
    let st = health
        .check(tonic_health::pb::HealthCheckRequest {
            service: String::new(),
        })
        .await
        .unwrap()
        .into_inner()
        .status;
    assert_eq!(
        st,
        tonic_health::pb::health_check_response::ServingStatus::NotServing as i32
    );
    let r = fresh()
        .post(format!("http://{addr}/v1/solve"))
        .json(&request(12.0, 30.0))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200, "still serving during the grace period");
    assert!(
        started.elapsed() < grace,
        "the checks above ran inside the grace period"
    );
    // After the grace period: no new connections.
    tokio::time::sleep(grace + Duration::from_millis(300) - started.elapsed().min(grace)).await;
    let refused = fresh()
        .get(format!("http://{addr}/readyz"))
        .timeout(Duration::from_secs(2))
        .send()
        .await;
    assert!(
        refused.is_err(),
        "the listener is closed after the grace period: {refused:?}"
    );
    let (status, n) = inflight.await.unwrap();
    assert_eq!(
        (status.as_u16(), n),
        (200, points),
        "the stream in flight finished"
    );
    tokio::time::timeout(Duration::from_secs(30), s.stopped())
        .await
        .expect("stops after draining");
}

/// grpc-web over HTTP/1.1 (what a browser sends): a length-prefixed protobuf frame in, the
/// answer frame and a trailer frame with `grpc-status: 0` out, with CORS headers exposed.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn grpc_web_over_http1() {
    use prost::Message;
    let s = spawn(|_| {}).await;
    let msg = pb_request(10.0, 60.0).encode_to_vec();
    let mut frame = vec![0u8];
    frame.extend_from_slice(&(msg.len() as u32).to_be_bytes());
    frame.extend_from_slice(&msg);
    let r = reqwest::Client::builder()
        .http1_only()
        .build()
        .unwrap()
        .post(url(&s, "/slopesteer.v1.Slopesteer/Solve"))
        .header("content-type", "application/grpc-web+proto")
        .header("x-grpc-web", "1")
        .header("origin", "http://example.test")
        .body(frame)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    assert_eq!(r.headers()["access-control-allow-origin"], "*");
    let exposed = r.headers()["access-control-expose-headers"]
        .to_str()
        .unwrap()
        .to_string();
    for h in [
        "grpc-status",
        "grpc-message",
        "grpc-status-details-bin",
        "retry-after",
    ] {
        assert!(
            exposed.split(',').any(|e| e.trim() == h),
            "{h} exposed: {exposed}"
        );
    }
    let body = r.bytes().await.unwrap();
    assert_eq!(body[0], 0, "first a data frame");
    let len = u32::from_be_bytes(body[1..5].try_into().unwrap()) as usize;
    let answer = pb::SolveResponse::decode(&body[5..5 + len]).unwrap();
    assert_eq!(answer.status, "ok");
    let trailer = &body[5 + len..];
    assert_eq!(trailer[0] & 0x80, 0x80, "then a trailer frame");
    let text = String::from_utf8_lossy(&trailer[5..]).to_lowercase();
    assert!(
        text.contains("grpc-status:0") || text.contains("grpc-status: 0"),
        "{text}"
    );
}

/// A browser's CORS preflight for grpc-web is answered with a max age, so that it is not
/// repeated before every call.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cors_preflights_may_be_cached() {
    let s = spawn(|_| {}).await;
    let r = reqwest::Client::new()
        .request(
            reqwest::Method::OPTIONS,
            url(&s, "/slopesteer.v1.Slopesteer/Solve"),
        )
        .header("origin", "http://example.test")
        .header("access-control-request-method", "POST")
        .header("access-control-request-headers", "content-type,x-grpc-web")
        .send()
        .await
        .unwrap();
    assert!(r.status().is_success(), "{}", r.status());
    assert_eq!(r.headers()["access-control-max-age"], "600");
}

/// Issue 9 item 5: the same request gives the same bytes whatever was asked before. Sweeps
/// (warm-started) neither read nor fill the solve cache, and a batch's rescue neighbourhood is
/// its own cells, cached or not.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn answers_do_not_depend_on_cache_history() {
    let s = spawn(|_| {}).await;
    let http = reqwest::Client::new();
    let ndjson = |body: Value| {
        let http = http.clone();
        let u = url(&s, "/v1/sweep");
        async move {
            let r = http
                .post(u)
                .header("accept", "application/x-ndjson")
                .json(&body)
                .send()
                .await
                .unwrap();
            assert_eq!(r.status(), 200);
            r.text().await.unwrap()
        }
    };
    // A heading sweep over 0..=360° (0° and 360° are the same question) through 60°.
    let mut sweep = request(12.0, 0.0);
    sweep["operating_point"]
        .as_object_mut()
        .unwrap()
        .remove("heading_deg");
    sweep["sweep"] = json!({ "parameter": "heading_deg", "from": 0.0, "to": 360.0, "step": 7.5 });
    let first = ndjson(sweep.clone()).await;
    let second = ndjson(sweep.clone()).await;
    assert_eq!(first.lines().count(), 49);
    assert!(
        first.lines().all(|l| l.starts_with("{\"value\"")),
        "{first}"
    );
    assert_eq!(first, second, "two identical NDJSON sweeps");
    // The JSON sweep gives the same points as the NDJSON one.
    let json_sweep: Value = post(&s, "/v1/sweep", &sweep).await.json().await.unwrap();
    let lines: Vec<Value> = first
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(json_sweep["points"].as_array().unwrap(), &lines);
    // A batch that overlaps it, twice, and on a fresh server: the same bytes.
    let cells: Vec<Value> = (0..40)
        .map(
            |k| json!({ "slope_deg": 12.0, "heading_deg": 7.5 * k as f64, "articulation_deg": 20 }),
        )
        .collect();
    let batch = json!({ "vehicle": { "preset": "bv206_class" },
                        "terrain": { "soil": { "preset": "dry_sand" } },
                        "model": { "preset": "paper" }, "cells": cells });
    let b1 = post(&s, "/v1/traversability", &batch)
        .await
        .text()
        .await
        .unwrap();
    let b2 = post(&s, "/v1/traversability", &batch)
        .await
        .text()
        .await
        .unwrap();
    let fresh = spawn(|_| {}).await;
    let b3 = post(&fresh, "/v1/traversability", &batch)
        .await
        .text()
        .await
        .unwrap();
    assert_eq!(b1, b2);
    assert_eq!(b1, b3, "a batch on a fresh server");
    // The single solve at 60° after all that is the cold solve's encoding, byte for byte.
    let req = request(12.0, 60.0);
    let r = post(&s, "/v1/solve", &req).await;
    assert_eq!(
        r.headers()["x-cache"],
        "hit",
        "the batch filled the cache with cold solves"
    );
    let bytes = r.bytes().await.unwrap();
    let p = slopesteer::wire::solve::parse_solve_request(req.to_string().as_bytes()).unwrap();
    let cold = slopesteer::model::solve(&p).unwrap();
    let want = serde_json::to_vec(&slopesteer::wire::response::SolveResponse::from(&cold)).unwrap();
    assert_eq!(bytes.as_ref(), want.as_slice());
}
