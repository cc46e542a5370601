//! Why the node cannot start: each failure of its set-up, saying what failed.
use crate::app::journal::JournalError;

/// A start-up failure (the node exits with it).
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    /// The journal in `state_dir` cannot be opened or its writer started.
    #[error("parameter 'state_dir': {0}")]
    Journal(#[from] JournalError),
    /// The middleware refused something: what was being done, and why.
    #[error("cannot {doing}: {reason}")]
    Middleware {
        /// "create topic /a/b", "subscribe to /a/b", "create the node", ...
        doing: String,
        /// The middleware's error.
        reason: String,
    },
    /// A topic, service or node name that is not a valid ROS name.
    #[error("bad {kind} name {name}: {reason}")]
    Name {
        /// "topic", "service" or "node".
        kind: &'static str,
        /// The name.
        name: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A thread of the node could not be started.
    #[error("cannot start {name}: {source}")]
    Thread {
        /// Which ("the publishing thread", "solver thread 2").
        name: String,
        /// The system's error.
        source: std::io::Error,
    },
}

impl StartError {
    /// A middleware failure while `doing`.
    pub fn middleware(
        doing: impl Into<String>,
    ) -> impl FnOnce(&dyn std::fmt::Display) -> StartError {
        let doing = doing.into();
        move |e| StartError::Middleware {
            doing,
            reason: e.to_string(),
        }
    }

    /// A bad name of `kind`.
    pub fn name(kind: &'static str, name: &str, reason: &dyn std::fmt::Display) -> StartError {
        StartError::Name {
            kind,
            name: name.to_string(),
            reason: reason.to_string(),
        }
    }
}
