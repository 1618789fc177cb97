//! The virtual robot over a real pseudo-terminal and over TCP, spoken to by a host client:
//! answers, telemetry, the watchdog in real time, garbage on the line, one TCP client at a time.
// The fixtures are test code too: a failing unwrap is a failing test.
#![allow(clippy::unwrap_used)]

mod common;

use common::{
    CONFIG, Client, PATIENCE, Rng, SETTINGS, answer_seq, assert_contiguous, boot_stand, walk,
};
use quadwalk_core::{Body, BodyState, Command, TickOutput};
use quadwalk_link::{Event, MAX_FRAME, Phase, Report, Request};
use quadwalk_virtual::{Endpoint, Options, Transport, VirtualRobot};
use std::time::Duration;

fn spawn(transport: Transport) -> VirtualRobot {
    VirtualRobot::spawn(Options {
        robot: CONFIG,
        settings: SETTINGS,
        transport,
        faults: quadwalk_virtual::FaultPlan::none(),
        physics: None,
    })
    .unwrap()
}

fn pty() -> VirtualRobot {
    spawn(Transport::Pty { link: None })
}

#[test]
fn a_host_walks_the_robot_over_a_pty_and_a_silent_host_makes_it_stand() {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("robot");
    let robot = spawn(Transport::Pty {
        link: Some(link.clone()),
    });
    let Endpoint::Pty { path, .. } = robot.endpoint().clone() else {
        panic!("not a pty");
    };
    assert!(path.starts_with("/dev/pts/"), "{}", path.display());
    assert_eq!(std::fs::read_link(&link).unwrap(), path);
    assert_eq!(robot.endpoint().port_name(), link.display().to_string());

    let mut host = Client::open(&link.display().to_string());
    host.wait_ready();
    let seq = host.send(Request::Ping {
        host_time_us: 4_242,
    });
    let Report::Pong {
        host_time_us,
        robot_time_us,
        ..
    } = host.answer(seq)
    else {
        panic!("no pong");
    };
    assert_eq!(host_time_us, 4_242);
    assert!(robot_time_us > 200_000, "the robot booted first");

    // Walk, feeding the watchdog every 50 ms for 1.5 s.
    let command = walk(1.0, 0.0);
    let mut acked = Vec::new();
    for _ in 0..30 {
        let seq = host.send(Request::Command {
            command,
            at_step: None,
        });
        match host.answer(seq) {
            Report::Ack { step, .. } => acked.push(step),
            other => panic!("{other:?}"),
        }
        host.collect_for(Duration::from_millis(50));
    }
    assert!(acked.windows(2).all(|w| w[0] < w[1]), "{acked:?}");
    let last_ack = *acked.last().unwrap();

    // Silence: the watchdog fires 250 ms after the last frame, then the robot stands.
    host.wait_for(PATIENCE, |r| {
        matches!(
            r,
            Report::Event {
                event: Event::Watchdog,
                ..
            }
        )
    });
    host.wait_for(PATIENCE, |r| {
        matches!(r, Report::Telemetry(t) if t.tick.state == BodyState::Standing && t.step > last_ack)
    });
    let status = robot.stop().unwrap();
    assert!(!link.exists(), "the link is removed on exit");
    assert_eq!(status.dropped_frames, 0);

    let fired = host
        .events()
        .iter()
        .find_map(|(step, e)| (*e == Event::Watchdog).then_some(*step))
        .unwrap();
    let telemetry = host.telemetry();
    let after: Vec<_> = telemetry.iter().filter(|t| t.step > last_ack).collect();
    assert_contiguous(&telemetry);
    // 250 ms of silence, on the robot's clock (the last frame was taken in at most one step
    // before its ack's step; steps that run late on a loaded machine are later, not fewer).
    let time_of = |step: u64| telemetry.iter().find(|t| t.step == step).unwrap().time_us;
    let silence_us = time_of(fired) - time_of(last_ack);
    let period_us = 1_000_000 / u64::from(SETTINGS.control_rate_hz);
    assert!(
        (250_000 - period_us..=250_000 + 5 * period_us).contains(&silence_us),
        "the watchdog fired {silence_us} µs after the last command took effect"
    );
    let walking = telemetry.iter().find(|t| t.step == fired - 1).unwrap();
    assert_eq!(walking.tick.state, BodyState::Walking);
    let stopped = telemetry.iter().find(|t| t.step == fired).unwrap();
    assert_eq!(stopped.mode, quadwalk_core::Mode::Stand);
    let steering = walking.tick.steering;
    let dt = 1.0 / SETTINGS.control_rate_hz as f32;
    let cycle = CONFIG.gait.stride_m / steering.speed_mps.max(0.1 * CONFIG.gait.max_speed_mps);
    let first = |state| {
        after
            .iter()
            .find(|t| t.step > fired && t.tick.state == state)
            .unwrap()
            .step
    };
    let standing = first(BodyState::Standing);
    let seconds = |steps: u64| steps as f32 * dt;
    assert!(
        seconds(standing - fired) <= cycle,
        "standing {} s after the watchdog; the gait cycle is {cycle} s",
        seconds(standing - fired)
    );
}

