//! [`Physics`]: the multibody, the ground, the servos and the measured state.

use crate::imu::{Imu, ImuParams, ImuReading};
use crate::servo::{angle_from_pulse, rad_per_us};
use crate::terrain::{Terrain, TerrainError};
use quadwalk_core::{Body, Command, Joint, LegId, SupportPolygon, Vector2};
use quadwalk_model::{Collision, CollisionShape, Robot, ServoModel};
use rapier3d::prelude::*;

/// Number of PCA9685 channels.
pub const CHANNELS: usize = 16;

/// What can go wrong building a [`Physics`].
#[derive(Debug, thiserror::Error)]
pub enum PhysicsError {
    /// The robot's files could not be read as a rigid-body description.
    #[error(transparent)]
    Model(#[from] quadwalk_model::ModelError),
    /// A link or joint the robot must have is missing.
    #[error("the URDF has no {0}")]
    Missing(String),
    /// A `<collision>` shape this crate does not model.
    #[error(
        "link `{link}`: collision shape {shape} is not supported (box, cylinder, capsule, sphere)"
    )]
    UnsupportedShape {
        /// The link.
        link: String,
        /// The shape.
        shape: String,
    },
    /// A link whose numbers no rigid body can have: a collision shape of a size that is not
    /// finite and positive, an origin that is not finite, an inertia tensor that is not
    /// finite or has a negative diagonal.
    #[error("link `{link}`: {what}")]
    BadLink {
        /// The link.
        link: String,
        /// What is wrong.
        what: &'static str,
    },
    /// An inertial with a rotated frame (none in quadwalk; not modelled).
    #[error("link `{0}`: rotated inertial frames are not supported")]
    RotatedInertial(String),
    /// A parameter is out of range.
    #[error("physics parameter {0} is out of range")]
    BadParameter(&'static str),
    /// The terrain is out of range.
    #[error(transparent)]
    Terrain(#[from] TerrainError),
    /// The core could not compute the standing pose.
    #[error("standing pose: {0}")]
    Stand(String),
}

/// The simulation's parameters. Defaults: see each field and the crate README.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhysicsParams {
    /// Gravity's magnitude, m/s² (default 9.80665, standard gravity).
    pub gravity_m_s2: f32,
    /// Coulomb friction coefficient between the robot and the ground (default 0.8: rubber or
    /// TPU feet on a dry floor; sensible range 0.3 (smooth tile) to 1.2 (grippy mat)).
    pub ground_friction: f32,
    /// Physics steps per second (default 1000).
    pub rate_hz: f32,
    /// rapier's solver iterations per step (default 4, rapier's default).
    pub solver_iterations: usize,
    /// rapier's internal Projected Gauss-Seidel iterations per solver iteration (default 3;
    /// rapier's is 1). With 1 the standing robot's feet creep over the ground at 2.5 mm/s, all
    /// four together, while the joints hold still: friction under a sustained sideways load is
    /// not converged. 2 leaves 0.7 mm/s at first; 3 holds the body within 0.4 mm for 30 s, for
    /// no measurable time (the multibody's mass matrix, not the contacts, takes the time).
    pub pgs_iterations: usize,
    /// Let bodies at rest sleep (default false: a sleeping robot would not answer a pulse).
    pub allow_sleep: bool,
    /// rapier's friction model: true for its Coulomb cone, false for its simplified model.
    pub coulomb_friction: bool,
    /// The ground (default flat).
    pub terrain: Terrain,
    /// The simulated IMU's noise and bias (default: an MPU-6050 class part, calibrated).
    pub imu: ImuParams,
    /// A limp servo's (no pulse) resistance to being turned, as a fraction of its powered
    /// back-EMF damping `τ_stall/ω₀` (default 0.05: an **estimate** of the gear train's
    /// friction; an unpowered motor's open windings add none).
    pub limp_damping_fraction: f32,
}

impl Default for PhysicsParams {
    fn default() -> Self {
        PhysicsParams {
            gravity_m_s2: 9.806_65,
            ground_friction: 0.8,
            rate_hz: 1000.0,
            solver_iterations: 4,
            pgs_iterations: 3,
            allow_sleep: false,
            coulomb_friction: false,
            terrain: Terrain::FLAT,
            imu: ImuParams::default(),
            limp_damping_fraction: 0.05,
        }
    }
}

