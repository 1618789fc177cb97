//! The robot application on mock buses, spoken to in `quadwalk-link` frames: exact PCA9685
//! transactions, the boot order, every request's answer, scheduled commands, the watchdog,
//! garbage on the line, calibration, the safe state, and the robot's ticks against a body
//! ticked by hand.
// The fixtures below are test code too: a failing unwrap is a failing test.
#![allow(clippy::unwrap_used)]

use embedded_hal::i2c::ErrorKind;
use embedded_hal_mock::eh1::digital::{Mock as PinMock, State, Transaction as Pin};
use embedded_hal_mock::eh1::i2c::{Mock as I2cMock, Transaction as I2c};
use quadwalk_core::{
    Body, BodyState, Command, CommandError, Gait, Input, Joint, JointCommand, LegId, Mode,
    RobotConfig, Steering, SteeringError, TickOutput,
};
use quadwalk_link::{Action, HostMessage, MAX_FRAME, Report, Request, SCHEDULE_LEN, encode};
use quadwalk_robot::{
    BusError, BusOp, ClassifyError, Event, Fault, Instant, Pca9685Bus, Phase, Rejection,
    ResetReason, Robot, ServoBus, Settings, Transmit,
};

const CONFIG: RobotConfig = RobotConfig::SEED;
const PERIOD_MS: u64 = 10;
const DT: f32 = 0.01;

// ---------------------------------------------------------------------------------------------
// Fixtures

/// What a [`Recorder`] saw.
#[derive(Clone, Debug, PartialEq)]
enum Op {
    Attach(u8),
    Write([u16; 12]),
    Enable,
    Disable,
}

/// A [`Recorder`]'s failure.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Failed(BusError);

impl ClassifyError for Failed {
    fn bus_error(&self) -> BusError {
        self.0
    }
}

/// A [`ServoBus`] that records every call and can be told to fail them: every call fails
/// with `fail` while it is set, every enable with `fail_enable`, the next `fail_next` calls
/// with `Nack`.
#[derive(Default)]
struct Recorder {
    ops: Vec<Op>,
    fail: Option<BusError>,
    fail_enable: Option<BusError>,
    fail_next: usize,
    /// Calls that failed.
    failed: usize,
}

impl Recorder {
    fn call(&mut self, op: Op) -> Result<(), Failed> {
        let error = self.fail.or_else(|| {
            (self.fail_next > 0).then(|| {
                self.fail_next -= 1;
                BusError::Nack
            })
        });
        match error {
            Some(e) => {
                self.failed += 1;
                Err(Failed(e))
            }
            None => {
                self.ops.push(op);
                Ok(())
            }
        }
    }
}

impl ServoBus for Recorder {
    type Error = Failed;
    fn attach(&mut self, prescale: u8) -> Result<(), Self::Error> {
        self.call(Op::Attach(prescale))
    }
    fn write_pulses(&mut self, joints: &[[JointCommand; 3]; 4]) -> Result<(), Self::Error> {
        self.call(Op::Write(pulses(joints)))
    }
    fn enable_outputs(&mut self) -> Result<(), Self::Error> {
        match self.fail_enable {
            Some(e) => {
                self.failed += 1;
                Err(Failed(e))
            }
            None => self.call(Op::Enable),
        }
    }
    fn disable_outputs(&mut self) -> Result<(), Self::Error> {
        self.call(Op::Disable)
    }
}

impl Recorder {
    fn writes(&self) -> Vec<[u16; 12]> {
        self.ops
            .iter()
            .filter_map(|op| match op {
                Op::Write(p) => Some(*p),
                _ => None,
            })
            .collect()
    }
}

/// A [`Transmit`] that decodes every frame it is given back into a [`Report`], optionally
/// refusing frames beyond `capacity` bytes in all.
#[derive(Default)]
struct Wire {
    reports: Vec<Report>,
    capacity: Option<usize>,
    bytes: usize,
}

impl Transmit for Wire {
    fn send(&mut self, frame: &[u8]) -> bool {
        if let Some(capacity) = self.capacity
            && self.bytes + frame.len() > capacity
        {
            return false;
        }
        self.bytes += frame.len();
        assert!(frame.len() <= MAX_FRAME);
        let (&delimiter, body) = frame.split_last().unwrap();
        assert_eq!(delimiter, 0, "a frame ends in its delimiter");
        assert!(!body.contains(&0), "no delimiter inside a frame");
        self.reports.push(quadwalk_link::decode(body).unwrap());
        true
    }
}

fn pulses(joints: &[[JointCommand; 3]; 4]) -> [u16; 12] {
    let mut out = [0; 12];
    for (o, j) in out.iter_mut().zip(joints.iter().flatten()) {
        *o = j.pulse_ticks;
    }
    out
}

fn at(ms: u64) -> Instant {
    Instant::from_millis(ms)
}

fn frame(seq: u32, request: Request) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME];
    encode(&HostMessage { seq, request }, &mut buf)
        .unwrap()
        .to_vec()
}

fn walk(forward: f32, turn: f32) -> Command {
    Command::walk(forward, turn)
}

fn stand() -> Command {
    Command {
        mode: Mode::Stand,
        ..Command::STAND
    }
}

fn home_command() -> Command {
    Command {
        mode: Mode::Home,
        ..Command::STAND
    }
}

fn now_command(command: Command) -> Request {
    Request::Command {
        command,
        at_step: None,
    }
}

/// A robot and a clock stepping it at 100 Hz, keeping everything it sends.
struct Rig<B: ServoBus> {
    robot: Robot<B>,
    now_ms: u64,
    seq: u32,
    wire: Wire,
}

impl<B: ServoBus> Rig<B> {
    fn new(bus: B) -> Self {
        Rig::with_settings(
            bus,
            Settings {
                telemetry_every: 0,
                ..Settings::DEFAULT
            },
        )
    }

    fn with_settings(bus: B, settings: Settings) -> Self {
        Rig {
            robot: Robot::new(bus, CONFIG, settings).unwrap(),
            now_ms: 0,
            seq: 0,
            wire: Wire::default(),
        }
    }

    /// One control step, one period after the previous one.
    fn step(&mut self) -> Option<Event> {
        self.now_ms += PERIOD_MS;
        self.robot.step(at(self.now_ms), &mut self.wire)
    }

    /// Sends one request now; returns the reports it caused (its answer last).
    fn send(&mut self, request: Request) -> Vec<Report> {
        self.seq += 1;
        self.send_bytes(&frame(self.seq, request))
    }

    /// Sends one request now and returns its answer, checking the sequence number.
    fn ask(&mut self, request: Request) -> Answer {
        let reports = self.send(request);
        match reports.last() {
            Some(Report::Ack { seq, step }) if *seq == self.seq => Answer::Ack(*step),
            Some(Report::Rejected { seq, reason }) if *seq == self.seq => Answer::Rejected(*reason),
            other => panic!("no answer to {request:?}: {other:?}"),
        }
    }

    /// Feeds raw bytes now; returns the reports they caused.
    fn send_bytes(&mut self, bytes: &[u8]) -> Vec<Report> {
        let from = self.wire.reports.len();
        self.robot.receive(at(self.now_ms), bytes, &mut self.wire);
        self.wire.reports[from..].to_vec()
    }

    /// Arms (after a fault, a disarm or calibration) and checks that the whole boot runs again,
    /// from attach to ready.
    fn rearm(&mut self) {
        assert!(matches!(
            self.ask(Request::Action(Action::Arm)),
            Answer::Ack(_)
        ));
        assert_eq!(self.robot.phase(), Phase::Detached);
        let events = self.step_until(Event::Ready);
        assert_eq!(events, [Event::Attached, Event::Home, Event::Ready]);
    }

    /// Steps until `event` (within 10 s), returning the events seen on the way.
    fn step_until(&mut self, event: Event) -> Vec<Event> {
        let mut seen = Vec::new();
        for _ in 0..1_000 {
            if let Some(e) = self.step() {
                seen.push(e);
                if e == event {
                    return seen;
                }
            }
        }
        panic!("no {event:?} within 10 s; saw {seen:?}");
    }

    /// The events sent after the boot event (checked: step 1, reason unknown).
    fn events(&self) -> Vec<(u64, Event)> {
        let mut events = self.wire.reports.iter().filter_map(|r| match r {
            Report::Event { step, event } => Some((*step, *event)),
            _ => None,
        });
        assert_eq!(
            events.next(),
            Some((1, Event::Boot(ResetReason::Unknown))),
            "the boot event comes first"
        );
        events.collect()
    }

