//! A [`Trial`]: the core's body steering the simulated robot, tick by tick, judged.
//!
//! Each control tick the core ticks once, its twelve pulses go to the servos by channel
//! ([`Physics::set_pulses`], exactly what `quadwalk-robot` writes to the PCA9685), and the
//! physics runs the steps of one control period, every one of them watched by the [`Judge`].
//! The core's own idea of where the body is (its `world_from_body`, dead reckoning from the
//! steering) is the odometry the verdict compares the true body with.
//!
//! With feedback on ([`Trial::set_feedback`]) the simulated IMU closes the loop as on the
//! robot: each tick the IMU's mean over the last period goes through the core's attitude filter
//! ([`Attitude`], aligned on the first reading, as `quadwalk-robot` does) and its estimate into
//! [`Body::tick_measured`]. The virtual robot (`quadwalk-virtual --physics`) runs the whole
//! robot application on the same IMU instead.

use crate::imu::ImuReading;
use crate::physics::{CHANNELS, MeasuredState, Physics, PhysicsError, PhysicsParams};
use crate::verdict::{ContactStats, FallRule, Judge, Track, Verdict};
use quadwalk_core::{Attitude, Body, BodyState, Command, Gait, Steering, TickOutput};
use quadwalk_model::Robot;

/// The core and the physics in step. See the module documentation.
pub struct Trial {
    body: Body,
    rig: Rig,
    dt_s: f32,
    last: TickOutput,
    /// The attitude filter while feedback is on.
    feedback: Option<Attitude>,
    /// The IMU reading the last tick's filter took, with feedback on.
    fed: Option<ImuReading>,
}

/// The physics, judged: what the board puts out drives it for one control period at a time,
/// every physics step watched by the [`Judge`], the core's tick of that period giving the
/// odometry and the gait to compare with. Whoever runs the core (a [`Trial`], the virtual
/// robot's application on its simulated board) hands each period to [`Rig::period`].
pub struct Rig {
    physics: Physics,
    judge: Judge,
    odometry: Track,
    gait: GaitCount,
    last_tick: u64,
    /// The mean IMU reading of the last period.
    imu_mean: ImuReading,
}

impl Rig {
    /// Judges `physics` by `rule` from its state now on.
    pub fn new(physics: Physics, rule: FallRule) -> Rig {
        let mut judge = Judge::new(rule);
        let s = physics.state();
        let imu = s.imu;
        judge.observe(s, physics.ground_height(s.position_m[0], s.position_m[1]));
        Rig {
            physics,
            judge,
            odometry: Track::default(),
            gait: GaitCount::default(),
            last_tick: 0,
            imu_mean: imu,
        }
    }

    /// One control period of `dt_s`: the board's `pulses` (its outputs on or off) after the
    /// core's tick `out`, which ran on them. The physics runs the steps that bring it to the
    /// period's end (drift-free). A tick count that goes back (the core restarted: a processor
    /// reset, a re-home, a body reset) restarts the odometry and the true body's track with it:
    /// the verdict's distances and headings are those of the core's latest run, its falls, tilt
    /// and slip those of the whole.
    pub fn period(
        &mut self,
        out: &TickOutput,
        pulses: &[u16; CHANNELS],
        outputs_enabled: bool,
        dt_s: f64,
    ) {
        if out.tick < self.last_tick {
            self.odometry = Track::default();
            self.judge.restart_track();
        }
        self.last_tick = out.tick;
        push_pose(&mut self.odometry, out);
        self.physics.set_pulses(pulses);
        self.physics.set_outputs_enabled(outputs_enabled);
        let end = self.physics.state().time_s + dt_s;
        let target = (end / f64::from(self.physics.dt())).round() as u64;
        let mut sum = ImuReading::default();
        let mut n = 0u32;
        while self.physics.state().steps < target {
            self.physics.step();
            let s = self.physics.state();
            for (a, b) in sum.accel_m_s2.iter_mut().zip(s.imu.accel_m_s2) {
                *a += b;
            }
            for (a, b) in sum.gyro_rad_s.iter_mut().zip(s.imu.gyro_rad_s) {
                *a += b;
            }
            n += 1;
            self.judge.observe(
                s,
                self.physics.ground_height(s.position_m[0], s.position_m[1]),
            );
            if out.tick > 0 {
                self.gait.observe(out, s);
            }
        }
        if n > 0 {
            let k = 1.0 / n as f32;
            self.imu_mean = ImuReading {
                accel_m_s2: sum.accel_m_s2.map(|v| v * k),
                gyro_rad_s: sum.gyro_rad_s.map(|v| v * k),
            };
        }
    }