impl PhysicsParams {
    /// The defaults on [`crate::Terrain::slope_under`]: a slope of `angle_rad` rising along
    /// `direction_rad`, the robot already on it.
    pub fn on_slope(angle_rad: f32, direction_rad: f32) -> PhysicsParams {
        PhysicsParams {
            terrain: crate::Terrain::slope_under(angle_rad, direction_rad),
            ..PhysicsParams::default()
        }
    }

    fn validate(&self) -> Result<(), PhysicsError> {
        let bad = PhysicsError::BadParameter;
        if !(self.gravity_m_s2.is_finite() && self.gravity_m_s2 >= 0.0) {
            return Err(bad("gravity_m_s2"));
        }
        if !(self.ground_friction.is_finite() && self.ground_friction >= 0.0) {
            return Err(bad("ground_friction"));
        }
        if !(self.rate_hz.is_finite() && (10.0..=100_000.0).contains(&self.rate_hz)) {
            return Err(bad("rate_hz"));
        }
        if self.solver_iterations == 0 {
            return Err(bad("solver_iterations"));
        }
        if self.pgs_iterations == 0 {
            return Err(bad("pgs_iterations"));
        }
        if !self.imu.is_valid() {
            return Err(bad("imu"));
        }
        if !(0.0..=1.0).contains(&self.limp_damping_fraction) {
            return Err(bad("limp_damping_fraction"));
        }
        self.terrain.validate()?;
        Ok(())
    }
}

/// One foot's contact with the ground.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct FootContact {
    /// The foot touches the ground: the ground pushed it this step (a contact within rapier's
    /// prediction distance that carried no impulse does not count).
    pub on: bool,
    /// The ground's normal force on the foot, N.
    pub normal_force_n: f32,
    /// Speed of the foot's lowest point along the ground, m/s.
    pub slip_speed_m_s: f32,
    /// The foot sphere's lowest point in the world, m (where the ground touches it).
    pub point_m: [f32; 3],
    /// The contact's normal, from the ground into the foot (`[0, 0, 1]` on flat ground; zero
    /// when off).
    pub normal: [f32; 3],
}

/// One joint's measured state.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct JointState {
    /// Joint angle, rad (the URDF's sense; 0 is the zero pose).
    pub angle_rad: f32,
    /// Joint speed, rad/s.
    pub speed_rad_s: f32,
    /// The angle the servo is steering to (its pulse read through the calibration), rad.
    pub target_rad: f32,
    /// The servo's torque on the joint, N·m (the motor model at this step's duty and speed).
    pub torque_nm: f32,
}

/// What the physics measures each step.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct MeasuredState {
    /// Simulated time, s.
    pub time_s: f64,
    /// Physics steps taken.
    pub steps: u64,
    /// `base_link`'s origin in the world, m.
    pub position_m: [f32; 3],
    /// `base_link`'s orientation in the world, quaternion `[x, y, z, w]`.
    pub orientation_xyzw: [f32; 4],
    /// `base_link`'s origin's velocity in the world frame, m/s.
    pub linear_velocity_m_s: [f32; 3],
    /// `base_link`'s angular velocity in the world frame, rad/s.
    pub angular_velocity_rad_s: [f32; 3],
    /// The feet, `[leg]` in `LegId::ALL` order.
    pub feet: [FootContact; 4],
    /// The joints, `[leg][joint]`.
    pub joints: [[JointState; 3]; 4],
    /// The simulated IMU's sample ([`PhysicsParams::imu`]).
    pub imu: ImuReading,
    /// The whole robot's centre of mass in the world, m.
    pub com_m: [f32; 3],
    /// Signed distance of the centre of mass's vertical projection from the nearest edge of
    /// the true support polygon (the convex hull of the feet in contact), m: positive inside;
    /// with fewer than three feet down, minus the distance to the segment or point (as the
    /// core's [`SupportPolygon::margin`]); `f32::MIN` with none.
    pub support_margin_m: f32,
    /// The servos receive pulses (the board's outputs are on).
    pub outputs_enabled: bool,
    /// Each leg's coax, femur and tibia joint (their links' origins) in the world, m,
    /// `[leg][joint]`: with [`FootContact::point_m`], the true legs to draw.
    pub joint_points_m: [[[f32; 3]; 3]; 4],
}

