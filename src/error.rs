//! Error types: one per subsystem, all converting into [`Error`].

use std::path::PathBuf;

/// A scenario or sweep input that cannot be used: names the file, the key and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {}{message}", key_prefix(.key))]
pub struct InputError {
    /// The input file (or `<memory>` for a scenario built in code).
    pub file: String,
    /// The dotted key at fault, e.g. `bridge.span`; empty when the file itself is at fault.
    pub key: String,
    /// What is wrong, with the offending value where there is one.
    pub message: String,
}

fn key_prefix(key: &str) -> String {
    if key.is_empty() {
        String::new()
    } else {
        format!("`{key}`: ")
    }
}

impl InputError {
    /// An error about `key` in `file`.
    pub fn new(file: &str, key: impl Into<String>, message: impl Into<String>) -> Self {
        Self { file: file.to_string(), key: key.into(), message: message.into() }
    }
}

/// A failure of the stage solver on an otherwise valid scenario.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// A linear system of the model was singular (should not happen for valid input).
    #[error("singular {what} matrix")]
    Singular {
        /// Which system.
        what: &'static str,
    },
    /// The eigendecomposition of a contact configuration failed or is too ill-conditioned.
    #[error("eigendecomposition failed for contact set {mask:#b}: {why}")]
    Eigen {
        /// Contact set (bit k set: tire k+1 in contact).
        mask: crate::contact_set::ContactSet,
        /// What went wrong.
        why: String,
    },
    /// A bumped tire never landed before `solver.t_end`.
    #[error("bumped tire of {tire} did not land before t_end = {t_end} s; increase solver.t_end")]
    NoTouchdown {
        /// The tire, e.g. "axle 2" or "axle 2 left".
        tire: String,
        /// The simulated duration, s.
        t_end: f64,
    },
    /// The state left the range in which the model means anything (a tire
    /// deep in the deck, a body turned over, a girder folded): the answer
    /// would be a confident wrong number, so the scenario fails instead.
    #[error("non-physical state at t = {t:.6} s: {what}")]
    NonPhysical {
        /// What went out of range, with the value and the bound.
        what: String,
        /// Time, s.
        t: f64,
    },
    /// The model cannot be built from a validated scenario: an assumption of
    /// the physics does not hold (a mass matrix not positive definite, a
    /// deck whose torsion does not hold its unbent motions, a vehicle
    /// without a parameter its model needs).
    #[error("cannot build the model: {what}")]
    Model {
        /// Which assumption failed, in the domain's words.
        what: String,
    },
    /// More contact events than the solver allows (chattering contact).
    #[error("more than {limit} contact events before t = {time:.6} s (chattering contact)")]
    TooManyEvents {
        /// The event cap.
        limit: usize,
        /// Time reached, s.
        time: f64,
    },
}

/// Any bumpsweep error.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input.
    #[error(transparent)]
    Input(#[from] InputError),
    /// Solver failure.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// File system failure.
    #[error("{}: {source}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Parquet/Arrow writer failure.
    #[error("{}: {message}", .path.display())]
    Output {
        /// The file.
        path: PathBuf,
        /// The cause.
        message: String,
    },
}

/// Result with the crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