    fn telemetry(&self) -> Vec<quadwalk_link::Telemetry> {
        self.wire
            .reports
            .iter()
            .filter_map(|r| match r {
                Report::Telemetry(t) => Some(*t),
                _ => None,
            })
            .collect()
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Answer {
    Ack(u64),
    Rejected(Rejection),
}

fn ready_rig() -> Rig<Recorder> {
    let mut rig = Rig::new(Recorder::default());
    rig.step_until(Event::Ready);
    rig
}

/// The PCA9685 burst the robot must send for `joints`: LED0_ON_L, then ON = 0 and
/// OFF = pulse for channels 0..=11, little-endian.
fn expected_burst(joints: &[[JointCommand; 3]; 4]) -> Vec<u8> {
    let mut bytes = vec![0x06];
    let mut by_channel = [0u16; 12];
    for j in joints.iter().flatten() {
        by_channel[usize::from(j.channel)] = j.pulse_ticks;
    }
    for ticks in by_channel {
        bytes.extend_from_slice(&[0x00, 0x00, (ticks & 0xFF) as u8, (ticks >> 8) as u8]);
    }
    bytes
}

/// A small seeded generator (xorshift64*): the same bytes on every run.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    fn bytes(&mut self, n: usize) -> Vec<u8> {
        (0..n).map(|_| self.next() as u8).collect()
    }
}

/// The gait cycle the body walks `steering` with, seconds: stride over cadence, the cadence
/// never below a tenth of the maximum speed (`quadwalk_core::body`, `Body::tick`).
fn cycle_s(config: &RobotConfig, steering: &Steering) -> f32 {
    let cadence = steering.speed_mps.max(0.1 * config.gait.max_speed_mps);
    config.gait.stride_m / cadence
}

// ---------------------------------------------------------------------------------------------
// Exact I2C transactions

#[test]
fn start_up_writes_the_exact_pca9685_sequence_then_the_home_burst() {
    let mut i2c = I2cMock::new(&[
        I2c::write(0x40, vec![0x00, 0x10]), // MODE1: sleep
        I2c::write(0x40, vec![0xFE, 0x65]), // PRE_SCALE: 101 → 59.8 Hz at 25 MHz
        I2c::write(0x40, vec![0x00, 0x20]), // MODE1: wake, auto-increment
        I2c::write(0x40, vec![0x01, 0x04]), // MODE2: totem-pole
    ]);
    let mut oe = PinMock::new(&[Pin::set(State::High)]);
    let mut rig = Rig::new(Pca9685Bus::new(i2c.clone(), oe.clone()));
    assert_eq!(rig.step(), Some(Event::Attached));
    assert_eq!(rig.robot.phase(), Phase::Attached);

    // The home pulses, from the calibration alone: command_degrees(home_deg).
    let mut home = [[JointCommand::default(); 3]; 4];
    for leg in LegId::ALL {
        for joint in Joint::ALL {
            let servo = CONFIG.servo(leg, joint);
            home[leg.index()][joint.index()] = servo.command_degrees(servo.home_deg);
        }
    }
    // …which is what a twin body at home sends on its first tick.
    let mut twin = Body::at_home(CONFIG).unwrap();
    assert_eq!(
        pulses(&twin.tick(DT, &home_command()).joints),
        pulses(&home)
    );
    let burst = expected_burst(&home);
    assert_eq!(burst.len(), 1 + 12 * 4);

    i2c.update_expectations(&[
        I2c::write(0x40, burst),            // the first pulses: home
        I2c::write(0x40, vec![0x00, 0xA0]), // MODE1: restart + auto-increment
    ]);
    oe.update_expectations(&[Pin::set(State::Low)]); // outputs on, after the pulses
    assert_eq!(rig.step(), Some(Event::Home));
    assert_eq!(rig.robot.phase(), Phase::Homing);
    i2c.done();
    oe.done();
}

#[test]
fn one_control_tick_is_one_auto_increment_burst() {
    let mut i2c = I2cMock::new(&[]);
    let mut oe = PinMock::new(&[]);
    let mut twin = Body::at_home(CONFIG).unwrap();
    let mut rig = Rig::new(Pca9685Bus::new(i2c.clone(), oe.clone()));
    // Boot up to holding home, on exact expectations.
    i2c.update_expectations(&[
        I2c::write(0x40, vec![0x00, 0x10]),
        I2c::write(0x40, vec![0xFE, 0x65]),
        I2c::write(0x40, vec![0x00, 0x20]),
        I2c::write(0x40, vec![0x01, 0x04]),
    ]);
    oe.update_expectations(&[Pin::set(State::High)]);
    rig.step();
    let first = twin.tick(DT, &home_command());
    i2c.update_expectations(&[
        I2c::write(0x40, expected_burst(&first.joints)),
        I2c::write(0x40, vec![0x00, 0xA0]),
    ]);
    oe.update_expectations(&[Pin::set(State::Low)]);
    rig.step();
    // Every further tick: exactly one write, the burst, and nothing else.
    for _ in 0..5 {
        let next = twin.tick(DT, &home_command());
        i2c.update_expectations(&[I2c::write(0x40, expected_burst(&next.joints))]);
        oe.update_expectations(&[]);
        assert_eq!(rig.step(), None);
        assert_eq!(pulses(rig.robot.joints()), pulses(&next.joints));
    }
    i2c.done();
    oe.done();
}

/// No retries, the fault state at the first failed step: the exact transactions of a fault.
fn strict() -> Settings {
    Settings {
        telemetry_every: 0,
        bus_retries: 0,
        fault_after: 1,
        ..Settings::DEFAULT
    }
}

#[test]
fn an_i2c_error_at_start_up_disables_the_outputs() {
    let mut i2c = I2cMock::new(&[
        I2c::write(0x40, vec![0x00, 0x10]).with_error(ErrorKind::Other),
        // Safe state: all channels full off, then sleep.
        I2c::write(0x40, vec![0xFD, 0x10]),
        I2c::write(0x40, vec![0x00, 0x30]),
    ]);
    let mut oe = PinMock::new(&[Pin::set(State::High), Pin::set(State::High)]);
    let mut rig = Rig::with_settings(Pca9685Bus::new(i2c.clone(), oe.clone()), strict());
    let fault = Fault {
        op: BusOp::Attach,
        cause: BusError::Other,
    };
    assert_eq!(rig.step(), Some(Event::Fault(fault)));
    assert_eq!(rig.robot.phase(), Phase::Fault(fault));
    assert!(rig.robot.phase().is_safe());
    assert_eq!(rig.events(), [(1, Event::Fault(fault))]);
    assert!(!rig.robot.outputs_off_pending());
    // Nothing more goes on the bus (the mocks would panic on an unexpected transaction).
    for _ in 0..10 {
        assert_eq!(rig.step(), None);
    }
    assert_eq!(
        rig.ask(now_command(walk(1.0, 0.0))),
        Answer::Rejected(Rejection::NotReady)
    );
    i2c.done();
    oe.done();
}

#[test]
fn an_i2c_error_on_a_tick_disables_the_outputs() {
    let mut i2c = I2cMock::new(&[
        I2c::write(0x40, vec![0x00, 0x10]),
        I2c::write(0x40, vec![0xFE, 0x65]),
        I2c::write(0x40, vec![0x00, 0x20]),
        I2c::write(0x40, vec![0x01, 0x04]),
    ]);
    let mut oe = PinMock::new(&[Pin::set(State::High)]);
    let mut rig = Rig::with_settings(Pca9685Bus::new(i2c.clone(), oe.clone()), strict());
    rig.step();
    let mut twin = Body::at_home(CONFIG).unwrap();
    let home = twin.tick(DT, &home_command());
    i2c.update_expectations(&[
        I2c::write(0x40, expected_burst(&home.joints)).with_error(ErrorKind::ArbitrationLoss),
        I2c::write(0x40, vec![0xFD, 0x10]),
        I2c::write(0x40, vec![0x00, 0x30]),
    ]);
    oe.update_expectations(&[Pin::set(State::High)]);
    let fault = Fault {
        op: BusOp::Write,
        cause: BusError::ArbitrationLoss,
    };
    assert_eq!(rig.step(), Some(Event::Fault(fault)));
    assert_eq!(rig.robot.phase(), Phase::Fault(fault));
    assert_eq!(rig.robot.bus_counters().arbitration_loss, 1);
    assert!(matches!(
        rig.robot.last_error(),
        Some(quadwalk_robot::Pca9685Error::I2c(
            ErrorKind::ArbitrationLoss
        ))
    ));
    i2c.done();
    oe.done();
}

