//! gRPC transport (tonic): the generated `Slopesteer` service over the same [`Service`]. Each
//! method decodes through [`convert`], calls the service, and encodes through [`convert`].

pub mod convert;
pub mod requests;
pub mod terrain;

use std::sync::Arc;
use std::time::Duration;

use futures::StreamExt;
use tokio_stream::wrappers::ReceiverStream;
use tonic::{Request, Response, Status};

pub use convert::*;

use super::{Service, with_deadline};
use crate::pb;
use crate::wire::batch::{BatchHeader, parse_batch};
use crate::wire::costgrid::{CostmapRequest, parse_costgrid};
use crate::wire::envelope::{EnvelopeRequest, envelope_response, parse_envelope};
use crate::wire::request::{SolveRequestInput, preset_json, preset_names};
use crate::wire::sweep::{SweepRequest, parse_sweep};
use crate::wire::{ErrorKind, ServiceError};

/// Parses the `grpc-timeout` header (`<digits><H|M|S|m|u|n>`, gRPC over HTTP/2 spec). Written by
/// hand: tonic parses it only inside its own transport, which the one-port router bypasses.
pub fn grpc_timeout(md: &tonic::metadata::MetadataMap) -> Option<Duration> {
    let v = md.get("grpc-timeout")?.to_str().ok()?;
    let (digits, unit) = v.split_at(v.len().checked_sub(1)?);
    let n: u64 = digits.parse().ok()?;
    Some(match unit {
        "H" => Duration::from_secs(n.saturating_mul(3600)),
        "M" => Duration::from_secs(n.saturating_mul(60)),
        "S" => Duration::from_secs(n),
        "m" => Duration::from_millis(n),
        "u" => Duration::from_micros(n),
        "n" => Duration::from_nanos(n),
        _ => return None,
    })
}

/// The gRPC service.
#[derive(Debug, Clone)]
pub struct Grpc {
    svc: Arc<Service>,
    /// Encoded answers of repeated identical `Solve` requests: protobuf encoding → response.
    answers: Arc<GrpcAnswers>,
}

/// gRPC's encoded answers of `Solve`.
type GrpcAnswers = crate::service::answers::AnswerCache<Vec<u8>, Arc<pb::SolveResponse>>;

impl Grpc {
    /// Wraps the shared service; a quarter of the cache budget goes to this transport's
    /// answers of repeated identical requests.
    pub fn new(svc: Arc<Service>) -> Self {
        let answers = Arc::new(GrpcAnswers::new(
            svc.config.cache_mib * 1024 * 1024 / 4,
            |k, v| (k.len() + prost::Message::encoded_len(&**v)) as u32,
        ));
        Grpc { svc, answers }
    }

    /// The request's deadline, from its arrival: `grpc-timeout` when set (at most
    /// `--max-request-timeout-ms`, else INVALID_ARGUMENT naming it), else the service's.
    fn deadline<T>(&self, r: &Request<T>) -> Result<Duration, Status> {
        let arrival = r.extensions().get::<super::Arrival>().copied();
        let asked = grpc_timeout(r.metadata())
            .map(|t| {
                let max = self.svc.config.max_request_timeout_ms;
                crate::service::deadline::asked_deadline(t, max, "grpc-timeout")
            })
            .transpose()
            .map_err(status)?;
        Ok(self.svc.deadline_for(arrival, asked))
    }
}

fn status(e: impl Into<ServiceError>) -> Status {
    e.into().to_status()
}

