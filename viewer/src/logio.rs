//! The viewer's log files, through `quadwalk-log` (no other module writes or reads one): the
//! log of every run ([`TickLog`]), the window's log session (start, stop, record, the HUD's
//! status line), the same ticks served live to Foxglove (`--foxglove`, [`LiveLog`]) and the
//! conversion of a recorded log back into ticks for the replay.
//!
//! A robot's telemetry ([`LogSession::record_telemetry`]) goes into the log as its tick and its
//! IMU: `/imu` gets every sample and, on a step without one, every change of the IMU's status
//! ([`TickLog::record_imu`]).
//!
//! A replayed tick is rebuilt as a [`TickOutput`] so that the scene and the HUD treat live and
//! recorded runs alike. The log has the joint angles, feet, COM, margin, the body's world
//! pose, the attitude estimate and the levelling (since log version 4), but not the footprint
//! frame's pose; so the legs are recomputed by forward kinematics from the logged joint
//! positions, and a replayed tick's footprint frame *is* the world frame: `world_from_footprint`
//! is the identity and the support polygon is the hull of the stance feet's ground points in
//! the world.

use crate::Error;
use nalgebra::Translation3;
use quadwalk_core::{
    BodyState, Clamp, Command, FootState, Gait, Isometry3, Joint, JointAngles, JointCommand, LegId,
    Measurement, RobotConfig, SupportPolygon, TickOutput, UnitQuaternion, Vector2, Vector3,
    forward_kinematics,
};
use quadwalk_link::{ImuSample, ImuStatus, Telemetry};
use quadwalk_log::live::LiveServer;
use quadwalk_log::{
    EventLevel, LogReader, Recorder, RecorderOptions, RobotInfo, TickRecord, proto,
};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};

/// The robot as the log records it.
#[derive(Clone, Debug)]
pub struct LogRobot {
    /// Robot name.
    pub name: String,
    /// URDF text.
    pub urdf: String,
    /// Calibration TOML text.
    pub calibration: String,
}

impl LogRobot {
    fn info(&self) -> RobotInfo<'_> {
        RobotInfo {
            name: &self.name,
            urdf: &self.urdf,
            calibration: &self.calibration,
            software_version: concat!("quadwalk-viewer ", env!("CARGO_PKG_VERSION")),
        }
    }
}

/// `logs/<UTC timestamp>.mcap` under `dir`, e.g. `logs/2025-12-12T09-50-00Z.mcap`.
pub fn timestamped_path(dir: &Path) -> PathBuf {
    let now = time::OffsetDateTime::now_utc();
    let format =
        time::macros::format_description!("[year]-[month]-[day]T[hour]-[minute]-[second]Z");
    let stamp = now
        .format(&format)
        .unwrap_or_else(|_| now.unix_timestamp().to_string());
    let mut path = dir.join(format!("{stamp}.mcap"));
    // Two logs in the same second get a suffix.
    let mut n = 2;
    while path.exists() {
        path = dir.join(format!("{stamp}-{n}.mcap"));
        n += 1;
    }
    path
}

/// Which IMU readings get an `/imu` message: every sample, and a step without one when the
/// IMU's status (or its error) differs from the last message's (the first step's always).
#[derive(Clone, Copy, Debug, Default)]
struct ImuMessages {
    last: Option<ImuStatus>,
}

impl ImuMessages {
    /// True when a step with `sample` and `status` gets a message; notes the status.
    fn due(&mut self, sample: Option<&ImuSample>, status: ImuStatus) -> bool {
        let changed = self.last != Some(status);
        self.last = Some(status);
        sample.is_some() || changed
    }
}

/// The `/imu` message's `error`: why the IMU was lost, empty unless it was.
fn imu_error(status: ImuStatus) -> String {
    match status {
        ImuStatus::Lost(error) => error.to_string(),
        ImuStatus::Absent | ImuStatus::Ok => String::new(),
    }
}

/// The `/imu` message of tick `tick`'s `sample` and `status` (`error`: [`imu_error`]'s).
fn imu_record<'a>(
    tick: u64,
    sample: Option<&ImuSample>,
    status: ImuStatus,
    error: &'a str,
) -> quadwalk_log::ImuRecord<'a> {
    quadwalk_log::ImuRecord {
        tick,
        gyro_rad_s: sample.map(|s| s.gyro_rad_s),
        accel_m_s2: sample.map(|s| s.accel_m_s2),
        status: status.name(),
        error,
    }
}

