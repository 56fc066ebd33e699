//! `slopesteer-loadtest`: the service's load-test suite (see the crate's library docs).

use clap::Parser;

/// Bounded load tests of a slopesteer server over HTTP and gRPC, sized for a 2-core machine.
#[derive(Debug, Parser)]
#[command(name = "slopesteer-loadtest", version)]
struct Cli {
    #[command(flatten)]
    config: slopesteer_loadtest::LoadtestConfig,
}

fn main() {
    let cli = Cli::parse();
    std::process::exit(slopesteer_loadtest::run(cli.config));
}
