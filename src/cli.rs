//! Command line: `slopesteer solve|sweep|traverse|envelope|costmap [FILE|-]`.
//!
//! Each reads docs/api.md JSON and prints the answer JSON on stdout. Exit 0 when the question was
//! answered (an infeasible turn is an answer), 2 with the docs/api.md error JSON on stderr for invalid
//! input, 1 for anything else (the input cannot be read, an output file cannot be written, an
//! internal error), also with the error JSON on stderr when there is one.
//!
//! The third face of the same use cases as HTTP and gRPC ([`crate::service`]): each command
//! parses with `crate::wire`, calls the service, and prints the wire answer, so the command line
//! answers exactly what the server would.

use std::io::Read;
use std::path::PathBuf;

use clap::{Parser, Subcommand};

use std::sync::Arc;
use std::time::Duration;

use crate::service::Service;
use crate::wire::ErrorKind;
use crate::wire::batch::{DEFAULT_MAX_CELLS, TraversabilityResponse, parse_traversability_request};
use crate::wire::costgrid::{costgrid_binary, costgrid_response, parse_costgrid_request};
use crate::wire::envelope::{EnvelopeResponse, envelope_response, parse_envelope_request};
use crate::wire::response::SolveResponse;
use crate::wire::sweep::{DEFAULT_MAX_POINTS, SweepPointOut, SweepResponse, parse_sweep_request};
use crate::wire::{ServiceError, solve::parse_solve_request};

/// Steady slope steering of articulated tracked vehicles.
#[derive(Debug, Parser)]
#[command(name = "slopesteer", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the HTTP/JSON + gRPC service (one port; see README for flags and SLOPESTEER_* vars).
    Serve(Box<crate::config::ServeConfig>),
    /// Print the HTTP API's OpenAPI 3.1 document (what `/openapi.json` serves).
    Openapi,
    /// Solve one SolveRequest (docs/api.md) and print the SolveResponse.
    Solve {
        /// Request file, or `-` (default) for standard input.
        #[arg(default_value = "-")]
        input: PathBuf,
    },
    /// Solve a sweep request and print `{ parameter, points }`.
    Sweep {
        /// Request file, or `-` (default) for standard input.
        #[arg(default_value = "-")]
        input: PathBuf,
        /// Most points allowed.
        #[arg(long, default_value_t = DEFAULT_MAX_POINTS)]
        max_points: usize,
    },
    /// Verdicts for a traversability request `{ vehicle, terrain: { soil }, model, cells,
    /// soil_uncertainty? }`: prints `{ cells }` in request order.
    Traverse {
        /// Request file, or `-` (default) for standard input.
        #[arg(default_value = "-")]
        input: PathBuf,
        /// Most cells allowed (and cells × (samples + 1) under uncertain soil).
        #[arg(long, default_value_t = DEFAULT_MAX_CELLS)]
        max_cells: usize,
    },
    /// Envelope: per heading the largest feasible slope (or, with `"quantity": "min_radius"`,
    /// the smallest feasible radius); prints `{ quantity, points }`.
    Envelope {
        /// Request file, or `-` (default) for standard input.
        #[arg(default_value = "-")]
        input: PathBuf,
    },
    /// Cost layer: a heading × slope grid; prints the JSON grid, or writes the binary grid.
    Costmap {
        /// Request file, or `-` (default) for standard input.
        #[arg(default_value = "-")]
        input: PathBuf,
        /// Write the binary grid (float32, NaN = lethal) to this file instead of JSON to stdout.
        #[arg(long)]
        binary: Option<PathBuf>,
        /// Most cells allowed.
        #[arg(long, default_value_t = DEFAULT_MAX_CELLS)]
        max_cells: usize,
    },
    /// Traversability map of a DEM (terrain §4): the request's vehicle, soil, model,
    /// directions, motion, cost and lattice over the GeoTIFF's cells; writes the answer.
    Map {
        /// The DEM, a GeoTIFF.
        dem: PathBuf,
        /// The map request (JSON, without `dem`), or `-` for standard input.
        #[arg(long, default_value = "-")]
        request: PathBuf,
        /// Where to write the answer; `-` (default) for standard output (JSON only).
        #[arg(long, default_value = "-")]
        out: PathBuf,
        /// `json`, `tiff` (float32 costs per direction), `status-tiff` (uint8 statuses), `zip`
        /// (nav2 maps) or `png` (a picture); default from the extension of `--out` (`.tif`/
        /// `.tiff`: costs, `.zip`, `.png`), else JSON.
        #[arg(long)]
        format: Option<MapFormat>,
        /// Most cells × directions allowed.
        #[arg(long, default_value_t = 67_108_864)]
        max_map_cells: usize,
        /// Soil per cell: a uint8 GeoTIFF of classes on the DEM's grid, with `soil_classes`
        /// in the request (terrain §3).
        #[arg(long)]
        soil_map: Option<PathBuf>,
    },
    /// Route check over a DEM (terrain §5): one curvature-mode solve per sample; prints the
    /// GeoJSON FeatureCollection.
    Route {
        /// The DEM, a GeoTIFF.
        dem: PathBuf,
        /// The route request (JSON, without `dem`), or `-` for standard input.
        #[arg(long, default_value = "-")]
        request: PathBuf,
        /// Most samples allowed.
        #[arg(long, default_value_t = DEFAULT_MAX_CELLS)]
        max_samples: usize,
        /// Soil per cell: a uint8 GeoTIFF of classes on the DEM's grid, with `soil_classes`
        /// in the request (terrain §3).
        #[arg(long)]
        soil_map: Option<PathBuf>,
    },
}

