//! HTTP/JSON transport (axum): decode, validate, call the [`Service`], encode.

use std::sync::Arc;

use axum::body::{Body, Bytes};
use axum::extract::rejection::BytesRejection;
use axum::extract::{DefaultBodyLimit, Path, Request, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Extension, Json, Router};
use futures::StreamExt;
use serde_json::{Value, json};

use super::request_schemas::{
    HealthStatus, PresetsResponse, TerrainMapMultipart, TerrainMapResponse, TerrainRouteMultipart,
    TerrainRouteResponse,
};
use super::{Arrival, CacheStatus, Service, with_deadline};
use crate::metrics;
use crate::wire::batch::TraversabilityRequest;
use crate::wire::batch::{CellOut, TraversabilityResponse, parse_traversability_admitted};
use crate::wire::costgrid::CostmapRequest;
use crate::wire::costgrid::{
    COSTGRID_MEDIA_TYPE, CostGridResponse, costgrid_binary, costgrid_response,
    parse_costgrid_request,
};
use crate::wire::envelope::EnvelopeRequest;
use crate::wire::envelope::{EnvelopeResponse, envelope_response, parse_envelope_request};
use crate::wire::request::SolveRequestInput as SolveRequest;
use crate::wire::request::{preset_json, preset_names};
use crate::wire::response::SolveResponse;
use crate::wire::solve::parse_solve_request;
use crate::wire::sweep::SweepRequest;
use crate::wire::sweep::{SweepPointOut, SweepResponse, parse_sweep_request};
use crate::wire::terrain_map::MapRequestDto as TerrainMapRequest;
use crate::wire::terrain_route::RouteRequestDto as TerrainRouteRequest;
use crate::wire::{ErrorBody, ErrorKind, ServiceError, json_out};

/// The OpenAPI 3.1 document of the HTTP API, generated from the handlers.
#[derive(utoipa::OpenApi)]
#[openapi(
    info(
        title = "slopesteer",
        description = "Steady slope steering of articulated tracked vehicles (BV206/BvS10 class): \
                       whether, and at what cost, the vehicle holds a steady turn on a slope of a \
                       given soil. SI units, angles in degrees. Errors have one JSON shape \
                       (`ErrorBody`); an infeasible turn is an answer, not an error. The same \
                       calls are served over gRPC (package `slopesteer.v1`, see proto/). Sections cited as \
                       `model §N` and `terrain §N` are those of docs/model.md and \
                       docs/terrain.md in the repository."
    ),
    components(schemas(
        ErrorBody,
        crate::wire::terrain_map::LatticeStepsDto,
        super::request_schemas::RouteSampleProperties,
        super::request_schemas::RouteSummaryProperties,
        crate::wire::request::VehicleDto,
        crate::wire::request::SoilDto,
        crate::wire::request::ModelDto,
        SolveRequest,
        SweepRequest,
        TraversabilityRequest,
        EnvelopeRequest,
        CostmapRequest,
        TerrainMapRequest,
        TerrainMapMultipart,
        TerrainMapResponse,
        TerrainRouteRequest,
        TerrainRouteMultipart,
        TerrainRouteResponse,
        PresetsResponse,
        HealthStatus
    )),
    paths(
        solve,
        sweep,
        traversability,
        envelope,
        costmap,
        terrain_map,
        terrain_route,
        presets,
        preset,
        healthz,
        readyz,
        metrics_text
    )
)]
pub struct ApiDoc;

/// The error answers every JSON route shares, for the OpenAPI document.
#[derive(utoipa::IntoResponses)]
#[allow(dead_code)]
enum JsonErrors {
    /// invalid input: names each offending field and its allowed range
    #[response(status = 400)]
    InvalidArgument(ErrorBody),
    /// body too large
    #[response(status = 413)]
    PayloadTooLarge(ErrorBody),
    /// content-type is not application/json
    #[response(status = 415)]
    UnsupportedMediaType(ErrorBody),
    /// overloaded (retry-after)
    #[response(status = 503)]
    Overloaded(ErrorBody),
    /// deadline exceeded
    #[response(status = 504)]
    DeadlineExceeded(ErrorBody),
}

/// NDJSON media type.
pub const NDJSON: &str = "application/x-ndjson";

/// HTTP's encoded answers of `/v1/solve`: request body → response body.
pub type HttpAnswers = crate::service::answers::AnswerCache<Bytes, Bytes>;

