//! A [`Trial`]: the core's body steering the simulated robot, tick by tick, judged.
//!
//! Each control tick the core ticks once, its twelve pulses go to the servos by channel
//! ([`Physics::set_pulses`], exactly what `quadwalk-robot` writes to the PCA9685), and the
//! physics runs the steps of one control period, every one of them watched by the [`Judge`].
//! The core's own idea of where the body is (its `world_from_body`, dead reckoning from the
//! steering) is the odometry the verdict compares the true body with.

use crate::physics::{CHANNELS, MeasuredState, Physics, PhysicsError, PhysicsParams};
use crate::verdict::{FallRule, Judge, Track, Verdict, yaw_pitch_roll};
use quadwalk_core::{Body, Command, TickOutput};
use quadwalk_model::Robot;

/// The core and the physics in step. See the module documentation.
pub struct Trial {
    body: Body,
    physics: Physics,
    judge: Judge,
    odometry: Track,
    dt_s: f32,
    last: TickOutput,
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
        let physics = Physics::new(robot, params)?;
        let mut judge = Judge::new(rule);
        let s = physics.state();
        judge.observe(s, physics.ground_height(s.position_m[0], s.position_m[1]));
        let mut last = body.clone().tick(quadwalk_core::MAX_DT_S, &Command::STAND);
        last.tick = 0;
        let mut odometry = Track::default();
        push_pose(&mut odometry, &last);
        Ok(Trial {
            body,
            physics,
            judge,
            odometry,
            dt_s: 1.0 / rate_hz.max(1) as f32,
            last,
        })
    }

    /// One control tick with `command`: the core's output (the measured state is
    /// [`Trial::state`]).
    pub fn tick(&mut self, command: &Command) -> &TickOutput {
        self.last = self.body.tick(self.dt_s, command);
        push_pose(&mut self.odometry, &self.last);
        self.physics.set_pulses(&pulses_of(&self.last));
        let end = self.physics.state().time_s + f64::from(self.dt_s);
        let target = (end / f64::from(self.physics.dt())).round() as u64;
        while self.physics.state().steps < target {
            self.physics.step();
            let s = self.physics.state();
            self.judge.observe(
                s,
                self.physics.ground_height(s.position_m[0], s.position_m[1]),
            );
        }
        &self.last
    }

    /// The core's latest output.
    pub fn last(&self) -> &TickOutput {
        &self.last
    }

    /// The state measured at the latest physics step.
    pub fn state(&self) -> &MeasuredState {
        self.physics.state()
    }

    /// The physics.
    pub fn physics(&self) -> &Physics {
        &self.physics
    }

    /// The physics, to push the robot or change its outputs.
    pub fn physics_mut(&mut self) -> &mut Physics {
        &mut self.physics
    }

    /// The judge so far.
    pub fn judge(&self) -> &Judge {
        &self.judge
    }

    /// The verdict so far.
    pub fn verdict(&self) -> Verdict {
        self.judge.verdict(&self.odometry)
    }
}

fn push_pose(track: &mut Track, out: &TickOutput) {
    let t = out.world_from_body.translation.vector;
    let q = out.world_from_body.rotation;
    let [yaw, _, _] = yaw_pitch_roll([q.i, q.j, q.k, q.w]);
    track.push([t.x, t.y], yaw);
}