impl MeasuredState {
    /// The body's up axis (its z) in the world: `[0, 0, 1]` when level.
    pub fn body_up(&self) -> [f32; 3] {
        let [x, y, z, w] = self.orientation_xyzw;
        [
            2.0 * (x * z + w * y),
            2.0 * (y * z - w * x),
            1.0 - 2.0 * (x * x + y * y),
        ]
    }

    /// The body's tilt: the angle of its up axis from the vertical, rad.
    pub fn tilt_rad(&self) -> f32 {
        self.body_up()[2].clamp(-1.0, 1.0).acos()
    }

    /// The body's roll, pitch and yaw in the world, rad (ZYX, [`quadwalk_core::roll_pitch_yaw`]).
    pub fn roll_pitch_yaw(&self) -> [f32; 3] {
        let [x, y, z, w] = self.orientation_xyzw;
        quadwalk_core::roll_pitch_yaw([w, x, y, z])
    }
}

/// The pulses of the core's standing pose (`Body::new` + one `Command::STAND` tick), per
/// PCA9685 channel (unused channels 0).
pub fn stand_pulses(robot: &Robot) -> Result<[u16; CHANNELS], PhysicsError> {
    let mut body = Body::new(robot.config).map_err(|e| PhysicsError::Stand(format!("{e:?}")))?;
    let out = body.tick(0.01, &Command::STAND);
    match out.error {
        Some(e) => Err(PhysicsError::Stand(format!("{e:?}"))),
        None => Ok(crate::trial::pulses_of(&out)),
    }
}

/// One servo-driven joint.
#[derive(Clone, Copy, Debug)]
struct ServoJoint {
    handle: MultibodyJointHandle,
    channel: usize,
    params: ServoModel,
    deadband_rad: f32,
    target_rad: f32,
    duty: f32,
}

/// The simulated robot. See the crate documentation.
pub struct Physics {
    world: PhysicsWorld,
    robot: Robot,
    params: PhysicsParams,
    dt: f32,
    base: RigidBodyHandle,
    /// Tibia bodies (feet are colliders on them), `[leg]`.
    tibias: [RigidBodyHandle; 4],
    /// Foot colliders and the foot sphere's centre and radius in the tibia frame.
    feet: [(ColliderHandle, Vec3, f32); 4],
    joints: [[ServoJoint; 3]; 4],
    /// Every robot body (the base and the twelve links), for the centre of mass.
    links: Vec<RigidBodyHandle>,
    pulses: [u16; CHANNELS],
    outputs_enabled: bool,
    imu: Imu,
    /// `base_link`'s origin's velocity at the last step, world, m/s.
    last_velocity: Vec3,
    /// An impulse on the body waiting for the next step, N·s.
    push: Vec3,
    state: MeasuredState,
}

fn rpy_rotation([r, p, y]: [f64; 3]) -> Rotation {
    Rotation::from_euler(glamx::EulerRot::ZYX, y as f32, p as f32, r as f32)
}

fn vec3(v: [f64; 3]) -> Vec3 {
    Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32)
}

const ROBOT_GROUP: Group = Group::GROUP_1;
const GROUND_GROUP: Group = Group::GROUP_2;

impl Physics {
    /// The robot standing at the core's stand pose ([`stand_pulses`]), its feet on the ground,
    /// at rest.
    pub fn new(robot: &Robot, params: PhysicsParams) -> Result<Physics, PhysicsError> {
        Physics::with_pulses(robot, params, stand_pulses(robot)?)
    }

