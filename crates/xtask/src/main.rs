//! `cargo xtask`: quadwalk's one test command and other project chores.
//!
//! `cargo xtask test` runs, in order, every check CI runs (see [`stages::STAGES`]); CI's `.ci/run`
//! calls exactly that. `cargo xtask bench` runs the core's criterion benchmarks. `cargo xtask
//! viewer ARGS` (the `cargo viewer` alias) builds and runs the viewer with the gamepad when the
//! system can build it (see [`viewer`]).
//!
//! The crate is std only and has no dependencies, so it builds in a second or two. Layout:
//! - `main.rs`: argument parsing, usage and exit codes;
//! - `stages.rs`: the stage list and the runner that times them and stops at the first failure;
//! - `setup.rs`: installing what the stages need (Rust target and components, Debian packages,
//!   a Python venv);
//! - `viewer.rs`: `cargo viewer` and `check-viewer`: the viewer's features chosen by what the
//!   system has;
//! - `cmd.rs`: running child commands (echoed, output streamed through) and the error type.
//!
//! Adding a check is one function in `stages.rs` plus one line in `STAGES`.

mod cmd;
mod setup;
mod stages;
mod viewer;

use std::ffi::OsString;
use std::fmt;
use std::process::ExitCode;

use cmd::Error;
use stages::Ctx;

/// Exit code for a failing check or a command that could not run.
const EXIT_FAILURE: u8 = 1;
/// Exit code for a usage error: unknown subcommand, flag or argument.
const EXIT_USAGE: u8 = 2;

/// What the command line asks for.
#[derive(Debug, PartialEq, Eq)]
enum Command {
    /// `cargo xtask test`: every stage in [`stages::STAGES`].
    Test,
    /// `cargo xtask bench [-- ARGS]`: `cargo bench -p quadwalk-core [-- ARGS]`.
    Bench { args: Vec<String> },
    /// `cargo xtask viewer [--] [ARGS]` (`cargo viewer`): the release viewer run with ARGS.
    Viewer { args: Vec<String> },
    /// `cargo xtask check-viewer`: `cargo check` of the viewer as `viewer` would build it.
    CheckViewer,
    /// `cargo xtask help`, `--help`, `-h`.
    Help,
}

/// A command line that does not parse. Each variant prints as one line.
#[derive(Debug, PartialEq, Eq)]
enum CliError {
    MissingCommand,
    UnknownCommand(String),
    UnknownFlag { command: &'static str, flag: String },
    UnexpectedArg { command: &'static str, arg: String },
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::MissingCommand => write!(f, "xtask: missing subcommand"),
            CliError::UnknownCommand(c) => write!(f, "xtask: unknown subcommand `{c}`"),
            CliError::UnknownFlag { command, flag } => write!(
                f,
                "xtask: unknown flag `{flag}` for `{command}` (see `cargo xtask help`)"
            ),
            CliError::UnexpectedArg { command, arg } => write!(
                f,
                "xtask: unexpected argument `{arg}` for `{command}` (see `cargo xtask help`)"
            ),
        }
    }
}

impl CliError {
    /// Whether the full usage text should follow the one-line message.
    fn wants_usage(&self) -> bool {
        matches!(self, CliError::MissingCommand | CliError::UnknownCommand(_))
    }
}

fn is_help(arg: &str) -> bool {
    matches!(arg, "-h" | "--help" | "help")
}

/// Rejects everything in `rest` (the arguments after a subcommand that takes none).
fn no_args(command: &'static str, rest: &[String]) -> Result<(), CliError> {
    match rest.first() {
        None => Ok(()),
        Some(a) if a.starts_with('-') => Err(CliError::UnknownFlag {
            command,
            flag: a.clone(),
        }),
        Some(a) => Err(CliError::UnexpectedArg {
            command,
            arg: a.clone(),
        }),
    }
}

