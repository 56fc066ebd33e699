//! The OpenAPI 3.1 document of the HTTP API: the paths come from the handlers'
//! `#[utoipa::path]` annotations in `http`, the schemas from the wire DTOs' `ToSchema` derives
//! (field doc comments are the descriptions, with units and ranges), plus the shapes that have
//! no typed value of their own: multipart forms, the map's and the route's answers
//! ([`super::request_schemas`]).
//!
//! Two things are added after generation (see [`document`]):
//! - the `*Input` schemas of what a request may send for `vehicle`, `soil` and `model`: the full
//!   DTO's properties, none required, plus `preset` (docs/api.md: the named preset is the base and
//!   every field given overrides it, RFC 7396). They are derived from the full schemas, so both
//!   stay one list of fields;
//! - the docs/api.md examples (the files under `examples/`) as the request bodies' examples.

use serde_json::{Map, Value, json};

use crate::wire::request::preset_names;

/// The `*Input` schemas derived from the full ones: (full, input, preset kind).
const INPUTS: [(&str, &str, Option<&str>); 7] = [
    ("Vehicle", "VehicleInput", Some("vehicle")),
    ("Unit", "UnitInput", None),
    ("Track", "TrackInput", None),
    ("Joint", "JointInput", None),
    ("Steering", "SteeringInput", None),
    ("Soil", "SoilInput", Some("soil")),
    ("Model", "ModelInput", Some("model")),
];

/// The rules between a vehicle's fields that a JSON Schema cannot state (model §1), as the
/// vehicle's description says them; `tests/openapi/schemathesis_hooks.py` keeps schemathesis'
/// positive cases within them.
const CROSS_FIELD_RULES: &str = " Rules between fields, on the vehicle after the merge (model §1): \
     `track.width_m < track.gauge_m`; for each unit `|cg_lateral_offset_m| < track.gauge_m / 2`, \
     `|cg_longitudinal_offset_m| < track.contact_length_m / 2` and \
     `track.contact_length_m / 2 < joint_distance_m ≤ 20`; `steering.rod_m < steering.bore_m`. \
     A request that breaks one is answered 400 naming the field.";

/// Rewrites `$ref`s to the full schemas into their `*Input` forms.
fn to_input_refs(v: &mut Value) {
    match v {
        Value::Object(m) => {
            if let Some(Value::String(r)) = m.get_mut("$ref") {
                for (full, input, _) in INPUTS {
                    if r == &format!("#/components/schemas/{full}") {
                        *r = format!("#/components/schemas/{input}");
                    }
                }
            }
            m.values_mut().for_each(to_input_refs);
        }
        Value::Array(a) => a.iter_mut().for_each(to_input_refs),
        _ => {}
    }
}

fn add_inputs(schemas: &mut Map<String, Value>) {
    for (full, input, preset) in INPUTS {
        let Some(mut s) = schemas.get(full).cloned() else {
            continue;
        };
        let Some(obj) = s.as_object_mut() else {
            continue;
        };
        obj.remove("required");
        let mut text = format!(
            "`{full}` as a request gives it: every field of `{full}` is optional here, and a \
             field given overrides the base (RFC 7396 merge patch)."
        );
        if let Some(kind) = preset {
            text.push_str(
                " The base is the preset named by `preset`; without a preset every field of the \
                 full schema is required.",
            );
            let names = preset_names(kind);
            if let Some(Value::Object(props)) = obj.get_mut("properties") {
                props.insert(
                    "preset".into(),
                    json!({
                        "type": "string",
                        "enum": names,
                        "description": format!("The {kind} preset to start from (GET /v1/presets/{kind}/{{name}} shows its values)."),
                    }),
                );
            }
        }
        if full == "Vehicle" {
            text.push_str(CROSS_FIELD_RULES);
        }
        if full == "Soil" {
            text.push_str(
                " Rule between fields, on the soil after the merge (model §1.3): \
                 `shoe_friction_angle_deg ≤ friction_angle_deg` and their sum below 90.",
            );
        }
        obj.insert("description".into(), json!(text));
        to_input_refs(&mut s);
        if preset.is_some() {
            // What the server enforces: a preset, or every field of the full schema.
            s["anyOf"] = json!([
                { "required": ["preset"] },
                { "$ref": format!("#/components/schemas/{full}") },
            ]);
        }
        schemas.insert(input.into(), s);
    }
}

