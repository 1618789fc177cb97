//! Making sure the tools the stages use exist, installing what is missing and saying so.
//!
//! Each helper asks the system what is there (echoing the command), decides with a pure function
//! (unit-tested below), and only then installs. On a fresh Debian CI machine running as root
//! everything installs itself; elsewhere a missing Debian package is an error naming it.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use crate::cmd::{Cmd, Error};
use crate::stages::Ctx;

// ---------------------------------------------------------------------------------------------
// Rust: target and components (through rustup when there is one)

/// Adds the rustup `target` for the workspace's toolchain if it is not installed.
pub fn ensure_rust_target(ctx: &Ctx, target: &str) -> Result<(), Error> {
    let listed = ctx
        .cmd("rustup")
        .args(["target", "list", "--installed"])
        .probe_stdout();
    match listed {
        Ok(installed) => {
            if missing_rustup_items(&installed, &[target]).is_empty() {
                eprintln!("    have Rust target {target}");
                Ok(())
            } else {
                eprintln!("    installing Rust target {target}");
                ctx.cmd("rustup").args(["target", "add", target]).run()
            }
        }
        Err(e) if e.is_not_found() => {
            // A toolchain without rustup: look in its sysroot, and say what is missing.
            let sysroot = ctx
                .cmd("rustc")
                .args(["--print", "sysroot"])
                .probe_stdout()?;
            if Path::new(sysroot.trim())
                .join("lib/rustlib")
                .join(target)
                .is_dir()
            {
                Ok(())
            } else {
                Err(Error::Msg(format!(
                    "Rust target {target} is not installed and there is no rustup to add it"
                )))
            }
        }
        Err(e) => Err(e),
    }
}

/// Adds the rustup `components` (`rustfmt`, `clippy`) that are not installed.
pub fn ensure_rust_components(ctx: &Ctx, components: &[&str]) -> Result<(), Error> {
    let listed = ctx
        .cmd("rustup")
        .args(["component", "list", "--installed"])
        .probe_stdout();
    match listed {
        Ok(installed) => {
            let missing = missing_rustup_items(&installed, components);
            if missing.is_empty() {
                eprintln!("    have Rust components {}", components.join(" "));
                Ok(())
            } else {
                eprintln!("    installing Rust components {}", missing.join(" "));
                ctx.cmd("rustup")
                    .args(["component", "add"])
                    .args(missing)
                    .run()
            }
        }
        Err(e) if e.is_not_found() => {
            for component in components {
                let sub = if *component == "rustfmt" {
                    "fmt"
                } else {
                    component
                };
                ctx.cargo()
                    .args([sub, "--version"])
                    .probe_stdout()
                    .map_err(|_| {
                        Error::Msg(format!(
                            "Rust component {component} is missing and there is no rustup to add it"
                        ))
                    })?;
            }
            Ok(())
        }
        Err(e) => Err(e),
    }
}

