//! Command line: flags, their checks, and the dispatch to the window, the headless runner, the
//! replay and the URDF export. Every failure is one line on stderr: exit code 2 for bad flags,
//! files and scripts, 1 for a failure at run time (no GPU, no display).

use crate::logio::{self, LiveLog, LogRobot, LogSession};
use crate::{app, headless, script};
use clap::Parser;
use std::net::{SocketAddr, ToSocketAddrs};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// The quadwalk viewer: steer the robot's motion core, run scripts headless, replay logs.
#[derive(Parser, Debug)]
#[command(name = "quadwalk-viewer", version, about, long_about = None)]
pub struct Args {
    /// Control rate in Hz (ticks of the motion core per second of simulated time) [default:
    /// 100, or a script's `rate`; a --rate other than the script's is refused].
    #[arg(long, value_name = "HZ")]
    pub rate: Option<u32>,
    /// Do not log (windowed runs log to `logs/<UTC timestamp>.mcap` by default).
    #[arg(long, conflicts_with = "log")]
    pub no_log: bool,
    /// Log to FILE instead of `logs/<UTC timestamp>.mcap`.
    #[arg(long, value_name = "FILE")]
    pub log: Option<PathBuf>,
    /// Run without a window (needs --script and --mcap, or --bench-frames).
    #[arg(long, conflicts_with = "replay")]
    pub headless: bool,
    /// The TOML script of a headless run.
    #[arg(long, value_name = "FILE", requires = "headless")]
    pub script: Option<PathBuf>,
    /// Where a headless run writes its log.
    #[arg(long, value_name = "OUT", requires = "headless")]
    pub mcap: Option<PathBuf>,
    /// Run on the physics simulation: the core's pulses drive simulated hobby servos on a
    /// rigid-body robot (gravity, ground contact; a headless script's `[world]`). The log gains
    /// /physics/state and /physics/verdict, and the verdict is printed. In the window the true
    /// robot is drawn over the commanded one; P pushes it, Backspace resets it.
    #[arg(long, conflicts_with_all = ["serial", "replay"])]
    pub physics: bool,
    /// With --physics: fit the simulated robot with no IMU, so the core runs open loop (no
    /// levelling, no fall detection). By default its simulated MPU-6050 feeds the core's
    /// balance through the attitude filter, as on a robot with the IMU.
    #[arg(long, requires = "physics")]
    pub no_imu: bool,
    /// With --physics: exit with code 1 when the robot falls (a fall is otherwise a result,
    /// exit code 0).
    #[arg(long, requires_all = ["physics", "headless"])]
    pub fail_on_fall: bool,
    /// Write a PNG of the last tick of a headless run (needs a GPU; software Vulkan will do).
    #[arg(long, value_name = "PNG", requires = "headless")]
    pub screenshot: Option<PathBuf>,
    /// Width of the window or the screenshot, pixels.
    #[arg(long, value_name = "W", default_value_t = 1280)]
    pub width: u32,
    /// Height of the window or the screenshot, pixels.
    #[arg(long, value_name = "H", default_value_t = 720)]
    pub height: u32,
    /// Leave the HUD out of screenshots and offscreen benchmarks; start the window without it.
    #[arg(long)]
    pub no_hud: bool,
    /// Play FILE.mcap back in the window (pause, seek, speed).
    #[arg(long, value_name = "FILE.mcap", conflicts_with = "serial")]
    pub replay: Option<PathBuf>,
    /// Steer a robot over quadwalk-link and show and log what it commands: a serial port
    /// (`/dev/ttyACM0`, the virtual robot's `/dev/pts/N`) or `tcp:HOST:PORT`. With
    /// --headless --script, plays the script on the robot.
    #[arg(long, value_name = "PORT")]
    pub serial: Option<String>,
    /// A robot directory (quadwalk.urdf + calibration.toml) instead of the default robot.
    #[arg(long, value_name = "DIR")]
    pub robot: Option<PathBuf>,
    /// Write the robot's URDF to FILE and exit.
    #[arg(long, value_name = "FILE")]
    pub export_urdf: Option<PathBuf>,
    /// Render N frames and print the median frame time: offscreen with --headless, else in
    /// the window (vsync off); then exit.
    #[arg(long, value_name = "N")]
    pub bench_frames: Option<u32>,
    /// With --headless --bench-frames: redraw the HUD every N frames (1: every frame; the
    /// window redraws it at 10 Hz and on input).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub hud_every: u32,
    /// Quit the window after this many seconds (tests, screenshots).
    #[arg(long, value_name = "SECONDS")]
    pub exit_after: Option<f64>,
    /// Serve the run live to Foxglove over its WebSocket protocol at ADDR (HOST:PORT or PORT;
    /// port 0: any free one) [default: 127.0.0.1:8765]: the log's channels, as they are
    /// logged. The window, --headless --script (then at the script's own pace) and --serial.
    #[arg(
        long,
        value_name = "ADDR",
        num_args = 0..=1,
        default_missing_value = "127.0.0.1:8765",
        value_parser = parse_foxglove_addr,
        conflicts_with = "replay"
    )]
    pub foxglove: Option<SocketAddr>,
}

