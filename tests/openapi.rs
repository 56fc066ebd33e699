//! The OpenAPI document against the service it describes:
//! - its routes are the router's routes, both ways, and each answers on the real server;
//! - every request example in it validates against its request schema, is answered 200 by the
//!   real server, and the answer (JSON, or each NDJSON line) validates against the response
//!   schema of its media type; error answers validate against `ErrorBody`;
//! - the numeric ranges it states are the validator's: a value at an inclusive bound is not
//!   refused for that field, a value just beyond any bound is, by name;
//! - every preset's values validate against the full schema of its kind, and the `*Input`
//!   schemas accept what the examples send.
//!
//! The document's validity against the OpenAPI 3.1 meta-schema, a generated client and
//! schemathesis' negative inputs are in `tests/openapi_tools.rs` (they need Python tools).

mod common;

use std::collections::BTreeSet;

use common::server::{post, spawn, url};
use serde_json::{Value, json};
use slopesteer::api::http::ROUTES;
use slopesteer::api::openapi::{document, example};
use slopesteer::wire::request::{parse_solve_value, preset_json, preset_names};

/// A validator for `#/components/schemas/{name}`, or for an inline schema of the document.
fn validator(schema: &Value) -> jsonschema::Validator {
    let doc = document();
    let mut root = schema.clone();
    if let Some(m) = root.as_object_mut() {
        m.insert(
            "$schema".into(),
            json!("https://json-schema.org/draft/2020-12/schema"),
        );
        m.insert("components".into(), doc["components"].clone());
    }
    jsonschema::validator_for(&root).expect("the schema compiles")
}

fn component(name: &str) -> jsonschema::Validator {
    assert!(
        document()["components"]["schemas"].get(name).is_some(),
        "no component {name}"
    );
    validator(&json!({ "$ref": format!("#/components/schemas/{name}") }))
}

fn assert_valid(v: &jsonschema::Validator, instance: &Value, what: &str) {
    let errors: Vec<String> = v
        .iter_errors(instance)
        .take(5)
        .map(|e| format!("{} at {}", e, e.instance_path()))
        .collect();
    assert!(errors.is_empty(), "{what}: {errors:#?}");
}

fn operation(method: &str, path: &str) -> &'static Value {
    document()["paths"]
        .get(path)
        .and_then(|p| p.get(method))
        .unwrap_or_else(|| panic!("{method} {path} is not in the document"))
}

fn response_schema(method: &str, path: &str, status: &str, media: &str) -> Value {
    operation(method, path)["responses"][status]["content"][media]["schema"].clone()
}

