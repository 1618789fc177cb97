//! The crate's one error type: which file, which line, what is wrong.

use quadwalk_core::{CalibrationError, ConfigError};

/// Why a robot description was rejected: the file, the line where known, and the [`ErrorKind`].
///
/// Its `Display` is one line, `FILE:LINE: message` (or `FILE: message` when the line is not
/// known), the way compilers report errors, so an editor can jump to it.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelError {
    file: String,
    line: Option<usize>,
    kind: Box<ErrorKind>,
}

impl ModelError {
    /// An error in `file` at `line` (1-based), when known.
    pub fn new(file: impl Into<String>, line: Option<usize>, kind: ErrorKind) -> Self {
        ModelError {
            file: file.into(),
            line,
            kind: Box::new(kind),
        }
    }

    /// The file the error is in, as named by the caller of the loader.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The 1-based line of the error, where known.
    pub fn line(&self) -> Option<usize> {
        self.line
    }

    /// What is wrong.
    pub fn kind(&self) -> &ErrorKind {
        &self.kind
    }
}

impl std::fmt::Display for ModelError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.line {
            Some(line) => write!(f, "{}:{line}: {}", self.file, self.kind),
            None => write!(f, "{}: {}", self.file, self.kind),
        }
    }
}

impl std::error::Error for ModelError {}