/// What the HTTP handlers share: the service, and this transport's answer cache.
#[derive(Clone, axum::extract::FromRef)]
pub struct HttpState {
    /// The use cases.
    pub svc: Arc<Service>,
    /// Encoded answers of repeated identical solve requests.
    pub answers: Arc<HttpAnswers>,
}

/// Every route of the HTTP API as (method, path): what [`routes`] serves and what the OpenAPI
/// document lists (`tests/openapi.rs` holds the two equal, and calls each route).
pub const ROUTES: [(&str, &str); 12] = [
    ("post", "/v1/solve"),
    ("post", "/v1/sweep"),
    ("post", "/v1/traversability"),
    ("post", "/v1/envelope"),
    ("post", "/v1/costmap"),
    ("post", "/v1/terrain/map"),
    ("post", "/v1/terrain/route"),
    ("get", "/v1/presets"),
    ("get", "/v1/presets/{kind}/{name}"),
    ("get", "/healthz"),
    ("get", "/readyz"),
    ("get", "/metrics"),
];

/// The handler of one of [`ROUTES`].
fn route(path: &str, svc: &Arc<Service>) -> axum::routing::MethodRouter<HttpState> {
    match path {
        "/v1/solve" => post(solve),
        "/v1/sweep" => post(sweep),
        "/v1/traversability" => post(traversability)
            .layer(DefaultBodyLimit::max(svc.config.max_batch_body_bytes))
            .layer(axum::middleware::from_fn_with_state(
                svc.clone(),
                admit_batch_body,
            )),
        "/v1/envelope" => post(envelope),
        "/v1/costmap" => post(costmap),
        "/v1/terrain/map" => post(terrain_map)
            .layer(DefaultBodyLimit::max(svc.config.max_map_body_bytes))
            .layer(axum::middleware::from_fn_with_state(
                svc.clone(),
                admit_terrain_body,
            )),
        "/v1/terrain/route" => post(terrain_route)
            .layer(DefaultBodyLimit::max(svc.config.max_map_body_bytes))
            .layer(axum::middleware::from_fn_with_state(
                svc.clone(),
                admit_terrain_body,
            )),
        "/v1/presets" => get(presets),
        "/v1/presets/{kind}/{name}" => get(preset),
        "/healthz" => get(healthz),
        "/readyz" => get(readyz),
        "/metrics" => get(metrics_text),
        other => unreachable!("{other} is not in ROUTES"),
    }
}

/// The HTTP routes (without gRPC, OpenAPI and the fallbacks; see `server`).
pub fn routes(svc: Arc<Service>) -> Router {
    // A quarter of the cache budget for the encoded answers of repeated identical requests.
    let answers = Arc::new(HttpAnswers::new(
        svc.config.cache_mib * 1024 * 1024 / 4,
        |k, v| (k.len() + v.len()) as u32,
    ));
    let state = HttpState {
        svc: svc.clone(),
        answers,
    };
    ROUTES
        .iter()
        .fold(Router::new(), |r, (_, path)| {
            r.route(path, route(path, &svc))
        })
        .with_state(state)
}

/// The operations port's routes (`--ops-listen`): health, readiness and metrics only.
pub fn ops_routes(svc: Arc<Service>) -> Router {
    Router::new()
        .route("/healthz", get(healthz))
        .route("/readyz", get(readyz))
        .route("/metrics", get(metrics_text))
        .with_state(svc)
}

/// What every JSON route reads first: the body (a JSON content type, within the route's body
/// limit), the other headers, and the deadline counted from the request's arrival.
struct JsonCall {
    body: Bytes,
    headers: HeaderMap,
    deadline: std::time::Duration,
}

impl<S> axum::extract::FromRequest<S> for JsonCall
where
    S: Send + Sync,
    Arc<Service>: axum::extract::FromRef<S>,
{
    type Rejection = ServiceError;

    async fn from_request(req: Request, state: &S) -> Result<Self, ServiceError> {
        let svc = <Arc<Service> as axum::extract::FromRef<S>>::from_ref(state);
        let arrival = req.extensions().get::<Arrival>().copied();
        let (mut parts, body) = req.into_parts();
        let headers = std::mem::take(&mut parts.headers);
        let asked = header_deadline(&svc, &headers)?;
        let request = Request::from_parts(parts, body);
        let body = <Bytes as axum::extract::FromRequest<S>>::from_request(request, state).await;
        Ok(JsonCall {
            body: json_body(&headers, body)?,
            headers,
            // What is left once the body has arrived: a body that trickles in spends it.
            deadline: svc.deadline_for(arrival, asked),
        })
    }
}