#[tonic::async_trait]
impl pb::slopesteer_server::Slopesteer for Grpc {
    async fn solve(
        &self,
        req: Request<pb::SolveRequest>,
    ) -> Result<Response<pb::SolveResponse>, Status> {
        let deadline = self.deadline(&req)?;
        let raw = prost::Message::encode_to_vec(req.get_ref());
        // The same limit as the HTTP body of /v1/solve (the server's message limit is the
        // batch routes' larger one).
        let max = self.svc.config.max_body_bytes;
        if raw.len() > max {
            return Err(status(ServiceError::new(
                ErrorKind::InvalidArgument,
                format!("SolveRequest too large: {} bytes, at most {max}", raw.len()),
            )));
        }
        let parse = |_: &Vec<u8>| {
            let p = SolveRequestInput::try_from(req.get_ref())?
                .resolve()?
                .to_problem(None)?;
            p.validate()?;
            Ok(p)
        };
        let (answer, cache) = self
            .answers
            .solve(&self.svc, raw, deadline, parse, |sol| {
                Ok(Arc::new(solution_pb(sol)))
            })
            .await
            .map_err(status)?;
        let mut resp = Response::new((*answer).clone());
        resp.metadata_mut()
            .insert("x-cache", cache.as_str().parse().expect("ascii"));
        Ok(resp)
    }

    type SweepStream =
        std::pin::Pin<Box<dyn futures::Stream<Item = Result<pb::SweepPoint, Status>> + Send>>;

    async fn sweep(
        &self,
        req: Request<pb::SweepRequest>,
    ) -> Result<Response<Self::SweepStream>, Status> {
        let deadline = self.deadline(&req)?;
        let r = req.into_inner();
        let parsed = SweepRequest::try_from(&r)
            .and_then(|r| parse_sweep(r, self.svc.config.max_sweep_points))
            .map_err(status)?;
        // A sweep's points take the work budget until its stream ends (see `sweep_stream`: a
        // client that does not read holds it until shortly after the deadline, not beyond).
        let permit = self
            .svc
            .reserve_cells(parsed.points.len(), 1)
            .map_err(status)?;
        let answers = self.svc.sweep_stream(parsed.points, deadline, permit);
        let mut index = 0u32;
        let messages = answers
            .map(move |chunk| {
                let items: Vec<Result<pb::SweepPoint, Status>> = match chunk {
                    Err(e) => vec![Err(e.to_status())],
                    Ok(c) => c
                        .into_iter()
                        .map(|(p, sol)| {
                            let m = sweep_point_pb(index, &p.value, &sol).map_err(status);
                            index += 1;
                            m
                        })
                        .collect(),
                };
                futures::stream::iter(items)
            })
            .flatten()
            // The first error is the stream's last item.
            .scan(false, |failed, item| {
                let out = (!*failed).then(|| {
                    *failed = item.is_err();
                    item
                });
                futures::future::ready(out)
            });
        Ok(Response::new(Box::pin(messages)))
    }

    async fn traversability(
        &self,
        req: Request<pb::TraversabilityRequest>,
    ) -> Result<Response<pb::TraversabilityResponse>, Status> {
        let deadline = self.deadline(&req)?;
        // The cell count is known before any parsing: a batch that would be shed costs nothing.
        let mut permit = self
            .svc
            .reserve_cells(req.get_ref().cells.len(), 1)
            .map_err(status)?;
        let r = req.get_ref();
        let header = BatchHeader::try_from(r).map_err(status)?;
        let (parsed, ()) = parse_batch(
            header,
            r.cells.iter().collect(),
            requests::cell,
            self.svc.config.max_batch_cells,
            |_| Ok::<(), ServiceError>(()),
        )
        .map_err(status)?;
        let per_cell = parsed.shared.solves_per_cell();
        self.svc
            .grow_cells(&mut permit, parsed.cells.len(), per_cell)
            .map_err(status)?;
        let cells = self
            .svc
            .batch_all(parsed.cells, parsed.shared.uncertainty, permit, deadline)
            .await
            .map_err(status)?
            .iter()
            .map(cell_pb)
            .collect();
        Ok(Response::new(pb::TraversabilityResponse { cells }))
    }

    type TraversabilityStreamStream = ReceiverStream<Result<pb::CellVerdict, Status>>;