    /// The robot with its joints where `pulses` put them, lowered (or raised) until the foot
    /// sphere nearest to the ground below it touches it, at rest, the servos holding `pulses`.
    pub fn with_pulses(
        robot: &Robot,
        params: PhysicsParams,
        pulses: [u16; CHANNELS],
    ) -> Result<Physics, PhysicsError> {
        params.validate()?;
        let models = robot.servo_models;
        if !(models.servo_20kg.is_valid() && models.servo_35kg.is_valid()) {
            return Err(PhysicsError::BadParameter("the robot's servo_model"));
        }
        let model = robot.physical()?;
        let config = &robot.config;
        let dt = 1.0 / params.rate_hz;
        let mut world = PhysicsWorld::new();
        world.gravity = Vec3::new(0.0, 0.0, -params.gravity_m_s2);
        world.integration_parameters.dt = dt;
        world.integration_parameters.num_solver_iterations = params.solver_iterations;
        if params.coulomb_friction {
            world.integration_parameters.friction_model = FrictionModel::Coulomb;
        }
        world.integration_parameters.num_internal_pgs_iterations = params.pgs_iterations;

        // Joint angles from the pulses, and every link's pose with the body at the origin.
        let angle = |leg: LegId, joint: Joint| {
            let servo = config.servo(leg, joint);
            angle_from_pulse(servo, pulses[usize::from(servo.channel) % CHANNELS])
        };
        let link = |name: &str| {
            model
                .link(name)
                .ok_or_else(|| PhysicsError::Missing(format!("link `{name}`")))
        };
        let joint = |name: &str| {
            model
                .joint(name)
                .ok_or_else(|| PhysicsError::Missing(format!("joint `{name}`")))
        };
        let base_name = quadwalk_model::BASE_LINK;
        let mut poses: Vec<(String, Pose)> = vec![(base_name.to_owned(), Pose::IDENTITY)];
        // How far the robot must go down (up) for its lowest foot sphere to touch the ground
        // below it (the terrain's height under each sphere).
        let terrain = params.terrain;
        let mut lowest = f32::INFINITY;
        let mut note_lowest = |pose: &Pose, collisions: &[Collision]| {
            for c in collisions {
                let local = Pose::from_parts(vec3(c.xyz_m), rpy_rotation(c.rpy_rad));
                let at = *pose * local;
                let reach = match c.shape {
                    CollisionShape::Sphere { radius_m } => radius_m as f32,
                    _ => continue,
                };
                let ground = terrain.height_at(at.translation.x, at.translation.y);
                lowest = lowest.min(at.translation.z - reach - ground);
            }
        };
        let chain_pose = |parent: &Pose, j: &quadwalk_model::JointProps, q: f32| {
            let axis = vec3(j.axis).normalize_or_zero();
            *parent * Pose::from_parts(vec3(j.origin_m), Rotation::from_axis_angle(axis, q))
        };
        for leg in LegId::ALL {
            let names = quadwalk_core::leg::link_names(leg);
            let mut parent = Pose::IDENTITY;
            for (i, joint_kind) in Joint::ALL.into_iter().enumerate() {
                let j = joint(leg.joint_name(joint_kind))?;
                let pose = chain_pose(&parent, j, angle(leg, joint_kind));
                note_lowest(&pose, &link(names[i])?.collisions);
                poses.push((names[i].to_owned(), pose));
                parent = pose;
            }
            let foot_joint = joint(quadwalk_model::foot_joint_name(leg))?;
            let foot_pose = chain_pose(&parent, foot_joint, 0.0);
            note_lowest(&foot_pose, &link(names[3])?.collisions);
        }
        if !lowest.is_finite() {
            return Err(PhysicsError::Missing("foot collision spheres".to_owned()));
        }
        let lift = Pose::from_translation(Vec3::new(0.0, 0.0, -lowest));

        // Bodies and colliders.
        let groups = InteractionGroups::new(ROBOT_GROUP, GROUND_GROUP, InteractionTestMode::And);
        let friction = params.ground_friction;
        let mut handles = Vec::with_capacity(poses.len());
        for (name, pose) in &poses {
            let l = link(name)?;
            let rb = RigidBodyBuilder::dynamic()
                .pose(lift * *pose)
                .can_sleep(params.allow_sleep)
                .additional_mass_properties(mass_properties(l)?)
                .build();
            let h = world.bodies.insert(rb);
            for c in &l.collisions {
                add_collider(&mut world, h, name, c, Pose::IDENTITY, groups, friction)?;
            }
            handles.push(h);
        }
        let base = handles[0];

        // Joints: one multibody rooted at the body.
        let mut feet = Vec::with_capacity(4);
        let mut tibias = Vec::with_capacity(4);
        let mut servo_joints = Vec::with_capacity(12);
        for leg in LegId::ALL {
            let names = quadwalk_core::leg::link_names(leg);
            let mut parent = base;
            for (i, joint_kind) in Joint::ALL.into_iter().enumerate() {
                let j = joint(leg.joint_name(joint_kind))?;
                let child = handles[1 + 3 * leg.index() + i];
                let servo = config.servo(leg, joint_kind);
                let sp = *robot.servo_models.of(servo.kind);
                let [lo, hi] = j.limits_rad.map(|v| v as f32);
                let data = RevoluteJointBuilder::new(vec3(j.axis).normalize_or_zero())
                    .local_anchor1(vec3(j.origin_m))
                    .local_anchor2(Vec3::ZERO)
                    .limits([lo, hi])
                    .motor_model(MotorModel::ForceBased)
                    .motor_velocity(0.0, sp.damping_nm_s())
                    .motor_max_force(sp.stall_torque_nm)
                    .contacts_enabled(false)
                    .build();
                let handle = world
                    .multibody_joints
                    .insert(parent, child, data, true)
                    .ok_or_else(|| PhysicsError::Missing(format!("multibody joint {}", j.name)))?;
                let q = angle(leg, joint_kind);
                if let Some((mb, id)) = world.multibody_joints.get_mut(handle)
                    && let Some(link) = mb.link_mut(id)
                {
                    link.joint.apply_displacement(&[q]);
                }
                servo_joints.push(ServoJoint {
                    handle,
                    channel: usize::from(servo.channel) % CHANNELS,
                    params: sp,
                    deadband_rad: sp.deadband_us * rad_per_us(servo, &config.pca9685),
                    target_rad: q,
                    duty: 0.0,
                });
                parent = child;
            }
            // The foot: its collision shapes on the tibia, at the foot joint's origin.
            let foot_joint = joint(quadwalk_model::foot_joint_name(leg))?;
            let at = Pose::from_translation(vec3(foot_joint.origin_m));
            let mut foot = None;
            for c in &link(names[3])?.collisions {
                let h = add_collider(&mut world, parent, names[3], c, at, groups, friction)?;
                if let CollisionShape::Sphere { radius_m } = c.shape {
                    foot = Some((h, at.translation + vec3(c.xyz_m), radius_m as f32));
                }
            }
            feet.push(foot.ok_or_else(|| {
                PhysicsError::Missing(format!("collision sphere on `{}`", names[3]))
            })?);
            tibias.push(parent);
        }
        // The servos' reflected rotor inertia, on each joint's degree of freedom.
        for s in &servo_joints {
            if let Some((mb, id)) = world.multibody_joints.get_mut(s.handle) {
                let dof = mb.link(id).map(|l| l.assembly_id());
                if let Some(slot) = dof.and_then(|d| mb.armature_mut().get_mut(d)) {
                    *slot = s.params.armature_kg_m2;
                }
            }
        }
        // Bring the bodies onto the multibody's joint coordinates.
        if let Some((mb, _)) = world.multibody_joints.get_mut(servo_joints[0].handle) {
            mb.forward_kinematics(&world.bodies, true);
            mb.update_rigid_bodies(&mut world.bodies, true);
        }

        // The ground: thick boxes, the flat part's top at z = 0.
        params.terrain.build(
            &mut world,
            friction,
            InteractionGroups::new(GROUND_GROUP, ROBOT_GROUP, InteractionTestMode::And),
        );

        let to4 = |v: Vec<_>| {
            v.try_into()
                .map_err(|_| PhysicsError::Missing("a leg".to_owned()))
        };
        let tibias: [RigidBodyHandle; 4] = to4(tibias)?;
        let feet: [(ColliderHandle, Vec3, f32); 4] = feet
            .try_into()
            .map_err(|_| PhysicsError::Missing("a foot".to_owned()))?;
        let mut joints = [[servo_joints[0]; 3]; 4];
        for (i, s) in servo_joints.into_iter().enumerate() {
            joints[i / 3][i % 3] = s;
        }
        let mut physics = Physics {
            world,
            robot: robot.clone(),
            params,
            dt,
            base,
            tibias,
            feet,
            joints,
            links: handles,
            pulses,
            outputs_enabled: true,
            imu: Imu::new(params.imu),
            last_velocity: Vec3::ZERO,
            push: Vec3::ZERO,
            state: MeasuredState::default(),
        };
        physics.set_pulses(&pulses);
        physics.drive_servos();
        physics.measure();
        Ok(physics)
    }

