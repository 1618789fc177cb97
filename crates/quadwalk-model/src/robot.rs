//! [`Robot`]: the two files and the configuration they describe.

use crate::calibration::{self, locate_config_error};
use crate::error::{ErrorKind, ModelError};
use crate::servo_model::ServoModels;
use crate::urdf::{self, joint_limits_rad};
use quadwalk_core::{Joint, LegId, RobotConfig};
use std::path::Path;

/// The file name of the URDF in a robot directory.
pub const URDF_FILE: &str = "quadwalk.urdf";
/// The file name of the calibration in a robot directory.
pub const CALIBRATION_FILE: &str = "calibration.toml";

/// The default robot's URDF (`robot/quadwalk.urdf`), embedded at compile time.
pub const DEFAULT_URDF: &str = include_str!("../robot/quadwalk.urdf");
/// The default robot's calibration (`robot/calibration.toml`), embedded at compile time.
pub const DEFAULT_CALIBRATION: &str = include_str!("../robot/calibration.toml");

const DEFAULT_URDF_NAME: &str = "robot/quadwalk.urdf";
const DEFAULT_CALIBRATION_NAME: &str = "robot/calibration.toml";

/// How far a URDF joint limit may lie from the calibration's before
/// [`Robot::limit_mismatches`] reports it, radians.
pub const LIMIT_TOLERANCE_RAD: f64 = 1e-4;

/// One robot: its name, the core's configuration, and the two texts it was read from (the URDF
/// goes to `/robot_description` in logs, the calibration into the log's metadata).
#[derive(Clone, Debug, PartialEq)]
pub struct Robot {
    /// The robot's name (`<robot name="…">`).
    pub name: String,
    /// The core's configuration: geometry and masses from the URDF, the rest from the
    /// calibration file; validated.
    pub config: RobotConfig,
    /// The URDF text.
    pub urdf: String,
    /// The calibration file's text.
    pub calibration: String,
    /// How each servo type behaves, for the physics (the calibration's `[servo_model.*]`).
    pub servo_models: ServoModels,
    /// The URDF's joint limits, `[leg][joint]` `[lower, upper]`, radians.
    urdf_limits_rad: [[[f64; 2]; 3]; 4],
}

/// A URDF joint limit that disagrees with the one the calibration gives (the calibration is what
/// the robot obeys; regenerate the URDF with `quadwalk-model export-urdf`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LimitMismatch {
    /// The leg.
    pub leg: LegId,
    /// The joint.
    pub joint: Joint,
    /// `[lower, upper]` in the URDF, radians.
    pub urdf_rad: [f64; 2],
    /// `[lower, upper]` from the calibration, radians.
    pub calibration_rad: [f64; 2],
}

impl std::fmt::Display for LimitMismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "joint `{}`: URDF limits [{:.4}, {:.4}] rad differ from the calibration's [{:.4}, {:.4}] rad",
            self.leg.joint_name(self.joint),
            self.urdf_rad[0],
            self.urdf_rad[1],
            self.calibration_rad[0],
            self.calibration_rad[1],
        )
    }
}

fn read(path: &Path) -> Result<String, ModelError> {
    std::fs::read_to_string(path).map_err(|e| {
        ModelError::new(
            path.display().to_string(),
            None,
            ErrorKind::Io {
                message: e.to_string(),
            },
        )
    })
}

impl Robot {
    /// Reads `dir/quadwalk.urdf` and `dir/calibration.toml`.
    pub fn load(dir: impl AsRef<Path>) -> Result<Robot, ModelError> {
        let dir = dir.as_ref();
        let urdf_path = dir.join(URDF_FILE);
        let calibration_path = dir.join(CALIBRATION_FILE);
        let urdf = read(&urdf_path)?;
        let calibration = read(&calibration_path)?;
        Robot::from_strs(
            &urdf,
            &urdf_path.display().to_string(),
            &calibration,
            &calibration_path.display().to_string(),
        )
    }

