//! Live mode (`--serial PORT`): the viewer as the robot's remote control and monitor.
//!
//! A [`RobotSession`] keeps the held command flowing to the robot (re-sent every
//! [`KEEPALIVE`], so the robot's 250 ms watchdog stays fed while the keys are held), pings for
//! the latency, and turns the robot's telemetry into the ticks the scene, the HUD and the log
//! use: the robot's [`TickOutput`] comes over the link bit for bit, so what is drawn and logged
//! is what the robot commanded, not a host simulation of it.
//!
//! [`run_script`] plays a script on a robot: each change of command is scheduled at an exact
//! control step (`at_step`), so the robot runs the same ticks a headless host run of the script
//! does, and its log — with its clock and tick numbers counted from the script's start, as in a
//! host run — equals the host run's log. Before the script starts, the robot's motion core is
//! started over where the robot stands ([`Action::ResetBody`]): a robot that walked before
//! would otherwise run the script from its earlier pose (and the log would differ in the
//! world pose and everything in world coordinates).

use crate::sources::link::{Health, LinkEvent, Port, RobotLink};
use crate::logio::{self, LogRobot};
use crate::script::Script;
use quadwalk_core::{BodyState, Command, Joint, LegId, RobotConfig, TickOutput};
use quadwalk_link::{Action, Phase, Rejection, Report, Request, SCHEDULE_LEN, Telemetry};
use std::collections::VecDeque;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The held command is re-sent at least this often.
pub const KEEPALIVE: Duration = Duration::from_millis(100);
/// Pings go out this often.
pub const PING_INTERVAL: Duration = Duration::from_millis(500);
/// Lines of robot events the HUD keeps.
const EVENT_LINES: usize = 6;

/// The robot as seen from the viewer.
pub struct RobotSession {
    link: RobotLink,
    /// The link's health.
    pub health: Health,
    last: TickOutput,
    telemetry: Option<Telemetry>,
    sent: Option<(Command, Instant)>,
    last_ping: Option<Instant>,
    /// Commands sent and not yet answered: sequence number → command.
    pending: VecDeque<(u32, Command)>,
    /// The command the robot acknowledged last: what its body runs on.
    acked: Command,
    events: VecDeque<String>,
}

impl RobotSession {
    /// Connects to `port`; until the first telemetry arrives the robot is drawn standing.
    pub fn connect(port: Port, config: &RobotConfig) -> Result<RobotSession, String> {
        let mut body = quadwalk_core::Body::new(*config).map_err(|e| format!("robot: {e}"))?;
        // A standing body's tick, for the picture: any valid time step leaves it as it stands
        // (a zero one would be reported as an error the HUD shows).
        let standing = body.tick(quadwalk_core::MAX_DT_S, &Command::STAND);
        Ok(RobotSession {
            health: Health::new(&port),
            link: RobotLink::connect(port),
            last: standing,
            telemetry: None,
            sent: None,
            last_ping: None,
            pending: VecDeque::new(),
            acked: Command::STAND,
            events: VecDeque::new(),
        })
    }

    /// The port.
    pub fn port(&self) -> &Port {
        self.link.port()
    }

    /// The latest tick the robot reported.
    pub fn last(&self) -> &TickOutput {
        &self.last
    }

    /// The latest telemetry, if any came.
    pub fn telemetry(&self) -> Option<&Telemetry> {
        self.telemetry.as_ref()
    }

    /// The robot's phase, once known.
    pub fn phase(&self) -> Option<Phase> {
        self.telemetry.map(|t| t.phase)
    }

    /// The command the robot runs on (the last one it acknowledged).
    pub fn acked(&self) -> &Command {
        &self.acked
    }

    /// The robot's latest events and rejections, oldest first.
    pub fn events(&self) -> impl Iterator<Item = &str> {
        self.events.iter().map(String::as_str)
    }

    /// Sends a request now.
    pub fn send(&mut self, request: Request) -> u32 {
        self.link.send(request)
    }

    /// Sends `command` when it changed or [`KEEPALIVE`] passed, pings every
    /// [`PING_INTERVAL`], and handles what came in; `on_telemetry` sees every telemetry frame
    /// with the command the robot ran it on.
    pub fn update(
        &mut self,
        now: Instant,
        command: &Command,
        on_telemetry: impl FnMut(&Telemetry, &Command),
    ) {
        let due = self
            .sent
            .is_none_or(|(c, t)| c != *command || now.duration_since(t) >= KEEPALIVE);
        // Only a robot that is up and ready takes commands; before that they would be refused.
        if due && self.health.connected && self.phase() == Some(Phase::Ready) {
            let seq = self.link.send(Request::Command {
                command: *command,
                at_step: None,
            });
            self.remember(seq, *command);
            self.sent = Some((*command, now));
        }
        if self.health.connected
            && self
                .last_ping
                .is_none_or(|t| now.duration_since(t) >= PING_INTERVAL)
        {
            self.link.ping();
            self.last_ping = Some(now);
        }
        self.drain(now, on_telemetry);
    }

