//! The messages: [`HostMessage`] (host → robot) and [`Report`] (robot → host).
//!
//! Units and frames are the core's (SI, REP-103); the motion types ([`Command`],
//! [`TickOutput`], [`LegId`], [`Joint`]) are the core's own, so the robot and the host cannot
//! disagree about what a field means. Robot time is in microseconds since the robot started
//! ([`Telemetry::time_us`]); control steps are counted from 1 ([`Telemetry::step`]).

use quadwalk_core::{Command, CommandError, Joint, LegId, Mode, TickOutput};
use serde::{Deserialize, Serialize};

/// One host → robot message: a request and the sequence number its answer
/// ([`Report::Ack`], [`Report::Rejected`], [`Report::Pong`]) carries back.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HostMessage {
    /// Chosen by the host; echoed in the answer.
    pub seq: u32,
    /// What the host asks for.
    pub request: Request,
}

/// What the host asks the robot to do. Every valid request also feeds the robot's watchdog.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Request {
    /// Are you there? Answered by [`Report::Pong`] (the host's time echoed, for the latency).
    Ping {
        /// The host's clock, microseconds; returned as is.
        host_time_us: u64,
    },
    /// Steering, posture, gait and mode in one: the command the body runs on from now on
    /// (or from control step `at_step`). Checked with [`Command::validate`]; answered by
    /// [`Report::Ack`] with the step it took effect at, or [`Report::Rejected`].
    Command {
        /// The command.
        command: Command,
        /// Apply it at this control step rather than at the next one (scripts use it to play
        /// commands at exact ticks); a step already past means the next one. The robot holds
        /// [`SCHEDULE_LEN`] such commands at most.
        at_step: Option<u64>,
    },
    /// Arm, disarm, or start the motion core over ([`Action`]).
    Action(Action),
    /// Send [`Report::Telemetry`] every `every` control steps (0: never).
    Telemetry {
        /// Control steps between telemetry reports.
        every: u16,
    },
    /// Calibration (seed §1.1): stop the body, hold every servo where it is and move one servo
    /// to `servo_deg` on its own scale (`0..=range_deg` of its [`quadwalk_core::ServoKind`]; the
    /// calibrated limits are what is being found, so they do not apply). The robot stays in
    /// calibration until [`Action::Arm`] re-runs its boot.
    ServoMove {
        /// The leg.
        leg: LegId,
        /// The joint.
        joint: Joint,
        /// The servo's own degrees.
        servo_deg: f32,
    },
}

/// How many commands with an `at_step` the robot holds.
pub const SCHEDULE_LEN: usize = 16;

/// An arming action.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Action {
    /// Safe state now: outputs off.
    Disarm,
    /// Leave the safe state (after a fault or [`Action::Disarm`]) or calibration: the boot runs
    /// again (attach → home → walking position).
    Arm,
    /// Start the motion core over where the robot stands: from the next control step the body
    /// is a fresh `quadwalk_core::Body::new` — standing in the walking position, its world pose
    /// at the origin, its tick count at 0, the held command a stand — as a host run starts, so
    /// that a script played from there runs the very ticks its host run does. Only while
    /// [`Phase::Ready`] ([`Rejection::NotReady`]) and standing still where a fresh body stands,
    /// every joint within a degree ([`Rejection::NotStanding`]): the servos do not move.
    ResetBody,
}

/// One robot → host message.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[allow(clippy::large_enum_variant)] // `Telemetry` is most of the traffic: no point boxing it.
pub enum Report {
    /// The request `seq` was accepted and takes effect at control step `step`.
    Ack {
        /// The request's sequence number.
        seq: u32,
        /// The control step it took (or takes) effect at.
        step: u64,
    },
    /// The request `seq` was refused and changed nothing.
    Rejected {
        /// The request's sequence number.
        seq: u32,
        /// Why.
        reason: Rejection,
    },
    /// The answer to [`Request::Ping`].
    Pong {
        /// The request's sequence number.
        seq: u32,
        /// The ping's `host_time_us`, returned.
        host_time_us: u64,
        /// The robot's clock when it answered, microseconds.
        robot_time_us: u64,
    },
    /// Something happened that nobody asked about.
    Event {
        /// The control step it happened at.
        step: u64,
        /// What happened.
        event: Event,
    },
    /// One control step's result.
    Telemetry(Telemetry),
}

