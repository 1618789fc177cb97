//! Child commands: echoed before they run, output streamed through, and the error type.

use std::ffi::OsString;
use std::fmt;
use std::io;
use std::path::{Path, PathBuf};
use std::process::{self, ExitStatus, Output, Stdio};

/// Why a step failed. Each variant prints as one line.
#[derive(Debug)]
pub enum Error {
    /// The command could not be started (most often: the program is not installed).
    Spawn { cmd: String, source: io::Error },
    /// The command ran and exited unsuccessfully.
    Failed { cmd: String, status: ExitStatus },
    /// Anything else, already worded for the user.
    Msg(String),
}

impl Error {
    /// Whether the program itself was not found.
    pub fn is_not_found(&self) -> bool {
        matches!(self, Error::Spawn { source, .. } if source.kind() == io::ErrorKind::NotFound)
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Spawn { cmd, source } if source.kind() == io::ErrorKind::NotFound => {
                write!(f, "`{cmd}`: program not found")
            }
            Error::Spawn { cmd, source } => write!(f, "`{cmd}` could not start: {source}"),
            Error::Failed { cmd, status } => write!(f, "`{cmd}` failed ({status})"),
            Error::Msg(m) => f.write_str(m),
        }
    }
}

/// A command to run: a thin builder over [`process::Command`] that remembers how to print itself.
#[derive(Debug, Clone)]
pub struct Cmd {
    program: OsString,
    /// What the echo shows for the program (`cargo`, not `/root/.rustup/.../bin/cargo`).
    label: String,
    args: Vec<OsString>,
    envs: Vec<(String, OsString)>,
    dir: Option<PathBuf>,
}

impl Cmd {
    /// A command for `program`, run in the current directory.
    pub fn new(program: impl Into<OsString>) -> Cmd {
        let program = program.into();
        Cmd {
            label: program.to_string_lossy().into_owned(),
            program,
            args: Vec::new(),
            envs: Vec::new(),
            dir: None,
        }
    }

    /// Shows `label` instead of the program's path in the echo.
    pub fn label(mut self, label: &str) -> Cmd {
        self.label = label.to_string();
        self
    }

    pub fn arg(mut self, arg: impl Into<OsString>) -> Cmd {
        self.args.push(arg.into());
        self
    }

    pub fn args<I, S>(mut self, args: I) -> Cmd
    where
        I: IntoIterator<Item = S>,
        S: Into<OsString>,
    {
        self.args.extend(args.into_iter().map(Into::into));
        self
    }

    /// Sets an environment variable for the child; it is shown in the echo.
    pub fn env(mut self, key: &str, value: impl Into<OsString>) -> Cmd {
        self.envs.push((key.to_string(), value.into()));
        self
    }

    pub fn dir(mut self, dir: &Path) -> Cmd {
        self.dir = Some(dir.to_path_buf());
        self
    }

    /// The command as a shell line: `KEY='v a l' program arg …`.
    pub fn display(&self) -> String {
        let envs = self
            .envs
            .iter()
            .map(|(k, v)| format!("{k}={}", shell_quote(&v.to_string_lossy())));
        let words = std::iter::once(shell_quote(&self.label))
            .chain(self.args.iter().map(|a| shell_quote(&a.to_string_lossy())));
        envs.chain(words).collect::<Vec<_>>().join(" ")
    }

    fn command(&self) -> process::Command {
        let mut c = process::Command::new(&self.program);
        c.args(&self.args).stdin(Stdio::null());
        for (k, v) in &self.envs {
            c.env(k, v);
        }
        if let Some(dir) = &self.dir {
            c.current_dir(dir);
        }
        c
    }

    fn spawn_error(&self, source: io::Error) -> Error {
        Error::Spawn {
            cmd: self.display(),
            source,
        }
    }

    /// Echoes the command, runs it with its output streaming through, and fails unless it exits 0.
    pub fn run(&self) -> Result<(), Error> {
        eprintln!("$ {}", self.display());
        let status = self.command().status().map_err(|e| self.spawn_error(e))?;
        if status.success() {
            Ok(())
        } else {
            Err(Error::Failed {
                cmd: self.display(),
                status,
            })
        }
    }

    /// Echoes the command and runs it with its output captured, whatever its exit status: for
    /// asking the system what is installed. Only a failure to start is an error.
    pub fn probe(&self) -> Result<Output, Error> {
        eprintln!("$ {}", self.display());
        self.command()
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .output()
            .map_err(|e| self.spawn_error(e))
    }

