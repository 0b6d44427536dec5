//! Errors of the core and the value formatters their messages use. User input never panics: it
//! becomes a [`CoreError`]. This module sits at the bottom of the crate: it imports nothing of it.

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

/// A float as Python's `repr` writes it (`-1.0`, `0.3`, `1e+300`): messages read the same from
/// the core and from the Python layer.
pub fn fmt_val(v: f64) -> String {
    if v.is_nan() {
        return "nan".into();
    }
    if v.is_infinite() {
        return if v > 0.0 { "inf".into() } else { "-inf".into() };
    }
    let a = v.abs();
    if a != 0.0 && !(1e-4..1e16).contains(&a) {
        let s = format!("{v:e}");
        // Rust writes 1e300 / 1e-5; Python writes 1e+300 / 1e-05.
        if let Some((m, e)) = s.split_once('e') {
            let (sign, digits) = if let Some(d) = e.strip_prefix('-') { ("-", d) } else { ("+", e) };
            let digits = if digits.len() < 2 { format!("0{digits}") } else { digits.to_string() };
            return format!("{m}e{sign}{digits}");
        }
        return s;
    }
    format!("{v:?}")
}

/// A string as Python's `repr` writes it (`'next tuesday'`).
pub fn fmt_str(v: &str) -> String {
    let mut out = String::from("'");
    for c in v.chars() {
        match c {
            '\\' => out.push_str("\\\\"),
            '\'' => out.push_str("\\'"),
            '\n' => out.push_str("\\n"),
            c if c.is_control() => out.push_str(&format!("\\x{:02x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('\'');
    out
}

/// A float with 4 significant digits as Python's `%.4g` writes large and small ones
/// (`1e+10`, `2e+09`, `0.0005`).
pub fn fmt_g4(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return fmt_val(v);
    }
    let e = v.abs().log10().floor() as i32;
    if (-5..4).contains(&e) {
        let s = format!("{:.*}", (3 - e).max(0) as usize, v);
        let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
        return s;
    }
    let m = v / 10f64.powi(e);
    let ms = format!("{m:.3}");
    let ms = ms.trim_end_matches('0').trim_end_matches('.');
    format!("{ms}e{}{:02}", if e < 0 { '-' } else { '+' }, e.abs())
}

/// A bound as the schema prints it (`0`, `0.5`, `180`).
pub fn fmt_num(v: f64) -> String {
    if v == v.trunc() && v.abs() < 1e15 {
        format!("{}", v as i64)
    } else {
        fmt_val(v)
    }
}
