//! Live mode (`--serial PORT`): the viewer as the robot's remote control and monitor.
//!
//! A [`RobotSession`] keeps the held command flowing to the robot (re-sent every
//! [`KEEPALIVE`], so the robot's 250 ms watchdog stays fed while the keys are held), pings for
//! the latency, and turns the robot's telemetry into the ticks the scene, the HUD and the log
//! use: the robot's [`TickOutput`] comes over the link bit for bit, so what is drawn and logged
//! is what the robot commanded, not a host simulation of it. [`RobotSource`] is the window's
//! live mode on it: the operator's controls, the log of the robot's ticks, the calibration
//! panel.
//!
//! [`script`] plays a script on a robot at exact control steps; [`calibration`] is the
//! calibration panel's model (one servo at a time, saved into `calibration.toml`).

pub mod calibration;
pub mod script;

use crate::logio::{Event, LogSession};
use crate::sources::link::{Health, LinkEvent, Port, RobotLink};
use crate::sources::{Source, Status, Steered, TickSink};
use crate::ui::hud;
use calibration::Calibration;
use egui::RichText;
use quadwalk_core::{Command, RobotConfig, TickOutput};
use quadwalk_link::{Phase, Report, Request, Telemetry};
use quadwalk_log::EventLevel;
use std::collections::VecDeque;
use std::path::PathBuf;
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
    /// Events not yet taken for the log.
    fresh: Vec<Event>,
}

impl RobotSession {
    /// Connects to `port`; until the first telemetry arrives the robot is drawn standing.
    pub fn connect(port: Port, config: &RobotConfig) -> Result<RobotSession, crate::Error> {
        let body = quadwalk_core::Body::new(*config).map_err(crate::Error::Config)?;
        let standing = crate::sources::before_first_tick(&body);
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
            fresh: Vec::new(),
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

    /// [`RobotSession::update`] as the window runs it: every telemetry frame recorded into
    /// `log` at the robot's time (its tick and its IMU), with the command the robot ran it on,
    /// and every event queued for the log's next tick; `on_tick` sees each telemetry frame
    /// after it is recorded.
    pub fn update_logged(
        &mut self,
        now: Instant,
        command: &Command,
        log: &mut LogSession,
        mut on_tick: impl FnMut(&Telemetry),
    ) -> Result<(), crate::Error> {
        let mut failure = None;
        self.update(now, command, |t, acked| {
            if let Err(e) = log.record_telemetry(t, acked) {
                failure.get_or_insert(e);
            }
            on_tick(t);
        });
        for event in self.take_events() {
            log.queue_event(event);
        }
        failure.map_or(Ok(()), Err)
    }

    /// The events seen since the last call, for the log's `/events`.
    pub fn take_events(&mut self) -> Vec<Event> {
        std::mem::take(&mut self.fresh)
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
                    self.note(EventLevel::Warning, "robot", format!("refused: {reason}"));
                }
                LinkEvent::Report(Report::Event { step, event }) => {
                    let level = event_level(&event);
                    self.note(level, "robot", format!("step {step}: {event}"));
                }
                LinkEvent::Connected => {
                    self.sent = None;
                    let line = format!("connected to {}", self.link.port());
                    self.note(EventLevel::Info, "link", line);
                }
                LinkEvent::Disconnected(e) => {
                    self.note(EventLevel::Warning, "link", format!("disconnected: {e}"));
                }
                LinkEvent::Report(Report::Pong { .. }) | LinkEvent::Rejected(_) => {}
            }
        }
    }

    fn note(&mut self, level: EventLevel, source: &'static str, line: String) {
        self.events.push_back(line.clone());
        while self.events.len() > EVENT_LINES {
            self.events.pop_front();
        }
        self.fresh.push(Event {
            level,
            source,
            text: line,
        });
    }
}

/// How much a robot's event matters in the log.
pub fn event_level(event: &quadwalk_link::Event) -> EventLevel {
    match event {
        quadwalk_link::Event::Fault(_) | quadwalk_link::Event::Fall => EventLevel::Error,
        quadwalk_link::Event::Watchdog
        | quadwalk_link::Event::Disarmed
        | quadwalk_link::Event::ImuLost(_) => EventLevel::Warning,
        _ => EventLevel::Info,
    }
}

