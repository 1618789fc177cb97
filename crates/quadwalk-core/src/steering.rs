//! Steering: the operator's inputs, their validation and slew, and the turning geometry.
//!
//! Every input except `speed_mps`, `ramp` and `slew_per_s` is a dimensionless value in `[−1, 1]`
//! (the seed's on-screen sliders, seed §1.2). The seed's
//! `WalkDirection(velocity, degree_x, degree_y, degree_z, x, y, z, ramp)` maps to
//! `(speed_mps, roll, turn, pitch, forward, height, left, ramp)`: see [`Steering::from_seed`].

use crate::config::RobotConfig;
use crate::gait::StepMotion;
use nalgebra::Vector2;

/// The steering inputs.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Steering {
    /// Walk forward (+) or backward (−).
    pub forward: f32,
    /// Walk left (+) or right (−).
    pub left: f32,
    /// Turn left (+, counter-clockwise) or right (−).
    pub turn: f32,
    /// Raise (+) or lower (−) the body.
    pub height: f32,
    /// Roll about +x.
    pub roll: f32,
    /// Pitch about +y (positive: nose down).
    pub pitch: f32,
    /// Yaw about +z.
    pub yaw: f32,
    /// Shift the body forward (+) or back (−).
    pub shift_x: f32,
    /// Shift the body left (+) or right (−).
    pub shift_y: f32,
    /// Cadence: the gait cycle lasts stride / speed (seed `velocity`), m/s, `0..=max_speed_mps`.
    pub speed_mps: f32,
    /// Ramp fraction of timed servo moves, `0..=1` (clipped to 0.4 when used, as in the seed).
    pub ramp: f32,
    /// Largest change of each input per second (`speed_mps` relative to its maximum); > 0.
    pub slew_per_s: f32,
}

impl Steering {
    /// Standing still, with the seed's default speed and ramp and a slew of full range in 0.5 s.
    pub const STAND: Steering = Steering {
        forward: 0.0,
        left: 0.0,
        turn: 0.0,
        height: 0.0,
        roll: 0.0,
        pitch: 0.0,
        yaw: 0.0,
        shift_x: 0.0,
        shift_y: 0.0,
        speed_mps: 0.2,
        ramp: 0.16,
        slew_per_s: 4.0,
    };

    /// The seed's `WalkDirection(velocity, degree_x, degree_y, degree_z, x, y, z, ramp)`.
    ///
    /// The seed's axes: x forward, y down (its `y` input is height), z left; `degree_y` is
    /// the turn about its vertical axis.
    #[allow(clippy::too_many_arguments)]
    pub fn from_seed(
        velocity: f32,
        degree_x: f32,
        degree_y: f32,
        degree_z: f32,
        x: f32,
        y: f32,
        z: f32,
        ramp: f32,
    ) -> Steering {
        Steering {
            speed_mps: velocity,
            roll: degree_x,
            turn: degree_y,
            pitch: degree_z,
            forward: x,
            height: y,
            left: z,
            ramp,
            ..Steering::STAND
        }
    }

    /// Every input in declaration order: the nine unit inputs, then speed, ramp and slew.
    pub fn values(&self) -> [f32; 12] {
        [
            self.forward,
            self.left,
            self.turn,
            self.height,
            self.roll,
            self.pitch,
            self.yaw,
            self.shift_x,
            self.shift_y,
            self.speed_mps,
            self.ramp,
            self.slew_per_s,
        ]
    }

    fn unit_inputs(&self) -> [(f32, Input); 9] {
        [
            (self.forward, Input::Forward),
            (self.left, Input::Left),
            (self.turn, Input::Turn),
            (self.height, Input::Height),
            (self.roll, Input::Roll),
            (self.pitch, Input::Pitch),
            (self.yaw, Input::Yaw),
            (self.shift_x, Input::ShiftX),
            (self.shift_y, Input::ShiftY),
        ]
    }

