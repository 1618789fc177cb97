//! The robot's configuration: plain data, `const`-constructible, no heap.
//!
//! [`RobotConfig::SEED`] is the seed robot (see `tests/data/seed/README.md`): every number in it
//! comes from the seed's `myconfig` and its servo calibration, converted to SI units.

use crate::balance::BalanceParams;
use crate::leg::{Joint, LegId};
use crate::servo::{Direction, Pca9685, ServoCalibration, ServoKind};

/// Lengths of one leg's three segments, in metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LegGeometry {
    /// Lateral distance from the coax axis to the femur axis (seed `COAX_SIZE`).
    pub coax_m: f32,
    /// Femur axis to tibia (knee) axis (seed `FEMUR_SIZE`).
    pub femur_m: f32,
    /// Tibia axis to the foot's contact point (seed `TIBIA_SIZE`).
    pub tibia_m: f32,
}

/// The body's shape: where the four coax axes sit, and the legs hanging from them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometry {
    /// Distance along x between the front and rear coax axes (seed `BODY_LENGTH`).
    pub body_length_m: f32,
    /// Distance along y between the left and right coax axes (seed `BODY_WIDTH`).
    pub body_width_m: f32,
    /// The legs' segment lengths (all four legs are alike; right legs are mirrored).
    pub leg: LegGeometry,
}

/// Masses for the centre-of-mass estimate.
///
/// The body is a point mass at `body_com_m` (body frame); each leg segment is a point mass at the
/// middle of its segment. The seed models the body as four leg weights at its COM offset and each
/// leg as one 80 g weight; quadwalk keeps those totals and splits each leg over its segments.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MassModel {
    /// Mass of the body (frame, electronics, battery, coax servos), kg.
    pub body_kg: f32,
    /// The body's own centre of mass in the body frame, metres (seed `COM_X_OFFSET` in x).
    pub body_com_m: [f32; 3],
    /// Mass of each coax link (carries the femur servo), kg.
    pub coax_kg: f32,
    /// Mass of each femur link (carries the tibia servo), kg.
    pub femur_kg: f32,
    /// Mass of each tibia link, kg.
    pub tibia_kg: f32,
}

impl MassModel {
    /// Total mass of the robot, kg.
    pub fn total_kg(&self) -> f32 {
        self.body_kg + 4.0 * (self.coax_kg + self.femur_kg + self.tibia_kg)
    }
}

/// The standing (walking) position: where each foot rests relative to its femur axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StandingPose {
    /// Height of the body origin above the ground (seed `WALK_POSITION_*_Y`).
    pub height_m: f32,
    /// Forward offset of the front feet from their femur axes (seed `WALK_POSITION_FRONT_X`).
    pub front_x_m: f32,
    /// Forward offset of the rear feet from their femur axes (seed `WALK_POSITION_REAR_X`).
    pub rear_x_m: f32,
}

/// Parameters of walking.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaitParams {
    /// Full stride at full steering input (seed `STEP_SIZE`); each stance foot travels half of it.
    pub stride_m: f32,
    /// Fraction of the cycle a foot is on the ground (seed `STEP_STANCE_TIME_PERCENTAGE`).
    pub stance_fraction: f32,
    /// Peak swing height of the front feet.
    pub swing_height_front_m: f32,
    /// Peak swing height of the rear feet.
    pub swing_height_rear_m: f32,
    /// Turn radius at the smallest non-zero turn input while translating (seed `MAX_TURN_RADIUS`).
    pub max_turn_radius_m: f32,
    /// Turn radius at full turn input while translating.
    pub min_turn_radius_m: f32,
    /// Largest accepted `speed` steering input, m/s.
    pub max_speed_mps: f32,
    /// Shift the body so the COM stays inside the support triangle in one-foot-swing gaits.
    pub com_compensation: bool,
    /// Stability margin the compensation keeps, metres.
    pub stability_margin_m: f32,
    /// How the cycle, the swing and the COM shift are timed: the seed's, or planned for the
    /// servos ([`crate::planner`]).
    pub timing: GaitTiming,
}

/// How the gait's cycle, swing and COM shift are timed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GaitTiming {
    /// The seed's timing, bit for bit: the cycle lasts `stride / speed`, the swing follows the
    /// seed's Bézier in the body's frame, and the COM shift runs within the four-foot phase.
    /// It asks the servos for more than their no-load speed (`crates/quadwalk-physics/README.md`).
    Seed,
    /// Planned for the servos ([`crate::planner`]): every joint within
    /// [`MotionLimits::servo_speed_fraction`] of its servo's no-load speed, the swing at rest
    /// relative to the ground at lift-off and touch-down, the COM shift spread over the cycle.
    Servo,
}

