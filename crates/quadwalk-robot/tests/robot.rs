//! The robot application on mock buses: exact PCA9685 transactions, the boot order, the
//! watchdog's timing, command rejection and the safe state.
// The fixtures below are test code too: a failing unwrap is a failing test.
#![allow(clippy::unwrap_used)]

use embedded_hal::i2c::ErrorKind;
use embedded_hal_mock::eh1::digital::{Mock as PinMock, State, Transaction as Pin};
use embedded_hal_mock::eh1::i2c::{Mock as I2cMock, Transaction as I2c};
use quadwalk_core::{Body, BodyState, Command, Joint, JointCommand, LegId, Mode, RobotConfig};
use quadwalk_robot::{Event, Fault, Instant, Pca9685Bus, Phase, Robot, ServoBus, Settings};

const CONFIG: RobotConfig = RobotConfig::SEED;
const PERIOD_MS: u64 = 10;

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

/// A [`ServoBus`] that records every call and can be told to fail one kind of call.
#[derive(Default)]
struct Recorder {
    ops: Vec<Op>,
    fail_writes: bool,
}

impl ServoBus for Recorder {
    type Error = &'static str;
    fn attach(&mut self, prescale: u8) -> Result<(), Self::Error> {
        self.ops.push(Op::Attach(prescale));
        Ok(())
    }
    fn write_pulses(&mut self, joints: &[[JointCommand; 3]; 4]) -> Result<(), Self::Error> {
        if self.fail_writes {
            return Err("bus stuck");
        }
        self.ops.push(Op::Write(pulses(joints)));
        Ok(())
    }
    fn enable_outputs(&mut self) -> Result<(), Self::Error> {
        self.ops.push(Op::Enable);
        Ok(())
    }
    fn disable_outputs(&mut self) -> Result<(), Self::Error> {
        self.ops.push(Op::Disable);
        Ok(())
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

/// A robot and a clock stepping it at 100 Hz, collecting everything it writes.
struct Rig<B: ServoBus> {
    robot: Robot<B>,
    now_ms: u64,
    out: String,
}

impl<B: ServoBus> Rig<B> {
    fn new(bus: B) -> Self {
        let settings = Settings {
            telemetry_every: 0,
            ..Settings::DEFAULT
        };
        Rig {
            robot: Robot::new(bus, CONFIG, settings).unwrap(),
            now_ms: 0,
            out: String::new(),
        }
    }

    /// One control step, one period after the previous one.
    fn step(&mut self) -> Option<Event> {
        self.now_ms += PERIOD_MS;
        self.robot.step(at(self.now_ms), &mut self.out)
    }

    /// Sends one line now and returns the reply.
    fn send(&mut self, line: &str) -> String {
        let mut reply = String::new();
        self.robot
            .receive(at(self.now_ms), format!("{line}\n").as_bytes(), &mut reply);
        reply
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

fn home_command() -> Command {
    Command {
        mode: Mode::Home,
        ..Command::STAND
    }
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
    assert_eq!(rig.robot.phase(), Phase::Attached { since: at(10) });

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
        pulses(&twin.tick(0.01, &home_command()).joints),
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
    assert_eq!(rig.robot.phase(), Phase::Homing { since: at(20) });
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
    let first = twin.tick(0.01, &home_command());
    i2c.update_expectations(&[
        I2c::write(0x40, expected_burst(&first.joints)),
        I2c::write(0x40, vec![0x00, 0xA0]),
    ]);
    oe.update_expectations(&[Pin::set(State::Low)]);
    rig.step();
    // Every further tick: exactly one write, the burst, and nothing else.
    for _ in 0..5 {
        let next = twin.tick(0.01, &home_command());
        i2c.update_expectations(&[I2c::write(0x40, expected_burst(&next.joints))]);
        oe.update_expectations(&[]);
        assert_eq!(rig.step(), None);
        assert_eq!(pulses(rig.robot.joints()), pulses(&next.joints));
    }
    i2c.done();
    oe.done();
}

// ---------------------------------------------------------------------------------------------
// Boot order

#[test]
fn boot_attaches_homes_moves_to_the_walking_position_then_accepts_commands() {
    let mut rig = Rig::new(Recorder::default());
    assert_eq!(rig.send("w 1 0 0"), "err not ready\n");
    let events = rig.step_until(Event::Ready);
    assert_eq!(events, [Event::Attached, Event::Home, Event::Ready]);
    assert_eq!(rig.robot.phase(), Phase::Ready);
    assert_eq!(rig.robot.body().state(), BodyState::Standing);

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
    let writes: Vec<[u16; 12]> = ops
        .iter()
        .filter_map(|op| match op {
            Op::Write(p) => Some(*p),
            _ => None,
        })
        .collect();
    let held = writes.iter().take_while(|p| **p == writes[0]).count();
    assert!((100..=102).contains(&held), "home held for {held} ticks");
    // The move ends in the walking position: a new standing body's pulses.
    let standing = Body::new(CONFIG).unwrap().tick(0.01, &Command::STAND);
    assert_eq!(*writes.last().unwrap(), pulses(&standing.joints));

    assert_eq!(rig.send("w 1 0 0"), "ok\n");
    assert_eq!(rig.robot.command().mode, Mode::Walk);
    assert!(
        rig.out.contains("e attached\ne home\ne ready\n"),
        "{}",
        rig.out
    );
}

#[test]
fn the_oscillator_gets_500_us_before_the_first_pulses() {
    let mut robot = Robot::new(Recorder::default(), CONFIG, Settings::DEFAULT).unwrap();
    let mut out = String::new();
    assert_eq!(
        robot.step(Instant::from_micros(1_000), &mut out),
        Some(Event::Attached)
    );
    assert_eq!(robot.step(Instant::from_micros(1_499), &mut out), None);
    assert_eq!(robot.bus().ops.len(), 1);
    assert_eq!(
        robot.step(Instant::from_micros(1_500), &mut out),
        Some(Event::Home)
    );
}

// ---------------------------------------------------------------------------------------------
// Watchdog

#[test]
fn the_watchdog_stands_the_robot_250_ms_after_the_last_command_and_not_before() {
    let mut rig = ready_rig();
    assert_eq!(rig.send("w 1 0 0"), "ok\n");
    let t = rig.now_ms;
    let robot_at = |rig: &mut Rig<Recorder>, ms: u64| {
        rig.now_ms = ms;
        rig.robot.step(at(ms), &mut rig.out)
    };
    for ms in (t + 10..t + 250).step_by(10) {
        assert_eq!(robot_at(&mut rig, ms), None, "at t+{} ms", ms - t);
    }
    assert_eq!(robot_at(&mut rig, t + 249), None);
    assert_eq!(rig.robot.command().mode, Mode::Walk);
    assert_eq!(robot_at(&mut rig, t + 250), Some(Event::Watchdog));
    assert_eq!(rig.robot.command().mode, Mode::Stand);
    assert_eq!(rig.robot.command().steering.forward, 0.0);
    assert!(rig.out.ends_with("e watchdog\n"));
    // Once only.
    assert_eq!(robot_at(&mut rig, t + 500), None);
}

#[test]
fn any_valid_command_feeds_the_watchdog() {
    let mut rig = ready_rig();
    rig.send("w 0.5 0 0");
    let t = rig.now_ms;
    rig.now_ms = t + 200;
    assert_eq!(rig.send("p"), "ok pong\n");
    rig.now_ms = t + 440;
    assert_eq!(rig.robot.step(at(t + 440), &mut rig.out), None);
    assert_eq!(
        rig.robot.step(at(t + 450), &mut rig.out),
        Some(Event::Watchdog)
    );
}

#[test]
fn the_watchdog_leaves_a_standing_robot_alone() {
    let mut rig = ready_rig();
    rig.send("s");
    for _ in 0..100 {
        assert_eq!(rig.step(), None);
    }
    assert_eq!(rig.robot.command().mode, Mode::Stand);
}

#[test]
fn the_robot_walks_on_a_fed_watchdog_and_stops_when_it_fires() {
    let mut rig = ready_rig();
    for i in 0..100 {
        if i % 10 == 0 {
            assert_eq!(rig.send("w 1 0 0 0.2"), "ok\n");
        }
        assert_eq!(rig.step(), None);
    }
    assert_eq!(rig.robot.body().state(), BodyState::Walking);
    let events = rig.step_until(Event::Watchdog);
    assert_eq!(events, [Event::Watchdog]);
    for _ in 0..300 {
        rig.step();
    }
    assert_eq!(rig.robot.body().state(), BodyState::Standing);
}

// ---------------------------------------------------------------------------------------------
// Commands

#[test]
fn invalid_commands_are_rejected_and_change_nothing() {
    let mut rig = ready_rig();
    assert_eq!(rig.send("w 0.5 0 0"), "ok\n");
    let t = rig.now_ms;
    let before = *rig.robot.command();
    let long = "w ".to_string() + &"0".repeat(80);
    for line in [
        "w 2 0 0",     // out of range
        "w nan 0 0",   // not finite
        "w 1 0 0 9",   // faster than the robot's maximum
        "w 1 0",       // missing argument
        "w 1 0 0 0 0", // too many
        "b 0 0 0 1.5", // posture out of range
        "g gallop",    // unknown gait
        "jump",        // unknown command
        "t 1.5",       // not a whole number
        "r",           // not in a safe state
        long.as_str(), // too long
    ] {
        rig.now_ms += 1;
        let reply = rig.send(line);
        assert!(reply.starts_with("err "), "{line:?} → {reply:?}");
        assert_eq!(*rig.robot.command(), before, "{line:?} changed the command");
    }
    assert_eq!(rig.robot.phase(), Phase::Ready);
    // …and they did not feed the watchdog.
    rig.now_ms = t + 249;
    assert_eq!(rig.robot.step(at(t + 249), &mut rig.out), None);
    assert_eq!(
        rig.robot.step(at(t + 250), &mut rig.out),
        Some(Event::Watchdog)
    );
}

#[test]
fn valid_commands_set_the_held_command() {
    let mut rig = ready_rig();
    assert_eq!(rig.send("g trot"), "ok\n");
    assert_eq!(rig.robot.command().gait, quadwalk_core::Gait::Trot);
    assert_eq!(rig.send("b 0.5 0 -0.5 0.25"), "ok\n");
    let s = rig.robot.command().steering;
    assert_eq!((s.height, s.pitch, s.yaw), (0.5, -0.5, 0.25));
    assert_eq!(rig.send("w -1 0.5 0 0.3"), "ok\n");
    let s = rig.robot.command().steering;
    assert_eq!(
        (s.forward, s.left, s.turn, s.speed_mps),
        (-1.0, 0.5, 0.0, 0.3)
    );
    assert_eq!(rig.send("h"), "ok\n");
    assert_eq!(rig.robot.command().mode, Mode::Home);
    assert_eq!(rig.send("s"), "ok\n");
    assert_eq!(rig.robot.command().mode, Mode::Stand);
    assert_eq!(rig.robot.command().steering.forward, 0.0);
    let status = rig.send("?");
    assert!(
        status.starts_with("ok phase=ready state=standing mode=stand gait=trot"),
        "{status}"
    );
}

#[test]
fn telemetry_reports_the_pulses_sent() {
    let mut rig = ready_rig();
    assert_eq!(rig.send("t 1"), "ok\n");
    rig.out.clear();
    rig.step();
    let line = rig.out.lines().last().unwrap().to_string();
    let fields: Vec<&str> = line.split(' ').collect();
    assert_eq!(fields[0], "t");
    assert_eq!(&fields[2..5], ["ready", "standing", "walk"]);
    let sent: Vec<u16> = fields[6..].iter().map(|f| f.parse().unwrap()).collect();
    assert_eq!(sent, pulses(rig.robot.joints()));
    assert_eq!(rig.send("t 0"), "ok\n");
    rig.out.clear();
    rig.step();
    assert_eq!(rig.out, "");
}

// ---------------------------------------------------------------------------------------------
// Safe state

#[test]
fn an_i2c_error_at_start_up_disables_the_outputs() {
    let mut i2c = I2cMock::new(&[
        I2c::write(0x40, vec![0x00, 0x10]).with_error(ErrorKind::Other),
        // Safe state: all channels full off, then sleep.
        I2c::write(0x40, vec![0xFD, 0x10]),
        I2c::write(0x40, vec![0x00, 0x30]),
    ]);
    let mut oe = PinMock::new(&[Pin::set(State::High), Pin::set(State::High)]);
    let mut rig = Rig::new(Pca9685Bus::new(i2c.clone(), oe.clone()));
    assert_eq!(rig.step(), Some(Event::Fault(Fault::Attach)));
    assert_eq!(rig.robot.phase(), Phase::Fault(Fault::Attach));
    assert!(rig.robot.phase().is_safe());
    assert!(rig.out.contains("e fault attach\n"));
    // Nothing more goes on the bus (the mocks would panic on an unexpected transaction).
    for _ in 0..10 {
        assert_eq!(rig.step(), None);
    }
    assert_eq!(rig.send("w 1 0 0"), "err not ready\n");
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
    let mut rig = Rig::new(Pca9685Bus::new(i2c.clone(), oe.clone()));
    rig.step();
    let mut twin = Body::at_home(CONFIG).unwrap();
    let home = twin.tick(0.01, &home_command());
    i2c.update_expectations(&[
        I2c::write(0x40, expected_burst(&home.joints)).with_error(ErrorKind::ArbitrationLoss),
        I2c::write(0x40, vec![0xFD, 0x10]),
        I2c::write(0x40, vec![0x00, 0x30]),
    ]);
    oe.update_expectations(&[Pin::set(State::High)]);
    assert_eq!(rig.step(), Some(Event::Fault(Fault::Write)));
    assert_eq!(rig.robot.phase(), Phase::Fault(Fault::Write));
    assert!(matches!(
        rig.robot.last_error(),
        Some(quadwalk_robot::Pca9685Error::I2c(
            ErrorKind::ArbitrationLoss
        ))
    ));
    i2c.done();
    oe.done();
}

#[test]
fn a_fault_while_walking_stops_all_output_until_re_armed() {
    let mut rig = ready_rig();
    rig.send("w 1 0 0");
    rig.step();
    rig.robot.bus_mut().fail_writes = true;
    assert_eq!(rig.step(), Some(Event::Fault(Fault::Write)));
    assert_eq!(rig.robot.bus().ops.last(), Some(&Op::Disable));
    let n = rig.robot.bus().ops.len();
    for _ in 0..50 {
        assert_eq!(rig.step(), None);
    }
    assert_eq!(rig.robot.bus().ops.len(), n, "no output in the safe state");
    let status = rig.send("?");
    assert!(status.starts_with("ok phase=fault"), "{status}");
    assert!(status.contains("faults=1"), "{status}");

    // Re-arm: the whole boot again, from attach.
    rig.robot.bus_mut().fail_writes = false;
    assert_eq!(rig.send("r"), "ok\n");
    assert_eq!(rig.robot.phase(), Phase::Detached);
    let events = rig.step_until(Event::Ready);
    assert_eq!(events, [Event::Attached, Event::Home, Event::Ready]);
    assert_eq!(rig.robot.bus().ops[n], Op::Attach(101));
}

#[test]
fn disarm_enters_the_safe_state_on_request() {
    let mut rig = ready_rig();
    assert_eq!(rig.send("x"), "ok\n");
    assert_eq!(rig.robot.phase(), Phase::Disarmed);
    assert_eq!(rig.robot.bus().ops.last(), Some(&Op::Disable));
    assert_eq!(rig.step(), None);
    assert_eq!(rig.send("r"), "ok\n");
    assert_eq!(rig.step(), Some(Event::Attached));
}

#[test]
fn late_steps_are_counted_as_overruns() {
    let mut rig = ready_rig();
    assert_eq!(rig.robot.overruns(), 0);
    rig.now_ms += 30;
    rig.step();
    assert_eq!(rig.robot.overruns(), 1);
}
