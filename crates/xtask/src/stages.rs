//! The stages of `cargo xtask test`, in order, and the runner that times them.
//!
//! To add a check (QEMU Cortex-M7 run, firmware build + hex, offscreen render, `check_urdf`, log
//! read-back): write one `fn name(ctx: &Ctx) -> Result<(), Error>` below, installing what it needs
//! first with [`setup::ensure_apt`] / [`setup::ensure_python_venv`], and add one line to
//! [`STAGES`].

use std::ffi::OsString;
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::cmd::{Cmd, Error};
use crate::{setup, viewer};

/// The Teensy 4.x target.
pub const THUMB_TARGET: &str = "thumbv7em-none-eabihf";

/// The `no_std` crates that must build for [`THUMB_TARGET`].
pub const NO_STD_CRATES: &[&str] = &[
    "quadwalk-core",
    "quadwalk-link",
    "quadwalk-robot",
    "quadwalk-config",
    "quadwalk-scenario",
];

/// The oldest Rust every workspace crate but the viewer declares (the workspace's
/// `rust-version`), and is checked with. The viewer declares what egui needs (1.95): the
/// stable toolchain of the other stages. (`firmware/`, its own cargo project, declares 1.89 too;
/// its libraries are checked here, its board layer only with stable.)
pub const MSRV: &str = "1.89";

/// The rustup components the stages use.
pub const RUST_COMPONENTS: &[&str] = &["rustfmt", "clippy"];

/// The folder name, under the target directory, of the venv Python-based stages share.
pub const VENV_DIR_NAME: &str = "xtask-venv";

/// One step of `cargo xtask test`.
pub struct Stage {
    /// Short name, used in the failure message and the summary.
    pub name: &'static str,
    /// What the header shows: the command, or what the stage does.
    pub title: &'static str,
    pub run: fn(&Ctx) -> Result<(), Error>,
}

/// Every stage of `cargo xtask test`, in the order they run.
pub const STAGES: &[Stage] = &[
    Stage {
        name: "setup",
        title: "setup: Rust target thumbv7em-none-eabihf, rustfmt, clippy; libudev-dev and pkg-config (the viewer's gamepad)",
        run: setup,
    },
    Stage {
        name: "fmt",
        title: "cargo fmt --all --check",
        run: fmt,
    },
    Stage {
        name: "clippy",
        title: "cargo clippy --workspace --all-targets --all-features -- -D warnings",
        run: clippy,
    },
    Stage {
        name: "fresh",
        title: "viewer as `cargo viewer` builds it: gamepad here; pkg-config hidden (PKG_CONFIG=/bin/false), it builds without and says so in one line",
        run: fresh,
    },
    Stage {
        name: "test",
        title: "cargo test --workspace",
        run: test,
    },
    Stage {
        name: "no_std",
        title: "no_std crates: cargo build --release --target thumbv7em-none-eabihf",
        run: no_std,
    },
    Stage {
        name: "msrv",
        title: "every crate but the viewer: cargo check with Rust 1.89, the declared rust-version (rustup installs it)",
        run: msrv,
    },
    Stage {
        name: "urdf",
        title: "check_urdf (liburdfdom-tools) on the shipped and the exported URDF",
        run: urdf,
    },
    Stage {
        name: "log",
        title: "MCAP log read back by Python (mcap, protobuf) and converted by Rerun",
        run: log_readback,
    },
    Stage {
        name: "render",
        title: "viewer: offscreen render on Mesa's software Vulkan (llvmpipe), pixels checked",
        run: render,
    },
    Stage {
        name: "window",
        title: "viewer: a window under Xvfb steered by xdotool key presses, log checked",
        run: window,
    },
    Stage {
        name: "firmware",
        title: "firmware: fmt, clippy, release build for the Teensy 4, hex, flash and RAM use; `cargo flash` without a board gives up",
        run: firmware,
    },
    Stage {
        name: "m7",
        title: "Cortex-M7 (QEMU mps2-an500): scenario hash equals the host's; instructions per tick",
        run: m7,
    },
    Stage {
        name: "doc",
        title: "cargo doc --workspace --no-deps (RUSTDOCFLAGS=-D warnings)",
        run: doc,
    },
];