    async fn traversability_stream(
        &self,
        req: Request<tonic::Streaming<pb::TraversabilityRequest>>,
    ) -> Result<Response<Self::TraversabilityStreamStream>, Status> {
        // The whole stream honours grpc-timeout when the client sets one; without it a planner
        // may keep the stream open, bounded by the cell limit.
        let deadline = grpc_timeout(req.metadata());
        let mut inbound = req.into_inner();
        let svc = self.svc.clone();
        let stream_permit = svc.admit_stream().map_err(status)?;
        let (tx, rx) = tokio::sync::mpsc::channel(256);
        tokio::spawn(async move {
            let _stream_permit = stream_permit;
            let started = std::time::Instant::now();
            let max = svc.config.max_batch_cells;
            let mut shared = None;
            let mut mode = crate::wire::batch::InvalidCells::Reject;
            let mut next = 0usize;
            loop {
                let msg = match deadline {
                    Some(d) => {
                        match tokio::time::timeout(
                            d.saturating_sub(started.elapsed()),
                            inbound.message(),
                        )
                        .await
                        {
                            Ok(m) => m,
                            Err(_) => {
                                crate::metrics::deadline();
                                let _ = tx
                                    .send(Err(status(ServiceError::new(
                                        ErrorKind::DeadlineExceeded,
                                        format!("stream not finished within {} ms", d.as_millis()),
                                    ))))
                                    .await;
                                return;
                            }
                        }
                    }
                    None => inbound.message().await,
                };
                let msg = match msg {
                    Ok(Some(m)) => m,
                    Ok(None) => return,
                    Err(e) => {
                        let _ = tx.send(Err(e)).await;
                        return;
                    }
                };
                let fail = |e: ServiceError| status(e);
                // Reserve the message's cells before parsing them (a shed message costs nothing).
                let mut permit = match svc.reserve_cells(msg.cells.len(), 1) {
                    Ok(p) => p,
                    Err(e) => {
                        let _ = tx.send(Err(e.to_status())).await;
                        return;
                    }
                };
                let step = (|| {
                    if shared.is_none() {
                        let header = BatchHeader::try_from(&msg)?;
                        mode = crate::wire::batch::InvalidCells::of(header.invalid_cells);
                        shared = Some(header.shared(1, max)?);
                    } else if msg.vehicle.is_some()
                        || msg.terrain.is_some()
                        || msg.model.is_some()
                        || msg.soil_uncertainty.is_some()
                        || msg.invalid_cells != 0
                    {
                        return Err(ServiceError::field(
                            "vehicle",
                            "only the first message of a stream carries vehicle, terrain, model, soil_uncertainty and invalid_cells",
                        ));
                    }
                    let s = shared.as_ref().expect("set above");
                    let per_cell = s.solves_per_cell();
                    if (next + msg.cells.len()).saturating_mul(per_cell) > max {
                        return Err(ServiceError::field(
                            "cells",
                            format!(
                                "at most {max} cells (× (samples + 1) under uncertain soil) per stream"
                            ),
                        ));
                    }
                    let cells = crate::wire::batch::parse_cell_inputs(
                        &s.base,
                        msg.cells.iter().collect(),
                        next,
                        mode,
                        requests::cell,
                    )?;
                    Ok((cells, s.uncertainty.clone()))
                })();
                drop(msg);
                let (cells, uncertainty) = match step {
                    Ok(x) => x,
                    Err(e) => {
                        let _ = tx.send(Err(fail(e))).await;
                        return;
                    }
                };
                let n = cells.len();
                let per_cell =
                    crate::model::planning::uncertain::solves_per_cell(uncertainty.as_ref());
                if let Err(e) = svc.grow_cells(&mut permit, n, per_cell) {
                    let _ = tx.send(Err(e.to_status())).await;
                    return;
                }
                let chunks = svc.batch_cells(cells, uncertainty, next, permit);
                futures::pin_mut!(chunks);
                loop {
                    // A client that goes away cancels the chunks in flight.
                    let r = tokio::select! {
                        r = chunks.next() => r,
                        _ = tx.closed() => return,
                    };
                    let Some(r) = r else { break };
                    match r {
                        Ok(answered) => {
                            for c in answered {
                                if tx.send(Ok(cell_pb(&c))).await.is_err() {
                                    return; // client went away
                                }
                            }
                        }
                        Err(e) => {
                            let _ = tx.send(Err(e.to_status())).await;
                            return;
                        }
                    }
                }
                next += n;
            }
        });
        Ok(Response::new(ReceiverStream::new(rx)))
    }

