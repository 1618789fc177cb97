//! # quadwalk-virtual — the robot without the robot
//!
//! [`quadwalk_robot::Robot`], the very application the Teensy runs, on a simulated servo bus
//! ([`SimBus`]: it records the pulses and the output enable), stepped in real time at the
//! control rate and speaking `quadwalk-link` over a pseudo-terminal (`/dev/pts/N`, opened by a
//! host as it would open the Teensy's `/dev/ttyACM0`) or a loopback TCP port. Hosts (the
//! viewer's `--serial`, tests) cannot tell it from the real robot on the link, apart from the
//! servos not moving anything.
//!
//! ## Timing
//! One thread runs the robot on a drift-free schedule: control step `k` (from 1) is due at
//! `start + k · period`; the thread sleeps until then, or runs at once when it is late (late
//! steps are counted by the robot as overruns; none is skipped). The robot's time is the
//! microseconds since `start` when the step runs. At each step the thread hands the robot the
//! bytes that arrived since the last one, runs [`quadwalk_robot::Robot::step`], and writes the
//! queued frames without blocking — as the firmware's control and USB tasks do.
//!
//! ## On the physics
//! With [`Options::physics`] the board's outputs move a simulated robot
//! ([`quadwalk_physics::Rig`]): after each control step, the pulses the board holds (and
//! whether its outputs are on) drive the physics for one control period, and (with
//! [`PhysicsOptions::imu`]) the simulated IMU's reading goes to the robot application before each
//! step, as the firmware's MPU-6050 sample does. The robot application cannot tell: its boot,
//! watchdog, link, balance and control loop run as on the Teensy, and a processor reset leaves
//! the physical robot where it is. [`Status::physics`] has what it measured and the
//! verdict so far.
//!
//! ## Use
//! ```no_run
//! use quadwalk_virtual::{Options, VirtualRobot};
//!
//! let robot = VirtualRobot::spawn(Options::default())?;
//! println!("virtual robot: {}", robot.endpoint());
//! // … a host talks to robot.endpoint().port_name() …
//! let status = robot.stop()?;
//! println!("{} control steps", status.steps);
//! # Ok::<(), quadwalk_virtual::Error>(())
//! ```
//! The binary (`cargo run --release -p quadwalk-virtual`) is [`cli`] around this.

pub mod bus;
pub mod cli;
pub mod faults;
pub mod imu;
mod port;
pub mod sim;
pub mod soak;

pub use bus::{BusState, SimBus, SimError};
pub use faults::{FaultKind, FaultPlan, FaultWindow};
pub use imu::{ImuEvent, ImuEventKind, SimImu};
pub use port::{Endpoint, TX_CAPACITY, TxQueue};
pub use sim::{Checks, FallWatch, Sim, StepInfo};

use port::{Port, PtyPort, TcpPort};
use quadwalk_core::{RobotConfig, TickOutput};
use quadwalk_link::{BusCounters, ImuStatus, Phase, ResetReason};
use quadwalk_robot::{Instant, Robot, RobotError, Settings};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::Duration;

/// How the virtual robot is reached.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Transport {
    /// A new pseudo-terminal; with `link`, a symlink at that path to its slave device (an
    /// existing symlink there is replaced; any other file is an error).
    Pty {
        /// Where to put the symlink.
        link: Option<PathBuf>,
    },
    /// A TCP listener on a loopback address (port 0: any free port), one client at a time.
    Tcp(SocketAddr),
}

/// What to run.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// The robot (geometry, gait, servo calibration).
    pub robot: RobotConfig,
    /// The robot application's settings: control rate, watchdog, home hold, telemetry.
    pub settings: Settings,
    /// The pseudo-terminal or TCP.
    pub transport: Transport,
    /// Servo-bus faults to inject (times since the start).
    pub faults: FaultPlan,
    /// Move a simulated robot with the board's outputs: the robot files and the physics'
    /// parameters (the robot's configuration is [`Options::robot`]).
    pub physics: Option<PhysicsOptions>,
}