// ---------------------------------------------------------------------------------------------
// Boot order

#[test]
fn boot_attaches_homes_moves_to_the_walking_position_then_accepts_commands() {
    let mut rig = Rig::new(Recorder::default());
    assert_eq!(
        rig.ask(now_command(walk(1.0, 0.0))),
        Answer::Rejected(Rejection::NotReady)
    );
    let events = rig.step_until(Event::Ready);
    assert_eq!(events, [Event::Attached, Event::Home, Event::Ready]);
    assert_eq!(rig.robot.phase(), Phase::Ready);
    assert_eq!(rig.robot.body().state(), BodyState::Standing);
    // The events carry the steps they happened at.
    let ready_step = rig.robot.steps();
    assert_eq!(
        rig.events(),
        [
            (1, Event::Attached),
            (2, Event::Home),
            (ready_step, Event::Ready)
        ]
    );

    let ops = &rig.robot.bus().ops;
    assert_eq!(ops[0], Op::Attach(CONFIG.pca9685.prescale()));
    assert!(
        matches!(ops[1], Op::Write(_)),
        "pulses before the outputs go on"
    );
    assert_eq!(ops[2], Op::Enable);
    assert!(ops[3..].iter().all(|op| matches!(op, Op::Write(_))));
    // One write per step from the home step on.
    assert_eq!(ops.len() as u64, 1 + 1 + (rig.robot.steps() - 1));

    // Home is held for home_hold_ms (100 ticks) before the timed move starts.
    let writes = rig.robot.bus().writes();
    let held = writes.iter().take_while(|p| **p == writes[0]).count();
    assert!((100..=102).contains(&held), "home held for {held} ticks");
    // The move ends in the walking position: a new standing body's pulses.
    let standing = Body::new(CONFIG).unwrap().tick(DT, &Command::STAND);
    assert_eq!(*writes.last().unwrap(), pulses(&standing.joints));

    assert_eq!(
        rig.ask(now_command(walk(1.0, 0.0))),
        Answer::Ack(ready_step + 1)
    );
    assert_eq!(rig.robot.command().mode, Mode::Walk);
}

#[test]
fn the_oscillator_gets_500_us_before_the_first_pulses() {
    let mut robot = Robot::new(Recorder::default(), CONFIG, Settings::DEFAULT).unwrap();
    let mut wire = Wire::default();
    assert_eq!(
        robot.step(Instant::from_micros(1_000), &mut wire),
        Some(Event::Attached)
    );
    assert_eq!(robot.step(Instant::from_micros(1_499), &mut wire), None);
    assert_eq!(robot.bus().ops.len(), 1);
    assert_eq!(
        robot.step(Instant::from_micros(1_500), &mut wire),
        Some(Event::Home)
    );
}

// ---------------------------------------------------------------------------------------------
// Every request's answer

#[test]
fn ping_is_answered_with_both_clocks() {
    let mut rig = Rig::new(Recorder::default());
    rig.now_ms = 1_234;
    let reports = rig.send(Request::Ping {
        host_time_us: 987_654_321,
    });
    // Before the first step: the boot event goes out first.
    assert_eq!(
        reports,
        [
            Report::Event {
                step: 1,
                event: Event::Boot(ResetReason::Unknown)
            },
            Report::Pong {
                seq: 1,
                host_time_us: 987_654_321,
                robot_time_us: 1_234_000,
            }
        ]
    );
}

#[test]
fn a_command_is_acknowledged_with_the_step_that_runs_it() {
    let mut rig = ready_rig();
    let next = rig.robot.steps() + 1;
    let trot = Command {
        gait: Gait::Trot,
        ..walk(0.5, 0.2)
    };
    assert_eq!(rig.ask(now_command(trot)), Answer::Ack(next));
    assert_eq!(*rig.robot.command(), trot);
    rig.step();
    assert_eq!(rig.robot.body().command(), &trot, "step {next} ran it");
}

#[test]
fn invalid_commands_are_rejected_and_change_nothing() {
    let mut rig = ready_rig();
    assert!(matches!(
        rig.ask(now_command(walk(0.5, 0.0))),
        Answer::Ack(_)
    ));
    let before = *rig.robot.command();
    let scheduled = rig.robot.scheduled();
    let mut fast = walk(1.0, 0.0);
    fast.steering.speed_mps = 9.0;
    let mut nan = walk(1.0, 0.0);
    nan.steering.turn = f32::NAN;
    let bad_gait = Command {
        gait: Gait::Custom([0.0, 1.5, 0.0, 0.0]),
        ..walk(1.0, 0.0)
    };
    for (command, reason) in [
        (
            walk(2.0, 0.0),
            CommandError::Steering(SteeringError::OutOfRange(Input::Forward)),
        ),
        (
            fast,
            CommandError::Steering(SteeringError::OutOfRange(Input::Speed)),
        ),
        (
            nan,
            CommandError::Steering(SteeringError::NotFinite(Input::Turn)),
        ),
        (bad_gait, CommandError::Gait),
    ] {
        for at_step in [None, Some(rig.robot.steps() + 50)] {
            assert_eq!(
                rig.ask(Request::Command { command, at_step }),
                Answer::Rejected(Rejection::Command(reason)),
                "{command:?}"
            );
            assert_eq!(*rig.robot.command(), before);
            assert_eq!(rig.robot.scheduled(), scheduled);
        }
    }
    assert_eq!(
        rig.ask(Request::Action(Action::Arm)),
        Answer::Rejected(Rejection::NotSafe)
    );
    assert_eq!(rig.robot.phase(), Phase::Ready);
    assert_eq!(*rig.robot.command(), before);
}

#[test]
fn telemetry_reports_every_step_by_default_and_at_the_asked_rate() {
    assert_eq!(Settings::DEFAULT.telemetry_every, 1);
    let mut rig = Rig::with_settings(Recorder::default(), Settings::DEFAULT);
    rig.step_until(Event::Ready);
    let telemetry = rig.telemetry();
    assert_eq!(telemetry.len() as u64, rig.robot.steps(), "one per step");
    for (i, t) in telemetry.iter().enumerate() {
        assert_eq!(t.step, i as u64 + 1);
        assert_eq!(t.time_us, (i as u64 + 1) * 10_000);
    }
    assert_eq!(telemetry[0].phase, Phase::Attached);
    assert_eq!(telemetry[0].tick.tick, 0, "the body has not ticked yet");
    assert_eq!(telemetry[1].phase, Phase::Homing);
    assert_eq!(telemetry[1].tick.tick, 1);
    let last = telemetry.last().unwrap();
    assert_eq!(last.phase, Phase::Ready);
    assert_eq!(last.mode, Mode::Stand);
    assert_eq!(last.tick.state, BodyState::Standing);
    assert_eq!(pulses(&last.tick.joints), pulses(rig.robot.joints()));
    assert_eq!(
        rig.robot.bus().writes().last().unwrap(),
        &pulses(&last.tick.joints),
        "the joints reported are the pulses written"
    );
    assert_eq!(last.tick, *rig.robot.last_tick());

    assert!(matches!(
        rig.ask(Request::Telemetry { every: 5 }),
        Answer::Ack(_)
    ));
    let before = rig.telemetry().len();
    for _ in 0..20 {
        rig.step();
    }
    let steps: Vec<u64> = rig.telemetry()[before..].iter().map(|t| t.step).collect();
    assert_eq!(steps.len(), 4);
    assert!(steps.iter().all(|s| s % 5 == 0), "{steps:?}");
    rig.ask(Request::Telemetry { every: 0 });
    let before = rig.telemetry().len();
    for _ in 0..20 {
        rig.step();
    }
    assert_eq!(rig.telemetry().len(), before);
}

#[test]
fn frames_that_do_not_fit_are_dropped_whole_and_counted() {
    let mut rig = Rig::with_settings(Recorder::default(), Settings::DEFAULT);
    rig.wire.capacity = Some(3 * 1024);
    for _ in 0..10 {
        rig.step();
    }
    // Telemetry frames are ~700 bytes: four fit, the rest are dropped.
    assert_eq!(rig.telemetry().len(), 4);
    let dropped = rig.robot.dropped_frames();
    assert!(dropped >= 6, "{dropped}");
    assert!(rig.wire.bytes <= 3 * 1024);
}

