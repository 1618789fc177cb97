//! The body: one control tick from a [`Command`] to twelve joint commands.
//!
//! ```text
//! Command ─► slew ─► state machine ─► gait clock ─► foot targets (footprint frame)
//!        ─► COM compensation + posture ─► feet in body frame ─► leg IK ─► servo calibration
//!        ─► TickOutput { joints, legs (FK), feet, COM, support polygon, margin, pose }
//! ```
//!
//! # Frames
//! Foot targets live in the **footprint frame**: on the ground under the body's neutral position,
//! with the body's axes but none of its posture. The body (`base_link`) sits in it at
//! `(shift_x, shift_y, height)`, rotated by roll, pitch and yaw. Odometry integrates the footprint
//! frame's motion over the ground, so [`TickOutput::world_from_body`] walks across the world.
//!
//! # States
//! `Home` (servos at their home degrees) → `Moving` (a timed servo move) → `Standing` →
//! `Starting` (the body shifts over before the first foot lifts, with COM compensation) →
//! `Walking` → `Stopping` (every foot takes one last step to its standing point) → `Standing`.
//! A gait change, the stand action and the home action all first bring the body to `Standing`,
//! so none of them ever makes a foot jump. [`BodyState`] names the state; inside, each state
//! carries the data only it has (`Moving` its timed move and where it ends, `Starting` its shift
//! blend, `Stopping` the feet that have landed).
//!
//! # One tick, step by step
//! `Body::tick` = `accept` (dt and command) → `slew` → `step_state` (one transition at most) →
//! `run_gait` (feet, odometry, phase) → `compensation_shift` → `output`, which is `drive_servos`
//! (`Home`, `Moving`) or `posture` + `place_feet` (IK, servo calibration), then `footing`
//! (support polygon, COM, margin).

use crate::balance::{FallTest, Gravity, Levelling, Measured, Measurement};
use crate::config::{GaitTiming, RobotConfig};
use crate::gait::{Gait, StepMotion, frac, swing_point};
use crate::leg::{self, Joint, JointAngles, LegId, LegPoints};
use crate::planner::{self, Planner};
use crate::servo::{JointCommand, TimedMove};
use crate::stability::{
    SupportPolygon, center_of_mass, closest_safe_point, handover_point, shift_gain, smoothstep,
};
use crate::steering::{Steering, SteeringError, step_motion};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector2, Vector3};

/// The largest accepted time step, seconds.
pub const MAX_DT_S: f32 = 0.05;

/// How long the body takes to shift over before the first step, and back after the last, s.
pub const SHIFT_TIME_S: f32 = 0.3;

/// Extra margin the compensation aims for beyond the configured one, absorbing the COM model's
/// linearisation, metres.
const MARGIN_BUFFER_M: f32 = 0.003;

/// Under the planner, how far either side of a shared diagonal the COM is when one swing ends
/// and the next begins, metres: the margin at those hand-overs. At 4 mm a sideways push of
/// 1 N·s while walking tipped the simulated robot; at 8 mm it rides it out
/// (`crates/quadwalk-physics/README.md`, "Balance").
const CROSSING_M: f32 = 0.008;

/// Shortest four-foot phase, as a fraction of the gait cycle, that holds a whole COM transition
/// between two support triangles. A shorter one (stance fraction 0.75 has none) makes the
/// transition reach into the swings on either side, centred on the hand-over.
const MIN_TRANSITION: f32 = 0.05;

/// The slowest cadence while walking, as a fraction of the maximum speed, so a stop completes.
const MIN_CADENCE: f32 = 0.1;

/// What the operator asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Mode {
    /// Walk and pose as the steering says (standing when the motion inputs are zero).
    Walk,
    /// Stop walking and stand; posture inputs still apply.
    Stand,
    /// Stop, then move every servo to its home degrees (the seed's `Home()`).
    Home,
}

/// One command: the steering, the gait and the mode. Pass the latest command every tick.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Command {
    /// Steering inputs (targets; the body slews toward them).
    pub steering: Steering,
    /// The gait to walk in.
    pub gait: Gait,
    /// Walk, stand or home.
    pub mode: Mode,
}

impl Command {
    /// Stand still in the walk gait.
    pub const STAND: Command = Command {
        steering: Steering::STAND,
        gait: Gait::Walk,
        mode: Mode::Walk,
    };

    /// Walk in the walk gait with the `forward` and `turn` inputs (in `[−1, 1]`), everything
    /// else as in [`Command::STAND`].
    pub const fn walk(forward: f32, turn: f32) -> Command {
        Command {
            steering: Steering {
                forward,
                turn,
                ..Steering::STAND
            },
            ..Command::STAND
        }
    }

    /// Checks the command against the robot's limits.
    pub fn validate(&self, config: &RobotConfig) -> Result<(), CommandError> {
        self.steering
            .validate(config.gait.max_speed_mps)
            .map_err(CommandError::Steering)?;
        if !self.gait.is_valid() {
            return Err(CommandError::Gait);
        }
        Ok(())
    }
}

impl Default for Command {
    fn default() -> Self {
        Command::STAND
    }
}

/// Why a tick's input was rejected. The tick still runs, on the last valid command.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum CommandError {
    /// A steering input is invalid.
    Steering(SteeringError),
    /// A custom gait's offsets are not all in `[0, 1)`.
    Gait,
    /// `dt` is not in `(0, MAX_DT_S]`; the tick did not advance time.
    TimeStep,
}

impl core::fmt::Display for CommandError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            CommandError::Steering(e) => e.fmt(f),
            CommandError::Gait => f.write_str("gait offsets must be finite and in [0, 1)"),
            CommandError::TimeStep => write!(f, "time step must be in (0, {MAX_DT_S}] s"),
        }
    }
}

/// Where the body is in its life cycle (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum BodyState {
    /// Servos held at their home degrees.
    Home,
    /// A timed servo move is under way.
    Moving,
    /// Standing in the walking position; posture inputs apply.
    Standing,
    /// Shifting the body over before the first step.
    Starting,
    /// Walking.
    Walking,
    /// Taking the last steps back to the standing position.
    Stopping,
    /// A fall was measured: stopped, every servo moving to (then holding) the safe crouch.
    Fallen,
}

impl BodyState {
    /// A number per state, 0–6 in declaration order (Home … Fallen).
    pub const fn kind(self) -> u8 {
        match self {
            BodyState::Home => 0,
            BodyState::Moving => 1,
            BodyState::Standing => 2,
            BodyState::Starting => 3,
            BodyState::Walking => 4,
            BodyState::Stopping => 5,
            BodyState::Fallen => 6,
        }
    }

    /// The state's name as used in logs.
    pub fn name(self) -> &'static str {
        match self {
            BodyState::Home => "home",
            BodyState::Moving => "moving",
            BodyState::Standing => "standing",
            BodyState::Starting => "starting",
            BodyState::Walking => "walking",
            BodyState::Stopping => "stopping",
            BodyState::Fallen => "fallen",
        }
    }
}

/// One foot in a tick's output.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FootState {
    /// Where the commanded joint angles put the foot, body frame (what is drawn).
    pub position_m: Vector3<f32>,
    /// The foot target the gait asked for, body frame.
    pub target_m: Vector3<f32>,
    /// The same target in the footprint frame (ground at z = 0).
    pub target_in_footprint_m: Vector3<f32>,
    /// The leg's gait phase in `[0, 1)`.
    pub phase: f32,
    /// On the ground (in stance).
    pub stance: bool,
    /// The target was reachable; when false, the leg keeps its last reachable angles.
    pub reachable: bool,
}

impl FootState {
    /// A foot at the body origin, in stance, reachable: the starting value of an output.
    pub const REST: FootState = FootState {
        position_m: Vector3::new(0.0, 0.0, 0.0),
        target_m: Vector3::new(0.0, 0.0, 0.0),
        target_in_footprint_m: Vector3::new(0.0, 0.0, 0.0),
        phase: 0.0,
        stance: true,
        reachable: true,
    };
}

