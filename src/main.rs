//! `slopesteer` binary: thin entry point over the library.

use clap::Parser;

fn main() {
    let cli = slopesteer::cli::Cli::parse();
    std::process::exit(slopesteer::cli::run(cli));
}