fn setup(ctx: &Ctx) -> Result<(), Error> {
    setup::ensure_rust_target(ctx, THUMB_TARGET)?;
    setup::ensure_rust_components(ctx, RUST_COMPONENTS)?;
    // gilrs (the viewer's default gamepad feature) links libudev, found with pkg-config.
    setup::ensure_apt(&["pkg-config", "libudev-dev"])
}

fn fmt(ctx: &Ctx) -> Result<(), Error> {
    ctx.cargo().args(["fmt", "--all", "--check"]).run()
}

fn clippy(ctx: &Ctx) -> Result<(), Error> {
    ctx.cargo()
        .args([
            "clippy",
            "--workspace",
            "--all-targets",
            // The viewer's `gamepad` is not a default feature: lint it too.
            "--all-features",
            "--",
            "-D",
            "warnings",
        ])
        .run()
}

/// A machine with nothing but Rust, as far as the viewer's build can tell: `PKG_CONFIG=/bin/false`
/// (which the build scripts' `pkg-config` crate and `cargo viewer` obey) makes every pkg-config
/// look-up fail. `cargo xtask check-viewer` (the choice `cargo viewer` makes, then `cargo check`,
/// which runs the same build scripts) must build the viewer and print the gamepad hint once.
/// Here, where setup installed libudev-dev and pkg-config, `cargo viewer` must choose the gamepad
/// (clippy's `--all-features` has built it).
fn fresh(ctx: &Ctx) -> Result<(), Error> {
    if !viewer::libudev_found() {
        return Err(Error::Msg(format!(
            "`pkg-config --exists {}` fails although setup installed libudev-dev and pkg-config: \
             `cargo viewer` would leave the gamepad out",
            viewer::LIBUDEV
        )));
    }
    eprintln!(
        "    pkg-config finds {}: `cargo viewer` builds the gamepad",
        viewer::LIBUDEV
    );
    let exe = std::env::current_exe()
        .map_err(|e| Error::Msg(format!("cannot find the running xtask: {e}")))?;
    let out = Cmd::new(exe)
        .label("cargo xtask")
        .dir(&ctx.root)
        .env("PKG_CONFIG", "/bin/false")
        .arg("check-viewer")
        .probe()?;
    let stderr = String::from_utf8_lossy(&out.stderr);
    eprint!("{}{stderr}", String::from_utf8_lossy(&out.stdout));
    fresh_verdict(out.status.success(), &stderr)
}

/// The `fresh` stage's judgement of `check-viewer`'s exit and stderr.
fn fresh_verdict(built: bool, stderr: &str) -> Result<(), Error> {
    let hints = stderr
        .lines()
        .filter(|line| line.trim() == viewer::GAMEPAD_HINT)
        .count();
    if !built {
        Err(Error::Msg(
            "the viewer does not build without pkg-config (its output is above)".into(),
        ))
    } else if hints != 1 {
        Err(Error::Msg(format!(
            "built, but printed the gamepad hint {hints} times instead of once: {:?}",
            viewer::GAMEPAD_HINT
        )))
    } else {
        Ok(())
    }
}

fn test(ctx: &Ctx) -> Result<(), Error> {
    ctx.cargo().args(["test", "--workspace"]).run()
}

/// One build per crate, so each is checked with its own features (no unification with a
/// std-using sibling that would hide a missing `default-features = false`).
fn no_std(ctx: &Ctx) -> Result<(), Error> {
    for krate in NO_STD_CRATES {
        ctx.cargo()
            .args(["build", "--release", "--target", THUMB_TARGET, "-p", krate])
            .run()?;
    }
    Ok(())
}

/// Every workspace crate but the viewer builds with the oldest Rust it declares ([`MSRV`]): a
/// firmware or library user need not follow stable. Its own target directory: another compiler's
/// artifacts.
fn msrv(ctx: &Ctx) -> Result<(), Error> {
    ctx.cmd("rustup")
        .args(["toolchain", "install", MSRV, "--profile", "minimal"])
        .run()?;
    ctx.cmd("rustup")
        .args(["run", MSRV, "cargo", "check", "--workspace"])
        .args(["--exclude", "quadwalk-viewer"])
        .env("CARGO_TARGET_DIR", ctx.target_dir.join("msrv"))
        .run()
}