    fn remember(&mut self, seq: u32, command: Command) {
        self.pending.push_back((seq, command));
        while self.pending.len() > 64 {
            self.pending.pop_front();
        }
    }

    /// Takes one event into the health and the latest telemetry.
    fn observe(&mut self, event: &LinkEvent, now: Instant) {
        self.health.note(event, now, self.link.host_time_us());
        match event {
            LinkEvent::Report(Report::Telemetry(t)) => {
                self.last = t.tick;
                self.telemetry = Some(*t);
            }
            LinkEvent::Disconnected(_) => self.telemetry = None,
            _ => {}
        }
    }

    /// Sends a stand command: the motion inputs zero, gait and posture as the robot runs them.
    pub fn stand(&mut self) {
        let acked = self.acked;
        let command = Command {
            mode: quadwalk_core::Mode::Stand,
            steering: quadwalk_core::Steering {
                forward: 0.0,
                left: 0.0,
                turn: 0.0,
                ..acked.steering
            },
            ..acked
        };
        self.link.send(Request::Command {
            command,
            at_step: None,
        });
    }

    /// Handles every event that came in.
    pub fn drain(&mut self, now: Instant, mut on_telemetry: impl FnMut(&Telemetry, &Command)) {
        for event in self.link.poll() {
            self.observe(&event, now);
            match event {
                LinkEvent::Report(Report::Telemetry(t)) => on_telemetry(&t, &self.acked),
                LinkEvent::Report(Report::Ack { seq, .. }) => {
                    if let Some(i) = self.pending.iter().position(|(s, _)| *s == seq) {
                        self.acked = self.pending[i].1;
                        self.pending.drain(..=i);
                    }
                }
                LinkEvent::Report(Report::Rejected { seq, reason }) => {
                    self.pending.retain(|(s, _)| *s != seq);
                    self.note(format!("refused: {reason}"));
                }
                LinkEvent::Report(Report::Event { step, event }) => {
                    self.note(format!("step {step}: {event}"));
                }
                LinkEvent::Connected => {
                    self.sent = None;
                    self.note(format!("connected to {}", self.link.port()));
                }
                LinkEvent::Disconnected(e) => self.note(format!("disconnected: {e}")),
                LinkEvent::Report(Report::Pong { .. }) | LinkEvent::Rejected(_) => {}
            }
        }
    }

    fn note(&mut self, line: String) {
        self.events.push_back(line);
        while self.events.len() > EVENT_LINES {
            self.events.pop_front();
        }
    }

