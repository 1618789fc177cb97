//! Compiles the log's `.proto` files (the contract, in `proto/`) with protox, a protobuf
//! compiler written in Rust (no `protoc` to install): prost's Rust types into `quadwalk.rs`
//! (`Command` and `Steering` also deserialisable, for version 1 logs), and
//! the descriptors without their comments into `quadwalk.fds`, the schema data written into
//! every log.

use prost::Message;
use std::path::PathBuf;

const PROTOS: [&str; 5] = [
    "quadwalk/joint_commands.proto",
    "quadwalk/body_state.proto",
    "quadwalk/command.proto",
    "quadwalk/physics.proto",
    "quadwalk/imu.proto",
];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("cargo:rerun-if-changed=proto");
    let out = PathBuf::from(std::env::var("OUT_DIR")?);
    let mut compiler = protox::Compiler::new(["proto"])?;
    compiler.include_source_info(true);
    compiler.open_files(PROTOS)?;
    let documented = compiler.file_descriptor_set();

    let mut bare = documented.clone();
    for file in &mut bare.file {
        file.source_code_info = None;
    }
    std::fs::write(out.join("quadwalk.fds"), bare.encode_to_vec())?;

    prost_build::Config::new()
        .out_dir(&out)
        // Version 1 logs wrote `/command` as JSON of these very fields: they read straight
        // into the messages (see `v1.rs`).
        .type_attribute(
            ".quadwalk.Command",
            "#[derive(serde::Deserialize)] #[serde(deny_unknown_fields)]",
        )
        .type_attribute(
            ".quadwalk.Steering",
            "#[derive(serde::Deserialize)] #[serde(deny_unknown_fields)]",
        )
        .compile_fds(documented)?;
    Ok(())
}
