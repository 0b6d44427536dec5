//! Key paths for the checks of a carried body: every rule of a kind reports the key the user
//! wrote (`bodies.<name>.<key>`, or `antenna.<key>` / `deployment.<key>` for the shorthand) with
//! the bounds and the "allowed" text of that key's schema row.

use crate::error::{fmt_val, CoreError};
use crate::keys::{KeyDoc, MAX_LENGTH_M};
use nalgebra::Vector3;

/// How the body was written in the scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Form {
    /// A `[[bodies]]` entry: keys `bodies.<name>.<key>`.
    Body,
    /// The `[antenna]` + `[deployment]` shorthand of the ring named `antenna`.
    Shorthand,
}

/// The naming context of one body's checks: its name, how it was written, and the schema rows
/// of its kind (the kind's own groups of [`KeyDoc`]s).
#[derive(Debug, Clone, Copy)]
pub struct Ctx<'a> {
    /// The body's name.
    pub name: &'a str,
    form: Form,
    keys: &'static [&'static [KeyDoc]],
}

impl<'a> Ctx<'a> {
    /// A `[[bodies]]` entry named `name` whose kind's rows are `keys`.
    pub fn body(name: &'a str, keys: &'static [&'static [KeyDoc]]) -> Self {
        Ctx { name, form: Form::Body, keys }
    }

    /// The `[antenna]` + `[deployment]` shorthand (rows `antenna.*`, `deployment.*`).
    pub fn shorthand(keys: &'static [&'static [KeyDoc]]) -> Self {
        Ctx { name: "antenna", form: Form::Shorthand, keys }
    }

    /// The key as a message shows it: `bodies.<name>.<key>` (or the shorthand's path).
    pub fn shown(&self, key: &str) -> String {
        match self.form {
            Form::Body => format!("bodies.{}.{key}", self.name),
            Form::Shorthand => shorthand_path(key),
        }
    }

    /// The key as a message names a sibling key: `law.duration_s` (or the shorthand's path).
    pub fn rel(&self, key: &str) -> String {
        match self.form {
            Form::Body => key.to_string(),
            Form::Shorthand => shorthand_path(key),
        }
    }

    fn schema_path(&self, key: &str) -> String {
        match self.form {
            Form::Body => format!("bodies.*.{key}"),
            Form::Shorthand => shorthand_path(key),
        }
    }

    /// The schema row of `key` among the kind's rows.
    pub fn row(&self, key: &str) -> Option<&'static KeyDoc> {
        let path = self.schema_path(key);
        self.keys.iter().flat_map(|g| g.iter()).find(|r| r.path == path)
    }

    /// The "allowed" text of `key`'s row ("" when the kind has no such row).
    pub fn allowed(&self, key: &str) -> String {
        self.row(key).map(|r| r.allowed()).unwrap_or_default()
    }

    /// Check a float against its row's bounds.
    pub fn f(&self, key: &str, v: f64) -> Result<f64, CoreError> {
        match self.row(key) {
            Some(r) => r.check_f64(&self.shown(key), v),
            None => {
                Err(CoreError::config(self.shown(key), fmt_val(v), "is not a key of the schema", "a documented key"))
            }
        }
    }

    /// Check a position or size: finite components within [`MAX_LENGTH_M`].
    pub fn vec(&self, key: &str, v: &[f64]) -> Result<(), CoreError> {
        for (i, x) in v.iter().enumerate() {
            if !x.is_finite() {
                return Err(CoreError::config(
                    format!("{}[{i}]", self.shown(key)),
                    fmt_val(*x),
                    "is not finite",
                    self.allowed(key),
                ));
            }
            if x.abs() > MAX_LENGTH_M {
                // The shorthand's messages print the limit as a float (as 0.1 did).
                let limit = match self.form {
                    Form::Body => format!("{MAX_LENGTH_M}"),
                    Form::Shorthand => fmt_val(MAX_LENGTH_M),
                };
                return Err(CoreError::config(
                    format!("{}[{i}]", self.shown(key)),
                    fmt_val(*x),
                    format!("exceeds {limit} in magnitude"),
                    format!("|value| <= {limit}"),
                ));
            }
        }
        Ok(())
    }

    /// Check a direction: finite, non-zero; returned normalised.
    pub fn unit(&self, key: &str, v: &[f64; 3]) -> Result<Vector3<f64>, CoreError> {
        self.vec(key, v)?;
        let u = Vector3::from(*v);
        let n = u.norm();
        if !(n > 1e-12) {
            return Err(CoreError::config(
                self.shown(key),
                format!("{v:?}"),
                "has zero length",
                "a non-zero vector (normalised on input)",
            ));
        }
        Ok(u / n)
    }

    /// A configuration error at `key`.
    pub fn err(
        &self,
        key: &str,
        value: impl std::fmt::Display,
        problem: impl Into<String>,
        allowed: impl Into<String>,
    ) -> CoreError {
        CoreError::config(self.shown(key), value, problem, allowed)
    }
}

/// The shorthand's path of a ring key: the law keys are `[deployment]`'s, the rest `[antenna]`'s.
fn shorthand_path(key: &str) -> String {
    match key {
        "law.start_s" => "deployment.start_s".into(),
        "law.duration_s" => "deployment.duration_s".into(),
        "law.ramp_s" => "deployment.ramp_s".into(),
        "law.shape" => "deployment.ramp_shape".into(),
        "law" => "deployment".into(),
        k => format!("antenna.{k}"),
    }
}