/// Reads a DEM GeoTIFF and, when given, a soil-map GeoTIFF.
fn read_rasters(
    dem: &PathBuf,
    soil_map: Option<&PathBuf>,
    max_cells: usize,
) -> Result<
    (
        crate::terrain::grid::Grid,
        Option<crate::terrain::grid::Grid>,
    ),
    ServiceError,
> {
    let io = |what: &PathBuf, e: std::io::Error| {
        ServiceError::new(
            ErrorKind::InvalidArgument,
            format!("cannot read {}: {e}", what.display()),
        )
    };
    let bytes = std::fs::read(dem).map_err(|e| io(dem, e))?;
    let grid = crate::wire::terrain_map::decode_dem(&bytes, "dem", max_cells)?;
    let soils = match soil_map {
        None => None,
        Some(p) => {
            let bytes = std::fs::read(p).map_err(|e| io(p, e))?;
            Some(crate::wire::terrain_map::decode_soil_map(
                &bytes, "soil_map", max_cells,
            )?)
        }
    };
    Ok((grid, soils))
}

/// What `slopesteer route` does: see [`Command::Route`].
fn route(
    dem: &PathBuf,
    request: &PathBuf,
    max_samples: usize,
    soil_map: Option<&PathBuf>,
) -> Result<String, ServiceError> {
    let (grid, soils) = read_rasters(dem, soil_map, 1 << 28)?;
    let v = read_request_json(request)?;
    let req = crate::wire::terrain_route::parse_route_value(v, Some(grid), soils, max_samples)?;
    let svc = Service::new(cli_config());
    let (req, samples) = block_on(svc.route_check(req, CLI_DEADLINE))?;
    to_json(&crate::wire::terrain_route::route_geojson(&req, &samples))
}

/// What `slopesteer map` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MapFormat {
    /// The JSON answer.
    Json,
    /// GeoTIFF, float32 costs, one band per direction.
    Tiff,
    /// GeoTIFF, uint8 status codes, one band per direction.
    StatusTiff,
    /// nav2 map_server maps (PGM + YAML per direction, `any`, `all`) in a zip.
    Zip,
    /// The `any` layer as a picture with a legend.
    Png,
}

impl From<MapFormat> for crate::wire::terrain_map::MapFormat {
    fn from(f: MapFormat) -> Self {
        use crate::wire::terrain_map::MapFormat as W;
        match f {
            MapFormat::Json => W::Json,
            MapFormat::Tiff => W::CostTiff,
            MapFormat::StatusTiff => W::StatusTiff,
            MapFormat::Zip => W::Nav2Zip,
            MapFormat::Png => W::Png,
        }
    }
}

