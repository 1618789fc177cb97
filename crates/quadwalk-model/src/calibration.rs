//! The calibration file (TOML) ↔ the core's servo calibrations and the rest of `RobotConfig`.

use crate::error::{ErrorKind, ModelError};
use crate::lines::{line_of_offset, line_of_toml_key, one_line};
use crate::servo_model::{KG_CM_NM, ServoModel, ServoModels, speed_from_s_per_60deg};
use quadwalk_core::{
    BalanceParams, CalibrationError, ConfigError, ConfigField, Direction, GaitParams, GaitTiming,
    Joint, LegId, MotionLimits, Pca9685, PostureLimits, RobotConfig, ServoCalibration, ServoKind,
    StandingPose,
};
use serde::Deserialize;
use std::collections::BTreeMap;
use toml::Spanned;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CalibrationFile {
    servo_move_speed_dps: Option<f32>,
    pca9685: Pca9685Table,
    servo: BTreeMap<Spanned<String>, Spanned<ServoTable>>,
    stand: Option<StandTable>,
    gait: Option<GaitTable>,
    posture: Option<PostureTable>,
    balance: Option<BalanceTable>,
    limits: Option<LimitsTable>,
    servo_model: Option<ServoModelTables>,
}

/// The `[balance]` table: what the body does with a measured attitude. Angles in radians.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BalanceTable {
    levelling: Option<bool>,
    level_gain_per_s: Option<f32>,
    level_deadband_rad: Option<f32>,
    gravity_filter_s: Option<f32>,
    fall_tilt_rad: Option<f32>,
    fall_lookahead_s: Option<f32>,
    upright_tilt_rad: Option<f32>,
    upright_time_s: Option<f32>,
    crouch_height_m: Option<f32>,
    attitude_kp: Option<f32>,
    attitude_ki: Option<f32>,
    attitude_accel_gate: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ServoModelTables {
    #[serde(rename = "20kg")]
    servo_20kg: Option<Spanned<ServoModelTable>>,
    #[serde(rename = "35kg")]
    servo_35kg: Option<Spanned<ServoModelTable>>,
}

/// One servo type's model, in datasheet units.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ServoModelTable {
    stall_torque_kg_cm: Option<f32>,
    no_load_s_per_60deg: Option<f32>,
    deadband_us: Option<f32>,
    full_duty_error_deg: Option<f32>,
    armature_kg_m2: Option<f32>,
}