/// ROS's own parser accepts the robot description (quadwalk-model's CLI test, opted in).
fn urdf(ctx: &Ctx) -> Result<(), Error> {
    setup::ensure_apt(&["liburdfdom-tools"])?;
    ctx.ignored_tests("crates/quadwalk-model", &["cli"])?
        .into_iter()
        .try_for_each(|test| test.run())
}

/// The log read back by independent readers (quadwalk-log's ignored Python-backed tests): the
/// PyPI `mcap` package, every message decoded from the schema its channel carries by
/// `mcap-protobuf-support` and `mcap-ros2-support` (tests/python.rs); and Rerun 0.46.1, the
/// log converted by `rerun mcap convert` (every link's transforms, the URDF's geometry) and by
/// tools/rerun_convert.py (every joint's angle and the margin as plottable scalars), each
/// recording read back by the rerun SDK (tests/rerun.rs). rerun-sdk is pinned, the lenses the
/// converter uses being young API; its wheel is 186 MB (with pyarrow and numpy, 270 MB to
/// download and a venv of 860 MB).
fn log_readback(ctx: &Ctx) -> Result<(), Error> {
    let venv = setup::ensure_python_venv(
        &ctx.venv_dir(),
        &[
            "mcap",
            "mcap-protobuf-support",
            "mcap-ros2-support",
            "rerun-sdk==0.46.1",
        ],
    )?;
    ctx.ignored_tests("crates/quadwalk-log", &["python", "rerun"])?
        .into_iter()
        .try_for_each(|test| test.env("QUADWALK_PYTHON", venv.python()).run())
}

/// The viewer's GPU tests (ignored in plain `cargo test`) on Mesa's software Vulkan driver.
fn render(ctx: &Ctx) -> Result<(), Error> {
    setup::ensure_apt(&["mesa-vulkan-drivers"])?;
    viewer_tests(ctx, "gpu")
}

/// The viewer's windowed test (ignored in plain `cargo test`): Xvfb, xdotool, llvmpipe.
fn window(ctx: &Ctx) -> Result<(), Error> {
    setup::ensure_apt(&["xvfb", "xdotool", "mesa-vulkan-drivers"])?;
    viewer_tests(ctx, "x11")
}

fn viewer_tests(ctx: &Ctx, test: &str) -> Result<(), Error> {
    let runtime_dir = ctx.target_dir.join("xdg-runtime");
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::create_dir_all(&runtime_dir)
            .and_then(|()| {
                std::fs::set_permissions(&runtime_dir, std::fs::Permissions::from_mode(0o700))
            })
            .map_err(|e| Error::Msg(format!("cannot create {}: {e}", runtime_dir.display())))?;
    }
    ctx.ignored_tests("viewer", &[test])?
        .into_iter()
        // Mesa warns on every start without a runtime directory.
        .try_for_each(|test| {
            test.env("XDG_RUNTIME_DIR", &runtime_dir)
                .arg("--test-threads=1")
                .run()
        })
}

/// The Teensy firmware is its own cargo project (`firmware/`); it builds into `firmware/` under
/// the target directory, so a shared `CARGO_TARGET_DIR` keeps host and firmware apart.
fn firmware(ctx: &Ctx) -> Result<(), Error> {
    setup::ensure_apt(&["binutils-arm-none-eabi"])?;
    let dir = ctx.root.join("firmware");
    let target = ctx.target_dir.join("firmware");
    let cargo = |args: &[&str]| {
        ctx.cargo()
            .dir(&dir)
            .env("CARGO_TARGET_DIR", &target)
            .args(args.iter().copied())
    };
    cargo(&["fmt", "--check"]).run()?;
    cargo(&["clippy", "--release", "--", "-D", "warnings"]).run()?;
    ctx.cmd("sh")
        .dir(&dir)
        .env("CARGO_TARGET_DIR", &target)
        .arg("build-hex.sh")
        .run()?;
    flash_without_board(ctx, &dir, &target)
}