/// What is left of a request's deadline: its `x-request-timeout-ms` (terrain §8) or the
/// server's default, from its arrival.
fn request_deadline(
    svc: &Service,
    arrival: Option<Arrival>,
    headers: &HeaderMap,
) -> Result<std::time::Duration, ServiceError> {
    Ok(svc.deadline_for(arrival, header_deadline(svc, headers)?))
}

/// The deadline a request asks for with `x-request-timeout-ms`, when it does: a whole number of
/// milliseconds in `[1, --max-request-timeout-ms]`, else an error naming the header.
fn header_deadline(
    svc: &Service,
    headers: &HeaderMap,
) -> Result<Option<std::time::Duration>, ServiceError> {
    use crate::service::deadline::{TIMEOUT_HEADER, asked_deadline};
    let max = svc.config.max_request_timeout_ms;
    Ok(match headers.get(TIMEOUT_HEADER) {
        None => None,
        Some(v) => {
            let ms = v
                .to_str()
                .ok()
                .and_then(|t| t.trim().parse::<u64>().ok())
                .ok_or_else(|| {
                    ServiceError::field(
                        TIMEOUT_HEADER,
                        format!("must be a whole number of milliseconds in [1, {max}]"),
                    )
                })?;
            Some(asked_deadline(
                std::time::Duration::from_millis(ms),
                max,
                TIMEOUT_HEADER,
            )?)
        }
    })
}

/// Body must be JSON; its size is limited by the router's body limit.
fn json_body(
    headers: &HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Bytes, ServiceError> {
    let ct = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    // The media type's essence, case-insensitive (RFC 9110 §8.3.1); parameters such as
    // `charset` may follow a `;`.
    let essence = ct.split(';').next().unwrap_or("").trim();
    if !essence.eq_ignore_ascii_case("application/json") {
        return Err(ServiceError::new(
            ErrorKind::UnsupportedMediaType,
            format!("content-type must be application/json, got `{ct}`"),
        ));
    }
    body.map_err(|e| {
        if e.status() == StatusCode::PAYLOAD_TOO_LARGE {
            ServiceError::new(ErrorKind::PayloadTooLarge, "request body too large")
        } else {
            ServiceError::new(ErrorKind::InvalidArgument, format!("cannot read body: {e}"))
        }
    })
}

/// The JSON text of an answer ([`json_out`]: serde_json's bytes, written faster), in a buffer
/// of `capacity` bytes to start with.
fn encode<T: serde::Serialize + ?Sized>(
    value: &T,
    capacity: usize,
) -> Result<Vec<u8>, ServiceError> {
    let mut out = Vec::with_capacity(capacity);
    encode_into(&mut out, value)?;
    Ok(out)
}

/// [`encode`] appended to `out`.
fn encode_into<T: serde::Serialize + ?Sized>(
    out: &mut Vec<u8>,
    value: &T,
) -> Result<(), ServiceError> {
    json_out::extend(out, value)
        .map_err(|e| ServiceError::new(ErrorKind::Internal, format!("cannot encode: {e}")))
}

/// A JSON answer (what axum's `Json` gives, through [`encode`]).
fn json_answer<T: serde::Serialize + ?Sized>(value: &T) -> Result<Response, ServiceError> {
    Ok(json_bytes(Bytes::from(encode(value, 4 * 1024)?)))
}

fn json_bytes(b: Bytes) -> Response {
    ([(header::CONTENT_TYPE, "application/json")], b).into_response()
}

fn with_cache_header(mut resp: Response, status: CacheStatus) -> Response {
    resp.headers_mut()
        .insert("x-cache", HeaderValue::from_static(status.as_str()));
    resp
}

#[utoipa::path(post, path = "/v1/solve", tag = "solve",
    request_body(content = SolveRequest, description = "SolveRequest (docs/api.md)", content_type = "application/json"),
    responses((status = 200, description = "SolveResponse; an infeasible turn is an answer (`feasible: false`, `status` says why)", body = SolveResponse),
              JsonErrors))]