#[test]
fn garbage_on_the_pty_changes_nothing_but_the_rejected_count() {
    let robot = pty();
    let mut host = Client::connect(robot.endpoint());
    let ready = host.wait_ready();
    let mut rng = Rng::new(0x0BAD_F00D_0000_0001);
    let mut expected_rejections = 0u32;
    let commands = [
        walk(1.0, 0.0),
        walk(0.4, 0.7),
        walk(-0.5, 0.0),
        boot_stand(),
    ];
    let mut sent = Vec::new();
    for i in 0..160 {
        let len = rng.below(2 * MAX_FRAME as u64) as usize;
        let noise = rng.bytes(len);
        expected_rejections += noise.split(|&b| b == 0).filter(|s| !s.is_empty()).count() as u32;
        host.send_raw(&noise);
        let command = commands[i / 40];
        let seq = host.send(Request::Command {
            command,
            at_step: None,
        });
        sent.push((seq, command));
        host.collect_for(Duration::from_millis(10));
    }
    // Every command answered with an ack: the garbage cost no frame.
    let mut applied: Vec<(u64, Command)> = Vec::new();
    for (seq, command) in sent {
        match host.answer(seq) {
            Report::Ack { step, .. } => applied.push((step, command)),
            other => panic!("{seq}: {other:?}"),
        }
    }
    let last = host.wait_for(
        PATIENCE,
        |r| matches!(r, Report::Telemetry(t) if t.rejected_frames == expected_rejections),
    );
    let Report::Telemetry(last) = last else {
        unreachable!()
    };
    robot.stop().unwrap();
    assert!(expected_rejections > 50, "{expected_rejections}");
    assert!(host.events().iter().all(|(_, e)| *e != Event::Watchdog));

    // The robot ran exactly what a host simulation runs with the acknowledged commands.
    let telemetry: Vec<_> = host
        .telemetry()
        .into_iter()
        .filter(|t| t.step > ready && t.step <= last.step)
        .collect();
    assert_contiguous(&telemetry);
    assert!(telemetry.iter().all(|t| t.phase == Phase::Ready));
    let mut body = Body::new(CONFIG).unwrap();
    let dt = 1.0 / SETTINGS.control_rate_hz as f32;
    let mut walked = false;
    for t in &telemetry {
        let command = applied
            .iter()
            .rev()
            .find(|(step, _)| *step <= t.step)
            .map_or(boot_stand(), |(_, c)| *c);
        let expected = body.tick(dt, &command);
        let got = TickOutput {
            tick: expected.tick,
            ..t.tick
        };
        assert_eq!(got, expected, "step {}", t.step);
        walked |= expected.state == BodyState::Walking;
    }
    assert!(walked);
    // The counts only ever grew.
    assert!(
        host.telemetry()
            .windows(2)
            .all(|w| w[0].rejected_frames <= w[1].rejected_frames)
    );
}

#[test]
fn tcp_serves_one_client_at_a_time_and_the_next_after_a_disconnect() {
    let robot = spawn(Transport::Tcp("127.0.0.1:0".parse().unwrap()));
    let Endpoint::Tcp(addr) = robot.endpoint().clone() else {
        panic!("not tcp");
    };
    assert!(addr.ip().is_loopback() && addr.port() != 0);
    let mut first = Client::connect(robot.endpoint());
    first.wait_ready();
    let seq = first.send(Request::Telemetry { every: 10 });
    assert!(matches!(first.answer(seq), Report::Ack { .. }));

    // A second client waits while the first is connected…
    let mut second = Client::connect(robot.endpoint());
    let waiting = second.send(Request::Ping { host_time_us: 7 });
    second.collect_for(Duration::from_millis(300));
    assert!(second.seen.is_empty(), "{:?}", second.seen);
    let seq = first.send(Request::Ping { host_time_us: 1 });
    assert!(matches!(first.answer(seq), Report::Pong { .. }));

    // …and is served once it is gone, starting at a whole frame.
    drop(first);
    let pong = second.answer(waiting);
    assert!(
        matches!(
            pong,
            Report::Pong {
                host_time_us: 7,
                ..
            }
        ),
        "{pong:?}"
    );
    let seq = second.send(Request::Command {
        command: walk(0.5, 0.0),
        at_step: None,
    });
    assert!(matches!(second.answer(seq), Report::Ack { .. }));
    second.wait_for(PATIENCE, |r| matches!(r, Report::Telemetry(_)));
    assert!(second.seen.iter().any(|r| answer_seq(r) == Some(seq)));
    let status = robot.stop().unwrap();
    assert_eq!(status.phase, Phase::Ready);
    assert_eq!(status.rejected_frames, 0);
}