impl GaitTiming {
    /// The timing's name in the robot files (`seed`, `servo`).
    pub const fn name(self) -> &'static str {
        match self {
            GaitTiming::Seed => "seed",
            GaitTiming::Servo => "servo",
        }
    }

    /// The timing named `name` in the robot files.
    pub fn from_name(name: &str) -> Option<GaitTiming> {
        [GaitTiming::Seed, GaitTiming::Servo]
            .into_iter()
            .find(|t| t.name() == name)
    }
}

/// What the actuators can do: the limits the motion planner keeps ([`crate::planner`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionLimits {
    /// No-load speed of the 20 kg·cm servos, rad/s (the robot files' `[servo_model.20kg]`).
    pub servo_20kg_rad_s: f32,
    /// No-load speed of the 35 kg·cm servos, rad/s (the robot files' `[servo_model.35kg]`).
    pub servo_35kg_rad_s: f32,
    /// The largest fraction of its servo's no-load speed a joint is commanded, `(0, 1]`: the
    /// rest is the servo's headroom for its load.
    pub servo_speed_fraction: f32,
    /// The COM compensation's largest body speed, m/s.
    pub body_speed_mps: f32,
    /// The COM compensation's largest body acceleration, m/s².
    pub body_accel_mps2: f32,
}

impl MotionLimits {
    /// The datasheet servos' no-load speeds ([`ServoKind::no_load_s_per_60deg`]), joints at
    /// 70 % of them, the body shifted at up to 0.1 m/s and 1 m/s².
    pub const DEFAULT: MotionLimits = MotionLimits {
        servo_20kg_rad_s: speed_from_s_per_60deg(ServoKind::Servo20Kg.no_load_s_per_60deg()),
        servo_35kg_rad_s: speed_from_s_per_60deg(ServoKind::Servo35Kg.no_load_s_per_60deg()),
        servo_speed_fraction: 0.7,
        body_speed_mps: 0.1,
        body_accel_mps2: 1.0,
    };

    /// The no-load speed of a servo of `kind`, rad/s.
    pub const fn no_load_rad_s(&self, kind: ServoKind) -> f32 {
        match kind {
            ServoKind::Servo20Kg => self.servo_20kg_rad_s,
            ServoKind::Servo35Kg => self.servo_35kg_rad_s,
        }
    }

    /// True when every limit is finite and positive and the fraction at most 1.
    pub fn is_valid(&self) -> bool {
        [
            self.servo_20kg_rad_s,
            self.servo_35kg_rad_s,
            self.servo_speed_fraction,
            self.body_speed_mps,
            self.body_accel_mps2,
        ]
        .iter()
        .all(|v| v.is_finite() && *v > 0.0)
            && self.servo_speed_fraction <= 1.0
    }
}

/// A datasheet's no-load speed, seconds per 60°, in rad/s.
pub const fn speed_from_s_per_60deg(s_per_60deg: f32) -> f32 {
    core::f32::consts::FRAC_PI_3 / s_per_60deg
}

/// How far the posture inputs move the body at full input (±1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PostureLimits {
    /// Height change at `height = ±1`, metres.
    pub height_m: f32,
    /// Roll at `roll = ±1`, radians.
    pub roll_rad: f32,
    /// Pitch at `pitch = ±1`, radians.
    pub pitch_rad: f32,
    /// Yaw at `yaw = ±1`, radians.
    pub yaw_rad: f32,
    /// Body shift in x and y at `shift_x`/`shift_y = ±1`, metres.
    pub shift_m: f32,
}

/// Everything the core needs to know about one robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotConfig {
    /// Body and leg dimensions.
    pub geometry: Geometry,
    /// Masses for the COM estimate.
    pub mass: MassModel,
    /// The standing pose.
    pub stand: StandingPose,
    /// Walking parameters.
    pub gait: GaitParams,
    /// Posture ranges.
    pub posture: PostureLimits,
    /// Servo calibration of every joint, indexed `[LegId::index()][Joint::index()]`.
    pub servos: [[ServoCalibration; 3]; 4],
    /// The PWM board.
    pub pca9685: Pca9685,
    /// Angular speed of timed servo moves (home ↔ walking position), servo degrees per second.
    pub servo_move_speed_dps: f32,
    /// What the body does with a measured attitude ([`crate::balance`]).
    pub balance: BalanceParams,
    /// What the servos and the body can do: the planner's limits.
    pub limits: MotionLimits,
}