/// `--foxglove`'s address: `IP:PORT`, `HOST:PORT` (resolved, its first address) or a bare
/// `PORT` (on 127.0.0.1).
fn parse_foxglove_addr(text: &str) -> Result<SocketAddr, String> {
    if let Ok(addr) = text.parse::<SocketAddr>() {
        return Ok(addr);
    }
    if let Ok(port) = text.parse::<u16>() {
        return Ok(SocketAddr::new(quadwalk_log::live::DEFAULT_ADDR.ip(), port));
    }
    let invalid = || "not HOST:PORT or PORT".to_owned();
    if !text.contains(':') {
        return Err(invalid());
    }
    text.to_socket_addrs()
        .ok()
        .and_then(|mut addrs| addrs.next())
        .ok_or_else(invalid)
}

pub use quadwalk_model::cli::Failure;

/// The control rate without --rate or a script's `rate`, Hz.
pub const DEFAULT_RATE_HZ: u32 = 100;

impl Args {
    /// The control rate asked for: --rate, else [`DEFAULT_RATE_HZ`].
    pub fn rate_hz(&self) -> u32 {
        self.rate.unwrap_or(DEFAULT_RATE_HZ)
    }
}

static STOP: AtomicBool = AtomicBool::new(false);

fn usage(m: impl Into<String>) -> Failure {
    Failure::Usage(m.into())
}

/// The program's failure for a viewer error: exit code 2 for what the user gave, 1 otherwise.
fn failure(e: crate::Error) -> Failure {
    if e.is_usage() {
        Failure::Usage(e.to_string())
    } else {
        Failure::Runtime(e.to_string())
    }
}

/// Parses `argv`; `Ok(None)` when clap printed help or the version.
pub fn parse(argv: impl IntoIterator<Item = std::ffi::OsString>) -> Result<Option<Args>, Failure> {
    quadwalk_model::cli::parse(argv)
}

/// Checks the combinations clap cannot express.
pub fn check(args: &Args) -> Result<(), Failure> {
    let min = script::min_rate_hz();
    if !(min..=script::MAX_RATE_HZ).contains(&args.rate_hz()) {
        return Err(usage(format!(
            "--rate must be in [{min}, {}] Hz, not {}",
            script::MAX_RATE_HZ,
            args.rate_hz()
        )));
    }
    if args.width == 0 || args.height == 0 || args.width > 8192 || args.height > 8192 {
        return Err(usage(format!(
            "--width and --height must be in 1..=8192, not {}x{}",
            args.width, args.height
        )));
    }
    if args.headless && args.bench_frames.is_none() {
        if args.script.is_none() {
            return Err(usage(
                "--headless needs --script FILE (or --bench-frames N)",
            ));
        }
        if args.mcap.is_none() {
            return Err(usage("--headless needs --mcap OUT"));
        }
    }
    if args.bench_frames == Some(0) {
        return Err(usage("--bench-frames must be at least 1"));
    }
    if let Some(s) = args.exit_after
        && !(s.is_finite() && s > 0.0)
    {
        return Err(usage(format!("--exit-after must be positive, not {s}")));
    }
    if args.serial.as_deref() == Some("") {
        return Err(usage(
            "--serial needs a port: a device path or tcp:HOST:PORT",
        ));
    }
    if args.serial.is_some() && args.screenshot.is_some() {
        return Err(usage("--screenshot cannot be used with --serial"));
    }
    if args.foxglove.is_some() && args.headless && args.script.is_none() {
        return Err(usage(
            "--foxglove cannot be used with --headless --bench-frames (it logs no ticks)",
        ));
    }
    if let Some(path) = &args.replay
        && !path.is_file()
    {
        return Err(usage(format!("{}: no such log file", path.display())));
    }
    Ok(())
}

fn load_robot(args: &Args) -> Result<quadwalk_model::Robot, Failure> {
    match &args.robot {
        None => Ok(quadwalk_model::Robot::default_robot()),
        Some(dir) => {
            if !dir.is_dir() {
                return Err(usage(format!("{}: no such robot directory", dir.display())));
            }
            quadwalk_model::Robot::load(dir).map_err(|e| usage(e.to_string()))
        }
    }
}