/// The simulated robot behind the board.
#[derive(Clone, Debug, PartialEq)]
pub struct PhysicsOptions {
    /// The robot files (URDF inertials and collision shapes, calibration).
    pub robot: quadwalk_model::Robot,
    /// Gravity, ground, servo model, IMU.
    pub params: quadwalk_physics::PhysicsParams,
    /// The board has the IMU: before each control step it hands the robot application the
    /// simulated IMU's mean over the last period ([`quadwalk_robot::Robot::measure`]), as the
    /// firmware hands it its MPU-6050's sample, so the robot balances as the firmware would.
    /// Without, the application gets no readings and runs open loop.
    pub imu: bool,
}

/// What the physics measured after a control step, and the verdict so far.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhysicsStatus {
    /// The state at the last physics step.
    pub state: quadwalk_physics::MeasuredState,
    /// The verdict so far.
    pub verdict: quadwalk_physics::Verdict,
}

impl Default for Options {
    /// The default robot ([`quadwalk_model::Robot::default_robot`]) with the default settings,
    /// on a pseudo-terminal.
    fn default() -> Self {
        Options {
            robot: quadwalk_model::Robot::default_robot().config,
            settings: Settings::DEFAULT,
            transport: Transport::Pty { link: None },
            faults: FaultPlan::none(),
            physics: None,
        }
    }
}