#[test]
fn the_documents_routes_are_the_routers_routes() {
    let documented: BTreeSet<(String, String)> = document()["paths"]
        .as_object()
        .expect("paths")
        .iter()
        .flat_map(|(path, ops)| {
            ops.as_object()
                .expect("operations")
                .keys()
                .map(move |m| (m.clone(), path.clone()))
        })
        .collect();
    let served: BTreeSet<(String, String)> = ROUTES
        .iter()
        .map(|(m, p)| (m.to_string(), p.to_string()))
        .collect();
    assert_eq!(documented, served);
    // Each operation has an id, a tag, and a 200 with content or a description.
    for (m, p) in &served {
        let op = operation(m, p);
        assert!(op["operationId"].is_string(), "{m} {p}: operationId");
        assert!(op["responses"]["200"].is_object(), "{m} {p}: 200");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_documented_route_answers_with_its_method() {
    let s = spawn(|_| {}).await;
    let client = reqwest::Client::new();
    for (method, path) in ROUTES {
        let concrete = path
            .replace("{kind}", "vehicle")
            .replace("{name}", "bv206_class");
        let r = match method {
            "get" => client.get(url(&s, &concrete)).send().await,
            "post" => {
                client
                    .post(url(&s, &concrete))
                    .header("content-type", "application/json")
                    .body("{}")
                    .send()
                    .await
            }
            other => panic!("method {other}"),
        }
        .expect("answers");
        let status = r.status().as_u16();
        // `{}` is no valid request anywhere: a POST route answers 400 with the error shape.
        assert!(
            status != 404 && status != 405,
            "{method} {path}: {status} (not routed)"
        );
        if method == "post" {
            assert_eq!(status, 400, "{path}");
            let body: Value = r.json().await.expect("JSON error");
            assert_valid(&component("ErrorBody"), &body, path);
        } else {
            assert_eq!(status, 200, "{path}");
        }
    }
    // A path the document does not list is not served.
    let r = client
        .get(url(&s, "/v1/nothing"))
        .send()
        .await
        .expect("answers");
    assert_eq!(r.status(), 404);
    s.shutdown();
}

/// (path, request example's schema name).
const EXAMPLES: [(&str, &str); 7] = [
    ("/v1/solve", "SolveRequest"),
    ("/v1/sweep", "SweepRequest"),
    ("/v1/traversability", "TraversabilityRequest"),
    ("/v1/envelope", "EnvelopeRequest"),
    ("/v1/costmap", "CostmapRequest"),
    ("/v1/terrain/map", "TerrainMapRequest"),
    ("/v1/terrain/route", "TerrainRouteRequest"),
];

#[test]
fn every_request_example_validates_against_its_schema() {
    for (path, schema) in EXAMPLES {
        let op = operation("post", path);
        let media = &op["requestBody"]["content"]["application/json"];
        assert_eq!(
            media["schema"]["$ref"],
            json!(format!("#/components/schemas/{schema}")),
            "{path}"
        );
        let ex = &media["example"];
        assert!(ex.is_object(), "{path}: no example");
        assert_valid(&component(schema), ex, path);
    }
}

#[test]
fn request_schemas_refuse_what_the_service_refuses_by_shape() {
    // An unknown field in a closed object, a wrong enum value, a wrong type: each is both a
    // schema violation and a 400 of the service (checked over HTTP in the next test).
    let solve = example("/v1/solve").expect("example");
    let v = component("SolveRequest");
    let mut unknown = solve.clone();
    unknown["vehicle"]["front"]["wheels"] = json!(4);
    assert!(!v.is_valid(&unknown));
    let mut bad_enum = solve.clone();
    bad_enum["operating_point"]["turn"] = json!("TURN_LEFT");
    assert!(!v.is_valid(&bad_enum));
    let mut bad_type = solve.clone();
    bad_type["terrain"]["slope_deg"] = json!("ten");
    assert!(!v.is_valid(&bad_type));
    let mut bad_preset = solve.clone();
    bad_preset["vehicle"]["preset"] = json!("tank");
    assert!(!v.is_valid(&bad_preset));
    for bad in [unknown, bad_enum, bad_type, bad_preset] {
        assert!(parse_solve_value(bad).is_err());
    }
}

/// The NDJSON or JSON answer of `path` to its example, validated against the document.
async fn check_answer(s: &slopesteer::api::server::Running, path: &str, accept: &str) {
    let body = example(path).expect("example");
    let r = reqwest::Client::new()
        .post(url(s, path))
        .header("accept", accept)
        .json(&body)
        .send()
        .await
        .expect("answers");
    assert_eq!(r.status(), 200, "{path} ({accept})");
    let ct = r
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_string();
    let media = ct.split(';').next().unwrap_or("").trim().to_string();
    let schema = response_schema("post", path, "200", &media);
    assert!(
        schema.is_object(),
        "{path}: answered {media}, which the document does not declare"
    );
    let v = validator(&schema);
    let text = r.text().await.expect("body");
    if media == "application/x-ndjson" {
        let mut lines = 0;
        for line in text.lines() {
            let value: Value = serde_json::from_str(line).expect("NDJSON line");
            assert_valid(&v, &value, &format!("{path} NDJSON line {lines}"));
            lines += 1;
        }
        assert!(lines > 0, "{path}: no NDJSON lines");
    } else {
        let value: Value = serde_json::from_str(&text).expect("JSON answer");
        assert_valid(&v, &value, &format!("{path} ({media})"));
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_example_is_answered_and_the_answer_validates() {
    let s = spawn(|_| {}).await;
    for (path, _) in EXAMPLES {
        check_answer(&s, path, "application/json").await;
    }
    check_answer(&s, "/v1/sweep", "application/x-ndjson").await;
    check_answer(&s, "/v1/traversability", "application/x-ndjson").await;
    // Answers with the other statuses and warnings: an infeasible turn, a right turn, a
    // PRESCRIBED closure, straight travel, uncertain soil, a reported invalid cell.
    let v = component("SolveResponse");
    let base = example("/v1/solve").expect("example");
    let variants = [
        json!({ "terrain": { "slope_deg": 45 } }),
        json!({ "operating_point": { "turn": "right", "heading_deg": 200 } }),
        json!({ "model": { "closure": "prescribed", "prescribed_ratios": [1.0, 1.0, 1.0] } }),
        json!({ "model": { "preset": "physical", "shear_law": "fjh" },
                "operating_point": { "articulation_deg": null, "curvature_per_m": 0 } }),
    ];
    let mut statuses = BTreeSet::new();
    for patch in variants {
        let mut req = base.clone();
        json_patch::merge(&mut req, &patch);
        let r = post(&s, "/v1/solve", &req).await;
        assert_eq!(r.status(), 200, "{patch}");
        let answer: Value = r.json().await.expect("JSON");
        assert_valid(&v, &answer, &patch.to_string());
        statuses.insert(answer["status"].as_str().unwrap_or("").to_string());
    }
    assert!(
        statuses.len() >= 2,
        "only {statuses:?}: no infeasible answer"
    );
    let mut batch = example("/v1/traversability").expect("example");
    batch["invalid_cells"] = json!("report");
    batch["cells"]
        .as_array_mut()
        .expect("cells")
        .push(json!({ "slope_deg": 70, "heading_deg": 0, "articulation_deg": 20 }));
    batch["soil_uncertainty"] =
        json!({ "samples": 4, "parameters": { "cohesion_pa": { "min": 500, "max": 1500 } } });
    assert_valid(&component("TraversabilityRequest"), &batch, "batch");
    let r = post(&s, "/v1/traversability", &batch).await;
    assert_eq!(r.status(), 200);
    let answer: Value = r.json().await.expect("JSON");
    assert_valid(&component("TraversabilityResponse"), &answer, "batch");
    assert!(
        answer["cells"]
            .as_array()
            .expect("cells")
            .iter()
            .any(|c| c["status"] == "invalid"),
        "no invalid cell reported"
    );
    // Errors of every kind have the ErrorBody shape.
    let mut bad = base.clone();
    bad["terrain"]["slope_deg"] = json!(70);
    let r = post(&s, "/v1/solve", &bad).await;
    assert_eq!(r.status(), 400);
    let err: Value = r.json().await.expect("JSON");
    assert_valid(&component("ErrorBody"), &err, "400");
    assert_eq!(err["violations"][0]["field"], "terrain.slope_deg");
    let r = reqwest::Client::new()
        .get(url(&s, "/v1/presets/vehicle/tank"))
        .send()
        .await
        .expect("answers");
    assert_eq!(r.status(), 404);
    let err: Value = r.json().await.expect("JSON");
    assert_valid(&component("ErrorBody"), &err, "404");
    let r = reqwest::Client::new()
        .get(url(&s, "/v1/presets"))
        .send()
        .await
        .expect("answers");
    let presets: Value = r.json().await.expect("JSON");
    assert_valid(&component("PresetsResponse"), &presets, "presets");
    s.shutdown();
}

#[test]
fn every_preset_validates_against_the_full_schema_of_its_kind() {
    for (kind, schema) in [("vehicle", "Vehicle"), ("soil", "Soil"), ("model", "Model")] {
        let v = component(schema);
        let names = preset_names(kind);
        assert!(!names.is_empty());
        for name in names {
            let values = preset_json(kind, name).expect("preset");
            assert_valid(&v, &values, &format!("{kind} preset {name}"));
        }
    }
}

/// (component, dotted request path prefix) of the solve request's numeric fields.
const RANGED: [(&str, &str); 8] = [
    ("Unit", "vehicle.front"),
    ("Unit", "vehicle.rear"),
    ("Track", "vehicle.track"),
    ("Joint", "vehicle.joint"),
    ("Steering", "vehicle.steering"),
    ("Soil", "terrain.soil"),
    ("TerrainInput", "terrain"),
    ("OperatingPoint", "operating_point"),
];

fn set(req: &mut Value, dotted: &str, x: f64) {
    let mut at = req;
    let parts: Vec<&str> = dotted.split('.').collect();
    for p in &parts[..parts.len() - 1] {
        at = &mut at[*p];
    }
    let last = parts[parts.len() - 1];
    at[last] = json!(x);
    // The operating point has one steer input: the field under test replaces the example's.
    if ["articulation_deg", "radius_m", "curvature_per_m"].contains(&last) {
        let op = at.as_object_mut().expect("operating point");
        op.retain(|k, _| {
            k == last || !["articulation_deg", "radius_m", "curvature_per_m"].contains(&k.as_str())
        });
    }
}

fn refused_fields(req: Value) -> Vec<String> {
    match parse_solve_value(req) {
        Ok(_) => Vec::new(),
        Err(e) => e.violations.into_iter().map(|v| v.field).collect(),
    }
}

#[test]
fn documented_ranges_are_the_validators_ranges() {
    let doc = document();
    // The physical model, so that straight travel (curvature 0) is valid at its bound.
    let mut base = example("/v1/solve").expect("example");
    json_patch::merge(
        &mut base,
        &json!({ "model": { "preset": "physical", "shear_law": "fjh" } }),
    );
    let mut checked = 0;
    for (schema, prefix) in RANGED {
        let props = doc["components"]["schemas"][schema]["properties"]
            .as_object()
            .unwrap_or_else(|| panic!("{schema} has properties"));
        for (name, p) in props {
            let field = format!("{prefix}.{name}");
            let bounds = [
                ("minimum", true, -1.0),
                ("maximum", true, 1.0),
                ("exclusiveMinimum", false, -1.0),
                ("exclusiveMaximum", false, 1.0),
            ];
            for (key, inclusive, side) in bounds {
                let Some(b) = p.get(key).and_then(Value::as_f64) else {
                    continue;
                };
                let beyond = b + side * (b.abs() * 1e-6).max(1e-9);
                let mut out = base.clone();
                set(&mut out, &field, beyond);
                assert!(
                    refused_fields(out).contains(&field),
                    "{field} = {beyond} (beyond {key} {b}) is not refused by name"
                );
                let mut at = base.clone();
                set(&mut at, &field, b);
                let refused = refused_fields(at).contains(&field);
                assert_eq!(
                    refused, !inclusive,
                    "{field} = {b} ({key}): refused {refused}"
                );
                checked += 1;
            }
        }
    }
    // Every bound stated for these fields was exercised (and there are many).
    assert!(checked >= 40, "only {checked} bounds checked");
}

#[test]
fn input_schemas_take_every_field_of_the_full_schema_and_a_preset() {
    let schemas = &document()["components"]["schemas"];
    for (full, input, preset) in [
        ("Vehicle", "VehicleInput", true),
        ("Unit", "UnitInput", false),
        ("Track", "TrackInput", false),
        ("Joint", "JointInput", false),
        ("Steering", "SteeringInput", false),
        ("Soil", "SoilInput", true),
        ("Model", "ModelInput", true),
    ] {
        let f: BTreeSet<&String> = schemas[full]["properties"]
            .as_object()
            .expect("full")
            .keys()
            .collect();
        let mut i: BTreeSet<&String> = schemas[input]["properties"]
            .as_object()
            .expect("input")
            .keys()
            .collect();
        let preset_key = "preset".to_string();
        assert_eq!(i.remove(&preset_key), preset, "{input}: preset");
        assert_eq!(f, i, "{input} vs {full}");
        assert!(schemas[input].get("required").is_none(), "{input}");
        assert!(
            !schemas[full]["required"]
                .as_array()
                .is_none_or(|r| r.is_empty()),
            "{full} requires its fields"
        );
    }
    // A request that gives only a preset is valid, and so is one with every field and no
    // preset; one without a preset but with a missing field is the service's 400, which the
    // Input schema cannot express (documented in its description).
    let v = component("SolveRequest");
    let minimal = json!({
        "vehicle": { "preset": "bv206_class" },
        "terrain": { "slope_deg": 10, "soil": { "preset": "dry_sand" } },
        "operating_point": { "heading_deg": 0, "articulation_deg": 20 },
        "model": { "preset": "paper" }
    });
    assert_valid(&v, &minimal, "presets only");
    assert!(parse_solve_value(minimal).is_ok());
}

/// Every property name of every schema: the answer writer (`src/wire/json_out.rs`) copies
/// struct field names into the JSON text without escaping, which is right only for names made
/// of ASCII letters, digits and `_`.
#[test]
fn every_property_name_needs_no_json_escaping() {
    fn walk(v: &Value, names: &mut BTreeSet<String>) {
        match v {
            Value::Object(m) => {
                for (k, x) in m {
                    match (k.as_str(), x) {
                        // A schema's property map: its keys are names, its values schemas
                        // (a property may itself be called `properties`, as GeoJSON's is).
                        ("properties", Value::Object(props)) => {
                            names.extend(props.keys().cloned());
                            props.values().for_each(|p| walk(p, names));
                        }
                        _ => walk(x, names),
                    }
                }
            }
            Value::Array(a) => a.iter().for_each(|x| walk(x, names)),
            _ => {}
        }
    }
    let mut names = BTreeSet::new();
    walk(document(), &mut names);
    assert!(names.len() > 150, "only {} property names", names.len());
    let bad: Vec<&String> = names
        .iter()
        .filter(|n| !n.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_'))
        .collect();
    assert!(bad.is_empty(), "names that need escaping: {bad:?}");
    assert!(names.contains("bulldozing_moment_n_m"));
}