impl Report {
    /// The telemetry, when this is [`Report::Telemetry`].
    pub fn as_telemetry(&self) -> Option<&Telemetry> {
        match self {
            Report::Telemetry(t) => Some(t),
            _ => None,
        }
    }
}

/// One control step, as the robot ran it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Telemetry {
    /// The control step, from 1 at power-up.
    pub step: u64,
    /// The robot's clock at the step, microseconds.
    pub time_us: u64,
    /// Where the robot is in its life.
    pub phase: Phase,
    /// The mode of the command the body runs on.
    pub mode: Mode,
    /// Frames the robot rejected since power-up (corrupt, foreign or malformed).
    pub rejected_frames: u32,
    /// Control steps that came late.
    pub overruns: u32,
    /// Why the robot's processor last started ([`Event::Boot`] says it too, at step 1).
    pub reset: ResetReason,
    /// The servo bus's error counters since power-up.
    pub bus: BusCounters,
    /// The IMU sample of this step, if one came.
    pub imu: Option<ImuSample>,
    /// What the robot knows of its IMU (the attitude estimate is `tick.measurement`).
    pub imu_status: ImuStatus,
    /// The body's output at this step: every joint command, the feet, COM, support polygon,
    /// margin and pose. In calibration, the joints are the held pulses.
    pub tick: TickOutput,
}

/// Where the robot is in its life (seed §1.1: attach → home → walking position → commands).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    /// Outputs off; the next step attaches the servos.
    Detached,
    /// The board is configured; outputs still off.
    Attached,
    /// Outputs on at the home pulses.
    Homing,
    /// The timed move from home to the walking position.
    ToWalkingPosition,
    /// In the walking position, accepting commands.
    Ready,
    /// One servo at a time is being moved for calibration ([`Request::ServoMove`]).
    Calibrating,
    /// Safe state after a bus fault, until [`Action::Arm`].
    Fault(Fault),
    /// Safe state on request, until [`Action::Arm`].
    Disarmed,
}

impl Phase {
    /// The phase's name, as shown to people.
    pub const fn name(self) -> &'static str {
        match self {
            Phase::Detached => "detached",
            Phase::Attached => "attached",
            Phase::Homing => "homing",
            Phase::ToWalkingPosition => "to-walking-position",
            Phase::Ready => "ready",
            Phase::Calibrating => "calibrating",
            Phase::Fault(_) => "fault",
            Phase::Disarmed => "disarmed",
        }
    }

    /// True in the safe state (outputs disabled).
    pub const fn is_safe(self) -> bool {
        matches!(
            self,
            Phase::Detached | Phase::Attached | Phase::Fault(_) | Phase::Disarmed
        )
    }
}

/// Which servo-bus operation failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum BusOp {
    /// Configuring the board.
    Attach,
    /// Writing the pulses.
    Write,
    /// Switching the outputs on.
    Enable,
    /// Switching the outputs off.
    Disable,
}

impl BusOp {
    /// The operation's name, as shown to people.
    pub const fn name(self) -> &'static str {
        match self {
            BusOp::Attach => "attach",
            BusOp::Write => "write",
            BusOp::Enable => "enable",
            BusOp::Disable => "disable",
        }
    }
}

/// Why a servo-bus transfer failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum BusError {
    /// The board did not acknowledge (unplugged, unpowered, wrong address).
    Nack,
    /// Another controller (or noise) won the bus.
    ArbitrationLoss,
    /// The transfer did not finish in its time bound (a clock held low by the board).
    Timeout,
    /// SDA was held low: the bus was freed with nine clocks and a STOP, the transfer failed.
    StuckBus,
    /// Another bus error (a START or STOP out of place, a FIFO error).
    Bus,
    /// Driving the output-enable pin failed.
    OutputEnable,
    /// Anything else the driver reports.
    Other,
}

impl BusError {
    /// The error's name, as shown to people.
    pub const fn name(self) -> &'static str {
        match self {
            BusError::Nack => "no acknowledge",
            BusError::ArbitrationLoss => "arbitration lost",
            BusError::Timeout => "timeout",
            BusError::StuckBus => "bus stuck (SDA low)",
            BusError::Bus => "bus error",
            BusError::OutputEnable => "output-enable pin",
            BusError::Other => "other",
        }
    }
}

