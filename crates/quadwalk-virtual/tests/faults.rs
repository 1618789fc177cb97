//! Every injected fault and what the robot must do about it, on the simulated clock
//! (`quadwalk_virtual::Sim`): servo-bus NACK, timeout, stuck bus and hangs (the hardware
//! watchdog), the link dropped mid-frame, a host flooding commands at 1 kHz or sending nothing,
//! a fall and the stand-up (the simulated IMU), and short soaks. Each test checks the outcome —
//! standing or safe within a bounded number of steps, no out-of-limit pulse, the counters —
//! and the recovery once the fault clears; the per-step checks of `Sim` (`Checks::clean`)
//! hold throughout.
#![allow(
    clippy::unwrap_used,
    reason = "tests: a failed unwrap is a failed test"
)]

use quadwalk_core::{BodyState, Command, Mode, RobotConfig};
use quadwalk_link::{
    Action, BusError, BusOp, Event, Fault, ImuStatus, Phase, Request, ResetReason,
};
use quadwalk_robot::Settings;
use quadwalk_virtual::faults::{FaultKind, FaultPlan, FaultWindow};
use quadwalk_virtual::sim::WATCHDOG_TIMEOUT_US;
use quadwalk_virtual::soak::{soak, soak_seeds};
use quadwalk_virtual::{FallWatch, ImuEvent, ImuEventKind, Sim, SimImu};

const PERIOD_US: u64 = 10_000;

fn config() -> RobotConfig {
    quadwalk_model::Robot::default_robot().config
}

fn window(kind: FaultKind, start_us: u64, duration_us: u64) -> FaultWindow {
    FaultWindow {
        kind,
        start_us,
        duration_us,
    }
}

/// A robot booted to ready (the host pinging every step), then walking.
fn walking(plan: FaultPlan) -> Sim {
    let mut sim = Sim::new(config(), Settings::DEFAULT, plan).unwrap();
    step_until(&mut sim, 1_000, |s| s.robot().phase() == Phase::Ready);
    sim.send(Request::Command {
        command: Command::walk(0.8, 0.2),
        at_step: None,
    });
    keep_alive(&mut sim, 50);
    assert_eq!(sim.robot().command().mode, Mode::Walk);
    sim
}

/// A walking robot ([`walking`]) whose bus fails as `kind` from `after_us` on for
/// `duration_us`; the robot and the fault's start.
fn walking_then(kind: FaultKind, after_us: u64, duration_us: u64) -> (Sim, u64) {
    let mut sim = walking(FaultPlan::none());
    let start = sim.now_us() + after_us;
    sim.plan_mut().push(window(kind, start, duration_us));
    (sim, start)
}

/// Steps (pinging every step) until `done`, at most `limit` steps; the steps it took.
fn step_until(sim: &mut Sim, limit: u64, done: impl Fn(&Sim) -> bool) -> u64 {
    for n in 1..=limit {
        sim.send(Request::Ping { host_time_us: 0 });
        sim.step();
        if done(sim) {
            return n;
        }
    }
    panic!(
        "not within {limit} steps: phase {:?}, events {:?}",
        sim.robot().phase(),
        sim.events()
    );
}

/// Steps `n` times, pinging every step.
fn keep_alive(sim: &mut Sim, n: u64) {
    for _ in 0..n {
        sim.send(Request::Ping { host_time_us: 0 });
        sim.step();
    }
}

fn fault_events(sim: &Sim) -> Vec<Fault> {
    sim.events()
        .iter()
        .filter_map(|(_, e)| match e {
            Event::Fault(f) => Some(*f),
            _ => None,
        })
        .collect()
}