/// Which of `wanted` are absent from rustup's `… list --installed` output. A line names a
/// target (`thumbv7em-none-eabihf`) or a component with its host (`clippy-x86_64-unknown-…`).
fn missing_rustup_items<'a>(installed: &str, wanted: &[&'a str]) -> Vec<&'a str> {
    wanted
        .iter()
        .copied()
        .filter(|w| {
            !installed.lines().map(str::trim).any(|line| {
                line == *w
                    || line
                        .strip_prefix(w)
                        .is_some_and(|rest| rest.starts_with('-'))
            })
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Debian packages

/// Set once `apt-get update` has run in this process: it runs at most once.
static APT_UPDATED: AtomicBool = AtomicBool::new(false);

/// What [`ensure_apt`] will do about the packages it was asked for.
#[derive(Debug, PartialEq, Eq)]
enum AptPlan {
    /// All are installed.
    Nothing,
    /// Run `apt-get update` first if `update`, then `apt-get install` these.
    Install { update: bool, packages: Vec<String> },
    /// Some are missing and we are not root: fail, naming them.
    NeedRoot(Vec<String>),
}

/// The decision of [`ensure_apt`], given what is missing.
fn apt_plan(missing: Vec<String>, is_root: bool, already_updated: bool) -> AptPlan {
    if missing.is_empty() {
        AptPlan::Nothing
    } else if is_root {
        AptPlan::Install {
            update: !already_updated,
            packages: missing,
        }
    } else {
        AptPlan::NeedRoot(missing)
    }
}

/// The message when packages are missing and we may not install them.
fn need_root_message(missing: &[String]) -> String {
    format!(
        "missing Debian packages: {0}; not root, so install them yourself: \
         sudo apt-get install -y --no-install-recommends {0}",
        missing.join(" ")
    )
}

/// The packages `dpkg -s` reports as installed (status `install ok installed`).
fn installed_from_dpkg_status(output: &str) -> BTreeSet<String> {
    let mut installed = BTreeSet::new();
    let mut package = None;
    for line in output.lines() {
        if line.trim().is_empty() {
            package = None;
        } else if let Some(name) = line.strip_prefix("Package:") {
            package = Some(name.trim());
        } else if let Some(status) = line.strip_prefix("Status:")
            && status.split_whitespace().nth(2) == Some("installed")
            && let Some(name) = package
        {
            installed.insert(name.to_string());
        }
    }
    installed
}

/// Which of `wanted` are not in `installed` (an `:arch` qualifier is ignored).
fn missing_packages(wanted: &[&str], installed: &BTreeSet<String>) -> Vec<String> {
    wanted
        .iter()
        .filter(|w| {
            let name = w.split_once(':').map_or(**w, |(name, _arch)| name);
            !installed.contains(name)
        })
        .map(|w| w.to_string())
        .collect()
}

/// The output of `id -u`, as a uid.
fn parse_uid(output: &str) -> Option<u32> {
    output.trim().parse().ok()
}

fn is_root() -> Result<bool, Error> {
    let out = Cmd::new("id").arg("-u").probe_stdout()?;
    parse_uid(&out)
        .map(|uid| uid == 0)
        .ok_or_else(|| Error::Msg(format!("cannot read a uid from `id -u`: {out:?}")))
}

/// Makes sure the Debian `packages` are installed: checks with `dpkg -s`; installs the missing
/// ones with `apt-get` when running as root (after one `apt-get update` per process); otherwise
/// fails with a message naming them.
pub fn ensure_apt(packages: &[&str]) -> Result<(), Error> {
    if packages.is_empty() {
        return Ok(());
    }
    let status = match Cmd::new("dpkg").arg("-s").args(packages).probe() {
        Ok(out) => String::from_utf8_lossy(&out.stdout).into_owned(),
        Err(e) if e.is_not_found() => {
            return Err(Error::Msg(format!(
                "no dpkg (not a Debian system?): install these packages yourself: {}",
                packages.join(" ")
            )));
        }
        Err(e) => return Err(e),
    };
    let missing = missing_packages(packages, &installed_from_dpkg_status(&status));
    let is_root = if missing.is_empty() {
        false
    } else {
        is_root()?
    };
    match apt_plan(missing, is_root, APT_UPDATED.load(Ordering::SeqCst)) {
        AptPlan::Nothing => {
            eprintln!("    have Debian packages {}", packages.join(" "));
            Ok(())
        }
        AptPlan::Install { update, packages } => {
            eprintln!("    installing Debian packages: {}", packages.join(" "));
            let apt = Cmd::new("apt-get").env("DEBIAN_FRONTEND", "noninteractive");
            if update {
                apt.clone().arg("update").run()?;
                APT_UPDATED.store(true, Ordering::SeqCst);
            }
            apt.args(["install", "-y", "--no-install-recommends"])
                .args(&packages)
                .run()
        }
        AptPlan::NeedRoot(missing) => Err(Error::Msg(need_root_message(&missing))),
    }
}

// ---------------------------------------------------------------------------------------------
// Python venv

/// A Python virtual environment made by [`ensure_python_venv`].
#[derive(Debug)]
pub struct Venv {
    pub dir: PathBuf,
}

impl Venv {
    /// A program installed in the venv (`python`, `pip`, a package's script).
    pub fn bin(&self, name: &str) -> PathBuf {
        let bin = if cfg!(windows) { "Scripts" } else { "bin" };
        self.dir
            .join(bin)
            .join(format!("{name}{}", std::env::consts::EXE_SUFFIX))
    }

    /// The venv's interpreter.
    pub fn python(&self) -> PathBuf {
        self.bin("python")
    }
}

/// Makes sure a venv exists at `dir` (normally [`Ctx::venv_dir`]: `<target>/xtask-venv`) with
/// the pip `packages` (requirement strings: `mcap`, `jsonschema>=4`) installed. Creates it with
/// `python3 -m venv`, installing Debian's `python3-venv` first if the module is missing, and
/// pip-installs only the packages that are not there yet. An installed package counts as there
/// whatever its version: a version bump in a requirement needs the venv removed.
pub fn ensure_python_venv(dir: &Path, packages: &[&str]) -> Result<Venv, Error> {
    let venv = Venv {
        dir: dir.to_path_buf(),
    };
    let pip = |args: &[&str]| Cmd::new(venv.python()).args(["-m", "pip"]).args(args);
    let usable = venv.python().is_file()
        && pip(&["--version"])
            .probe()
            .is_ok_and(|out| out.status.success());
    if !usable {
        ensure_venv_module()?;
        eprintln!("    creating Python venv {}", dir.display());
        // `--clear`: a half-made venv from an interrupted run is replaced, not reused.
        Cmd::new("python3")
            .args(["-m", "venv", "--clear"])
            .arg(dir)
            .run()?;
    }
    if packages.is_empty() {
        return Ok(venv);
    }
    let names: Vec<&str> = packages.iter().map(|p| requirement_name(p)).collect();
    let shown = pip(&["show", "--disable-pip-version-check"])
        .args(&names)
        .probe()?;
    let missing = missing_pip_packages(packages, &String::from_utf8_lossy(&shown.stdout));
    if missing.is_empty() {
        eprintln!("    have Python packages {}", names.join(" "));
    } else {
        eprintln!("    installing Python packages: {}", missing.join(" "));
        pip(&["install", "--disable-pip-version-check", "--no-input"])
            .args(&missing)
            .run()?;
    }
    Ok(venv)
}

/// `python3 -m venv` needs the `venv` and `ensurepip` modules: Debian ships them apart.
fn ensure_venv_module() -> Result<(), Error> {
    match Cmd::new("python3")
        .args(["-c", "import venv, ensurepip"])
        .probe()
    {
        Ok(out) if out.status.success() => Ok(()),
        Ok(_) => ensure_apt(&["python3-venv"]),
        Err(e) if e.is_not_found() => ensure_apt(&["python3", "python3-venv"]),
        Err(e) => Err(e),
    }
}

/// The project name of a pip requirement: `jsonschema[format]>=4.0` → `jsonschema`.
fn requirement_name(requirement: &str) -> &str {
    let end = requirement
        .find(|c: char| !(c.is_ascii_alphanumeric() || "-_.".contains(c)))
        .unwrap_or(requirement.len());
    &requirement[..end]
}

/// A project name as pip compares it (PEP 503): lower case, runs of `-_.` as one `-`.
fn normalize_pip_name(name: &str) -> String {
    let mut out = String::with_capacity(name.len());
    for c in name.chars() {
        if "-_.".contains(c) {
            if !out.ends_with('-') {
                out.push('-');
            }
        } else {
            out.push(c.to_ascii_lowercase());
        }
    }
    out
}

/// Which `requirements` have no `Name:` entry in the output of `pip show`.
fn missing_pip_packages<'a>(requirements: &[&'a str], pip_show: &str) -> Vec<&'a str> {
    let shown: BTreeSet<String> = pip_show
        .lines()
        .filter_map(|line| line.strip_prefix("Name:"))
        .map(|name| normalize_pip_name(name.trim()))
        .collect();
    requirements
        .iter()
        .copied()
        .filter(|r| !shown.contains(&normalize_pip_name(requirement_name(r))))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn finds_missing_rustup_targets_and_components() {
        let targets = "thumbv7em-none-eabihf\nx86_64-unknown-linux-gnu\n";
        assert!(missing_rustup_items(targets, &["thumbv7em-none-eabihf"]).is_empty());
        assert_eq!(
            missing_rustup_items("x86_64-unknown-linux-gnu\n", &["thumbv7em-none-eabihf"]),
            ["thumbv7em-none-eabihf"]
        );
        let components = "cargo-x86_64-unknown-linux-gnu\nclippy-x86_64-unknown-linux-gnu\n\
                          rust-std-thumbv7em-none-eabihf\nrustc-x86_64-unknown-linux-gnu\n";
        assert_eq!(
            missing_rustup_items(components, &["rustfmt", "clippy"]),
            ["rustfmt"]
        );
        // `rustc-…` is not `rust`-something's component `rustfmt`, nor is `clippy` `clip`.
        assert_eq!(
            missing_rustup_items(components, &["rustfmt", "clip"]),
            ["rustfmt", "clip"]
        );
        assert_eq!(missing_rustup_items("", &["clippy"]), ["clippy"]);
    }

    const DPKG_STATUS: &str = "\
Package: qemu-system-arm
Status: install ok installed
Priority: optional
Version: 1:7.2+dfsg-7