/// The docs/api.md examples as the request bodies' examples: (path, example).
fn examples() -> Vec<(&'static str, Value)> {
    let file = |text: &str| serde_json::from_str::<Value>(text).expect("examples/ is JSON");
    let solve = file(include_str!("../../examples/solve_request.json"));
    let mut sweep = solve.clone();
    sweep["operating_point"]
        .as_object_mut()
        .expect("operating point")
        .remove("heading_deg");
    sweep["sweep"] = json!({ "parameter": "heading_deg", "from": 0, "to": 360, "step": 30 });
    let mut map = file(include_str!("../../examples/terrain/map_request.json"));
    map["dem"] = json!({
        "rows": 3, "cols": 3, "cell_size_m": [10.0, 10.0], "origin": [0.0, 30.0],
        "elevation_m": [3.6, 3.6, 3.6, 1.8, 1.8, 1.8, 0.0, 0.0, 0.0]
    });
    map["outputs"] = json!(["summary", "layers"]);
    // The grids of the envelope and cost-layer examples are coarser than the files' (30° and
    // 5° steps): what Swagger's "try it out" sends should answer at once.
    let mut envelope = file(include_str!("../../examples/envelope_request.json"));
    envelope["headings"] = json!({ "from": 0, "to": 330, "step": 30 });
    let mut costmap = file(include_str!("../../examples/costmap_request.json"));
    costmap["headings"] = json!({ "from": 0, "to": 330, "step": 30 });
    costmap["slopes"] = json!({ "from": 0, "to": 30, "step": 5 });
    let mut route = file(include_str!("../../examples/terrain/route_request.json"));
    route["dem"] = map["dem"].clone();
    route["route"]["coordinates"] = json!([[5.0, 5.0], [25.0, 25.0]]);
    route["sample_spacing_m"] = json!(5.0);
    route["curvature_window_m"] = json!(10.0);
    vec![
        ("/v1/solve", solve),
        ("/v1/sweep", sweep),
        (
            "/v1/traversability",
            file(include_str!("../../examples/traverse_request.json")),
        ),
        ("/v1/envelope", envelope),
        ("/v1/costmap", costmap),
        ("/v1/terrain/map", map),
        ("/v1/terrain/route", route),
    ]
}

/// The example request body of `path` (the one the document shows), for tests and clients.
pub fn example(path: &str) -> Option<Value> {
    examples()
        .into_iter()
        .find(|(p, _)| *p == path)
        .map(|e| e.1)
}

/// Binary answers (GeoTIFF, zip, PNG, the cost grid) as what they are: a byte string of their
/// media type (OpenAPI 3.1 §4.8.14), not the array of integers utoipa writes for `Vec<u8>`.
fn binary_media(doc: &mut Value) {
    let Some(Value::Object(paths)) = doc.get_mut("paths") else {
        return;
    };
    for op in paths.values_mut().filter_map(Value::as_object_mut) {
        for op in op.values_mut() {
            let Some(Value::Object(responses)) = op.get_mut("responses") else {
                continue;
            };
            for r in responses.values_mut() {
                let Some(Value::Object(content)) = r.get_mut("content") else {
                    continue;
                };
                for (media, body) in content.iter_mut() {
                    if !media.contains("json") && media != "text/plain" {
                        body["schema"] = json!({
                            "type": "string",
                            "format": "binary",
                            "contentMediaType": media,
                        });
                    }
                }
            }
        }
    }
}

/// The `request` part of the multipart map and route bodies as what it is: the JSON request
/// without `dem` (which is the `dem` part), sent as `application/json`.
fn multipart_parts(doc: &mut Value) {
    for (multipart, json_request) in [
        ("TerrainMapMultipart", "TerrainMapRequest"),
        ("TerrainRouteMultipart", "TerrainRouteRequest"),
    ] {
        let Some(mut request) = doc
            .pointer(&format!("/components/schemas/{json_request}"))
            .cloned()
        else {
            continue;
        };
        if let Some(Value::Object(props)) = request.get_mut("properties") {
            props.remove("dem");
        }
        if let Some(Value::Array(required)) = request.get_mut("required") {
            required.retain(|r| r != "dem");
        }
        request["description"] = json!("The request JSON without `dem` (the `dem` part).");
        if let Some(part) = doc.pointer_mut(&format!(
            "/components/schemas/{multipart}/properties/request"
        )) {
            *part = request;
        }
    }
    let Some(Value::Object(paths)) = doc.get_mut("paths") else {
        return;
    };
    for path in ["/v1/terrain/map", "/v1/terrain/route"] {
        if let Some(media) = paths
            .get_mut(path)
            .and_then(|p| p.pointer_mut("/post/requestBody/content/multipart~1form-data"))
        {
            media["encoding"] = json!({ "request": { "contentType": "application/json" } });
        }
    }
}