// ---------------------------------------------------------------------------------------------
// Scheduled commands

/// Steps the rig to step `to`, ticking `twin` on `script` the same way: the latest entry whose
/// step is at most the step being run.
fn run_both(
    rig: &mut Rig<Recorder>,
    twin: &mut Body,
    script: &[(u64, Command)],
    first: Command,
    to: u64,
) -> Vec<(TickOutput, TickOutput)> {
    let mut out = Vec::new();
    while rig.robot.steps() < to {
        if rig.robot.steps().is_multiple_of(10) {
            // Keep the watchdog fed.
            rig.send(Request::Ping { host_time_us: 0 });
        }
        assert_eq!(rig.step(), None);
        let step = rig.robot.steps();
        let command = script
            .iter()
            .rev()
            .find(|(s, _)| *s <= step)
            .map_or(first, |(_, c)| *c);
        let expected = twin.tick(DT, &command);
        out.push((*rig.robot.last_tick(), expected));
    }
    out
}

#[test]
fn scheduled_commands_apply_at_exactly_the_requested_step() {
    let mut rig = ready_rig();
    let ready = rig.robot.steps();
    // A twin of the robot's body, ticked by hand from here on.
    let mut twin = rig.robot.body().clone();
    let script = [
        (ready + 7, walk(1.0, 0.0)),
        (ready + 80, walk(0.6, -0.4)),
        (ready + 81, walk(0.6, 0.4)),
        (ready + 200, stand()),
    ];
    // Sent out of order, all at once.
    for i in [2, 0, 3, 1] {
        let (step, command) = script[i];
        assert_eq!(
            rig.ask(Request::Command {
                command,
                at_step: Some(step)
            }),
            Answer::Ack(step)
        );
    }
    assert_eq!(rig.robot.scheduled(), 4);
    assert_eq!(rig.robot.command(), &stand(), "nothing applied yet");
    let ticks = run_both(&mut rig, &mut twin, &script, stand(), ready + 300);
    for (i, (got, want)) in ticks.iter().enumerate() {
        assert_eq!(got, want, "step {}", ready + 1 + i as u64);
    }
    assert_eq!(rig.robot.scheduled(), 0);
    // The robot walked in between: the commands did something.
    assert!(ticks.iter().any(|(t, _)| t.state == BodyState::Walking));
}

#[test]
fn a_step_already_past_means_the_next_step_and_the_last_command_for_a_step_wins() {
    let mut rig = ready_rig();
    let next = rig.robot.steps() + 1;
    assert_eq!(
        rig.ask(Request::Command {
            command: walk(0.3, 0.0),
            at_step: Some(3),
        }),
        Answer::Ack(next)
    );
    assert_eq!(*rig.robot.command(), walk(0.3, 0.0));
    // Two for the same future step: the later one wins.
    let step = next + 10;
    for command in [walk(0.4, 0.0), walk(0.5, 0.0)] {
        assert_eq!(
            rig.ask(Request::Command {
                command,
                at_step: Some(step)
            }),
            Answer::Ack(step)
        );
    }
    // One for the next step, then an immediate one: the immediate one (later) wins.
    rig.ask(Request::Command {
        command: walk(0.6, 0.0),
        at_step: Some(next),
    });
    rig.ask(now_command(walk(0.7, 0.0)));
    rig.step();
    assert_eq!(*rig.robot.body().command(), walk(0.7, 0.0));
    while rig.robot.steps() < step - 1 {
        rig.step();
        assert_eq!(*rig.robot.body().command(), walk(0.7, 0.0));
    }
    rig.step();
    assert_eq!(rig.robot.steps(), step);
    assert_eq!(*rig.robot.body().command(), walk(0.5, 0.0));
}

#[test]
fn a_full_schedule_rejects_the_next_command_and_keeps_the_rest() {
    let mut rig = ready_rig();
    let base = rig.robot.steps() + 10;
    for i in 0..SCHEDULE_LEN as u64 {
        assert_eq!(
            rig.ask(Request::Command {
                command: walk(0.5, 0.0),
                at_step: Some(base + i),
            }),
            Answer::Ack(base + i)
        );
    }
    assert_eq!(
        rig.ask(Request::Command {
            command: walk(0.5, 0.0),
            at_step: Some(base + 100),
        }),
        Answer::Rejected(Rejection::ScheduleFull)
    );
    assert_eq!(rig.robot.scheduled(), SCHEDULE_LEN);
    // An immediate command needs no slot.
    assert!(matches!(rig.ask(now_command(stand())), Answer::Ack(_)));
    // Each due command frees its slot.
    while rig.robot.steps() < base {
        rig.step();
    }
    assert_eq!(rig.robot.scheduled(), SCHEDULE_LEN - 1);
}

// ---------------------------------------------------------------------------------------------
// Watchdog

#[test]
fn the_watchdog_stands_the_robot_250_ms_after_the_last_frame_and_not_before() {
    let mut rig = ready_rig();
    rig.ask(now_command(walk(1.0, 0.0)));
    let t = rig.now_ms;
    let robot_at = |rig: &mut Rig<Recorder>, ms: u64| {
        rig.now_ms = ms;
        rig.robot.step(at(ms), &mut rig.wire)
    };
    for ms in (t + 10..t + 250).step_by(10) {
        assert_eq!(robot_at(&mut rig, ms), None, "at t+{} ms", ms - t);
    }
    assert_eq!(robot_at(&mut rig, t + 249), None);
    assert_eq!(rig.robot.command().mode, Mode::Walk);
    assert_eq!(robot_at(&mut rig, t + 250), Some(Event::Watchdog));
    assert_eq!(rig.robot.command().mode, Mode::Stand);
    assert_eq!(rig.robot.command().steering.forward, 0.0);
    assert_eq!(
        rig.events().last(),
        Some(&(rig.robot.steps(), Event::Watchdog))
    );
    // Once only.
    assert_eq!(robot_at(&mut rig, t + 500), None);
}

#[test]
fn every_decoded_frame_feeds_the_watchdog_and_corrupt_frames_do_not() {
    let mut rig = ready_rig();
    rig.ask(now_command(walk(0.5, 0.0)));
    let t = rig.now_ms;
    // A ping, and a rejected command, both feed it.
    rig.now_ms = t + 100;
    rig.send(Request::Ping { host_time_us: 0 });
    rig.now_ms = t + 200;
    assert_eq!(
        rig.ask(now_command(walk(5.0, 0.0))),
        Answer::Rejected(Rejection::Command(CommandError::Steering(
            SteeringError::OutOfRange(Input::Forward)
        )))
    );
    // A corrupted frame does not.
    rig.now_ms = t + 300;
    let mut corrupt = frame(99, Request::Ping { host_time_us: 0 });
    corrupt[3] ^= 0x40;
    assert_eq!(rig.send_bytes(&corrupt), []);
    assert_eq!(rig.robot.rejected_frames(), 1);
    assert_eq!(rig.robot.step(at(t + 449), &mut rig.wire), None);
    assert_eq!(
        rig.robot.step(at(t + 450), &mut rig.wire),
        Some(Event::Watchdog)
    );
}

#[test]
fn the_watchdog_leaves_a_standing_robot_alone() {
    let mut rig = ready_rig();
    rig.ask(now_command(stand()));
    for _ in 0..100 {
        assert_eq!(rig.step(), None);
    }
    assert_eq!(rig.robot.command().mode, Mode::Stand);
}