/// `cargo flash` with no Teensy there: a stand-in `teensy_loader_cli` that, like the real one
/// with `-w`, waits for a board that never comes. The runner must give up after `--wait=1` with
/// its message (exit 1) and must have written the hex where `build-hex.sh` and the README put
/// it, `<target>/quadwalk-firmware.hex`.
fn flash_without_board(ctx: &Ctx, dir: &Path, target: &Path) -> Result<(), Error> {
    let bin = target.join("no-board-bin");
    let loader = bin.join("teensy_loader_cli");
    let hex = target.join("quadwalk-firmware.hex");
    {
        use std::os::unix::fs::PermissionsExt;
        let _ = std::fs::remove_file(&hex);
        std::fs::create_dir_all(&bin)
            .and_then(|()| std::fs::write(&loader, "#!/bin/sh\nexec sleep 120\n"))
            .and_then(|()| {
                std::fs::set_permissions(&loader, std::fs::Permissions::from_mode(0o755))
            })
            .map_err(|e| Error::Msg(format!("cannot write {}: {e}", loader.display())))?;
    }
    let mut path = OsString::from(&bin);
    path.push(":");
    path.push(std::env::var_os("PATH").unwrap_or_default());
    let start = Instant::now();
    let out = ctx
        .cargo()
        .dir(dir)
        .env("CARGO_TARGET_DIR", target)
        .env("PATH", path)
        .args(["flash", "--", "--wait=1"])
        .probe()?;
    let took = start.elapsed();
    let stderr = String::from_utf8_lossy(&out.stderr);
    eprint!("{}{stderr}", String::from_utf8_lossy(&out.stdout));
    if out.status.code() != Some(1) || !stderr.contains("no Teensy in bootloader mode after 1 s") {
        return Err(Error::Msg(format!(
            "`cargo flash` without a board: expected exit 1 and the no-Teensy message, got {}",
            out.status
        )));
    }
    if took > Duration::from_secs(30) {
        return Err(Error::Msg(format!(
            "`cargo flash --wait=1` without a board took {}",
            format_duration(took)
        )));
    }
    if !hex.is_file() {
        return Err(Error::Msg(format!(
            "`cargo flash` did not write {}",
            hex.display()
        )));
    }
    Ok(())
}

/// The core on an emulated Cortex-M7, built as the firmware is (`target-cpu=cortex-m7`): the
/// scripted scenario's joint-command stream must hash the same as on the host.
fn m7(ctx: &Ctx) -> Result<(), Error> {
    setup::ensure_apt(&["qemu-system-arm", "binutils"])?;
    ctx.cmd("bash")
        .env("QW_M7_CPUS", "cortex-m7")
        .arg("harness/run.sh")
        .run()
}

fn doc(ctx: &Ctx) -> Result<(), Error> {
    let mut flags = std::env::var_os("RUSTDOCFLAGS").unwrap_or_default();
    if !flags.is_empty() {
        flags.push(" ");
    }
    flags.push("-D warnings");
    ctx.cargo()
        .env("RUSTDOCFLAGS", flags)
        .args(["doc", "--workspace", "--no-deps"])
        .run()
}

/// Where the stages run: the workspace and its target directory.
#[derive(Debug)]
pub struct Ctx {
    /// The workspace root (the folder of the root `Cargo.toml`).
    pub root: PathBuf,
    /// Cargo's target directory: `$CARGO_TARGET_DIR` when set, else `<root>/target`.
    pub target_dir: PathBuf,
    /// The cargo that runs us (`$CARGO`), so children use the same toolchain.
    cargo: OsString,
    /// Whether children must be told the target directory: only when `$CARGO_TARGET_DIR` is
    /// relative, as it was relative to a working directory they do not share.
    pass_target_dir: bool,
}

