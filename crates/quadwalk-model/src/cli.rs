//! What quadwalk's programs (`quadwalk-model`, `quadwalk-viewer`, `quadwalk-virtual`) share on
//! the command line: a failure is one line on stderr and an exit code — 2 for bad flags, files
//! or scripts, 1 for a failure at run time — never a panic or clap's several-line report.

/// A program's failure and its exit code.
#[derive(Debug, PartialEq, Eq)]
pub enum Failure {
    /// Bad flags, files or scripts: exit code 2.
    Usage(String),
    /// A failure while running: exit code 1.
    Runtime(String),
}

impl Failure {
    /// The process exit code.
    pub fn code(&self) -> i32 {
        match self {
            Failure::Usage(_) => 2,
            Failure::Runtime(_) => 1,
        }
    }

    /// The one-line message.
    pub fn message(&self) -> &str {
        match self {
            Failure::Usage(m) | Failure::Runtime(m) => m,
        }
    }
}

/// Parses `argv` into `T`; `Ok(None)` when clap printed the help or the version. A bad flag is
/// [`Failure::Usage`] with clap's first paragraph on one line.
pub fn parse<T: clap::Parser>(
    argv: impl IntoIterator<Item = std::ffi::OsString>,
) -> Result<Option<T>, Failure> {
    match T::try_parse_from(argv) {
        Ok(a) => Ok(Some(a)),
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                let _ = e.print();
                return Ok(None);
            }
            Err(Failure::Usage(format!("{} (see --help)", one_line(&e))))
        }
    }
}

/// The exit code of `result`, after printing a failure as `program: message` on stderr.
pub fn exit_code(program: &str, result: Result<(), Failure>) -> i32 {
    match result {
        Ok(()) => 0,
        Err(f) => {
            eprintln!("{program}: {}", f.message());
            f.code()
        }
    }
}

/// clap's message is several lines (the problem, usage, tips): its first paragraph, on one
/// line, without the `error: ` prefix.
pub fn one_line(e: &clap::Error) -> String {
    let text = e.to_string();
    let first: Vec<&str> = text
        .lines()
        .map(str::trim)
        .skip_while(|l| l.is_empty())
        .take_while(|l| !l.is_empty())
        .collect();
    first.join(" ").trim_start_matches("error: ").to_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(clap::Parser, Debug)]
    struct Args {
        #[arg(long)]
        rate: u32,
    }

    fn parse_args(list: &[&str]) -> Result<Option<Args>, Failure> {
        parse(
            std::iter::once("prog")
                .chain(list.iter().copied())
                .map(std::ffi::OsString::from),
        )
    }

    #[test]
    fn bad_flags_are_one_line_with_code_2() {
        let e = parse_args(&["--rate", "x"]).unwrap_err();
        assert_eq!(e.code(), 2);
        assert!(!e.message().contains('\n'));
        assert!(
            e.message()
                .starts_with("invalid value 'x' for '--rate <RATE>'"),
            "{}",
            e.message()
        );
        assert!(e.message().ends_with("(see --help)"));
        assert_eq!(parse_args(&["--rate", "5"]).unwrap().unwrap().rate, 5);
        assert_eq!(Failure::Runtime(String::new()).code(), 1);
    }
}