impl core::fmt::Display for BusError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// Why the robot is in its fault state: the operation that kept failing and the last error.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Fault {
    /// The operation.
    pub op: BusOp,
    /// Its last error.
    pub cause: BusError,
}

impl core::fmt::Display for Fault {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{} failed: {}", self.op.name(), self.cause)
    }
}

/// The servo bus's counters since power-up, in the telemetry. Every failed transfer counts once
/// under its error; a retry is a transfer tried again within the same control step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct BusCounters {
    /// Transfers the board did not acknowledge ([`BusError::Nack`]).
    pub nack: u32,
    /// Transfers that lost arbitration ([`BusError::ArbitrationLoss`]).
    pub arbitration_loss: u32,
    /// Transfers that ran out of time ([`BusError::Timeout`]).
    pub timeout: u32,
    /// Transfers that found SDA held low, each followed by a bus recovery
    /// ([`BusError::StuckBus`]).
    pub stuck_bus: u32,
    /// Transfers that failed otherwise ([`BusError::Bus`], [`BusError::OutputEnable`],
    /// [`BusError::Other`]).
    pub other: u32,
    /// Transfers tried again within their control step.
    pub retries: u32,
    /// Control steps whose bus operation still failed after its retries.
    pub failed_steps: u32,
    /// Times the robot entered [`Phase::Fault`].
    pub faults: u32,
}

impl BusCounters {
    /// Failed transfers of every kind.
    pub const fn errors(&self) -> u32 {
        self.nack
            .saturating_add(self.arbitration_loss)
            .saturating_add(self.timeout)
            .saturating_add(self.stuck_bus)
            .saturating_add(self.other)
    }

    /// Counts one failed transfer under `error`.
    pub fn count(&mut self, error: BusError) {
        let counter = match error {
            BusError::Nack => &mut self.nack,
            BusError::ArbitrationLoss => &mut self.arbitration_loss,
            BusError::Timeout => &mut self.timeout,
            BusError::StuckBus => &mut self.stuck_bus,
            BusError::Bus | BusError::OutputEnable | BusError::Other => &mut self.other,
        };
        *counter = counter.saturating_add(1);
    }
}

/// One IMU sample in SI units on the body's axes (REP-103: x forward, y left, z up), as the
/// board layer hands it to the robot application each control step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImuSample {
    /// Angular rate about x, y, z, rad/s.
    pub gyro_rad_s: [f32; 3],
    /// Specific force along x, y, z, m/s² (at rest and level `[0, 0, +g]`).
    pub accel_m_s2: [f32; 3],
}

/// Why the IMU gave no sample this control step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ImuError {
    /// Nothing answered at the IMU's address, or what answered is not the expected part (its
    /// identity register).
    NotFound,
    /// A transfer with the IMU failed.
    Bus(BusError),
    /// The part answered with a reading that cannot be a real one (not finite; or its burst all
    /// zeros, all ones, or every axis at full scale: a part asleep or just reset, a line held).
    Implausible,
}

impl core::fmt::Display for ImuError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ImuError::NotFound => f.write_str("no IMU found"),
            ImuError::Bus(e) => write!(f, "IMU bus: {e}"),
            ImuError::Implausible => f.write_str("implausible IMU reading"),
        }
    }
}

/// What the robot knows of its IMU: the balance runs only while it is [`ImuStatus::Ok`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ImuStatus {
    /// No sample since power-up, and nothing answered at the IMU's address
    /// ([`ImuError::NotFound`]) or the board layer hands in no readings: no IMU is fitted; open
    /// loop.
    Absent,
    /// Readings arrive; the attitude estimate is handed to the body.
    Ok,
    /// Readings stopped (the last error): open loop until they come back.
    Lost(ImuError),
}

impl ImuStatus {
    /// The status's name, as shown to people.
    pub const fn name(self) -> &'static str {
        match self {
            ImuStatus::Absent => "absent",
            ImuStatus::Ok => "ok",
            ImuStatus::Lost(_) => "lost",
        }
    }
}