/// A request file (or standard input) as a JSON tree; an unreadable file is invalid input.
fn read_request_json(request: &PathBuf) -> Result<serde_json::Value, ServiceError> {
    let text = read_input(request).map_err(|e| {
        ServiceError::new(
            ErrorKind::InvalidArgument,
            format!("cannot read {}: {e}", request.display()),
        )
    })?;
    crate::wire::request::parse_json(&text)
}

fn read_input(path: &PathBuf) -> std::io::Result<Vec<u8>> {
    if path.as_os_str() == "-" {
        let mut buf = Vec::new();
        std::io::stdin().read_to_end(&mut buf)?;
        Ok(buf)
    } else {
        std::fs::read(path)
    }
}

/// The use cases with the CLI's settings: the service's defaults with the request limits the
/// command allows, a work budget as large as them, and no deadline to speak of (30 days).
fn service(max_cells: usize, max_points: usize) -> Arc<Service> {
    Service::new(crate::config::ServeConfig {
        max_batch_cells: max_cells,
        max_inflight_cells: max_cells,
        max_sweep_points: max_points,
        ..cli_config()
    })
}

/// The service's defaults with the CLI's deadline ([`CLI_DEADLINE`]) and no memory target (one
/// run, one request: nothing to shed it for).
fn cli_config() -> crate::config::ServeConfig {
    crate::config::ServeConfig {
        request_timeout_ms: CLI_DEADLINE.as_millis() as u64,
        memory_target_mib: Some(0),
        ..Default::default()
    }
}

/// The CLI's deadline: a run is bounded by its input limits, not by time.
const CLI_DEADLINE: Duration = Duration::from_secs(30 * 24 * 3600);

/// Runs a use case on a runtime of its own (the solves run on its blocking pool).
fn block_on<T>(
    f: impl std::future::Future<Output = Result<T, ServiceError>>,
) -> Result<T, ServiceError> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .map_err(|e| {
            ServiceError::new(
                ErrorKind::Internal,
                format!("cannot start the runtime: {e}"),
            )
        })?;
    let out = rt.block_on(f);
    rt.shutdown_timeout(Duration::from_secs(2));
    out
}

/// Solves a SolveRequest given as JSON text.
pub fn solve_json(text: &[u8]) -> Result<SolveResponse, ServiceError> {
    let problem = parse_solve_request(text)?;
    let svc = service(DEFAULT_MAX_CELLS, DEFAULT_MAX_POINTS);
    let (sol, _) = block_on(svc.solve(problem))?;
    Ok(SolveResponse::from(&sol.solution))
}

/// Solves a sweep request given as JSON text (chunks on every solver thread).
pub fn sweep_json(text: &[u8], max_points: usize) -> Result<SweepResponse, ServiceError> {
    let parsed = parse_sweep_request(text, max_points)?;
    let svc = service(DEFAULT_MAX_CELLS, max_points);
    let points = block_on(svc.sweep_all(parsed.points, CLI_DEADLINE))?
        .into_iter()
        .map(|(p, sol)| SweepPointOut {
            value: p.value,
            result: SolveResponse::from(&sol),
        })
        .collect();
    Ok(SweepResponse {
        parameter: parsed.parameter,
        points,
    })
}

/// Verdicts of a traversability request given as JSON text (chunks on every solver thread).
pub fn traverse_json(
    text: &[u8],
    max_cells: usize,
) -> Result<TraversabilityResponse, ServiceError> {
    let parsed = parse_traversability_request(text, max_cells)?;
    let svc = service(max_cells, DEFAULT_MAX_POINTS);
    let per_cell = parsed.shared.solves_per_cell();
    let permit = svc.reserve_cells(parsed.cells.len(), per_cell)?;
    let cells = block_on(svc.batch_all(
        parsed.cells,
        parsed.shared.uncertainty,
        permit,
        CLI_DEADLINE,
    ))?;
    Ok(TraversabilityResponse { cells })
}

