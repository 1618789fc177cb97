//! The viewer's errors. Each displays as one line naming what it concerns (the file, the port,
//! the tick); the program prints it and exits with code 2 for what the user gave it (a flag, a
//! file, a port, a script: [`Error::is_usage`]) and 1 for what went wrong while running.

use std::path::PathBuf;

/// Anything that can stop a viewer run.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The robot could not be built as a physics simulation (a collision shape it does not
    /// model, a bad parameter).
    #[error("--physics: {0}")]
    Physics(String),
    /// Writing a log (a full disk, a file that cannot be made).
    #[error(transparent)]
    Log(#[from] quadwalk_log::LogError),
    /// The Foxglove WebSocket server of `--foxglove` could not start (a port in use).
    #[error("--foxglove {0}")]
    Foxglove(#[from] quadwalk_log::live::LiveError),
    /// A log given to replay that cannot be read (not there, not a quadwalk log, damaged).
    #[error(transparent)]
    BadLog(quadwalk_log::LogError),
    /// A file or folder the viewer makes or writes (a log's folder, a screenshot, the HUD's
    /// widget list).
    #[error("{}: cannot {action}: {source}", path.display())]
    File {
        /// The file or folder.
        path: PathBuf,
        /// What the viewer was doing ("create the log folder", "write").
        action: &'static str,
        /// Why it failed.
        #[source]
        source: std::io::Error,
    },
    /// A screenshot that could not be encoded.
    #[error("{}: cannot write the PNG: {source}", path.display())]
    Png {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: image::ImageError,
    },
    /// A log whose ticks cannot be replayed.
    #[error("{}: tick {tick}: {reason}", path.display())]
    Replay {
        /// The log.
        path: PathBuf,
        /// The tick.
        tick: u64,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// A log with no ticks to replay.
    #[error("{}: the log has no ticks", path.display())]
    EmptyLog {
        /// The log.
        path: PathBuf,
    },
    /// A script that cannot be read, or that is invalid.
    #[error(transparent)]
    Script(#[from] crate::script::ScriptError),
    /// A script file that cannot be read.
    #[error("{}: cannot read script: {source}", path.display())]
    ScriptFile {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A control rate outside what the core accepts.
    #[error("rate must be in [{min}, {max}] Hz, not {rate_hz}")]
    Rate {
        /// The rate asked for.
        rate_hz: u32,
        /// The slowest rate.
        min: u32,
        /// The fastest rate.
        max: u32,
    },
    /// A robot configuration the core refuses.
    #[error("robot configuration: {0}")]
    Config(quadwalk_core::ConfigError),
    /// No usable GPU, or a GPU operation failed.
    #[error(transparent)]
    Gpu(#[from] crate::render::gpu::GpuError),
    /// The window could not be opened, or failed.
    #[error(transparent)]
    Window(#[from] crate::app::WindowError),
    /// The robot, its link, or a script played on it.
    #[error(transparent)]
    Robot(#[from] RobotError),
    /// The calibration panel has nothing to save yet.
    #[error("nothing to save: set home, zero or a limit first")]
    NothingToSave,
    /// A calibration the robot cannot take (the error names the file and line).
    #[error(transparent)]
    Model(#[from] quadwalk_model::ModelError),
}

impl Error {
    /// True for an error in what the user gave the program (a flag, a file, a port, a script),
    /// which exits with code 2; false for a failure while running (exit code 1).
    pub fn is_usage(&self) -> bool {
        match self {
            Error::Script(_)
            | Error::ScriptFile { .. }
            | Error::Rate { .. }
            | Error::Config(_)
            | Error::Replay { .. }
            | Error::EmptyLog { .. }
            | Error::BadLog(_)
            | Error::Foxglove(_)
            | Error::Physics(_) => true,
            Error::Robot(e) => e.is_usage(),
            Error::Log(_)
            | Error::File { .. }
            | Error::Png { .. }
            | Error::Gpu(_)
            | Error::Window(_)
            | Error::NothingToSave
            | Error::Model(_) => false,
        }
    }
}

/// The robot and its link.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    /// A script whose `[settings]` differ from the robot's (they cannot be sent).
    #[error(
        "{0}: a script's [settings] cannot be sent to a robot (drop the key, or set it in the robot's calibration.toml)"
    )]
    Settings(String),
    /// The robot is in a safe state.
    #[error("{port}: the robot is {phase} (arm it first)")]
    Safe {
        /// The port.
        port: String,
        /// Its phase ("fault", "disarmed").
        phase: &'static str,
    },
    /// The robot was not ready and standing in time.
    #[error("{port}: the robot was not ready and standing within {secs:.0} s ({why})")]
    NotReady {
        /// The port.
        port: String,
        /// How long the viewer waited, seconds.
        secs: f64,
        /// What the robot was doing instead.
        why: String,
    },
    /// The robot refused to start the script's body over.
    #[error("{port}: the robot cannot start the script's body: {reason}")]
    NoReset {
        /// The port.
        port: String,
        /// Why.
        reason: quadwalk_link::Rejection,
    },
    /// The robot did not settle into its stand, or did not answer, in time.
    #[error("{port}: the robot did not start the script's body within {secs:.0} s ({why})")]
    ResetTimeout {
        /// The port.
        port: String,
        /// How long the viewer asked, seconds.
        secs: f64,
        /// The robot's last answer, or that none came.
        why: String,
    },
    /// The robot ran at another control rate than the script.
    #[error(
        "the robot runs at about {robot_hz:.0} Hz, the script at {script_hz} Hz: start the robot at the script's rate"
    )]
    Rate {
        /// The robot's rate, estimated.
        robot_hz: f64,
        /// The script's.
        script_hz: u32,
    },
    /// Telemetry went missing during a scripted run: the log would have a gap.
    #[error("telemetry of steps {from}..{to} was lost on the link: the log would have a gap")]
    Lost {
        /// The first step missing.
        from: u64,
        /// The step that came instead.
        to: u64,
    },
    /// The robot stopped sending telemetry.
    #[error("no telemetry from the robot for {0} s")]
    Stalled(u64),
    /// A scheduled command took effect at another step than asked.
    #[error(
        "the robot applied a scheduled command at step {step}, not {at} (the link is too slow for a {lead_ms} ms lead)"
    )]
    Late {
        /// The step it took effect at.
        step: u64,
        /// The step asked for.
        at: u64,
        /// How far ahead commands are sent, milliseconds.
        lead_ms: u128,
    },
    /// The robot refused a script's command.
    #[error("the robot refused a script command: {0}")]
    Refused(quadwalk_link::Rejection),
    /// The robot faulted, disarmed or stood by its watchdog during a scripted run.
    #[error("the robot reported at step {step}: {event}")]
    Reported {
        /// The control step.
        step: u64,
        /// What it reported.
        event: quadwalk_link::Event,
    },
    /// The link went down.
    #[error("the link went down: {0}")]
    LinkDown(crate::sources::link::LinkError),
}

impl RobotError {
    /// True for what the user gave: a script's settings the robot cannot take.
    pub fn is_usage(&self) -> bool {
        matches!(self, RobotError::Settings(_))
    }
}