async fn solve(
    State(svc): State<Arc<Service>>,
    State(answers): State<Arc<HttpAnswers>>,
    JsonCall { body, deadline, .. }: JsonCall,
) -> Result<Response, ServiceError> {
    let (answer, cache) = answers
        .solve(
            &svc,
            body,
            deadline,
            |body| parse_solve_request(body),
            // Written into one buffer of an answer's size (about 7 kB), not grown from 128 B.
            |sol| Ok(Bytes::from(encode(&SolveResponse::from(sol), 8 * 1024)?)),
        )
        .await?;
    Ok(with_cache_header(json_bytes(answer), cache))
}

#[utoipa::path(post, path = "/v1/sweep", tag = "solve",
    request_body(content = SweepRequest, description = "SolveRequest plus `sweep` (docs/api.md)", content_type = "application/json"),
    responses((status = 200, description = "`{ parameter, points }`; with `Accept: application/x-ndjson` one `{ value, result }` object per line (an error after the stream started is a last line in the error shape)",
               content((SweepResponse = "application/json"), (SweepPointOut = "application/x-ndjson"))),
              JsonErrors))]
async fn sweep(State(svc): State<Arc<Service>>, call: JsonCall) -> Result<Response, ServiceError> {
    let parsed = parse_sweep_request(&call.body, svc.config.max_sweep_points)?;
    // A sweep's points are solves: they take the work budget as a batch's cells do, until
    // the last one has been answered (also when the client reads slowly).
    let permit = svc.reserve_cells(parsed.points.len(), 1)?;
    if !accepts(&call.headers, NDJSON) {
        let points = svc
            .sweep_all(parsed.points, call.deadline)
            .await?
            .into_iter()
            .map(|(p, s)| SweepPointOut {
                value: p.value,
                result: SolveResponse::from(&s),
            })
            .collect();
        return json_answer(&SweepResponse {
            parameter: parsed.parameter,
            points,
        });
    }
    // NDJSON: chunk by chunk, one line per point in order.
    let lines = svc
        .sweep_stream(parsed.points, call.deadline, permit)
        .map(|r| {
            r.and_then(|chunk| {
                ndjson_lines(chunk.into_iter().map(|(p, sol)| SweepPointOut {
                    value: p.value,
                    result: SolveResponse::from(&sol),
                }))
            })
        });
    Ok(ndjson_response(lines))
}

/// Sheds a batch request before its body (up to `--max-batch-body-bytes`) is read when
/// `--max-concurrent-batches` bodies are already being read and parsed.
async fn admit_batch_body(State(svc): State<Arc<Service>>, req: Request, next: Next) -> Response {
    match svc.admit_batch_body() {
        Ok(_permit) => next.run(req).await,
        Err(e) => refuse_upload(req, svc.config.max_batch_body_bytes, e).await,
    }
}

/// Sheds a terrain request (map or route) before its body (up to `--max-map-body-bytes`) is
/// read when as many are already being answered as batches may be read, or while the resident
/// set is above its target; the permit is held until the answer is built.
async fn admit_terrain_body(State(svc): State<Arc<Service>>, req: Request, next: Next) -> Response {
    match svc.admit_terrain_request() {
        Ok(_permit) => next.run(req).await,
        Err(e) => refuse_upload(req, svc.config.max_map_body_bytes, e).await,
    }
}

/// The answer to a shed upload, after a lingering close (as nginx does): what the client is
/// still sending is read and dropped, bounded in bytes and time, before answering. Closing a
/// socket with unread data resets the connection, and a client still uploading its batch then
/// sees the reset instead of this 503 (tests/memory.rs caught it now and then).
async fn refuse_upload(req: Request, max_bytes: usize, e: ServiceError) -> Response {
    discard_body(req.into_body(), max_bytes, LINGER).await;
    let mut r = e.into_response();
    r.headers_mut()
        .insert(header::CONNECTION, HeaderValue::from_static("close"));
    r
}

/// Longest a shed batch's upload is read and dropped before its 503 is sent.
const LINGER: std::time::Duration = std::time::Duration::from_secs(2);

/// Reads `body` to its end and drops it, chunk by chunk (no more than one chunk held), for at
/// most `max_bytes` and `max_time`.
async fn discard_body(body: Body, max_bytes: usize, max_time: std::time::Duration) {
    let mut chunks = body.into_data_stream();
    let _ = tokio::time::timeout(max_time, async {
        let mut read = 0usize;
        while let Some(Ok(chunk)) = chunks.next().await {
            read = read.saturating_add(chunk.len());
            if read > max_bytes {
                break;
            }
        }
    })
    .await;
}