/// The envelope of a request given as JSON text (headings on every solver thread).
pub fn envelope_json(text: &[u8]) -> Result<EnvelopeResponse, ServiceError> {
    let parsed = parse_envelope_request(text)?;
    let svc = service(DEFAULT_MAX_CELLS, DEFAULT_MAX_POINTS);
    let h = parsed.headings_rad();
    let b = block_on(svc.envelope(parsed.base, &h, parsed.quantity, parsed.options))?;
    Ok(envelope_response(parsed.quantity, &parsed.headings_deg, &b))
}

/// Runs the CLI; returns the process exit code.
pub fn run(cli: Cli) -> i32 {
    let path = match &cli.command {
        Command::Serve(config) => return serve((**config).clone()),
        Command::Openapi => {
            let doc = crate::api::openapi::document();
            println!(
                "{}",
                serde_json::to_string_pretty(doc).expect("the document serialises")
            );
            return 0;
        }
        Command::Solve { input }
        | Command::Sweep { input, .. }
        | Command::Traverse { input, .. }
        | Command::Envelope { input }
        | Command::Costmap { input, .. } => input,
        Command::Map {
            dem,
            request,
            out,
            format,
            max_map_cells,
            soil_map,
        } => {
            return finish(map(
                dem,
                request,
                out,
                *format,
                *max_map_cells,
                soil_map.as_ref(),
            ));
        }
        Command::Route {
            dem,
            request,
            max_samples,
            soil_map,
        } => return finish(route(dem, request, *max_samples, soil_map.as_ref())),
    };
    let text = match read_input(path) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("cannot read {}: {e}", path.display());
            return 1;
        }
    };
    let answer = match &cli.command {
        Command::Serve(_) => unreachable!("handled above"),
        Command::Openapi => unreachable!("handled above"),
        Command::Solve { .. } => solve_json(&text).and_then(|r| to_json(&r)),
        Command::Sweep { max_points, .. } => {
            sweep_json(&text, *max_points).and_then(|r| to_json(&r))
        }
        Command::Traverse { max_cells, .. } => {
            traverse_json(&text, *max_cells).and_then(|r| to_json(&r))
        }
        Command::Envelope { .. } => envelope_json(&text).and_then(|r| to_json(&r)),
        Command::Costmap {
            binary, max_cells, ..
        } => costmap(&text, *max_cells, binary.as_ref()),
        Command::Map { .. } | Command::Route { .. } => unreachable!("handled above"),
    };
    finish(answer)
}

/// Prints an answer (exit 0) or the error body (exit 2 for invalid input, else 1).
fn finish(answer: Result<String, ServiceError>) -> i32 {
    match answer {
        Ok(json) => {
            use std::io::Write;
            // A closed pipe (`| head`) is not a failure of the answer.
            let _ = writeln!(std::io::stdout().lock(), "{json}");
            0
        }
        Err(e) => {
            eprintln!(
                "{}",
                serde_json::to_string_pretty(&e.body()).unwrap_or_else(|_| e.to_string())
            );
            exit_code(&e)
        }
    }
}

/// 2 for invalid input (the client's to fix), 1 for anything else (a failed write, a bug).
fn exit_code(e: &ServiceError) -> i32 {
    match e.kind {
        crate::wire::ErrorKind::InvalidArgument => 2,
        _ => 1,
    }
}