    /// Checks every input's range; `max_speed_mps` is the robot's limit.
    pub fn validate(&self, max_speed_mps: f32) -> Result<(), SteeringError> {
        let unit = self.unit_inputs();
        let rates = [
            (self.speed_mps, Input::Speed),
            (self.ramp, Input::Ramp),
            (self.slew_per_s, Input::Slew),
        ];
        if let Some(&(_, input)) = unit.iter().chain(&rates).find(|(v, _)| !v.is_finite()) {
            return Err(SteeringError::NotFinite(input));
        }
        if let Some(&(_, input)) = unit.iter().find(|(v, _)| !(-1.0..=1.0).contains(v)) {
            return Err(SteeringError::OutOfRange(input));
        }
        if !(0.0..=max_speed_mps).contains(&self.speed_mps) {
            return Err(SteeringError::OutOfRange(Input::Speed));
        }
        if !(0.0..=1.0).contains(&self.ramp) {
            return Err(SteeringError::OutOfRange(Input::Ramp));
        }
        if self.slew_per_s <= 0.0 {
            return Err(SteeringError::OutOfRange(Input::Slew));
        }
        Ok(())
    }

    /// These inputs' speed, ramp and slew rate, and otherwise [`Steering::STAND`]: no motion and
    /// no posture.
    pub fn standing_still(&self) -> Steering {
        Steering {
            speed_mps: self.speed_mps,
            ramp: self.ramp,
            slew_per_s: self.slew_per_s,
            ..Steering::STAND
        }
    }

    /// Moves `self` toward `target`, each input by at most `target.slew_per_s · dt` (the speed by
    /// that fraction of `max_speed_mps`). `ramp` and `slew_per_s` take the target's value at once.
    pub fn slew_toward(&mut self, target: &Steering, dt: f32, max_speed_mps: f32) {
        let step = target.slew_per_s * dt;
        let toward = |now: &mut f32, goal: f32, step: f32| {
            *now += crate::fpu::clamp(goal - *now, -step, step);
        };
        toward(&mut self.forward, target.forward, step);
        toward(&mut self.left, target.left, step);
        toward(&mut self.turn, target.turn, step);
        toward(&mut self.height, target.height, step);
        toward(&mut self.roll, target.roll, step);
        toward(&mut self.pitch, target.pitch, step);
        toward(&mut self.yaw, target.yaw, step);
        toward(&mut self.shift_x, target.shift_x, step);
        toward(&mut self.shift_y, target.shift_y, step);
        toward(&mut self.speed_mps, target.speed_mps, step * max_speed_mps);
        self.ramp = target.ramp;
        self.slew_per_s = target.slew_per_s;
    }

    /// True when the inputs ask the body to walk (translate or turn).
    pub fn wants_motion(&self) -> bool {
        (self.forward != 0.0 || self.left != 0.0 || self.turn != 0.0) && self.speed_mps > 0.0
    }
}

impl Default for Steering {
    fn default() -> Self {
        Steering::STAND
    }
}

/// One steering input, named by a [`SteeringError`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Input {
    /// `forward`
    Forward,
    /// `left`
    Left,
    /// `turn`
    Turn,
    /// `height`
    Height,
    /// `roll`
    Roll,
    /// `pitch`
    Pitch,
    /// `yaw`
    Yaw,
    /// `shift_x`
    ShiftX,
    /// `shift_y`
    ShiftY,
    /// `speed_mps`
    Speed,
    /// `ramp`
    Ramp,
    /// `slew_per_s`
    Slew,
}

impl Input {
    /// Every input, in the order of [`Steering::values`].
    pub const ALL: [Input; 12] = [
        Input::Forward,
        Input::Left,
        Input::Turn,
        Input::Height,
        Input::Roll,
        Input::Pitch,
        Input::Yaw,
        Input::ShiftX,
        Input::ShiftY,
        Input::Speed,
        Input::Ramp,
        Input::Slew,
    ];
}

/// Why steering was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum SteeringError {
    /// The input is NaN or infinite.
    NotFinite(Input),
    /// The input is outside its range.
    OutOfRange(Input),
}

impl core::fmt::Display for SteeringError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SteeringError::NotFinite(i) => write!(f, "steering input {i:?} is not finite"),
            SteeringError::OutOfRange(i) => write!(f, "steering input {i:?} is out of range"),
        }
    }
}

