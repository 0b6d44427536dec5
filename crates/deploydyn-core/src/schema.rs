//! The scenario schema: every key of the TOML contract with its type, unit, default, bounds or
//! choices and a one-line description. It is the single source of the per-key rules: validation
//! ([`crate::scenario`]) reads the bounds from here, and the Python package builds its key table,
//! `deploydyn config show`, the README reference table and the JSON Schema from [`schema_json`].
//!
//! Paths: top-level keys are `table.key`; keys of the `[[bodies]]` array of tables are written
//! `bodies.*.key` (in messages `*` is the body's name) with the kinds they apply to, and law keys
//! `bodies.*.law.key`.

use crate::error::CoreError;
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
}

const fn k(path: &'static str, ty: KeyType, unit: &'static str, doc: &'static str) -> KeyDoc {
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
    }
}

impl KeyDoc {
    const fn gt(mut self, v: f64) -> Self {
        self.gt = Some(v);
        self
    }
    const fn ge(mut self, v: f64) -> Self {
        self.ge = Some(v);
        self
    }
    const fn le(mut self, v: f64) -> Self {
        self.le = Some(v);
        self
    }
    const fn lt(mut self, v: f64) -> Self {
        self.lt = Some(v);
        self
    }
    const fn choices(mut self, c: &'static [&'static str]) -> Self {
        self.choices = c;
        self
    }
    const fn extra(mut self, e: &'static str) -> Self {
        self.extra = e;
        self
    }
    const fn kinds(mut self, kinds: &'static [&'static str]) -> Self {
        self.kinds = kinds;
        self
    }
    const fn req(mut self) -> Self {
        self.required = true;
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

use KeyType::*;

const RING: &[&str] = &["ring"];
const TAPE: &[&str] = &["ring", "boom"];
const BOOM: &[&str] = &["boom"];
const RIGID: &[&str] = &["hinge", "slide"];
const MASSIVE: &[&str] = &["hinge", "slide", "table"];
const HINGE: &[&str] = &["hinge"];
const SLIDE: &[&str] = &["slide"];
const TABLE: &[&str] = &["table"];
const MOVING: &[&str] = &["ring", "boom", "hinge", "slide"];

/// Closed set of ramp shapes of the `[deployment]` shorthand.
pub const RAMP_SHAPES: &[&str] = &["septic", "cycloidal"];
/// Closed set of law shapes of `[[bodies]]`.
pub const LAW_SHAPES: &[&str] = &["septic", "cycloidal", "table", "spline"];
/// Body kinds.
pub const BODY_KINDS: &[&str] = &["ring", "boom", "hinge", "slide", "table"];
/// Body axes for `output.zenith_axis`.
pub const AXES: &[&str] = &["+x", "-x", "+y", "-y", "+z", "-z"];

/// Largest mass, length and inertia accepted anywhere (physically absurd beyond; keeps every
/// product of them finite in double precision).
pub const MAX_MASS_KG: f64 = 1e9;
/// Smallest mass [kg] of the carrier or a rigid body (a microgram: below it the aggregation
/// about C and every writer still work, but nothing of that size deploys anything).
pub const MIN_MASS_KG: f64 = 1e-6;
/// Largest length [m] of any position or size.
pub const MAX_LENGTH_M: f64 = 1e5;

/// Every key of the scenario contract, in the order of `config show`.
pub const KEYS: &[KeyDoc] = &[
    k("spacecraft.mass_kg", Float, "kg", "carrier mass (bus + drum, without tape)").ge(MIN_MASS_KG).le(MAX_MASS_KG),
    k("spacecraft.inertia_kgm2", Inertia, "kg m^2", "carrier inertia about C1: principal moments or a 3x3 tensor"),
    k("spacecraft.name", Str, "", "object name written to outputs (CCSDS OBJECT_NAME)")
        .extra("non-empty printable ASCII"),
    k("spacecraft.id", Str, "", "object identifier written to outputs (CCSDS OBJECT_ID)")
        .extra("non-empty printable ASCII"),
    k("antenna.tape_linear_density_kg_m", Float, "kg/m", "tape mass per length").gt(0.0).le(1e3),
    k("antenna.tape_thickness_m", Float, "m", "tape thickness").gt(0.0).extra("< antenna.drum_core_radius_m"),
    k("antenna.tape_width_m", Float, "m", "tape width (drum length)").gt(0.0).le(MAX_LENGTH_M),
    k("antenna.ring_radius_m", Float, "m", "radius of the deployed ring")
        .gt(0.0)
        .le(MAX_LENGTH_M)
        .extra("> the drum's outer winding radius at start"),
    k("antenna.drum_core_radius_m", Float, "m", "radius of the empty drum core").gt(0.0).le(MAX_LENGTH_M),
    k("antenna.drum_inertia_kgm2", Float, "kg m^2", "drum's own moment about its axis (feeds its spin momentum only)")
        .ge(0.0)
        .le(1e12),
    k("antenna.drum_center_m", Vec3, "m", "drum centre D in B axes (drum axis along y)"),
    k("deployment.start_s", Float, "s", "start time of the unwinding").ge(0.0),
    k("deployment.duration_s", Float, "s", "duration of the unwinding").gt(0.0),
    k("deployment.ramp_s", Float, "s", "opening and closing ramp time").gt(0.0).extra("<= deployment.duration_s/2"),
    k("deployment.ramp_shape", Enum, "", "ramp law of the drum speed").choices(RAMP_SHAPES),
    k("orbit.altitude_m", Float, "m", "altitude of the circular orbit").gt(0.0).le(1e9),
    k("orbit.inclination_deg", Float, "deg", "orbit inclination").ge(0.0).le(180.0),
    k("orbit.raan_deg", Float, "deg", "right ascension of the ascending node"),
    k("orbit.arg_latitude_deg", Float, "deg", "argument of latitude at t = 0"),
    k("initial.krylov_angles_deg", Vec3, "deg", "roll, pitch, yaw of B relative to O"),
    k("initial.rate_rel_orbital_rad_s", Vec3, "rad/s", "omega minus the orbital rate, B axes"),
    k("simulation.t_end_s", Float, "s", "end time (output from 0 to t_end_s inclusive)").gt(0.0).le(1e10),
    k("simulation.method", Enum, "", "integrator").choices(&["rk4", "dop853"]),
    k("simulation.step_s", Float, "s", "RK4 step; initial step for DOP853")
        .gt(0.0)
        .extra("<= simulation.output_step_s, >= 1e-12 x t_end_s"),
    k("simulation.rtol", Float, "", "DOP853 relative tolerance").gt(0.0).le(1.0),
    k("simulation.atol", Float, "", "DOP853 absolute tolerance").gt(0.0),
    k("simulation.output_step_s", Float, "s", "output sampling interval")
        .gt(0.0)
        .extra("<= simulation.t_end_s, dividing it"),
    k("simulation.max_step_s", Float, "s", "DOP853 maximum step").gt(0.0).extra(">= 1e-12 x t_end_s"),
    k("simulation.norm_gain_per_s", Float, "1/s", "quaternion norm-correction gain k")
        .ge(0.0)
        .extra("norm_gain_per_s*step_s < 2 for rk4"),
    k("simulation.epoch_utc", Epoch, "UTC", "epoch of t = 0 (metadata)"),
    k(
        "simulation.accuracy_rel_threshold",
        Float,
        "",
        "max momentum-balance error relative to max(|Kr|, |KN|, impulse) above which a run is flagged inaccurate",
    )
    .gt(0.0),
    k("torque.constant_body_nm", Vec3, "N m", "constant external torque about C, B axes"),
    k("torque.gravity_gradient", Bool, "", "gravity-gradient torque of the circular orbit, from Theta^C(t)"),
    k("output.zenith_axis", Enum, "", "body axis whose angle to the local zenith is reported").choices(AXES),
    k("output.capture_deg", Float, "deg", "zenith angle below which the last orbit counts as captured")
        .gt(0.0)
        .lt(90.0),
    k(
        "output.target_krylov_deg",
        Vec3,
        "deg",
        "wanted attitude relative to O (roll, pitch, yaw); gives final_attitude_error_deg",
    ),
    k("output.target_at", Enum, "", "when the attitude error is taken").choices(&["t_end", "deployment_end"]),
    k("bodies.*.name", Name, "", "unique body name, used in column names and key paths").kinds(BODY_KINDS).req(),
    k("bodies.*.kind", Enum, "", "kind of carried body").choices(BODY_KINDS).kinds(BODY_KINDS).req(),
    k("bodies.*.tape_linear_density_kg_m", Float, "kg/m", "tape mass per length").gt(0.0).le(1e3).kinds(TAPE).req(),
    k("bodies.*.tape_thickness_m", Float, "m", "tape thickness")
        .gt(0.0)
        .extra("< drum_core_radius_m")
        .kinds(TAPE)
        .req(),
    k("bodies.*.tape_width_m", Float, "m", "tape width (drum length)").gt(0.0).le(MAX_LENGTH_M).kinds(TAPE).req(),
    k("bodies.*.ring_radius_m", Float, "m", "radius of the deployed ring")
        .gt(0.0)
        .le(MAX_LENGTH_M)
        .extra("> the drum's outer winding radius at start")
        .kinds(RING)
        .req(),
    k("bodies.*.drum_core_radius_m", Float, "m", "radius of the empty drum core")
        .gt(0.0)
        .le(MAX_LENGTH_M)
        .kinds(TAPE)
        .req(),
    k("bodies.*.drum_inertia_kgm2", Float, "kg m^2", "drum's own moment about its axis (spin momentum only)")
        .ge(0.0)
        .le(1e12)
        .kinds(TAPE)
        .req(),
    k("bodies.*.drum_center_m", Vec3, "m", "drum centre D in B axes").kinds(TAPE).req(),
    k("bodies.*.drum_axis", Vec3, "", "drum axis a, unit vector in B (normalised on input; default [0, 1, 0])")
        .kinds(BOOM),
    k("bodies.*.boom_direction", Vec3, "", "boom direction d, unit vector in B, perpendicular to drum_axis")
        .kinds(BOOM)
        .req(),
    k("bodies.*.length_m", Float, "m", "deployed boom length").gt(0.0).le(MAX_LENGTH_M).kinds(BOOM).req(),
    k("bodies.*.tip_mass_kg", Float, "kg", "mass at the boom tip (default 0)").ge(0.0).le(MAX_MASS_KG).kinds(BOOM),
    k("bodies.*.mass_kg", Float, "kg", "body mass").ge(MIN_MASS_KG).le(MAX_MASS_KG).kinds(MASSIVE).req(),
    k("bodies.*.inertia_kgm2", Inertia, "kg m^2", "inertia about the body's own centre of mass, B axes, stowed pose")
        .kinds(RIGID)
        .req(),
    k("bodies.*.cm_m", Vec3, "m", "the body's centre of mass in B (about C1), stowed pose").kinds(RIGID).req(),
    k("bodies.*.hinge_point_m", Vec3, "m", "a point of the hinge line in B").kinds(HINGE).req(),
    k("bodies.*.hinge_axis", Vec3, "", "hinge axis, unit vector in B (normalised on input, zero rejected)")
        .kinds(HINGE)
        .req(),
    k("bodies.*.angle_deg", Float, "deg", "total rotation stowed -> deployed, right-handed about hinge_axis")
        .ge(-3600.0)
        .le(3600.0)
        .kinds(HINGE)
        .req(),
    k("bodies.*.direction", Vec3, "", "slide direction, unit vector in B (normalised on input)").kinds(SLIDE).req(),
    k("bodies.*.distance_m", Float, "m", "total travel along direction")
        .ge(-MAX_LENGTH_M)
        .le(MAX_LENGTH_M)
        .kinds(SLIDE)
        .req(),
    k("bodies.*.size_m", Vec2, "m", "panel or box size, for drawing only").kinds(RIGID),
    k("bodies.*.file", Path, "", "CSV of mass properties about C1: t_s,Sx_kgm,...,Jxx_kgm2,...,Krx_kgm2_s,...")
        .kinds(TABLE)
        .req(),
    k("bodies.*.law.start_s", Float, "s", "start time of the programme (default 0)").ge(0.0).kinds(MOVING),
    k("bodies.*.law.duration_s", Float, "s", "duration (septic, cycloidal, spline)").gt(0.0).kinds(MOVING),
    k("bodies.*.law.ramp_s", Float, "s", "ramp time (septic, cycloidal)")
        .gt(0.0)
        .extra("<= duration_s/2")
        .kinds(MOVING),
    k("bodies.*.law.shape", Enum, "", "programme shape (default septic)").choices(LAW_SHAPES).kinds(MOVING),
    k(
        "bodies.*.law.file",
        Path,
        "",
        "shape = table: CSV t_s,progress[,progress_rate_1_s,progress_accel_1_s2], t_s from start_s",
    )
    .kinds(MOVING),
    k("bodies.*.law.knots", FloatList, "", "shape = spline: n >= 2 interior relative speeds").ge(0.0).kinds(MOVING),
];

/// The schema entry of a path (`bodies.<name>.x` is looked up as `bodies.*.x`).
pub fn key(path: &str) -> Option<&'static KeyDoc> {
    KEYS.iter().find(|k| k.path == path)
}