const fn seed_servo(leg: LegId, joint: Joint) -> ServoCalibration {
    let right = leg.is_right();
    let channel = (leg.index() * 3 + joint.index()) as u8;
    // Direction maps the URDF joint's positive sense onto the servo's degree scale. quadwalk's
    // femur and tibia angles are positive when the segment swings backward (right-hand rule about
    // +y); the seed's degrees grow when it swings forward. The coax is positive outward for left
    // legs in both; right legs mirror it, so that mirrored poses give equal servo degrees and the
    // seed's `reverse` flag on the right legs flips the pulse.
    match joint {
        Joint::Coax => ServoCalibration {
            channel,
            kind: ServoKind::Servo20Kg,
            home_deg: 135.0,
            offset_deg: 0.0,
            zero_deg: 135.0,
            min_deg: 50.0,
            max_deg: 170.0,
            reverse: right,
            direction: if right {
                Direction::Negative
            } else {
                Direction::Positive
            },
            range_deg: 270.0,
            pulse_min: 120,
            pulse_max: 590,
        },
        Joint::Femur => ServoCalibration {
            channel,
            kind: ServoKind::Servo20Kg,
            home_deg: 100.0,
            offset_deg: 0.0,
            zero_deg: 175.0,
            min_deg: 0.0,
            max_deg: 270.0,
            reverse: right,
            direction: Direction::Negative,
            range_deg: 270.0,
            pulse_min: 120,
            pulse_max: 590,
        },
        Joint::Tibia => ServoCalibration {
            channel,
            kind: ServoKind::Servo35Kg,
            home_deg: 220.0,
            offset_deg: 0.0,
            zero_deg: 90.0,
            min_deg: 80.0,
            max_deg: 270.0,
            reverse: right,
            direction: Direction::Negative,
            range_deg: 270.0,
            pulse_min: 140,
            pulse_max: 590,
        },
    }
}

const fn seed_leg(leg: LegId) -> [ServoCalibration; 3] {
    [
        seed_servo(leg, Joint::Coax),
        seed_servo(leg, Joint::Femur),
        seed_servo(leg, Joint::Tibia),
    ]
}

impl RobotConfig {
    /// The seed robot with quadwalk's defaults: stance fraction 0.8 and COM compensation on, the
    /// settings under which the walk gait is statically stable (docs/design.md §4.6), and the
    /// seed's timing ([`GaitTiming::Seed`]), which the seed-parity tests compare.
    pub const SEED: RobotConfig = RobotConfig {
        geometry: Geometry {
            body_length_m: 0.282,
            body_width_m: 0.078,
            leg: LegGeometry {
                coax_m: 0.070,
                femur_m: 0.1065,
                tibia_m: 0.136,
            },
        },
        mass: MassModel {
            body_kg: 0.320,
            body_com_m: [-0.020, 0.0, 0.0],
            coax_kg: 0.030,
            femur_kg: 0.035,
            tibia_kg: 0.015,
        },
        stand: StandingPose {
            height_m: 0.170,
            front_x_m: 0.0,
            rear_x_m: 0.0,
        },
        gait: GaitParams {
            stride_m: 0.080,
            stance_fraction: 0.8,
            swing_height_front_m: 0.035,
            swing_height_rear_m: 0.035,
            max_turn_radius_m: 4.0,
            min_turn_radius_m: 0.3,
            max_speed_mps: 0.4,
            com_compensation: true,
            stability_margin_m: 0.010,
            timing: GaitTiming::Seed,
        },
        posture: PostureLimits {
            height_m: 0.030,
            roll_rad: 0.20,
            pitch_rad: 0.20,
            yaw_rad: 0.20,
            shift_m: 0.030,
        },
        servos: [
            seed_leg(LegId::LeftFront),
            seed_leg(LegId::RightFront),
            seed_leg(LegId::LeftRear),
            seed_leg(LegId::RightRear),
        ],
        pca9685: Pca9685 {
            frequency_hz: 60.0,
            oscillator_hz: 25_000_000.0,
        },
        servo_move_speed_dps: 120.0,
        balance: BalanceParams::DEFAULT,
        limits: MotionLimits::DEFAULT,
    };

    /// The seed robot with the motion planned for its servos ([`GaitTiming::Servo`]): what
    /// the default robot files run.
    pub const PLANNED: RobotConfig = {
        let mut c = Self::SEED;
        c.gait.timing = GaitTiming::Servo;
        c
    };

    /// The seed robot exactly as the seed ran it: stance fraction 0.75, no COM compensation.
    pub const SEED_ORIGINAL: RobotConfig = {
        let mut c = Self::SEED;
        c.gait.stance_fraction = 0.75;
        c.gait.com_compensation = false;
        c
    };

