//! The command line of `quadwalk-virtual`. Every failure is one line on stderr: exit code 2 for
//! bad flags and robot directories, 1 for a failure while running.

use crate::faults::{FaultPlan, FaultWindow};
use crate::{Error, Options, Status, Transport, VirtualRobot};
use clap::Parser;
use quadwalk_link::ImuStatus;
use quadwalk_robot::Settings;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// The virtual quadwalk robot: the robot application on a simulated servo bus, in real time,
/// speaking quadwalk-link over a pseudo-terminal (default) or loopback TCP.
#[derive(Parser, Debug, PartialEq)]
#[command(name = "quadwalk-virtual", version, about, long_about = None)]
pub struct Args {
    /// Make a symlink at PATH to the pseudo-terminal (removed again on exit).
    #[arg(long, value_name = "PATH", conflicts_with = "tcp")]
    pub link: Option<PathBuf>,
    /// Listen on this loopback TCP address instead (port 0: any free port), one client at a
    /// time.
    #[arg(long, value_name = "127.0.0.1:PORT")]
    pub tcp: Option<SocketAddr>,
    /// A robot directory (quadwalk.urdf + calibration.toml) instead of the default robot.
    #[arg(long, value_name = "DIR")]
    pub robot: Option<PathBuf>,
    /// Control steps per second (20..=1000).
    #[arg(long, value_name = "HZ", default_value_t = Settings::DEFAULT.control_rate_hz)]
    pub rate: u32,
    /// Inject a servo-bus fault: KIND@START+DURATION, seconds after the start (KIND: nack,
    /// timeout, stuck, hang); repeatable.
    #[arg(long = "fault", value_name = "KIND@START+DURATION", value_parser = parse_fault)]
    pub faults: Vec<FaultWindow>,
    /// Run the soak instead: SECONDS of simulated time, as fast as possible, with a random
    /// host, link noise and bus faults; prints the report, exit code 1 when a check failed.
    #[arg(long, value_name = "SECONDS", conflicts_with_all = ["link", "tcp", "faults"])]
    pub soak: Option<u64>,
    /// The soak's random seed.
    #[arg(long, value_name = "N", default_value_t = 1, requires = "soak")]
    pub seed: u64,
    /// With --soak: replay the run and print every step from STEP on (its number over the
    /// whole run, as a failed check's report names it), --steps of them.
    #[arg(
        long,
        value_name = "STEP",
        requires = "soak",
        conflicts_with = "soak_seeds"
    )]
    pub from: Option<u64>,
    /// With --from: how many steps to print (1..=1000000).
    #[arg(long, value_name = "N", default_value_t = 200, requires = "from")]
    pub steps: u64,
    /// With --soak: run the soak for every seed of FIRST..=LAST (or FIRST..END) on all cores,
    /// with a progress bar, and print a table of every check over every seed.
    #[arg(long, value_name = "FIRST..=LAST", requires = "soak", conflicts_with = "seed", value_parser = parse_seeds)]
    pub soak_seeds: Option<SeedRange>,
    /// Move a simulated robot with the board's outputs (quadwalk-physics: gravity, flat
    /// ground, hobby-servo model); prints what it measured every 5 s and the verdict on exit.
    #[arg(long, conflicts_with = "soak")]
    pub physics: bool,
    /// With --physics: the ground's friction coefficient [default: 0.8].
    #[arg(long, value_name = "MU", requires = "physics")]
    pub friction: Option<f32>,
    /// With --physics: the robot stands on a slope of DEG degrees rising ahead of it (falling
    /// when negative; at most 45).
    #[arg(
        long,
        value_name = "DEG",
        requires = "physics",
        allow_hyphen_values = true
    )]
    pub slope: Option<f32>,
    /// With --physics: fit no IMU (the board hands the robot application no readings, so it
    /// runs open loop, as a robot without one).
    #[arg(long, requires = "physics")]
    pub no_imu: bool,
}

/// Seeds `first..=last`, as `--soak-seeds` takes them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SeedRange {
    /// The first seed.
    pub first: u64,
    /// The last seed (inclusive).
    pub last: u64,
}

/// The most seeds one `--soak-seeds` runs.
pub const MAX_SEEDS: u64 = 100_000;

