//! `quadwalk-model`: check a robot description, or export its URDF.
//!
//! ```text
//! quadwalk-model check [--robot DIR]
//! quadwalk-model export-urdf [--robot DIR] --out FILE
//! ```
//! Without `--robot` the default robot built into this binary is used. Errors are one line on
//! stderr and exit code 2.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

use clap::{Parser, Subcommand};
use quadwalk_core::{Direction, Joint, LegId, ServoKind};
use quadwalk_model::{Robot, joint_limits_rad, to_urdf};
use std::path::PathBuf;
use std::process::ExitCode;

/// Check a quadwalk robot description (URDF + calibration) or export its URDF.
#[derive(Parser)]
#[command(name = "quadwalk-model", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Load and validate a robot, print a summary.
    Check {
        /// Directory with quadwalk.urdf and calibration.toml (default: the built-in robot).
        #[arg(long, value_name = "DIR")]
        robot: Option<PathBuf>,
    },
    /// Write the robot's URDF regenerated from its configuration (limits from the calibration).
    ExportUrdf {
        /// Directory with quadwalk.urdf and calibration.toml (default: the built-in robot).
        #[arg(long, value_name = "DIR")]
        robot: Option<PathBuf>,
        /// The URDF file to write (`-` for standard output).
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
    },
}

fn load(dir: Option<&PathBuf>) -> Result<Robot, String> {
    match dir {
        Some(dir) => Robot::load(dir).map_err(|e| e.to_string()),
        None => Robot::try_default_robot().map_err(|e| e.to_string()),
    }
}

fn summary(robot: &Robot, source: &str) -> String {
    let c = &robot.config;
    let g = &c.geometry;
    let m = &c.mass;
    let mm = |v: f32| v * 1000.0;
    let grams = |v: f32| v * 1000.0;
    let mut out = format!("robot: {} ({source})\n", robot.name);
    out.push_str(&format!(
        "body: {:.1} mm long x {:.1} mm wide (between coax axes); legs: coax {:.1}, femur {:.1}, tibia {:.1} mm\n",
        mm(g.body_length_m),
        mm(g.body_width_m),
        mm(g.leg.coax_m),
        mm(g.leg.femur_m),
        mm(g.leg.tibia_m),
    ));
    out.push_str(&format!(
        "mass: {:.0} g total; body {:.0} g at ({:.1}, {:.1}, {:.1}) mm; per leg coax {:.0} g, femur {:.0} g, tibia {:.0} g\n",
        grams(m.total_kg()),
        grams(m.body_kg),
        mm(m.body_com_m[0]),
        mm(m.body_com_m[1]),
        mm(m.body_com_m[2]),
        grams(m.coax_kg),
        grams(m.femur_kg),
        grams(m.tibia_kg),
    ));
    out.push_str(&format!(
        "stand: height {:.1} mm; gait: stride {:.1} mm, stance {:.2}, COM compensation {}\n",
        mm(c.stand.height_m),
        mm(c.gait.stride_m),
        c.gait.stance_fraction,
        if c.gait.com_compensation { "on" } else { "off" },
    ));
    out.push_str(&format!(
        "pca9685: {} Hz requested, prescale {}, {:.2} Hz actual, oscillator {} Hz\n",
        c.pca9685.frequency_hz,
        c.pca9685.prescale(),
        c.pca9685.actual_frequency_hz(),
        c.pca9685.oscillator_hz,
    ));
    out.push_str(&format!(
        "{:<9} {:>2} {:<5} {:>5} {:>6} {:>6} {:>6} {:>6} {:<3} {:<4} {:>5} {:<8} limits (rad)\n",
        "servo",
        "ch",
        "type",
        "home",
        "offset",
        "zero",
        "min",
        "max",
        "rev",
        "dir",
        "range",
        "pulses"
    ));
    for leg in LegId::ALL {
        for joint in Joint::ALL {
            let s = c.servo(leg, joint);
            let [lo, hi] = joint_limits_rad(s);
            out.push_str(&format!(
                "{:<9} {:>2} {:<5} {:>5.1} {:>6.1} {:>6.1} {:>6.1} {:>6.1} {:<3} {:<4} {:>5.0} {:>3}-{:<4} [{:+.3}, {:+.3}]\n",
                leg.joint_name(joint),
                s.channel,
                match s.kind {
                    ServoKind::Servo20Kg => "20kg",
                    ServoKind::Servo35Kg => "35kg",
                },
                s.home_deg,
                s.offset_deg,
                s.zero_deg,
                s.min_deg,
                s.max_deg,
                if s.reverse { "yes" } else { "no" },
                match s.direction {
                    Direction::Positive => "+",
                    Direction::Negative => "-",
                },
                s.range_deg,
                s.pulse_min,
                s.pulse_max,
                lo,
                hi,
            ));
        }
    }
    for mismatch in robot.limit_mismatches() {
        out.push_str(&format!(
            "warning: {mismatch} (run `quadwalk-model export-urdf`)\n"
        ));
    }
    out.push_str("ok\n");
    out
}

fn run(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Check { robot } => {
            let source = robot
                .as_ref()
                .map_or_else(|| "built-in".to_owned(), |d| d.display().to_string());
            let loaded = load(robot.as_ref())?;
            print!("{}", summary(&loaded, &source));
            Ok(())
        }
        Command::ExportUrdf { robot, out } => {
            let loaded = load(robot.as_ref())?;
            let text = to_urdf(&loaded.config, &loaded.name).map_err(|e| e.to_string())?;
            if out.as_os_str() == "-" {
                print!("{text}");
            } else {
                std::fs::write(&out, text).map_err(|e| format!("{}: {e}", out.display()))?;
                eprintln!("wrote {}", out.display());
            }
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            if e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                eprintln!("error: a command is required: check or export-urdf (try --help)");
                return ExitCode::from(2);
            }
            if e.use_stderr() {
                eprintln!("error: {} (try --help)", quadwalk_model::cli::one_line(&e));
                return ExitCode::from(2);
            }
            // --help and --version.
            print!("{e}");
            return ExitCode::SUCCESS;
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::from(2)
        }
    }
}
