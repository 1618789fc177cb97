//! `cargo viewer` (`cargo xtask viewer`): the viewer built and run so that it builds on a machine
//! with nothing but Rust, with the gamepad wherever the system can give it.
//!
//! The viewer's `gamepad` feature (gilrs) links libudev, which its build script finds with
//! pkg-config; without `libudev-dev` and `pkg-config` that build script fails. So the feature is
//! off by default and this command turns it on only when `pkg-config --exists libudev` says the
//! build will work; otherwise it builds without it and says, in one line, how to get it.
//! `cargo xtask check-viewer` makes the same choice and runs `cargo check` instead: the test
//! command's `fresh` stage runs it with pkg-config hidden.

use std::ffi::OsString;

use crate::cmd::{Cmd, Error};
use crate::stages::Ctx;

/// The viewer's package.
pub const PACKAGE: &str = "quadwalk-viewer";

/// The feature that needs libudev.
pub const GAMEPAD_FEATURE: &str = "gamepad";

/// The pkg-config package the gamepad feature links.
pub const LIBUDEV: &str = "libudev";

/// The one line printed when the viewer is built without the gamepad.
pub const GAMEPAD_HINT: &str = "cargo viewer: building without the gamepad (pkg-config finds no \
                                libudev); to have it: sudo apt install libudev-dev pkg-config";

/// What the cargo command does with the viewer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Build {
    /// `cargo run --release`, then the viewer's arguments.
    Run,
    /// `cargo check` (debug profile: it shares the clippy stage's dependencies), no arguments.
    Check,
}

/// The pkg-config program: `$PKG_CONFIG` when set, as the build scripts' `pkg-config` crate
/// reads it, else `pkg-config`.
fn pkg_config_program(env: Option<OsString>) -> OsString {
    env.filter(|p| !p.is_empty())
        .unwrap_or_else(|| "pkg-config".into())
}

/// Whether pkg-config finds libudev, i.e. whether the gamepad feature will build.
pub fn libudev_found() -> bool {
    Cmd::new(pkg_config_program(std::env::var_os("PKG_CONFIG")))
        .args(["--exists", LIBUDEV])
        .succeeds_quietly()
}

/// Cargo's arguments for `build`, with the gamepad when `gamepad` (the viewer's own arguments
/// and `--manifest-path` come after these).
pub fn cargo_args(build: Build, gamepad: bool) -> Vec<&'static str> {
    let mut args = match build {
        Build::Run => vec!["run", "--release"],
        Build::Check => vec!["check"],
    };
    args.extend(["-p", PACKAGE]);
    if gamepad {
        args.extend(["--features", GAMEPAD_FEATURE]);
    }
    args
}

/// Whether to build with the gamepad, printing [`GAMEPAD_HINT`] when not.
fn choose_gamepad() -> bool {
    let found = libudev_found();
    if !found {
        eprintln!("{GAMEPAD_HINT}");
    }
    found
}

/// `cargo viewer ARGS`: builds the viewer (release) and becomes it, in the caller's working
/// directory (where `logs/` and relative paths are), so its exit code and signals are the
/// user's. Returns only when cargo could not start.
pub fn run(ctx: &Ctx, viewer_args: &[String]) -> Error {
    ctx.cargo_in_cwd()
        .args(cargo_args(Build::Run, choose_gamepad()))
        .arg("--manifest-path")
        .arg(ctx.root.join("Cargo.toml"))
        .arg("--")
        .args(viewer_args)
        .exec()
}

/// `cargo xtask check-viewer`: `cargo check` of the viewer with the features `cargo viewer`
/// would choose.
pub fn check(ctx: &Ctx) -> Result<(), Error> {
    ctx.cargo()
        .args(cargo_args(Build::Check, choose_gamepad()))
        .run()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builds_the_release_viewer_with_the_gamepad_only_when_asked() {
        let line = |build, gamepad| cargo_args(build, gamepad).join(" ");
        assert_eq!(
            line(Build::Run, true),
            "run --release -p quadwalk-viewer --features gamepad"
        );
        assert_eq!(line(Build::Run, false), "run --release -p quadwalk-viewer");
        assert_eq!(
            line(Build::Check, true),
            "check -p quadwalk-viewer --features gamepad"
        );
        assert_eq!(line(Build::Check, false), "check -p quadwalk-viewer");
    }

    #[test]
    fn honours_pkg_config_like_the_build_scripts() {
        assert_eq!(pkg_config_program(None), "pkg-config");
        assert_eq!(pkg_config_program(Some("".into())), "pkg-config");
        assert_eq!(pkg_config_program(Some("/bin/false".into())), "/bin/false");
    }

    #[test]
    fn the_hint_is_one_line_naming_the_packages() {
        assert_eq!(GAMEPAD_HINT.lines().count(), 1);
        assert!(GAMEPAD_HINT.contains("apt install libudev-dev pkg-config"));
    }
}