/// One JSON object per line; a value that cannot be written fails the stream (its last line is
/// then the `{ "error" }` line), never an empty line.
fn ndjson_lines<T: serde::Serialize>(
    items: impl IntoIterator<Item = T>,
) -> Result<Vec<u8>, ServiceError> {
    let mut s = Vec::new();
    for item in items {
        encode_into(&mut s, &item)?;
        s.push(b'\n');
    }
    Ok(s)
}

/// An NDJSON response of `chunks` of lines, in order; a failure after the start is a last line
/// `{ "error": … }` in the docs/api.md error shape.
fn ndjson_response(
    chunks: impl futures::Stream<Item = Result<Vec<u8>, ServiceError>> + Send + 'static,
) -> Response {
    let body = chunks.scan(false, |failed, r| {
        if *failed {
            return futures::future::ready(None);
        }
        let text = r.unwrap_or_else(|e| {
            *failed = true;
            format!("{}\n", json!({ "error": e.body() })).into_bytes()
        });
        futures::future::ready(Some(Ok::<_, std::convert::Infallible>(Bytes::from(text))))
    });
    let mut resp = Response::new(Body::from_stream(body));
    resp.headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static(NDJSON));
    resp
}

fn accepts(headers: &HeaderMap, media: &str) -> bool {
    headers
        .get(header::ACCEPT)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|a| a.contains(media))
}

#[utoipa::path(post, path = "/v1/traversability", tag = "traversability",
    request_body(content = TraversabilityRequest, description = "Batch traversability (docs/api.md)", content_type = "application/json"),
    responses((status = 200, description = "`{ cells }` in request order; with `Accept: application/x-ndjson` one cell per line",
               content((TraversabilityResponse = "application/json"), (CellOut = "application/x-ndjson"))),
              JsonErrors))]
async fn traversability(
    State(svc): State<Arc<Service>>,
    call: JsonCall,
) -> Result<Response, ServiceError> {
    let (parsed, mut permit) =
        parse_traversability_admitted(&call.body, svc.config.max_batch_cells, |n| {
            svc.reserve_cells(n, 1)
        })?;
    drop(call.body);
    let per_cell = parsed.shared.solves_per_cell();
    svc.grow_cells(&mut permit, parsed.cells.len(), per_cell)?;
    if !accepts(&call.headers, NDJSON) {
        let cells = svc
            .batch_all(
                parsed.cells,
                parsed.shared.uncertainty,
                permit,
                call.deadline,
            )
            .await?;
        return json_answer(&TraversabilityResponse { cells });
    }
    let stream = svc.batch_cells(parsed.cells, parsed.shared.uncertainty, 0, permit);
    let lines = stream.map(|r| r.and_then(ndjson_lines));
    Ok(ndjson_response(crate::service::until(lines, call.deadline)))
}

#[utoipa::path(post, path = "/v1/envelope", tag = "traversability",
    request_body(content = EnvelopeRequest, description = "Envelope (docs/api.md)", content_type = "application/json"),
    responses((status = 200, description = "One point per heading", body = EnvelopeResponse),
              JsonErrors))]
async fn envelope(
    State(svc): State<Arc<Service>>,
    JsonCall { body, deadline, .. }: JsonCall,
) -> Result<Response, ServiceError> {
    let parsed = parse_envelope_request(&body)?;
    let headings = parsed.headings_rad();
    let b = with_deadline(
        deadline,
        svc.envelope(parsed.base, &headings, parsed.quantity, parsed.options),
    )
    .await?;
    Ok(Json(envelope_response(parsed.quantity, &parsed.headings_deg, &b)).into_response())
}

#[utoipa::path(post, path = "/v1/costmap", tag = "traversability",
    request_body(content = CostmapRequest, description = "Cost layer over headings × slopes", content_type = "application/json"),
    responses((status = 200, description = "The heading × slope grid as JSON, or with `Accept: application/octet-stream` the binary grid (u32 LE header length, JSON header, float32 LE row-major costs, NaN = lethal)",
               content((CostGridResponse = "application/json"), (Vec<u8> = "application/octet-stream"))),
              JsonErrors))]