/// Everything one tick computed.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TickOutput {
    /// Ticks since the body was made, starting at 1.
    pub tick: u64,
    /// The body's state after this tick.
    pub state: BodyState,
    /// The active gait.
    pub gait: Gait,
    /// The gait clock's phase in `[0, 1)`.
    pub phase: f32,
    /// The slewed steering the tick applied.
    pub steering: Steering,
    /// Every joint's command, `[leg][joint]`.
    pub joints: [[JointCommand; 3]; 4],
    /// Every leg's joint points from forward kinematics of the commanded angles, body frame.
    pub legs: [LegPoints; 4],
    /// The feet.
    pub feet: [FootState; 4],
    /// Centre of mass, body frame.
    pub com_m: Vector3<f32>,
    /// The COM's ground projection, footprint frame.
    pub com_ground_m: Vector2<f32>,
    /// Support polygon of the feet in stance, footprint frame.
    pub support: SupportPolygon,
    /// Static stability margin: distance from the COM projection to the nearest support edge,
    /// positive inside, metres.
    pub stability_margin_m: f32,
    /// The COM compensation's body shift, footprint frame, metres.
    pub compensation_m: Vector2<f32>,
    /// The body's pose in the world (odometry ∘ posture): `world → base_link`.
    pub world_from_body: Isometry3<f32>,
    /// The footprint frame's pose in the world (odometry only).
    pub world_from_footprint: Isometry3<f32>,
    /// Ground speed of the body from the step and the stance time, m/s.
    pub ground_speed_mps: f32,
    /// Yaw rate of the body, rad/s.
    pub yaw_rate_rps: f32,
    /// The command asked for more speed than the gait can walk at with the servos within their
    /// limits ([`crate::planner`]); `ground_speed_mps` is the speed walked. Never set under the
    /// seed's timing.
    pub speed_limited: bool,
    /// The measured attitude this tick ran on ([`Body::tick_measured`]), if any.
    pub measurement: Option<Measurement>,
    /// The levelling's correction, `(roll, pitch)` radians, on top of the posture inputs.
    pub levelling_rad: Vector2<f32>,
    /// The reason this tick's command or `dt` was rejected, if it was.
    pub error: Option<CommandError>,
}

impl TickOutput {
    /// The command of one joint.
    pub fn joint(&self, leg: LegId, joint: Joint) -> &JointCommand {
        &self.joints[leg.index()][joint.index()]
    }

    /// The angles commanded to one leg (after the servo limits).
    pub fn angles(&self, leg: LegId) -> JointAngles {
        angles_of(&self.joints[leg.index()])
    }
}

#[derive(Clone, Copy, Debug)]
struct Foot {
    /// Position in the footprint frame.
    position: Vector3<f32>,
    /// Where the current (or last) swing started, ground plane (under the planner, carried
    /// with the ground while the foot swings).
    liftoff: Vector2<f32>,
}

/// The footprint frame's pose on the ground, integrated from the stance feet's motion.
#[derive(Clone, Copy, Debug)]
struct Odometry {
    position: Vector2<f32>,
    yaw: f32,
    /// `(sin, cos)` of half the yaw: the quaternion's parts, and (doubled) the yaw's own.
    half_yaw: (f32, f32),
}

impl Odometry {
    const START: Odometry = Odometry {
        position: Vector2::new(0.0, 0.0),
        yaw: 0.0,
        half_yaw: (0.0, 1.0),
    };

    /// Moves by `d` (in the footprint frame before the move) and turns by `dyaw`.
    fn advance(&mut self, d: &Vector2<f32>, dyaw: f32) {
        let (sh, ch) = self.half_yaw;
        let (s, c) = (2.0 * sh * ch, ch * ch - sh * sh);
        self.position += Vector2::new(c * d.x - s * d.y, s * d.x + c * d.y);
        // No turn leaves the yaw's bits as they are (it starts at +0 and so is never −0), and
        // its sine and cosine with them.
        if dyaw != 0.0 {
            self.yaw += dyaw;
            self.half_yaw = (libm::sinf(0.5 * self.yaw), libm::cosf(0.5 * self.yaw));
        }
    }

    fn world_from_footprint(&self) -> Isometry3<f32> {
        let (sh, ch) = self.half_yaw;
        Isometry3::from_parts(
            Translation3::new(self.position.x, self.position.y, 0.0),
            UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(ch, 0.0, 0.0, sh)),
        )
    }
}

/// A body shift that runs from `from` over `duration_s` ([`SHIFT_TIME_S`] under the seed's
/// timing), eased by [`smoothstep`].
#[derive(Clone, Copy, Debug)]
struct ShiftBlend {
    from: Vector2<f32>,
    elapsed_s: f32,
    duration_s: f32,
}

impl ShiftBlend {
    /// A blend from no shift that has run its course.
    const DONE: ShiftBlend = ShiftBlend {
        from: Vector2::new(0.0, 0.0),
        elapsed_s: SHIFT_TIME_S,
        duration_s: SHIFT_TIME_S,
    };

    /// A blend that starts now from `from` and lasts `duration_s`.
    fn starting_at(from: Vector2<f32>, duration_s: f32) -> ShiftBlend {
        ShiftBlend {
            from,
            elapsed_s: 0.0,
            duration_s,
        }
    }

    fn is_done(&self) -> bool {
        self.elapsed_s >= self.duration_s
    }

    fn progress(&self) -> f32 {
        smoothstep(self.elapsed_s / self.duration_s)
    }

    /// The shift on the way from `from` to `to`.
    fn toward(&self, to: Vector2<f32>) -> Vector2<f32> {
        self.from + (to - self.from) * self.progress()
    }

    /// The shift on the way from `from` back to none.
    fn fade(&self) -> Vector2<f32> {
        self.from * (1.0 - self.progress())
    }
}

/// Where a timed servo move leaves the body.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum MoveEnd {
    /// At the home degrees: [`State::Home`].
    Home,
    /// In the walking position, feet at their neutral points: [`State::Standing`].
    Standing,
}

/// The state machine (see the module docs), each state with the data only it has; its public
/// face is [`BodyState`]. A word-sized tag puts the timed move on a word boundary right after
/// it, so that entering `Moving` copies it word by word (with a byte tag the copy took in the
/// padding and ran byte by byte on the Cortex-M7).
#[derive(Clone, Copy, Debug)]
#[repr(u32)]
enum State {
    /// Servos held at their home degrees.
    Home,
    /// A timed servo move, and where it ends.
    Moving {
        timed_move: TimedMove,
        then: MoveEnd,
    },
    /// Standing in the walking position.
    Standing,
    /// Shifting over before the first step: the blend from the standing shift to the plan.
    Starting { blend: ShiftBlend },
    /// Walking.
    Walking,
    /// The last steps: which feet have touched down since the stop began.
    Stopping { landed: [bool; 4] },
    /// A measured fall: the timed move to the safe crouch (then held), and how long the body
    /// has been upright since.
    Fallen {
        timed_move: TimedMove,
        upright_s: f32,
    },
}

impl State {
    const fn kind(&self) -> BodyState {
        match self {
            State::Home => BodyState::Home,
            State::Moving { .. } => BodyState::Moving,
            State::Standing => BodyState::Standing,
            State::Starting { .. } => BodyState::Starting,
            State::Walking => BodyState::Walking,
            State::Stopping { .. } => BodyState::Stopping,
            State::Fallen { .. } => BodyState::Fallen,
        }
    }

    /// The gait clock runs.
    const fn is_walking(&self) -> bool {
        matches!(self, State::Walking | State::Stopping { .. })
    }

    /// The servos follow degrees directly, with no posture and no feet.
    const fn is_servo_driven(&self) -> bool {
        matches!(
            self,
            State::Home | State::Moving { .. } | State::Fallen { .. }
        )
    }
}

/// Where the body sits in the footprint frame this tick.
#[derive(Clone, Copy, Debug)]
struct Pose {
    footprint_from_body: Isometry3<f32>,
    /// No posture rotation, so the frames differ by a translation only.
    upright: bool,
}

impl Pose {
    fn new(translation: Vector3<f32>, rotation: UnitQuaternion<f32>, upright: bool) -> Pose {
        Pose {
            footprint_from_body: Isometry3::from_parts(Translation3::from(translation), rotation),
            upright,
        }
    }

    fn translation(&self) -> Vector3<f32> {
        self.footprint_from_body.translation.vector
    }

    fn in_footprint(&self, p: &Vector3<f32>) -> Vector3<f32> {
        if self.upright {
            p + self.translation()
        } else {
            self.footprint_from_body
                .transform_point(&(*p).into())
                .coords
        }
    }

    fn in_body(&self, p: &Vector3<f32>) -> Vector3<f32> {
        let d = p - self.translation();
        if self.upright {
            d
        } else {
            self.footprint_from_body
                .rotation
                .inverse_transform_vector(&d)
        }
    }
}

/// How the body stands on its feet this tick: the support polygon, the COM and the margin.
struct Footing {
    support: SupportPolygon,
    com_m: Vector3<f32>,
    com_ground_m: Vector2<f32>,
    margin_m: f32,
}