/// The ground motion per stance that the steering asks for (seed §2.17, done right).
///
/// The body translates by ½·stride·(forward, left) per stance (the vector's length capped at one
/// full input). A turn input while translating puts the turn centre on the perpendicular to the
/// walking direction, `turn` setting its distance between the maximum radius (small input) and
/// the minimum radius (full input), on the left for a positive turn. Without translation the body
/// turns in place about its origin, the feet at the standing distance travelling ½·stride at full
/// input. Between the two the yaw is the larger of the two rules, so every input varies the
/// motion continuously.
pub fn step_motion(config: &RobotConfig, steering: &Steering, neutral_radius_m: f32) -> StepMotion {
    let gait = &config.gait;
    let mut v = Vector2::new(steering.forward, steering.left);
    let mut speed = crate::fpu::norm(&v);
    if speed > 1.0 {
        v /= speed;
        speed = 1.0;
    }
    let half_stride = 0.5 * gait.stride_m;
    let translation_m = v * half_stride;
    let turn = steering.turn.clamp(-1.0, 1.0);
    if turn == 0.0 {
        return StepMotion {
            translation_m,
            rotation_rad: 0.0,
        };
    }
    let radius = gait.max_turn_radius_m
        - libm::fabsf(turn) * (gait.max_turn_radius_m - gait.min_turn_radius_m);
    let arc = speed * half_stride / radius;
    let in_place = libm::fabsf(turn) * half_stride / neutral_radius_m.max(1e-3) * (1.0 - speed);
    StepMotion {
        translation_m,
        rotation_rad: libm::copysignf(arc.max(in_place), turn),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const C: RobotConfig = RobotConfig::SEED;

    #[test]
    fn seed_walk_direction_maps_as_designed() {
        let s = Steering::from_seed(0.2, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.16);
        assert_eq!(
            (
                s.speed_mps,
                s.roll,
                s.turn,
                s.pitch,
                s.forward,
                s.height,
                s.left,
                s.ramp
            ),
            (0.2, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.16)
        );
    }

    #[test]
    fn invalid_inputs_are_named() {
        let mut s = Steering::STAND;
        s.turn = 1.5;
        assert_eq!(s.validate(0.4), Err(SteeringError::OutOfRange(Input::Turn)));
        s.turn = f32::NAN;
        assert_eq!(s.validate(0.4), Err(SteeringError::NotFinite(Input::Turn)));
        let mut s = Steering::STAND;
        s.speed_mps = 0.5;
        assert_eq!(
            s.validate(0.4),
            Err(SteeringError::OutOfRange(Input::Speed))
        );
        s.speed_mps = 0.2;
        s.slew_per_s = 0.0;
        assert_eq!(s.validate(0.4), Err(SteeringError::OutOfRange(Input::Slew)));
        assert_eq!(Steering::STAND.validate(0.4), Ok(()));
    }

    #[test]
    fn slew_limits_each_input() {
        let mut now = Steering::STAND;
        let target = Steering {
            forward: 1.0,
            turn: -1.0,
            slew_per_s: 2.0,
            ..Steering::STAND
        };
        now.slew_toward(&target, 0.1, 0.4);
        assert!((now.forward - 0.2).abs() < 1e-6);
        assert!((now.turn + 0.2).abs() < 1e-6);
        for _ in 0..10 {
            now.slew_toward(&target, 0.1, 0.4);
        }
        assert_eq!(now.forward, 1.0);
    }

    #[test]
    fn turning_radius_follows_the_turn_input_in_both_directions() {
        for turn in [1.0f32, 0.5, -0.5, -1.0] {
            let s = Steering {
                forward: 1.0,
                turn,
                ..Steering::STAND
            };
            let m = step_motion(&C, &s, 0.18);
            let c = m.center().unwrap();
            let expected = 4.0 - turn.abs() * 3.7;
            assert!((c.norm() - expected).abs() < 1e-4, "{turn}: {c:?}");
            assert!(c.x.abs() < 1e-6);
            assert_eq!(c.y.signum(), turn.signum());
        }
    }

    #[test]
    fn turn_in_place_turns_about_the_origin() {
        let s = Steering {
            turn: -1.0,
            ..Steering::STAND
        };
        let m = step_motion(&C, &s, 0.2);
        assert_eq!(m.center(), Some(Vector2::new(0.0, 0.0)));
        assert!((m.rotation_rad + 0.2).abs() < 1e-6);
    }

    #[test]
    fn diagonal_input_is_capped_at_one_stride() {
        let s = Steering {
            forward: 1.0,
            left: 1.0,
            ..Steering::STAND
        };
        let m = step_motion(&C, &s, 0.2);
        assert!((m.translation_m.norm() - 0.04).abs() < 1e-6);
    }
}