    /// Waits until the robot reports [`Phase::Ready`] and stands, handling events as they come;
    /// fails after `timeout`, or at once when the robot is in a safe state.
    fn wait_ready(&mut self, timeout: Duration, stop: &AtomicBool) -> Result<Telemetry, String> {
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
                return Err(format!(
                    "{}: the robot is {} (arm it first)",
                    self.link.port(),
                    t.phase.name()
                ));
            }
            if Instant::now() >= until || stop.load(Ordering::Relaxed) {
                let why = match (&self.telemetry, &self.health.last_error) {
                    (Some(t), _) => format!("it is {} and {}", t.phase.name(), t.tick.state.name()),
                    (None, Some(e)) => e.clone(),
                    (None, None) => "no telemetry came".to_owned(),
                };
                return Err(format!(
                    "{}: the robot was not ready and standing within {:.0} s ({why})",
                    self.link.port(),
                    timeout.as_secs_f64()
                ));
            }
            self.pump_for(Duration::from_millis(20));
        }
    }

    /// Starts the robot's motion core over where it stands ([`Action::ResetBody`]: a fresh
    /// body, its world pose at the origin, as a host run starts), asking again while the robot
    /// is still settling into its stand (a compensated gait's shift decays for a moment after
    /// a stop); the control step the fresh body starts at.
    fn reset_body(&mut self, timeout: Duration, stop: &AtomicBool) -> Result<u64, String> {
        let until = Instant::now() + timeout;
        let port = self.link.port().clone();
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
                            return Err(format!(
                                "{port}: the robot cannot start the script's body: {reason}"
                            ));
                        }
                        refused = Some(reason);
                        break;
                    }
                    _ => {}
                }
            }
            self.pump_for(Duration::from_millis(100));
        }
        Err(match refused {
            Some(reason) => format!(
                "{port}: the robot cannot start the script's body within {:.0} s: {reason}",
                timeout.as_secs_f64()
            ),
            None => format!(
                "{port}: the robot did not answer a body reset within {:.0} s",
                timeout.as_secs_f64()
            ),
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

/// What a scripted run on a robot did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RemoteSummary {
    /// Ticks logged.
    pub ticks: u64,
    /// The robot's control step of the script's first tick.
    pub first_step: u64,
    /// Wall time, seconds.
    pub wall_s: f64,
    /// Telemetry steps lost on the link since it was synchronised ([`Health::lost_steps`]).
    pub lost_steps: u64,
}

/// Refuses a script that cannot run as it is on a robot of configuration `base`: one whose
/// `[settings]` give a key a value other than the robot's (they cannot be sent over the link).
/// Keys equal to the robot's are fine. The error names the file, line and key.
pub fn check_settings(script: &Script, base: &RobotConfig) -> Result<(), String> {
    match script.settings_differing_from(base) {
        Some(difference) => Err(format!(
            "{difference}: a script's [settings] cannot be sent to a robot (drop the key, or set it in the robot's calibration.toml)"
        )),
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
/// changes them is refused ([`check_settings`]).
pub fn run_script(
    port: Port,
    script: &Script,
    base: &RobotConfig,
    rate_hz: u32,
    mcap: &Path,
    robot: &LogRobot,
    stop: &AtomicBool,
) -> Result<RemoteSummary, String> {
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
    let mut log = logio::create(mcap, robot, base)?;
    session.send(Request::Telemetry { every: 1 });
    let mut to_record: VecDeque<(u64, Command)> = changes.clone();
    let mut in_flight: VecDeque<(u32, u64)> = VecDeque::new();
    let mut tick_offset: Option<u64> = None;
    let mut logged = 0u64;
    let mut next_expected = first_step;
    let mut last_ping = Instant::now();
    let mut last_telemetry = Instant::now();
    let mut failure: Option<String> = None;
    while logged < planned && failure.is_none() {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        if last_telemetry.elapsed() > STALL {
            failure = Some(format!(
                "no telemetry from the robot for {} s",
                STALL.as_secs()
            ));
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
        match event {
            LinkEvent::Report(Report::Telemetry(t)) => {
                last_telemetry = Instant::now();
                if t.step < first_step {
                    continue;
                }
                if t.step != next_expected {
                    failure = Some(format!(
                        "telemetry of steps {next_expected}..{} was lost on the link: the log would have a gap",
                        t.step
                    ));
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
                let time_ns = (i + 1).saturating_mul(1_000_000_000) / u64::from(rate_hz);
                if to_record.front().is_some_and(|(at, _)| *at == i)
                    && let Some((_, command)) = to_record.pop_front()
                {
                    log.record_command(time_ns, &command)
                        .map_err(|e| e.to_string())?;
                }
                let mut tick = t.tick;
                tick.tick = tick.tick.saturating_sub(offset);
                log.record_tick(time_ns, &tick).map_err(|e| e.to_string())?;
                logged += 1;
            }
            LinkEvent::Report(Report::Ack { seq, step }) => {
                if let Some(pos) = in_flight.iter().position(|(s, _)| *s == seq) {
                    let (_, at) = in_flight[pos];
                    in_flight.remove(pos);
                    if step != at {
                        failure = Some(format!(
                            "the robot applied a scheduled command at step {step}, not {at} (the link is too slow for a {} ms lead)",
                            LEAD.as_millis()
                        ));
                    }
                }
            }
            LinkEvent::Report(Report::Rejected { seq, reason })
                if in_flight.iter().any(|(s, _)| *s == seq) =>
            {
                failure = Some(format!("the robot refused a script command: {reason}"));
            }
            LinkEvent::Report(Report::Event { step, event })
                if matches!(
                    event,
                    quadwalk_link::Event::Fault(_)
                        | quadwalk_link::Event::Disarmed
                        | quadwalk_link::Event::Watchdog
                ) =>
            {
                failure = Some(format!("the robot reported at step {step}: {event}"));
            }
            LinkEvent::Disconnected(e) => failure = Some(format!("the link went down: {e}")),
            _ => {}
        }
    }
    // Whatever happened, leave the robot standing.
    session.stand();
    session.pump_for(Duration::from_millis(50));
    log.finish().map_err(|e| e.to_string())?;
    if let Some(f) = failure {
        return Err(f);
    }
    Ok(RemoteSummary {
        ticks: logged,
        first_step,
        wall_s: started.elapsed().as_secs_f64(),
        lost_steps: session.health.lost_steps,
    })
}

/// The robot's control rate, estimated from two telemetry frames, when it is not `rate_hz`
/// (within 20 %): the message to show.
fn rate_mismatch(a: &Telemetry, b: &Telemetry, rate_hz: u32) -> Option<String> {
    let steps = b.step.checked_sub(a.step).filter(|s| *s > 0)?;
    let elapsed_us = b.time_us.saturating_sub(a.time_us) as f64;
    let robot_hz = steps as f64 * 1e6 / elapsed_us.max(1.0);
    let ratio = robot_hz / f64::from(rate_hz);
    (!(0.8..=1.25).contains(&ratio)).then(|| {
        format!(
            "the robot runs at about {robot_hz:.0} Hz, the script at {rate_hz} Hz: start the robot at the script's rate"
        )
    })
}

/// Calibration (seed §1.1) from the HUD: move one servo at a time and note where its home,
/// zero and limits are, then write them into `calibration.toml`.
#[derive(Clone, Debug)]
pub struct Calibration {
    /// The servo being moved.
    pub leg: LegId,
    /// Its joint.
    pub joint: Joint,
    /// Where the slider is, servo degrees.
    pub servo_deg: f32,
    /// What was found, per servo.
    pub found: [[quadwalk_model::ServoEdit; 3]; 4],
    /// The last outcome, for the HUD.
    pub status: String,
    sent_deg: Option<(LegId, Joint, f32)>,
    /// The save button was pressed.
    pub save_requested: bool,
    /// The "leave calibration" button was pressed.
    pub leave_requested: bool,
    /// Servo moves are sent (from the first "move" until "done").
    pub moving: bool,
}

impl Default for Calibration {
    fn default() -> Self {
        Calibration {
            leg: LegId::LeftFront,
            joint: Joint::Coax,
            servo_deg: 135.0,
            found: [[quadwalk_model::ServoEdit::default(); 3]; 4],
            status: String::new(),
            sent_deg: None,
            save_requested: false,
            leave_requested: false,
            moving: false,
        }
    }
}

/// A calibration field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// `home`.
    Home,
    /// `zero`.
    Zero,
    /// `min`.
    Min,
    /// `max`.
    Max,
}

impl Calibration {
    /// Notes the slider's degrees as `field` of the selected servo.
    pub fn set(&mut self, field: Field) {
        let e = &mut self.found[self.leg.index()][self.joint.index()];
        let v = Some(self.servo_deg);
        match field {
            Field::Home => e.home = v,
            Field::Zero => e.zero = v,
            Field::Min => e.min = v,
            Field::Max => e.max = v,
        }
    }

    /// The servo move to send, while moving, when the slider or the servo changed since the
    /// last one.
    pub fn move_to_send(&mut self) -> Option<Request> {
        if !self.moving {
            return None;
        }
        let now = (self.leg, self.joint, self.servo_deg);
        if self.sent_deg == Some(now) {
            return None;
        }
        self.sent_deg = Some(now);
        Some(Request::ServoMove {
            leg: self.leg,
            joint: self.joint,
            servo_deg: self.servo_deg,
        })
    }

    /// Forgets what was sent (after the robot left calibration, the next move is sent again).
    pub fn reset_sent(&mut self) {
        self.sent_deg = None;
    }

    /// The edits found so far, by joint name.
    pub fn edits(&self) -> Vec<(&'static str, quadwalk_model::ServoEdit)> {
        LegId::ALL
            .iter()
            .flat_map(|&leg| {
                Joint::ALL.iter().map(move |&joint| {
                    (
                        leg.joint_name(joint),
                        self.found[leg.index()][joint.index()],
                    )
                })
            })
            .filter(|(_, e)| !e.is_empty())
            .collect()
    }

    /// Writes the edits into the robot's `calibration.toml` at `path` (keeping its comments),
    /// checked against `urdf`; returns the new text.
    pub fn save(&self, path: &Path, urdf: &str) -> Result<String, String> {
        let edits = self.edits();
        if edits.is_empty() {
            return Err("nothing to save: set home, zero or a limit first".to_owned());
        }
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        let name = path.display().to_string();
        let new = quadwalk_model::edit_calibration(urdf, &text, &name, &edits)
            .map_err(|e| e.to_string())?;
        std::fs::write(path, &new).map_err(|e| format!("{name}: cannot write: {e}"))?;
        Ok(new)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn before_the_robot_answers_the_session_stands_without_an_error_and_says_what_it_waits_for() {
        let session =
            RobotSession::connect(Port::parse("/nonexistent/ttyQW"), &RobotConfig::SEED).unwrap();
        assert_eq!(session.last().error, None);
        assert_eq!(session.last().state, BodyState::Standing);
        assert!(session.telemetry().is_none());
        assert!(
            session
                .health
                .summary()
                .starts_with("waiting for the robot on /nonexistent/ttyQW"),
            "{}",
            session.health.summary()
        );
    }
}