#[test]
fn the_bus_receives_the_pulses_the_telemetry_reports() {
    let robot = pty();
    let mut host = Client::connect(robot.endpoint());
    host.wait_ready();
    let seq = host.send(Request::Telemetry { every: 0 });
    host.answer(seq);
    // Nothing moves while standing: the bus holds the last telemetry's pulses.
    std::thread::sleep(Duration::from_millis(100));
    let status = robot.stop().unwrap();
    assert!(status.bus.outputs_enabled);
    assert_eq!(status.bus.prescale, Some(CONFIG.pca9685.prescale()));
    let last = host.telemetry().last().copied().unwrap();
    for joint in last.tick.joints.iter().flatten() {
        assert_eq!(status.bus.pulse(joint.channel), Some(joint.pulse_ticks));
    }
    // One burst per step from the home step on (the attach step writes nothing, and a step
    // run late, less than 500 µs after the attach, waits for the oscillator).
    let writes = status.bus.writes;
    assert!(
        (status.steps - 3..status.steps).contains(&writes),
        "{writes} bursts in {} steps",
        status.steps
    );
}

#[test]
fn a_link_path_that_is_a_file_is_refused_and_left_alone() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("robot");
    std::fs::write(&file, "mine").unwrap();
    let result = VirtualRobot::spawn(Options {
        transport: Transport::Pty {
            link: Some(file.clone()),
        },
        ..Options::default()
    });
    assert!(matches!(result, Err(quadwalk_virtual::Error::Link { .. })));
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");
    let result = VirtualRobot::spawn(Options {
        transport: Transport::Tcp("192.0.2.1:4000".parse().unwrap()),
        ..Options::default()
    });
    assert!(matches!(
        result,
        Err(quadwalk_virtual::Error::NotLoopback(_))
    ));
}

/// A virtual robot on a pty with one injected bus fault (`KIND@START+DURATION`), and a host
/// that saw it ready.
fn ready_with_fault(fault: &str) -> (VirtualRobot, Client) {
    let robot = VirtualRobot::spawn(Options {
        robot: CONFIG,
        settings: SETTINGS,
        transport: Transport::Pty { link: None },
        faults: quadwalk_virtual::FaultPlan::new(vec![fault.parse().unwrap()]),
        physics: None,
    })
    .unwrap();
    let mut host = Client::connect(robot.endpoint());
    host.wait_ready();
    (robot, host)
}

/// Arms the robot and waits for the boot to reach ready.
fn arm_until_ready(host: &mut Client) {
    let seq = host.send(Request::Action(quadwalk_link::Action::Arm));
    assert!(matches!(host.answer(seq), Report::Ack { .. }));
    host.wait_for(PATIENCE, |r| {
        matches!(
            r,
            Report::Event {
                event: Event::Ready,
                ..
            }
        )
    });
}

#[test]
fn an_injected_bus_fault_reaches_the_host_in_real_time_and_arm_recovers_once_it_clears() {
    let (robot, mut host) = ready_with_fault("nack@2.5+1");
    let report = host.wait_for(PATIENCE, |r| {
        matches!(
            r,
            Report::Event {
                event: Event::Fault(_),
                ..
            }
        )
    });
    let Report::Event {
        event: Event::Fault(fault),
        ..
    } = report
    else {
        unreachable!()
    };
    assert_eq!(fault.cause, quadwalk_link::BusError::Nack);
    let status = robot.status();
    assert!(!status.bus.outputs_enabled);
    assert!(status.bus_counters.nack >= 9, "{:?}", status.bus_counters);
    assert_eq!(status.reset, quadwalk_link::ResetReason::PowerOn);
    // After the window: Arm boots it again.
    std::thread::sleep(Duration::from_millis(1_200));
    arm_until_ready(&mut host);
    assert!(robot.stop().unwrap().bus.outputs_enabled);
}

#[test]
fn an_injected_hang_resets_the_virtual_robot_into_the_safe_state_with_its_reason() {
    let (robot, mut host) = ready_with_fault("hang@2.5+0.2");
    host.wait_for(PATIENCE, |r| {
        matches!(
            r,
            Report::Event {
                step: 1,
                event: Event::Boot(quadwalk_link::ResetReason::Watchdog),
            }
        )
    });
    host.wait_for(PATIENCE, |r| {
        matches!(r, Report::Telemetry(t) if t.phase == Phase::Disarmed
            && t.reset == quadwalk_link::ResetReason::Watchdog)
    });
    let status = robot.status();
    assert!(!status.bus.outputs_enabled, "OE high after the reset");
    assert_eq!(status.reset, quadwalk_link::ResetReason::Watchdog);
    // Disarmed until the host arms it; then the whole boot.
    std::thread::sleep(Duration::from_millis(300));
    arm_until_ready(&mut host);
    robot.stop().unwrap();
}