/// The rate a script runs at: its own `rate`, else --rate (else the default). A --rate other
/// than the script's `rate` is refused rather than silently overridden.
fn script_rate(script: &script::Script, flag: Option<u32>) -> Result<u32, Failure> {
    match (script.rate_hz, flag) {
        (Some(own), Some(asked)) if own != asked => Err(usage(format!(
            "--rate {asked} contradicts {}:{}: rate = {own} (drop one of them)",
            script.file,
            script.rate_line.unwrap_or(1)
        ))),
        (Some(own), _) => Ok(own),
        (None, asked) => Ok(asked.unwrap_or(DEFAULT_RATE_HZ)),
    }
}

/// The --serial port, once it is known to be there: a device that does not exist (a typo, a
/// robot not plugged in) fails at once rather than being waited for; only a port that was
/// there is retried after it goes away.
fn probed(port: &str) -> Result<crate::sources::link::Port, Failure> {
    let parsed = crate::sources::link::Port::parse(port);
    crate::sources::link::probe(&parsed).map_err(|e| usage(format!("--serial {port}: {e}")))?;
    Ok(parsed)
}

/// Starts `--foxglove`'s server, if asked for, and says where it is: one line on stdout.
fn serve_foxglove(
    args: &Args,
    robot: &LogRobot,
    config: &quadwalk_core::RobotConfig,
) -> Result<Option<LiveLog>, Failure> {
    let Some(addr) = args.foxglove else {
        return Ok(None);
    };
    let live = LiveLog::start(addr, robot, config).map_err(failure)?;
    println!(
        "Foxglove: ws://{} (open Foxglove → Open connection → Foxglove WebSocket)",
        live.addr()
    );
    Ok(Some(live))
}