    /// The state measured at the latest physics step.
    pub fn state(&self) -> &MeasuredState {
        self.physics.state()
    }

    /// The mean of the IMU's samples over the last control period: what an IMU whose
    /// low-pass filter averages over a control period gives the robot once a tick (a single
    /// sample, always at the same phase of the servos' 100 Hz kicks, is biased).
    pub fn imu_period_mean(&self) -> ImuReading {
        self.imu_mean
    }

    /// The physics.
    pub fn physics(&self) -> &Physics {
        &self.physics
    }

    /// The physics, to push the robot.
    pub fn physics_mut(&mut self) -> &mut Physics {
        &mut self.physics
    }

    /// The judge so far.
    pub fn judge(&self) -> &Judge {
        &self.judge
    }

    /// The verdict so far.
    pub fn verdict(&self) -> Verdict {
        Verdict {
            contact: self.gait.stats(),
            ..self.judge.verdict(&self.odometry)
        }
    }
}

/// The true body's tilt over part of a run ([`Trial::run_measuring_tilt`]), radians; all zero
/// when nothing was measured.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TiltStats {
    /// The mean roll and pitch: the body's attitude with the gait's rocking averaged out.
    pub mean_attitude_rad: [f32; 2],
    /// The mean attitude's tilt (`acos(cos roll · cos pitch)` of the means): how far from
    /// level the body is held.
    pub mean_attitude_tilt_rad: f32,
    /// The mean tilt, rocking included.
    pub mean_rad: f32,
    /// The 95th percentile.
    pub p95_rad: f32,
    /// The largest.
    pub max_rad: f32,
}

impl TiltStats {
    /// Of `(tilt, roll, pitch)` samples.
    fn of(samples: &[(f32, f32, f32)]) -> TiltStats {
        if samples.is_empty() {
            return TiltStats::default();
        }
        let n = samples.len();
        let mean = |f: fn(&(f32, f32, f32)) -> f32| {
            (samples.iter().map(|s| f64::from(f(s))).sum::<f64>() / n as f64) as f32
        };
        let (roll, pitch) = (mean(|s| s.1), mean(|s| s.2));
        let mut tilts: Vec<f32> = samples.iter().map(|s| s.0).collect();
        tilts.sort_by(f32::total_cmp);
        TiltStats {
            mean_attitude_rad: [roll, pitch],
            mean_attitude_tilt_rad: (roll.cos() * pitch.cos()).clamp(-1.0, 1.0).acos(),
            mean_rad: mean(|s| s.0),
            p95_rad: tilts[(n * 95 / 100).min(n - 1)],
            max_rad: tilts[n - 1],
        }
    }
}

/// Samples of feet against the core's gait (see [`ContactStats`]).
#[derive(Clone, Copy, Debug, Default)]
struct GaitCount {
    stance: u64,
    stance_on: u64,
    swing: u64,
    swing_on: u64,
    stance_slip_sum: f64,
}

impl GaitCount {
    fn observe(&mut self, out: &TickOutput, s: &MeasuredState) {
        for (planned, foot) in out.feet.iter().zip(&s.feet) {
            if planned.stance {
                self.stance += 1;
                if foot.on {
                    self.stance_on += 1;
                    self.stance_slip_sum += f64::from(foot.slip_speed_m_s);
                }
            } else {
                self.swing += 1;
                self.swing_on += u64::from(foot.on);
            }
        }
    }

    fn stats(&self) -> Option<ContactStats> {
        let fraction = |n: u64, of: u64| if of > 0 { n as f32 / of as f32 } else { 0.0 };
        (self.stance + self.swing > 0).then(|| ContactStats {
            stance_on: fraction(self.stance_on, self.stance),
            swing_on: fraction(self.swing_on, self.swing),
            mean_stance_slip_m_s: if self.stance_on > 0 {
                (self.stance_slip_sum / self.stance_on as f64) as f32
            } else {
                0.0
            },
        })
    }
}