/// The window's live mode on a robot: the operator steers it, its ticks are drawn and logged,
/// and the HUD calibrates its servos.
pub struct RobotSource {
    session: RobotSession,
    steered: Steered,
    calibration: Calibration,
    /// Where the calibration panel saves (`--robot DIR`'s calibration.toml).
    save_to: Option<PathBuf>,
    /// The robot's description: saved calibrations are checked against it.
    urdf: String,
    config: RobotConfig,
}

impl RobotSource {
    /// Steers the robot of `session`, logging to `log`; the calibration panel saves into
    /// `save_to`, checked against the robot of `urdf` and `config`.
    pub fn new(
        session: RobotSession,
        log: LogSession,
        save_to: Option<PathBuf>,
        urdf: String,
        config: RobotConfig,
    ) -> RobotSource {
        RobotSource {
            session,
            steered: Steered::new(log),
            calibration: Calibration::default(),
            save_to,
            urdf,
            config,
        }
    }

    /// Sends the calibration panel's servo moves, and handles its save and done buttons.
    fn serve_calibration(&mut self) {
        let c = &mut self.calibration;
        if let Some(request) = c.move_to_send() {
            self.session.send(request);
        }
        if std::mem::take(&mut c.save_requested) {
            c.status = match &self.save_to {
                Some(path) => match c.save(path, &self.urdf) {
                    Ok(_) => format!("saved {}", path.display()),
                    Err(e) => e.to_string(),
                },
                None => {
                    "start the viewer with --robot DIR to save into DIR/calibration.toml".to_owned()
                }
            };
        }
        if std::mem::take(&mut c.leave_requested) {
            self.session
                .send(Request::Action(quadwalk_link::Action::Arm));
            c.moving = false;
            c.reset_sent();
            c.status = "re-arming: the robot boots back to its walking position".to_owned();
        }
    }
}

impl Source for RobotSource {
    fn title(&self) -> String {
        format!("quadwalk-viewer: robot on {}", self.session.port())
    }

    fn advance(&mut self, dt_s: f64, sink: &mut dyn TickSink) -> Result<(), crate::Error> {
        self.steered.controls.update(dt_s as f32);
        let command = self.steered.controls.command();
        self.serve_calibration();
        let log = &mut self.steered.log;
        self.session
            .update_logged(Instant::now(), &command, log, |t| {
                sink.tick(t.time_us as f64 / 1e6, &t.tick);
            })
    }

    fn current(&self) -> &TickOutput {
        self.session.last()
    }

    fn status(&self) -> Status {
        let telemetry = self.session.telemetry();
        Status {
            name: format!("robot {}", self.session.port()),
            time_s: telemetry.map_or(0.0, |t| t.time_us as f64 / 1e6),
            rate_hz: telemetry.map_or(0, |t| {
                u32::try_from(t.step.saturating_mul(1_000_000) / t.time_us.max(1)).unwrap_or(0)
            }),
            log: self.steered.log.status().to_owned(),
            mode: Some(quadwalk_log::mode_name(self.steered.controls.mode).to_owned()),
        }
    }

    fn panel(&mut self, ui: &mut egui::Ui) {
        let s = &self.session;
        hud::wrapped(ui, RichText::new(format!("robot on {}", s.port())).strong());
        let phase = s.phase().map_or("unknown", |p| p.name());
        hud::wrapped(ui, RichText::new(format!("phase: {phase}")));
        if let Some(t) = &s.telemetry {
            let imu = match t.imu_status {
                quadwalk_link::ImuStatus::Lost(e) => format!("IMU lost ({e}): open loop"),
                quadwalk_link::ImuStatus::Absent => "no IMU: open loop".to_owned(),
                quadwalk_link::ImuStatus::Ok => "IMU ok: balancing".to_owned(),
            };
            hud::wrapped(ui, RichText::new(imu));
        }
        hud::wrapped(ui, RichText::new(s.health.summary()).monospace().small());
        for line in s.events() {
            hud::wrapped(ui, RichText::new(line).small());
        }
        egui::CollapsingHeader::new("calibrate servos")
            .default_open(false)
            .show(ui, |ui| {
                calibration::panel(
                    ui,
                    &mut self.calibration,
                    &self.config,
                    self.save_to.as_deref(),
                );
            });
        ui.separator();
        hud::sliders(
            ui,
            &mut self.steered.controls,
            self.config.gait.max_speed_mps,
        );
    }

    fn steered(&mut self) -> Option<&mut Steered> {
        Some(&mut self.steered)
    }

    fn close(&mut self) {
        // Leave the robot standing rather than walking until its watchdog bites.
        self.session.stand();
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use quadwalk_core::BodyState;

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