    /// The parameters.
    pub fn params(&self) -> &PhysicsParams {
        &self.params
    }

    /// The robot simulated.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The physics time step, s.
    pub fn dt(&self) -> f32 {
        self.dt
    }

    /// The pulses the servos hold.
    pub fn pulses(&self) -> &[u16; CHANNELS] {
        &self.pulses
    }

    /// rapier's world, read-only (for a viewer or a test).
    pub fn world(&self) -> &PhysicsWorld {
        &self.world
    }

    /// The board's outputs on or off (its OE pin, or sleep): with them off no servo receives
    /// a pulse and every servo goes limp ([`PhysicsParams::limp_damping_fraction`]) from the
    /// next step on; the pulses are kept for when they come back on.
    pub fn set_outputs_enabled(&mut self, on: bool) {
        self.outputs_enabled = on;
    }

    /// Pushes the body: an impulse on `base_link` at its centre of mass, world frame, N·s,
    /// delivered as a force over the next step.
    pub fn push(&mut self, impulse_n_s: [f32; 3]) {
        self.push += Vec3::from_array(impulse_n_s);
    }

    /// The ground's height below the world point `(x, y)`, m.
    pub fn ground_height(&self, x: f32, y: f32) -> f32 {
        self.params.terrain.height_at(x, y)
    }