/// A run's ticks served live to Foxglove (`--foxglove ADDR`): the channels, messages and log
/// times of its log, over Foxglove's WebSocket protocol, whether or not a file is written.
/// Sending never waits on the network.
pub struct LiveLog {
    server: LiveServer,
    last_command: Option<Command>,
    imu: ImuMessages,
}

impl LiveLog {
    /// Starts serving on `addr` (port 0: any free one); the error names the address.
    pub fn start(addr: SocketAddr, robot: &LogRobot, config: &RobotConfig) -> Result<Self, Error> {
        Ok(LiveLog {
            server: LiveServer::start(addr, &robot.info(), config)?,
            last_command: None,
            imu: ImuMessages::default(),
        })
    }

    /// The address it listens on (the port it got, if 0 was asked for).
    pub fn addr(&self) -> SocketAddr {
        self.server.local_addr()
    }

    /// Sends `tick`, which ran on `command`, at `at_ns`, and before it the command when it
    /// changed: what [`TickLog::record`] writes.
    pub fn record(&mut self, at_ns: u64, command: &Command, tick: &TickOutput) {
        if self.last_command != Some(*command) {
            self.server.record_command(at_ns, command);
            self.last_command = Some(*command);
        }
        self.server.record_tick(at_ns, tick);
    }

    /// Sends an event: what [`TickLog::record_event`] writes.
    pub fn record_event(&mut self, at_ns: u64, event: &Event) {
        self.server
            .record_event(at_ns, event.level, event.source, &event.text);
    }

    /// Sends the IMU's reading of tick `tick` when due: what [`TickLog::record_imu`] writes.
    pub fn record_imu(
        &mut self,
        at_ns: u64,
        tick: u64,
        sample: Option<&ImuSample>,
        status: ImuStatus,
    ) {
        if self.imu.due(sample, status) {
            let error = imu_error(status);
            self.server
                .record_imu(at_ns, &imu_record(tick, sample, status, &error));
        }
    }
}

/// Something that happened to a run, for `/events`: a reset of the robot, a lost link, a
/// fault, why a script stopped.
#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    /// How much it matters.
    pub level: EventLevel,
    /// Who saw it: `robot` (the robot reported it), `link`, `viewer`.
    pub source: &'static str,
    /// What happened, one line.
    pub text: String,
}

/// A log of ticks, as every run writes it: each tick, and before it the command it ran on
/// whenever that changed (`/command` holds each change once, at the tick it took effect).
/// With a [`LiveLog`] ([`TickLog::serve`]) every tick also goes to Foxglove.
pub struct TickLog {
    recorder: Recorder,
    last_command: Option<Command>,
    imu: ImuMessages,
    live: Option<LiveLog>,
}

impl TickLog {
    /// Creates the log at `path` (and its folder).
    pub fn create(path: &Path, robot: &LogRobot, config: &RobotConfig) -> Result<TickLog, Error> {
        TickLog::create_with(path, robot, config, RecorderOptions::default())
    }

    /// Creates the log of a run on the physics at `path`: with the physics channels.
    pub fn create_physics(
        path: &Path,
        robot: &LogRobot,
        config: &RobotConfig,
    ) -> Result<TickLog, Error> {
        let options = RecorderOptions {
            physics: true,
            ..RecorderOptions::default()
        };
        TickLog::create_with(path, robot, config, options)
    }

