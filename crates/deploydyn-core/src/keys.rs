//! The key documentation type of the scenario contract: one [`KeyDoc`] per key with its type,
//! unit, bounds or choices, default and a one-line description. The rows themselves live with
//! what they describe: top-level keys in [`crate::schema`], body keys in each kind's file under
//! [`crate::mass::kinds`] (shared groups in [`crate::mass::tape`], [`crate::mass::rigid`] and
//! [`crate::mass::law`]); [`crate::schema`] assembles the table.

use crate::error::{fmt_num, fmt_val, CoreError};
use serde::Serialize;

/// Type of a key's value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum KeyType {
    /// A finite float.
    Float,
    /// true / false.
    Bool,
    /// Any string.
    Str,
    /// A name: `[A-Za-z0-9_]+`.
    Name,
    /// One string of a closed set (`choices`).
    Enum,
    /// ISO 8601 date-time string.
    Epoch,
    /// Three finite floats.
    Vec3,
    /// Two finite floats.
    Vec2,
    /// Three principal moments or a symmetric 3×3 tensor.
    Inertia,
    /// A list of finite floats.
    FloatList,
    /// A file path (relative paths resolve against the scenario file).
    Path,
}

/// One key of the contract.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct KeyDoc {
    /// Dotted path (`antenna.ring_radius_m`, `bodies.*.angle_deg`).
    pub path: &'static str,
    /// Body kinds the key applies to (empty: not a body key).
    pub kinds: &'static [&'static str],
    /// Value type.
    #[serde(rename = "type")]
    pub ty: KeyType,
    /// Unit ("" when dimensionless).
    pub unit: &'static str,
    /// True when the key must be given (body keys without a default).
    pub required: bool,
    /// Value must be > gt.
    pub gt: Option<f64>,
    /// Value must be >= ge.
    pub ge: Option<f64>,
    /// Value must be < lt.
    pub lt: Option<f64>,
    /// Value must be <= le.
    pub le: Option<f64>,
    /// Allowed strings of an enum.
    pub choices: &'static [&'static str],
    /// Cross-key condition, in words (checked in [`crate::scenario`]).
    pub extra: &'static str,
    /// One-line description.
    pub doc: &'static str,
    /// The default of a body key that may be left out (top-level defaults come from the paper
    /// scenario, [`crate::scenario::schema_json`]).
    #[serde(skip)]
    pub default: Option<DefaultValue>,
}

/// A default value in a schema row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DefaultValue {
    /// A number.
    Float(f64),
    /// Three numbers.
    Vec3([f64; 3]),
    /// A string (an enum choice).
    Str(&'static str),
}

impl DefaultValue {
    /// As JSON.
    pub fn to_json(self) -> serde_json::Value {
        match self {
            DefaultValue::Float(v) => serde_json::json!(v),
            DefaultValue::Vec3(v) => serde_json::json!(v),
            DefaultValue::Str(v) => serde_json::json!(v),
        }
    }
}

/// A row: path, type, unit, one-line description; the builders below add the rest.
pub const fn k(path: &'static str, ty: KeyType, unit: &'static str, doc: &'static str) -> KeyDoc {
    KeyDoc {
        path,
        kinds: &[],
        ty,
        unit,
        required: false,
        gt: None,
        ge: None,
        lt: None,
        le: None,
        choices: &[],
        extra: "",
        doc,
        default: None,
    }
}