    /// Runs the command without echo, its output discarded: whether it started and exited 0.
    /// For a yes/no question to the system that the user need not see (`pkg-config --exists`).
    pub fn succeeds_quietly(&self) -> bool {
        self.command()
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|status| status.success())
    }

    /// Hands this process over to the command, stdin included: on Unix it `exec`s, so the
    /// command's exit status and signals (Ctrl-C, SIGTERM) are the caller's own; elsewhere it runs
    /// the command and exits with its status. Returns only when the command could not start.
    pub fn exec(&self) -> Error {
        let mut command = self.command();
        command.stdin(Stdio::inherit());
        #[cfg(unix)]
        let error = {
            use std::os::unix::process::CommandExt;
            command.exec()
        };
        #[cfg(not(unix))]
        let error = match command.status() {
            Ok(status) => process::exit(status.code().unwrap_or(1)),
            Err(e) => e,
        };
        self.spawn_error(error)
    }

    /// Echoes the command and runs it with its stdout captured and its stderr streaming through
    /// (a build's progress and errors): its stdout as text, failing unless it exits 0.
    pub fn stdout(&self) -> Result<String, Error> {
        eprintln!("$ {}", self.display());
        let out = self
            .command()
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .output()
            .map_err(|e| self.spawn_error(e))?;
        self.stdout_of(out)
    }

    /// [`Cmd::probe`], then its stdout as text, failing unless it exits 0.
    pub fn probe_stdout(&self) -> Result<String, Error> {
        self.stdout_of(self.probe()?)
    }

    /// `out`'s stdout as text, failing unless the command exited 0.
    fn stdout_of(&self, out: Output) -> Result<String, Error> {
        if out.status.success() {
            Ok(String::from_utf8_lossy(&out.stdout).into_owned())
        } else {
            Err(Error::Failed {
                cmd: self.display(),
                status: out.status,
            })
        }
    }
}

/// Quotes `word` for a POSIX shell when it needs it, so an echoed command can be pasted back.
pub fn shell_quote(word: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c);
    if !word.is_empty() && word.chars().all(plain) {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', r"'\''"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quotes_only_what_needs_it() {
        for (word, quoted) in [
            ("cargo", "cargo"),
            (
                "--target=thumbv7em-none-eabihf",
                "--target=thumbv7em-none-eabihf",
            ),
            ("-D warnings", "'-D warnings'"),
            ("", "''"),
            ("it's", r"'it'\''s'"),
            ("$HOME", "'$HOME'"),
        ] {
            assert_eq!(shell_quote(word), quoted, "{word:?}");
        }
    }

    #[test]
    fn displays_env_label_and_args() {
        let cmd = Cmd::new("/toolchain/bin/cargo")
            .label("cargo")
            .env("RUSTDOCFLAGS", "-D warnings")
            .args(["doc", "--workspace", "--no-deps"]);
        assert_eq!(
            cmd.display(),
            "RUSTDOCFLAGS='-D warnings' cargo doc --workspace --no-deps"
        );
    }

    #[test]
    fn reports_missing_programs_and_failures() {
        let missing = Cmd::new("xtask-no-such-program-here").run();
        assert!(
            matches!(&missing, Err(e) if e.is_not_found()),
            "{missing:?}"
        );
        let failed = Cmd::new("sh").args(["-c", "exit 3"]).run();
        assert!(
            matches!(&failed, Err(Error::Failed { status, .. }) if status.code() == Some(3)),
            "{failed:?}"
        );
        assert!(Cmd::new("sh").args(["-c", "exit 0"]).run().is_ok());
        let out = Cmd::new("sh")
            .args(["-c", "echo out; echo err >&2"])
            .stdout();
        assert!(matches!(&out, Ok(o) if o == "out\n"), "{out:?}");
        let failed = Cmd::new("sh").args(["-c", "echo out; exit 2"]).stdout();
        assert!(matches!(&failed, Err(Error::Failed { .. })), "{failed:?}");
        let out = Cmd::new("sh").args(["-c", "echo hi; exit 1"]).probe();
        assert!(matches!(&out, Ok(o) if o.stdout == b"hi\n" && !o.status.success()));
        assert!(
            Cmd::new("sh")
                .args(["-c", "echo hi; exit 0"])
                .succeeds_quietly()
        );
        assert!(!Cmd::new("sh").args(["-c", "exit 1"]).succeeds_quietly());
        assert!(!Cmd::new("xtask-no-such-program-here").succeeds_quietly());
        let error = Cmd::new("xtask-no-such-program-here").exec();
        assert!(error.is_not_found(), "{error}");
    }
}