/// Arms after the fault cleared and checks the robot walks again.
fn recovers(sim: &mut Sim) {
    assert!(sim.arm_if_safe().is_some(), "{:?}", sim.robot().phase());
    let steps = step_until(sim, 1_000, |s| s.robot().phase() == Phase::Ready);
    // Attach, 1 s at home, the move to the walking position: about 1.5 s.
    assert!(steps < 300, "{steps} steps to ready");
    assert!(sim.robot().bus().state().outputs_enabled);
    sim.send(Request::Command {
        command: Command::walk(0.5, 0.0),
        at_step: None,
    });
    keep_alive(sim, 100);
    assert_eq!(sim.robot().phase(), Phase::Ready);
    assert_eq!(sim.robot().command().mode, Mode::Walk);
    assert!(sim.checks().clean(), "{:?}", sim.checks());
}

#[test]
fn a_board_that_stops_acknowledging_is_a_fault_within_three_steps_and_arm_recovers() {
    let (mut sim, start) = walking_then(FaultKind::Nack, PERIOD_US, 1_000_000);
    let writes = sim.robot().bus().state().writes;
    let steps = step_until(&mut sim, 1_000, |s| s.robot().phase().is_safe());
    // The steps before the window wrote their pulses; its three failed steps did not (the
    // counters below say three), and the third entered the fault state.
    let before = steps - 3;
    let fault = Fault {
        op: BusOp::Write,
        cause: BusError::Nack,
    };
    assert_eq!(fault_events(&sim), [fault]);
    assert_eq!(sim.robot().phase(), Phase::Fault(fault));
    let state = *sim.robot().bus().state();
    assert!(!state.outputs_enabled, "OE high at once");
    assert!(!state.asleep, "the board cannot be told yet");
    assert!(sim.robot().outputs_off_pending());
    assert_eq!(
        state.writes,
        writes + before,
        "the fault state at the third failed step, nothing written once failing"
    );
    let counters = *sim.robot().bus_counters();
    // Three steps of three tries, and the disable's three tries of two transfers (the first
    // failure ends a try: the all-off write fails, the sleep write fails).
    assert_eq!(counters.nack, 3 * 3 + 3);
    assert_eq!((counters.retries, counters.failed_steps), (3 * 2 + 2, 3));
    assert_eq!(counters.faults, 1);
    // Still gone: the disable is tried every step, and the telemetry counts it.
    keep_alive(&mut sim, 10);
    assert_eq!(sim.robot().bus_counters().nack, 12 + 10 * 3);
    assert_eq!(
        sim.last_telemetry().unwrap().bus,
        *sim.robot().bus_counters()
    );
    // The board answers again: its outputs go off at the next step.
    while sim.now_us() < start + 1_000_000 {
        keep_alive(&mut sim, 1);
    }
    keep_alive(&mut sim, 1);
    assert!(sim.robot().bus().state().asleep);
    assert!(!sim.robot().outputs_off_pending());
    assert_eq!(sim.robot().phase(), Phase::Fault(fault), "until Arm");
    recovers(&mut sim);
    assert_eq!(sim.checks().out_of_limit, 0);
}

#[test]
fn a_blip_shorter_than_the_fault_limit_is_ridden_through_with_the_counters_right() {
    let mut sim = walking(FaultPlan::none());
    // 15 ms of timeouts: one or two steps fail.
    let start = sim.now_us() + PERIOD_US / 2;
    sim.plan_mut()
        .push(window(FaultKind::Timeout, start, 15_000));
    keep_alive(&mut sim, 100);
    assert!(fault_events(&sim).is_empty());
    assert_eq!(sim.robot().phase(), Phase::Ready);
    assert_eq!(sim.robot().command().mode, Mode::Walk);
    let counters = *sim.robot().bus_counters();
    assert!((1..=2).contains(&counters.failed_steps), "{counters:?}");
    // Every try of a failed step timed out; a step the blip ended in may have needed a retry.
    assert!(
        counters.timeout >= counters.failed_steps * 3,
        "{counters:?}"
    );
    assert!(
        counters.timeout <= counters.failed_steps * 3 + 2,
        "{counters:?}"
    );
    assert_eq!(counters.retries, counters.timeout - counters.failed_steps);
    assert_eq!(counters.faults, 0);
    assert_eq!(sim.checks().longest_step_us, 3 * 1_000);
    assert!(sim.checks().clean(), "{:?}", sim.checks());
}