/// `slopesteer map`: reads the DEM and the request, maps, writes the chosen format.
fn map(
    dem: &PathBuf,
    request: &PathBuf,
    out: &PathBuf,
    format: Option<MapFormat>,
    max_map_cells: usize,
    soil_map: Option<&PathBuf>,
) -> Result<String, ServiceError> {
    let (grid, soils) = read_rasters(dem, soil_map, max_map_cells)?;
    let v = read_request_json(request)?;
    let req = crate::wire::terrain_map::parse_map_value(v, Some(grid), soils, max_map_cells)?;
    let format = format.unwrap_or_else(|| {
        let ext = out.extension().and_then(|e| e.to_str()).unwrap_or("");
        match ext.to_ascii_lowercase().as_str() {
            "tif" | "tiff" => MapFormat::Tiff,
            "zip" => MapFormat::Zip,
            "png" => MapFormat::Png,
            _ => MapFormat::Json,
        }
    });
    let svc = Service::new(crate::config::ServeConfig {
        max_map_cells,
        ..cli_config()
    });
    let (answer, bytes) = match format {
        MapFormat::Json => {
            // Pretty, as every answer the command line prints.
            crate::wire::terrain_map::json_answer_fits(&req)?;
            let answer = block_on(svc.terrain_map(req, CLI_DEADLINE))?;
            let json = to_json(&crate::wire::terrain_map::map_json(&answer))?;
            if out.as_os_str() == "-" {
                return Ok(json);
            }
            (answer, json.into_bytes())
        }
        binary => {
            if out.as_os_str() == "-" {
                return Err(ServiceError::field(
                    "out",
                    "a binary answer needs a file: give --out FILE (.tif, .zip, .png)",
                ));
            }
            block_on(svc.terrain_map_encoded(req, binary.into(), CLI_DEADLINE))?
        }
    };
    std::fs::write(out, &bytes).map_err(|e| {
        ServiceError::new(
            ErrorKind::Internal,
            format!("cannot write {}: {e}", out.display()),
        )
    })?;
    to_json(&serde_json::json!({
        "written": out.display().to_string(),
        "bytes": bytes.len(),
        "stats": answer.stats,
    }))
}

/// The cost layer: JSON text, or the binary grid written to `binary` (then a one-line summary).
fn costmap(
    text: &[u8],
    max_cells: usize,
    binary: Option<&PathBuf>,
) -> Result<String, ServiceError> {
    let parsed = parse_costgrid_request(text, max_cells)?;
    let svc = service(max_cells, DEFAULT_MAX_POINTS);
    let g = block_on(svc.cost_grid(
        parsed.base,
        &parsed.headings_rad(),
        parsed.slopes_rad(),
        parsed.kind,
    ))?;
    match binary {
        None => to_json(&costgrid_response(&parsed, &g)),
        Some(path) => {
            let bytes = costgrid_binary(&parsed, &g);
            std::fs::write(path, &bytes).map_err(|e| {
                ServiceError::new(
                    crate::wire::ErrorKind::Internal,
                    format!("cannot write {}: {e}", path.display()),
                )
            })?;
            to_json(&serde_json::json!({
                "written": path.display().to_string(),
                "bytes": bytes.len(),
                "rows": parsed.headings_deg.len(),
                "cols": parsed.slopes_deg.len(),
            }))
        }
    }
}

fn to_json<T: serde::Serialize>(v: &T) -> Result<String, ServiceError> {
    serde_json::to_string_pretty(v)
        .map_err(|e| ServiceError::new(crate::wire::ErrorKind::Internal, e.to_string()))
}

/// `slopesteer serve`: a multi-threaded runtime, logging (and the OTLP export, which lives on
/// the runtime), the server until SIGTERM/SIGINT.
fn serve(config: crate::config::ServeConfig) -> i32 {
    if !config.transparent_huge_pages {
        // Before the runtime and the caches allocate (see the flag's documentation).
        crate::service::memory::disable_transparent_huge_pages();
    }
    let rt = match tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("cannot start the runtime: {e}");
            return 1;
        }
    };
    let telemetry = rt.block_on(async {
        crate::telemetry::init(
            &config.log,
            config.log_format,
            config.otlp_endpoint.as_deref(),
        )
    });
    let code = match rt.block_on(crate::api::server::run(config)) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("slopesteer serve: {e}");
            1
        }
    };
    // The spans still buffered go out while the runtime is alive.
    drop(telemetry);
    // Cancelled solver jobs end within one solve; never wait on a blocking thread for long.
    rt.shutdown_timeout(std::time::Duration::from_secs(2));
    code
}