Package: mesa-vulkan-drivers
Status: deinstall ok config-files
Architecture: amd64

Package: python3-venv
Status: install ok half-installed
";

    #[test]
    fn reads_dpkg_status() {
        let installed = installed_from_dpkg_status(DPKG_STATUS);
        assert_eq!(
            installed.into_iter().collect::<Vec<_>>(),
            ["qemu-system-arm"]
        );
        assert!(installed_from_dpkg_status("").is_empty());
    }

    #[test]
    fn finds_missing_debian_packages() {
        let installed = installed_from_dpkg_status(DPKG_STATUS);
        let wanted = [
            "qemu-system-arm",
            "qemu-system-arm:amd64",
            "mesa-vulkan-drivers",
            "python3-venv",
            "gcc-arm-none-eabi",
        ];
        assert_eq!(
            missing_packages(&wanted, &installed),
            strings(&["mesa-vulkan-drivers", "python3-venv", "gcc-arm-none-eabi"])
        );
    }

    #[test]
    fn plans_apt_installs() {
        let missing = || strings(&["qemu-system-arm", "python3-venv"]);
        assert_eq!(apt_plan(vec![], false, false), AptPlan::Nothing);
        assert_eq!(apt_plan(vec![], true, false), AptPlan::Nothing);
        assert_eq!(
            apt_plan(missing(), true, false),
            AptPlan::Install {
                update: true,
                packages: missing()
            }
        );
        assert_eq!(
            apt_plan(missing(), true, true),
            AptPlan::Install {
                update: false,
                packages: missing()
            },
            "apt-get update runs once per process"
        );
        assert_eq!(
            apt_plan(missing(), false, false),
            AptPlan::NeedRoot(missing())
        );
        let message = need_root_message(&missing());
        assert!(
            message.contains("qemu-system-arm python3-venv"),
            "{message}"
        );
        assert_eq!(message.lines().count(), 1);
    }

    #[test]
    fn ensure_apt_of_nothing_does_nothing() {
        assert!(ensure_apt(&[]).is_ok());
    }

    #[test]
    fn parses_uids() {
        assert_eq!(parse_uid("0\n"), Some(0));
        assert_eq!(parse_uid("1000"), Some(1000));
        assert_eq!(parse_uid("root"), None);
        assert_eq!(parse_uid(""), None);
    }

    #[test]
    fn names_pip_requirements() {
        for (requirement, name) in [
            ("mcap", "mcap"),
            ("jsonschema>=4.0", "jsonschema"),
            ("jsonschema[format] ~= 4.2", "jsonschema"),
            ("zope.interface==6", "zope.interface"),
            ("foo @ https://x.invalid/foo.whl", "foo"),
        ] {
            assert_eq!(requirement_name(requirement), name, "{requirement}");
        }
        assert_eq!(normalize_pip_name("Zope__Interface.x"), "zope-interface-x");
        assert_eq!(normalize_pip_name("PyYAML"), "pyyaml");
    }

    #[test]
    fn finds_missing_pip_packages() {
        let shown = "Name: jsonschema\nVersion: 4.23.0\nSummary: …\n---\nName: PyYAML\n";
        assert_eq!(
            missing_pip_packages(&["jsonschema>=4", "mcap", "pyyaml"], shown),
            ["mcap"]
        );
        assert_eq!(missing_pip_packages(&["mcap"], ""), ["mcap"]);
        assert!(missing_pip_packages(&[], shown).is_empty());
    }

    /// Makes a real venv, offline: `pip` itself is in every venv, so nothing gets downloaded.
    /// Skipped (not failed) where python3 lacks `venv`, so a test never runs apt.
    #[test]
    fn makes_a_venv_offline() {
        let has_venv = Cmd::new("python3")
            .args(["-c", "import venv, ensurepip"])
            .probe()
            .is_ok_and(|out| out.status.success());
        if !has_venv {
            eprintln!("skipped: python3 with venv and ensurepip is not installed");
            return;
        }
        let dir = std::env::temp_dir().join(format!("xtask-venv-test-{}", std::process::id()));
        let first = ensure_python_venv(&dir, &["pip"]);
        let python_made = first.as_ref().is_ok_and(|v| v.python().is_file());
        // Second call: the venv is reused as is.
        let again = ensure_python_venv(&dir, &["pip"]);
        let _ = std::fs::remove_dir_all(&dir);
        assert!(python_made, "{first:?}");
        assert!(again.is_ok(), "{again:?}");
    }
}