const NO_LEG: LegPoints = LegPoints {
    coax: Vector3::new(0.0, 0.0, 0.0),
    femur: Vector3::new(0.0, 0.0, 0.0),
    tibia: Vector3::new(0.0, 0.0, 0.0),
    foot: Vector3::new(0.0, 0.0, 0.0),
};

/// A gait's bounds under the planner. The named gaits' are computed once, on the body standing
/// as [`Body::new`] makes it, so a gait change costs a tick nothing (it cost 6–7 thousand
/// instructions on the Cortex-M7); a custom gait's when it is chosen.
#[derive(Clone, Copy, Debug)]
struct GaitBounds {
    /// The fastest stance-foot speed, m/s.
    top_speed_mps: f32,
    /// The COM path's shortest cycle, s (0 without one).
    shift_cycle_s: f32,
    /// How long the shift before the first step and back after the last takes, s.
    blend_s: f32,
}

impl GaitBounds {
    /// The seed's timing has none: no top speed, the seed's shift time.
    const NONE: GaitBounds = GaitBounds {
        top_speed_mps: 0.0,
        shift_cycle_s: 0.0,
        blend_s: SHIFT_TIME_S,
    };
}

/// The robot's body: all the state of the motion core. Feed it [`Body::tick`].
#[derive(Clone, Debug)]
pub struct Body {
    config: RobotConfig,
    command: Command,
    steering: Steering,
    gait: Gait,
    /// The swing order when COM compensation applies to `gait`.
    sequence: Option<[(LegId, f32); 4]>,
    /// The stance fraction `gait` walks at: the configured one, or under the planner
    /// [`planner::compensated_stance`].
    stance: f32,
    /// The planner's bounds of this robot ([`GaitTiming::Servo`]).
    planner: Planner,
    /// The named gaits' bounds, in [`Gait::NAMED`] order.
    named_bounds: [GaitBounds; 6],
    /// `gait`'s bounds.
    bounds: GaitBounds,
    /// The last tick's command asked for more than the top speed.
    speed_limited: bool,
    /// The ground's motion per stance the gait last walked with (the planner's COM path runs
    /// on it).
    motion: StepMotion,
    state: State,
    /// The gait clock; it keeps its last value while standing.
    phase: f32,
    feet: [Foot; 4],
    neutral: [Vector2<f32>; 4],
    neutral_radius_m: f32,
    /// [`shift_gain`] of the mass model.
    shift_gain: f32,
    /// Servo degrees of the walking position, the target of the move out of `Home`.
    walking_deg: [[f32; 3]; 4],
    /// The last tick's joint commands (after the servo limits): their angles are the fallback
    /// of an unreachable leg and where a timed move starts.
    joints: [[JointCommand; 3]; 4],
    /// The COM compensation's body shift, footprint frame.
    shift: Vector2<f32>,
    /// The shift's way back to none since the body last entered `Standing`: it runs while
    /// standing and in an uncompensated gait, and stands still while the servos are driven.
    settle: ShiftBlend,
    /// The last tick's COM projection, the feedback of the compensation.
    com_ground: Vector2<f32>,
    odometry: Odometry,
    /// Servo degrees of the safe crouch, where a fall leaves the servos.
    crouch_deg: [[f32; 3]; 4],
    /// The levelling's correction of the body's attitude.
    level: Levelling,
    /// This tick's measured attitude, if one was handed in.
    measured: Option<Measured>,
    /// The fall and upright tests.
    fall: FallTest,
    /// Gravity's direction, low-passed, which the COM is projected along.
    gravity: Gravity,
    tick: u64,
}

impl Body {
    /// A body standing in the walking position.
    pub fn new(config: RobotConfig) -> Result<Body, crate::config::ConfigError> {
        config.validate()?;
        let neutral = LegId::ALL.map(|leg| config.neutral_foot(leg));
        let neutral_radius_m = neutral.iter().map(crate::fpu::norm).sum::<f32>() / 4.0;
        let angles = standing_angles(&config, &neutral, config.stand.height_m)?;
        // Validated: within the legs' reach (a servo short of it holds its limit).
        let crouch = standing_angles(&config, &neutral, config.balance.crouch_height_m)?;
        let mut body = Body {
            config,
            command: Command::STAND,
            steering: Steering::STAND,
            gait: Gait::Walk,
            sequence: None,
            stance: config.gait.stance_fraction,
            planner: Planner::new(&config, &neutral),
            named_bounds: [GaitBounds::NONE; 6],
            bounds: GaitBounds::NONE,
            speed_limited: false,
            motion: StepMotion::NONE,
            state: State::Standing,
            phase: 0.0,
            feet: neutral.map(|n| Foot {
                position: Vector3::new(n.x, n.y, 0.0),
                liftoff: n,
            }),
            neutral,
            neutral_radius_m,
            shift_gain: shift_gain(&config.mass),
            walking_deg: walking_deg(&config, &angles),
            joints: LegId::ALL.map(|leg| {
                let a = angles[leg.index()];
                Joint::ALL.map(|joint| config.servo(leg, joint).command(a.get(joint)))
            }),
            shift: Vector2::zeros(),
            settle: ShiftBlend::DONE,
            com_ground: Vector2::zeros(),
            odometry: Odometry::START,
            crouch_deg: walking_deg(&config, &crouch),
            level: Levelling::NONE,
            measured: None,
            fall: FallTest::new(&config.balance),
            gravity: Gravity::NONE,
            tick: 0,
        };
        // Seed the COM estimate with the standing pose (the planner's COM path starts there).
        body.com_ground = body.output(0.0, None).com_ground_m;
        let mut bounds = [GaitBounds::NONE; 6];
        for (slot, gait) in bounds.iter_mut().zip(Gait::NAMED) {
            body.set_gait_shape(gait);
            *slot = body.gait_bounds();
        }
        body.named_bounds = bounds;
        body.set_gait(Gait::Walk);
        Ok(body)
    }

    /// A body whose servos are at their home degrees, as after the seed's `Home()` at boot. The
    /// first `Walk` or `Stand` command moves it to the walking position with a timed move.
    pub fn at_home(config: RobotConfig) -> Result<Body, crate::config::ConfigError> {
        let mut body = Body::new(config)?;
        body.state = State::Home;
        let home = body.home_deg();
        for leg in LegId::ALL {
            for joint in Joint::ALL {
                let servo = body.config.servo(leg, joint);
                body.joints[leg.index()][joint.index()] =
                    servo.command_degrees(home[leg.index()][joint.index()]);
            }
        }
        body.command.mode = Mode::Home;
        Ok(body)
    }

    /// The configuration this body runs.
    pub fn config(&self) -> &RobotConfig {
        &self.config
    }

    /// The current state.
    pub fn state(&self) -> BodyState {
        self.state.kind()
    }

    /// The last valid command.
    pub fn command(&self) -> &Command {
        &self.command
    }

    fn home_deg(&self) -> [[f32; 3]; 4] {
        LegId::ALL.map(|leg| Joint::ALL.map(|joint| self.config.servo(leg, joint).home_deg))
    }

    fn set_gait(&mut self, gait: Gait) {
        self.set_gait_shape(gait);
        // A custom gait's kind is past the named ones.
        self.bounds = match self.named_bounds.get(usize::from(gait.kind())) {
            Some(bounds) => *bounds,
            None => self.gait_bounds(),
        };
    }

    /// The gait, its stance and its swing order.
    fn set_gait_shape(&mut self, gait: Gait) {
        self.gait = gait;
        let cfg = &self.config.gait;
        let planned = cfg.timing == GaitTiming::Servo;
        self.stance = if planned && cfg.com_compensation {
            planner::compensated_stance(&gait, cfg.stance_fraction)
        } else {
            cfg.stance_fraction
        };
        self.sequence = if cfg.com_compensation {
            gait.swing_sequence(self.stance)
        } else {
            None
        };
    }

    /// The current gait's bounds on the body as it stands now (none under the seed's timing).
    fn gait_bounds(&self) -> GaitBounds {
        if self.config.gait.timing != GaitTiming::Servo {
            return GaitBounds::NONE;
        }
        let swing = 1.0 - self.stance;
        let (shift_cycle_s, reach_m) = match &self.sequence {
            Some(seq) => planner::com_bounds(
                &planner::Support {
                    seq,
                    offsets: self.gait.offsets(),
                    stance: self.stance,
                    neutral: &self.neutral,
                    motion: &StepMotion::NONE,
                    planted: None,
                },
                self.inset_m(),
                CROSSING_M,
                &self.unshifted_com(),
                &self.config.limits,
            ),
            None => (0.0, 0.0),
        };
        let limits = &self.config.limits;
        GaitBounds {
            top_speed_mps: self.planner.top_speed_mps(swing, shift_cycle_s),
            shift_cycle_s,
            // A smoothstep over d peaks at 1.5·d/t and 6·d/t².
            blend_s: SHIFT_TIME_S
                .max(1.5 * reach_m / limits.body_speed_mps)
                .max(crate::fpu::sqrtf(6.0 * reach_m / limits.body_accel_mps2)),
        }
    }