    /// The PCA9685 pulses, ticks of 4096, per channel: each servo steers to its pulse's angle
    /// from the next step on (the calibration maps channels to joints; others are ignored). A
    /// channel at 0 (full off) sends no pulse: its servo goes limp.
    pub fn set_pulses(&mut self, pulses: &[u16; CHANNELS]) {
        self.pulses = *pulses;
        for leg in LegId::ALL {
            for joint in Joint::ALL {
                let servo = self.robot.config.servo(leg, joint);
                let s = &mut self.joints[leg.index()][joint.index()];
                s.target_rad = angle_from_pulse(servo, pulses[s.channel]);
            }
        }
    }

    /// The state measured at the last step.
    pub fn state(&self) -> &MeasuredState {
        &self.state
    }

    /// One physics step of [`Physics::dt`].
    pub fn step(&mut self) {
        self.drive_servos();
        let pushed = self.push != Vec3::ZERO;
        if pushed && let Some(rb) = self.world.bodies.get_mut(self.base) {
            rb.add_force(self.push / self.dt, true);
        }
        self.world.step();
        if pushed {
            self.push = Vec3::ZERO;
            if let Some(rb) = self.world.bodies.get_mut(self.base) {
                rb.reset_forces(true);
            }
        }
        self.state.steps += 1;
        self.state.time_s = self.state.steps as f64 * f64::from(self.dt);
        self.measure();
    }

