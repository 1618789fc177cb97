//! Messages for the link's tests: every variant of every message type, real telemetry from a
//! walking body, and helpers to encode and decode them.
//!
//! The `*_kind` functions match exhaustively (no `_` arm), so a new variant anywhere in the
//! messages fails to compile here until it is added to the lists below, and
//! [`assert_covers`] fails a test whose list misses one.
#![allow(dead_code, reason = "each test file uses part of this module")]

use quadwalk_core::{
    Body, BodyState, Command, CommandError, Gait, Input, Joint, LegId, Measurement, Mode,
    RobotConfig, Steering, SteeringError, TickOutput,
};
use quadwalk_link::{
    Action, BusCounters, BusError, BusOp, DecodeError, Decoder, Event, Fault, HostMessage,
    ImuError, ImuSample, ImuStatus, MAX_FRAME, Phase, Rejection, Report, Request, ResetReason,
    Telemetry, encode,
};
use serde::Serialize;
use serde::de::DeserializeOwned;

/// The control period of the walks, seconds.
pub const DT: f32 = 0.01;

// ---------------------------------------------------------------------------------------------
// Coverage
// ---------------------------------------------------------------------------------------------

/// Asserts that `kind` maps `items` onto every one of `0..n`.
pub fn assert_covers<T>(
    what: &str,
    items: impl IntoIterator<Item = T>,
    n: usize,
    kind: impl Fn(T) -> usize,
) {
    let mut seen = vec![false; n];
    for item in items {
        seen[kind(item)] = true;
    }
    let missing: Vec<usize> = (0..n).filter(|&i| !seen[i]).collect();
    assert!(
        missing.is_empty(),
        "{what}: variants {missing:?} never occur"
    );
}

pub const INPUTS: usize = 12;
pub fn input_kind(input: Input) -> usize {
    match input {
        Input::Forward => 0,
        Input::Left => 1,
        Input::Turn => 2,
        Input::Height => 3,
        Input::Roll => 4,
        Input::Pitch => 5,
        Input::Yaw => 6,
        Input::ShiftX => 7,
        Input::ShiftY => 8,
        Input::Speed => 9,
        Input::Ramp => 10,
        Input::Slew => 11,
    }
}

/// Every input with every error: `NotFinite(i)` is `i`, `OutOfRange(i)` is `INPUTS + i`.
pub const STEERING_ERRORS: usize = 2 * INPUTS;
pub fn steering_error_kind(e: SteeringError) -> usize {
    match e {
        SteeringError::NotFinite(i) => input_kind(i),
        SteeringError::OutOfRange(i) => INPUTS + input_kind(i),
    }
}

pub const COMMAND_ERRORS: usize = 3;
pub fn command_error_kind(e: CommandError) -> usize {
    match e {
        CommandError::Steering(_) => 0,
        CommandError::Gait => 1,
        CommandError::TimeStep => 2,
    }
}

pub const REJECTIONS: usize = 6;
pub fn rejection_kind(r: Rejection) -> usize {
    match r {
        Rejection::Command(_) => 0,
        Rejection::NotReady => 1,
        Rejection::NotSafe => 2,
        Rejection::ScheduleFull => 3,
        Rejection::ServoRange => 4,
        Rejection::NotStanding => 5,
    }
}

pub const FAULTS: usize = 4;
pub fn fault_kind(f: Fault) -> usize {
    match f.op {
        BusOp::Attach => 0,
        BusOp::Write => 1,
        BusOp::Enable => 2,
        BusOp::Disable => 3,
    }
}

pub const BUS_ERRORS: usize = 7;
pub fn bus_error_kind(e: BusError) -> usize {
    match e {
        BusError::Nack => 0,
        BusError::ArbitrationLoss => 1,
        BusError::Timeout => 2,
        BusError::StuckBus => 3,
        BusError::Bus => 4,
        BusError::OutputEnable => 5,
        BusError::Other => 6,
    }
}

pub const RESET_REASONS: usize = 7;
pub fn reset_reason_kind(r: ResetReason) -> usize {
    match r {
        ResetReason::PowerOn => 0,
        ResetReason::Watchdog => 1,
        ResetReason::Lockup => 2,
        ResetReason::Pin => 3,
        ResetReason::Debugger => 4,
        ResetReason::Overheat => 5,
        ResetReason::Unknown => 6,
    }
}

pub const EVENTS: usize = 11;
pub fn event_kind(e: Event) -> usize {
    match e {
        Event::Attached => 0,
        Event::Home => 1,
        Event::Ready => 2,
        Event::Watchdog => 3,
        Event::Fault(_) => 4,
        Event::Disarmed => 5,
        Event::Calibrating => 6,
        Event::Boot(_) => 7,
        Event::Fall => 8,
        Event::ImuLost(_) => 9,
        Event::ImuOk => 10,
    }
}