    fn create_with(
        path: &Path,
        robot: &LogRobot,
        config: &RobotConfig,
        options: RecorderOptions,
    ) -> Result<TickLog, Error> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|source| Error::File {
                path: dir.to_owned(),
                action: "create the log folder",
                source,
            })?;
        }
        let recorder = Recorder::create_with_options(path, &robot.info(), config, options)?;
        Ok(TickLog {
            recorder,
            last_command: None,
            imu: ImuMessages::default(),
            live: None,
        })
    }

    /// Also sends every tick to Foxglove through `live` (none: only the file); it stops with
    /// the log.
    pub fn serve(&mut self, live: Option<LiveLog>) {
        self.live = live;
    }

    /// Records `tick`, which ran on `command`, at `at_ns` (the log's clock, nanoseconds).
    pub fn record(
        &mut self,
        at_ns: u64,
        command: &Command,
        tick: &TickOutput,
    ) -> Result<(), Error> {
        if let Some(live) = self.live.as_mut() {
            live.record(at_ns, command, tick);
        }
        if self.last_command != Some(*command) {
            self.recorder.record_command(at_ns, command)?;
            self.last_command = Some(*command);
        }
        Ok(self.recorder.record_tick(at_ns, tick)?)
    }

    /// Records the IMU's reading of tick `tick` at `at_ns` (after the tick) on `/imu`: its
    /// `sample` (the gyroscope and the accelerometer, body frame) if the step had one, and the
    /// IMU's `status`. A step with a sample is always recorded, one without only when the
    /// status (or its error) changed since the last message of this file, the file's first
    /// step always (and sent to Foxglove when serving).
    pub fn record_imu(
        &mut self,
        at_ns: u64,
        tick: u64,
        sample: Option<&ImuSample>,
        status: ImuStatus,
    ) -> Result<(), Error> {
        if let Some(live) = self.live.as_mut() {
            live.record_imu(at_ns, tick, sample, status);
        }
        if !self.imu.due(sample, status) {
            return Ok(());
        }
        let error = imu_error(status);
        Ok(self
            .recorder
            .record_imu(at_ns, &imu_record(tick, sample, status, &error))?)
    }

    /// Records what the physics measured at `at_ns` (a log made by
    /// [`TickLog::create_physics`]).
    pub fn record_physics(&mut self, at_ns: u64, state: &proto::PhysicsState) -> Result<(), Error> {
        Ok(self.recorder.record_physics(at_ns, state)?)
    }

    /// Records a run's verdict at `at_ns` (a log made by [`TickLog::create_physics`]).
    pub fn record_verdict(&mut self, at_ns: u64, verdict: &proto::Verdict) -> Result<(), Error> {
        Ok(self.recorder.record_verdict(at_ns, verdict)?)
    }

    /// Records `event` at `at_ns` (and sends it to Foxglove when serving).
    pub fn record_event(&mut self, at_ns: u64, event: &Event) -> Result<(), Error> {
        if let Some(live) = self.live.as_mut() {
            live.record_event(at_ns, event);
        }
        Ok(self
            .recorder
            .record_event(at_ns, event.level, event.source, &event.text)?)
    }

    /// The file.
    pub fn path(&self) -> &Path {
        self.recorder.path()
    }

    /// Ticks recorded so far.
    pub fn ticks_recorded(&self) -> u64 {
        self.recorder.ticks_recorded()
    }

    /// Writes the summary and closes the file (and stops serving Foxglove).
    pub fn finish(mut self) -> Result<(), Error> {
        let finished = self.recorder.finish();
        self.live = None;
        Ok(finished?)
    }
}

/// A window's log: on or off (the L key), always finished on stop and on drop. With a
/// [`LiveLog`] ([`LogSession::serve`]) every tick goes to Foxglove, the log on or off.
pub struct LogSession {
    log: Option<TickLog>,
    live: Option<LiveLog>,
    /// Events waiting for the next tick, whose time they are recorded at.
    events: Vec<Event>,
    robot: LogRobot,
    config: RobotConfig,
    /// Folder of new logs (the folder of `--log FILE`, or `logs/`).
    dir: PathBuf,
    /// The first log's path (`--log FILE`), used once.
    first: Option<PathBuf>,
    /// The time of the last tick recorded in the current file.
    last_time_ns: Option<u64>,
    status: String,
    autostart: bool,
    /// New files get the physics channels.
    physics: bool,
}

impl LogSession {
    /// A session writing to `first` (or a timestamped file in `dir`) when started.
    pub fn new(robot: LogRobot, config: RobotConfig, dir: PathBuf, first: Option<PathBuf>) -> Self {
        LogSession {
            log: None,
            live: None,
            events: Vec::new(),
            robot,
            config,
            dir,
            first,
            last_time_ns: None,
            status: "off".to_owned(),
            autostart: true,
            physics: false,
        }
    }

    /// Sends every tick to Foxglove through `live`, whether a log is on or off.
    pub fn serve(&mut self, live: LiveLog) {
        self.live = Some(live);
    }

    /// Do not start logging with the window (`--no-log`); L still starts a log.
    pub fn disable_autostart(&mut self) {
        self.autostart = false;
        self.status = "off (L starts a log)".to_owned();
    }

    /// The run is on the physics: new files get its channels ([`TickLog::create_physics`]).
    pub fn on_physics(&mut self) {
        self.physics = true;
    }