#[test]
fn a_stuck_bus_is_recovered_by_the_driver_counted_and_faults_when_it_stays_stuck() {
    let (mut sim, _) = walking_then(FaultKind::Stuck, PERIOD_US, 500_000);
    step_until(&mut sim, 10, |s| s.robot().phase().is_safe());
    assert_eq!(
        fault_events(&sim),
        [Fault {
            op: BusOp::Write,
            cause: BusError::StuckBus
        }]
    );
    assert_eq!(sim.robot().bus_counters().stuck_bus, 12);
    keep_alive(&mut sim, 60);
    recovers(&mut sim);
}

#[test]
fn a_board_gone_at_power_up_is_a_fault_and_the_boot_completes_once_it_answers() {
    let plan = FaultPlan::new(vec![window(FaultKind::Nack, 0, 2_000_000)]);
    let mut sim = Sim::new(config(), Settings::DEFAULT, plan).unwrap();
    sim.run(3);
    let fault = Fault {
        op: BusOp::Attach,
        cause: BusError::Nack,
    };
    assert_eq!(sim.robot().phase(), Phase::Fault(fault));
    assert_eq!(
        sim.events()[0],
        (1, Event::Boot(ResetReason::PowerOn)),
        "the boot event first"
    );
    assert!(!sim.robot().bus().state().outputs_enabled);
    // Arm too early: the same fault again three steps later.
    sim.arm_if_safe();
    sim.run(3);
    assert_eq!(fault_events(&sim), [fault, fault]);
    while sim.now_us() < 2_000_000 {
        keep_alive(&mut sim, 1);
    }
    recovers(&mut sim);
}

#[test]
fn a_hang_past_the_hardware_watchdog_resets_into_the_safe_state_and_says_why() {
    let (mut sim, start) = walking_then(FaultKind::Hang, PERIOD_US, 200_000);
    let events = sim.events().len();
    step_until(&mut sim, 5, |s| s.checks().resets == 1);
    // The watchdog fires 50 ms into the stalled step.
    assert!(sim.now_us() <= start + PERIOD_US + WATCHDOG_TIMEOUT_US);
    assert!(
        !sim.robot().bus().state().outputs_enabled,
        "OE high at boot"
    );
    assert_eq!(sim.robot().phase(), Phase::Disarmed);
    assert_eq!(sim.robot().steps(), 0);
    // The new robot's first step says why (its first disable may hang again and reset again:
    // every boot says so).
    keep_alive(&mut sim, 1);
    assert_eq!(
        sim.events()[events],
        (1, Event::Boot(ResetReason::Watchdog))
    );
    while sim.now_us() < start + 200_000 {
        keep_alive(&mut sim, 1);
    }
    keep_alive(&mut sim, 2);
    assert_eq!(sim.robot().phase(), Phase::Disarmed, "disarmed until Arm");
    assert!(sim.robot().bus().state().asleep);
    assert_eq!(sim.last_telemetry().unwrap().reset, ResetReason::Watchdog);
    let resets = sim.checks().resets;
    assert!((1..=4).contains(&resets), "{resets}");
    recovers(&mut sim);
}

#[test]
fn a_hang_shorter_than_the_watchdog_is_one_late_step_and_no_reset() {
    let (mut sim, _) = walking_then(FaultKind::Hang, PERIOD_US, 30_000);
    keep_alive(&mut sim, 20);
    assert_eq!(sim.checks().resets, 0);
    assert_eq!(sim.robot().overruns(), 1);
    assert_eq!(sim.checks().hang_overruns, 1);
    assert_eq!(sim.robot().phase(), Phase::Ready);
    assert!(sim.checks().clean(), "{:?}", sim.checks());
}

