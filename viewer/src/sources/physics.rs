//! The core on the physics simulation (`--physics`): each control tick the core's pulses drive
//! the simulated servos ([`quadwalk_physics::Trial`]), and what the physics measured goes to
//! the log's `/physics/state`, the verdict at the end to `/physics/verdict`.

use crate::script::World;
use quadwalk_core::{Command, Joint, LegId, TickOutput};
use quadwalk_log::proto;
use quadwalk_model::Robot;
use quadwalk_physics::{FallReason, FallRule, MeasuredState, PhysicsParams, Trial, Verdict};

/// The physics parameters of a run: the defaults, with the script's `[world]`.
pub fn params(world: Option<&World>) -> PhysicsParams {
    let mut p = PhysicsParams::default();
    if let Some(w) = world {
        p.terrain = w.terrain;
        if let Some(f) = w.friction {
            p.ground_friction = f;
        }
    }
    p
}

/// The core and the physics at a fixed control rate.
pub struct PhysicsSim {
    trial: Trial,
    rate_hz: u32,
}

impl PhysicsSim {
    /// The robot standing on the ground of `params`, the core at `rate_hz`.
    pub fn new(
        robot: &Robot,
        params: PhysicsParams,
        rate_hz: u32,
    ) -> Result<PhysicsSim, crate::Error> {
        let trial = Trial::new(robot, params, rate_hz, FallRule::default())
            .map_err(|e| crate::Error::Physics(e.to_string()))?;
        Ok(PhysicsSim { trial, rate_hz })
    }

    /// Runs one control tick.
    pub fn step(&mut self, command: &Command) -> &TickOutput {
        self.trial.tick(command)
    }

    /// The core's latest output.
    pub fn last(&self) -> &TickOutput {
        self.trial.last()
    }

    /// The control rate, Hz.
    pub fn rate_hz(&self) -> u32 {
        self.rate_hz
    }

    /// What the physics measured at the latest step.
    pub fn state(&self) -> &MeasuredState {
        self.trial.state()
    }

    /// The verdict so far.
    pub fn verdict(&self) -> Verdict {
        self.trial.verdict()
    }

    /// The latest state as the log's message.
    pub fn state_message(&self) -> proto::PhysicsState {
        state_message(
            self.last().tick,
            self.state(),
            self.trial.rig().judge().fell().is_some(),
        )
    }
}

fn v3([x, y, z]: [f32; 3]) -> Option<proto::Vector3f> {
    Some(proto::Vector3f { x, y, z })
}

/// What the physics measured, as `/physics/state` (exact `f32`s).
pub fn state_message(tick: u64, s: &MeasuredState, fallen: bool) -> proto::PhysicsState {
    let [x, y, z, w] = s.orientation_xyzw;
    let up = s.body_up();
    let feet = LegId::ALL
        .iter()
        .zip(&s.feet)
        .map(|(leg, f)| proto::FootContact {
            leg: leg.short_name().to_owned(),
            contact: f.on,
            normal_force: f.normal_force_n,
            slip_speed: f.slip_speed_m_s,
            point: v3(f.point_m),
            normal: v3(f.normal),
        })
        .collect();
    let joints = LegId::ALL
        .iter()
        .flat_map(|leg| Joint::ALL.map(|j| (*leg, j)))
        .map(|(leg, joint)| {
            let m = s.joints[leg.index()][joint.index()];
            proto::JointMeasured {
                name: leg.joint_name(joint).to_owned(),
                position: m.angle_rad,
                velocity: m.speed_rad_s,
                effort: m.torque_nm,
                target: m.target_rad,
            }
        })
        .collect();
    proto::PhysicsState {
        tick,
        time: s.time_s,
        pose: Some(proto::Pose {
            position: v3(s.position_m),
            orientation: Some(proto::Quaternionf { x, y, z, w }),
        }),
        linear_velocity: v3(s.linear_velocity_m_s),
        angular_velocity: v3(s.angular_velocity_rad_s),
        feet,
        joints,
        imu: Some(proto::Imu {
            linear_acceleration: v3(s.imu.accel_m_s2),
            angular_velocity: v3(s.imu.gyro_rad_s),
        }),
        com: v3(s.com_m),
        support_margin: s.support_margin_m,
        outputs_enabled: s.outputs_enabled,
        tilt: up[2].clamp(-1.0, 1.0).acos(),
        fallen,
    }
}

/// The verdict as `/physics/verdict`.
pub fn verdict_message(v: &Verdict) -> proto::Verdict {
    let v2 = |[x, y]: [f32; 2]| Some(proto::Vector2f { x, y });
    let (fell_at, reason) = match v.fell {
        None => (0.0, ""),
        Some((t, FallReason::Tipped)) => (t, "tipped"),
        Some((t, FallReason::Sunk)) => (t, "sunk"),
    };
    proto::Verdict {
        duration: v.duration_s,
        fallen: v.fell.is_some(),
        fell_at,
        fall_reason: reason.to_owned(),
        displacement: v2(v.displacement_m),
        heading: v.heading_rad,
        odometry_displacement: v2(v.odometry_displacement_m),
        odometry_heading: v.odometry_heading_rad,
        mean_tilt: v.mean_tilt_rad,
        worst_tilt: v.worst_tilt_rad,
        worst_slip: v.worst_slip_m_s,
        summary: v.to_string(),
    }
}
