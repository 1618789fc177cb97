//! The one error type of the crate: every failure names the file it concerns.

use std::path::{Path, PathBuf};

/// Why recording or reading a log failed. Each variant's message is one line and starts with the
/// file's path.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LogError {
    /// A physics message for a recorder created without the physics channels.
    #[error("{}: this log has no physics channels (RecorderOptions::physics)", path.display())]
    NoPhysics {
        /// The log file.
        path: PathBuf,
    },
    /// The operating system refused a read or a write.
    #[error("{}: {source}", path.display())]
    Io {
        /// The log file.
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
    /// The file is no MCAP file, or an MCAP file without quadwalk's channels and metadata.
    #[error("{}: not a quadwalk log: {reason}", path.display())]
    NotQuadwalk {
        /// The log file.
        path: PathBuf,
        /// What is missing or wrong.
        reason: String,
    },
    /// The file ends before the recorder finished it (a crash, a kill, a full disk).
    #[error(
        "{}: truncated at byte {offset} (the recorder did not finish it); \
         LogReader::recover reads it up to its last complete chunk",
        path.display()
    )]
    Truncated {
        /// The log file.
        path: PathBuf,
        /// Where the last complete record ends.
        offset: u64,
    },
    /// A channel or a message does not match the schema this crate reads.
    #[error("{}: {topic}: {detail}", path.display())]
    Schema {
        /// The log file.
        path: PathBuf,
        /// The channel.
        topic: String,
        /// What does not match (for a message, its log time and serde's reason).
        detail: String,
    },
    /// The MCAP structure is damaged (a bad CRC, a chunk that does not decompress).
    #[error("{}: damaged MCAP: {detail}", path.display())]
    Corrupt {
        /// The log file.
        path: PathBuf,
        /// The MCAP library's reason.
        detail: String,
    },
    /// A record call after [`crate::Recorder::finish`].
    #[error("{}: the recorder is already finished", path.display())]
    Finished {
        /// The log file.
        path: PathBuf,
    },
}

impl LogError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> LogError {
        LogError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    /// Maps an MCAP library error: I/O stays I/O, the rest is damage.
    pub(crate) fn mcap(path: &Path, e: mcap::McapError) -> LogError {
        match e {
            mcap::McapError::Io(source) => LogError::io(path, source),
            other => LogError::Corrupt {
                path: path.to_path_buf(),
                detail: other.to_string(),
            },
        }
    }

    pub(crate) fn not_quadwalk(path: &Path, reason: impl Into<String>) -> LogError {
        LogError::NotQuadwalk {
            path: path.to_path_buf(),
            reason: reason.into(),
        }
    }

    pub(crate) fn schema(path: &Path, topic: &str, detail: impl Into<String>) -> LogError {
        LogError::Schema {
            path: path.to_path_buf(),
            topic: topic.to_string(),
            detail: detail.into(),
        }
    }
}