/// A hang that outlasts six watchdog resets (each new robot's first step, putting the board to
/// sleep, hangs again) and ends 21.3 ms into the seventh boot's first step, where the host's
/// `Arm` and `Disarm` (sent when the last telemetry said disarmed) reach the new robot before
/// its step: the `Disarm`'s disable waits out the hang. Those 21.3 ms are the hang's (the next
/// step is late as after any hang shorter than the watchdog, no overrun), and the boot event
/// comes first, before the `Disarmed` event. The eight-hour soak of seed 303 met this at step
/// 1 191 107 (3 h 19 min 24 s).
#[test]
fn a_hang_that_ends_in_a_disarm_before_the_first_step_is_a_hang_and_the_boot_event_comes_first() {
    let mut sim = walking(FaultPlan::none());
    let next = sim.last_step().start_us + PERIOD_US;
    let reboot = WATCHDOG_TIMEOUT_US + PERIOD_US;
    let end = next + 6 * reboot + 21_265;
    let start = next - 6_042;
    sim.plan_mut()
        .push(window(FaultKind::Hang, start, end - start));
    while sim.checks().resets < 6 {
        sim.step();
    }
    assert_eq!(sim.now_us(), next + 5 * reboot + WATCHDOG_TIMEOUT_US);
    let events = sim.events().len();
    sim.send(Request::Action(Action::Arm));
    sim.send(Request::Action(Action::Disarm));
    sim.step();
    let step = *sim.last_step();
    assert_eq!((step.start_us, step.robot_step), (next + 6 * reboot, 1));
    assert_eq!(
        step.spent_us,
        end - step.start_us + 39,
        "the hang, then the sleep write"
    );
    assert!(step.hung && !step.reset);
    assert_eq!(
        sim.events()[events..],
        [
            (1, Event::Boot(ResetReason::Watchdog)),
            (1, Event::Disarmed)
        ]
    );
    let hang_overruns = sim.checks().hang_overruns;
    sim.step();
    assert_eq!(sim.checks().hang_overruns, hang_overruns + 1);
    keep_alive(&mut sim, 10);
    assert_eq!(sim.robot().phase(), Phase::Disarmed);
    assert!(sim.robot().bus().state().asleep);
    let checks = sim.checks();
    assert!(checks.longest_step_us < PERIOD_US, "{checks:?}");
    assert!(checks.clean(), "{checks:?}");
    recovers(&mut sim);
}

#[test]
fn the_link_dropped_mid_frame_loses_that_frame_only_and_a_silent_host_stops_the_walk() {
    let mut sim = walking(FaultPlan::none());
    let rejected = sim.robot().rejected_frames();
    let (acks, ..) = sim.answers();
    // Half a command frame, then the cable is gone.
    sim.send_truncated(
        Request::Command {
            command: Command::walk(-1.0, 0.0),
            at_step: None,
        },
        20,
    );
    sim.step();
    let silent_from = sim.now_us();
    let steps = {
        let mut n = 0;
        while !sim.events().iter().any(|(_, e)| *e == Event::Watchdog) {
            sim.step();
            n += 1;
            assert!(n <= 30, "the watchdog fires within 250 ms");
        }
        n
    };
    assert!(
        sim.now_us() - silent_from <= 250_000 + PERIOD_US,
        "{steps} steps"
    );
    assert_eq!(sim.robot().command().mode, Mode::Stand);
    // Standing within a gait cycle and the last steps (the default robot's planned walk cycle
    // is 3.7 s at its top speed).
    for _ in 0..500 {
        sim.step();
    }
    assert_eq!(
        sim.robot().body().state(),
        quadwalk_core::BodyState::Standing
    );
    // The cable back: the cut frame was never taken (it ended at the next frame's delimiter);
    // the next frame is.
    let seq = sim.send(Request::Command {
        command: Command::walk(0.3, 0.0),
        at_step: None,
    });
    sim.step();
    assert!(seq > 0);
    assert_eq!(sim.robot().rejected_frames(), rejected + 1);
    assert_eq!(sim.answers().0, acks + 1);
    assert_eq!(sim.robot().command().steering.forward, 0.3);
    assert!(sim.checks().clean(), "{:?}", sim.checks());
}