/// Parses the arguments after `cargo xtask`.
fn parse(args: &[String]) -> Result<Command, CliError> {
    let Some((first, rest)) = args.split_first() else {
        return Err(CliError::MissingCommand);
    };
    match first.as_str() {
        a if is_help(a) => Ok(Command::Help),
        "test" => {
            if rest.iter().any(|a| a == "-h" || a == "--help") {
                return Ok(Command::Help);
            }
            no_args("test", rest)?;
            Ok(Command::Test)
        }
        "bench" => {
            let (ours, forwarded) = match rest.iter().position(|a| a == "--") {
                Some(i) => (&rest[..i], &rest[i + 1..]),
                None => (rest, &[][..]),
            };
            if ours.iter().any(|a| a == "-h" || a == "--help") {
                return Ok(Command::Help);
            }
            no_args("bench", ours)?;
            Ok(Command::Bench {
                args: forwarded.to_vec(),
            })
        }
        // Everything after `viewer` is the viewer's, `--help` included.
        "viewer" => Ok(Command::Viewer {
            args: rest
                .strip_prefix(&["--".to_string()])
                .unwrap_or(rest)
                .to_vec(),
        }),
        "check-viewer" => {
            if rest.iter().any(|a| a == "-h" || a == "--help") {
                return Ok(Command::Help);
            }
            no_args("check-viewer", rest)?;
            Ok(Command::CheckViewer)
        }
        other => Err(CliError::UnknownCommand(other.to_string())),
    }
}

/// The usage text, with the stage list taken from [`stages::STAGES`].
fn usage() -> String {
    let mut s = String::from(
        "cargo xtask: quadwalk's project chores\n\
         \n\
         USAGE:\n    \
             cargo xtask <COMMAND>\n\
         \n\
         COMMANDS:\n    \
             test              run every check CI runs, in order, stopping at the first failure\n    \
             bench [-- ARGS]   run the core's criterion benchmarks (cargo bench -p quadwalk-core)\n    \
             viewer [ARGS]     build and run the viewer (release) with ARGS, with the gamepad when\n                      \
                               pkg-config finds libudev (`cargo viewer` is this)\n    \
             check-viewer      cargo check the viewer with the features `viewer` would choose\n    \
             help              print this message\n\
         \n\
         STAGES of `cargo xtask test`:\n",
    );
    for (i, stage) in stages::STAGES.iter().enumerate() {
        s.push_str(&format!(
            "    {}. {:<8} {}\n",
            i + 1,
            stage.name,
            stage.title
        ));
    }
    s
}

/// Runs a parsed command; the error is the one line to print before exiting with failure.
fn run(command: Command) -> Result<(), String> {
    match command {
        Command::Help => {
            print!("{}", usage());
            Ok(())
        }
        Command::Test => {
            let ctx = Ctx::from_env().map_err(|e| format!("xtask: {e}"))?;
            stages::run_stages(&ctx, stages::STAGES)
                .map(|timings| stages::print_summary(&timings))
                .map_err(|failure| failure.to_string())
        }
        Command::Bench { args } => {
            let ctx = Ctx::from_env().map_err(|e| format!("xtask: {e}"))?;
            bench(&ctx, &args).map_err(|e| format!("xtask bench: {e}"))
        }
        Command::Viewer { args } => {
            let ctx = Ctx::from_env().map_err(|e| format!("xtask: {e}"))?;
            Err(format!("xtask viewer: {}", viewer::run(&ctx, &args)))
        }
        Command::CheckViewer => {
            let ctx = Ctx::from_env().map_err(|e| format!("xtask: {e}"))?;
            viewer::check(&ctx).map_err(|e| format!("xtask check-viewer: {e}"))
        }
    }
}

fn bench(ctx: &Ctx, args: &[String]) -> Result<(), Error> {
    let mut cmd = ctx.cargo().args(["bench", "-p", "quadwalk-core"]);
    if !args.is_empty() {
        cmd = cmd.arg("--").args(args);
    }
    cmd.run()
}