/// The steering directions judged on the physics (`[forward, left, turn]` inputs, each in
/// `[-1, 1]`): every kind of the property tests' steering.
pub const DIRECTIONS: [(&str, [f32; 3]); 7] = [
    ("forward", [1.0, 0.0, 0.0]),
    ("back", [-1.0, 0.0, 0.0]),
    ("left", [0.0, 1.0, 0.0]),
    ("right", [0.0, -1.0, 0.0]),
    ("diagonal", [0.7, 0.7, 0.0]),
    ("turning", [1.0, 0.0, 0.5]),
    ("in place", [0.0, 0.0, 1.0]),
];

/// The command of a walk in `gait` with the `[forward, left, turn]` inputs at `speed_mps`, the
/// rest of the steering standing's: the commands the verdicts judge.
pub fn walking(gait: Gait, [forward, left, turn]: [f32; 3], speed_mps: f32) -> Command {
    Command {
        steering: Steering {
            forward,
            left,
            turn,
            speed_mps,
            ..Steering::STAND
        },
        gait,
        ..Command::STAND
    }
}

/// The twelve pulses of a tick, by PCA9685 channel (unused channels 0).
pub fn pulses_of(out: &TickOutput) -> [u16; CHANNELS] {
    let mut pulses = [0; CHANNELS];
    for j in out.joints.iter().flatten() {
        if let Some(slot) = pulses.get_mut(usize::from(j.channel)) {
            *slot = j.pulse_ticks;
        }
    }
    pulses
}

impl Trial {
    /// The robot standing at the core's stand pose, the core at `rate_hz`.
    pub fn new(
        robot: &Robot,
        params: PhysicsParams,
        rate_hz: u32,
        rule: FallRule,
    ) -> Result<Trial, PhysicsError> {
        let body = Body::new(robot.config).map_err(|e| PhysicsError::Stand(format!("{e:?}")))?;
        let rig = Rig::new(Physics::new(robot, params)?, rule);
        let mut last = body.clone().tick(quadwalk_core::MAX_DT_S, &Command::STAND);
        last.tick = 0;
        let mut trial = Trial {
            body,
            rig,
            dt_s: 1.0 / rate_hz.max(1) as f32,
            last,
            feedback: None,
            fed: None,
        };
        push_pose(&mut trial.rig.odometry, &trial.last);
        Ok(trial)
    }

    /// One control tick with `command`: the core's output (the measured state is
    /// [`Trial::state`]).
    pub fn tick(&mut self, command: &Command) -> &TickOutput {
        let imu = self.rig.imu_mean;
        self.fed = self.feedback.is_some().then_some(imu);
        let measurement = self
            .feedback
            .as_mut()
            .and_then(|filter| filter.fuse(imu.gyro_rad_s, imu.accel_m_s2, self.dt_s));
        self.last = self
            .body
            .tick_measured(self.dt_s, command, measurement.as_ref());
        let pulses = pulses_of(&self.last);
        self.rig
            .period(&self.last, &pulses, true, f64::from(self.dt_s));
        &self.last
    }

    /// The IMU reading (the mean over the period before) that the last tick's attitude filter
    /// took; `None` with feedback off.
    pub fn imu_fed(&self) -> Option<ImuReading> {
        self.fed
    }

    /// Closes the loop through the simulated IMU (on) or runs open loop (off, the default): see
    /// the module documentation. Turning it on starts a fresh filter.
    pub fn set_feedback(&mut self, on: bool) {
        self.feedback = on.then(|| Attitude::new(self.body.config().balance.attitude));
    }

    /// The robot of `robot` on `params` at 100 Hz, settled, with the feedback on or off, as a
    /// robot powered on stands while its IMU starts up: the simulation starts the robot level,
    /// so on a slope it first tips onto the ground, at up to 3 rad/s (a fall's rate, which the
    /// balance would take for one); it stands half a second open loop, then 0.2 s more with
    /// the feedback as asked (the filter aligns on the readings of a robot standing still).
    pub fn settled(
        robot: &Robot,
        params: PhysicsParams,
        feedback: bool,
    ) -> Result<Trial, PhysicsError> {
        let mut t = Trial::new(robot, params, 100, FallRule::default())?;
        t.run(&Command::STAND, 0.5, false);
        t.set_feedback(feedback);
        t.run(&Command::STAND, 0.2, false);
        Ok(t)
    }

