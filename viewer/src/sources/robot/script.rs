//! A script played on a robot: each change of command is scheduled at an exact control step
//! (`at_step`), so the robot runs the same ticks a headless host run of the script does, and
//! its log — with its clock and tick numbers counted from the script's start, as in a host run
//! — equals the host run's log. Before the script starts, the robot's motion core is started
//! over where the robot stands ([`Action::ResetBody`]): a robot that walked before would
//! otherwise run the script from its earlier pose (and the log would differ in the world pose
//! and everything in world coordinates).

use super::{KEEPALIVE, PING_INTERVAL, RobotSession};
use crate::logio::{self, Event, LogRobot};
use crate::script::Script;
use crate::sources::link::{LinkEvent, Port};
use crate::sources::sim::tick_time_ns;
use crate::{Error, RobotError};
use quadwalk_core::{BodyState, Command, RobotConfig};
use quadwalk_link::{Action, Phase, Rejection, Report, Request, SCHEDULE_LEN, Telemetry};
use quadwalk_log::EventLevel;
use std::collections::VecDeque;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// What a scripted run on a robot did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RemoteSummary {
    /// Ticks logged.
    pub ticks: u64,
    /// The robot's control step of the script's first tick.
    pub first_step: u64,
    /// Wall time, seconds.
    pub wall_s: f64,
    /// Telemetry steps lost on the link since it was synchronised
    /// ([`Health::lost_steps`](crate::sources::link::Health::lost_steps)).
    pub lost_steps: u64,
}

/// Refuses a script that cannot run as it is on a robot of configuration `base`: one whose
/// `[settings]` give a key a value other than the robot's (they cannot be sent over the link).
/// Keys equal to the robot's are fine. The error names the file, line and key.
fn check_settings(script: &Script, base: &RobotConfig) -> Result<(), RobotError> {
    match script.settings_differing_from(base) {
        Some(difference) => Err(RobotError::Settings(difference)),
        None => Ok(()),
    }
}

/// How far ahead of its step a scheduled command is sent.
const LEAD: Duration = Duration::from_millis(500);
/// A scripted run gives up when the robot sends no telemetry for this long.
const STALL: Duration = Duration::from_secs(3);