    /// The support the planner's COM path runs on, the ground moving by `motion` per stance,
    /// from the feet's `planted` points.
    fn support<'a>(
        &'a self,
        seq: &'a [(LegId, f32); 4],
        motion: &'a StepMotion,
        planted: &'a [Vector2<f32>; 4],
    ) -> planner::Support<'a> {
        planner::Support {
            seq,
            offsets: self.gait.offsets(),
            stance: self.stance,
            neutral: &self.neutral,
            motion,
            planted: Some(planner::Planted {
                phase: self.phase,
                points: planted,
            }),
        }
    }

    /// Each foot's point on the ground now, footprint frame: a stance foot's own, a swinging
    /// foot's lift-off point (under the planner, carried with the ground).
    fn planted_points(&self) -> [Vector2<f32>; 4] {
        let offsets = self.gait.offsets();
        LegId::ALL.map(|leg| {
            let i = leg.index();
            let foot = &self.feet[i];
            if frac(self.phase + offsets[i]) <= self.stance {
                foot.position.xy()
            } else {
                foot.liftoff
            }
        })
    }

    /// How far inside the support triangle the compensation aims, metres.
    fn inset_m(&self) -> f32 {
        self.config.gait.stability_margin_m + MARGIN_BUFFER_M
    }

    /// The COM's ground projection the body would have without the compensation's shift.
    fn unshifted_com(&self) -> Vector2<f32> {
        self.com_ground - self.shift * self.shift_gain
    }

    /// The fastest ground speed of the body walking straight in the current gait with the
    /// servos within their limits, m/s ([`crate::planner`]); `None` under the seed's timing,
    /// which has no such limit.
    pub fn top_speed_mps(&self) -> Option<f32> {
        (self.config.gait.timing == GaitTiming::Servo).then_some(self.bounds.top_speed_mps)
    }

    /// Advances the body by `dt` seconds under `command` and returns every joint command.
    ///
    /// Deterministic, allocation-free and bounded in time. An invalid command or `dt` is
    /// reported in [`TickOutput::error`] and the tick runs on the last valid command (with no
    /// time step for an invalid `dt`); nothing here panics or yields NaN for finite input.
    pub fn tick(&mut self, dt: f32, command: &Command) -> TickOutput {
        self.tick_measured(dt, command, None)
    }

    /// [`Body::tick`] with the attitude the robot measured, if it has one ([`crate::balance`]):
    /// the body levels itself, projects its COM along the measured gravity and stops in the
    /// safe crouch when it falls. With `None` it is exactly [`Body::tick`]; a measurement that
    /// is not finite counts as none.
    pub fn tick_measured(
        &mut self,
        dt: f32,
        command: &Command,
        measurement: Option<&Measurement>,
    ) -> TickOutput {
        let (dt, error) = self.accept(dt, command);
        self.measured = measurement
            .filter(|m| m.is_finite())
            .map(|m| Measured::new(*m));
        self.tick += 1;
        let motion_inputs = self.slew(dt);
        self.step_state(dt, motion_inputs);
        let (ground_speed_mps, yaw_rate_rps) = self.run_gait(dt);
        self.level_body(dt);
        // COM compensation (no time step, no change: the estimate below feeds back on itself).
        if dt > 0.0 {
            self.shift = self.compensation_shift(dt);
        }
        let mut out = self.output(dt, error);
        out.ground_speed_mps = ground_speed_mps;
        out.yaw_rate_rps = yaw_rate_rps;
        self.com_ground = out.com_ground_m;
        out
    }

    /// The time step to run (0 for an invalid one), taking `command` if it is valid; the error
    /// of whichever was rejected, the command's first.
    fn accept(&mut self, dt: f32, command: &Command) -> (f32, Option<CommandError>) {
        let mut error = None;
        let dt = if dt.is_finite() && dt > 0.0 && dt <= MAX_DT_S {
            dt
        } else {
            error = Some(CommandError::TimeStep);
            0.0
        };
        // A command equal to the held one was validated when it arrived.
        if *command != self.command {
            match command.validate(&self.config) {
                Ok(()) => self.command = *command,
                Err(e) => error = Some(e),
            }
        }
        (dt, error)
    }

    /// Slews the steering toward the command's (no motion while a stop is wanted, no posture
    /// while the servos are driven); true when motion inputs remain.
    fn slew(&mut self, dt: f32) -> bool {
        let command = &self.command;
        let must_stop = command.mode != Mode::Walk
            || command.gait != self.gait
            || command.steering.speed_mps <= 0.0;
        let mut target = command.steering;
        if must_stop {
            target.forward = 0.0;
            target.left = 0.0;
            target.turn = 0.0;
        }
        if self.state.is_servo_driven() {
            target = target.standing_still();
        }
        self.steering
            .slew_toward(&target, dt, self.config.gait.max_speed_mps);
        self.steering.forward != 0.0 || self.steering.left != 0.0 || self.steering.turn != 0.0
    }

    /// The state machine's transitions: at most one per tick.
    fn step_state(&mut self, dt: f32, motion_inputs: bool) {
        if self.has_fallen() {
            self.begin_fall();
            return;
        }
        match &mut self.state {
            State::Home => {
                if self.command.mode != Mode::Home {
                    self.begin_move(self.walking_deg, MoveEnd::Standing);
                }
            }
            State::Moving { timed_move, then } => {
                timed_move.advance(dt);
                if timed_move.is_done() {
                    if *then == MoveEnd::Standing {
                        self.reset_feet();
                        self.state = State::Standing;
                    } else {
                        self.state = State::Home;
                    }
                }
            }
            State::Standing => self.leave_standing(motion_inputs),
            State::Starting { blend } => {
                blend.elapsed_s += dt;
                if !motion_inputs {
                    self.enter_standing();
                } else if blend.is_done() {
                    self.state = State::Walking;
                }
            }
            State::Walking => {
                if !motion_inputs {
                    self.state = State::Stopping { landed: [false; 4] };
                }
            }
            State::Stopping { .. } => {
                if motion_inputs {
                    self.state = State::Walking;
                }
            }
            State::Fallen {
                timed_move,
                upright_s,
            } => {
                timed_move.advance(dt);
                let upright = self.measured.is_some_and(|m| self.fall.is_upright(&m));
                *upright_s = if upright { *upright_s + dt } else { 0.0 };
                let s = &self.command.steering;
                let motion_commanded = self.command.mode == Mode::Walk
                    && (s.forward != 0.0 || s.left != 0.0 || s.turn != 0.0);
                if timed_move.is_done() {
                    if self.command.mode == Mode::Home {
                        self.begin_move(self.home_deg(), MoveEnd::Home);
                    } else if *upright_s >= self.config.balance.upright_time_s && !motion_commanded
                    {
                        self.begin_move(self.walking_deg, MoveEnd::Standing);
                    }
                }
            }
        }
    }

    /// A measured fall ([`FallTest::is_fall`]) while the body stands or walks on its feet.
    fn has_fallen(&self) -> bool {
        !self.state.is_servo_driven() && self.measured.is_some_and(|m| self.fall.is_fall(&m))
    }

    /// Stops where the body is and moves every servo to the safe crouch.
    fn begin_fall(&mut self) {
        self.state = State::Fallen {
            timed_move: self.move_to(self.crouch_deg),
            upright_s: 0.0,
        };
        self.settle = ShiftBlend::DONE;
        self.gravity = Gravity::NONE;
        self.steering = self.steering.standing_still();
    }

    /// The levelling's correction for this tick: only on the feet, with levelling on; in the
    /// servo-driven states there is none.
    fn level_body(&mut self, dt: f32) {
        if self.state.is_servo_driven() {
            self.level = Levelling::NONE;
            return;
        }
        let b = &self.config.balance;
        let measured = self.measured.as_ref().filter(|_| b.levelling).map(|m| &m.m);
        let p = &self.config.posture;
        let wanted = Vector2::new(
            self.steering.roll * p.roll_rad,
            self.steering.pitch * p.pitch_rad,
        );
        let limit = Vector2::new(p.roll_rad, p.pitch_rad);
        let gains = (b.level_gain_per_s, b.level_deadband_rad);
        self.level.update(measured, wanted, limit, gains, dt);
    }

    /// From `Standing`: the new gait, then a home move, or the first step.
    fn leave_standing(&mut self, motion_inputs: bool) {
        if self.command.gait != self.gait {
            self.set_gait(self.command.gait);
        }
        if self.command.mode == Mode::Home {
            self.begin_move(self.home_deg(), MoveEnd::Home);
        } else if motion_inputs {
            self.phase = 0.0;
            self.state = if self.sequence.is_some() {
                State::Starting {
                    blend: ShiftBlend::starting_at(self.shift, self.bounds.blend_s),
                }
            } else {
                // Any shift left from a compensated gait keeps settling.
                State::Walking
            };
        }
    }

    /// A timed move from the joints as they are to `to`.
    fn move_to(&self, to: [[f32; 3]; 4]) -> TimedMove {
        let from = LegId::ALL.map(|leg| {
            Joint::ALL.map(|joint| {
                let angle = self.joints[leg.index()][joint.index()].angle_rad;
                self.config.servo(leg, joint).degrees_from_angle(angle)
            })
        });
        TimedMove::new(
            from,
            to,
            self.config.servo_move_speed_dps,
            self.steering.ramp,
        )
    }

    fn begin_move(&mut self, to: [[f32; 3]; 4], then: MoveEnd) {
        let timed_move = self.move_to(to);
        self.state = State::Moving { timed_move, then };
        // The move starts from the joints as they are (any shift included) and ends at home or
        // at the walking position, with no shift: nothing is left to fade when it is done, and
        // gravity's filter starts again on the feet.
        self.settle = ShiftBlend::DONE;
        self.gravity = Gravity::NONE;
    }

    fn enter_standing(&mut self) {
        self.state = State::Standing;
        self.settle = ShiftBlend::starting_at(self.shift, self.bounds.blend_s);
    }

    fn reset_feet(&mut self) {
        for (foot, n) in self.feet.iter_mut().zip(&self.neutral) {
            foot.position = Vector3::new(n.x, n.y, 0.0);
            foot.liftoff = *n;
        }
    }

    /// The gait clock while walking: feet, odometry, phase, and the end of a stop once every
    /// foot has landed. Returns the ground speed (m/s) and the yaw rate (rad/s).
    fn run_gait(&mut self, dt: f32) -> (f32, f32) {
        self.speed_limited = false;
        let starting = matches!(self.state, State::Starting { .. });
        if !(self.state.is_walking() || starting) {
            return (0.0, 0.0);
        }
        let (motion, cycle_s) = self.timing();
        if starting {
            // The clock waits for the shift; the planner's COM path already knows the motion.
            return (0.0, 0.0);
        }
        let stance = self.stance;
        let dphase = (dt / cycle_s).min(0.5 * stance.min(1.0 - stance));
        let touched_down = self.advance_feet(&motion, dphase);
        let (d, dyaw) = motion.body_motion(dphase / stance);
        self.odometry.advance(&d, dyaw);
        self.phase = frac(self.phase + dphase);
        if let State::Stopping { landed } = &mut self.state {
            for (landed, touched) in landed.iter_mut().zip(touched_down) {
                *landed |= touched;
            }
            if landed.iter().all(|l| *l) {
                self.reset_feet();
                self.enter_standing();
            }
        }
        let stance_s = stance * cycle_s;
        (
            crate::fpu::norm(&motion.translation_m) / stance_s,
            motion.rotation_rad / stance_s,
        )
    }

    /// The ground's motion per stance and the gait cycle (s) for the steering: the seed's, or
    /// the planner's for the servos (which then also notes the motion and whether it capped
    /// the speed).
    fn timing(&mut self) -> (StepMotion, f32) {
        let gait_cfg = &self.config.gait;
        let seed_motion = step_motion(&self.config, &self.steering, self.neutral_radius_m);
        let cadence = self
            .steering
            .speed_mps
            .max(MIN_CADENCE * gait_cfg.max_speed_mps);
        let seed_cycle_s = gait_cfg.stride_m / cadence;
        match gait_cfg.timing {
            GaitTiming::Seed => (seed_motion, seed_cycle_s),
            GaitTiming::Servo => {
                let t = self.planner.timing(
                    &seed_motion,
                    seed_cycle_s,
                    self.stance,
                    1.0 - self.stance,
                    self.bounds.top_speed_mps,
                    self.bounds.shift_cycle_s,
                );
                self.speed_limited = t.limited;
                self.motion = seed_motion.scaled(t.scale);
                (self.motion, t.cycle_s)
            }
        }
    }

    /// The body shift of the COM compensation for this tick.
    fn compensation_shift(&mut self, dt: f32) -> Vector2<f32> {
        match (&self.state, &self.sequence) {
            (State::Home | State::Moving { .. } | State::Fallen { .. }, _) => Vector2::zeros(),
            (State::Walking | State::Stopping { .. }, Some(seq)) => self.planned_shift(seq),
            (State::Starting { blend }, seq) => blend.toward(match seq {
                Some(seq) => self.planned_shift(seq),
                None => Vector2::zeros(),
            }),
            (State::Standing | State::Walking | State::Stopping { .. }, _) => {
                self.settle.elapsed_s += dt;
                self.settle.fade()
            }
        }
    }

    /// The body shift that puts the COM on its planned target: [`Body::plan_shift`]'s under the
    /// seed's timing, the planner's path ([`planner::com_target`]) under the planner.
    fn planned_shift(&self, seq: &[(LegId, f32); 4]) -> Vector2<f32> {
        let unshifted_com = self.unshifted_com();
        let target = match self.config.gait.timing {
            GaitTiming::Seed => self.plan_shift(seq, &unshifted_com),
            GaitTiming::Servo => {
                let planted = self.planted_points();
                planner::com_target(
                    &self.support(seq, &self.motion, &planted),
                    self.inset_m(),
                    CROSSING_M,
                    &unshifted_com,
                    self.phase,
                ) - unshifted_com
            }
        };
        target / self.shift_gain
    }

    /// Moves every foot through `dphase` of the gait: stance feet with the ground (all by the
    /// same rigid motion, so none slips), swing feet along the Bézier to their touchdown point.
    /// Returns the feet that touched down.
    fn advance_feet(&mut self, motion: &StepMotion, dphase: f32) -> [bool; 4] {
        let stance = self.stance;
        let planned = self.config.gait.timing == GaitTiming::Servo;
        let offsets = self.gait.offsets();
        // One rigid motion for every stance foot this tick, one for every touchdown point.
        let tick_move = motion.rigid(-dphase / stance);
        let touchdown_move = motion.rigid(0.5);
        let mut touched_down = [false; 4];
        for leg in LegId::ALL {
            let i = leg.index();
            let neutral = self.neutral[i];
            let height = if leg.is_front() {
                self.config.gait.swing_height_front_m
            } else {
                self.config.gait.swing_height_rear_m
            };
            let foot = &mut self.feet[i];
            let p0 = frac(self.phase + offsets[i]);
            let p1 = p0 + dphase;
            let touchdown = || touchdown_move.apply(&neutral);
            let ground = |p: &Vector3<f32>, fraction: f32| {
                let q = motion.carry(&p.xy(), fraction);
                Vector3::new(q.x, q.y, 0.0)
            };
            let t = (p1 - stance) / (1.0 - stance);
            // Under the planner the swing runs between two points fixed on the ground: the
            // lift-off point, carried with the ground, and the point that will be the touchdown
            // point after the rest of the swing (1 − p1 of the cycle).
            let planned_swing = |foot: &mut Foot| {
                let touchdown = motion.ground_point(&neutral, 0.5 + (1.0 - p1) / stance);
                foot.position = planner::swing_point(&foot.liftoff, &touchdown, t, height);
            };
            if p0 <= stance {
                if p1 <= stance {
                    let q = tick_move.apply(&foot.position.xy());
                    foot.position = Vector3::new(q.x, q.y, 0.0);
                } else if planned {
                    foot.liftoff = tick_move.apply(&foot.position.xy());
                    planned_swing(foot);
                } else {
                    let lifted = ground(&foot.position, (stance - p0) / stance);
                    foot.liftoff = lifted.xy();
                    foot.position = swing_point(&foot.liftoff, &touchdown(), t, height);
                }
            } else if p1 < 1.0 {
                if planned {
                    foot.liftoff = tick_move.apply(&foot.liftoff);
                    planned_swing(foot);
                } else {
                    foot.position = swing_point(&foot.liftoff, &touchdown(), t, height);
                }
            } else {
                let touchdown = touchdown();
                let landed = Vector3::new(touchdown.x, touchdown.y, 0.0);
                foot.position = ground(&landed, (p1 - 1.0) / stance);
                touched_down[i] = true;
            }
        }
        touched_down
    }

    /// The COM target (ground plane, footprint frame) of the compensation at the current phase,
    /// relative to the COM the body would have unshifted.
    fn plan_shift(&self, seq: &[(LegId, f32); 4], unshifted: &Vector2<f32>) -> Vector2<f32> {
        let stance = self.stance;
        let swing = 1.0 - stance;
        let inset = self.inset_m();
        let ground = self.feet.map(|f| f.position.xy());
        // The COM target inside the support triangle while seq[i] swings.
        let target = |i: usize| {
            let lifted = seq[i % 4].0;
            let mut tri = [Vector2::zeros(); 3];
            for (slot, leg) in tri
                .iter_mut()
                .zip(LegId::ALL.iter().filter(|leg| **leg != lifted))
            {
                *slot = ground[leg.index()];
            }
            closest_safe_point(&tri, inset, unshifted)
        };
        let phase = self.phase;
        for i in 0..4 {
            let j = (i + 1) % 4;
            let start = seq[i].1;
            let gap = (frac(seq[j].1 - start) - swing).max(0.0);
            let centre = frac(start + swing + 0.5 * gap);
            // A short four-foot phase cannot hold the whole transition: it then spans half of
            // the swings on either side too, through a point both triangles hold.
            let width = if gap >= MIN_TRANSITION {
                gap
            } else {
                gap + 0.5 * swing
            };
            let d = frac(phase - centre + 0.5) - 0.5;
            if libm::fabsf(d) < 0.5 * width {
                let s = d / width + 0.5;
                let (a, b) = (target(i), target(j));
                if width <= gap {
                    // All four feet are down throughout: straight across the quadrilateral.
                    return a + (b - a) * smoothstep(s) - unshifted;
                }
                // The transition reaches into the swings: pass through a point that both
                // triangles hold, at the hand-over itself.
                let via = handover_point(&ground, seq[i].0, seq[j].0, inset, &((a + b) * 0.5));
                return if s < 0.5 {
                    a + (via - a) * smoothstep(2.0 * s)
                } else {
                    via + (b - via) * smoothstep(2.0 * s - 1.0)
                } - unshifted;
            }
        }
        // Between transitions: hold the target of the swing whose zone this is.
        for i in 0..4 {
            let start = seq[i].1;
            let prev = seq[(i + 3) % 4].1;
            let lead = 0.5 * (frac(start - prev) - swing).max(0.0);
            if frac(phase - (start - lead)) < swing + lead + 1e-6 {
                return target(i) - unshifted;
            }
        }
        target(0) - unshifted
    }

    /// Posture, IK, servo mapping, FK, COM and stability for the current state, `dt` after
    /// the last.
    fn output(&mut self, dt: f32, error: Option<CommandError>) -> TickOutput {
        let mut legs = [NO_LEG; 4];
        let mut feet = [FootState::REST; 4];
        let servo_deg = match &self.state {
            State::Home => Some(self.home_deg()),
            State::Moving { timed_move, .. } | State::Fallen { timed_move, .. } => {
                Some(timed_move.now_deg())
            }
            _ => None,
        };
        let pose = match servo_deg {
            Some(deg) => self.drive_servos(&deg, &mut legs, &mut feet),
            None => {
                let pose = self.posture();
                self.place_feet(&pose, &mut legs, &mut feet);
                pose
            }
        };
        // Gravity from the measurement while the body is on its feet; none while the servos
        // are driven.
        if self.state.is_servo_driven() {
            self.gravity = Gravity::NONE;
        } else {
            let measured = self
                .measured
                .map(|m| pose.footprint_from_body.rotation * m.down_in_body());
            self.gravity
                .update(measured, self.config.balance.gravity_filter_s, dt);
        }
        let down = self.gravity.projection();
        let footing = footing(&self.config, &pose, &legs, &feet, down.as_ref());
        let world_from_footprint = self.odometry.world_from_footprint();
        TickOutput {
            tick: self.tick,
            state: self.state.kind(),
            gait: self.gait,
            phase: self.phase,
            steering: self.steering,
            joints: self.joints,
            legs,
            feet,
            com_m: footing.com_m,
            com_ground_m: footing.com_ground_m,
            support: footing.support,
            stability_margin_m: footing.margin_m,
            compensation_m: self.shift,
            world_from_body: world_from_footprint * pose.footprint_from_body,
            world_from_footprint,
            ground_speed_mps: 0.0,
            yaw_rate_rps: 0.0,
            measurement: self.measured.map(|m| m.m),
            levelling_rad: self.level.correction(),
            speed_limited: self.speed_limited,
            error,
        }
    }

    /// `Home` and `Moving`: the servos follow `deg`, the feet go where the legs put them, and
    /// the lowest foot defines the ground.
    fn drive_servos(
        &mut self,
        deg: &[[f32; 3]; 4],
        legs: &mut [LegPoints; 4],
        feet: &mut [FootState; 4],
    ) -> Pose {
        let cfg = &self.config;
        for leg in LegId::ALL {
            let i = leg.index();
            for joint in Joint::ALL {
                self.joints[i][joint.index()] =
                    cfg.servo(leg, joint).command_degrees(deg[i][joint.index()]);
            }
            legs[i] = leg::forward_kinematics(&cfg.geometry, leg, &angles_of(&self.joints[i]));
        }
        let lowest = legs.iter().map(|l| l.foot.z).fold(0.0f32, f32::min);
        let pose = Pose::new(
            Vector3::new(0.0, 0.0, -lowest),
            UnitQuaternion::identity(),
            true,
        );
        for (foot, leg) in feet.iter_mut().zip(legs.iter()) {
            foot.position_m = leg.foot;
            foot.target_m = leg.foot;
            foot.target_in_footprint_m = pose.in_footprint(&leg.foot);
        }
        pose
    }

    /// Standing and walking: the body's pose from the posture inputs and the compensation.
    fn posture(&self) -> Pose {
        let posture = &self.config.posture;
        let s = &self.steering;
        let height = self.config.stand.height_m + s.height * posture.height_m;
        let translation = Vector3::new(
            s.shift_x * posture.shift_m + self.shift.x,
            s.shift_y * posture.shift_m + self.shift.y,
            height,
        );
        let level = self.level.correction();
        let upright = s.roll == 0.0 && s.pitch == 0.0 && s.yaw == 0.0 && level == Vector2::zeros();
        let rotation = if upright {
            UnitQuaternion::identity()
        } else {
            UnitQuaternion::from_euler_angles(
                s.roll * posture.roll_rad + level.x,
                s.pitch * posture.pitch_rad + level.y,
                s.yaw * posture.yaw_rad,
            )
        };
        Pose::new(translation, rotation, upright)
    }

    /// Standing and walking: every foot target through IK and the servo calibration; an
    /// unreachable target keeps the leg's last angles.
    fn place_feet(&mut self, pose: &Pose, legs: &mut [LegPoints; 4], feet: &mut [FootState; 4]) {
        let cfg = &self.config;
        let walking = self.state.is_walking();
        let offsets = self.gait.offsets();
        for leg in LegId::ALL {
            let i = leg.index();
            let target_fp = self.feet[i].position;
            let target = pose.in_body(&target_fp);
            let solved = leg::solve(&cfg.geometry, leg, &target);
            let wanted = match solved {
                Ok((a, _)) => a,
                Err(_) => angles_of(&self.joints[i]),
            };
            for joint in Joint::ALL {
                self.joints[i][joint.index()] = cfg.servo(leg, joint).command(wanted.get(joint));
            }
            let joints = &self.joints[i];
            let clamped = joints.iter().any(|j| j.clamp.is_clamped());
            legs[i] = match solved {
                // Commanded as solved: the solution's own sines and cosines draw it.
                Ok((_, trig)) if !clamped => leg::points_from_trig(&cfg.geometry, leg, &trig),
                _ => leg::forward_kinematics(&cfg.geometry, leg, &angles_of(joints)),
            };
            let phase = if walking {
                frac(self.phase + offsets[i])
            } else {
                0.0
            };
            feet[i] = FootState {
                position_m: legs[i].foot,
                target_m: target,
                target_in_footprint_m: target_fp,
                phase,
                stance: !walking || phase <= self.stance,
                reachable: solved.is_ok(),
            };
        }
    }
}