fn parse_seeds(text: &str) -> Result<SeedRange, String> {
    let bad = || format!("'{text}' is not a range of seeds FIRST..=LAST or FIRST..END");
    let (first, last, inclusive) = match text.split_once("..=") {
        Some((a, b)) => (a, b, true),
        None => {
            let (a, b) = text.split_once("..").ok_or_else(bad)?;
            (a, b, false)
        }
    };
    let first: u64 = first.trim().parse().map_err(|_| bad())?;
    let end: u64 = last.trim().parse().map_err(|_| bad())?;
    let last = if inclusive {
        end
    } else {
        end.checked_sub(1).ok_or_else(bad)?
    };
    if last < first {
        return Err(format!("'{text}' holds no seed"));
    }
    if last - first >= MAX_SEEDS {
        return Err(format!("'{text}': at most {MAX_SEEDS} seeds"));
    }
    Ok(SeedRange { first, last })
}

fn parse_fault(text: &str) -> Result<FaultWindow, String> {
    text.parse()
        .map_err(|e: crate::faults::FaultWindowError| e.to_string())
}

pub use quadwalk_model::cli::Failure;

/// Parses `argv`; `Ok(None)` when clap printed help or the version.
pub fn parse(argv: impl IntoIterator<Item = std::ffi::OsString>) -> Result<Option<Args>, Failure> {
    quadwalk_model::cli::parse(argv)
}

/// The options the flags ask for: the robot loaded, the settings checked.
pub fn options(args: &Args) -> Result<Options, Failure> {
    let settings = Settings {
        control_rate_hz: args.rate,
        ..Settings::DEFAULT
    };
    if settings.validate().is_err() {
        return Err(Failure::Usage(format!(
            "--rate must be in 20..=1000 Hz, not {}",
            args.rate
        )));
    }
    if let Some(addr) = args.tcp
        && !addr.ip().is_loopback()
    {
        return Err(Failure::Usage(format!(
            "--tcp {addr}: not a loopback address (use 127.0.0.1:PORT)"
        )));
    }
    if args.from.is_some() && !(1..=1_000_000).contains(&args.steps) {
        return Err(Failure::Usage(format!(
            "--steps must be in 1..=1000000, not {}",
            args.steps
        )));
    }
    let robot = match &args.robot {
        None => quadwalk_model::Robot::default_robot(),
        Some(dir) => {
            if !dir.is_dir() {
                return Err(Failure::Usage(format!(
                    "--robot {}: no such robot directory",
                    dir.display()
                )));
            }
            quadwalk_model::Robot::load(dir).map_err(|e| Failure::Usage(e.to_string()))?
        }
    };
    let transport = match args.tcp {
        Some(addr) => Transport::Tcp(addr),
        None => Transport::Pty {
            link: args.link.clone(),
        },
    };
    let physics = if args.physics {
        let mut params = quadwalk_physics::PhysicsParams::default();
        if let Some(mu) = args.friction {
            if !(mu.is_finite() && (0.0..=2.0).contains(&mu)) {
                return Err(Failure::Usage(format!(
                    "--friction must be in [0, 2], not {mu}"
                )));
            }
            params.ground_friction = mu;
        }
        if let Some(deg) = args.slope {
            if !(deg.is_finite() && deg.abs() <= 45.0) {
                return Err(Failure::Usage(format!(
                    "--slope must be in [-45, 45] degrees, not {deg}"
                )));
            }
            params.terrain = quadwalk_physics::Terrain::slope_under(deg.to_radians(), 0.0);
        }
        Some(crate::PhysicsOptions {
            robot: robot.clone(),
            params,
            imu: !args.no_imu,
        })
    } else {
        None
    };
    Ok(Options {
        robot: robot.config,
        settings,
        transport,
        faults: FaultPlan::new(args.faults.clone()),
        physics,
    })
}