    async fn envelope(
        &self,
        req: Request<pb::EnvelopeRequest>,
    ) -> Result<Response<pb::EnvelopeResponse>, Status> {
        let deadline = self.deadline(&req)?;
        let parsed = EnvelopeRequest::try_from(req.get_ref())
            .and_then(parse_envelope)
            .map_err(status)?;
        let headings = parsed.headings_rad();
        let b = with_deadline(
            deadline,
            self.svc
                .envelope(parsed.base, &headings, parsed.quantity, parsed.options),
        )
        .await
        .map_err(status)?;
        let r = envelope_response(parsed.quantity, &parsed.headings_deg, &b);
        Ok(Response::new(envelope_pb(&r)))
    }

    async fn cost_layer(
        &self,
        req: Request<pb::CostLayerRequest>,
    ) -> Result<Response<pb::CostLayerResponse>, Status> {
        let deadline = self.deadline(&req)?;
        let parsed = CostmapRequest::try_from(req.get_ref())
            .and_then(|r| parse_costgrid(r, self.svc.config.max_batch_cells))
            .map_err(status)?;
        let g = with_deadline(
            deadline,
            self.svc.cost_grid(
                parsed.base,
                &parsed.headings_rad(),
                parsed.slopes_rad(),
                parsed.kind,
            ),
        )
        .await
        .map_err(status)?;
        Ok(Response::new(cost_layer_pb(&parsed, &g)))
    }

    type TerrainMapStream = ReceiverStream<Result<pb::TerrainMapChunk, Status>>;

    async fn terrain_map(
        &self,
        req: Request<pb::TerrainMapRequest>,
    ) -> Result<Response<Self::TerrainMapStream>, Status> {
        let deadline = self.deadline(&req)?;
        let max = self.svc.config.max_map_cells;
        let r = req.into_inner();
        // Held until the answer has been streamed: the map stays in memory until then.
        let permits = self
            .svc
            .admit_grpc_terrain(terrain::map_cells(&r), terrain::map_directions(&r))
            .map_err(status)?;
        // Decoding and parsing are CPU work in proportion to the cells: on the solver pool,
        // and within the deadline (terrain §8).
        let started = std::time::Instant::now();
        let parsing = self.svc.run_blocking(move |_| {
            let ((request, dem, soils), format, rows) = terrain::map_request(&r, max)?;
            drop(r);
            let parsed = crate::wire::terrain_map::parse_map_request(request, dem, soils, max)?;
            Ok::<_, ServiceError>((parsed, format, rows))
        });
        let (parsed, format, rows) = with_deadline(deadline, async { parsing.await? })
            .await
            .map_err(status)?;
        let deadline = deadline.saturating_sub(started.elapsed());
        // JSON is streamed as row blocks of the answer; the other formats as the file's bytes.
        let (answer, file) = if format == crate::wire::terrain_map::MapFormat::Json {
            let answer = self.svc.terrain_map(parsed, deadline).await;
            (answer.map_err(status)?, None)
        } else {
            let encoded = self.svc.terrain_map_encoded(parsed, format, deadline).await;
            let (answer, file) = encoded.map_err(status)?;
            (answer, Some(file))
        };
        let (tx, rx) = tokio::sync::mpsc::channel(4);
        tokio::spawn(async move {
            let _permits = permits;
            // Every send waits for the client; one that went away ends the stream.
            if tx
                .send(Ok(terrain::map_header(&answer, format)))
                .await
                .is_err()
            {
                return;
            }
            match &file {
                Some(bytes) => {
                    for piece in bytes.chunks(terrain::BLOCK_BYTES) {
                        if tx.send(Ok(terrain::map_file(piece))).await.is_err() {
                            return;
                        }
                    }
                }
                None => {
                    let per = terrain::rows_per_block(&answer, rows);
                    let total = answer.request.grid.rows;
                    for first in (0..total).step_by(per) {
                        let block = terrain::map_rows(&answer, first, per.min(total - first));
                        if tx.send(Ok(block)).await.is_err() {
                            return;
                        }
                    }
                }
            }
            let _ = tx.send(Ok(terrain::map_footer(&answer))).await;
        });
        Ok(Response::new(ReceiverStream::new(rx)))
    }