/// Maps the outcome of a command line to what gets printed and the exit code.
fn exit_code(args: &[String]) -> u8 {
    match parse(args) {
        Ok(command) => match run(command) {
            Ok(()) => 0,
            Err(line) => {
                eprintln!("{line}");
                EXIT_FAILURE
            }
        },
        Err(e) => {
            eprintln!("{e}");
            if e.wants_usage() {
                eprint!("\n{}", usage());
            }
            EXIT_USAGE
        }
    }
}

fn main() -> ExitCode {
    // `args_os`, not `args`: a non-UTF-8 argument must be a usage error, not a panic.
    let args: Vec<String> = std::env::args_os()
        .skip(1)
        .map(|a: OsString| a.to_string_lossy().into_owned())
        .collect();
    ExitCode::from(exit_code(&args))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    fn check(line: &str, expected: Result<Command, CliError>) {
        assert_eq!(parse(&args(line)), expected, "parsing `{line}`");
    }

    #[test]
    fn parses_subcommands() {
        check("test", Ok(Command::Test));
        check("bench", Ok(Command::Bench { args: vec![] }));
        check(
            "bench -- tick --save-baseline main",
            Ok(Command::Bench {
                args: args("tick --save-baseline main"),
            }),
        );
        check("bench --", Ok(Command::Bench { args: vec![] }));
        check("viewer", Ok(Command::Viewer { args: vec![] }));
        for line in [
            "viewer --replay a.mcap --no-hud",
            "viewer -- --replay a.mcap --no-hud",
        ] {
            check(
                line,
                Ok(Command::Viewer {
                    args: args("--replay a.mcap --no-hud"),
                }),
            );
        }
        check(
            "viewer --help",
            Ok(Command::Viewer {
                args: args("--help"),
            }),
        );
        check("check-viewer", Ok(Command::CheckViewer));
        for help in [
            "help",
            "--help",
            "-h",
            "test --help",
            "test -h",
            "bench -h",
            "check-viewer -h",
        ] {
            check(help, Ok(Command::Help));
        }
    }

    #[test]
    fn rejects_unknown_subcommands_flags_and_arguments() {
        check("", Err(CliError::MissingCommand));
        check("tset", Err(CliError::UnknownCommand("tset".into())));
        check(
            "--verbose",
            Err(CliError::UnknownCommand("--verbose".into())),
        );
        check(
            "test --skip-setup",
            Err(CliError::UnknownFlag {
                command: "test",
                flag: "--skip-setup".into(),
            }),
        );
        check(
            "test fmt",
            Err(CliError::UnexpectedArg {
                command: "test",
                arg: "fmt".into(),
            }),
        );
        check(
            "bench --quick -- tick",
            Err(CliError::UnknownFlag {
                command: "bench",
                flag: "--quick".into(),
            }),
        );
    }

    #[test]
    fn usage_errors_exit_2_and_print_one_line() {
        for line in [
            "",
            "tset",
            "test --nope",
            "test extra",
            "bench nope",
            "check-viewer --release",
        ] {
            let a = args(line);
            let Err(e) = parse(&a) else {
                panic!("`{line}` should not parse");
            };
            assert_eq!(e.to_string().lines().count(), 1, "{e}");
            assert_eq!(exit_code(&a), EXIT_USAGE, "`{line}`");
        }
        assert!(CliError::UnknownCommand("x".into()).wants_usage());
        assert!(
            !CliError::UnknownFlag {
                command: "test",
                flag: "-x".into()
            }
            .wants_usage()
        );
    }

    #[test]
    fn help_exits_0() {
        assert_eq!(exit_code(&args("help")), 0);
    }

    #[test]
    fn usage_lists_every_subcommand_and_stage() {
        let u = usage();
        for word in ["test", "bench", "viewer [ARGS]", "check-viewer", "help"] {
            assert!(u.contains(word), "{word} missing from usage");
        }
        for stage in stages::STAGES {
            assert!(u.contains(stage.title), "{} missing from usage", stage.name);
        }
    }
}