/// Runs the virtual robot until `stop` is set (Ctrl-C, SIGTERM, SIGHUP) or it fails.
pub fn run(args: &Args, stop: &AtomicBool) -> Result<(), Failure> {
    let options = options(args)?;
    if let Some(seconds) = args.soak {
        let clean = match args.soak_seeds {
            Some(seeds) => {
                let table = crate::soak::soak_seeds(
                    options.robot,
                    options.settings,
                    seconds,
                    seeds.first..=seeds.last,
                    true,
                )
                .map_err(|e| Failure::Runtime(e.to_string()))?;
                println!("{table}");
                table.clean()
            }
            None => {
                let soak = crate::soak::SoakOptions {
                    seconds,
                    seed: args.seed,
                };
                let shown = args.from.map(|from| from..from.saturating_add(args.steps));
                let mut print = |record: &crate::soak::StepRecord<'_>| {
                    if shown.as_ref().is_some_and(|r| r.contains(&record.step)) {
                        println!("{record}");
                    }
                };
                let report =
                    crate::soak::soak_traced(options.robot, options.settings, soak, &mut print)
                        .map_err(|e| Failure::Runtime(e.to_string()))?;
                println!("{report}");
                report.clean()
            }
        };
        return if clean {
            Ok(())
        } else {
            Err(Failure::Runtime("the soak found violations".into()))
        };
    }
    let robot = VirtualRobot::spawn(options).map_err(|e| match e {
        Error::Link { .. } => Failure::Usage(format!("--link {e}")),
        Error::Tcp { .. } | Error::NotLoopback(_) => Failure::Usage(format!("--tcp: {e}")),
        // The robot files cannot be simulated: what the user gave.
        Error::Physics(_) => Failure::Usage(e.to_string()),
        e => Failure::Runtime(e.to_string()),
    })?;
    println!("virtual robot: {}", robot.endpoint());
    let mut next_report = std::time::Instant::now() + REPORT_EVERY;
    while !stop.load(Ordering::Relaxed) && robot.is_running() {
        std::thread::sleep(Duration::from_millis(20));
        if std::time::Instant::now() >= next_report {
            next_report += REPORT_EVERY;
            let status = robot.status();
            if let Some(p) = &status.physics {
                println!("physics: {}; {}", measured(&p.state), robot_view(&status));
            }
        }
    }
    let status = robot.stop().map_err(|e| Failure::Runtime(e.to_string()))?;
    if let Some(p) = status.physics {
        println!("physics: {}", p.verdict);
    }
    Ok(())
}

/// How often `--physics` prints what it measured.
const REPORT_EVERY: Duration = Duration::from_secs(5);

/// One line of what the physics measured: time, body height and tilt, feet on the ground.
fn measured(s: &quadwalk_physics::MeasuredState) -> String {
    let feet: String = s
        .feet
        .iter()
        .map(|f| if f.on { '+' } else { '.' })
        .collect();
    format!(
        "t {:.1} s, body at ({:.3}, {:.3}, {:.3}) m, tilt {:.1}°, feet {feet}, outputs {}",
        s.time_s,
        s.position_m[0],
        s.position_m[1],
        s.position_m[2],
        s.tilt_rad().to_degrees(),
        if s.outputs_enabled { "on" } else { "off" }
    )
}

/// What the robot application makes of it: the body's state, the IMU, its estimate and the
/// levelling (`robot Walking, IMU ok: attitude roll +0.1° pitch -0.3°, levelling roll +0.0° pitch
/// +10.2°`).
fn robot_view(status: &Status) -> String {
    let tick = &status.tick;
    let mut view = format!("robot {:?}, IMU {}", tick.state, status.imu.name());
    if let ImuStatus::Lost(e) = status.imu {
        view.push_str(&format!(" ({e})"));
    }
    if let Some(m) = &tick.measurement {
        view.push_str(&format!(
            ": attitude roll {:+.1}° pitch {:+.1}°, levelling roll {:+.1}° pitch {:+.1}°",
            m.roll_rad.to_degrees(),
            m.pitch_rad.to_degrees(),
            tick.levelling_rad.x.to_degrees(),
            tick.levelling_rad.y.to_degrees()
        ));
    }
    view
}