#[test]
fn a_silent_host_stops_the_robot_within_one_gait_cycle_of_the_watchdog() {
    let mut rig = ready_rig();
    let command = walk(1.0, 0.0);
    for i in 0..200 {
        if i % 10 == 0 {
            assert!(matches!(rig.ask(now_command(command)), Answer::Ack(_)));
        }
        assert_eq!(rig.step(), None);
    }
    assert_eq!(rig.robot.last_tick().state, BodyState::Walking);
    let steering = rig.robot.last_tick().steering;
    assert_eq!(steering.forward, 1.0, "at full input, slewed");
    let cycle = cycle_s(&CONFIG, &steering);
    // Scheduled commands do not outlive the host.
    rig.ask(Request::Command {
        command,
        at_step: Some(rig.robot.steps() + 100),
    });
    let silent_from = rig.now_ms;
    let events = rig.step_until(Event::Watchdog);
    assert_eq!(events, [Event::Watchdog]);
    assert_eq!(rig.now_ms - silent_from, 250);
    assert_eq!(rig.robot.scheduled(), 0);
    let fired = rig.robot.steps();
    // The stand command stops the ground motion at once, then every foot takes its last step:
    // standing within one gait cycle of the watchdog.
    let mut standing_at = None;
    for _ in 0..1_000 {
        rig.step();
        if rig.robot.last_tick().state == BodyState::Standing {
            standing_at = Some(rig.robot.steps());
            break;
        }
    }
    let standing_at = standing_at.expect("the robot never stood");
    let stood_s = (standing_at - fired) as f32 * DT;
    assert!(
        stood_s <= cycle,
        "standing {stood_s} s after the watchdog; the gait cycle is {cycle} s"
    );
    // And it stays standing.
    for _ in 0..200 {
        rig.step();
        assert_eq!(rig.robot.last_tick().state, BodyState::Standing);
    }
}

// ---------------------------------------------------------------------------------------------
// Garbage on the line

/// Walk commands at fixed steps, each framed after a delimiter (the host's resynchronisation),
/// optionally with random garbage before each; returns the bus writes and the robot.
fn run_with_garbage(garbage: Option<&mut Rng>) -> (Vec<[u16; 12]>, Robot<Recorder>, u32) {
    let mut rig = ready_rig();
    let mut garbage = garbage;
    let mut expected_rejections = 0;
    let commands = [walk(1.0, 0.0), walk(0.5, 0.5), walk(-0.5, 0.0), stand()];
    for i in 0..400u32 {
        if i % 5 == 0 {
            let command = commands[(i / 100) as usize];
            let mut bytes = Vec::new();
            if let Some(rng) = garbage.as_deref_mut() {
                let len = rng.below(3 * MAX_FRAME as u64) as usize;
                let noise = rng.bytes(len);
                // Each non-empty run between delimiters is one rejected frame (too long or
                // not a frame).
                expected_rejections += noise.split(|&b| b == 0).filter(|s| !s.is_empty()).count();
                bytes.extend_from_slice(&noise);
            }
            bytes.push(0);
            bytes.extend_from_slice(&frame(i, now_command(command)));
            // Delivered in random pieces.
            let mut rest = &bytes[..];
            while !rest.is_empty() {
                let n = match garbage.as_deref_mut() {
                    Some(rng) => 1 + rng.below(rest.len() as u64) as usize,
                    None => rest.len(),
                };
                let (piece, tail) = rest.split_at(n);
                rig.send_bytes(piece);
                rest = tail;
            }
        }
        rig.step();
    }
    let writes = rig.robot.bus().writes();
    (writes, rig.robot, expected_rejections as u32)
}

#[test]
fn garbage_between_frames_changes_nothing_but_the_rejected_count() {
    let (clean, clean_robot, none) = run_with_garbage(None);
    assert_eq!(none, 0);
    assert_eq!(clean_robot.rejected_frames(), 0);
    let mut rng = Rng(0x5EED_1234_ABCD_0001);
    let (noisy, noisy_robot, expected) = run_with_garbage(Some(&mut rng));
    assert!(expected > 100, "the garbage held {expected} frames");
    assert_eq!(noisy_robot.rejected_frames(), expected);
    assert_eq!(noisy.len(), clean.len());
    assert!(noisy == clean, "the pulses differ");
    assert_eq!(noisy_robot.last_tick(), clean_robot.last_tick());
    assert_eq!(noisy_robot.phase(), Phase::Ready);
    // The telemetry reports the count.
    let t = noisy_robot.telemetry(Instant::ZERO);
    assert_eq!(t.rejected_frames, expected);
    // Walking happened: the commands got through.
    assert!(clean.windows(2).filter(|w| w[0] != w[1]).count() > 100);
}

// ---------------------------------------------------------------------------------------------
// Calibration

#[test]
fn a_servo_move_holds_every_servo_and_moves_one() {
    let mut rig = Rig::with_settings(Recorder::default(), Settings::DEFAULT);
    rig.step_until(Event::Ready);
    let standing = *rig.robot.joints();
    let next = rig.robot.steps() + 1;
    let (leg, joint) = (LegId::RightFront, Joint::Femur);
    let servo = *CONFIG.servo(leg, joint);
    let reports = rig.send(Request::ServoMove {
        leg,
        joint,
        servo_deg: 200.0,
    });
    assert_eq!(
        reports,
        [
            Report::Event {
                step: next,
                event: Event::Calibrating
            },
            Report::Ack {
                seq: rig.seq,
                step: next
            }
        ]
    );
    assert_eq!(rig.robot.phase(), Phase::Calibrating);
    let ticks_before = rig.robot.last_tick().tick;
    for _ in 0..5 {
        assert_eq!(rig.step(), None);
        let written = *rig.robot.bus().writes().last().unwrap();
        for l in LegId::ALL {
            for j in Joint::ALL {
                let i = l.index() * 3 + j.index();
                if (l, j) == (leg, joint) {
                    assert_eq!(written[i], servo.ticks(200.0));
                } else {
                    assert_eq!(written[i], standing[l.index()][j.index()].pulse_ticks);
                }
            }
        }
    }
    assert_eq!(rig.robot.last_tick().tick, ticks_before, "the body stopped");
    // The telemetry shows the held joint.
    let t = *rig.telemetry().last().unwrap();
    assert_eq!(t.phase, Phase::Calibrating);
    let moved = t.tick.joints[leg.index()][joint.index()];
    assert_eq!(moved.servo_deg, 200.0);
    assert_eq!(moved.pulse_ticks, servo.ticks(200.0));
    assert_eq!(moved.channel, servo.channel);
    assert_eq!(
        moved.angle_rad,
        servo.angle_from_degrees(200.0 - servo.offset_deg)
    );

    // A second servo: the first stays where it was moved; no second Calibrating event.
    let (leg2, joint2) = (LegId::LeftRear, Joint::Coax);
    let reports = rig.send(Request::ServoMove {
        leg: leg2,
        joint: joint2,
        servo_deg: 0.0,
    });
    assert!(matches!(reports[..], [Report::Ack { .. }]));
    rig.step();
    let written = *rig.robot.bus().writes().last().unwrap();
    assert_eq!(written[leg.index() * 3 + joint.index()], servo.ticks(200.0));
    assert_eq!(
        written[leg2.index() * 3 + joint2.index()],
        CONFIG.servo(leg2, joint2).ticks(0.0)
    );

    // Out of range or not finite: rejected, nothing moves.
    let range = servo.range_deg;
    for deg in [-0.1, range + 0.1, f32::NAN, f32::INFINITY] {
        assert_eq!(
            rig.ask(Request::ServoMove {
                leg,
                joint,
                servo_deg: deg
            }),
            Answer::Rejected(Rejection::ServoRange),
            "{deg}"
        );
    }
    // The full range is allowed, whatever the calibrated limits.
    assert!(matches!(
        rig.ask(Request::ServoMove {
            leg,
            joint,
            servo_deg: range
        }),
        Answer::Ack(_)
    ));
    // Commands wait until the robot is ready again.
    assert_eq!(
        rig.ask(now_command(walk(1.0, 0.0))),
        Answer::Rejected(Rejection::NotReady)
    );

    // Arm: outputs off, then the whole boot again.
    let n = rig.robot.bus().ops.len();
    rig.rearm();
    let ops = &rig.robot.bus().ops;
    assert_eq!(ops[n], Op::Disable);
    assert_eq!(ops[n + 1], Op::Attach(CONFIG.pca9685.prescale()));
    assert!(matches!(ops[n + 2], Op::Write(_)));
    assert_eq!(ops[n + 3], Op::Enable);
    assert_eq!(*rig.robot.joints(), standing);
}