impl ServoModelTable {
    /// `base` with what the table gives, converted to SI.
    fn apply(&self, base: ServoModel) -> ServoModel {
        let mut m = base;
        if let Some(v) = self.stall_torque_kg_cm {
            m.stall_torque_nm = v * KG_CM_NM;
        }
        if let Some(v) = self.no_load_s_per_60deg {
            m.no_load_speed_rad_s = speed_from_s_per_60deg(v);
        }
        set(&mut m.deadband_us, self.deadband_us);
        if let Some(v) = self.full_duty_error_deg {
            m.full_duty_error_rad = v.to_radians();
        }
        set(&mut m.armature_kg_m2, self.armature_kg_m2);
        m
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Pca9685Table {
    frequency_hz: f32,
    oscillator_hz: f32,
}

#[derive(Deserialize, Clone, Copy)]
enum KindName {
    #[serde(rename = "20kg")]
    Servo20Kg,
    #[serde(rename = "35kg")]
    Servo35Kg,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum DirectionName {
    Positive,
    Negative,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ServoTable {
    channel: Spanned<u8>,
    #[serde(rename = "type")]
    kind: KindName,
    home: Spanned<f32>,
    offset: Spanned<f32>,
    zero: Spanned<f32>,
    min: Spanned<f32>,
    max: Spanned<f32>,
    reverse: bool,
    direction: DirectionName,
    range: Spanned<f32>,
    pulse_min: Spanned<u16>,
    pulse_max: Spanned<u16>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StandTable {
    height_m: Option<f32>,
    front_x_m: Option<f32>,
    rear_x_m: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct GaitTable {
    stride_m: Option<f32>,
    stance_fraction: Option<f32>,
    swing_height_front_m: Option<f32>,
    swing_height_rear_m: Option<f32>,
    max_turn_radius_m: Option<f32>,
    min_turn_radius_m: Option<f32>,
    max_speed_mps: Option<f32>,
    com_compensation: Option<bool>,
    stability_margin_m: Option<f32>,
    timing: Option<Spanned<String>>,
}

/// The `[limits]` table: what the motion planner keeps the servos and the body within (the
/// servos' no-load speeds come from `[servo_model.*]`).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LimitsTable {
    servo_speed_fraction: Option<f32>,
    body_speed_mps: Option<f32>,
    body_accel_mps2: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PostureTable {
    height_m: Option<f32>,
    roll_rad: Option<f32>,
    pitch_rad: Option<f32>,
    yaw_rad: Option<f32>,
    shift_m: Option<f32>,
}

/// What a calibration file says: everything in `RobotConfig` except geometry and masses.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Calibration {
    pub servos: [[ServoCalibration; 3]; 4],
    pub pca9685: Pca9685,
    pub stand: StandingPose,
    pub gait: GaitParams,
    pub posture: PostureLimits,
    pub balance: BalanceParams,
    pub limits: MotionLimits,
    pub servo_move_speed_dps: f32,
    pub servo_models: ServoModels,
}

impl ServoTable {
    fn calibration(&self) -> ServoCalibration {
        ServoCalibration {
            channel: *self.channel.get_ref(),
            kind: match self.kind {
                KindName::Servo20Kg => ServoKind::Servo20Kg,
                KindName::Servo35Kg => ServoKind::Servo35Kg,
            },
            home_deg: *self.home.get_ref(),
            offset_deg: *self.offset.get_ref(),
            zero_deg: *self.zero.get_ref(),
            min_deg: *self.min.get_ref(),
            max_deg: *self.max.get_ref(),
            reverse: self.reverse,
            direction: match self.direction {
                DirectionName::Positive => Direction::Positive,
                DirectionName::Negative => Direction::Negative,
            },
            range_deg: *self.range.get_ref(),
            pulse_min: *self.pulse_min.get_ref(),
            pulse_max: *self.pulse_max.get_ref(),
        }
    }

    /// Where in the file a calibration error is best shown.
    fn span_of(&self, error: CalibrationError) -> std::ops::Range<usize> {
        let floats = [
            &self.home,
            &self.offset,
            &self.zero,
            &self.min,
            &self.max,
            &self.range,
        ];
        match error {
            CalibrationError::NotFinite => floats
                .iter()
                .find(|v| !v.get_ref().is_finite())
                .map_or(self.home.span(), |v| v.span()),
            CalibrationError::BadRange => self.range.span(),
            CalibrationError::InvertedLimits => {
                if *self.max.get_ref() > *self.range.get_ref() {
                    self.max.span()
                } else {
                    self.min.span()
                }
            }
            CalibrationError::ZeroOutsideLimits => self.zero.span(),
            CalibrationError::HomeOutsideRange => self.home.span(),
            CalibrationError::BadPulseRange => self.pulse_max.span(),
            CalibrationError::BadChannel => self.channel.span(),
        }
    }
}

/// Parses and checks a calibration file.
pub(crate) fn parse(text: &str, file: &str) -> Result<Calibration, ModelError> {
    let at = |offset: usize| Some(line_of_offset(text, offset));
    let parsed: CalibrationFile = toml::from_str(text).map_err(|e| {
        ModelError::new(
            file,
            e.span().and_then(|s| at(s.start)),
            ErrorKind::Toml {
                message: one_line(e.message()),
            },
        )
    })?;

    let mut tables: BTreeMap<&str, &Spanned<ServoTable>> = BTreeMap::new();
    for (name, table) in &parsed.servo {
        let known = LegId::ALL.iter().any(|leg| {
            Joint::ALL
                .iter()
                .any(|j| leg.joint_name(*j) == name.get_ref())
        });
        if !known {
            return Err(ModelError::new(
                file,
                at(name.span().start),
                ErrorKind::UnknownServo(name.get_ref().clone()),
            ));
        }
        tables.insert(name.get_ref().as_str(), table);
    }

    let seed = RobotConfig::SEED;
    let mut servos = seed.servos;
    let mut channels: [Option<&str>; 256] = [None; 256];
    for leg in LegId::ALL {
        for joint in Joint::ALL {
            let name = leg.joint_name(joint);
            let table = tables.get(name).ok_or_else(|| {
                ModelError::new(file, None, ErrorKind::MissingServo(name.to_owned()))
            })?;
            let t = table.get_ref();
            let servo = t.calibration();
            servo.validate().map_err(|error| {
                ModelError::new(
                    file,
                    at(t.span_of(error).start),
                    ErrorKind::Servo {
                        servo: name.to_owned(),
                        error,
                    },
                )
            })?;
            let slot = &mut channels[usize::from(servo.channel)];
            if let Some(other) = slot {
                return Err(ModelError::new(
                    file,
                    at(t.channel.span().start),
                    ErrorKind::DuplicateChannel {
                        servo: name.to_owned(),
                        channel: servo.channel,
                        other: (*other).to_owned(),
                    },
                ));
            }
            *slot = Some(name);
            servos[leg.index()][joint.index()] = servo;
        }
    }

    let mut stand = seed.stand;
    if let Some(s) = &parsed.stand {
        set(&mut stand.height_m, s.height_m);
        set(&mut stand.front_x_m, s.front_x_m);
        set(&mut stand.rear_x_m, s.rear_x_m);
    }
    // Without a `timing`, the motion planned for the servos.
    let mut gait = RobotConfig::PLANNED.gait;
    if let Some(g) = &parsed.gait {
        set(&mut gait.stride_m, g.stride_m);
        set(&mut gait.stance_fraction, g.stance_fraction);
        set(&mut gait.swing_height_front_m, g.swing_height_front_m);
        set(&mut gait.swing_height_rear_m, g.swing_height_rear_m);
        set(&mut gait.max_turn_radius_m, g.max_turn_radius_m);
        set(&mut gait.min_turn_radius_m, g.min_turn_radius_m);
        set(&mut gait.max_speed_mps, g.max_speed_mps);
        set(&mut gait.com_compensation, g.com_compensation);
        set(&mut gait.stability_margin_m, g.stability_margin_m);
        if let Some(name) = &g.timing {
            gait.timing = GaitTiming::from_name(name.get_ref()).ok_or_else(|| {
                ModelError::new(
                    file,
                    at(name.span().start),
                    ErrorKind::UnknownTiming(name.get_ref().clone()),
                )
            })?;
        }
    }
    let mut posture = seed.posture;
    if let Some(p) = &parsed.posture {
        set(&mut posture.height_m, p.height_m);
        set(&mut posture.roll_rad, p.roll_rad);
        set(&mut posture.pitch_rad, p.pitch_rad);
        set(&mut posture.yaw_rad, p.yaw_rad);
        set(&mut posture.shift_m, p.shift_m);
    }
    let mut balance = seed.balance;
    if let Some(b) = &parsed.balance {
        set(&mut balance.levelling, b.levelling);
        set(&mut balance.level_gain_per_s, b.level_gain_per_s);
        set(&mut balance.level_deadband_rad, b.level_deadband_rad);
        set(&mut balance.gravity_filter_s, b.gravity_filter_s);
        set(&mut balance.fall_tilt_rad, b.fall_tilt_rad);
        set(&mut balance.fall_lookahead_s, b.fall_lookahead_s);
        set(&mut balance.upright_tilt_rad, b.upright_tilt_rad);
        set(&mut balance.upright_time_s, b.upright_time_s);
        set(&mut balance.crouch_height_m, b.crouch_height_m);
        set(&mut balance.attitude.kp, b.attitude_kp);
        set(&mut balance.attitude.ki, b.attitude_ki);
        set(&mut balance.attitude.accel_gate, b.attitude_accel_gate);
    }
    let mut servo_models = ServoModels::default();
    if let Some(tables) = &parsed.servo_model {
        for (table, slot, name) in [
            (&tables.servo_20kg, &mut servo_models.servo_20kg, "20kg"),
            (&tables.servo_35kg, &mut servo_models.servo_35kg, "35kg"),
        ] {
            let Some(table) = table else { continue };
            *slot = table.get_ref().apply(*slot);
            if !slot.is_valid() {
                return Err(ModelError::new(
                    file,
                    at(table.span().start),
                    ErrorKind::ServoModel(name),
                ));
            }
        }
    }
    let mut limits = seed.limits;
    limits.servo_20kg_rad_s = servo_models.servo_20kg.no_load_speed_rad_s;
    limits.servo_35kg_rad_s = servo_models.servo_35kg.no_load_speed_rad_s;
    if let Some(l) = &parsed.limits {
        set(&mut limits.servo_speed_fraction, l.servo_speed_fraction);
        set(&mut limits.body_speed_mps, l.body_speed_mps);
        set(&mut limits.body_accel_mps2, l.body_accel_mps2);
    }
    Ok(Calibration {
        servos,
        limits,
        pca9685: Pca9685 {
            frequency_hz: parsed.pca9685.frequency_hz,
            oscillator_hz: parsed.pca9685.oscillator_hz,
        },
        stand,
        gait,
        posture,
        balance,
        servo_move_speed_dps: parsed
            .servo_move_speed_dps
            .unwrap_or(seed.servo_move_speed_dps),
        servo_models,
    })
}

/// The `[limits]` table's keys and their values in `limits` (the no-load speeds are the servo
/// models'), in the file's order.
pub(crate) fn limits_keys(limits: &MotionLimits) -> [(&'static str, f32); 3] {
    [
        ("servo_speed_fraction", limits.servo_speed_fraction),
        ("body_speed_mps", limits.body_speed_mps),
        ("body_accel_mps2", limits.body_accel_mps2),
    ]
}

fn set<T>(field: &mut T, value: Option<T>) {
    if let Some(v) = value {
        *field = v;
    }
}

/// Which file and line a rejected [`RobotConfig`] field belongs to: `(in_urdf, line)`.
pub(crate) fn locate_config_error(
    calibration_text: &str,
    error: &ConfigError,
) -> (bool, Option<usize>) {
    let key = |section: &str, key: &str| line_of_toml_key(calibration_text, section, key);
    match error {
        ConfigError::NotPositive(field) | ConfigError::OutOfRange(field) => match field {
            ConfigField::BodyLength
            | ConfigField::BodyWidth
            | ConfigField::CoaxLength
            | ConfigField::FemurLength
            | ConfigField::TibiaLength
            | ConfigField::Mass => (true, None),
            ConfigField::StandHeight => (false, key("stand", "height_m")),
            ConfigField::Stride => (false, key("gait", "stride_m")),
            ConfigField::StanceFraction => (false, key("gait", "stance_fraction")),
            ConfigField::SwingHeight => (false, key("gait", "swing_height_front_m")),
            ConfigField::TurnRadius => (false, key("gait", "min_turn_radius_m")),
            ConfigField::MaxSpeed => (false, key("gait", "max_speed_mps")),
            ConfigField::StabilityMargin => (false, key("gait", "stability_margin_m")),
            ConfigField::Posture => (false, key("posture", "")),
            ConfigField::ServoMoveSpeed => (false, key("", "servo_move_speed_dps")),
            ConfigField::Pca9685 => (false, key("pca9685", "")),
            ConfigField::Balance => (false, key("balance", "")),
            ConfigField::Limits => (false, key("limits", "")),
        },
        ConfigError::Servo { leg, joint, .. } => {
            (false, key(&format!("servo.{}", leg.joint_name(*joint)), ""))
        }
        ConfigError::DuplicateChannel { leg, joint } => (
            false,
            key(&format!("servo.{}", leg.joint_name(*joint)), "channel"),
        ),
    }
}

/// A TOML float for an f32 that reads back to the same f32.
fn float(v: f32) -> String {
    if v.is_nan() {
        "nan".to_owned()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.to_owned()
    } else {
        format!("{v:?}")
    }
}

/// A calibration file for a configuration (its geometry and masses belong in the URDF), with
/// brief comments. Every number reads back to the same `f32`.
pub fn to_calibration_toml(config: &RobotConfig) -> String {
    let mut out = String::new();
    out.push_str(
        "# quadwalk calibration (generated by quadwalk-model). Servo values are servo degrees\n\
         # (0..range) and PCA9685 ticks (of 4096); see crates/quadwalk-model/README.md.\n\n",
    );
    out.push_str(&format!(
        "servo_move_speed_dps = {}\n\n[pca9685]\nfrequency_hz = {}\noscillator_hz = {}\n",
        float(config.servo_move_speed_dps),
        float(config.pca9685.frequency_hz),
        float(config.pca9685.oscillator_hz),
    ));
    for leg in LegId::ALL {
        for joint in Joint::ALL {
            let s = config.servo(leg, joint);
            out.push_str(&format!(
                "\n[servo.{}]\nchannel = {}\ntype = \"{}\"\nhome = {}\noffset = {}\nzero = {}\n\
                 min = {}\nmax = {}\nreverse = {}\ndirection = \"{}\"\nrange = {}\n\
                 pulse_min = {}\npulse_max = {}\n",
                leg.joint_name(joint),
                s.channel,
                match s.kind {
                    ServoKind::Servo20Kg => "20kg",
                    ServoKind::Servo35Kg => "35kg",
                },
                float(s.home_deg),
                float(s.offset_deg),
                float(s.zero_deg),
                float(s.min_deg),
                float(s.max_deg),
                s.reverse,
                match s.direction {
                    Direction::Positive => "positive",
                    Direction::Negative => "negative",
                },
                float(s.range_deg),
                s.pulse_min,
                s.pulse_max,
            ));
        }
    }
    let st = &config.stand;
    out.push_str(&format!(
        "\n[stand]\nheight_m = {}\nfront_x_m = {}\nrear_x_m = {}\n",
        float(st.height_m),
        float(st.front_x_m),
        float(st.rear_x_m)
    ));
    let g = &config.gait;
    out.push_str(&format!(
        "\n[gait]\nstride_m = {}\nstance_fraction = {}\nswing_height_front_m = {}\n\
         swing_height_rear_m = {}\nmax_turn_radius_m = {}\nmin_turn_radius_m = {}\n\
         max_speed_mps = {}\ncom_compensation = {}\nstability_margin_m = {}\ntiming = \"{}\"\n",
        float(g.stride_m),
        float(g.stance_fraction),
        float(g.swing_height_front_m),
        float(g.swing_height_rear_m),
        float(g.max_turn_radius_m),
        float(g.min_turn_radius_m),
        float(g.max_speed_mps),
        g.com_compensation,
        float(g.stability_margin_m),
        g.timing.name(),
    ));
    out.push_str("\n[limits]\n");
    for (key, value) in limits_keys(&config.limits) {
        out.push_str(&format!("{key} = {}\n", float(value)));
    }
    let p = &config.posture;
    out.push_str(&format!(
        "\n[posture]\nheight_m = {}\nroll_rad = {}\npitch_rad = {}\nyaw_rad = {}\nshift_m = {}\n",
        float(p.height_m),
        float(p.roll_rad),
        float(p.pitch_rad),
        float(p.yaw_rad),
        float(p.shift_m),
    ));
    let b = &config.balance;
    out.push_str(&format!(
        "\n[balance]\nlevelling = {}\nlevel_gain_per_s = {}\nlevel_deadband_rad = {}\n\
         gravity_filter_s = {}\nfall_tilt_rad = {}\n\
         fall_lookahead_s = {}\nupright_tilt_rad = {}\nupright_time_s = {}\n\
         crouch_height_m = {}\nattitude_kp = {}\nattitude_ki = {}\nattitude_accel_gate = {}\n",
        b.levelling,
        float(b.level_gain_per_s),
        float(b.level_deadband_rad),
        float(b.gravity_filter_s),
        float(b.fall_tilt_rad),
        float(b.fall_lookahead_s),
        float(b.upright_tilt_rad),
        float(b.upright_time_s),
        float(b.crouch_height_m),
        float(b.attitude.kp),
        float(b.attitude.ki),
        float(b.attitude.accel_gate),
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_generated_file_reads_back() {
        let c = parse(&to_calibration_toml(&RobotConfig::SEED), "gen.toml").unwrap();
        let seed = RobotConfig::SEED;
        assert_eq!(c.servos, seed.servos);
        assert_eq!(c.pca9685, seed.pca9685);
        assert_eq!(c.stand, seed.stand);
        assert_eq!(c.gait, seed.gait);
        assert_eq!(c.posture, seed.posture);
        assert_eq!(c.balance, seed.balance);
        assert_eq!(c.servo_move_speed_dps, seed.servo_move_speed_dps);
    }

    #[test]
    fn floats_round_trip() {
        for v in [0.1f32, 1e-7, 3.4e38, -0.0, 25_000_000.0] {
            let text = format!("x = {}", float(v));
            let t: BTreeMap<String, f32> = toml::from_str(&text).unwrap();
            assert_eq!(t["x"].to_bits(), v.to_bits(), "{text}");
        }
    }
}
