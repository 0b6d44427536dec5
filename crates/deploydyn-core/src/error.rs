//! Errors of the core. User input never panics: it becomes a [`CoreError`].

/// Every way the core can refuse input or stop a run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CoreError {
    /// A scenario value is missing, of the wrong type, non-finite or out of range.
    /// `key` is the dotted key path (`antenna.tape_thickness_m`).
    #[error("{key}: {value} {problem}; allowed: {allowed}")]
    Config {
        /// Dotted key path.
        key: String,
        /// The offending value as text.
        value: String,
        /// What is wrong with it.
        problem: String,
        /// What would be accepted.
        allowed: String,
    },
    /// The scenario text could not be parsed.
    #[error("scenario: {0}")]
    Parse(String),
    /// The system inertia tensor about C is not positive definite (or not finite) at `t_s`.
    #[error("system inertia tensor is not positive definite (or not finite) at t = {t_s} s")]
    SingularInertia {
        /// Time of the failure [s].
        t_s: f64,
    },
    /// The run was cancelled (an interrupt from the caller).
    #[error("cancelled")]
    Cancelled,
    /// A non-finite mass property or state was met at `t_s`.
    #[error("non-finite {what} at t = {t_s} s")]
    NonFinite {
        /// What became non-finite.
        what: &'static str,
        /// Time [s].
        t_s: f64,
    },
}

impl CoreError {
    /// Shorthand for a [`CoreError::Config`].
    pub fn config(
        key: impl Into<String>,
        value: impl std::fmt::Display,
        problem: impl Into<String>,
        allowed: impl Into<String>,
    ) -> Self {
        CoreError::Config {
            key: key.into(),
            value: value.to_string(),
            problem: problem.into(),
            allowed: allowed.into(),
        }
    }
}