#[test]
fn servo_moves_wait_for_a_standing_ready_robot() {
    let mut rig = Rig::new(Recorder::default());
    let servo_move = Request::ServoMove {
        leg: LegId::LeftFront,
        joint: Joint::Tibia,
        servo_deg: 90.0,
    };
    assert_eq!(rig.ask(servo_move), Answer::Rejected(Rejection::NotReady));
    rig.step_until(Event::Ready);
    rig.ask(now_command(walk(1.0, 0.0)));
    for _ in 0..50 {
        rig.send(Request::Ping { host_time_us: 0 });
        rig.step();
    }
    assert_eq!(rig.robot.last_tick().state, BodyState::Walking);
    assert_eq!(rig.ask(servo_move), Answer::Rejected(Rejection::NotReady));
    assert_eq!(rig.robot.phase(), Phase::Ready);
    // At home (the body's state Home) it is allowed.
    rig.ask(now_command(home_command()));
    for _ in 0..500 {
        rig.send(Request::Ping { host_time_us: 0 });
        rig.step();
        if rig.robot.last_tick().state == BodyState::Home {
            break;
        }
    }
    assert_eq!(rig.robot.last_tick().state, BodyState::Home);
    assert!(matches!(rig.ask(servo_move), Answer::Ack(_)));
    assert_eq!(rig.robot.phase(), Phase::Calibrating);
}

// ---------------------------------------------------------------------------------------------
// Safe state

#[test]
fn a_fault_while_walking_stops_all_output_until_re_armed() {
    let mut rig = ready_rig();
    rig.ask(now_command(walk(1.0, 0.0)));
    rig.step();
    let n = rig.robot.bus().ops.len();
    rig.robot.bus_mut().fail = Some(BusError::Timeout);
    // Three failed steps in a row (each tried three times): the third enters the fault.
    assert_eq!(rig.step(), None);
    assert_eq!(rig.step(), None);
    rig.robot.bus_mut().fail = None;
    rig.robot.bus_mut().fail_next = 3;
    let fault = Fault {
        op: BusOp::Write,
        cause: BusError::Nack,
    };
    assert_eq!(rig.step(), Some(Event::Fault(fault)));
    assert_eq!(
        rig.robot.bus().ops[n..],
        [Op::Disable],
        "nothing written, then off"
    );
    let counters = *rig.robot.bus_counters();
    assert_eq!((counters.timeout, counters.nack), (6, 3));
    assert_eq!(counters.retries, 6);
    assert_eq!(counters.failed_steps, 3);
    assert_eq!(counters.faults, 1);
    let n = rig.robot.bus().ops.len();
    for _ in 0..50 {
        assert_eq!(rig.step(), None);
    }
    assert_eq!(rig.robot.bus().ops.len(), n, "no output in the safe state");
    assert_eq!(rig.robot.phase(), Phase::Fault(fault));
    assert_eq!(rig.robot.faults(), 1);
    assert_eq!(
        rig.ask(now_command(walk(1.0, 0.0))),
        Answer::Rejected(Rejection::NotReady)
    );

    // Re-arm: the whole boot again, from attach.
    rig.rearm();
    assert_eq!(rig.robot.bus().ops[n], Op::Attach(101));
}

#[test]
fn a_failed_transfer_retried_within_its_step_changes_nothing_but_the_counters() {
    let mut rig = ready_rig();
    rig.ask(now_command(walk(1.0, 0.0)));
    let mut twin = ready_rig();
    twin.ask(now_command(walk(1.0, 0.0)));
    for i in 0..100 {
        // Two of every step's three tries fail on every other step.
        rig.robot.bus_mut().fail_next = if i % 2 == 0 { 2 } else { 0 };
        assert_eq!(rig.step(), None);
        twin.step();
        rig.send(Request::Ping { host_time_us: 0 });
        twin.send(Request::Ping { host_time_us: 0 });
    }
    assert_eq!(rig.robot.bus().writes(), twin.robot.bus().writes());
    let counters = *rig.robot.bus_counters();
    assert_eq!((counters.nack, counters.retries), (100, 100));
    assert_eq!((counters.failed_steps, counters.faults), (0, 0));
    assert_eq!(rig.robot.phase(), Phase::Ready);
}

#[test]
fn fewer_failed_steps_in_a_row_than_the_limit_skip_those_writes_only() {
    let mut rig = ready_rig();
    rig.ask(now_command(walk(1.0, 0.0)));
    for _ in 0..20 {
        let writes = rig.robot.bus().writes().len();
        // Two failed steps (every try), then one that writes.
        rig.robot.bus_mut().fail = Some(BusError::StuckBus);
        assert_eq!(rig.step(), None);
        assert_eq!(rig.step(), None);
        rig.robot.bus_mut().fail = None;
        assert_eq!(rig.step(), None);
        assert_eq!(rig.robot.bus().writes().len(), writes + 1);
        assert_eq!(
            rig.robot.bus().writes().last(),
            Some(&pulses(rig.robot.joints()))
        );
        rig.send(Request::Ping { host_time_us: 0 });
    }
    let counters = *rig.robot.bus_counters();
    assert_eq!(counters.stuck_bus, 20 * 2 * 3);
    assert_eq!((counters.failed_steps, counters.faults), (40, 0));
    assert_eq!(rig.robot.phase(), Phase::Ready);
}

#[test]
fn the_outputs_go_off_as_soon_as_the_board_answers_again() {
    let mut rig = ready_rig();
    rig.robot.bus_mut().fail = Some(BusError::Nack);
    let n = rig.robot.bus().ops.len();
    for _ in 0..2 {
        assert_eq!(rig.step(), None);
    }
    let fault = Fault {
        op: BusOp::Write,
        cause: BusError::Nack,
    };
    assert_eq!(rig.step(), Some(Event::Fault(fault)));
    // The disable failed too (three tries): pending, tried every step.
    assert!(rig.robot.outputs_off_pending());
    assert_eq!(rig.robot.bus().failed, 3 * 3 + 3);
    for i in 1..=5 {
        assert_eq!(rig.step(), None);
        assert_eq!(rig.robot.bus().failed, 12 + 3 * i);
    }
    assert_eq!(rig.robot.bus().ops.len(), n, "nothing reached the board");
    rig.robot.bus_mut().fail = None;
    assert_eq!(rig.step(), None);
    assert!(!rig.robot.outputs_off_pending());
    assert_eq!(rig.robot.bus().ops[n..], [Op::Disable]);
    for _ in 0..5 {
        rig.step();
    }
    assert_eq!(rig.robot.bus().ops.len(), n + 1, "once");
    assert_eq!(rig.robot.phase(), Phase::Fault(fault));
    assert_eq!(rig.robot.telemetry(at(rig.now_ms)).bus.nack, 12 + 15);
    rig.rearm();
}

#[test]
fn a_board_that_never_answers_at_boot_is_a_fault_and_arm_tries_again() {
    let mut rig = Rig::new(Recorder {
        fail: Some(BusError::Timeout),
        ..Recorder::default()
    });
    assert_eq!(rig.step(), None);
    assert_eq!(rig.step(), None);
    let fault = Fault {
        op: BusOp::Attach,
        cause: BusError::Timeout,
    };
    assert_eq!(rig.step(), Some(Event::Fault(fault)));
    assert_eq!(rig.events(), [(3, Event::Fault(fault))]);
    assert!(rig.robot.phase().is_safe());
    // Arm while the board is still gone: the same fault after the same three steps.
    assert!(matches!(
        rig.ask(Request::Action(Action::Arm)),
        Answer::Ack(_)
    ));
    assert_eq!(rig.step(), None);
    assert_eq!(rig.step(), None);
    assert_eq!(rig.step(), Some(Event::Fault(fault)));
    assert_eq!(rig.robot.faults(), 2);
    rig.robot.bus_mut().fail = None;
    rig.rearm();
    assert!(!rig.robot.outputs_off_pending());
}

#[test]
fn a_board_that_takes_the_pulses_but_never_enables_is_a_fault() {
    // A run of failed steps counts steps, not calls: the home pulses going through every step
    // must not hide the enable failing every step.
    let mut rig = Rig::new(Recorder {
        fail_enable: Some(BusError::OutputEnable),
        ..Recorder::default()
    });
    let fault = Fault {
        op: BusOp::Enable,
        cause: BusError::OutputEnable,
    };
    let event = (0..100).find_map(|_| rig.step().filter(|e| matches!(e, Event::Fault(_))));
    assert_eq!(event, Some(Event::Fault(fault)));
    assert!(rig.robot.phase().is_safe());
    let steps = rig.robot.telemetry(at(rig.now_ms)).bus.failed_steps;
    assert_eq!(steps, u32::from(Settings::DEFAULT.fault_after));
}

/// A robot started by the hardware watchdog: disarmed until `Arm`.
fn after_watchdog_reset() -> Robot<Recorder> {
    Robot::new(Recorder::default(), CONFIG, Settings::DEFAULT)
        .unwrap()
        .with_reset_reason(ResetReason::Watchdog)
}

