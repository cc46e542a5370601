//! The CLI's errors and their exit codes.
use crate::core::enumerate::EnumerateError;
use crate::core::model::FieldError;
use crate::eval::plots::PlotError;
use std::path::PathBuf;

/// Exit code of bad input: an unreadable, malformed or invalid file (and clap's
/// usage errors, which use the same code).
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code of a failure that is not the input's fault (writing output).
pub const EXIT_FAILURE: u8 = 1;

/// Everything that can go wrong in a command. The message names the file and, for
/// a malformed or invalid file, the JSON path of the field and what is wrong:
/// `bad.json: robots[3].battery: must be in [0, 1], got 1.5`.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// An input file could not be read (missing, unreadable, not UTF-8).
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A scenario file is malformed or invalid.
    #[error("{}: {error}", path.display())]
    Scenario {
        /// The file.
        path: PathBuf,
        /// The bad field.
        error: FieldError,
    },
    /// A front file is malformed or invalid.
    #[error("{}: {error}", path.display())]
    Front {
        /// The file.
        path: PathBuf,
        /// The bad field.
        error: FieldError,
    },
    /// The scenario has too many candidates to enumerate.
    #[error("{}: {source}", path.display())]
    Enumerate {
        /// The scenario file.
        path: PathBuf,
        /// Why.
        source: EnumerateError,
    },
    /// An output file could not be written.
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A map could not be drawn or written.
    #[error("{}: cannot write the map: {source}", path.display())]
    Map {
        /// The file.
        path: PathBuf,
        /// Why.
        source: PlotError,
    },
    /// Standard output could not be written.
    #[error("cannot write to standard output: {0}")]
    Stdout(#[from] std::io::Error),
    /// A result could not be serialized (not expected to happen).
    #[error("cannot serialize the result: {0}")]
    Serialize(#[from] serde_json::Error),
}

impl CliError {
    /// The process exit code: [`EXIT_BAD_INPUT`] for input errors, else
    /// [`EXIT_FAILURE`].
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Read { .. }
            | CliError::Scenario { .. }
            | CliError::Front { .. }
            | CliError::Enumerate { .. } => EXIT_BAD_INPUT,
            CliError::Write { .. }
            | CliError::Map { .. }
            | CliError::Stdout(_)
            | CliError::Serialize(_) => EXIT_FAILURE,
        }
    }
}