/// The angles that joint commands hold, `[coax, femur, tibia]`.
fn angles_of(joints: &[JointCommand; 3]) -> JointAngles {
    let [coax, femur, tibia] = joints.map(|j| j.angle_rad);
    JointAngles { coax, femur, tibia }
}

/// The joint angles with every foot at its neutral point, `height_m` below the body (the
/// walking position at the standing height, the safe crouch at the crouch height).
fn standing_angles(
    config: &RobotConfig,
    neutral: &[Vector2<f32>; 4],
    height_m: f32,
) -> Result<[JointAngles; 4], crate::config::ConfigError> {
    let mut out = [JointAngles::default(); 4];
    for leg in LegId::ALL {
        let n = neutral[leg.index()];
        let foot = Vector3::new(n.x, n.y, -height_m);
        out[leg.index()] = leg::inverse_kinematics(&config.geometry, leg, &foot).map_err(|_| {
            crate::config::ConfigError::OutOfRange(crate::config::ConfigField::StandHeight)
        })?;
    }
    Ok(out)
}

/// Servo degrees of `angles` for a timed move: before the offset, within the limits.
fn walking_deg(config: &RobotConfig, angles: &[JointAngles; 4]) -> [[f32; 3]; 4] {
    LegId::ALL.map(|leg| {
        Joint::ALL.map(|joint| {
            let servo = config.servo(leg, joint);
            crate::fpu::clamp(
                servo.degrees_from_angle(angles[leg.index()].get(joint)),
                servo.min_deg,
                servo.max_deg,
            )
        })
    })
}