    /// Where `leg`'s foot stands on the ground in the footprint frame: under its femur axis
    /// (the coax point plus `coax_m` outward), moved forward by the standing pose's x offset.
    pub fn neutral_foot(&self, leg: LegId) -> nalgebra::Vector2<f32> {
        let coax = leg.coax_in_body(&self.geometry);
        let x = if leg.is_front() {
            self.stand.front_x_m
        } else {
            self.stand.rear_x_m
        };
        nalgebra::Vector2::new(coax.x + x, coax.y + leg.side() * self.geometry.leg.coax_m)
    }

    /// The calibration of one servo.
    pub fn servo(&self, leg: LegId, joint: Joint) -> &ServoCalibration {
        &self.servos[leg.index()][joint.index()]
    }

    /// Checks the configuration's numbers: finite, positive where they must be, consistent.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let g = &self.geometry;
        let l = &g.leg;
        for (value, field) in [
            (g.body_length_m, ConfigField::BodyLength),
            (g.body_width_m, ConfigField::BodyWidth),
            (l.coax_m, ConfigField::CoaxLength),
            (l.femur_m, ConfigField::FemurLength),
            (l.tibia_m, ConfigField::TibiaLength),
            (self.stand.height_m, ConfigField::StandHeight),
            (self.gait.stride_m, ConfigField::Stride),
            (self.gait.max_speed_mps, ConfigField::MaxSpeed),
            (self.gait.min_turn_radius_m, ConfigField::TurnRadius),
            (self.servo_move_speed_dps, ConfigField::ServoMoveSpeed),
            (self.pca9685.frequency_hz, ConfigField::Pca9685),
            (self.pca9685.oscillator_hz, ConfigField::Pca9685),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ConfigError::NotPositive(field));
            }
        }
        let m = &self.mass;
        for value in [m.body_kg, m.coax_kg, m.femur_kg, m.tibia_kg] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ConfigError::NotPositive(ConfigField::Mass));
            }
        }
        if m.total_kg() <= 0.0 || !m.body_com_m.iter().all(|v| v.is_finite()) {
            return Err(ConfigError::NotPositive(ConfigField::Mass));
        }
        let gait = &self.gait;
        if !(gait.stance_fraction >= 0.5 && gait.stance_fraction < 1.0) {
            return Err(ConfigError::OutOfRange(ConfigField::StanceFraction));
        }
        for h in [gait.swing_height_front_m, gait.swing_height_rear_m] {
            if !(h.is_finite() && h >= 0.0) {
                return Err(ConfigError::OutOfRange(ConfigField::SwingHeight));
            }
        }
        if !(gait.max_turn_radius_m.is_finite() && gait.max_turn_radius_m > gait.min_turn_radius_m)
        {
            return Err(ConfigError::OutOfRange(ConfigField::TurnRadius));
        }
        if !(gait.stability_margin_m.is_finite() && gait.stability_margin_m >= 0.0) {
            return Err(ConfigError::OutOfRange(ConfigField::StabilityMargin));
        }
        if !self.limits.is_valid() {
            return Err(ConfigError::OutOfRange(ConfigField::Limits));
        }
        let p = &self.posture;
        for v in [p.height_m, p.roll_rad, p.pitch_rad, p.yaw_rad, p.shift_m] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ConfigError::OutOfRange(ConfigField::Posture));
            }
        }
        for x in [self.stand.front_x_m, self.stand.rear_x_m] {
            if !x.is_finite() {
                return Err(ConfigError::OutOfRange(ConfigField::StandHeight));
            }
        }
        if self.stand.height_m >= l.femur_m + l.tibia_m {
            return Err(ConfigError::OutOfRange(ConfigField::StandHeight));
        }
        let mut used = [false; 16];
        for leg in LegId::ALL {
            for joint in Joint::ALL {
                let servo = self.servo(leg, joint);
                servo
                    .validate()
                    .map_err(|error| ConfigError::Servo { leg, joint, error })?;
                if let Some(slot) = used.get_mut(usize::from(servo.channel)) {
                    if *slot {
                        return Err(ConfigError::DuplicateChannel { leg, joint });
                    }
                    *slot = true;
                }
            }
        }
        // The safe crouch below the standing height, every foot at its neutral point within
        // the leg's reach.
        if !self.balance.is_valid()
            || self.balance.crouch_height_m >= self.stand.height_m
            || !self.crouch_fits()
        {
            return Err(ConfigError::OutOfRange(ConfigField::Balance));
        }
        Ok(())
    }

    /// Every foot at its neutral point `crouch_height_m` below the body is within the leg's
    /// reach. (A servo whose limits stop short of the crouch holds its limit there, as for the
    /// walking position.)
    fn crouch_fits(&self) -> bool {
        LegId::ALL.iter().all(|leg| {
            let n = self.neutral_foot(*leg);
            let foot = nalgebra::Vector3::new(n.x, n.y, -self.balance.crouch_height_m);
            crate::leg::inverse_kinematics(&self.geometry, *leg, &foot).is_ok()
        })
    }
}