async fn costmap(
    State(svc): State<Arc<Service>>,
    call: JsonCall,
) -> Result<Response, ServiceError> {
    let parsed = parse_costgrid_request(&call.body, svc.config.max_batch_cells)?;
    let g = with_deadline(
        call.deadline,
        svc.cost_grid(
            parsed.base,
            &parsed.headings_rad(),
            parsed.slopes_rad(),
            parsed.kind,
        ),
    )
    .await?;
    if accepts(&call.headers, COSTGRID_MEDIA_TYPE) {
        let mut resp = Response::new(Body::from(costgrid_binary(&parsed, &g)));
        resp.headers_mut().insert(
            header::CONTENT_TYPE,
            HeaderValue::from_static(COSTGRID_MEDIA_TYPE),
        );
        return Ok(resp);
    }
    Ok(Json(costgrid_response(&parsed, &g)).into_response())
}

use crate::wire::terrain_map::MapFormat;

/// The map answer's format, from `Accept` (and `?layer=status` for the status GeoTIFF).
fn map_format(headers: &HeaderMap, query: Option<&str>) -> MapFormat {
    let status = query.is_some_and(|q| q.split('&').any(|kv| kv == "layer=status"));
    if accepts(headers, "image/tiff") {
        if status {
            MapFormat::StatusTiff
        } else {
            MapFormat::CostTiff
        }
    } else if accepts(headers, "application/zip") {
        MapFormat::Nav2Zip
    } else if accepts(headers, "image/png") {
        MapFormat::Png
    } else {
        MapFormat::Json
    }
}

/// A map or route request from its body: JSON with an inline DEM, or `multipart/form-data`
/// with the parts `request` (JSON), `dem` (GeoTIFF) and optionally `soil_map` (uint8 GeoTIFF
/// of soil classes) (terrain §2, §3).
async fn terrain_body(
    svc: &Service,
    headers: &HeaderMap,
    body: Result<Bytes, BytesRejection>,
    map: bool,
) -> Result<
    (
        Value,
        Option<crate::terrain::grid::Grid>,
        Option<crate::terrain::grid::Grid>,
        Option<crate::service::budget::WorkPermit>,
    ),
    ServiceError,
> {
    let ct = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_string();
    let essence = ct
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_ascii_lowercase();
    if essence != "multipart/form-data" {
        // Up to the map body limit of JSON with the DEM inline: parsed off the runtime's threads.
        let body = json_body(headers, body)?;
        // A JSON tree takes tens of bytes a number (measured: 62 MiB of inline DEM took
        // 2.7 GB): the share is reserved from the body's size before it is parsed.
        let held = svc.reserve_terrain_memory(
            body.len() as u64 * crate::service::budget::JSON_TREE_BYTES,
            "dem",
        )?;
        let v = svc
            .run_blocking(move |_| crate::wire::request::parse_json(&body))
            .await??;
        return Ok((v, None, None, held));
    }
    let body = body.map_err(|e| {
        if e.status() == StatusCode::PAYLOAD_TOO_LARGE {
            ServiceError::new(ErrorKind::PayloadTooLarge, "request body too large")
        } else {
            ServiceError::new(ErrorKind::InvalidArgument, format!("cannot read body: {e}"))
        }
    })?;
    let boundary = multer::parse_boundary(&ct).map_err(|e| {
        ServiceError::new(
            ErrorKind::InvalidArgument,
            format!("multipart/form-data without a usable boundary: {e}"),
        )
    })?;
    let stream = futures::stream::once(async move { Ok::<_, std::io::Error>(body) });
    let mut parts = multer::Multipart::new(stream, boundary);
    let (mut request, mut dem, mut soil_map) = (None, None, None);
    let bad = |e: multer::Error| {
        ServiceError::new(
            ErrorKind::InvalidArgument,
            format!("malformed multipart body: {e}"),
        )
    };
    // The parts as they came (each at most once), then decoded off the runtime's threads: a
    // GeoTIFF's decoding is CPU work in proportion to its cells.
    let (mut dem_bytes, mut soil_bytes) = (None, None);
    while let Some(field) = parts.next_field().await.map_err(bad)? {
        let name = field.name().unwrap_or("").to_string();
        let bytes = field.bytes().await.map_err(bad)?;
        let slot = match name.as_str() {
            "request" => {
                if request.is_some() {
                    return Err(ServiceError::field(
                        "request",
                        "given twice: one part of each name",
                    ));
                }
                request = Some(crate::wire::request::parse_json(&bytes)?);
                continue;
            }
            "dem" => &mut dem_bytes,
            "soil_map" => &mut soil_bytes,
            other => {
                // The name as given, cut to 64 characters: an error never echoes a large part.
                let shown: String = other.chars().take(64).collect();
                let cut = if shown.len() < other.len() { "…" } else { "" };
                return Err(ServiceError::field(
                    format!("{shown}{cut}"),
                    "unknown part, expected request, dem and soil_map",
                ));
            }
        };
        if slot.is_some() {
            return Err(ServiceError::field(
                &name,
                "given twice: one part of each name",
            ));
        }
        *slot = Some(bytes);
    }
    let max_cells = svc.config.max_map_cells;
    // The decoded size from the headers before any sample is decoded: the grids (raw samples,
    // elevations, geometry) and, for a map, its layers and encoded answer per direction.
    let cells = |b: &Option<Bytes>| {
        b.as_deref()
            .and_then(crate::terrain::geotiff::dimensions)
            .map_or(0u64, |(r, c)| (r as u64).saturating_mul(c as u64))
    };
    let directions = if map {
        request.as_ref().map_or(16, map_directions)
    } else {
        1
    };
    let decoded = crate::service::budget::terrain_bytes(
        crate::service::budget::TerrainCells {
            dem: cells(&dem_bytes),
            soil_map: cells(&soil_bytes),
            inline: 0,
        },
        directions,
    );
    let held = svc.reserve_terrain_memory(decoded, "dem")?;
    if let Some(bytes) = dem_bytes {
        dem = Some(
            svc.run_blocking(move |_| {
                crate::wire::terrain_map::decode_dem(&bytes, "dem", max_cells)
            })
            .await??,
        );
    }
    if let Some(bytes) = soil_bytes {
        soil_map = Some(
            svc.run_blocking(move |_| {
                crate::wire::terrain_map::decode_soil_map(&bytes, "soil_map", max_cells)
            })
            .await??,
        );
    }
    let request = request.ok_or_else(|| ServiceError::field("request", "missing part"))?;
    let dem = dem.ok_or_else(|| ServiceError::field("dem", "missing part"))?;
    Ok((request, Some(dem), soil_map, held))
}