    /// Runs the steps that bring the simulated time to the nearest step of `time + dt_s`
    /// (drift-free: 100 calls of 0.01 s at 1 kHz are exactly 1000 steps). Returns the number
    /// of steps run.
    pub fn advance(&mut self, dt_s: f64) -> u64 {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return 0;
        }
        let end = self.state.time_s + dt_s;
        let target = (end / f64::from(self.dt)).round() as u64;
        let n = target.saturating_sub(self.state.steps);
        for _ in 0..n {
            self.step();
        }
        n
    }

    /// Each servo's duty from its angle error, as the velocity motor's target; a servo
    /// without a pulse only resists being turned (its gear train).
    fn drive_servos(&mut self) {
        let joints = &mut self.joints;
        let set = &mut self.world.multibody_joints;
        let limp_fraction = self.params.limp_damping_fraction;
        for s in joints.iter_mut().flatten() {
            let Some((mb, id)) = set.get_mut(s.handle) else {
                continue;
            };
            let Some(link) = mb.link_mut(id) else {
                continue;
            };
            let powered = self.outputs_enabled && self.pulses[s.channel] != 0;
            let angle = link.joint.coords()[3];
            s.duty = if powered {
                s.params.duty(s.target_rad - angle, s.deadband_rad)
            } else {
                0.0
            };
            let damping = s.params.damping_nm_s() * if powered { 1.0 } else { limp_fraction };
            link.joint.data.set_motor_velocity(
                JointAxis::AngX,
                s.duty * s.params.no_load_speed_rad_s,
                damping,
            );
        }
    }

    fn measure(&mut self) {
        let w = &self.world;
        if let Some(rb) = w.bodies.get(self.base) {
            let p = *rb.position();
            let v = rb.velocity_at_point(p.translation);
            let omega = rb.angvel();
            self.state.position_m = p.translation.to_array();
            self.state.orientation_xyzw = p.rotation.to_array();
            self.state.linear_velocity_m_s = v.to_array();
            self.state.angular_velocity_rad_s = omega.to_array();
            // The IMU: specific force and rate in the body's axes (no acceleration before the
            // first step).
            let accel = if self.state.steps == 0 {
                Vec3::ZERO
            } else {
                (v - self.last_velocity) / self.dt
            };
            let gravity = Vec3::new(0.0, 0.0, -self.params.gravity_m_s2);
            let to_body = p.rotation.inverse();
            self.state.imu = self.imu.read(
                (to_body * (accel - gravity)).to_array(),
                (to_body * omega).to_array(),
            );
            self.last_velocity = v;
        }
        self.state.outputs_enabled = self.outputs_enabled;
        let (mut mass, mut moment) = (0.0, Vec3::ZERO);
        for rb in self.links.iter().filter_map(|h| w.bodies.get(*h)) {
            mass += rb.mass();
            moment += rb.mass() * rb.center_of_mass();
        }
        let com = if mass > 0.0 {
            moment / mass
        } else {
            Vec3::ZERO
        };
        self.state.com_m = com.to_array();
        // The links after the base, leg by leg: coax, femur, tibia.
        let points = self.state.joint_points_m.iter_mut().flatten();
        for (slot, h) in points.zip(self.links.iter().skip(1)) {
            if let Some(rb) = w.bodies.get(*h) {
                *slot = rb.position().translation.to_array();
            }
        }
        for leg in LegId::ALL {
            for joint in Joint::ALL {
                let s = &self.joints[leg.index()][joint.index()];
                let Some((mb, id)) = w.multibody_joints.get(s.handle) else {
                    continue;
                };
                let Some(link) = mb.link(id) else {
                    continue;
                };
                let speed = mb.joint_velocity(link).get(0).copied().unwrap_or(0.0);
                self.state.joints[leg.index()][joint.index()] = JointState {
                    angle_rad: link.joint.coords()[3],
                    speed_rad_s: speed,
                    target_rad: s.target_rad,
                    torque_nm: s.params.torque(s.duty, speed),
                };
            }
            let (collider, centre, radius) = self.feet[leg.index()];
            let mut contact = FootContact::default();
            let mut normal = Vec3::ZERO;
            for pair in w.narrow_phase.contact_pairs_with(collider) {
                // A pair within rapier's prediction distance has "active" contacts that carry
                // nothing while the foot is still millimetres above the ground: a foot is on
                // the ground when the ground pushes it.
                let impulse = pair.total_impulse_magnitude();
                if pair.has_any_active_contact() && impulse > 0.0 {
                    contact.on = true;
                    contact.normal_force_n += impulse / self.dt;
                    // The manifolds' normals point from the pair's first collider to its
                    // second: from the ground into the foot when the ground is first.
                    let sign = if pair.collider1 == collider {
                        -1.0
                    } else {
                        1.0
                    };
                    for m in pair.manifolds() {
                        normal += sign * m.data.normal;
                    }
                }
            }
            contact.normal = normal.normalize_or_zero().to_array();
            if let Some(rb) = w.bodies.get(self.tibias[leg.index()]) {
                let bottom = rb.position() * centre - Vec3::new(0.0, 0.0, radius);
                let v = rb.velocity_at_point(bottom);
                contact.slip_speed_m_s = (v.x * v.x + v.y * v.y).sqrt();
                contact.point_m = bottom.to_array();
            }
            self.state.feet[leg.index()] = contact;
        }
        let mut down = [Vector2::zeros(); 4];
        let mut n = 0;
        for foot in self.state.feet.iter().filter(|f| f.on) {
            if let Some(slot) = down.get_mut(n) {
                *slot = Vector2::new(foot.point_m[0], foot.point_m[1]);
                n += 1;
            }
        }
        self.state.support_margin_m =
            SupportPolygon::hull(&down[..n]).margin(&Vector2::new(com.x, com.y));
    }
}