/// The support polygon of the feet in stance, the COM, and the static stability margin (with
/// no foot down: minus the distance to the nearest foot).
fn footing(
    config: &RobotConfig,
    pose: &Pose,
    legs: &[LegPoints; 4],
    feet: &[FootState; 4],
    down: Option<&Vector3<f32>>,
) -> Footing {
    // The feet in stance, counter-clockwise around the body.
    let mut stance_points = [Vector2::zeros(); 4];
    let mut n = 0;
    for leg in [
        LegId::LeftFront,
        LegId::LeftRear,
        LegId::RightRear,
        LegId::RightFront,
    ] {
        if let (true, Some(slot)) = (feet[leg.index()].stance, stance_points.get_mut(n)) {
            *slot = pose.in_footprint(&legs[leg.index()].foot).xy();
            n += 1;
        }
    }
    let support = SupportPolygon::from_ccw(&stance_points[..n]);
    let com_m = center_of_mass(&config.mass, legs);
    let com_fp = pose.in_footprint(&com_m);
    // Along gravity onto the feet's plane (z = 0); straight down without a measurement.
    let com_ground_m = match down {
        Some(d) => com_fp.xy() + d.xy() * (com_fp.z / -d.z),
        None => com_fp.xy(),
    };
    let margin_m = if n == 0 {
        -legs
            .iter()
            .map(|l| crate::fpu::norm(&(pose.in_footprint(&l.foot).xy() - com_ground_m)))
            .fold(f32::MAX, f32::min)
    } else {
        support.margin(&com_ground_m)
    };
    Footing {
        support,
        com_m,
        com_ground_m,
        margin_m,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f32 = 0.01;

    fn walk(forward: f32, turn: f32) -> Command {
        Command::walk(forward, turn)
    }

    fn run(body: &mut Body, command: &Command, ticks: usize) -> TickOutput {
        let mut out = body.tick(DT, command);
        for _ in 1..ticks {
            out = body.tick(DT, command);
        }
        out
    }

    #[test]
    fn a_home_move_right_after_a_stop_leaves_no_shift_to_come_back() {
        // Walk (compensated), stop, and ask for home before the shift has faded: the move goes
        // to home and back to the walking position with no shift, and standing again must not
        // bring the old shift back (the feet would jump by it in one tick).
        let mut body = Body::new(RobotConfig::SEED).unwrap();
        run(&mut body, &walk(1.0, 0.0), 300);
        let mut out = body.tick(DT, &Command::STAND);
        while out.state != BodyState::Standing {
            out = body.tick(DT, &Command::STAND);
        }
        assert!(
            out.compensation_m.norm() > 1e-3,
            "the stop left a shift to fade: {:?}",
            out.compensation_m
        );
        let home = Command {
            mode: Mode::Home,
            ..Command::STAND
        };
        while out.state != BodyState::Home {
            out = body.tick(DT, &home);
        }
        let mut previous = out.compensation_m;
        for _ in 0..2000 {
            out = body.tick(DT, &Command::STAND);
            let jump = (out.compensation_m - previous).norm();
            assert!(jump < 1e-4, "the shift jumped {jump} m in {:?}", out.state);
            previous = out.compensation_m;
            if out.state == BodyState::Standing {
                break;
            }
        }
        assert_eq!(out.state, BodyState::Standing);
        for _ in 0..10 {
            out = body.tick(DT, &Command::STAND);
            assert_eq!(out.compensation_m, Vector2::zeros(), "{:?}", out.state);
        }
    }

    #[test]
    fn a_new_body_stands_at_the_configured_height_unclamped() {
        let mut body = Body::new(RobotConfig::SEED).unwrap();
        let out = body.tick(DT, &Command::STAND);
        assert_eq!(out.state, BodyState::Standing);
        for (leg, foot) in LegId::ALL.iter().zip(&out.feet) {
            assert!(foot.reachable && foot.stance);
            assert!((foot.position_m.z + 0.170).abs() < 1e-5, "{leg:?}");
        }
        assert!(out.joints.iter().flatten().all(|j| !j.clamp.is_clamped()));
        assert!(out.stability_margin_m > 0.05);
    }

    #[test]
    fn an_invalid_command_is_reported_and_the_last_valid_one_kept() {
        let mut body = Body::new(RobotConfig::SEED).unwrap();
        run(&mut body, &walk(1.0, 0.0), 50);
        let mut bad = walk(1.0, 0.0);
        bad.steering.forward = 2.0;
        let out = body.tick(DT, &bad);
        assert!(matches!(out.error, Some(CommandError::Steering(_))));
        assert_eq!(body.command(), &walk(1.0, 0.0));
        assert_eq!(out.state, BodyState::Walking);
    }

    #[test]
    fn an_invalid_time_step_does_not_advance_time() {
        let mut body = Body::new(RobotConfig::SEED).unwrap();
        let before = run(&mut body, &walk(1.0, 0.0), 60);
        for dt in [f32::NAN, -0.01, 0.0, 1.0, f32::INFINITY] {
            let out = body.tick(dt, &walk(1.0, 0.0));
            assert_eq!(out.error, Some(CommandError::TimeStep));
            assert_eq!(out.phase, before.phase);
            assert_eq!(out.feet, before.feet);
        }
    }

    #[test]
    fn walking_moves_the_body_forward_and_stopping_returns_every_foot_home() {
        let mut body = Body::new(RobotConfig::SEED).unwrap();
        let out = run(&mut body, &walk(1.0, 0.0), 300);
        assert_eq!(out.state, BodyState::Walking);
        assert!(out.world_from_footprint.translation.x > 0.2);
        assert!(out.ground_speed_mps > 0.1);
        let out = run(&mut body, &Command::STAND, 200);
        assert_eq!(out.state, BodyState::Standing);
        for (foot, n) in out.feet.iter().zip(&body.neutral) {
            assert!((foot.target_in_footprint_m.xy() - n).norm() < 1e-6);
            assert_eq!(foot.target_in_footprint_m.z, 0.0);
        }
    }

    #[test]
    fn a_gait_change_while_walking_passes_through_standing() {
        let mut body = Body::new(RobotConfig::SEED).unwrap();
        run(&mut body, &walk(1.0, 0.0), 100);
        let trot = Command {
            gait: Gait::Trot,
            ..walk(1.0, 0.0)
        };
        let mut seen_standing = false;
        for _ in 0..400 {
            let out = body.tick(DT, &trot);
            seen_standing |= out.state == BodyState::Standing;
            if out.gait == Gait::Trot && out.state == BodyState::Walking {
                assert!(seen_standing);
                return;
            }
        }
        panic!("never walked in trot");
    }

    #[test]
    fn home_and_back_are_timed_moves() {
        let mut body = Body::new(RobotConfig::SEED).unwrap();
        let home = Command {
            mode: Mode::Home,
            ..Command::STAND
        };
        let out = body.tick(DT, &home);
        assert_eq!(out.state, BodyState::Moving);
        let out = run(&mut body, &home, 300);
        assert_eq!(out.state, BodyState::Home);
        for leg in LegId::ALL {
            for joint in Joint::ALL {
                let servo = body.config().servo(leg, joint);
                assert!((out.joint(leg, joint).servo_deg - servo.home_deg).abs() < 1e-3);
            }
        }
        let out = run(&mut body, &Command::STAND, 300);
        assert_eq!(out.state, BodyState::Standing);
        assert!(
            out.feet
                .iter()
                .all(|f| (f.position_m.z + 0.170).abs() < 1e-4)
        );
    }

    #[test]
    fn a_body_booted_at_home_moves_to_the_walking_position_first() {
        let mut body = Body::at_home(RobotConfig::SEED).unwrap();
        assert_eq!(body.tick(DT, &home_command()).state, BodyState::Home);
        assert_eq!(body.tick(DT, &Command::STAND).state, BodyState::Moving);
        let out = run(&mut body, &walk(1.0, 0.0), 400);
        assert_eq!(out.state, BodyState::Walking);
    }

    fn home_command() -> Command {
        Command {
            mode: Mode::Home,
            ..Command::STAND
        }
    }

    #[test]
    fn posture_inputs_move_the_body_and_stay_reachable() {
        let mut body = Body::new(RobotConfig::SEED).unwrap();
        for (roll, pitch, yaw, height) in [(1.0, 1.0, 1.0, 1.0), (-1.0, -1.0, -1.0, -1.0)] {
            let c = Command {
                steering: Steering {
                    roll,
                    pitch,
                    yaw,
                    height,
                    shift_x: roll,
                    shift_y: pitch,
                    ..Steering::STAND
                },
                ..Command::STAND
            };
            let out = run(&mut body, &c, 100);
            assert!(out.feet.iter().all(|f| f.reachable));
            assert!(out.joints.iter().flatten().all(|j| !j.clamp.is_clamped()));
            let (r, p, y) = out.world_from_body.rotation.euler_angles();
            assert!((r - 0.2 * roll).abs() < 1e-4 && (p - 0.2 * pitch).abs() < 1e-4);
            assert!((y - 0.2 * yaw).abs() < 1e-4);
        }
    }

    fn tilted(roll_rad: f32, pitch_rad: f32) -> Measurement {
        Measurement {
            roll_rad,
            pitch_rad,
            ..Measurement::default()
        }
    }

    /// `ticks` ticks of `command` with `measurement`, the last output.
    fn run_measured(
        body: &mut Body,
        command: &Command,
        measurement: Option<&Measurement>,
        ticks: usize,
    ) -> TickOutput {
        let mut out = body.tick_measured(DT, command, measurement);
        for _ in 1..ticks {
            out = body.tick_measured(DT, command, measurement);
        }
        out
    }

    #[test]
    fn a_measurement_that_is_not_finite_is_none() {
        let mut a = Body::new(RobotConfig::SEED).unwrap();
        let mut b = a.clone();
        let nan = tilted(f32::NAN, 0.1);
        for _ in 0..200 {
            let x = a.tick_measured(DT, &walk(1.0, 0.0), Some(&nan));
            let y = b.tick(DT, &walk(1.0, 0.0));
            assert_eq!(x, y);
            assert!(x.measurement.is_none());
        }
    }

    #[test]
    fn levelling_turns_the_body_against_the_slope_within_the_posture_limits() {
        let mut body = Body::new(RobotConfig::SEED).unwrap();
        // Standing on ground pitched 0.1 rad nose up: the body's measured pitch is the
        // ground's plus the correction.
        // Levelled to within the deadband.
        let level = 0.1 - body.config().balance.level_deadband_rad;
        let mut out = body.tick(DT, &Command::STAND);
        for _ in 0..400 {
            let m = tilted(0.0, -0.1 + out.levelling_rad.y);
            out = body.tick_measured(DT, &Command::STAND, Some(&m));
        }
        assert!(
            (out.levelling_rad.y - level).abs() < 1e-3,
            "{:?}",
            out.levelling_rad
        );
        let q = out.world_from_body.rotation;
        let [_, pitch, _] = crate::roll_pitch_yaw([q.w, q.i, q.j, q.k]);
        assert!((pitch - level).abs() < 1e-3, "{pitch}");
        // A roll of 0.3 rad (below the fall tilt, still): held at the 0.2 rad limit.
        for _ in 0..400 {
            let m = tilted(0.3 + out.levelling_rad.x, 0.0);
            out = body.tick_measured(DT, &Command::STAND, Some(&m));
        }
        assert_eq!(out.state, BodyState::Standing);
        assert!(
            (out.levelling_rad.x + 0.2).abs() < 1e-6,
            "{:?}",
            out.levelling_rad
        );
        // The IMU gone: the correction fades back to exactly none.
        out = run_measured(&mut body, &Command::STAND, None, 1000);
        assert_eq!(out.levelling_rad, Vector2::zeros());
        assert_eq!(out.world_from_body.rotation, UnitQuaternion::identity());
    }

    #[test]
    fn on_a_slope_the_com_is_projected_downhill() {
        let mut level = Body::new(RobotConfig::SEED).unwrap();
        let mut sloped = level.clone();
        let a = run_measured(&mut level, &Command::STAND, None, 200);
        // Nose up 0.15 rad, levelling off (the body stays parallel to the ground).
        sloped.config.balance.levelling = false;
        let b = run_measured(&mut sloped, &Command::STAND, Some(&tilted(0.0, -0.15)), 200);
        let shift = b.com_ground_m.x - a.com_ground_m.x;
        // Back by about the COM's height times tan 0.15.
        let expected = -a.com_m.z.abs().max(0.1) * libm::tanf(0.15);
        assert!(
            shift < 0.0 && (shift / expected - 1.0).abs() < 0.5,
            "{shift} vs {expected}"
        );
        assert!(b.stability_margin_m < a.stability_margin_m);
    }

    #[test]
    fn a_fall_crouches_and_it_stands_up_once_upright_with_no_motion_commanded() {
        let mut body = Body::new(RobotConfig::SEED).unwrap();
        let upright = tilted(0.0, 0.0);
        let out = run_measured(&mut body, &walk(1.0, 0.0), Some(&upright), 100);
        assert_eq!(out.state, BodyState::Walking);
        let out = body.tick_measured(DT, &walk(1.0, 0.0), Some(&tilted(0.5, 0.0)));
        assert_eq!(out.state, BodyState::Fallen);
        assert_eq!(out.levelling_rad, Vector2::zeros());
        // Upright and released: down for a second more, then the move to the walking position.
        let out = run_measured(&mut body, &Command::STAND, Some(&upright), 90);
        assert_eq!(out.state, BodyState::Fallen);
        let out = run_measured(&mut body, &Command::STAND, Some(&upright), 20);
        assert_eq!(out.state, BodyState::Moving);
        let out = run_measured(&mut body, &Command::STAND, Some(&upright), 300);
        assert_eq!(out.state, BodyState::Standing);
        // Fallen again, upright, but walking still commanded: it stays down, the crouch held;
        // released, it gets up at once.
        body.tick_measured(DT, &Command::STAND, Some(&tilted(0.5, 0.0)));
        let crouched = run_measured(&mut body, &walk(1.0, 0.0), Some(&upright), 300);
        assert_eq!(crouched.state, BodyState::Fallen);
        let out = body.tick_measured(DT, &walk(1.0, 0.0), Some(&upright));
        assert_eq!(out.joints, crouched.joints);
        let out = body.tick_measured(DT, &Command::STAND, Some(&upright));
        assert_eq!(out.state, BodyState::Moving);
        let out = run_measured(&mut body, &Command::STAND, Some(&upright), 300);
        assert_eq!(out.state, BodyState::Standing);
        // Without a measurement, a fallen body stays down until sent home.
        body.tick_measured(DT, &Command::STAND, Some(&tilted(0.0, 0.6)));
        let out = run_measured(&mut body, &Command::STAND, None, 300);
        assert_eq!(out.state, BodyState::Fallen);
        let home = Command {
            mode: Mode::Home,
            ..Command::STAND
        };
        let out = run_measured(&mut body, &home, None, 400);
        assert_eq!(out.state, BodyState::Home);
    }

    #[test]
    fn a_quick_recovery_is_not_a_fall_but_tipping_over_fast_is() {
        let cfg = RobotConfig::SEED;
        // 0.3 rad (past half the fall tilt) and turning back upright fast: no fall.
        let mut body = Body::new(cfg).unwrap();
        let back = Measurement {
            roll_rate_rps: -6.0,
            ..tilted(0.3, 0.0)
        };
        assert_eq!(
            body.tick_measured(DT, &Command::STAND, Some(&back)).state,
            BodyState::Standing
        );
        // Going over at the same rate: a fall before the tilt gets there.
        let over = Measurement {
            roll_rate_rps: 6.0,
            ..tilted(0.3, 0.0)
        };
        assert_eq!(
            body.tick_measured(DT, &Command::STAND, Some(&over)).state,
            BodyState::Fallen
        );
    }
}