/// The program: parse, run until Ctrl-C or SIGTERM (or SIGHUP), and the exit code.
pub fn main() -> i32 {
    let args = match parse(std::env::args_os()) {
        Ok(Some(a)) => a,
        Ok(None) => return 0,
        Err(f) => return quadwalk_model::cli::exit_code("quadwalk-virtual", Err(f)),
    };
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        if let Err(e) = ctrlc::set_handler(move || stop.store(true, Ordering::Relaxed)) {
            eprintln!("quadwalk-virtual: cannot handle Ctrl-C and SIGTERM: {e}");
            return 1;
        }
    }
    quadwalk_model::cli::exit_code("quadwalk-virtual", run(&args, &stop))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(list: &[&str]) -> Result<Option<Args>, Failure> {
        parse(
            std::iter::once("quadwalk-virtual")
                .chain(list.iter().copied())
                .map(Into::into),
        )
    }

    #[test]
    fn defaults_are_a_pty_at_100_hz_with_the_default_robot() {
        let a = args(&[]).unwrap().unwrap();
        let o = options(&a).unwrap();
        assert_eq!(o.settings, Settings::DEFAULT);
        assert_eq!(o.transport, Transport::Pty { link: None });
        assert_eq!(o.robot, quadwalk_model::Robot::default_robot().config);
    }

    #[test]
    fn flags_set_the_transport_and_the_rate() {
        let a = args(&["--tcp", "127.0.0.1:0", "--rate", "250"])
            .unwrap()
            .unwrap();
        let o = options(&a).unwrap();
        assert_eq!(o.transport, Transport::Tcp("127.0.0.1:0".parse().unwrap()));
        assert_eq!(o.settings.control_rate_hz, 250);
        let a = args(&["--link", "/tmp/robot"]).unwrap().unwrap();
        assert_eq!(
            options(&a).unwrap().transport,
            Transport::Pty {
                link: Some("/tmp/robot".into())
            }
        );
    }

    #[test]
    fn faults_and_the_soak_are_flags() {
        let windows = options(
            &args(&["--fault", "nack@5+1.5", "--fault", "hang@10+0.2"])
                .unwrap()
                .unwrap(),
        )
        .unwrap()
        .faults;
        assert_eq!(windows.windows().len(), 2);
        assert_eq!(windows.windows()[1].kind, crate::faults::FaultKind::Hang);
        let a = args(&["--soak", "60", "--seed", "9"]).unwrap().unwrap();
        assert_eq!((a.soak, a.seed), (Some(60), 9));
        let stop = AtomicBool::new(false);
        assert!(run(&a, &stop).is_ok(), "a clean minute");
    }

    #[test]
    fn the_long_soak_takes_a_range_of_seeds_and_the_replay_a_step() {
        for (text, (first, last)) in [
            ("1..=100", (1, 100)),
            ("1..101", (1, 100)),
            ("7..=7", (7, 7)),
        ] {
            let a = args(&["--soak", "60", "--soak-seeds", text])
                .unwrap()
                .unwrap();
            assert_eq!(a.soak_seeds, Some(SeedRange { first, last }), "{text}");
        }
        let a = args(&["--soak", "60", "--seed", "303", "--from", "1191007"])
            .unwrap()
            .unwrap();
        assert_eq!((a.seed, a.from, a.steps), (303, Some(1_191_007), 200));
        assert!(options(&a).is_ok());
    }

    #[test]
    fn bad_flags_are_one_line_naming_the_flag_with_exit_code_2() {
        for (list, flag) in [
            (&["--rate", "5"][..], "--rate"),
            (&["--rate", "fast"][..], "--rate"),
            (&["--tcp", "localhost"][..], "--tcp"),
            (&["--tcp", "10.1.2.3:4000"][..], "--tcp"),
            (&["--robot", "/no/such/dir"][..], "--robot"),
            (&["--link", "a", "--tcp", "127.0.0.1:1"][..], "--link"),
            (&["--bogus"][..], "--bogus"),
            (&["--fault", "nack"][..], "--fault"),
            (&["--fault", "drop@1+1"][..], "--fault"),
            (&["--fault", "hang@x+1"][..], "--fault"),
            (&["--soak", "10", "--tcp", "127.0.0.1:0"][..], "--soak"),
            (&["--seed", "3"][..], "--soak"),
            (&["--soak", "ten"][..], "--soak"),
            (&["--from", "5"][..], "--soak"),
            (&["--soak", "10", "--from", "x"][..], "--from"),
            (&["--soak", "10", "--steps", "5"][..], "--from"),
            (
                &["--soak", "10", "--from", "5", "--steps", "0"][..],
                "--steps",
            ),
            (&["--soak-seeds", "1..=3"][..], "--soak"),
            (&["--soak", "10", "--soak-seeds", "x"][..], "--soak-seeds"),
            (
                &["--soak", "10", "--soak-seeds", "5..=2"][..],
                "--soak-seeds",
            ),
            (
                &["--soak", "10", "--soak-seeds", "1..1"][..],
                "--soak-seeds",
            ),
            (
                &["--soak", "10", "--soak-seeds", "0..=100000"][..],
                "--soak-seeds",
            ),
            (
                &["--soak", "10", "--soak-seeds", "1..=3", "--seed", "2"][..],
                "--seed",
            ),
            (
                &["--soak", "10", "--soak-seeds", "1..=3", "--from", "2"][..],
                "--from",
            ),
        ] {
            let failure = match args(list) {
                Err(f) => f,
                Ok(a) => options(&a.unwrap()).unwrap_err(),
            };
            assert_eq!(failure.code(), 2, "{list:?}");
            let message = failure.message();
            assert!(!message.contains('\n'), "{list:?}: {message}");
            assert!(message.contains(flag), "{list:?}: {message}");
        }
    }
}