/// Runs the viewer with parsed arguments.
pub fn run(args: &Args) -> Result<(), Failure> {
    check(args)?;
    let robot = load_robot(args)?;
    if let Some(path) = &args.export_urdf {
        let urdf = robot.to_urdf().map_err(|e| usage(e.to_string()))?;
        std::fs::write(path, urdf)
            .map_err(|e| usage(format!("{}: cannot write: {e}", path.display())))?;
        println!("wrote {}", path.display());
        return Ok(());
    }
    // Ctrl-C: stop the loop, finish the log. A second handler cannot be installed (tests run
    // several viewers in one process): ignore that.
    let _ = ctrlc::set_handler(|| STOP.store(true, Ordering::Relaxed));
    let log_robot = LogRobot {
        name: robot.name.clone(),
        urdf: robot.urdf.clone(),
        calibration: robot.calibration.clone(),
    };
    let size = [args.width, args.height];

    if args.headless {
        if let (Some(n), None) = (args.bench_frames, &args.script) {
            let report = headless::bench(
                robot.config,
                args.rate_hz(),
                n,
                size,
                args.no_hud,
                args.hud_every,
            )
            .map_err(failure)?;
            println!("{report}");
            return Ok(());
        }
        let (Some(script_path), Some(mcap)) = (&args.script, &args.mcap) else {
            return Err(usage("--headless needs --script FILE and --mcap OUT"));
        };
        let script = script::load(script_path, &robot.config).map_err(failure)?;
        let rate_hz = script_rate(&script, args.rate)?;
        if let (Some(world), false) = (&script.world, args.physics) {
            let what = if args.serial.is_some() {
                "a robot walks on the real ground: drop it"
            } else {
                "add --physics"
            };
            return Err(usage(format!(
                "{}:{}: [world] describes the ground of a physics run: {what}",
                script.file, world.line
            )));
        }
        if let Some(port) = &args.serial {
            let port_probed = probed(port)?;
            let live = serve_foxglove(args, &log_robot, &robot.config)?;
            let summary = crate::sources::robot::script::run_script(
                port_probed,
                &script,
                &robot.config,
                rate_hz,
                mcap,
                &log_robot,
                live,
                &STOP,
            )
            .map_err(failure)?;
            println!(
                "ran {} ticks ({:.2} s at {rate_hz} Hz) on the robot at {port} from its step {} in {:.2} s, {} telemetry steps lost; log {}",
                summary.ticks,
                summary.ticks as f64 / f64::from(rate_hz),
                summary.first_step,
                summary.wall_s,
                summary.lost_steps,
                mcap.display()
            );
            return Ok(());
        }
        let live = serve_foxglove(args, &log_robot, &script.config)?;
        let run = headless::HeadlessRun {
            script: &script,
            script_name: script_path.display().to_string(),
            rate_hz,
            mcap,
            robot: &log_robot,
            screenshot: args.screenshot.clone().map(|p| (p, size)),
            no_hud: args.no_hud,
            stop: &STOP,
            physics: args.physics.then_some((&robot, !args.no_imu)),
        };
        let summary = headless::run_live(&run, live).map_err(failure)?;
        println!(
            "ran {} of {} ticks ({:.2} s at {rate_hz} Hz) in {:.2} s; the body moved {:.3} m; log {}",
            summary.ticks,
            summary.planned,
            summary.ticks as f64 / f64::from(rate_hz),
            summary.wall_s,
            summary.distance_m,
            mcap.display()
        );
        if let Some(png) = &args.screenshot {
            println!("screenshot {}", png.display());
        }
        if let Some(verdict) = &summary.verdict {
            println!("physics: {verdict}");
            if args.fail_on_fall && !verdict.upright() {
                return Err(Failure::Runtime(format!(
                    "--fail-on-fall: the robot fell: {verdict}"
                )));
            }
        }
        return Ok(());
    }

    let options = app::WindowOptions {
        size,
        bench_frames: args.bench_frames,
        exit_after: args.exit_after.map(Duration::from_secs_f64),
        stop: &STOP,
        no_hud: args.no_hud,
    };
    let source: Box<dyn crate::sources::Source> = if let Some(path) = &args.replay {
        let replay = logio::load_replay(path, &robot.config).map_err(failure)?;
        let player = crate::sources::replay::Player::new(replay.frames).ok_or_else(|| {
            failure(crate::Error::EmptyLog {
                path: path.to_owned(),
            })
        })?;
        Box::new(crate::sources::replay::ReplaySource::new(
            player,
            path.display().to_string(),
            replay.rate_hz,
        ))
    } else {
        let (dir, first) = match &args.log {
            Some(file) => (
                file.parent()
                    .filter(|d| !d.as_os_str().is_empty())
                    .map_or_else(|| PathBuf::from("."), PathBuf::from),
                Some(file.clone()),
            ),
            None => (PathBuf::from("logs"), None),
        };
        let live = serve_foxglove(args, &log_robot, &robot.config)?;
        let mut log = LogSession::new(log_robot, robot.config, dir, first);
        if args.no_log {
            log.disable_autostart();
        }
        if let Some(live) = live {
            log.serve(live);
        }
        // The sources of a window: one line each.
        match &args.serial {
            _ if args.physics => Box::new(
                crate::sources::physics::PhysicsSource::new(
                    robot.clone(),
                    crate::sources::physics::params(None),
                    !args.no_imu,
                    args.rate_hz(),
                    log,
                )
                .map_err(failure)?,
            ),
            Some(port) => Box::new(crate::sources::robot::RobotSource::new(
                crate::sources::robot::RobotSession::connect(probed(port)?, &robot.config)
                    .map_err(failure)?,
                log,
                args.robot
                    .as_ref()
                    .map(|dir| dir.join(quadwalk_model::CALIBRATION_FILE)),
                robot.urdf.clone(),
                robot.config,
            )),
            None => Box::new(crate::sources::sim::SimSource::new(
                crate::sources::sim::Sim::new(robot.config, args.rate_hz()).map_err(failure)?,
                log,
            )),
        }
    };
    if let Some(report) = app::run(source, options).map_err(failure)? {
        println!("{report}");
    }
    Ok(())
}