/// The directions a map request asks for (terrain §4: `count`, or the azimuths, else 16),
/// for its admission; the parse checks them.
pub(crate) fn map_directions(v: &Value) -> u64 {
    match v.get("directions") {
        Some(d) => d
            .get("count")
            .and_then(Value::as_u64)
            .or_else(|| {
                d.get("azimuths_deg")
                    .and_then(Value::as_array)
                    .map(|a| a.len() as u64)
            })
            .unwrap_or(1)
            .clamp(1, 72),
        None => 16,
    }
}

#[utoipa::path(post, path = "/v1/terrain/map", tag = "terrain",
    request_body(description = "Map query (terrain §4): JSON with the DEM inline, or multipart/form-data with the DEM as a GeoTIFF",
                 content((TerrainMapRequest = "application/json"), (TerrainMapMultipart = "multipart/form-data"))),
    params(("layer" = Option<String>, Query, description = "`status`: with `Accept: image/tiff`, the uint8 status codes (0 ok, 1 tip_lateral, 2 tip_pitch, 3 slide, 4 steer_angle_limit, 5 steer_pressure, 6 no_convergence, 255 unknown) instead of the float32 costs")),
    responses((status = 200, description = "Chosen by `Accept`: JSON layers; a GeoTIFF with one band per direction (float32 costs, NoData −9999, or uint8 statuses with `?layer=status`); a zip of nav2 map_server PGM + YAML per direction plus `any` and `all`; a PNG picture of the `any` layer with a legend",
               content((TerrainMapResponse = "application/json"), (Vec<u8> = "image/tiff"), (Vec<u8> = "application/zip"), (Vec<u8> = "image/png"))),
              JsonErrors))]