#[test]
fn a_host_flooding_commands_at_1_khz_gets_every_one_answered_and_no_step_late() {
    let mut sim = walking(FaultPlan::none());
    let (acks, rejections, ..) = sim.answers();
    let mut last = Command::STAND;
    for step in 0..300 {
        for i in 0..10 {
            last = Command::walk(((step * 10 + i) % 200) as f32 / 200.0, 0.1);
            sim.send(Request::Command {
                command: last,
                at_step: None,
            });
        }
        sim.step();
        assert_eq!(*sim.robot().command(), last, "the last to arrive wins");
    }
    let (acks_now, rejections_now, ..) = sim.answers();
    assert_eq!(acks_now - acks, 3_000);
    assert_eq!(rejections_now, rejections);
    assert_eq!(
        sim.robot().dropped_frames(),
        0,
        "the transmit queue kept up"
    );
    assert_eq!(sim.robot().overruns(), 0);
    assert!(sim.checks().clean(), "{:?}", sim.checks());
}

#[test]
fn a_host_that_never_sends_anything_gets_a_robot_standing_ready() {
    let mut sim = Sim::new(config(), Settings::DEFAULT, FaultPlan::none()).unwrap();
    sim.run(1_000);
    assert_eq!(sim.robot().phase(), Phase::Ready);
    assert_eq!(
        sim.robot().body().state(),
        quadwalk_core::BodyState::Standing
    );
    // Standing, not walking: nothing for the watchdog to stop.
    assert!(!sim.events().iter().any(|(_, e)| *e == Event::Watchdog));
    assert_eq!(
        sim.events().iter().map(|(_, e)| *e).collect::<Vec<_>>(),
        [
            Event::Boot(ResetReason::PowerOn),
            Event::Attached,
            Event::Home,
            Event::Ready
        ]
    );
    assert!(sim.checks().clean(), "{:?}", sim.checks());
}

#[test]
fn disarm_during_a_bus_failure_is_safe_and_counted() {
    let (mut sim, _) = walking_then(FaultKind::Timeout, PERIOD_US, 100_000);
    sim.step();
    sim.send(Request::Action(Action::Disarm));
    sim.step();
    assert_eq!(sim.robot().phase(), Phase::Disarmed);
    assert!(!sim.robot().bus().state().outputs_enabled);
    assert!(sim.robot().outputs_off_pending());
    keep_alive(&mut sim, 15);
    assert!(!sim.robot().outputs_off_pending());
    assert!(sim.robot().bus().state().asleep);
    recovers(&mut sim);
}

/// Half a simulated hour of random commands, link noise and bus faults, about 15 s in a debug
/// build (the documented soak, `cargo run --release -p quadwalk-virtual -- --soak 3600`, runs
/// an hour in a few seconds).
#[test]
fn soak_half_a_simulated_hour() {
    let report = soak(config(), Settings::DEFAULT, 1_800, 15).unwrap();
    println!("{report}");
    assert!(report.clean(), "{report}");
    let c = &report.checks;
    assert!(c.steps > 170_000, "{c:?}");
    assert!(
        c.faults > 10 && c.resets > 1,
        "faults happened and were answered: {c:?}"
    );
    assert!(
        report.bus_faults.iter().all(|&n| n > 0),
        "{:?}",
        report.bus_faults
    );
    assert!(report.noise > 100 && report.floods > 0 && report.silences > 0);
    assert!(c.watchdog_stops > 0);
    assert!(
        report.imu_events.iter().all(|&n| n > 0),
        "{:?}",
        report.imu_events
    );
    assert!(c.falls > 0 && c.stand_ups > 0, "{c:?}");
    assert!(c.longest_step_us < PERIOD_US, "{c:?}");
}