impl Ctx {
    /// The context of this process: root from `CARGO_MANIFEST_DIR`, so any working directory works.
    pub fn from_env() -> Result<Ctx, Error> {
        let root = workspace_root(Path::new(env!("CARGO_MANIFEST_DIR")))?;
        let env_dir = std::env::var_os("CARGO_TARGET_DIR").filter(|d| !d.is_empty());
        let pass_target_dir = env_dir.as_ref().is_some_and(|d| Path::new(d).is_relative());
        let cwd = std::env::current_dir()
            .map_err(|e| Error::Msg(format!("cannot read the working directory: {e}")))?;
        Ok(Ctx {
            target_dir: resolve_target_dir(&root, env_dir, &cwd),
            root,
            cargo: std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()),
            pass_target_dir,
        })
    }

    /// A command run in the workspace root.
    pub fn cmd(&self, program: &str) -> Cmd {
        Cmd::new(program).dir(&self.root)
    }

    /// `cargo`, run in the workspace root.
    pub fn cargo(&self) -> Cmd {
        self.cargo_in_cwd().dir(&self.root)
    }

    /// `cargo`, run in this process's working directory.
    pub fn cargo_in_cwd(&self) -> Cmd {
        let cmd = Cmd::new(&self.cargo).label("cargo");
        if self.pass_target_dir {
            cmd.env("CARGO_TARGET_DIR", &self.target_dir)
        } else {
            cmd
        }
    }

    /// The opted-in (`#[ignore]`d) tests of the integration tests `tests` (file stems under
    /// `<package>/tests/`), as commands that run the binaries `cargo test --workspace` built —
    /// the test stage's own, not a rebuild: `cargo test -p` would unify the dependencies'
    /// features for that package alone and build most of the dependency tree a second time
    /// (five minutes on two cores, cold). They run, as under `cargo test`, in the package's
    /// folder; the echo shows the binary's path.
    pub fn ignored_tests(&self, package: &str, tests: &[&str]) -> Result<Vec<Cmd>, Error> {
        let build = self.cargo().args([
            "test",
            "--workspace",
            "--no-run",
            "--message-format=json-render-diagnostics",
        ]);
        let messages = build.stdout()?;
        let package_dir = self.root.join(package);
        tests
            .iter()
            .map(|test| {
                let source = package_dir.join("tests").join(format!("{test}.rs"));
                let executable = test_executable(&messages, &source).ok_or_else(|| {
                    Error::Msg(format!(
                        "`{}` built no test binary from {}",
                        build.display(),
                        source.display()
                    ))
                })?;
                Ok(Cmd::new(executable).dir(&package_dir).arg("--ignored"))
            })
            .collect()
    }

    /// The venv that Python-based stages share (see [`setup::ensure_python_venv`]).
    pub fn venv_dir(&self) -> PathBuf {
        self.target_dir.join(VENV_DIR_NAME)
    }
}

/// In cargo's JSON messages (one object a line), the executable of the test target built from
/// `source`. The messages are cargo's own (paths JSON-escaped only where they hold `"` or `\\`,
/// which the workspace's do not), so plain string search finds the fields.
fn test_executable(messages: &str, source: &Path) -> Option<PathBuf> {
    let src_path = format!("\"src_path\":\"{}\"", source.display());
    messages
        .lines()
        .filter(|line| line.contains("\"reason\":\"compiler-artifact\""))
        .filter(|line| line.contains(&src_path))
        .find_map(|line| {
            let (_, rest) = line.split_once("\"executable\":\"")?;
            let (path, _) = rest.split_once('"')?;
            Some(PathBuf::from(path))
        })
}

/// `crates/xtask` → the workspace root two levels up, checked to hold a `Cargo.toml`.
fn workspace_root(manifest_dir: &Path) -> Result<PathBuf, Error> {
    manifest_dir
        .ancestors()
        .nth(2)
        .filter(|root| root.join("Cargo.toml").is_file())
        .map(Path::to_path_buf)
        .ok_or_else(|| {
            Error::Msg(format!(
                "no workspace Cargo.toml two levels above {}",
                manifest_dir.display()
            ))
        })
}

/// Cargo's rule: `$CARGO_TARGET_DIR` (relative to the working directory), else `<root>/target`.
/// (A `build.target-dir` in a config file is not looked at.)
fn resolve_target_dir(root: &Path, env_dir: Option<OsString>, cwd: &Path) -> PathBuf {
    match env_dir {
        Some(dir) => cwd.join(dir),
        None => root.join("target"),
    }
}

/// A stage that failed: which one, and why.
#[derive(Debug)]
pub struct StageFailure {
    pub index: usize,
    pub total: usize,
    pub name: &'static str,
    pub error: Error,
}

impl fmt::Display for StageFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "xtask test: FAILED at stage [{}/{}] {}: {}",
            self.index + 1,
            self.total,
            self.name,
            self.error
        )
    }
}