/// Check a float key by its schema path; `shown` is the path printed in a message.
pub fn check(schema_path: &str, shown: &str, v: f64) -> Result<f64, CoreError> {
    match key(schema_path) {
        Some(k) => k.check_f64(shown, v),
        None => Err(CoreError::config(shown, fmt_val(v), "is not a key of the schema", "a documented key")),
    }
}

/// The allowed text of a schema path.
pub fn allowed(schema_path: &str) -> String {
    key(schema_path).map(|k| k.allowed()).unwrap_or_default()
}

/// The schema as JSON: a list of key objects with `path, kinds, type, unit, required, gt, ge, lt,
/// le, choices, extra, doc, allowed, default` (defaults of top-level keys from the paper
/// scenario, of body keys where the contract gives one).
pub fn schema_json() -> String {
    let paper: serde_json::Value = serde_json::from_str(&crate::ScenarioSpec::paper().to_json()).unwrap_or_default();
    let list: Vec<serde_json::Value> = KEYS
        .iter()
        .map(|kd| {
            let mut v = serde_json::to_value(kd).unwrap_or_default();
            let default = if kd.path.starts_with("bodies.") {
                match kd.path {
                    "bodies.*.drum_axis" => serde_json::json!([0.0, 1.0, 0.0]),
                    "bodies.*.tip_mass_kg" => serde_json::json!(0.0),
                    "bodies.*.law.start_s" => serde_json::json!(0.0),
                    "bodies.*.law.shape" => serde_json::json!("septic"),
                    _ => serde_json::Value::Null,
                }
            } else {
                let mut cur = &paper;
                for part in kd.path.split('.') {
                    cur = cur.get(part).unwrap_or(&serde_json::Value::Null);
                }
                match (kd.path, cur) {
                    ("torque.gravity_gradient", serde_json::Value::Null) => serde_json::json!(false),
                    _ => cur.clone(),
                }
            };
            if let Some(o) = v.as_object_mut() {
                o.insert("allowed".into(), serde_json::Value::String(kd.allowed()));
                o.insert("default".into(), default);
            }
            v
        })
        .collect();
    serde_json::to_string_pretty(&list).unwrap_or_else(|_| "[]".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn python_style_numbers() {
        assert_eq!(fmt_val(-1.0), "-1.0");
        assert_eq!(fmt_val(0.3), "0.3");
        assert_eq!(fmt_val(1e300), "1e+300");
        assert_eq!(fmt_val(1e-5), "1e-05");
        assert_eq!(fmt_num(0.0), "0");
        assert_eq!(fmt_num(0.5), "0.5");
        assert_eq!(fmt_g4(1e10), "1e+10");
        assert_eq!(fmt_g4(2e9), "2e+09");
        assert_eq!(fmt_g4(0.0005), "0.0005");
        assert_eq!(fmt_g4(12345.0), "1.234e+04");
        assert_eq!(fmt_str("next tuesday"), "'next tuesday'");
    }

    #[test]
    fn bounds_come_from_the_table() {
        let e = check("spacecraft.mass_kg", "spacecraft.mass_kg", -1.0).unwrap_err().to_string();
        assert_eq!(
            e,
            "spacecraft.mass_kg: -1.0 must be >= 1e-06; allowed: a finite number >= 1e-06 and <= 1000000000 [kg]"
        );
        assert!(check("orbit.inclination_deg", "orbit.inclination_deg", 181.0).is_err());
        let paths: std::collections::HashSet<_> = KEYS.iter().map(|k| k.path).collect();
        assert_eq!(paths.len(), KEYS.len(), "duplicate schema paths");
        assert!(schema_json().contains("\"bodies.*.angle_deg\""));
    }
}
