//! Command line: `slopesteer solve [FILE|-]` and `slopesteer sweep [FILE|-]` (issue 2).
//!
//! Both read api.md JSON and print the answer JSON on stdout. Exit 0 when the question was
//! answered (an infeasible turn is an answer), 2 with the api.md error JSON on stderr for invalid
//! input, 1 when the input cannot be read.

use std::io::Read;
use std::path::PathBuf;

use clap::{Parser, Subcommand};

use crate::model::{self, SolveOptions};
use crate::wire::response::SolveResponse;
use crate::wire::sweep::{DEFAULT_MAX_POINTS, SweepPointOut, SweepResponse, parse_sweep_request};
use crate::wire::{WireError, request::parse_solve_request};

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
    Serve(crate::api::config::ServeConfig),
    /// Solve one SolveRequest (api.md) and print the SolveResponse.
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

/// Solves a SolveRequest given as JSON text.
pub fn solve_json(text: &[u8]) -> Result<SolveResponse, WireError> {
    let problem = parse_solve_request(text)?;
    let sol = model::solve(&problem)?;
    Ok(SolveResponse::from(&sol))
}

/// Solves a sweep request given as JSON text (parallel chunks).
pub fn sweep_json(text: &[u8], max_points: usize) -> Result<SweepResponse, WireError> {
    let parsed = parse_sweep_request(text, max_points)?;
    let problems: Vec<_> = parsed.points.iter().map(|p| p.problem).collect();
    let results = model::sweep::solve_all(&problems, &SolveOptions::default(), true);
    let mut points = Vec::with_capacity(results.len());
    for (p, r) in parsed.points.into_iter().zip(results) {
        points.push(SweepPointOut {
            value: p.value,
            result: SolveResponse::from(&r?),
        });
    }
    Ok(SweepResponse {
        parameter: parsed.parameter,
        points,
    })
}

/// Runs the CLI; returns the process exit code.
pub fn run(cli: Cli) -> i32 {
    let (path, out) = match &cli.command {
        Command::Serve(config) => return serve(config.clone()),
        Command::Solve { input } => (input, None),
        Command::Sweep { input, max_points } => (input, Some(*max_points)),
    };
    let text = match read_input(path) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("cannot read {}: {e}", path.display());
            return 1;
        }
    };
    let answer = match out {
        None => solve_json(&text).and_then(|r| to_json(&r)),
        Some(max) => sweep_json(&text, max).and_then(|r| to_json(&r)),
    };
    match answer {
        Ok(json) => {
            println!("{json}");
            0
        }
        Err(e) => {
            eprintln!(
                "{}",
                serde_json::to_string_pretty(&e.body()).unwrap_or_else(|_| e.to_string())
            );
            2
        }
    }
}

fn to_json<T: serde::Serialize>(v: &T) -> Result<String, WireError> {
    serde_json::to_string_pretty(v)
        .map_err(|e| WireError::new(crate::wire::ErrorKind::Internal, e.to_string()))
}

/// `slopesteer serve`: logging, a multi-threaded runtime, the server until SIGTERM/SIGINT.
fn serve(config: crate::api::config::ServeConfig) -> i32 {
    crate::telemetry::init(&config.log, config.log_format);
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
    match rt.block_on(crate::api::server::run(config)) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("slopesteer serve: {e}");
            1
        }
    }
}