/// Plays `script` on the robot at `port` and logs the robot's ticks to `mcap` (see the module
/// docs). The robot must be at the script's control rate and have the same robot description
/// and gait settings; a script's `[settings]` cannot be sent over the link, so a script that
/// changes them is refused (exit code 2, naming the file, line and key). With `live`
/// (`--foxglove`) the robot's ticks are also served to Foxglove as they are logged.
#[allow(clippy::too_many_arguments)] // the run's settings, each its own flag
pub fn run_script(
    port: Port,
    script: &Script,
    base: &RobotConfig,
    rate_hz: u32,
    mcap: &Path,
    robot: &LogRobot,
    live: Option<logio::LiveLog>,
    stop: &AtomicBool,
) -> Result<RemoteSummary, Error> {
    check_settings(script, base)?;
    let started = Instant::now();
    let mut session = RobotSession::connect(port, base)?;
    let ready = session.wait_ready(Duration::from_secs(30), stop)?;
    // A host run starts from a fresh body: so does the robot's, whatever it did before.
    let fresh_step = session.reset_body(Duration::from_secs(3), stop)?;
    let planned = script.ticks(rate_hz);
    let lead_steps = (LEAD.as_secs_f64() * f64::from(rate_hz)).ceil() as u64;
    let first_step = fresh_step + lead_steps;
    // The command of every script tick that changes it, as a host run applies them.
    let mut changes: VecDeque<(u64, Command)> = VecDeque::new();
    let mut previous: Option<Command> = None;
    for i in 0..planned {
        let command = script.command_at(i as f64 / f64::from(rate_hz));
        if previous != Some(command) {
            changes.push_back((i, command));
            previous = Some(command);
        }
    }
    let mut log = logio::TickLog::create(mcap, robot, base)?;
    log.serve(live);
    session.send(Request::Telemetry { every: 1 });
    let mut in_flight: VecDeque<(u32, u64)> = VecDeque::new();
    let mut tick_offset: Option<u64> = None;
    let mut logged = 0u64;
    let mut next_expected = first_step;
    let mut last_ping = Instant::now();
    let mut last_telemetry = Instant::now();
    let mut failure: Option<RobotError> = None;
    while logged < planned && failure.is_none() {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        if last_telemetry.elapsed() > STALL {
            failure = Some(RobotError::Stalled(STALL.as_secs()));
            break;
        }
        let now_step = session.telemetry().map_or(ready.step, |t| t.step);
        // Schedule what is due within the lead, as long as the robot has room.
        while let Some(&(i, command)) = changes.front() {
            let at = first_step + i;
            if at > now_step + 2 * lead_steps || in_flight.len() >= SCHEDULE_LEN {
                break;
            }
            let seq = session.send(Request::Command {
                command,
                at_step: Some(at),
            });
            in_flight.push_back((seq, at));
            changes.pop_front();
        }
        if last_ping.elapsed() >= KEEPALIVE {
            session.link.ping();
            last_ping = Instant::now();
        }
        let Some(event) = session.link.wait(Duration::from_millis(50)) else {
            continue;
        };
        session.observe(&event, Instant::now());
        if let LinkEvent::Report(Report::Event { step, event }) = &event {
            let event = Event {
                level: super::event_level(event),
                source: "robot",
                text: format!("step {step}: {event}"),
            };
            log.record_event(tick_time_ns(logged, rate_hz), &event)?;
        }
        match event {
            LinkEvent::Report(Report::Telemetry(t)) => {
                last_telemetry = Instant::now();
                if t.step < first_step {
                    continue;
                }
                if t.step != next_expected {
                    failure = Some(RobotError::Lost {
                        from: next_expected,
                        to: t.step,
                    });
                    break;
                }
                next_expected += 1;
                let i = t.step - first_step;
                if i == 0
                    && let Some(problem) = rate_mismatch(&ready, &t, rate_hz)
                {
                    failure = Some(problem);
                    break;
                }
                let offset = *tick_offset.get_or_insert(t.tick.tick.saturating_sub(1));
                let mut tick = t.tick;
                tick.tick = tick.tick.saturating_sub(offset);
                // As a host run logs it: tick k at k / rate, after the command it ran on.
                let command = script.command_at(i as f64 / f64::from(rate_hz));
                log.record(tick_time_ns(i + 1, rate_hz), &command, &tick)?;
                log.record_imu(
                    tick_time_ns(i + 1, rate_hz),
                    tick.tick,
                    t.imu.as_ref(),
                    t.imu_status,
                )?;
                logged += 1;
            }
            LinkEvent::Report(Report::Ack { seq, step }) => {
                if let Some(pos) = in_flight.iter().position(|(s, _)| *s == seq) {
                    let (_, at) = in_flight[pos];
                    in_flight.remove(pos);
                    if step != at {
                        failure = Some(RobotError::Late {
                            step,
                            at,
                            lead_ms: LEAD.as_millis(),
                        });
                    }
                }
            }
            LinkEvent::Report(Report::Rejected { seq, reason })
                if in_flight.iter().any(|(s, _)| *s == seq) =>
            {
                failure = Some(RobotError::Refused(reason));
            }
            LinkEvent::Report(Report::Event { step, event })
                if matches!(
                    event,
                    quadwalk_link::Event::Fault(_)
                        | quadwalk_link::Event::Disarmed
                        | quadwalk_link::Event::Watchdog
                ) =>
            {
                failure = Some(RobotError::Reported { step, event });
            }
            LinkEvent::Disconnected(e) => failure = Some(RobotError::LinkDown(e)),
            _ => {}
        }
    }
    // Whatever happened, leave the robot standing, and say in the log why the run stopped.
    session.stand();
    session.pump_for(Duration::from_millis(50));
    if let Some(f) = &failure {
        let event = Event {
            level: EventLevel::Error,
            source: "viewer",
            text: format!("the script stopped: {f}"),
        };
        log.record_event(tick_time_ns(logged, rate_hz), &event)?;
    }
    log.finish()?;
    if let Some(f) = failure {
        return Err(f.into());
    }
    Ok(RemoteSummary {
        ticks: logged,
        first_step,
        wall_s: started.elapsed().as_secs_f64(),
        lost_steps: session.health.lost_steps,
    })
}