fn mass_properties(l: &quadwalk_model::LinkProps) -> Result<MassProperties, PhysicsError> {
    let i = &l.inertial;
    if i.com_rpy_rad.iter().any(|v| *v != 0.0) {
        return Err(PhysicsError::RotatedInertial(l.name.clone()));
    }
    let finite = i
        .inertia_kg_m2
        .iter()
        .chain(&i.com_m)
        .all(|v| v.is_finite());
    if !finite || i.inertia_kg_m2[..3].iter().any(|v| *v < 0.0) {
        return Err(PhysicsError::BadLink {
            link: l.name.clone(),
            what: "the inertial must be finite, its tensor's diagonal at least 0",
        });
    }
    let [ixx, iyy, izz, ixy, ixz, iyz] = i.inertia_kg_m2.map(|v| v as f32);
    let m = Mat3::from_cols(
        Vec3::new(ixx, ixy, ixz),
        Vec3::new(ixy, iyy, iyz),
        Vec3::new(ixz, iyz, izz),
    );
    Ok(MassProperties::with_inertia_matrix(
        vec3(i.com_m),
        i.mass_kg as f32,
        m,
    ))
}

/// Adds a link's collision shape to body `parent`, at `at` (the link's frame in the body's).
/// A URDF cylinder becomes a capsule of the same radius and overall length (cheaper and
/// smoother contacts; `check_urdf` knows no capsule).
fn add_collider(
    world: &mut PhysicsWorld,
    parent: RigidBodyHandle,
    link: &str,
    c: &Collision,
    at: Pose,
    groups: InteractionGroups,
    friction: f32,
) -> Result<ColliderHandle, PhysicsError> {
    let sizes: &[f64] = match &c.shape {
        CollisionShape::Box { size_m } => size_m,
        CollisionShape::Sphere { radius_m } => std::slice::from_ref(radius_m),
        CollisionShape::Cylinder { radius_m, length_m }
        | CollisionShape::Capsule { radius_m, length_m } => &[*radius_m, *length_m],
        CollisionShape::Mesh { .. } => &[],
    };
    let placed = c.xyz_m.iter().chain(&c.rpy_rad).all(|v| v.is_finite());
    if !placed || sizes.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        return Err(PhysicsError::BadLink {
            link: link.to_owned(),
            what: "a collision shape's size must be finite and positive, its origin finite",
        });
    }
    let builder = match &c.shape {
        CollisionShape::Box { size_m } => ColliderBuilder::cuboid(
            0.5 * size_m[0] as f32,
            0.5 * size_m[1] as f32,
            0.5 * size_m[2] as f32,
        ),
        CollisionShape::Sphere { radius_m } => ColliderBuilder::ball(*radius_m as f32),
        CollisionShape::Cylinder { radius_m, length_m } => {
            let r = *radius_m as f32;
            ColliderBuilder::capsule_z((0.5 * *length_m as f32 - r).max(0.0), r)
        }
        CollisionShape::Capsule { radius_m, length_m } => {
            ColliderBuilder::capsule_z(0.5 * *length_m as f32, *radius_m as f32)
        }
        CollisionShape::Mesh { filename } => {
            return Err(PhysicsError::UnsupportedShape {
                link: link.to_owned(),
                shape: format!("mesh `{filename}`"),
            });
        }
    };
    let local = at * Pose::from_parts(vec3(c.xyz_m), rpy_rotation(c.rpy_rad));
    let collider = builder
        .position(local)
        .density(0.0)
        .friction(friction)
        .restitution(0.0)
        .collision_groups(groups)
        .build();
    Ok(world
        .colliders
        .insert_with_parent(collider, parent, &mut world.bodies))
}