/// The program: parse, run, report. Returns the exit code.
pub fn main() -> i32 {
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| (*s).to_owned())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "panic".to_owned());
        let at = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        eprintln!(
            "quadwalk-viewer: internal error: {}{at}",
            msg.lines().next().unwrap_or("")
        );
    }));
    let args = match parse(std::env::args_os()) {
        Ok(Some(a)) => a,
        Ok(None) => return 0,
        Err(f) => return quadwalk_model::cli::exit_code("quadwalk-viewer", Err(f)),
    };
    quadwalk_model::cli::exit_code("quadwalk-viewer", run(&args))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(list: &[&str]) -> Result<Option<Args>, Failure> {
        parse(
            std::iter::once("quadwalk-viewer")
                .chain(list.iter().copied())
                .map(std::ffi::OsString::from),
        )
    }

    fn check_usage(list: &[&str], expected: &str) {
        let result = args(list).and_then(|a| match a {
            Some(a) => check(&a),
            None => Ok(()),
        });
        match result {
            Err(Failure::Usage(m)) => {
                assert!(!m.contains('\n'), "{m:?}");
                assert!(m.contains(expected), "{m:?} lacks {expected:?}");
            }
            other => panic!("expected a usage error with {expected:?}, got {other:?}"),
        }
    }

    #[test]
    fn bad_flags_are_one_line_usage_errors() {
        check_usage(&["--frobnicate"], "unexpected argument '--frobnicate'");
        check_usage(
            &["--rate", "fast"],
            "invalid value 'fast' for '--rate <HZ>'",
        );
        check_usage(&["--rate", "5"], "--rate must be in [20, 10000] Hz, not 5");
        check_usage(&["--script", "x.toml"], "--headless");
        check_usage(
            &["--headless", "--mcap", "o.mcap"],
            "--headless needs --script FILE",
        );
        check_usage(
            &["--headless", "--script", "s.toml"],
            "--headless needs --mcap OUT",
        );
        check_usage(&["--headless", "--replay", "a.mcap"], "cannot be used with");
        check_usage(&["--no-log", "--log", "a.mcap"], "cannot be used with");
        check_usage(
            &["--width", "0"],
            "--width and --height must be in 1..=8192",
        );
        check_usage(&["--replay", "/nonexistent/x.mcap"], "no such log file");
        check_usage(
            &["--bench-frames", "0"],
            "--bench-frames must be at least 1",
        );
        check_usage(&["--exit-after", "0"], "--exit-after must be positive");
        check_usage(&["--serial", ""], "--serial needs a port");
        check_usage(
            &["--serial", "tcp:x:1", "--replay", "a.mcap"],
            "cannot be used with",
        );
    }

    #[test]
    fn good_flags_pass() {
        let a = args(&["--headless", "--script", "s.toml", "--mcap", "o.mcap"])
            .unwrap()
            .unwrap();
        assert_eq!(check(&a), Ok(()));
        let a = args(&["--headless", "--bench-frames", "10"])
            .unwrap()
            .unwrap();
        assert_eq!(check(&a), Ok(()));
        assert!(args(&["--help"]).unwrap().is_none());
    }

    #[test]
    fn a_rate_flag_other_than_the_scripts_rate_is_refused() {
        let with_rate = script::parse(
            "duration = 1.0\nrate = 50\n",
            "s.toml",
            &quadwalk_core::RobotConfig::SEED,
        )
        .unwrap();
        assert_eq!(script_rate(&with_rate, None), Ok(50));
        assert_eq!(script_rate(&with_rate, Some(50)), Ok(50));
        assert_eq!(
            script_rate(&with_rate, Some(200)),
            Err(usage(
                "--rate 200 contradicts s.toml:2: rate = 50 (drop one of them)"
            ))
        );
        let without = script::parse(
            "duration = 1.0\n",
            "s.toml",
            &quadwalk_core::RobotConfig::SEED,
        )
        .unwrap();
        assert_eq!(script_rate(&without, Some(200)), Ok(200));
        assert_eq!(script_rate(&without, None), Ok(DEFAULT_RATE_HZ));
    }

    #[test]
    fn foxglove_takes_an_optional_address() {
        let addr = |list: &[&str]| args(list).unwrap().unwrap().foxglove;
        assert_eq!(addr(&[]), None);
        assert_eq!(
            addr(&["--foxglove"]),
            Some(quadwalk_log::live::DEFAULT_ADDR)
        );
        assert_eq!(
            addr(&["--foxglove", "--no-hud"]),
            Some(quadwalk_log::live::DEFAULT_ADDR)
        );
        assert_eq!(
            addr(&["--foxglove", "0.0.0.0:9000"]),
            Some("0.0.0.0:9000".parse().unwrap())
        );
        assert_eq!(
            addr(&["--foxglove", "9001"]),
            Some("127.0.0.1:9001".parse().unwrap())
        );
        assert_eq!(
            addr(&["--foxglove=localhost:9002"]).map(|a| a.port()),
            Some(9002)
        );
        check_usage(
            &["--foxglove", "nowhere"],
            "invalid value 'nowhere' for '--foxglove [<ADDR>]': not HOST:PORT or PORT",
        );
        check_usage(&["--foxglove", "70000"], "not HOST:PORT or PORT");
        check_usage(&["--foxglove", "--replay", "a.mcap"], "cannot be used with");
        check_usage(
            &["--headless", "--bench-frames", "5", "--foxglove"],
            "--foxglove cannot be used with --headless --bench-frames",
        );
    }

    #[test]
    fn exit_codes() {
        assert_eq!(Failure::Usage(String::new()).code(), 2);
        assert_eq!(Failure::Runtime(String::new()).code(), 1);
    }
}