/// The robot's control rate, estimated from two telemetry frames, when it is not `rate_hz`
/// (within 20 %).
fn rate_mismatch(a: &Telemetry, b: &Telemetry, rate_hz: u32) -> Option<RobotError> {
    let steps = b.step.checked_sub(a.step).filter(|s| *s > 0)?;
    let elapsed_us = b.time_us.saturating_sub(a.time_us) as f64;
    let robot_hz = steps as f64 * 1e6 / elapsed_us.max(1.0);
    let ratio = robot_hz / f64::from(rate_hz);
    (!(0.8..=1.25).contains(&ratio)).then_some(RobotError::Rate {
        robot_hz,
        script_hz: rate_hz,
    })
}

/// The scripted run's side of the session.
impl RobotSession {
    /// Waits until the robot reports [`Phase::Ready`] and stands, handling events as they come;
    /// fails after `timeout`, or at once when the robot is in a safe state.
    fn wait_ready(
        &mut self,
        timeout: Duration,
        stop: &AtomicBool,
    ) -> Result<Telemetry, RobotError> {
        let until = Instant::now() + timeout;
        loop {
            if let Some(t) = self.telemetry
                && t.phase == Phase::Ready
                && t.tick.state == BodyState::Standing
            {
                return Ok(t);
            }
            if let Some(t) = self.telemetry
                && matches!(t.phase, Phase::Fault(_) | Phase::Disarmed)
            {
                return Err(RobotError::Safe {
                    port: self.link.port().to_string(),
                    phase: t.phase.name(),
                });
            }
            if Instant::now() >= until || stop.load(Ordering::Relaxed) {
                let why = match (&self.telemetry, &self.health.last_error) {
                    (Some(t), _) => format!("it is {} and {}", t.phase.name(), t.tick.state.name()),
                    (None, Some(e)) => e.to_string(),
                    (None, None) => "no telemetry came".to_owned(),
                };
                return Err(RobotError::NotReady {
                    port: self.link.port().to_string(),
                    secs: timeout.as_secs_f64(),
                    why,
                });
            }
            self.pump_for(Duration::from_millis(20));
        }
    }

    /// Starts the robot's motion core over where it stands ([`Action::ResetBody`]: a fresh
    /// body, its world pose at the origin, as a host run starts), asking again while the robot
    /// is still settling into its stand (a compensated gait's shift decays for a moment after
    /// a stop); the control step the fresh body starts at.
    fn reset_body(&mut self, timeout: Duration, stop: &AtomicBool) -> Result<u64, RobotError> {
        let until = Instant::now() + timeout;
        let port = self.link.port().to_string();
        let mut refused = None;
        while Instant::now() < until && !stop.load(Ordering::Relaxed) {
            let seq = self.link.send(Request::Action(Action::ResetBody));
            let answer_by = Instant::now() + Duration::from_millis(500);
            while let Some(left) = answer_by.checked_duration_since(Instant::now()) {
                let Some(event) = self.link.wait(left) else {
                    break;
                };
                self.observe(&event, Instant::now());
                match event {
                    LinkEvent::Report(Report::Ack { seq: s, step }) if s == seq => {
                        return Ok(step);
                    }
                    LinkEvent::Report(Report::Rejected { seq: s, reason }) if s == seq => {
                        if reason != Rejection::NotStanding {
                            return Err(RobotError::NoReset { port, reason });
                        }
                        refused = Some(reason);
                        break;
                    }
                    _ => {}
                }
            }
            self.pump_for(Duration::from_millis(100));
        }
        Err(RobotError::ResetTimeout {
            port,
            secs: timeout.as_secs_f64(),
            why: match refused {
                Some(reason) => reason.to_string(),
                None => "no answer came".to_owned(),
            },
        })
    }

    /// Handles events for `duration`, then pings if one is due (the watchdog stays fed).
    fn pump_for(&mut self, duration: Duration) {
        let until = Instant::now() + duration;
        while let Some(left) = until.checked_duration_since(Instant::now()) {
            let Some(event) = self.link.wait(left) else {
                break;
            };
            self.observe(&event, Instant::now());
        }
        let now = Instant::now();
        if self
            .last_ping
            .is_none_or(|t| now.duration_since(t) >= PING_INTERVAL / 5)
        {
            self.link.ping();
            self.last_ping = Some(now);
        }
    }
}
