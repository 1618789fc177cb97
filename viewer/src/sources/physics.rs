//! The core on the physics simulation (`--physics`): each control tick the core's pulses drive
//! the simulated servos ([`quadwalk_physics::Trial`]), and what the physics measured goes to
//! the log's `/physics/state`, the verdict at the end to `/physics/verdict`.

use crate::script::World;
use crate::ui::input::KEY_HELP;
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
    imu: bool,
    ticks: u64,
}

/// The simulated IMU feeds the core from this long after the start, seconds: the simulation
/// starts the robot level, so on a slope it first tips onto the ground, at up to 3 rad/s, a
/// fall's rate; a robot powered on stands on the slope already (its IMU still starting up).
pub const SETTLE_S: f64 = 0.5;

impl PhysicsSim {
    /// The robot standing on the ground of `params`, the core at `rate_hz`; with `imu` the
    /// simulated IMU feeds the core's balance ([`Trial::set_feedback`]) from [`SETTLE_S`] on.
    pub fn new(
        robot: &Robot,
        params: PhysicsParams,
        imu: bool,
        rate_hz: u32,
    ) -> Result<PhysicsSim, crate::Error> {
        crate::sources::sim::check_rate(rate_hz)?;
        let trial = Trial::new(robot, params, rate_hz, FallRule::default())
            .map_err(|e| crate::Error::Physics(e.to_string()))?;
        Ok(PhysicsSim {
            trial,
            rate_hz,
            imu,
            ticks: 0,
        })
    }

    /// The simulated IMU feeds the core.
    pub fn has_imu(&self) -> bool {
        self.imu
    }

    /// What the IMU handed the last tick, as the log's `/imu` takes it: the sample with status
    /// ok once the feedback runs; none, absent, before it does or without the IMU.
    pub fn imu(&self) -> (Option<quadwalk_link::ImuSample>, quadwalk_link::ImuStatus) {
        match self.trial.imu_fed() {
            Some(r) => (
                Some(quadwalk_link::ImuSample {
                    gyro_rad_s: r.gyro_rad_s,
                    accel_m_s2: r.accel_m_s2,
                }),
                quadwalk_link::ImuStatus::Ok,
            ),
            None => (None, quadwalk_link::ImuStatus::Absent),
        }
    }