async fn terrain_map(
    State(svc): State<Arc<Service>>,
    arrival: Option<Extension<Arrival>>,
    uri: axum::http::Uri,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ServiceError> {
    // Reading, decoding and parsing count against the deadline too (terrain §8).
    let deadline = request_deadline(&svc, arrival.map(|a| a.0), &headers)?;
    let started = std::time::Instant::now();
    let format = map_format(&headers, uri.query());
    let bytes = with_deadline(deadline, async {
        let (v, dem, soils, _held) = terrain_body(&svc, &headers, body, true).await?;
        // Building the grid of an inline DEM is CPU work in proportion to its cells.
        let max = svc.config.max_map_cells;
        let req = svc
            .run_blocking(move |_| crate::wire::terrain_map::parse_map_value(v, dem, soils, max))
            .await??;
        let left = deadline.saturating_sub(started.elapsed());
        let (_, bytes) = svc.terrain_map_encoded(req, format, left).await?;
        Ok(bytes)
    })
    .await?;
    Ok(([(header::CONTENT_TYPE, format.media_type())], bytes).into_response())
}

#[utoipa::path(post, path = "/v1/terrain/route", tag = "terrain",
    request_body(description = "Route check (terrain §5): JSON with the DEM inline, or multipart/form-data with the DEM as a GeoTIFF",
                 content((TerrainRouteRequest = "application/json"), (TerrainRouteMultipart = "multipart/form-data"))),
    responses((status = 200, description = "GeoJSON FeatureCollection: one Point per sample and the route's LineString",
               content((TerrainRouteResponse = "application/geo+json"))),
              JsonErrors))]
async fn terrain_route(
    State(svc): State<Arc<Service>>,
    arrival: Option<Extension<Arrival>>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ServiceError> {
    let deadline = request_deadline(&svc, arrival.map(|a| a.0), &headers)?;
    let started = std::time::Instant::now();
    let (v, dem, soils, _held) =
        with_deadline(deadline, terrain_body(&svc, &headers, body, false)).await?;
    let deadline = deadline.saturating_sub(started.elapsed());
    let body = svc
        .route_answer(
            move |max| crate::wire::terrain_route::parse_route_value(v, dem, soils, max),
            deadline,
            |geojson| Ok(geojson.to_string()),
        )
        .await?;
    Ok(([(header::CONTENT_TYPE, "application/geo+json")], body).into_response())
}

/// All presets by kind, with their values.
fn all_presets() -> Value {
    let mut out = serde_json::Map::new();
    for kind in ["vehicle", "soil", "model"] {
        let mut m = serde_json::Map::new();
        for name in preset_names(kind) {
            if let Some(v) = preset_json(kind, name) {
                m.insert(name.to_string(), v);
            }
        }
        out.insert(kind.to_string(), Value::Object(m));
    }
    Value::Object(out)
}

#[utoipa::path(get, path = "/v1/presets", tag = "presets",
    responses((status = 200, description = "Every preset's values by kind", body = PresetsResponse)))]
async fn presets() -> Json<Value> {
    Json(all_presets())
}

#[utoipa::path(get, path = "/v1/presets/{kind}/{name}", tag = "presets",
    params(("kind" = String, Path, description = "`vehicle`, `soil` or `model`", example = "vehicle"), ("name" = String, Path, description = "preset name, e.g. `bv206_class`, `dry_sand`, `paper` (GET /v1/presets lists them)", example = "bv206_class")),
    responses((status = 200, description = "The preset's values: every field of `Vehicle`, `Soil` or `Model`", body = Object),
              (status = 404, description = "no such preset", body = ErrorBody)))]
async fn preset(Path((kind, name)): Path<(String, String)>) -> Result<Json<Value>, ServiceError> {
    preset_json(&kind, &name)
        .map(Json)
        .ok_or_else(|| ServiceError::new(ErrorKind::NotFound, format!("no {kind} preset `{name}`")))
}

#[utoipa::path(get, path = "/healthz", tag = "health", responses((status = 200, description = "alive", body = HealthStatus)))]
async fn healthz() -> Json<Value> {
    Json(json!({ "status": "ok" }))
}

#[utoipa::path(get, path = "/readyz", tag = "health",
    responses((status = 200, description = "ready", body = HealthStatus), (status = 503, description = "draining (shutting down: stop sending)", body = HealthStatus)))]
async fn readyz(State(svc): State<Arc<Service>>) -> Response {
    if svc.is_ready() {
        Json(json!({ "status": "ready" })).into_response()
    } else {
        (
            StatusCode::SERVICE_UNAVAILABLE,
            Json(json!({ "status": "draining" })),
        )
            .into_response()
    }
}

#[utoipa::path(get, path = "/metrics", tag = "health", responses((status = 200, description = "Prometheus text exposition format 0.0.4", content_type = "text/plain", body = String)))]
async fn metrics_text(State(svc): State<Arc<Service>>) -> Response {
    let (entries, bytes) = svc.cache_stats().await;
    metrics::cache_size(entries, bytes);
    (
        [(header::CONTENT_TYPE, "text/plain; version=0.0.4")],
        metrics::render(),
    )
        .into_response()
}