impl Default for RobotConfig {
    fn default() -> Self {
        Self::SEED
    }
}

/// A field of [`RobotConfig`] named by a [`ConfigError`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConfigField {
    /// `geometry.body_length_m`
    BodyLength,
    /// `geometry.body_width_m`
    BodyWidth,
    /// `geometry.leg.coax_m`
    CoaxLength,
    /// `geometry.leg.femur_m`
    FemurLength,
    /// `geometry.leg.tibia_m`
    TibiaLength,
    /// `mass`
    Mass,
    /// `stand`
    StandHeight,
    /// `gait.stride_m`
    Stride,
    /// `gait.stance_fraction`
    StanceFraction,
    /// `gait.swing_height_*_m`
    SwingHeight,
    /// `gait.*_turn_radius_m`
    TurnRadius,
    /// `gait.max_speed_mps`
    MaxSpeed,
    /// `gait.stability_margin_m`
    StabilityMargin,
    /// `posture`
    Posture,
    /// `servo_move_speed_dps`
    ServoMoveSpeed,
    /// `pca9685`
    Pca9685,
    /// `balance`
    Balance,
    /// `limits`
    Limits,
}

/// Why a [`RobotConfig`] was rejected.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ConfigError {
    /// The field must be finite and greater than zero.
    NotPositive(ConfigField),
    /// The field is outside the range the core can work with.
    OutOfRange(ConfigField),
    /// One servo's calibration is inconsistent.
    Servo {
        /// The leg.
        leg: LegId,
        /// The joint.
        joint: Joint,
        /// What is wrong with it.
        error: crate::servo::CalibrationError,
    },
    /// This servo's PCA9685 channel is already used by an earlier servo.
    DuplicateChannel {
        /// The leg.
        leg: LegId,
        /// The joint.
        joint: Joint,
    },
}

impl core::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ConfigError::NotPositive(field) => write!(f, "{field:?} must be finite and positive"),
            ConfigError::OutOfRange(field) => write!(f, "{field:?} is out of range"),
            ConfigError::Servo { leg, joint, error } => {
                write!(f, "servo {}: {error}", leg.joint_name(*joint))
            }
            ConfigError::DuplicateChannel { leg, joint } => {
                write!(
                    f,
                    "servo {}: channel already in use",
                    leg.joint_name(*joint)
                )
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seed_configs_are_valid() {
        assert_eq!(RobotConfig::SEED.validate(), Ok(()));
        assert_eq!(RobotConfig::SEED_ORIGINAL.validate(), Ok(()));
    }

    #[test]
    fn channels_are_distinct_and_right_legs_reversed() {
        let c = RobotConfig::SEED;
        let mut seen = [false; 16];
        for leg in LegId::ALL {
            for joint in Joint::ALL {
                let s = c.servo(leg, joint);
                assert!(!seen[s.channel as usize], "channel {} reused", s.channel);
                seen[s.channel as usize] = true;
                assert_eq!(s.reverse, leg.is_right());
            }
        }
    }

    #[test]
    fn validation_names_the_bad_field() {
        let mut c = RobotConfig::SEED;
        c.geometry.leg.femur_m = f32::NAN;
        assert_eq!(
            c.validate(),
            Err(ConfigError::NotPositive(ConfigField::FemurLength))
        );
        let mut c = RobotConfig::SEED;
        c.gait.stance_fraction = 1.0;
        assert_eq!(
            c.validate(),
            Err(ConfigError::OutOfRange(ConfigField::StanceFraction))
        );
        let mut c = RobotConfig::SEED;
        c.servos[3][0].channel = c.servos[0][1].channel;
        assert_eq!(
            c.validate(),
            Err(ConfigError::DuplicateChannel {
                leg: LegId::RightRear,
                joint: Joint::Coax
            })
        );
        let mut c = RobotConfig::SEED;
        c.balance.crouch_height_m = 0.02;
        assert_eq!(
            c.validate(),
            Err(ConfigError::OutOfRange(ConfigField::Balance))
        );
        let mut c = RobotConfig::SEED;
        c.servos[1][2].min_deg = 300.0;
        assert!(matches!(
            c.validate(),
            Err(ConfigError::Servo {
                leg: LegId::RightFront,
                joint: Joint::Tibia,
                ..
            })
        ));
    }
}