pub const PHASES: usize = 8;
pub fn phase_kind(p: Phase) -> usize {
    match p {
        Phase::Detached => 0,
        Phase::Attached => 1,
        Phase::Homing => 2,
        Phase::ToWalkingPosition => 3,
        Phase::Ready => 4,
        Phase::Calibrating => 5,
        Phase::Fault(_) => 6,
        Phase::Disarmed => 7,
    }
}

pub const GAITS: usize = 7;
pub fn gait_kind(g: Gait) -> usize {
    usize::from(g.kind())
}

pub const MODES: usize = 3;
pub fn mode_kind(m: Mode) -> usize {
    match m {
        Mode::Walk => 0,
        Mode::Stand => 1,
        Mode::Home => 2,
    }
}

pub const BODY_STATES: usize = 7;
pub fn body_state_kind(s: BodyState) -> usize {
    usize::from(s.kind())
}

pub const ACTIONS: usize = 3;
pub fn action_kind(a: Action) -> usize {
    match a {
        Action::Disarm => 0,
        Action::Arm => 1,
        Action::ResetBody => 2,
    }
}

pub const REQUESTS: usize = 5;
pub fn request_kind(r: &Request) -> usize {
    match r {
        Request::Ping { .. } => 0,
        Request::Command { .. } => 1,
        Request::Action(_) => 2,
        Request::Telemetry { .. } => 3,
        Request::ServoMove { .. } => 4,
    }
}

pub const REPORTS: usize = 5;
pub fn report_kind(r: &Report) -> usize {
    match r {
        Report::Ack { .. } => 0,
        Report::Rejected { .. } => 1,
        Report::Pong { .. } => 2,
        Report::Event { .. } => 3,
        Report::Telemetry(_) => 4,
    }
}

// ---------------------------------------------------------------------------------------------
// Every variant
// ---------------------------------------------------------------------------------------------

pub const ALL_INPUTS: [Input; INPUTS] = Input::ALL;

pub const ALL_BUS_OPS: [BusOp; FAULTS] =
    [BusOp::Attach, BusOp::Write, BusOp::Enable, BusOp::Disable];

pub const ALL_BUS_ERRORS: [BusError; BUS_ERRORS] = [
    BusError::Nack,
    BusError::ArbitrationLoss,
    BusError::Timeout,
    BusError::StuckBus,
    BusError::Bus,
    BusError::OutputEnable,
    BusError::Other,
];

pub const ALL_RESET_REASONS: [ResetReason; RESET_REASONS] = [
    ResetReason::PowerOn,
    ResetReason::Watchdog,
    ResetReason::Lockup,
    ResetReason::Pin,
    ResetReason::Debugger,
    ResetReason::Overheat,
    ResetReason::Unknown,
];

/// Every operation with every error.
pub fn all_faults() -> Vec<Fault> {
    ALL_BUS_OPS
        .iter()
        .flat_map(|&op| ALL_BUS_ERRORS.map(|cause| Fault { op, cause }))
        .collect()
}

pub const ALL_MODES: [Mode; MODES] = [Mode::Walk, Mode::Stand, Mode::Home];

pub const ALL_ACTIONS: [Action; ACTIONS] = [Action::Disarm, Action::Arm, Action::ResetBody];

/// A custom gait (valid: every offset in `[0, 1)`).
pub const CUSTOM: Gait = Gait::Custom([0.0, 0.35, 0.6, 0.85]);

/// The six named gaits and a custom one.
pub fn all_gaits() -> Vec<Gait> {
    let mut gaits = Gait::NAMED.to_vec();
    gaits.push(CUSTOM);
    gaits
}

pub fn all_steering_errors() -> Vec<SteeringError> {
    ALL_INPUTS
        .iter()
        .flat_map(|&i| [SteeringError::NotFinite(i), SteeringError::OutOfRange(i)])
        .collect()
}

pub fn all_command_errors() -> Vec<CommandError> {
    let mut errors: Vec<CommandError> = all_steering_errors()
        .into_iter()
        .map(CommandError::Steering)
        .collect();
    errors.extend([CommandError::Gait, CommandError::TimeStep]);
    errors
}

pub fn all_rejections() -> Vec<Rejection> {
    let mut rejections: Vec<Rejection> = all_command_errors()
        .into_iter()
        .map(Rejection::Command)
        .collect();
    rejections.extend([
        Rejection::NotReady,
        Rejection::NotSafe,
        Rejection::ScheduleFull,
        Rejection::ServoRange,
        Rejection::NotStanding,
    ]);
    rejections
}