/// A property schema without `null` among its types: `[T, "null"]` → `T`, and a `oneOf` or
/// `anyOf` of `{ "type": "null" }` and one other → that other.
fn not_null(p: &mut Value) {
    if let Some(Value::Array(types)) = p.get_mut("type") {
        types.retain(|t| t != "null");
        if types.len() == 1 {
            p["type"] = types[0].clone();
        }
        return;
    }
    for key in ["oneOf", "anyOf"] {
        if let Some(Value::Array(alts)) = p.get(key) {
            let rest: Vec<Value> = alts
                .iter()
                .filter(|a| a.get("type").and_then(Value::as_str) != Some("null"))
                .cloned()
                .collect();
            if rest.len() == 1 && alts.len() == 2 {
                let obj = p.as_object_mut().expect("object");
                obj.remove(key);
                let keep = rest.into_iter().next().expect("one");
                for (k, v) in keep.as_object().cloned().unwrap_or_default() {
                    obj.entry(k).or_insert(v);
                }
            }
        }
    }
}

/// The soil legend's keys as a pattern (class codes 1–255), on every legend in `v` (utoipa's
/// `Schema` has no `propertyNames`).
fn legend_keys(v: &mut Value) {
    match v {
        Value::Object(m) => {
            let legend = m
                .get("additionalProperties")
                .and_then(|a| a.get("$ref"))
                .and_then(Value::as_str)
                == Some("#/components/schemas/SoilInput");
            if legend {
                m.insert(
                    "propertyNames".into(),
                    json!({ "pattern": "^(25[0-5]|2[0-4][0-9]|1[0-9][0-9]|[1-9][0-9]?)$" }),
                );
            }
            m.values_mut().for_each(legend_keys);
        }
        Value::Array(a) => a.iter_mut().for_each(legend_keys),
        _ => {}
    }
}