    /// Records what the physics measured at `time_ns`, after the tick of that time (nothing
    /// when off; a session not [`LogSession::on_physics`] has no channel for it).
    pub fn record_physics(
        &mut self,
        time_ns: u64,
        state: &proto::PhysicsState,
    ) -> Result<(), Error> {
        match self.log.as_mut() {
            Some(log) if self.physics => log.record_physics(time_ns, state),
            _ => Ok(()),
        }
    }

    /// Records a run's verdict at `time_ns` (as [`LogSession::record_physics`]).
    pub fn record_verdict(&mut self, time_ns: u64, verdict: &proto::Verdict) -> Result<(), Error> {
        match self.log.as_mut() {
            Some(log) if self.physics => log.record_verdict(time_ns, verdict),
            _ => Ok(()),
        }
    }

    /// True unless [`LogSession::disable_autostart`] was called.
    pub fn autostart(&self) -> bool {
        self.autostart
    }

    /// True while recording.
    pub fn is_on(&self) -> bool {
        self.log.is_some()
    }

    /// The HUD's status line.
    pub fn status(&self) -> &str {
        &self.status
    }

    /// The file being written, if any.
    pub fn path(&self) -> Option<&Path> {
        self.log.as_ref().map(TickLog::path)
    }

    /// Starts a new log file.
    pub fn start(&mut self) -> Result<(), Error> {
        self.stop()?;
        let path = self
            .first
            .take()
            .unwrap_or_else(|| timestamped_path(&self.dir));
        self.log = Some(if self.physics {
            TickLog::create_physics(&path, &self.robot, &self.config)?
        } else {
            TickLog::create(&path, &self.robot, &self.config)?
        });
        self.status = format!("recording {}", path.display());
        self.last_time_ns = None;
        Ok(())
    }

    /// Finishes the current log, if any.
    pub fn stop(&mut self) -> Result<(), Error> {
        if let Some(log) = self.log.take() {
            let ticks = log.ticks_recorded();
            let path = log.path().display().to_string();
            log.finish()?;
            self.status = format!("off (wrote {ticks} ticks to {path})");
        }
        Ok(())
    }

    /// Starts or stops.
    pub fn toggle(&mut self) -> Result<(), Error> {
        if self.is_on() {
            self.stop()
        } else {
            self.start()
        }
    }

    /// Records `event` with the next tick, at that tick's time: an event seen between two
    /// ticks of a robot belongs to the file of the tick after it (a robot that rebooted reports
    /// its boot before its first tick, whose clock starts the new file).
    pub fn queue_event(&mut self, event: Event) {
        self.events.push(event);
    }

    /// Records a robot's telemetry frame, which ran on `command`, at the robot's time: its tick
    /// ([`LogSession::record`]) and its IMU ([`LogSession::record_imu`]).
    pub fn record_telemetry(&mut self, t: &Telemetry, command: &Command) -> Result<(), Error> {
        let time_ns = t.time_us.saturating_mul(1_000);
        self.record(time_ns, command, &t.tick)?;
        self.record_imu(time_ns, t.tick.tick, t.imu.as_ref(), t.imu_status)
    }

    /// Records the IMU's reading of tick `tick` at `time_ns`, after that tick (as
    /// [`TickLog::record_imu`]; to Foxglove when serving, into the file when on).
    pub fn record_imu(
        &mut self,
        time_ns: u64,
        tick: u64,
        sample: Option<&ImuSample>,
        status: ImuStatus,
    ) -> Result<(), Error> {
        if let Some(live) = self.live.as_mut() {
            live.record_imu(time_ns, tick, sample, status);
        }
        match self.log.as_mut() {
            Some(log) => log.record_imu(time_ns, tick, sample, status),
            None => Ok(()),
        }
    }

    /// Records a tick, and before it the queued events and the command when it changed since
    /// the last one recorded.
    ///
    /// A log's time never goes back. A tick at or before the last one recorded — a robot that
    /// restarted its clock (a reboot, or another robot on the port) — finishes the file and
    /// starts a new timestamped one in the same folder, which the tick begins. (A reconnect to
    /// a robot that kept running carries on in the same file: its clock went on, and the gap
    /// is the time the link was down.)
    pub fn record(
        &mut self,
        time_ns: u64,
        command: &Command,
        out: &TickOutput,
    ) -> Result<(), Error> {
        let events = std::mem::take(&mut self.events);
        if let Some(live) = self.live.as_mut() {
            for event in &events {
                live.record_event(time_ns, event);
            }
            live.record(time_ns, command, out);
        }
        if self.log.is_none() {
            return Ok(());
        }
        if self.last_time_ns.is_some_and(|last| time_ns <= last) {
            let previous = self.path().map(|p| p.display().to_string());
            self.start()?;
            if let (Some(previous), Some(path)) = (previous, self.path()) {
                self.status = format!(
                    "recording {} (the robot's clock restarted: {previous} is finished)",
                    path.display()
                );
            }
        }
        self.last_time_ns = Some(time_ns);
        let Some(log) = self.log.as_mut() else {
            return Ok(());
        };
        for event in &events {
            log.record_event(time_ns, event)?;
        }
        log.record(time_ns, command, out)
    }
}