#[test]
fn the_boot_event_and_the_telemetry_carry_the_reset_reason() {
    let mut wire = Wire::default();
    let mut robot = after_watchdog_reset();
    // After a watchdog reset: disarmed, the board put to sleep, waiting for Arm.
    assert_eq!(robot.phase(), Phase::Disarmed);
    assert_eq!(robot.step(at(10), &mut wire), None);
    assert_eq!(robot.bus().ops, [Op::Disable]);
    assert!(!robot.outputs_off_pending());
    robot.step(at(20), &mut wire);
    assert_eq!(robot.bus().ops.len(), 1);
    assert_eq!(robot.phase(), Phase::Disarmed);
    assert_eq!(
        wire.reports[0],
        Report::Event {
            step: 1,
            event: Event::Boot(ResetReason::Watchdog)
        }
    );
    let boots = wire
        .reports
        .iter()
        .filter(|r| {
            matches!(
                r,
                Report::Event {
                    event: Event::Boot(_),
                    ..
                }
            )
        })
        .count();
    assert_eq!(boots, 1, "once, at step 1");
    let telemetry: Vec<_> = wire
        .reports
        .iter()
        .filter_map(Report::as_telemetry)
        .collect();
    assert_eq!(telemetry.len(), 2);
    assert!(telemetry.iter().all(|t| t.reset == ResetReason::Watchdog));
    robot.receive(at(25), &frame(1, Request::Action(Action::Arm)), &mut wire);
    assert_eq!(robot.step(at(30), &mut wire), Some(Event::Attached));
    // A power-on reset boots at once.
    let mut robot = Robot::new(Recorder::default(), CONFIG, Settings::DEFAULT)
        .unwrap()
        .with_reset_reason(ResetReason::PowerOn);
    assert_eq!(robot.step(at(10), &mut wire), Some(Event::Attached));
}

/// A host's `Arm` and `Disarm`, sent to the robot before a watchdog reset, reach the new robot
/// before its first step (the bytes in the USB queue): its boot event still comes first, then
/// the answers and the `Disarmed` event, and it boots exactly once.
#[test]
fn frames_before_the_first_step_are_answered_after_the_boot_event() {
    let mut wire = Wire::default();
    let mut robot = after_watchdog_reset();
    let mut bytes = frame(1, Request::Action(Action::Arm));
    bytes.extend(frame(2, Request::Action(Action::Disarm)));
    robot.receive(at(0), &bytes, &mut wire);
    assert_eq!(
        wire.reports,
        [
            Report::Event {
                step: 1,
                event: Event::Boot(ResetReason::Watchdog)
            },
            Report::Ack { seq: 1, step: 1 },
            Report::Event {
                step: 1,
                event: Event::Disarmed
            },
            Report::Ack { seq: 2, step: 1 },
        ]
    );
    assert_eq!(robot.phase(), Phase::Disarmed);
    assert_eq!(
        robot.bus().ops,
        [Op::Disable],
        "the Disarm put the board to sleep"
    );
    robot.step(at(10), &mut wire);
    robot.step(at(20), &mut wire);
    let events: Vec<_> = wire
        .reports
        .iter()
        .filter_map(|r| match r {
            Report::Event { step, event } => Some((*step, *event)),
            _ => None,
        })
        .collect();
    assert_eq!(
        events,
        [
            (1, Event::Boot(ResetReason::Watchdog)),
            (1, Event::Disarmed)
        ],
        "booted once, and disarmed"
    );
    assert_eq!(robot.phase(), Phase::Disarmed);
}

#[test]
fn a_failed_disable_on_leaving_calibration_is_counted_and_the_boot_turns_the_outputs_off() {
    let mut rig = ready_rig();
    rig.ask(Request::ServoMove {
        leg: LegId::RightFront,
        joint: Joint::Femur,
        servo_deg: 100.0,
    });
    rig.step();
    assert_eq!(rig.robot.phase(), Phase::Calibrating);
    rig.robot.bus_mut().fail_next = 3;
    let n = rig.robot.bus().ops.len();
    assert!(matches!(
        rig.ask(Request::Action(Action::Arm)),
        Answer::Ack(_)
    ));
    assert!(rig.robot.outputs_off_pending());
    assert_eq!(rig.robot.bus_counters().nack, 3);
    assert_eq!(rig.step(), Some(Event::Attached));
    assert!(!rig.robot.outputs_off_pending());
    assert_eq!(rig.robot.bus().ops[n..], [Op::Attach(101)]);
}

#[test]
fn disarm_enters_the_safe_state_on_request() {
    let mut rig = ready_rig();
    let next = rig.robot.steps() + 1;
    rig.ask(Request::Command {
        command: walk(1.0, 0.0),
        at_step: Some(next + 10),
    });
    let reports = rig.send(Request::Action(Action::Disarm));
    assert_eq!(
        reports,
        [
            Report::Event {
                step: next,
                event: Event::Disarmed
            },
            Report::Ack {
                seq: rig.seq,
                step: next
            }
        ]
    );
    assert_eq!(rig.robot.phase(), Phase::Disarmed);
    assert_eq!(rig.robot.bus().ops.last(), Some(&Op::Disable));
    assert_eq!(rig.robot.scheduled(), 0, "scheduled commands are dropped");
    assert_eq!(rig.step(), None);
    assert!(matches!(
        rig.ask(Request::Action(Action::Arm)),
        Answer::Ack(_)
    ));
    assert_eq!(rig.step(), Some(Event::Attached));
}

#[test]
fn late_steps_are_counted_as_overruns() {
    let mut rig = Rig::with_settings(Recorder::default(), Settings::DEFAULT);
    rig.step_until(Event::Ready);
    assert_eq!(rig.robot.overruns(), 0);
    rig.now_ms += 30;
    rig.step();
    assert_eq!(rig.robot.overruns(), 1);
    assert_eq!(rig.telemetry().last().unwrap().overruns, 1);
}

// ---------------------------------------------------------------------------------------------
// The robot against a host simulation

#[test]
fn after_the_boot_the_robot_ticks_as_a_new_body_does() {
    let mut rig = ready_rig();
    let ready = rig.robot.steps();
    let mut host = Body::new(CONFIG).unwrap();
    let script = [
        (ready + 1, walk(1.0, 0.0)),
        (ready + 150, walk(0.5, 0.6)),
        (
            ready + 300,
            Command {
                gait: Gait::Trot,
                ..walk(0.8, 0.0)
            },
        ),
        (
            ready + 600,
            Command {
                steering: Steering {
                    height: 0.5,
                    pitch: -0.3,
                    ..Steering::STAND
                },
                mode: Mode::Stand,
                ..Command::STAND
            },
        ),
        (ready + 700, home_command()),
        (ready + 1_000, walk(-0.6, -0.3)),
        (ready + 1_300, stand()),
    ];
    for (step, command) in script {
        assert_eq!(
            rig.ask(Request::Command {
                command,
                at_step: Some(step)
            }),
            Answer::Ack(step)
        );
    }
    let ticks = run_both(&mut rig, &mut host, &script, stand(), ready + 1_500);
    let mut states = Vec::new();
    for (i, (robot, host)) in ticks.iter().enumerate() {
        let step = ready + 1 + i as u64;
        // The robot's body ticked through the boot first: only the count differs.
        assert_eq!(robot.tick, host.tick + (ready - 1), "step {step}");
        let robot = TickOutput {
            tick: host.tick,
            ..*robot
        };
        assert_eq!(&robot, host, "step {step}");
        if states.last() != Some(&host.state) {
            states.push(host.state);
        }
    }
    // The script went through walking, a gait change, home and back.
    for state in [
        BodyState::Walking,
        BodyState::Stopping,
        BodyState::Moving,
        BodyState::Home,
        BodyState::Standing,
    ] {
        assert!(states.contains(&state), "{state:?} not in {states:?}");
    }
}

/// Steps (feeding the watchdog with `command`) until the body stands, within 10 s.
fn stand_still(rig: &mut Rig<Recorder>, command: Command) {
    for _ in 0..1_000 {
        rig.send(now_command(command));
        rig.step();
        if rig.robot.body().state() == BodyState::Standing {
            return;
        }
    }
    panic!("not standing within 10 s");
}