/// What the server enforces of the requests, said in the schema where JSON Schema can say it
/// without conditionals (which schemathesis does not generate from). The rest is said in
/// words: between a vehicle's fields and its preset ([`CROSS_FIELD_RULES`]), and between a
/// request's members ([`MEMBER_RULES`]); `tests/openapi/schemathesis_hooks.py` keeps the
/// positive cases within them.
/// - in the nested objects of the map and route requests (`directions`, `motion`, a route), a
///   member is absent or a value, never `null`;
/// - a solve's `terrain.slope_deg` and `operating_point.heading_deg` are required, and a solve
///   has exactly one of `articulation_deg`, `radius_m` and `curvature_per_m`;
/// - a multipart body has no parts but `request`, `dem` and `soil_map`;
/// - a map's `directions` has exactly one of `count` and `azimuths_deg`;
/// - the JSON form of a map or route has its `dem`, whose `cell_size_m` and `origin` are pairs;
///   a route vertex is `[x, y]` or `[x, y, z]`;
/// - a batch has at least one cell;
/// - the soil ranges of model §1.3 (they hold for a rigid soil's record too), and a soil legend's
///   keys are class codes;
/// - a count (`dem.rows`, `dem.cols`, `directions.count`, `soil_uncertainty.samples`) may be
///   written `52.0`, which JSON Schema's `integer` includes.
fn request_rules(doc: &mut Value) {
    legend_keys(doc);
    let Some(Value::Object(out)) = doc.pointer_mut("/components/schemas") else {
        return;
    };
    for name in ["MapDirections", "MapMotion", "MapLattice", "RouteGeometry"] {
        if let Some(Value::Object(props)) = out.get_mut(name).and_then(|s| s.get_mut("properties"))
        {
            props.values_mut().for_each(not_null);
        }
    }
    if let Some(r) = out.get_mut("SolveRequest") {
        r["properties"]["terrain"] = json!({
            "allOf": [
                { "$ref": "#/components/schemas/TerrainInput" },
                { "required": ["slope_deg"], "properties": { "slope_deg": {
                    "type": "number", "minimum": 0.0, "exclusiveMaximum": 60.0 } } },
            ],
            "description": "Slope and soil.",
        });
    }
    // `required` of a typed request's member means a number too: `null` is its absence.
    let given = |k: &str| json!({ "required": [k], "properties": { k: { "type": "number" } } });
    let one_steer = json!([
        given("articulation_deg"),
        given("radius_m"),
        given("curvature_per_m"),
    ]);
    if let Some(r) = out.get_mut("SolveRequest") {
        r["properties"]["operating_point"] = json!({
            "allOf": [
                { "$ref": "#/components/schemas/OperatingPoint" },
                { "allOf": [given("heading_deg")], "oneOf": one_steer },
            ],
            "description": "Heading, exactly one steer input, speed, acceleration, turn side.",
        });
    }
    // The typed requests refuse members they do not know.
    for name in [
        "SolveRequest",
        "SweepRequest",
        "TraversabilityRequest",
        "TerrainMapRequest",
        "TerrainRouteRequest",
        "VehicleInput",
        "UnitInput",
        "TrackInput",
        "JointInput",
        "SteeringInput",
        "SoilInput",
        "ModelInput",
        "TerrainInput",
        "OperatingPoint",
        "EnvelopeRequest",
        "CostmapRequest",
        "InlineDemDto",
        "MapDirections",
        "MapMotion",
        "MapLattice",
        "RouteGeometry",
        "ValueGrid",
        "SweepSpec",
    ] {
        if let Some(r) = out.get_mut(name) {
            r["additionalProperties"] = json!(false);
        }
    }
    for name in ["TerrainMapMultipart", "TerrainRouteMultipart"] {
        if let Some(r) = out
            .get_mut(name)
            .and_then(|m| m.pointer_mut("/properties/request"))
        {
            r["additionalProperties"] = json!(false);
        }
    }
    if let Some(Value::Object(props)) = out
        .get_mut("InlineDemDto")
        .and_then(|d| d.get_mut("properties"))
    {
        for pair in ["cell_size_m", "origin"] {
            if let Some(p) = props.get_mut(pair) {
                p["minItems"] = json!(2);
                p["maxItems"] = json!(2);
            }
        }
        if let Some(items) = props
            .get_mut("cell_size_m")
            .and_then(|p| p.get_mut("items"))
        {
            items["exclusiveMinimum"] = json!(0.0);
        }
    }
    for name in ["TerrainMapMultipart", "TerrainRouteMultipart"] {
        if let Some(m) = out.get_mut(name) {
            m["additionalProperties"] = json!(false);
        }
    }
    for (name, rules) in MEMBER_RULES {
        if let Some(Value::Object(r)) = out.get_mut(name) {
            let d = r.entry("description").or_insert_with(|| json!(""));
            let text = format!(
                "{} Rules between members: {rules}",
                d.as_str().unwrap_or("")
            );
            *d = json!(text.trim_start());
        }
    }
    for name in ["TerrainMapRequest", "TerrainRouteRequest"] {
        if let Some(r) = out.get_mut(name) {
            if let Some(Value::Array(req)) = r.get_mut("required") {
                req.push(json!("dem"));
            }
            if let Some(d) = r.pointer_mut("/properties/dem") {
                not_null(d);
            }
        }
    }
    if let Some(r) = out.get_mut("TraversabilityRequest") {
        r["properties"]["cells"]["minItems"] = json!(1);
    }
    if let Some(d) = out.get_mut("MapDirections") {
        // `oneOf`: exactly one branch holds, so not both.
        d["oneOf"] = json!([{ "required": ["count"] }, { "required": ["azimuths_deg"] }]);
        d["properties"]["azimuths_deg"]["minItems"] = json!(1);
    }
    if let Some(c) = out.get_mut("RouteGeometry") {
        c["properties"]["coordinates"]["items"] = json!({
            "type": "array", "items": { "type": "number" }, "minItems": 2, "maxItems": 3,
            "description": "[x, y] in the DEM's CRS (a third value, elevation, is ignored)."
        });
    }
    if let Some(p) = out
        .get_mut("SoilUncertainty")
        .and_then(|u| u.pointer_mut("/properties/parameters"))
    {
        p["minProperties"] = json!(1);
        let names = crate::model::planning::uncertain::SOIL_PARAMETERS.map(|(_, n)| n);
        p["propertyNames"] = json!({ "enum": names });
    }
    if let Some(p) = out
        .get_mut("TerrainInput")
        .and_then(|t| t.pointer_mut("/properties/slope_deg"))
    {
        not_null(p);
    }
    for name in ["Soil", "SoilInput"] {
        let Some(Value::Object(props)) = out.get_mut(name).and_then(|s| s.get_mut("properties"))
        else {
            continue;
        };
        for (field, range) in [
            ("n", json!({ "minimum": 0.1, "maximum": 2.0 })),
            ("kc", json!({ "minimum": 0.0, "maximum": 1e9 })),
            ("kphi", json!({ "exclusiveMinimum": 0.0, "maximum": 1e12 })),
            ("cohesion_pa", json!({ "minimum": 0.0, "maximum": 1e6 })),
            (
                "friction_angle_deg",
                json!({ "minimum": 0.0, "maximum": 50.0 }),
            ),
            (
                "unit_weight_n_per_m3",
                json!({ "minimum": 1000.0, "maximum": 25000.0 }),
            ),
            // At most `friction_angle_deg`: a rule between fields (see `MEMBER_RULES`).
            ("shoe_friction_angle_deg", json!({ "minimum": 0.0 })),
        ] {
            if let (Some(Value::Object(p)), Value::Object(r)) = (props.get_mut(field), range) {
                p.extend(r);
            }
        }
    }
}