impl Drop for LogSession {
    fn drop(&mut self) {
        let _ = self.stop();
    }
}

/// One replayed tick.
#[derive(Clone, Debug)]
pub struct ReplayFrame {
    /// Log time, seconds: the clock the run showed (a host run's tick `k` at `k / rate`).
    pub time_s: f64,
    /// The tick, rebuilt (see the module docs).
    pub out: TickOutput,
}

/// A log read for replay.
pub struct Replay {
    /// The ticks, in order.
    pub frames: Vec<ReplayFrame>,
    /// The robot the log names, when its files still parse.
    pub robot_name: String,
    /// The control rate estimated from the tick times, Hz.
    pub rate_hz: u32,
}

fn body_state(name: &str) -> BodyState {
    match name {
        "home" => BodyState::Home,
        "moving" => BodyState::Moving,
        "starting" => BodyState::Starting,
        "walking" => BodyState::Walking,
        "stopping" => BodyState::Stopping,
        "fallen" => BodyState::Fallen,
        _ => BodyState::Standing,
    }
}

/// Rebuilds one tick from its record (see the module docs), with `command` the last command
/// received by then; `None` when the record does not hold twelve joints.
///
/// A replayed tick's footprint frame is the world frame: the log holds the body's world pose
/// but not the footprint's, so `world_from_footprint` is the identity and every footprint
/// quantity — the support polygon, the feet's `target_in_footprint_m`, the COM's ground
/// projection — is given in world coordinates, where the scene draws it as it drew the live
/// tick.
pub fn tick_from_record(
    config: &RobotConfig,
    record: &TickRecord,
    command: &Command,
) -> Option<TickOutput> {
    let jc = &record.joint_commands;
    let bs = &record.body_state;
    if jc.joints.len() != 12 {
        return None;
    }
    let mut joints = [[JointCommand::default(); 3]; 4];
    let mut legs =
        [forward_kinematics(&config.geometry, LegId::LeftFront, &JointAngles::default()); 4];
    for leg in LegId::ALL {
        let mut angles = JointAngles::default();
        for joint in Joint::ALL {
            let k = leg.index() * 3 + joint.index();
            let m = &jc.joints[k];
            let clamp = match m.clamp() {
                proto::Clamp::None => Clamp::None,
                proto::Clamp::Low => Clamp::Low,
                proto::Clamp::High => Clamp::High,
            };
            joints[leg.index()][joint.index()] = JointCommand {
                channel: u8::try_from(m.channel).unwrap_or(u8::MAX),
                angle_rad: m.position,
                servo_deg: m.servo_degrees,
                pulse_ticks: u16::try_from(m.pulse).unwrap_or(u16::MAX),
                clamp,
            };
            angles.set(joint, m.position);
        }
        legs[leg.index()] = forward_kinematics(&config.geometry, leg, &angles);
    }
    let pose = bs.pose.unwrap_or_default();
    let p = vector3(pose.position);
    // A missing orientation is the identity (prost's default quaternion is all zeros).
    let q = pose.orientation.unwrap_or(proto::Quaternionf {
        w: 1.0,
        ..Default::default()
    });
    let rotation = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z));
    let world_from_body = Isometry3::from_parts(Translation3::from(p), rotation);
    let mut feet = [FootState::REST; 4];
    let mut ground = Vec::with_capacity(4);
    for (i, foot) in feet.iter_mut().enumerate() {
        foot.position_m = legs[i].foot;
        if let Some(m) = bs.feet.get(i) {
            foot.target_m = vector3(m.target);
            foot.phase = m.phase;
            foot.stance = m.stance;
            foot.reachable = m.reachable;
        }
        // The replay's footprint frame is the world frame (see above).
        foot.target_in_footprint_m = world_from_body
            .transform_point(&foot.target_m.into())
            .coords;
        if foot.stance {
            let world = world_from_body.transform_point(&legs[i].foot.into()).coords;
            ground.push(world.xy());
        }
    }
    let com_m = vector3(bs.com);
    let com_world = world_from_body.transform_point(&com_m.into()).coords;
    Some(TickOutput {
        tick: jc.tick,
        state: body_state(&bs.state),
        gait: Gait::from_name(&bs.gait).unwrap_or(command.gait),
        phase: bs.phase,
        steering: command.steering,
        joints,
        legs,
        feet,
        com_m,
        com_ground_m: com_world.xy(),
        support: SupportPolygon::hull(&ground),
        stability_margin_m: bs.stability_margin,
        compensation_m: bs
            .compensation
            .map_or_else(Vector2::zeros, |c| Vector2::new(c.x, c.y)),
        world_from_body,
        world_from_footprint: Isometry3::identity(),
        ground_speed_mps: bs.ground_speed,
        yaw_rate_rps: 0.0,
        // False in logs of before version 5, which never capped the speed.
        speed_limited: bs.speed_limited,
        // Absent in logs of before version 4: open loop, no levelling.
        measurement: bs.attitude.map(|a| Measurement {
            roll_rad: a.roll,
            pitch_rad: a.pitch,
            roll_rate_rps: a.roll_rate,
            pitch_rate_rps: a.pitch_rate,
        }),
        levelling_rad: bs
            .levelling
            .map_or_else(Vector2::zeros, |l| Vector2::new(l.x, l.y)),
        error: None,
    })
}

