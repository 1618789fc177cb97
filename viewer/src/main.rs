//! `quadwalk-viewer`: see the crate docs and `viewer/README.md`.
fn main() {
    std::process::exit(quadwalk_viewer::cli::main());
}