/// The rules between a request's members that the schema leaves to words (they depend on
/// another member's value), by request schema.
const MEMBER_RULES: [(&str, &str); 6] = [
    (
        "SweepRequest",
        "`terrain.slope_deg` and `operating_point.heading_deg` are required unless swept; \
         `operating_point` has exactly one of `articulation_deg`, `radius_m` and \
         `curvature_per_m`, or none when one of them is swept.",
    ),
    (
        "EnvelopeRequest",
        "with `quantity: max_slope` (the default) no `terrain.slope_deg` and exactly one of \
         `articulation_deg`, `radius_m` and `curvature_per_m`; with `min_radius` \
         `terrain.slope_deg` and none of them; `headings` has at most 3 600 values.",
    ),
    (
        "CostmapRequest",
        "no `terrain.slope_deg` (the columns are the slopes); exactly one of \
         `articulation_deg`, `radius_m` and `curvature_per_m`.",
    ),
    (
        "TraversabilityRequest",
        "no `terrain.slope_deg` (each cell has its slope); with `invalid_cells: reject` (the \
         default) every cell is valid (the operating point's ranges, a slope in [0, 60), \
         exactly one of `articulation_deg`, `radius_m` and `curvature_per_m`), with `report` an \
         invalid cell is answered `invalid` in its place.",
    ),
    (
        "TerrainMapRequest",
        "either `soil`, or `soil_classes` with `soil_map`; straight travel (`motion` without \
         a turn) needs `model.shear_law` fjh or mcjh.",
    ),
    (
        "TerrainRouteRequest",
        "either `soil`, or `soil_classes` with `soil_map`; the route meets the DEM; \
         `model.shear_law` is fjh or mcjh (a route runs straight in places).",
    ),
];

/// The finished document as JSON (built once per process).
pub fn document() -> &'static Value {
    static DOC: std::sync::OnceLock<Value> = std::sync::OnceLock::new();
    DOC.get_or_init(|| {
        use utoipa::OpenApi;
        let mut doc = serde_json::to_value(super::http::ApiDoc::openapi())
            .expect("the OpenAPI document serialises");
        if let Some(Value::Object(schemas)) = doc.pointer_mut("/components/schemas") {
            add_inputs(schemas);
        }
        binary_media(&mut doc);
        multipart_parts(&mut doc);
        request_rules(&mut doc);
        for (path, example) in examples() {
            if let Some(Value::Object(media)) = doc.pointer_mut(&format!(
                "/paths/{}/post/requestBody/content/application~1json",
                path.replace('/', "~1")
            )) {
                media.insert("example".into(), example);
            }
        }
        doc
    })
}