    async fn route_check(
        &self,
        req: Request<pb::RouteCheckRequest>,
    ) -> Result<Response<pb::RouteCheckResponse>, Status> {
        let deadline = self.deadline(&req)?;
        let svc = &self.svc;
        let r = req.into_inner();
        let max = svc.config.max_map_cells;
        let (_permit, _held) = svc
            .admit_grpc_terrain(terrain::route_cells(&r), 1)
            .map_err(status)?;
        let answer = with_deadline(deadline, async {
            let parse = move |max_samples| {
                let (request, dem, soils) = terrain::route_request(&r, max)?;
                crate::wire::terrain_route::parse_route_request(request, dem, soils, max_samples)
            };
            svc.route_answer(parse, deadline, terrain::route_pb).await
        })
        .await
        .map_err(status)?;
        Ok(Response::new(answer))
    }

    async fn list_presets(
        &self,
        req: Request<pb::ListPresetsRequest>,
    ) -> Result<Response<pb::ListPresetsResponse>, Status> {
        let kind = req.into_inner().kind;
        let kinds: Vec<&str> = match kind.as_str() {
            "" => vec!["vehicle", "soil", "model"],
            "vehicle" | "soil" | "model" => vec![kind.as_str()],
            _ => {
                return Err(status(ServiceError::field(
                    "kind",
                    "must be vehicle, soil, model or empty",
                )));
            }
        };
        let mut presets = Vec::new();
        for k in kinds {
            for name in preset_names(k) {
                let values = preset_json(k, name).and_then(|v| match v {
                    serde_json::Value::Object(o) => Some(struct_pb(&o)),
                    _ => None,
                });
                presets.push(pb::Preset {
                    kind: k.into(),
                    name: name.into(),
                    values,
                });
            }
        }
        Ok(Response::new(pb::ListPresetsResponse { presets }))
    }
}

/// tonic answers a message it cannot decode with INTERNAL and one over the size limit with
/// OUT_OF_RANGE; both are the client's input, so they become INVALID_ARGUMENT, as docs/api.md's
/// code table says (INTERNAL is for our bugs). Applied to every response by the observing
/// middleware; touches only trailers-only responses (status in the headers), which is how tonic
/// answers a request it could not decode.
pub fn remap_decode_status(headers: &mut axum::http::HeaderMap) {
    let code = headers.get("grpc-status").and_then(|v| v.to_str().ok());
    let message = headers
        .get("grpc-message")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    // A message cut short by the client (its length prefix promises more than it sends) is
    // the client's error too.
    let decode = code == Some("13")
        && (message.starts_with("failed%20to%20decode")
            || message.starts_with("Unexpected%20EOF%20decoding"));
    let size = code == Some("11") && message.contains("message%20length%20too%20large");
    if decode || size {
        headers.insert("grpc-status", axum::http::HeaderValue::from_static("3"));
    }
}