    /// Runs one control tick.
    pub fn step(&mut self, command: &Command) -> &TickOutput {
        if self.imu && self.ticks == (SETTLE_S * f64::from(self.rate_hz)).round() as u64 {
            self.trial.set_feedback(true);
        }
        self.ticks += 1;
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

    /// Pushes the body: an impulse at its centre of mass, world frame, N·s.
    pub fn push(&mut self, impulse_n_s: [f32; 3]) {
        self.trial.rig_mut().physics_mut().push(impulse_n_s);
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
        // NaN (a gap in a plot) rather than f32::MIN when no foot is down.
        support_margin: if s.support_margin_m == f32::MIN {
            f32::NAN
        } else {
            s.support_margin_m
        },
        outputs_enabled: s.outputs_enabled,
        tilt: s.tilt_rad(),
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

/// The impulse of the P key: 0.5 N·s to the body's left, at its centre of mass (a firm shove:
/// 0.36 m/s to the whole 1.39 kg robot).
pub const PUSH_N_S: f32 = 0.5;

/// The physics' own keys.
const PHYSICS_KEYS: [(&str, &str); 2] = [
    ("P", "push the robot to its left (0.5 N·s)"),
    ("Backspace", "reset: the robot stands at the start again"),
];

/// The keys of the window on the physics: the live window's, then P and Backspace.
pub const PHYSICS_KEY_HELP: &[(&str, &str)] = &with_physics_keys();

const fn with_physics_keys() -> [(&'static str, &'static str); KEY_HELP.len() + 2] {
    let mut out = [("", ""); KEY_HELP.len() + 2];
    let mut i = 0;
    while i < KEY_HELP.len() {
        out[i] = KEY_HELP[i];
        i += 1;
    }
    out[i] = PHYSICS_KEYS[0];
    out[i + 1] = PHYSICS_KEYS[1];
    out
}

/// The window on the physics: the core steered live as in the kinematic mode, its pulses
/// driving the simulated robot, which is drawn solid over the commanded one and followed by
/// the camera; every tick and what the physics measured go to the log.
pub struct PhysicsSource {
    robot: Robot,
    params: PhysicsParams,
    sim: PhysicsSim,
    clock: crate::sources::sim::Clock,
    steered: crate::sources::Steered,
    view: crate::ui::scene::TrueBody,
    /// Pushes given since the last reset.
    pushes: u32,
}

impl PhysicsSource {
    /// The robot standing on the ground of `params` (with its IMU feeding the core: `imu`),
    /// the core at `rate_hz`, logging to `log`.
    pub fn new(
        robot: Robot,
        params: PhysicsParams,
        imu: bool,
        rate_hz: u32,
        mut log: crate::logio::LogSession,
    ) -> Result<PhysicsSource, crate::Error> {
        let sim = PhysicsSim::new(&robot, params, imu, rate_hz)?;
        log.on_physics();
        let view = true_body(sim.state());
        Ok(PhysicsSource {
            robot,
            params,
            sim,
            clock: crate::sources::sim::Clock::new(rate_hz),
            steered: crate::sources::Steered::new(log),
            view,
            pushes: 0,
        })
    }

    /// The run's verdict so far.
    pub fn verdict(&self) -> Verdict {
        self.sim.verdict()
    }

    fn time_ns(&self) -> u64 {
        crate::sources::sim::tick_time_ns(self.sim.last().tick, self.sim.rate_hz())
    }

    /// The verdict into the log and on stdout: at a reset and when the window closes (not for
    /// a run that has not ticked yet).
    fn report(&mut self) {
        if self.sim.last().tick == 0 {
            return;
        }
        let verdict = self.verdict();
        println!("physics: {verdict}");
        let at = self.time_ns();
        let _ = self
            .steered
            .log
            .record_verdict(at, &verdict_message(&verdict));
    }
}

/// What the window draws of the true robot.
pub fn true_body(s: &MeasuredState) -> crate::ui::scene::TrueBody {
    use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
    let v = |p: [f32; 3]| Vector3::new(p[0], p[1], p[2]);
    let [x, y, z, w] = s.orientation_xyzw;
    let world_from_body = Isometry3::from_parts(
        Translation3::from(v(s.position_m)),
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
    );
    let legs = std::array::from_fn(|l| {
        let [c, f, t] = s.joint_points_m[l];
        [v(c), v(f), v(t), v(s.feet[l].point_m)]
    });
    let contacts = std::array::from_fn(|l| {
        let foot = s.feet[l];
        let force = if foot.on {
            v(foot.normal) * foot.normal_force_n
        } else {
            Vector3::zeros()
        };
        (v(foot.point_m), force)
    });
    // The feet on the ground, their hull in the plane, each corner at its foot's height.
    let down: Vec<_> = s
        .feet
        .iter()
        .filter(|f| f.on)
        .map(|f| v(f.point_m))
        .collect();
    let flat: Vec<_> = down.iter().map(|p| p.xy()).collect();
    let support = quadwalk_core::SupportPolygon::hull(&flat)
        .points()
        .iter()
        .filter_map(|c| down.iter().find(|p| p.xy() == *c).copied())
        .collect();
    crate::ui::scene::TrueBody {
        world_from_body,
        legs,
        contacts,
        com: v(s.com_m),
        support,
    }
}

impl crate::sources::Source for PhysicsSource {
    fn title(&self) -> String {
        "quadwalk-viewer — physics".to_owned()
    }

    fn advance(
        &mut self,
        dt_s: f64,
        sink: &mut dyn crate::sources::TickSink,
    ) -> Result<(), crate::Error> {
        self.steered.controls.update(dt_s as f32);
        let command = self.steered.controls.command();
        let rate_hz = self.sim.rate_hz();
        for _ in 0..self.clock.due(dt_s) {
            let out = *self.sim.step(&command);
            let at = crate::sources::sim::tick_time_ns(out.tick, rate_hz);
            self.steered.log.record(at, &command, &out)?;
            let (sample, status) = self.sim.imu();
            self.steered
                .log
                .record_imu(at, out.tick, sample.as_ref(), status)?;
            self.steered
                .log
                .record_physics(at, &self.sim.state_message())?;
            sink.tick(crate::sources::sim::tick_time_s(out.tick, rate_hz), &out);
        }
        self.view = true_body(self.sim.state());
        Ok(())
    }

    fn current(&self) -> &TickOutput {
        self.sim.last()
    }

    fn status(&self) -> crate::sources::Status {
        let fallen = self.sim.verdict().fell.is_some();
        crate::sources::Status {
            name: if fallen { "physics: FALLEN" } else { "physics" }.to_owned(),
            time_s: crate::sources::sim::tick_time_s(self.sim.last().tick, self.sim.rate_hz()),
            rate_hz: self.sim.rate_hz(),
            log: self.steered.log.status().to_owned(),
            mode: Some(quadwalk_log::mode_name(self.steered.controls.mode).to_owned()),
        }
    }

    fn panel(&mut self, ui: &mut egui::Ui) {
        let s = *self.sim.state();
        let out = *self.sim.last();
        let v = self.sim.verdict();
        let tilt = s.tilt_rad().to_degrees();
        let speed = s.linear_velocity_m_s[0].hypot(s.linear_velocity_m_s[1]);
        let odometry = out.world_from_body.translation.vector;
        let drift = (s.position_m[0] - odometry.x).hypot(s.position_m[1] - odometry.y);
        let slip = s
            .feet
            .iter()
            .filter(|f| f.on)
            .map(|f| f.slip_speed_m_s)
            .fold(0.0f32, f32::max);
        let feet: String = s
            .feet
            .iter()
            .map(|f| if f.on { '+' } else { '.' })
            .collect();
        ui.label(egui::RichText::new("physics").strong());
        ui.label(format!(
            "tilt {tilt:.1}° (worst {:.1}°)  height {:.3} m",
            v.worst_tilt_rad.to_degrees(),
            s.position_m[2]
                - self
                    .params
                    .terrain
                    .height_at(s.position_m[0], s.position_m[1])
        ));
        ui.label(format!(
            "speed {speed:.2} m/s (commanded {:.2})  drift {drift:.3} m",
            out.ground_speed_mps
        ));
        let margin = if s.support_margin_m == f32::MIN {
            "none: no foot down".to_owned()
        } else {
            format!("{:+.3} m", s.support_margin_m)
        };
        ui.label(format!(
            "feet {feet}  slip {slip:.2} m/s (worst {:.2})  margin {margin}",
            v.worst_slip_m_s
        ));
        match v.fell {
            None => ui.label(format!("upright  pushes {}", self.pushes)),
            Some((t, _)) => ui.label(
                egui::RichText::new(format!("FALLEN at {t:.1} s (Backspace resets)"))
                    .color(egui::Color32::from_rgb(255, 90, 70)),
            ),
        };
        ui.separator();
        let max_speed_mps = self.robot.config.gait.max_speed_mps;
        crate::ui::hud::sliders(ui, &mut self.steered.controls, max_speed_mps);
    }

    fn steered(&mut self) -> Option<&mut crate::sources::Steered> {
        Some(&mut self.steered)
    }

    fn keys(&self) -> &'static [(&'static str, &'static str)] {
        PHYSICS_KEY_HELP
    }

    fn key(
        &mut self,
        key: crate::ui::input::Key,
        pressed: bool,
    ) -> Option<crate::ui::input::Action> {
        use crate::ui::input::Key;
        match key {
            Key::P if pressed => {
                // Along the body's y axis in the world (the true body as drawn).
                let left = self.view.world_from_body.rotation * nalgebra::Vector3::y();
                self.sim.push((left * PUSH_N_S).into());
                self.pushes += 1;
                None
            }
            Key::Backspace if pressed => {
                self.report();
                match PhysicsSim::new(
                    &self.robot,
                    self.params,
                    self.sim.has_imu(),
                    self.sim.rate_hz(),
                ) {
                    Ok(sim) => {
                        self.sim = sim;
                        self.pushes = 0;
                        // The new run in a file of its own, from its first tick.
                        if self.steered.log.is_on()
                            && let Err(e) = self.steered.log.start()
                        {
                            eprintln!("quadwalk-viewer: reset: {e}");
                        }
                        self.view = true_body(self.sim.state());
                        self.steered.controls.release_all();
                    }
                    Err(e) => eprintln!("quadwalk-viewer: reset: {e}"),
                }
                Some(crate::ui::input::Action::Restart)
            }
            _ => self.steered.controls.key(key, pressed),
        }
    }

    fn close(&mut self) {
        self.report();
    }

    fn physical(&self) -> Option<&crate::ui::scene::TrueBody> {
        Some(&self.view)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_true_body_stands_on_its_feet_in_contact() {
        let robot = Robot::default_robot();
        let mut sim = PhysicsSim::new(&robot, PhysicsParams::default(), true, 100).unwrap();
        for _ in 0..50 {
            sim.step(&Command::STAND);
        }
        let mut s = *sim.state();
        let body = true_body(&s);
        assert_eq!(body.support.len(), 4);
        for (leg, (point, force)) in body.contacts.iter().enumerate() {
            assert_eq!(*point, body.legs[leg][3]);
            // The ground pushes up, about a quarter of the weight each.
            assert!(force.z > 1.0 && force.z < 8.0, "{force:?}");
        }
        s.feet[0].on = false;
        let body = true_body(&s);
        assert_eq!(body.support.len(), 3);
        assert_eq!(body.contacts[0].1, nalgebra::Vector3::zeros());
        // No foot down: no polygon, and the log's margin is NaN, not f32::MIN.
        for f in &mut s.feet {
            f.on = false;
        }
        s.support_margin_m = f32::MIN;
        assert!(true_body(&s).support.is_empty());
        assert!(state_message(1, &s, false).support_margin.is_nan());
    }
}