/// A robot walking with its IMU, tipped over past the fall limit: it crouches and takes no step
/// while it lies there or while still walking is commanded; set upright and told to stand it
/// gets up once it has been upright for the balance's upright time, and walks again only when
/// commanded to. The fall check (`Checks::fallen_steps`) holds throughout.
#[test]
fn a_fallen_robot_takes_no_step_until_it_is_upright_and_commanded_again() {
    let mut sim = Sim::new(config(), Settings::DEFAULT, FaultPlan::none())
        .unwrap()
        .with_imu(SimImu::new(7));
    step_until(&mut sim, 1_000, |s| s.robot().phase() == Phase::Ready);
    let walk = Request::Command {
        command: Command::walk(0.8, 0.0),
        at_step: None,
    };
    sim.send(walk);
    keep_alive(&mut sim, 100);
    assert_eq!(sim.robot().body().state(), BodyState::Walking);
    assert_eq!(sim.robot().imu_status(), ImuStatus::Ok);
    let tilt = ImuEvent {
        kind: ImuEventKind::Tilt {
            roll_rad: 0.8,
            pitch_rad: 0.0,
        },
        start_us: sim.now_us(),
        duration_us: 2_000_000,
    };
    sim.imu_mut().unwrap().push(tilt);
    step_until(&mut sim, 30, |s| {
        s.robot().body().state() == BodyState::Fallen
    });
    assert_eq!(sim.fall_watch(), FallWatch::Down);
    assert!(sim.events().iter().any(|(_, e)| *e == Event::Fall));
    // Down, still commanded to walk, then upright again: it stays down while walking is held.
    while sim.now_us() < tilt.end_us() + 2_000_000 {
        sim.send(walk);
        keep_alive(&mut sim, 1);
        assert_eq!(sim.robot().body().state(), BodyState::Fallen);
    }
    // Told to stand: it gets up at once (upright for long enough already) and stands.
    sim.send(Request::Command {
        command: Command::STAND,
        at_step: None,
    });
    keep_alive(&mut sim, 1);
    assert_eq!(sim.robot().body().state(), BodyState::Moving);
    assert_eq!(sim.fall_watch(), FallWatch::Stood(Command::STAND));
    step_until(&mut sim, 500, |s| {
        s.robot().body().state() == BodyState::Standing
    });
    assert_eq!(sim.fall_watch(), FallWatch::Stood(Command::STAND));
    // Commanded again: the fall is over and it walks.
    sim.send(walk);
    step_until(&mut sim, 100, |s| {
        s.robot().body().state() == BodyState::Walking
    });
    assert_eq!(sim.fall_watch(), FallWatch::Up);
    let c = sim.checks();
    assert_eq!((c.falls, c.stand_ups, c.fallen_steps), (1, 1, 0), "{c:?}");
    assert!(c.clean(), "{c:?}");
}

/// A handful of fixed seeds beside the half hour, five simulated minutes each on all cores
/// (`soak_seeds`, as the long soak runs them), with the IMU's events and falls.
#[test]
fn soak_fixed_seeds_for_five_simulated_minutes_each() {
    let table = soak_seeds(config(), Settings::DEFAULT, 300, 1..=6, false).unwrap();
    println!("{table}");
    assert!(table.clean(), "{table}");
    assert_eq!(
        table.reports.iter().map(|r| r.seed).collect::<Vec<_>>(),
        [1, 2, 3, 4, 5, 6]
    );
    let total = table.total();
    assert!(total.steps > 6 * 29_000, "{total:?}");
    assert!(total.resets > 0 && total.faults > 0, "{total:?}");
    assert!(total.falls > 0 && total.stand_ups > 0, "{total:?}");
    assert!(
        table
            .reports
            .iter()
            .all(|r| r.imu_events.iter().sum::<u64>() > 0),
        "every seed's IMU had events"
    );
}