impl KeyDoc {
    /// Value must be > v.
    pub const fn gt(mut self, v: f64) -> Self {
        self.gt = Some(v);
        self
    }
    /// Value must be >= v.
    pub const fn ge(mut self, v: f64) -> Self {
        self.ge = Some(v);
        self
    }
    /// Value must be <= v.
    pub const fn le(mut self, v: f64) -> Self {
        self.le = Some(v);
        self
    }
    /// Value must be < v.
    pub const fn lt(mut self, v: f64) -> Self {
        self.lt = Some(v);
        self
    }
    /// The allowed strings of an enum.
    pub const fn choices(mut self, c: &'static [&'static str]) -> Self {
        self.choices = c;
        self
    }
    /// A cross-key condition, in words.
    pub const fn extra(mut self, e: &'static str) -> Self {
        self.extra = e;
        self
    }
    /// The key must be given.
    pub const fn req(mut self) -> Self {
        self.required = true;
        self
    }
    /// The default of an optional body key.
    pub const fn default(mut self, v: DefaultValue) -> Self {
        self.default = Some(v);
        self
    }

    /// The bounds in words (`> 0 and <= 180`), "" when unbounded.
    pub fn range_text(&self) -> String {
        let mut bits = vec![];
        if let Some(v) = self.gt {
            bits.push(format!("> {}", fmt_num(v)));
        }
        if let Some(v) = self.ge {
            bits.push(format!(">= {}", fmt_num(v)));
        }
        if let Some(v) = self.lt {
            bits.push(format!("< {}", fmt_num(v)));
        }
        if let Some(v) = self.le {
            bits.push(format!("<= {}", fmt_num(v)));
        }
        bits.join(" and ")
    }

    /// What is allowed, in words, for error messages.
    pub fn allowed(&self) -> String {
        let unit = if self.unit.is_empty() { String::new() } else { format!(" [{}]", self.unit) };
        let mut text = match self.ty {
            KeyType::Float => {
                let r = self.range_text();
                format!("a finite number{}{unit}", if r.is_empty() { String::new() } else { format!(" {r}") })
            }
            KeyType::Vec3 => format!("an array of 3 finite numbers{unit}"),
            KeyType::Vec2 => format!("an array of 2 finite numbers{unit}"),
            KeyType::FloatList => {
                let r = self.range_text();
                format!("an array of finite numbers{}{unit}", if r.is_empty() { String::new() } else { format!(" {r}") })
            }
            KeyType::Inertia => format!(
                "3 principal moments > 0 satisfying the triangle inequalities, or a symmetric positive-definite 3x3 nested list{unit}"
            ),
            KeyType::Enum => self.choices.iter().map(|c| format!("\"{c}\"")).collect::<Vec<_>>().join(" | "),
            KeyType::Epoch => {
                "an ISO 8601 UTC date-time from 1957 to 2500, e.g. \"2026-01-01T00:00:00\" (no offset, Z or +00:00)".into()
            }
            KeyType::Bool => "true | false".into(),
            KeyType::Name => "a name of letters, digits and _ (1 to 64 characters)".into(),
            KeyType::Path => "a path to a CSV file".into(),
            KeyType::Str => "a string".into(),
        };
        if !self.extra.is_empty() {
            text.push_str(", ");
            text.push_str(self.extra);
        }
        text
    }

    /// Check a float against the bounds; `shown` is the key path for the message.
    pub fn check_f64(&self, shown: &str, v: f64) -> Result<f64, CoreError> {
        let bad = |problem: String| Err(CoreError::config(shown, fmt_val(v), problem, self.allowed()));
        if !v.is_finite() {
            return bad("is not finite".into());
        }
        if let Some(b) = self.gt {
            if !(v > b) {
                return bad(format!("must be > {}", fmt_num(b)));
            }
        }
        if let Some(b) = self.ge {
            if !(v >= b) {
                return bad(format!("must be >= {}", fmt_num(b)));
            }
        }
        if let Some(b) = self.lt {
            if !(v < b) {
                return bad(format!("must be < {}", fmt_num(b)));
            }
        }
        if let Some(b) = self.le {
            if !(v <= b) {
                return bad(format!("must be <= {}", fmt_num(b)));
            }
        }
        Ok(v)
    }
}

/// Largest mass, length and inertia accepted anywhere (physically absurd beyond; keeps every
/// product of them finite in double precision).
pub const MAX_MASS_KG: f64 = 1e9;
/// Smallest mass [kg] of the carrier or a rigid body (a microgram: below it the aggregation
/// about C and every writer still work, but nothing of that size deploys anything).
pub const MIN_MASS_KG: f64 = 1e-6;
/// Largest length [m] of any position or size.
pub const MAX_LENGTH_M: f64 = 1e5;
