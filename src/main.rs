//! `slopesteer` binary: thin entry point over the library.

use clap::Parser;

/// mimalloc instead of glibc's malloc: an uncached request allocates and frees a few hundred
/// small blocks (request, answer, cache entry), and glibc's bins were a tenth of its time in a
/// profile.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    slopesteer::service::memory::configure_allocator();
    let cli = slopesteer::cli::Cli::parse();
    std::process::exit(slopesteer::cli::run(cli));
}