pub fn all_events() -> Vec<Event> {
    let mut events = vec![
        Event::Attached,
        Event::Home,
        Event::Ready,
        Event::Watchdog,
        Event::Disarmed,
        Event::Calibrating,
    ];
    events.extend(all_faults().into_iter().map(Event::Fault));
    events.extend(ALL_RESET_REASONS.map(Event::Boot));
    events.extend([Event::Fall, Event::ImuOk]);
    events.extend(all_imu_statuses().into_iter().filter_map(|s| match s {
        ImuStatus::Lost(e) => Some(Event::ImuLost(e)),
        _ => None,
    }));
    events
}

pub fn all_phases() -> Vec<Phase> {
    let mut phases = vec![
        Phase::Detached,
        Phase::Attached,
        Phase::Homing,
        Phase::ToWalkingPosition,
        Phase::Ready,
        Phase::Calibrating,
        Phase::Disarmed,
    ];
    phases.extend(all_faults().into_iter().map(Phase::Fault));
    phases
}

/// Walking steering: every field away from its default, so each has distinct bytes.
pub fn busy_steering() -> Steering {
    Steering {
        forward: 0.75,
        left: -0.25,
        turn: 0.5,
        height: -0.125,
        roll: 0.0625,
        pitch: -0.0625,
        yaw: 0.1,
        shift_x: 0.2,
        shift_y: -0.2,
        speed_mps: 0.15,
        ramp: 0.3,
        slew_per_s: 2.5,
    }
}

/// Every gait in every mode, and the standing command.
pub fn all_commands() -> Vec<Command> {
    let mut commands = vec![Command::STAND];
    for gait in all_gaits() {
        for mode in ALL_MODES {
            commands.push(Command {
                steering: busy_steering(),
                gait,
                mode,
            });
        }
    }
    commands
}

/// Every request variant, each with several values.
pub fn all_requests() -> Vec<Request> {
    let mut requests = vec![
        Request::Ping { host_time_us: 0 },
        Request::Ping {
            host_time_us: 1_234_567_890,
        },
        Request::Ping {
            host_time_us: u64::MAX,
        },
    ];
    for (i, command) in all_commands().into_iter().enumerate() {
        requests.push(Request::Command {
            command,
            at_step: None,
        });
        requests.push(Request::Command {
            command,
            at_step: Some(if i % 2 == 0 { 100 + i as u64 } else { u64::MAX }),
        });
    }
    requests.extend(ALL_ACTIONS.map(Request::Action));
    requests.extend([0, 1, 10, u16::MAX].map(|every| Request::Telemetry { every }));
    for leg in LegId::ALL {
        for joint in Joint::ALL {
            requests.push(Request::ServoMove {
                leg,
                joint,
                servo_deg: 90.0 + 10.0 * leg.index() as f32 - 3.5 * joint.index() as f32,
            });
        }
    }
    requests
}

/// Every request, with varied sequence numbers.
pub fn all_host_messages() -> Vec<HostMessage> {
    all_requests()
        .into_iter()
        .enumerate()
        .map(|(i, request)| HostMessage {
            seq: match i % 3 {
                0 => i as u32,
                1 => 70_000 + i as u32,
                _ => u32::MAX - i as u32,
            },
            request,
        })
        .collect()
}

/// Bus counters, each distinct, from `base`.
pub fn counters(base: u32) -> BusCounters {
    BusCounters {
        nack: base,
        arbitration_loss: base.wrapping_add(1),
        timeout: base.wrapping_add(2),
        stuck_bus: base.wrapping_add(3),
        other: base.wrapping_add(4),
        retries: base.wrapping_add(5),
        failed_steps: base.wrapping_add(6),
        faults: base.wrapping_add(7),
    }
}

/// One control step's telemetry.
pub fn telemetry(step: u64, phase: Phase, mode: Mode, tick: TickOutput) -> Report {
    Report::Telemetry(Telemetry {
        step,
        time_us: step * 10_000,
        phase,
        mode,
        rejected_frames: (step % 7) as u32,
        overruns: (step % 3) as u32,
        reset: ALL_RESET_REASONS[(step % RESET_REASONS as u64) as usize],
        bus: counters(step as u32),
        imu: imu_sample(step),
        imu_status: all_imu_statuses()[(step % 5) as usize],
        tick,
    })
}

/// A sample every other step (none on odd steps), its values from `step`.
pub fn imu_sample(step: u64) -> Option<ImuSample> {
    let v = step as f32 * 0.001;
    step.is_multiple_of(2).then_some(ImuSample {
        gyro_rad_s: [v, -v, 2.0 * v],
        accel_m_s2: [0.1 * v, -0.2, 9.80665],
    })
}