/// Why the virtual robot could not start or stopped.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The robot configuration or the settings are invalid.
    #[error("{0}")]
    Robot(RobotError),
    /// The TCP address is not a loopback address.
    #[error("{0}: not a loopback address (the virtual robot listens on this machine only)")]
    NotLoopback(SocketAddr),
    /// The pseudo-terminal could not be made.
    #[error("pseudo-terminal: {0}")]
    Pty(#[source] nix::Error),
    /// The symlink to the pseudo-terminal could not be made.
    #[error("{}: {source}", path.display())]
    Link {
        /// Where it was to go.
        path: PathBuf,
        /// Why it could not.
        #[source]
        source: std::io::Error,
    },
    /// The TCP listener could not be opened.
    #[error("tcp {addr}: {source}")]
    Tcp {
        /// The address asked for.
        addr: SocketAddr,
        /// Why it could not.
        #[source]
        source: std::io::Error,
    },
    /// Reading or writing the port failed.
    #[error("port: {0}")]
    Io(#[source] std::io::Error),
    /// The robot's thread could not be started.
    #[error("cannot start the robot's thread: {0}")]
    Thread(#[source] std::io::Error),
    /// The robot's thread panicked (a bug).
    #[error("the robot's thread panicked")]
    Panicked,
    /// The robot could not be built as a physics simulation.
    #[error("--physics: {0}")]
    Physics(String),
}

/// The robot as its thread last saw it, after a control step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Status {
    /// Control steps run.
    pub steps: u64,
    /// Microseconds since the start, at the last step.
    pub time_us: u64,
    /// The robot's phase.
    pub phase: Phase,
    /// The last step's output (with the held joints in calibration).
    pub tick: TickOutput,
    /// What the simulated board is putting out.
    pub bus: BusState,
    /// Frames from the host that did not decode.
    pub rejected_frames: u32,
    /// Frames to the host dropped because the transmit queue was full.
    pub dropped_frames: u32,
    /// Control steps that ran late.
    pub overruns: u32,
    /// The servo bus's counters.
    pub bus_counters: BusCounters,
    /// Why the (simulated) processor last started.
    pub reset: ResetReason,
    /// The IMU's status (on the physics with its IMU: `Ok` once readings arrive).
    pub imu: ImuStatus,
    /// On the physics: what it measured and the verdict.
    pub physics: Option<PhysicsStatus>,
}

impl Status {
    fn of(robot: &Robot<SimBus>, time_us: u64, rig: Option<&quadwalk_physics::Rig>) -> Status {
        Status {
            steps: robot.steps(),
            time_us,
            phase: robot.phase(),
            tick: *robot.last_tick(),
            bus: *robot.bus().state(),
            rejected_frames: robot.rejected_frames(),
            dropped_frames: robot.dropped_frames(),
            overruns: robot.overruns(),
            bus_counters: *robot.bus_counters(),
            reset: robot.reset_reason(),
            imu: robot.imu_status(),
            physics: rig.map(|r| PhysicsStatus {
                state: *r.state(),
                verdict: r.verdict(),
            }),
        }
    }
}

/// A running virtual robot. Dropping it stops it too (without the result).
pub struct VirtualRobot {
    endpoint: Endpoint,
    stop: Arc<AtomicBool>,
    status: Arc<Mutex<Status>>,
    thread: Option<JoinHandle<Result<(), Error>>>,
}

impl VirtualRobot {
    /// Opens the port and starts the robot's thread: the robot boots (attach → home → walking
    /// position) and answers the link from now on.
    pub fn spawn(options: Options) -> Result<VirtualRobot, Error> {
        let mut bus = SimBus::with_limits(&options.robot);
        *bus.plan_mut() = options.faults;
        let robot = Robot::new(bus, options.robot, options.settings)
            .map_err(Error::Robot)?
            .with_reset_reason(ResetReason::PowerOn);
        let (port, endpoint): (Box<dyn Port>, Endpoint) = match options.transport {
            Transport::Pty { link } => {
                let (port, path) = PtyPort::open()?;
                if let Some(link) = &link {
                    make_link(&path, link)?;
                }
                (Box::new(port), Endpoint::Pty { path, link })
            }
            Transport::Tcp(addr) => {
                if !addr.ip().is_loopback() {
                    return Err(Error::NotLoopback(addr));
                }
                let (port, local) = TcpPort::bind(addr)?;
                (Box::new(port), Endpoint::Tcp(local))
            }
        };
        let rig = match &options.physics {
            None => None,
            Some(p) => {
                let mut files = p.robot.clone();
                files.config = options.robot;
                let physics = quadwalk_physics::Physics::new(&files, p.params)
                    .map_err(|e| Error::Physics(e.to_string()))?;
                Some(quadwalk_physics::Rig::new(
                    physics,
                    quadwalk_physics::FallRule::default(),
                ))
            }
        };
        let stop = Arc::new(AtomicBool::new(false));
        let status = Arc::new(Mutex::new(Status::of(&robot, 0, rig.as_ref())));
        let thread = {
            let stop = Arc::clone(&stop);
            let status = Arc::clone(&status);
            let (config, settings) = (options.robot, options.settings);
            let imu = options.physics.as_ref().is_some_and(|p| p.imu);
            std::thread::Builder::new()
                .name("virtual-robot".into())
                .spawn(move || run(robot, rig, imu, port, &stop, &status, (config, settings)))
                .map_err(Error::Thread)?
        };
        Ok(VirtualRobot {
            endpoint,
            stop,
            status,
            thread: Some(thread),
        })
    }

    /// Where hosts reach it.
    pub fn endpoint(&self) -> &Endpoint {
        &self.endpoint
    }

    /// The robot after its last control step.
    pub fn status(&self) -> Status {
        *self.status.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// False once the robot's thread ended (stopped, or failed: [`VirtualRobot::stop`] says
    /// why).
    pub fn is_running(&self) -> bool {
        self.thread.as_ref().is_some_and(|t| !t.is_finished())
    }

    /// Stops the robot, closes the port and removes the symlink; the last status, or why the
    /// robot's thread had stopped by itself.
    pub fn stop(mut self) -> Result<Status, Error> {
        self.shut_down()?;
        Ok(self.status())
    }

    fn shut_down(&mut self) -> Result<(), Error> {
        self.stop.store(true, Ordering::Relaxed);
        let result = match self.thread.take() {
            Some(thread) => thread.join().unwrap_or(Err(Error::Panicked)),
            None => Ok(()),
        };
        if let Endpoint::Pty {
            path,
            link: Some(link),
        } = &self.endpoint
            && std::fs::read_link(link).is_ok_and(|target| target == *path)
        {
            let _ = std::fs::remove_file(link);
        }
        result
    }
}

impl Drop for VirtualRobot {
    fn drop(&mut self) {
        let _ = self.shut_down();
    }
}

/// A symlink at `link` to `target`, replacing a symlink already there (a previous run's).
fn make_link(target: &Path, link: &Path) -> Result<(), Error> {
    let error = |source| Error::Link {
        path: link.to_owned(),
        source,
    };
    if let Ok(meta) = std::fs::symlink_metadata(link) {
        if !meta.file_type().is_symlink() {
            return Err(error(std::io::Error::new(
                std::io::ErrorKind::AlreadyExists,
                "exists and is not a symlink",
            )));
        }
        std::fs::remove_file(link).map_err(error)?;
    }
    std::os::unix::fs::symlink(target, link).map_err(error)
}

/// The robot's thread: the drift-free control loop. The simulated bus's transfers take their
/// time for real (an injected timeout or hang sleeps), and a step longer than
/// [`sim::WATCHDOG_TIMEOUT_US`] resets the robot as the firmware's hardware watchdog does:
/// a new robot on the same board, reset reason `Watchdog`, disarmed, its clock from 0.
fn run(
    mut robot: Robot<SimBus>,
    mut rig: Option<quadwalk_physics::Rig>,
    imu: bool,
    mut port: Box<dyn Port>,
    stop: &AtomicBool,
    status: &Mutex<Status>,
    (config, settings): (RobotConfig, Settings),
) -> Result<(), Error> {
    let rate = u64::from(robot.settings().control_rate_hz.max(1));
    let power_on = std::time::Instant::now();
    let mut start = power_on;
    let mut queue = TxQueue::new(TX_CAPACITY);
    let mut received = Vec::new();
    let mut step: u64 = 0;
    let micros_since =
        |t: std::time::Instant| u64::try_from(t.elapsed().as_micros()).unwrap_or(u64::MAX);
    while !stop.load(Ordering::Relaxed) {
        step += 1;
        let due = start + Duration::from_nanos(step.saturating_mul(1_000_000_000) / rate);
        if let Some(wait) = due.checked_duration_since(std::time::Instant::now()) {
            std::thread::sleep(wait);
        }
        let micros = micros_since(start);
        let now = Instant::from_micros(micros);
        received.clear();
        port.read_available(&mut received)?;
        robot.bus_mut().set_now(micros_since(power_on));
        robot.receive(now, &received, &mut queue);
        if let Some(rig) = rig.as_ref().filter(|_| imu) {
            let reading = rig.imu_period_mean();
            robot.measure(Ok(quadwalk_link::ImuSample {
                gyro_rad_s: reading.gyro_rad_s,
                accel_m_s2: reading.accel_m_s2,
            }));
        }
        robot.step(now, &mut queue);
        let spent = robot.bus_mut().take_spent_us();
        // The transfers' time (the real-time bus above took none of it).
        std::thread::sleep(Duration::from_micros(spent.min(sim::WATCHDOG_TIMEOUT_US)));
        if spent > sim::WATCHDOG_TIMEOUT_US {
            let mut bus = robot.into_bus();
            bus.processor_reset();
            robot = Robot::new(bus, config, settings)
                .map_err(Error::Robot)?
                .with_reset_reason(ResetReason::Watchdog);
            start = std::time::Instant::now();
            step = 0;
            queue = TxQueue::new(TX_CAPACITY);
        }
        if let Some(rig) = rig.as_mut() {
            let board = robot.bus().state();
            rig.period(
                robot.last_tick(),
                &board.pulses,
                board.outputs_enabled && !board.asleep,
                1.0 / rate as f64,
            );
        }
        // The status first: a host that read this step's reports finds the status at least as
        // new (under load, the other order let a test read the step before's).
        *status.lock().unwrap_or_else(PoisonError::into_inner) =
            Status::of(&robot, micros, rig.as_ref());
        port.write_queued(&mut queue)?;
    }
    Ok(())
}