/// Runs `stages` in order, printing a header and the time of each; stops at the first failure.
pub fn run_stages(
    ctx: &Ctx,
    stages: &[Stage],
) -> Result<Vec<(&'static str, Duration)>, StageFailure> {
    let total = stages.len();
    let mut timings = Vec::with_capacity(total);
    for (index, stage) in stages.iter().enumerate() {
        eprintln!("\n==> [{}/{total}] {}", index + 1, stage.title);
        let start = Instant::now();
        let result = (stage.run)(ctx);
        let took = start.elapsed();
        match result {
            Ok(()) => {
                eprintln!("==> {} ok ({})", stage.name, format_duration(took));
                timings.push((stage.name, took));
            }
            Err(error) => {
                eprintln!("==> {} FAILED after {}", stage.name, format_duration(took));
                return Err(StageFailure {
                    index,
                    total,
                    name: stage.name,
                    error,
                });
            }
        }
    }
    Ok(timings)
}

/// Prints each stage's time and the total.
pub fn print_summary(timings: &[(&'static str, Duration)]) {
    let total: Duration = timings.iter().map(|(_, d)| *d).sum();
    eprintln!(
        "\n==> all {} stages passed in {}",
        timings.len(),
        format_duration(total)
    );
    for (name, took) in timings {
        eprintln!("    {name:<8} {:>8}", format_duration(*took));
    }
}

/// `0.4s`, `12.3s`, `2m05s`.
pub fn format_duration(d: Duration) -> String {
    // Below 59.95 s, `{:.1}` would round up to a confusing `60.0s`.
    if d < Duration::from_millis(59_950) {
        format!("{:.1}s", d.as_secs_f64())
    } else {
        let whole = (d.as_millis() + 500) / 1000;
        format!("{}m{:02}s", whole / 60, whole % 60)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_a_test_binary_in_cargos_messages() {
        // Abridged from `cargo test --workspace --no-run --message-format=json-render-diagnostics`.
        let messages = [
            r#"{"reason":"compiler-artifact","package_id":"path+file:///w/viewer#quadwalk-viewer@0.1.0","target":{"kind":["lib"],"name":"quadwalk_viewer","src_path":"/w/viewer/src/lib.rs","test":true},"profile":{"test":true},"executable":"/t/debug/deps/quadwalk_viewer-1","fresh":true}"#,
            r#"{"reason":"compiler-artifact","package_id":"path+file:///w/viewer#quadwalk-viewer@0.1.0","target":{"kind":["test"],"name":"gpu","src_path":"/w/viewer/tests/gpu.rs","test":true},"profile":{"test":false},"executable":null,"fresh":true}"#,
            r#"{"reason":"compiler-artifact","package_id":"path+file:///w/viewer#quadwalk-viewer@0.1.0","target":{"kind":["test"],"name":"gpu","src_path":"/w/viewer/tests/gpu.rs","test":true},"profile":{"test":true},"filenames":["/t/debug/deps/gpu-8c51"],"executable":"/t/debug/deps/gpu-8c51","fresh":true}"#,
            r#"{"reason":"build-finished","success":true}"#,
        ]
        .join("\n");
        assert_eq!(
            test_executable(&messages, Path::new("/w/viewer/tests/gpu.rs")),
            Some(PathBuf::from("/t/debug/deps/gpu-8c51"))
        );
        assert_eq!(
            test_executable(&messages, Path::new("/w/viewer/tests/x11.rs")),
            None
        );
    }
    use std::sync::atomic::{AtomicUsize, Ordering};

    fn test_ctx() -> Ctx {
        Ctx {
            root: PathBuf::from("/nowhere"),
            target_dir: PathBuf::from("/nowhere/target"),
            cargo: "cargo".into(),
            pass_target_dir: false,
        }
    }

    #[test]
    fn stages_run_in_the_documented_order() {
        let names: Vec<_> = STAGES.iter().map(|s| s.name).collect();
        assert_eq!(
            names,
            [
                "setup", "fmt", "clippy", "fresh", "test", "no_std", "msrv", "urdf", "log",
                "render", "window", "firmware", "m7", "doc"
            ],
            "update the README and the help of `cargo xtask test` too"
        );
    }

    #[test]
    fn stage_names_are_unique_single_words() {
        for (i, a) in STAGES.iter().enumerate() {
            assert!(!a.name.contains(' ') && !a.title.is_empty(), "{}", a.name);
            assert!(
                STAGES[i + 1..].iter().all(|b| b.name != a.name),
                "{}",
                a.name
            );
        }
    }

    #[test]
    fn the_fresh_stage_wants_a_build_and_exactly_one_hint() {
        let hint = viewer::GAMEPAD_HINT;
        let ok = format!("    Checking quadwalk-viewer\n{hint}\n    Finished `dev` profile\n");
        assert!(fresh_verdict(true, &ok).is_ok());
        let failed = fresh_verdict(false, &ok).map_err(|e| e.to_string());
        assert!(
            matches!(&failed, Err(m) if m.contains("does not build")),
            "{failed:?}"
        );
        for stderr in [String::new(), format!("{hint}\n{hint}\n")] {
            let wrong = fresh_verdict(true, &stderr).map_err(|e| e.to_string());
            assert!(matches!(&wrong, Err(m) if m.contains("hint")), "{wrong:?}");
        }
    }

    #[test]
    fn the_core_is_built_for_the_teensy() {
        assert!(NO_STD_CRATES.contains(&"quadwalk-core"));
        assert_eq!(THUMB_TARGET, "thumbv7em-none-eabihf");
    }

    // Fake stages count their calls in statics (a stage is a plain `fn`).
    static RAN: AtomicUsize = AtomicUsize::new(0);
    fn ok_stage(_: &Ctx) -> Result<(), Error> {
        RAN.fetch_add(1, Ordering::SeqCst);
        Ok(())
    }
    fn failing_stage(_: &Ctx) -> Result<(), Error> {
        RAN.fetch_add(100, Ordering::SeqCst);
        Err(Error::Msg("boom".into()))
    }

    #[test]
    fn runner_stops_at_the_first_failure_and_names_it() {
        let stages = [
            Stage {
                name: "a",
                title: "a",
                run: ok_stage,
            },
            Stage {
                name: "b",
                title: "b",
                run: failing_stage,
            },
            Stage {
                name: "c",
                title: "c",
                run: ok_stage,
            },
        ];
        let failure = run_stages(&test_ctx(), &stages).err();
        assert_eq!(RAN.load(Ordering::SeqCst), 101, "`c` must not run");
        let Some(failure) = failure else {
            panic!("stage b fails");
        };
        assert_eq!((failure.index, failure.name), (1, "b"));
        let line = failure.to_string();
        assert_eq!(line, "xtask test: FAILED at stage [2/3] b: boom");
    }

    #[test]
    fn runner_times_every_stage_when_all_pass() {
        let stages = [
            Stage {
                name: "x",
                title: "x",
                run: |_| Ok(()),
            },
            Stage {
                name: "y",
                title: "y",
                run: |_| Ok(()),
            },
        ];
        let timings = run_stages(&test_ctx(), &stages).map_err(|f| f.to_string());
        let names: Vec<_> = timings.iter().flatten().map(|(n, _)| *n).collect();
        assert_eq!(names, ["x", "y"]);
    }

    #[test]
    fn formats_durations() {
        for (ms, text) in [
            (0, "0.0s"),
            (430, "0.4s"),
            (12_340, "12.3s"),
            (59_900, "59.9s"),
            (59_960, "1m00s"),
            (125_000, "2m05s"),
            (3_600_000, "60m00s"),
        ] {
            assert_eq!(format_duration(Duration::from_millis(ms)), text, "{ms} ms");
        }
    }

    #[test]
    fn finds_the_workspace_root_and_target_dir() {
        let root = workspace_root(Path::new(env!("CARGO_MANIFEST_DIR"))).unwrap();
        assert!(root.join("crates/xtask/Cargo.toml").is_file());
        assert!(workspace_root(Path::new("/")).is_err());

        let (r, cwd) = (Path::new("/repo"), Path::new("/somewhere"));
        assert_eq!(resolve_target_dir(r, None, cwd), Path::new("/repo/target"));
        assert_eq!(
            resolve_target_dir(r, Some("/cache/t".into()), cwd),
            Path::new("/cache/t")
        );
        assert_eq!(
            resolve_target_dir(r, Some("t".into()), cwd),
            Path::new("/somewhere/t")
        );
        assert_eq!(
            test_ctx().venv_dir(),
            Path::new("/nowhere/target/xtask-venv")
        );
    }
}