/// Every IMU status, each IMU error once.
pub fn all_imu_statuses() -> [ImuStatus; 5] {
    [
        ImuStatus::Absent,
        ImuStatus::Ok,
        ImuStatus::Lost(ImuError::NotFound),
        ImuStatus::Lost(ImuError::Bus(BusError::Timeout)),
        ImuStatus::Lost(ImuError::Implausible),
    ]
}

/// Every report variant: each rejection, each event, telemetry in every phase and mode, and
/// telemetry of every tick in `ticks`.
pub fn all_reports(ticks: &[TickOutput]) -> Vec<Report> {
    let mut reports = vec![
        Report::Ack { seq: 0, step: 0 },
        Report::Ack {
            seq: u32::MAX,
            step: u64::MAX,
        },
        Report::Pong {
            seq: 5,
            host_time_us: 1_000_000,
            robot_time_us: 2_500_000,
        },
        Report::Pong {
            seq: u32::MAX,
            host_time_us: u64::MAX,
            robot_time_us: u64::MAX,
        },
    ];
    for (i, reason) in all_rejections().into_iter().enumerate() {
        reports.push(Report::Rejected {
            seq: i as u32 * 1000,
            reason,
        });
    }
    for (i, event) in all_events().into_iter().enumerate() {
        reports.push(Report::Event {
            step: i as u64 * 333,
            event,
        });
    }
    let phases = all_phases();
    for (i, &phase) in phases.iter().enumerate() {
        for (j, &mode) in ALL_MODES.iter().enumerate() {
            let tick = ticks[(i * ALL_MODES.len() + j) * 37 % ticks.len()];
            reports.push(telemetry(tick.tick, phase, mode, tick));
        }
    }
    for tick in ticks {
        reports.push(telemetry(tick.tick, Phase::Ready, Mode::Walk, *tick));
    }
    reports
}

// ---------------------------------------------------------------------------------------------
// A walking body
// ---------------------------------------------------------------------------------------------

fn command(steering: Steering, gait: Gait, mode: Mode) -> Command {
    Command {
        steering,
        gait,
        mode,
    }
}

/// The seed robot through every body state, every gait (custom included), turning, posing,
/// homing, and three rejected inputs (so some outputs carry an `error`): every output.
pub fn walk_ticks() -> Vec<TickOutput> {
    let mut body = Body::new(RobotConfig::SEED).expect("the seed robot is valid");
    let walk = Steering {
        forward: 0.8,
        turn: 0.3,
        ..Steering::STAND
    };
    let mut script: Vec<(usize, Command, f32)> = vec![(20, Command::STAND, DT)];
    for gait in all_gaits() {
        script.push((150, command(walk, gait, Mode::Walk), DT));
        script.push((60, command(walk, gait, Mode::Stand), DT));
    }
    script.extend([
        (150, command(busy_steering(), Gait::Trot, Mode::Walk), DT),
        (200, command(Steering::STAND, Gait::Walk, Mode::Home), DT),
        (
            1,
            command(
                Steering {
                    forward: f32::INFINITY,
                    ..walk
                },
                Gait::Walk,
                Mode::Walk,
            ),
            DT,
        ),
        (1, command(walk, Gait::Walk, Mode::Walk), 0.0),
        (
            1,
            command(walk, Gait::Custom([1.5, 0.0, 0.5, 0.5]), Mode::Walk),
            DT,
        ),
        (200, command(walk, Gait::Walk, Mode::Walk), DT),
    ]);
    let mut ticks = Vec::new();
    for (n, command, dt) in script {
        for _ in 0..n {
            ticks.push(body.tick(dt, &command));
        }
    }
    // With a measured attitude: walking up a slope (levelling), then a fall.
    let walking = command(walk, Gait::Walk, Mode::Walk);
    for (n, roll_rad, pitch_rad) in [(100, 0.02, 0.1), (60, 0.6, 0.1)] {
        let m = Measurement {
            roll_rad,
            pitch_rad,
            ..Measurement::default()
        };
        for _ in 0..n {
            ticks.push(body.tick_measured(DT, &walking, Some(&m)));
        }
    }
    ticks
}

// ---------------------------------------------------------------------------------------------
// Encoding
// ---------------------------------------------------------------------------------------------

/// The frame of `message`, delimiter included.
pub fn frame_of<M: Serialize>(message: &M) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME];
    encode(message, &mut buf)
        .expect("every message fits a frame")
        .to_vec()
}

/// Everything `bytes` decode to, fed at once to a fresh decoder.
pub fn decode_all<M: DeserializeOwned>(bytes: &[u8]) -> Vec<Result<M, DecodeError>> {
    let mut decoder = Decoder::<M>::new();
    let mut out = Vec::new();
    decoder.feed(bytes, |m| out.push(m));
    out
}

/// Hex of `bytes`, two lowercase digits a byte.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}