/// A logged vector (zero when the message leaves it out).
fn vector3(v: Option<proto::Vector3f>) -> Vector3<f32> {
    v.map_or_else(Vector3::zeros, |v| Vector3::new(v.x, v.y, v.z))
}

/// Reads a log for replay. `fallback` is the configuration used for forward kinematics when
/// the robot files in the log do not parse.
pub fn load_replay(path: &Path, fallback: &RobotConfig) -> Result<Replay, Error> {
    let reader = LogReader::recover(path).map_err(Error::BadLog)?;
    let meta = reader.robot();
    let (config, robot_name) = match quadwalk_model::Robot::from_strs(
        &meta.urdf,
        "log /robot_description",
        &meta.calibration,
        "log calibration",
    ) {
        Ok(robot) => (robot.config, robot.name),
        Err(_) => (*fallback, format!("{} (default geometry)", meta.name)),
    };
    let mut commands: Vec<(u64, Command)> = Vec::new();
    for c in reader.commands() {
        let c = c.map_err(Error::BadLog)?;
        commands.push((c.time_ns, Command::from(&c.message)));
    }
    let mut frames = Vec::new();
    let mut next_command = 0;
    let mut command = Command::STAND;
    for record in reader.ticks() {
        let record = record.map_err(Error::BadLog)?;
        while next_command < commands.len() && commands[next_command].0 <= record.time_ns {
            command = commands[next_command].1;
            next_command += 1;
        }
        let out = tick_from_record(&config, &record, &command).ok_or_else(|| Error::Replay {
            path: path.to_owned(),
            tick: record.joint_commands.tick,
            reason: "it does not hold twelve joints",
        })?;
        frames.push(ReplayFrame {
            time_s: record.time_ns as f64 / 1e9,
            out,
        });
    }
    if frames.is_empty() {
        return Err(Error::EmptyLog {
            path: path.to_owned(),
        });
    }
    let rate_hz = match (frames.first(), frames.last()) {
        (Some(a), Some(b)) if frames.len() > 1 && b.time_s > a.time_s => {
            ((frames.len() - 1) as f64 / (b.time_s - a.time_s)).round() as u32
        }
        _ => 100,
    };
    Ok(Replay {
        frames,
        robot_name,
        rate_hz,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use quadwalk_core::Steering;
    use quadwalk_log::TickMessages;

    #[test]
    fn a_tick_survives_the_log_round_trip() {
        let config = RobotConfig::SEED;
        let mut body = quadwalk_core::Body::new(config).unwrap();
        let walk = Command {
            steering: Steering {
                forward: 1.0,
                ..Steering::STAND
            },
            ..Command::STAND
        };
        // On a slope the IMU measures: the body levels itself.
        let measured = Measurement {
            roll_rad: 0.1,
            pitch_rad: -0.05,
            roll_rate_rps: 0.02,
            pitch_rate_rps: -0.01,
        };
        let mut out = body.tick(0.01, &walk);
        for _ in 0..150 {
            out = body.tick_measured(0.01, &walk, Some(&measured));
        }
        assert_ne!(out.levelling_rad, Vector2::zeros());
        let mut messages = TickMessages::new(&config.geometry);
        messages.update(1_510_000_000, &out);
        let mut record = TickRecord {
            time_ns: 1_510_000_000,
            joint_commands: messages.joint_commands.clone(),
            body_state: messages.body_state.clone(),
        };
        let back = tick_from_record(&config, &record, &walk).unwrap();
        assert_eq!(back.tick, out.tick);
        assert_eq!(back.state, out.state);
        // The attitude estimate and the levelling to the log's 2^-20.
        let m = back.measurement.unwrap();
        let near = |a: f32, b: f32| (a - b).abs() <= 0.5 / 1_048_576.0;
        assert!(near(m.roll_rad, 0.1) && near(m.pitch_rad, -0.05));
        assert!(near(m.roll_rate_rps, 0.02) && near(m.pitch_rate_rps, -0.01));
        assert!((back.levelling_rad - out.levelling_rad).norm() < 1e-6);
        assert_eq!(back.gait, out.gait);
        for leg in LegId::ALL {
            let i = leg.index();
            assert!((back.legs[i].tibia - out.legs[i].tibia).norm() < 1e-6);
            assert!((back.legs[i].foot - out.legs[i].foot).norm() < 1e-6);
            assert_eq!(back.feet[i].stance, out.feet[i].stance);
            for j in 0..3 {
                assert_eq!(back.joints[i][j], out.joints[i][j]);
            }
        }
        let wb = |o: &TickOutput| o.world_from_body.translation.vector;
        assert!((wb(&back) - wb(&out)).norm() < 1e-6);
        // The support polygon is the same hull, placed in the world.
        assert_eq!(back.support.points().len(), out.support.points().len());
        let com_world = out
            .world_from_body
            .transform_point(&out.com_m.into())
            .coords;
        assert!((back.com_ground_m - com_world.xy()).norm() < 1e-6);

        // The clamp is the logged one, whichever side of the servo's range it is on.
        for (k, clamp) in [(0, proto::Clamp::Low), (4, proto::Clamp::High)] {
            record.joint_commands.joints[k].set_clamp(clamp);
        }
        let back = tick_from_record(&config, &record, &walk).unwrap();
        assert_eq!(back.joints[0][0].clamp, Clamp::Low);
        assert_eq!(back.joints[1][1].clamp, Clamp::High);
        assert_eq!(back.joints[1][0].clamp, out.joints[1][0].clamp);
    }

    #[test]
    fn a_tick_without_a_measurement_replays_open_loop() {
        let config = RobotConfig::SEED;
        let mut body = quadwalk_core::Body::new(config).unwrap();
        let out = body.tick(0.01, &Command::STAND);
        let mut messages = TickMessages::new(&config.geometry);
        messages.update(10_000_000, &out);
        let mut record = TickRecord {
            time_ns: 10_000_000,
            joint_commands: messages.joint_commands.clone(),
            body_state: messages.body_state.clone(),
        };
        let back = tick_from_record(&config, &record, &Command::STAND).unwrap();
        assert_eq!(back.measurement, None);
        assert_eq!(back.levelling_rad, Vector2::zeros());
        // A log of before version 4 has no levelling at all: none.
        record.body_state.levelling = None;
        let back = tick_from_record(&config, &record, &Command::STAND).unwrap();
        assert_eq!(back.levelling_rad, Vector2::zeros());
    }

    /// A robot's telemetry in the log: every tick, every IMU sample exactly, and a step without
    /// a sample only when the IMU's status changed (each file's first step always).
    #[test]
    fn a_robots_imu_is_logged_with_every_sample_and_each_change_of_status() {
        use quadwalk_link::{BusCounters, BusError, ImuError, Phase, ResetReason};
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("robot.mcap");
        let robot = LogRobot {
            name: "quadwalk".into(),
            urdf: String::new(),
            calibration: String::new(),
        };
        let config = RobotConfig::SEED;
        let mut session = LogSession::new(robot, config, dir.path().into(), Some(path.clone()));
        session.start().unwrap();
        let mut body = quadwalk_core::Body::new(config).unwrap();
        let lost = ImuStatus::Lost(ImuError::Bus(BusError::Timeout));
        let sample = |k: u64| ImuSample {
            gyro_rad_s: [0.01 * k as f32, -0.02, 0.003],
            accel_m_s2: [0.1, -0.2, 9.81 + 0.001 * k as f32],
        };
        // Steps 1–3 without an IMU, 4–8 with samples (7 missed), 9–10 lost, 11–12 back.
        let mut frames = Vec::new();
        for step in 1..=12u64 {
            let (imu, imu_status) = match step {
                1..=3 => (None, ImuStatus::Absent),
                7 => (None, ImuStatus::Ok),
                9 | 10 => (None, lost),
                _ => (Some(sample(step)), ImuStatus::Ok),
            };
            let t = Telemetry {
                step,
                time_us: step * 10_000,
                phase: Phase::Ready,
                mode: quadwalk_core::Mode::Stand,
                rejected_frames: 0,
                overruns: 0,
                reset: ResetReason::PowerOn,
                bus: BusCounters::default(),
                imu,
                imu_status,
                tick: body.tick(0.01, &Command::STAND),
            };
            session.record_telemetry(&t, &Command::STAND).unwrap();
            frames.push(t);
        }
        session.stop().unwrap();

        let log = LogReader::open(&path).unwrap();
        assert_eq!(log.ticks().count(), 12);
        let imu: Vec<_> = log.imu().map(Result::unwrap).collect();
        let steps: Vec<_> = imu.iter().map(|m| m.time_ns / 10_000_000).collect();
        assert_eq!(steps, [1, 4, 5, 6, 8, 9, 11, 12]);
        for m in &imu {
            let t = &frames[(m.time_ns / 10_000_000 - 1) as usize];
            let msg = &m.message;
            assert_eq!(msg.tick, t.tick.tick);
            assert_eq!(msg.status, t.imu_status.name());
            let v = |v: Option<proto::Vector3f>| v.map(|v| [v.x, v.y, v.z]);
            assert_eq!(v(msg.angular_velocity), t.imu.map(|s| s.gyro_rad_s));
            assert_eq!(v(msg.linear_acceleration), t.imu.map(|s| s.accel_m_s2));
            let error = if t.imu_status == lost {
                "IMU bus: timeout"
            } else {
                ""
            };
            assert_eq!(msg.error, error, "{}", m.time_ns);
        }
    }

    #[test]
    fn timestamped_paths_are_in_the_folder_and_unique() {
        let dir = tempfile::tempdir().unwrap();
        let a = timestamped_path(dir.path());
        assert_eq!(a.parent(), Some(dir.path()));
        assert!(a.to_string_lossy().ends_with("Z.mcap"));
        std::fs::write(&a, b"x").unwrap();
        let b = timestamped_path(dir.path());
        assert_ne!(a, b);
    }

    /// The log test data file `name` (`crates/quadwalk-log/tests/data`), replayed: its
    /// `frames` frames at 100 Hz of the robot `quadwalk`.
    fn replayed(name: &str, frames: usize) -> Replay {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../crates/quadwalk-log/tests/data")
            .join(name);
        let replay = load_replay(&path, &RobotConfig::SEED).unwrap();
        assert_eq!(replay.frames.len(), frames);
        assert_eq!(replay.rate_hz, 100);
        assert_eq!(replay.robot_name, "quadwalk");
        replay
    }

    #[test]
    fn a_log_of_version_1_replays() {
        let replay = replayed("walk-v1.mcap", 150);
        let last = &replay.frames[149];
        assert_eq!(last.out.tick, 150);
        assert!((last.time_s - 1.5).abs() < 1e-9);
        // It walked: the body moved forward, and the feet moved with it.
        let moved = last.out.world_from_body.translation.vector.x
            - replay.frames[0].out.world_from_body.translation.vector.x;
        assert!(moved > 0.05, "{moved}");
        assert_eq!(last.out.gait, quadwalk_core::Gait::Trot);
    }

    /// A log of version 3 (before the IMU): it replays open loop, no levelling.
    #[test]
    fn a_log_of_version_3_replays() {
        let replay = replayed("walk-v3.mcap", 200);
        for frame in &replay.frames {
            assert_eq!(frame.out.measurement, None);
            assert_eq!(frame.out.levelling_rad, Vector2::zeros());
        }
        let last = &replay.frames[199];
        assert_eq!(last.out.tick, 200);
        assert_eq!(last.out.state, BodyState::Walking);
    }
}