    /// Builds a robot from the texts of a URDF and a calibration file; the names are the ones
    /// errors report (file paths, usually).
    pub fn from_strs(
        urdf: &str,
        urdf_name: &str,
        calibration: &str,
        calibration_name: &str,
    ) -> Result<Robot, ModelError> {
        let description = urdf::parse(urdf, urdf_name)?;
        let c = calibration::parse(calibration, calibration_name)?;
        let config = RobotConfig {
            geometry: description.geometry,
            mass: description.mass,
            stand: c.stand,
            gait: c.gait,
            posture: c.posture,
            servos: c.servos,
            pca9685: c.pca9685,
            servo_move_speed_dps: c.servo_move_speed_dps,
            balance: c.balance,
            limits: c.limits,
        };
        config.validate().map_err(|error| {
            let (in_urdf, line) = locate_config_error(calibration, &error);
            let file = if in_urdf { urdf_name } else { calibration_name };
            ModelError::new(file, line, ErrorKind::Config(error))
        })?;
        Ok(Robot {
            name: description.name,
            config,
            urdf: urdf.to_owned(),
            calibration: calibration.to_owned(),
            servo_models: c.servo_models,
            urdf_limits_rad: description.limits_rad,
        })
    }

    /// The default robot, from the files embedded at compile time (see
    /// [`Robot::try_default_robot`]). This crate's tests prove that they parse and describe
    /// [`RobotConfig::PLANNED`] with the mass budget of the README; were they ever broken, this
    /// returns [`RobotConfig::PLANNED`] itself (the seed's masses) with the embedded texts
    /// rather than failing.
    pub fn default_robot() -> Robot {
        Robot::try_default_robot().unwrap_or_else(|_| Robot {
            name: "quadwalk".to_owned(),
            config: RobotConfig::PLANNED,
            urdf: DEFAULT_URDF.to_owned(),
            calibration: DEFAULT_CALIBRATION.to_owned(),
            servo_models: ServoModels::default(),
            urdf_limits_rad: seed_limits(),
        })
    }

    /// The default robot from the embedded files, or why they do not parse.
    pub fn try_default_robot() -> Result<Robot, ModelError> {
        Robot::from_strs(
            DEFAULT_URDF,
            DEFAULT_URDF_NAME,
            DEFAULT_CALIBRATION,
            DEFAULT_CALIBRATION_NAME,
        )
    }

    /// The URDF's joint limits that differ from the calibration's by more than
    /// [`LIMIT_TOLERANCE_RAD`].
    pub fn limit_mismatches(&self) -> Vec<LimitMismatch> {
        let mut out = Vec::new();
        for leg in LegId::ALL {
            for joint in Joint::ALL {
                let [lo, hi] = joint_limits_rad(self.config.servo(leg, joint));
                let calibration_rad = [f64::from(lo), f64::from(hi)];
                let urdf_rad = self.urdf_limits_rad[leg.index()][joint.index()];
                let off = urdf_rad
                    .iter()
                    .zip(&calibration_rad)
                    .any(|(a, b)| (a - b).abs() > LIMIT_TOLERANCE_RAD);
                if off {
                    out.push(LimitMismatch {
                        leg,
                        joint,
                        urdf_rad,
                        calibration_rad,
                    });
                }
            }
        }
        out
    }

    /// The URDF's rigid-body description (inertias, joint frames and limits, collision shapes)
    /// for a physics simulation.
    pub fn physical(&self) -> Result<crate::PhysicalModel, ModelError> {
        crate::PhysicalModel::from_urdf(&self.urdf, URDF_FILE)
    }

    /// This robot's URDF regenerated from its configuration (limits from the calibration).
    pub fn to_urdf(&self) -> Result<String, ModelError> {
        urdf::to_urdf(&self.config, &self.name)
    }
}

fn seed_limits() -> [[[f64; 2]; 3]; 4] {
    let mut out = [[[0.0; 2]; 3]; 4];
    for leg in LegId::ALL {
        for joint in Joint::ALL {
            let [lo, hi] = joint_limits_rad(RobotConfig::SEED.servo(leg, joint));
            out[leg.index()][joint.index()] = [f64::from(lo), f64::from(hi)];
        }
    }
    out
}