/// Why the robot's processor (re)started, as its reset controller recorded it (i.MX RT1062:
/// `SRC_SRSR`; the virtual robot: [`ResetReason::PowerOn`], or [`ResetReason::Watchdog`] after
/// its simulated watchdog fired).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ResetReason {
    /// Power-on reset.
    PowerOn,
    /// The hardware watchdog fired: a control step stalled.
    Watchdog,
    /// A software reset request or a CPU lockup (a fault inside a fault handler).
    Lockup,
    /// The reset pin or the program button (the Teensy loader).
    Pin,
    /// The debugger (JTAG/SWD).
    Debugger,
    /// The temperature sensor (the chip overheated).
    Overheat,
    /// The reset controller recorded none of these.
    Unknown,
}

impl ResetReason {
    /// True when the reset answered a failure (the watchdog, a lockup, overheating): the robot
    /// then stays in its safe state until the host arms it.
    pub const fn is_failure(self) -> bool {
        matches!(
            self,
            ResetReason::Watchdog | ResetReason::Lockup | ResetReason::Overheat
        )
    }
}

impl core::fmt::Display for ResetReason {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            ResetReason::PowerOn => "power-on",
            ResetReason::Watchdog => "watchdog",
            ResetReason::Lockup => "lockup or software reset",
            ResetReason::Pin => "reset pin",
            ResetReason::Debugger => "debugger",
            ResetReason::Overheat => "overheat",
            ResetReason::Unknown => "unknown",
        })
    }
}

/// Something the robot reports unasked.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Event {
    /// The board is configured (outputs still off).
    Attached,
    /// Outputs on, servos driven to their home degrees.
    Home,
    /// The walking position is reached: commands are accepted from now on.
    Ready,
    /// No valid frame for the watchdog time (250 ms by default): walking stopped, the robot
    /// stands.
    Watchdog,
    /// A bus operation kept failing (after its retries, for
    /// the robot's consecutive-failure limit): outputs disabled (the output-enable pin at once,
    /// the board's registers as soon as it answers again).
    Fault(Fault),
    /// Disarmed on request: outputs disabled.
    Disarmed,
    /// Calibration began: the body is stopped, servos are moved one at a time.
    Calibrating,
    /// The robot application started, outputs off; why the processor reset. Its first report,
    /// before any answer or other event of control step 1.
    Boot(ResetReason),
    /// The body measured a fall: it stopped and is moving every servo to the safe crouch
    /// (`BodyState::Fallen`); it stands up again once upright with no motion commanded.
    Fall,
    /// The IMU gave no sample (the error) for a few control steps, or none is found: the
    /// balance is off, the robot runs open loop.
    ImuLost(ImuError),
    /// IMU samples arrive (again): the balance is on.
    ImuOk,
}

impl core::fmt::Display for Event {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Event::Attached => f.write_str("attached"),
            Event::Home => f.write_str("home"),
            Event::Ready => f.write_str("ready"),
            Event::Watchdog => f.write_str("watchdog: no command for too long, standing"),
            Event::Fault(fault) => write!(f, "fault: {fault}, outputs off"),
            Event::Disarmed => f.write_str("disarmed"),
            Event::Calibrating => f.write_str("calibrating"),
            Event::Boot(reason) => write!(f, "boot ({reason} reset), outputs off"),
            Event::Fall => f.write_str("fall: stopped, crouching"),
            Event::ImuLost(error) => write!(f, "IMU lost ({error}): balance off, open loop"),
            Event::ImuOk => f.write_str("IMU ok: balance on"),
        }
    }
}

/// Why a request was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Rejection {
    /// The command is outside the robot's limits.
    Command(CommandError),
    /// Motion commands and calibration wait until the robot is [`Phase::Ready`].
    NotReady,
    /// [`Action::Arm`] only leaves a safe state or calibration.
    NotSafe,
    /// [`SCHEDULE_LEN`] scheduled commands are already waiting.
    ScheduleFull,
    /// The servo degrees are not finite or outside the servo's range.
    ServoRange,
    /// [`Action::ResetBody`] needs the body standing still in the walking position.
    NotStanding,
}

impl core::fmt::Display for Rejection {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Rejection::Command(e) => e.fmt(f),
            Rejection::NotReady => f.write_str("not ready"),
            Rejection::NotSafe => f.write_str("not in a fault, disarmed or calibrating"),
            Rejection::ScheduleFull => f.write_str("too many scheduled commands"),
            Rejection::ServoRange => f.write_str("servo degrees outside the servo's range"),
            Rejection::NotStanding => f.write_str(
                "not standing still in the walking position (stand in the default posture first)",
            ),
        }
    }
}