    /// A fresh trial of `robot` on `params` at 100 Hz with the default fall rule, `command` run
    /// for `seconds` (stopping once fallen): its verdict.
    pub fn judge(
        robot: &Robot,
        params: PhysicsParams,
        command: &Command,
        seconds: f64,
    ) -> Result<Verdict, PhysicsError> {
        let mut trial = Trial::new(robot, params, 100, FallRule::default())?;
        Ok(trial.run(command, seconds, true))
    }

    /// [`Trial::judge`] with the IMU in the loop: a trial [`Trial::settled`] with the feedback
    /// on (0.7 s standing first), `command` run for `seconds` (stopping once fallen): its
    /// verdict, and whether the balance reported a fall ([`BodyState::Fallen`]) at any tick.
    pub fn judge_with_imu(
        robot: &Robot,
        params: PhysicsParams,
        command: &Command,
        seconds: f64,
    ) -> Result<(Verdict, bool), PhysicsError> {
        let mut trial = Trial::settled(robot, params, true)?;
        let mut reported_fall = false;
        let verdict = trial.run_watching(command, seconds, true, |out| {
            reported_fall |= out.state == BodyState::Fallen;
        });
        Ok((verdict, reported_fall))
    }

    /// Runs `command` for `seconds` of control ticks (stopping early once fallen when
    /// `stop_on_fall`) and returns the verdict.
    pub fn run(&mut self, command: &Command, seconds: f64, stop_on_fall: bool) -> Verdict {
        self.run_watching(command, seconds, stop_on_fall, |_| {})
    }

    /// [`Trial::run`], handing every tick's output to `watch`.
    fn run_watching(
        &mut self,
        command: &Command,
        seconds: f64,
        stop_on_fall: bool,
        mut watch: impl FnMut(&TickOutput),
    ) -> Verdict {
        let ticks = (seconds / f64::from(self.dt_s)).round() as u64;
        for _ in 0..ticks {
            watch(self.tick(command));
            if stop_on_fall && self.rig.judge.fell().is_some() {
                break;
            }
        }
        self.verdict()
    }

    /// Runs `command` for `seconds` (stopping early once fallen) and measures the true body's
    /// tilt from `settle_s` on (the levelling's work on a slope is judged after it settled).
    pub fn run_measuring_tilt(
        &mut self,
        command: &Command,
        seconds: f64,
        settle_s: f64,
    ) -> (Verdict, TiltStats) {
        let ticks = (seconds / f64::from(self.dt_s)).round() as u64;
        let settle = (settle_s / f64::from(self.dt_s)).round() as u64;
        let mut samples = Vec::new();
        for k in 0..ticks {
            self.tick(command);
            if self.rig.judge.fell().is_some() {
                break;
            }
            if k >= settle {
                let s = self.state();
                let [roll, pitch, _] = s.roll_pitch_yaw();
                samples.push((s.tilt_rad(), roll, pitch));
            }
        }
        (self.verdict(), TiltStats::of(&samples))
    }

    /// The core's latest output.
    pub fn last(&self) -> &TickOutput {
        &self.last
    }

    /// The state measured at the latest physics step.
    pub fn state(&self) -> &MeasuredState {
        self.rig.state()
    }

    /// The physics and its judge.
    pub fn rig(&self) -> &Rig {
        &self.rig
    }

    /// The physics and its judge, to push the robot.
    pub fn rig_mut(&mut self) -> &mut Rig {
        &mut self.rig
    }

    /// The verdict so far.
    pub fn verdict(&self) -> Verdict {
        self.rig.verdict()
    }
}

fn push_pose(track: &mut Track, out: &TickOutput) {
    let t = out.world_from_body.translation.vector;
    let q = out.world_from_body.rotation;
    let [_, _, yaw] = quadwalk_core::roll_pitch_yaw([q.w, q.i, q.j, q.k]);
    track.push([t.x, t.y], yaw);
}