#[test]
fn reset_body_starts_the_motion_core_over_where_the_robot_stands() {
    let reset = Request::Action(Action::ResetBody);
    let mut booting = Rig::new(Recorder::default());
    assert_eq!(
        booting.ask(reset),
        Answer::Rejected(Rejection::NotReady),
        "not before the robot is ready"
    );

    let mut rig = ready_rig();
    let turning = walk(0.8, 0.4);
    for _ in 0..150 {
        rig.send(now_command(turning));
        rig.step();
    }
    assert_eq!(
        rig.ask(reset),
        Answer::Rejected(Rejection::NotStanding),
        "not while walking"
    );
    stand_still(&mut rig, stand());
    assert_eq!(
        rig.ask(reset),
        Answer::Rejected(Rejection::NotStanding),
        "not while the compensated gait's shift still decays"
    );
    for _ in 0..60 {
        rig.send(now_command(stand()));
        rig.step();
    }
    let walked = rig.robot.last_tick().world_from_body.translation.vector;
    assert!(walked.x > 0.05, "the robot walked: {walked:?}");

    // Accepted where a fresh body stands: from the next step the robot runs the ticks a fresh
    // host body runs, bit for bit, its pose from the origin.
    let next = rig.robot.steps() + 1;
    assert_eq!(rig.ask(reset), Answer::Ack(next));
    let mut host = Body::new(CONFIG).unwrap();
    for i in 0..300 {
        let command = if i < 20 { stand() } else { turning };
        if i >= 20 {
            rig.send(now_command(command));
        }
        rig.step();
        assert_eq!(
            *rig.robot.last_tick(),
            host.tick(DT, &command),
            "tick {i} after the reset"
        );
    }

    // Standing elsewhere (raised), the servos would jump: refused.
    let raised = Command {
        steering: Steering {
            height: 0.8,
            ..Steering::STAND
        },
        mode: Mode::Stand,
        ..Command::STAND
    };
    stand_still(&mut rig, stand());
    for _ in 0..300 {
        rig.send(now_command(raised));
        rig.step();
    }
    assert_eq!(rig.ask(reset), Answer::Rejected(Rejection::NotStanding));
}

// ---------------------------------------------------------------------------------------------
// The IMU and the balance
// ---------------------------------------------------------------------------------------------

/// A still IMU whose body is rolled by `roll_rad` (left side up).
fn still_imu(roll_rad: f32) -> quadwalk_link::ImuSample {
    let g = 9.806_65;
    quadwalk_link::ImuSample {
        gyro_rad_s: [0.0; 3],
        accel_m_s2: [0.0, g * roll_rad.sin(), g * roll_rad.cos()],
    }
}

#[test]
fn without_readings_the_imu_is_absent_and_the_body_runs_open_loop() {
    let mut rig = ready_rig();
    for _ in 0..20 {
        rig.step();
    }
    assert_eq!(rig.robot.imu_status(), quadwalk_link::ImuStatus::Absent);
    assert!(rig.robot.attitude().is_none());
    assert!(rig.robot.last_tick().measurement.is_none());
    assert_eq!(rig.robot.telemetry(at(rig.now_ms)).imu, None);
    // Nothing about an IMU was reported.
    assert!(
        rig.events()
            .iter()
            .all(|(_, e)| !matches!(e, Event::ImuOk | Event::ImuLost(_)))
    );
}

#[test]
fn readings_are_fused_a_lost_imu_is_reported_and_a_found_one_used_again() {
    let mut rig = ready_rig();
    // Readings of a body rolled 0.1 rad: the estimate is aligned on the first and handed to
    // the body.
    for _ in 0..10 {
        rig.robot.measure(Ok(still_imu(0.1)));
        rig.step();
    }
    assert_eq!(rig.robot.imu_status(), quadwalk_link::ImuStatus::Ok);
    let m = rig.robot.last_tick().measurement.unwrap();
    assert!(
        (m.roll_rad - 0.1).abs() < 1e-3 && m.pitch_rad.abs() < 1e-3,
        "{m:?}"
    );
    // The levelling turns the body back against the roll.
    assert!(rig.robot.last_tick().levelling_rad.x < 0.0);
    let t = rig.robot.telemetry(at(rig.now_ms));
    assert_eq!(t.imu, Some(still_imu(0.1)));
    // Two failed reads are held over; the third in a row loses the IMU: open loop.
    let nack = quadwalk_link::ImuError::Bus(BusError::Nack);
    for _ in 0..2 {
        rig.robot.measure(Err(nack));
        rig.step();
        assert!(rig.robot.last_tick().measurement.is_some());
    }
    rig.robot.measure(Err(nack));
    rig.step();
    assert_eq!(rig.robot.imu_status(), quadwalk_link::ImuStatus::Lost(nack));
    assert!(rig.robot.last_tick().measurement.is_none());
    // Back: found again, once the filter has aligned on the readings of a robot standing
    // still.
    for _ in 0..quadwalk_core::attitude::ALIGN_SAMPLES {
        rig.robot.measure(Ok(still_imu(0.0)));
        rig.step();
    }
    assert_eq!(rig.robot.imu_status(), quadwalk_link::ImuStatus::Ok);
    let imu_events: Vec<Event> = rig
        .events()
        .into_iter()
        .map(|(_, e)| e)
        .filter(|e| matches!(e, Event::ImuOk | Event::ImuLost(_)))
        .collect();
    assert_eq!(
        imu_events,
        [Event::ImuOk, Event::ImuLost(nack), Event::ImuOk]
    );
}

#[test]
fn an_imu_never_found_is_absent_and_a_failing_bus_is_reported_once() {
    // Nothing at the address: no IMU fitted. The telemetry says absent; no event.
    let mut rig = ready_rig();
    for _ in 0..50 {
        rig.robot.measure(Err(quadwalk_link::ImuError::NotFound));
        rig.step();
    }
    assert_eq!(rig.robot.imu_status(), quadwalk_link::ImuStatus::Absent);
    assert!(
        rig.events()
            .iter()
            .all(|(_, e)| !matches!(e, Event::ImuLost(_)))
    );
    // The IMU's bus failing is something else: reported once, then held.
    let stuck = quadwalk_link::ImuError::Bus(BusError::StuckBus);
    for _ in 0..50 {
        rig.robot.measure(Err(stuck));
        rig.step();
    }
    let lost: Vec<_> = rig
        .events()
        .into_iter()
        .filter(|(_, e)| matches!(e, Event::ImuLost(_)))
        .collect();
    assert_eq!(lost.len(), 1, "{lost:?}");
    assert_eq!(
        rig.robot.imu_status(),
        quadwalk_link::ImuStatus::Lost(stuck)
    );
}

#[test]
fn a_measured_fall_is_reported_and_the_body_stops_in_the_crouch() {
    let mut rig = ready_rig();
    for k in 0..100 {
        if k % 10 == 0 {
            // Within the watchdog's time.
            let _ = rig.ask(now_command(walk(1.0, 0.0)));
        }
        rig.robot.measure(Ok(still_imu(0.0)));
        rig.step();
    }
    assert_eq!(rig.robot.last_tick().state, BodyState::Walking);
    // Toppling over sideways at 3 rad/s: the gyroscope says so, the accelerometer follows.
    let mut fell = None;
    for k in 1..=40 {
        let mut sample = still_imu(0.03 * k as f32);
        sample.gyro_rad_s[0] = 3.0;
        rig.robot.measure(Ok(sample));
        if rig.step() == Some(Event::Fall) {
            fell.get_or_insert(k);
        }
    }
    // Beyond half the fall tilt (0.2 rad, step 7) the look-ahead sees 0.5 rad coming.
    let fell = fell.expect("no fall event");
    assert!((7..=14).contains(&fell), "fell at step {fell}");
    assert_eq!(rig.robot.last_tick().state, BodyState::Fallen);
    // Lying there, walking still commanded: no step; the servos reach the crouch and hold it.
    for k in 0..150 {
        if k % 10 == 0 {
            let _ = rig.ask(now_command(walk(1.0, 0.0)));
        }
        rig.robot.measure(Ok(still_imu(1.2)));
        rig.step();
        assert_eq!(rig.robot.last_tick().state, BodyState::Fallen);
    }
    let writes = rig.robot.bus().writes();
    let held = &writes[writes.len() - 50..];
    assert!(
        held.windows(2).all(|w| w[0] == w[1]),
        "the servos still move"
    );
    assert_eq!(
        rig.events()
            .iter()
            .filter(|(_, e)| *e == Event::Fall)
            .count(),
        1
    );
}