/// What is wrong with a robot description.
///
/// Messages of the XML and TOML parsers are kept as text, so that neither urdf-rs nor toml is
/// part of this crate's API.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The file could not be read or written.
    #[error("{message}")]
    Io {
        /// The operating system's message.
        message: String,
    },
    /// The URDF is not well-formed XML, or not a URDF document.
    #[error("malformed URDF: {message}")]
    Xml {
        /// The parser's message.
        message: String,
    },
    /// The URDF could not be written.
    #[error("cannot write URDF: {message}")]
    WriteUrdf {
        /// The writer's message.
        message: String,
    },
    /// The calibration file is not valid TOML, has an unknown key, a missing key or a value of
    /// the wrong type.
    #[error("{message}")]
    Toml {
        /// The parser's message.
        message: String,
    },
    /// A joint that quadwalk needs is not in the URDF.
    #[error("missing joint `{0}`")]
    MissingJoint(String),
    /// The URDF has a joint that quadwalk's kinematic model does not have.
    #[error(
        "unexpected joint `{0}` (quadwalk's legs have exactly the joints coax, femur, tibia and foot_joint)"
    )]
    ExtraJoint(String),
    /// A link that quadwalk needs is not in the URDF.
    #[error("missing link `{0}`")]
    MissingLink(String),
    /// The URDF has a link that quadwalk's kinematic model does not have.
    #[error("unexpected link `{0}`")]
    ExtraLink(String),
    /// Two joints or two links have the same name.
    #[error("`{0}` is defined twice")]
    Duplicate(String),
    /// A joint has the wrong type, parent or child.
    #[error("joint `{joint}`: {what} must be `{expected}`, found `{found}`")]
    WrongStructure {
        /// The joint.
        joint: String,
        /// `type`, `parent` or `child`.
        what: &'static str,
        /// What quadwalk expects.
        expected: String,
        /// What the URDF says.
        found: String,
    },
    /// A revolute joint's axis is not the one quadwalk's kinematics use.
    #[error("joint `{joint}`: axis must be {expected:?}, found {found:?}")]
    WrongAxis {
        /// The joint.
        joint: String,
        /// The axis quadwalk expects.
        expected: [f64; 3],
        /// The axis in the URDF.
        found: [f64; 3],
    },
    /// A joint's origin is rotated (`rpy` not zero): quadwalk's joint frames are parallel to
    /// the body frame in the zero pose.
    #[error("joint `{joint}`: origin rpy must be 0 0 0, found {found:?}")]
    RotatedOrigin {
        /// The joint.
        joint: String,
        /// The rpy in the URDF.
        found: [f64; 3],
    },
    /// A joint origin has an offset quadwalk's geometry cannot express, or lies on the wrong
    /// side of the body.
    #[error("joint `{joint}`: origin must be {expected}, found {found:?}")]
    MisplacedOrigin {
        /// The joint.
        joint: String,
        /// The form the origin must have.
        expected: &'static str,
        /// The origin in the URDF.
        found: [f64; 3],
    },
    /// A length (from a joint origin) is not finite, or not positive.
    #[error("joint `{joint}`: {quantity} {value} m must be finite and positive")]
    BadLength {
        /// The joint whose origin gives the length.
        joint: String,
        /// Which length.
        quantity: &'static str,
        /// The length.
        value: f64,
    },
    /// The legs disagree: quadwalk's legs are all alike (right legs mirrored).
    #[error("`{name}`: {quantity} {value} differs from the left front leg's {reference}")]
    LegsDisagree {
        /// The joint (for lengths) or link (for masses) of the leg that disagrees.
        name: String,
        /// Which quantity.
        quantity: &'static str,
        /// This leg's value.
        value: f64,
        /// The left front leg's value.
        reference: f64,
    },
    /// A link's mass is negative or not finite, or its inertial origin is not finite.
    #[error("link `{link}`: mass {mass} kg must be finite and not negative, origin finite")]
    BadMass {
        /// The link.
        link: String,
        /// The mass in the URDF.
        mass: f64,
    },
    /// A leg link's mass does not sit at the middle of its segment, where quadwalk's
    /// centre-of-mass model puts it.
    #[error(
        "link `{link}`: inertial origin must be {expected:?} (the segment's midpoint), found {found:?}"
    )]
    InertialOffCentre {
        /// The link.
        link: String,
        /// The segment's midpoint.
        expected: [f64; 3],
        /// The inertial origin in the URDF.
        found: [f64; 3],
    },
    /// A foot has mass: quadwalk's mass model has none there (add it to the tibia link).
    #[error("link `{link}`: mass {mass} kg is not supported on a foot (add it to the tibia link)")]
    FootMass {
        /// The foot link.
        link: String,
        /// The mass in the URDF.
        mass: f64,
    },
    /// A joint's `lower` limit is above its `upper` limit, or a limit is not finite.
    #[error("joint `{joint}`: limits lower {lower} > upper {upper}, or not finite")]
    InvertedLimits {
        /// The joint.
        joint: String,
        /// The lower limit, radians.
        lower: f64,
        /// The upper limit, radians.
        upper: f64,
    },
    /// A servo that quadwalk needs has no `[servo.NAME]` table.
    #[error("missing servo table [servo.{0}]")]
    MissingServo(String),
    /// A `[servo_model.TYPE]` table whose values are out of range.
    #[error(
        "servo_model.{0}: stall torque, no-load time, full-duty error must be positive and finite, deadband and armature at least 0"
    )]
    ServoModel(&'static str),
    /// `[gait] timing` names no timing.
    #[error("gait.timing must be \"seed\" or \"servo\", not \"{0}\"")]
    UnknownTiming(String),
    /// A `[servo.NAME]` table names no joint of quadwalk.
    #[error("unknown servo `{0}` (servos are named like the joints: lf_coax … rr_tibia)")]
    UnknownServo(String),
    /// One servo's calibration is inconsistent.
    #[error("servo `{servo}`: {error}")]
    Servo {
        /// The servo (its joint's name).
        servo: String,
        /// What is wrong with it.
        error: CalibrationError,
    },
    /// Two servos are on the same PCA9685 channel.
    #[error("servo `{servo}`: channel {channel} is already used by `{other}`")]
    DuplicateChannel {
        /// The servo.
        servo: String,
        /// The channel.
        channel: u8,
        /// The servo that uses it first.
        other: String,
    },
    /// The assembled configuration failed [`quadwalk_core::RobotConfig::validate`].
    #[error("{0}")]
    Config(ConfigError),
}
