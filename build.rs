//! Compiles proto/ with protox (pure Rust: no protoc needed) and writes the descriptor set that
//! gRPC reflection serves.

use prost::Message;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("cargo:rerun-if-changed=proto/slopesteer/v1/slopesteer.proto");
    let fds = protox::compile(["slopesteer/v1/slopesteer.proto"], ["proto"])?;
    let out = std::path::PathBuf::from(std::env::var("OUT_DIR")?);
    std::fs::write(out.join("slopesteer_descriptor.bin"), fds.encode_to_vec())?;
    tonic_prost_build::configure()
        .build_server(true)
        .build_client(true)
        .compile_fds(fds)?;
    Ok(())
}
