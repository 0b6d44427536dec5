//! `[[bodies]]`: the scenario description of the carried bodies, their validation (bounds from
//! [`crate::schema`], cross-key rules here) and their construction into providers.

use crate::error::CoreError;
use crate::mass::bodies::{Body, NamedBody};
use crate::mass::boom::{TapeBoom, TapeBoomParams};
use crate::mass::hinge::{Hinge, RigidBody};
use crate::mass::law::{Law, RampLaw, RampShape, SplineLaw, TableLaw};
use crate::mass::ring::{DeploymentTiming, RingAntenna, RingAntennaParams};
use crate::mass::slide::Slide;
use crate::mass::table::TableBody;
use crate::scenario::InertiaSpec;
use crate::schema::{self, fmt_val};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Shape of a body's programme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LawShape {
    /// Three-phase law with septic ramps.
    #[default]
    Septic,
    /// Three-phase law with cycloidal ramps.
    Cycloidal,
    /// Progress from a CSV table.
    Table,
    /// Progress speed as a smooth curve through `knots`.
    Spline,
}

/// `[bodies.law]`: the programme, progress p(t) from 0 to 1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LawSpec {
    /// Start [s] (table: the time origin of the table's `t_s`).
    #[serde(default)]
    pub start_s: f64,
    /// Duration [s] (septic, cycloidal, spline).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    /// Ramp time [s] (septic, cycloidal).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ramp_s: Option<f64>,
    /// Shape.
    #[serde(default)]
    pub shape: LawShape,
    /// CSV file (table).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// Interior relative speeds (spline).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub knots: Option<Vec<f64>>,
}

/// `kind = "ring"`: the paper's ring antenna (drum axis along y).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RingBodySpec {
    pub name: String,
    pub tape_linear_density_kg_m: f64,
    pub tape_thickness_m: f64,
    pub tape_width_m: f64,
    pub ring_radius_m: f64,
    pub drum_core_radius_m: f64,
    pub drum_inertia_kgm2: f64,
    pub drum_center_m: [f64; 3],
    pub law: LawSpec,
}

/// `kind = "boom"`: a tape drum feeding a straight boom.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct BoomBodySpec {
    pub name: String,
    pub tape_linear_density_kg_m: f64,
    pub tape_thickness_m: f64,
    pub tape_width_m: f64,
    pub drum_core_radius_m: f64,
    pub drum_inertia_kgm2: f64,
    pub drum_center_m: [f64; 3],
    #[serde(default = "default_drum_axis")]
    pub drum_axis: [f64; 3],
    pub boom_direction: [f64; 3],
    pub length_m: f64,
    #[serde(default)]
    pub tip_mass_kg: f64,
    pub law: LawSpec,
}

fn default_drum_axis() -> [f64; 3] {
    [0.0, 1.0, 0.0]
}

/// `kind = "hinge"`: a rigid body turned about a hinge line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct HingeBodySpec {
    pub name: String,
    pub mass_kg: f64,
    pub inertia_kgm2: InertiaSpec,
    pub cm_m: [f64; 3],
    pub hinge_point_m: [f64; 3],
    pub hinge_axis: [f64; 3],
    pub angle_deg: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size_m: Option<[f64; 2]>,
    pub law: LawSpec,
}

/// `kind = "slide"`: a rigid body translated along a line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct SlideBodySpec {
    pub name: String,
    pub mass_kg: f64,
    pub inertia_kgm2: InertiaSpec,
    pub cm_m: [f64; 3],
    pub direction: [f64; 3],
    pub distance_m: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size_m: Option<[f64; 2]>,
    pub law: LawSpec,
}

/// `kind = "table"`: mass properties about C1 from a CSV table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct TableBodySpec {
    pub name: String,
    pub mass_kg: f64,
    pub file: String,
}

/// One `[[bodies]]` entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
#[allow(missing_docs)]
pub enum BodySpec {
    Ring(RingBodySpec),
    Boom(BoomBodySpec),
    Hinge(HingeBodySpec),
    Slide(SlideBodySpec),
    Table(TableBodySpec),
}

/// Checks with messages naming `bodies.<name>.<key>`.
pub(crate) struct Ctx<'a> {
    pub name: &'a str,
}

impl Ctx<'_> {
    fn shown(&self, key: &str) -> String {
        format!("bodies.{}.{key}", self.name)
    }
    pub(crate) fn f(&self, key: &str, v: f64) -> Result<f64, CoreError> {
        schema::check(&format!("bodies.*.{key}"), &self.shown(key), v)
    }
    fn vec(&self, key: &str, v: &[f64]) -> Result<(), CoreError> {
        for (i, x) in v.iter().enumerate() {
            if !x.is_finite() {
                return Err(CoreError::config(
                    format!("{}[{i}]", self.shown(key)),
                    fmt_val(*x),
                    "is not finite",
                    schema::allowed(&format!("bodies.*.{key}")),
                ));
            }
            if x.abs() > schema::MAX_LENGTH_M {
                return Err(CoreError::config(
                    format!("{}[{i}]", self.shown(key)),
                    fmt_val(*x),
                    format!("exceeds {} in magnitude", schema::MAX_LENGTH_M),
                    format!("|value| <= {}", schema::MAX_LENGTH_M),
                ));
            }
        }
        Ok(())
    }
    fn unit(&self, key: &str, v: &[f64; 3]) -> Result<Vector3<f64>, CoreError> {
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
    fn err(
        &self,
        key: &str,
        value: impl std::fmt::Display,
        problem: impl Into<String>,
        allowed: impl Into<String>,
    ) -> CoreError {
        CoreError::config(self.shown(key), value, problem, allowed)
    }
}

/// Validate the tape-drum keys shared by ring and boom; returns nothing, errors name the key.
#[allow(clippy::too_many_arguments)]
fn check_tape(c: &Ctx, mu: f64, th: f64, width: f64, r0: f64, jd: f64, d: &[f64; 3]) -> Result<(), CoreError> {
    c.f("tape_linear_density_kg_m", mu)?;
    c.f("tape_thickness_m", th)?;
    c.f("tape_width_m", width)?;
    c.f("drum_core_radius_m", r0)?;
    c.f("drum_inertia_kgm2", jd)?;
    c.vec("drum_center_m", d)?;
    check_thickness(&c.shown("tape_thickness_m"), &c.shown("drum_core_radius_m"), th, r0)
}

/// Thickness against the drum core: thinner than the core, and not so thin that the spiral
/// cannot be resolved in double precision.
pub(crate) fn check_thickness(th_key: &str, r0_key: &str, th: f64, r0: f64) -> Result<(), CoreError> {
    if !(th < r0) {
        return Err(CoreError::config(
            th_key,
            fmt_val(th),
            format!("is not thinner than {r0_key} ({})", fmt_val(r0)),
            format!("0 < tape_thickness_m < drum_core_radius_m = {} m", fmt_val(r0)),
        ));
    }
    if !(th >= MIN_THICKNESS_RATIO * r0) {
        return Err(CoreError::config(
            th_key,
            fmt_val(th),
            format!("is too thin against {r0_key} ({}) to be resolved in double precision", fmt_val(r0)),
            format!("{} x drum_core_radius_m <= tape_thickness_m < drum_core_radius_m", fmt_val(MIN_THICKNESS_RATIO)),
        ));
    }
    Ok(())
}

/// Thinnest tape, relative to the drum core radius, whose spiral is resolved in double precision.
pub const MIN_THICKNESS_RATIO: f64 = 1e-9;

/// Build and check a law; `ramp_only` for the `[deployment]` shorthand.
pub(crate) fn build_law(c: &Ctx, l: &LawSpec, t_end_s: f64, base_dir: Option<&str>) -> Result<Law, CoreError> {
    c.f("law.start_s", l.start_s)?;
    let no_effect = |key: &str, why: &str| {
        c.err(&format!("law.{key}"), "(given)", format!("has no effect with shape = \"{why}\""), "leave it out")
    };
    let _ = (t_end_s, base_dir);
    match l.shape {
        LawShape::Septic | LawShape::Cycloidal => {
            if l.file.is_some() {
                return Err(no_effect("file", shape_name(l.shape)));
            }
            if l.knots.is_some() {
                return Err(no_effect("knots", shape_name(l.shape)));
            }
            let duration = l.duration_s.ok_or_else(|| {
                c.err("law.duration_s", "(missing)", "is required", schema::allowed("bodies.*.law.duration_s"))
            })?;
            let ramp = l.ramp_s.ok_or_else(|| {
                c.err("law.ramp_s", "(missing)", "is required", schema::allowed("bodies.*.law.ramp_s"))
            })?;
            c.f("law.duration_s", duration)?;
            c.f("law.ramp_s", ramp)?;
            if !(ramp <= 0.5 * duration) {
                return Err(c.err(
                    "law.ramp_s",
                    fmt_val(ramp),
                    format!("exceeds half of law.duration_s ({})", fmt_val(duration)),
                    format!("0 < ramp_s <= {} s", fmt_val(0.5 * duration)),
                ));
            }
            let shape = if l.shape == LawShape::Septic { RampShape::Septic } else { RampShape::Cycloidal };
            Ok(Law::Ramp(RampLaw { start_s: l.start_s, duration_s: duration, ramp_s: ramp, shape }))
        }
        LawShape::Table => {
            for (k, given) in
                [("duration_s", l.duration_s.is_some()), ("ramp_s", l.ramp_s.is_some()), ("knots", l.knots.is_some())]
            {
                if given {
                    return Err(no_effect(k, "table"));
                }
            }
            let file = l.file.as_deref().ok_or_else(|| {
                c.err(
                    "law.file",
                    "(missing)",
                    "is required with shape = \"table\"",
                    schema::allowed("bodies.*.law.file"),
                )
            })?;
            let path = resolve(base_dir, file);
            Ok(Law::Table(TableLaw::from_csv(&path, &c.shown("law.file"), l.start_s)?))
        }
        LawShape::Spline => {
            for (k, given) in [("ramp_s", l.ramp_s.is_some()), ("file", l.file.is_some())] {
                if given {
                    return Err(no_effect(k, "spline"));
                }
            }
            let duration = l.duration_s.ok_or_else(|| {
                c.err("law.duration_s", "(missing)", "is required", schema::allowed("bodies.*.law.duration_s"))
            })?;
            c.f("law.duration_s", duration)?;
            let knots = l.knots.clone().ok_or_else(|| {
                c.err(
                    "law.knots",
                    "(missing)",
                    "is required with shape = \"spline\"",
                    schema::allowed("bodies.*.law.knots"),
                )
            })?;
            for (i, k) in knots.iter().enumerate() {
                schema::check("bodies.*.law.knots", &format!("{}[{i}]", c.shown("law.knots")), *k)?;
            }
            Ok(Law::Spline(SplineLaw::new(l.start_s, duration, knots, &c.shown("law"))?))
        }
    }
}

fn shape_name(s: LawShape) -> &'static str {
    match s {
        LawShape::Septic => "septic",
        LawShape::Cycloidal => "cycloidal",
        LawShape::Table => "table",
        LawShape::Spline => "spline",
    }
}

/// Check that a name is `[A-Za-z0-9_]{1,64}`.
pub fn check_name(shown: &str, name: &str) -> Result<(), CoreError> {
    let ok = !name.is_empty() && name.len() <= 64 && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if ok {
        Ok(())
    } else {
        Err(CoreError::config(
            shown,
            schema::fmt_str(name),
            "is not a valid body name",
            schema::allowed("bodies.*.name"),
        ))
    }
}

impl BodySpec {
    /// The body's name.
    pub fn name(&self) -> &str {
        match self {
            BodySpec::Ring(b) => &b.name,
            BodySpec::Boom(b) => &b.name,
            BodySpec::Hinge(b) => &b.name,
            BodySpec::Slide(b) => &b.name,
            BodySpec::Table(b) => &b.name,
        }
    }

    /// Kind name.
    pub fn kind(&self) -> &'static str {
        match self {
            BodySpec::Ring(_) => "ring",
            BodySpec::Boom(_) => "boom",
            BodySpec::Hinge(_) => "hinge",
            BodySpec::Slide(_) => "slide",
            BodySpec::Table(_) => "table",
        }
    }

    /// Validate and build the provider. `t_end_s` for warnings, `base_dir` resolves relative
    /// file paths.
    pub fn build(&self, t_end_s: f64, base_dir: Option<&str>) -> Result<NamedBody, CoreError> {
        let c = Ctx { name: self.name() };
        check_name("bodies.*.name", self.name()).map_err(|_| {
            CoreError::config(
                "bodies.name",
                schema::fmt_str(self.name()),
                "is not a valid body name",
                schema::allowed("bodies.*.name"),
            )
        })?;
        let body = match self {
            BodySpec::Ring(b) => {
                check_tape(
                    &c,
                    b.tape_linear_density_kg_m,
                    b.tape_thickness_m,
                    b.tape_width_m,
                    b.drum_core_radius_m,
                    b.drum_inertia_kgm2,
                    &b.drum_center_m,
                )?;
                c.f("ring_radius_m", b.ring_radius_m)?;
                let law = build_law(&c, &b.law, t_end_s, base_dir)?;
                let params = RingAntennaParams {
                    tape_linear_density_kg_m: b.tape_linear_density_kg_m,
                    tape_thickness_m: b.tape_thickness_m,
                    tape_width_m: b.tape_width_m,
                    ring_radius_m: b.ring_radius_m,
                    drum_core_radius_m: b.drum_core_radius_m,
                    drum_inertia_kgm2: b.drum_inertia_kgm2,
                    drum_center_m: Vector3::from(b.drum_center_m),
                };
                Body::Ring(build_ring(params, law, &c.shown("ring_radius_m"))?)
            }
            BodySpec::Boom(b) => {
                check_tape(
                    &c,
                    b.tape_linear_density_kg_m,
                    b.tape_thickness_m,
                    b.tape_width_m,
                    b.drum_core_radius_m,
                    b.drum_inertia_kgm2,
                    &b.drum_center_m,
                )?;
                c.f("length_m", b.length_m)?;
                c.f("tip_mass_kg", b.tip_mass_kg)?;
                let a = c.unit("drum_axis", &b.drum_axis)?;
                let d = c.unit("boom_direction", &b.boom_direction)?;
                if a.dot(&d).abs() > 1e-9 {
                    return Err(c.err(
                        "boom_direction",
                        format!("{:?}", b.boom_direction),
                        format!("is not perpendicular to drum_axis (cosine {:.3e} after normalising)", a.dot(&d)),
                        "a unit vector perpendicular to drum_axis (|cos| <= 1e-9)",
                    ));
                }
                let law = build_law(&c, &b.law, t_end_s, base_dir)?;
                let params = TapeBoomParams {
                    tape_linear_density_kg_m: b.tape_linear_density_kg_m,
                    tape_thickness_m: b.tape_thickness_m,
                    tape_width_m: b.tape_width_m,
                    drum_core_radius_m: b.drum_core_radius_m,
                    drum_inertia_kgm2: b.drum_inertia_kgm2,
                    drum_center_m: Vector3::from(b.drum_center_m),
                    drum_axis: a,
                    boom_direction: d,
                    length_m: b.length_m,
                    tip_mass_kg: b.tip_mass_kg,
                };
                Body::Boom(TapeBoom::new(params, law).map_err(|e| rename(e, &c))?)
            }
            BodySpec::Hinge(b) => {
                let rb = rigid(&c, b.mass_kg, &b.inertia_kgm2, &b.cm_m)?;
                c.vec("hinge_point_m", &b.hinge_point_m)?;
                let e = c.unit("hinge_axis", &b.hinge_axis)?;
                c.f("angle_deg", b.angle_deg)?;
                if let Some(sz) = &b.size_m {
                    c.vec("size_m", sz)?;
                }
                let law = build_law(&c, &b.law, t_end_s, base_dir)?;
                Body::Hinge(Hinge::new(
                    rb,
                    Vector3::from(b.hinge_point_m),
                    e,
                    b.angle_deg.to_radians(),
                    law,
                    &c.shown(""),
                )?)
            }
            BodySpec::Slide(b) => {
                let rb = rigid(&c, b.mass_kg, &b.inertia_kgm2, &b.cm_m)?;
                let d = c.unit("direction", &b.direction)?;
                c.f("distance_m", b.distance_m)?;
                if let Some(sz) = &b.size_m {
                    c.vec("size_m", sz)?;
                }
                let law = build_law(&c, &b.law, t_end_s, base_dir)?;
                Body::Slide(Slide::new(rb, d, b.distance_m, law, &c.shown(""))?)
            }
            BodySpec::Table(b) => {
                c.f("mass_kg", b.mass_kg)?;
                let path = resolve(base_dir, &b.file);
                Body::Table(TableBody::from_csv(&path, &c.shown("file"), b.mass_kg)?)
            }
        };
        Ok(NamedBody { name: self.name().to_string(), body })
    }
}

/// A relative path against the scenario's directory.
fn resolve(base_dir: Option<&str>, file: &str) -> std::path::PathBuf {
    let p = std::path::Path::new(file);
    match base_dir {
        Some(d) if p.is_relative() => std::path::Path::new(d).join(p),
        _ => p.to_path_buf(),
    }
}

/// Provider errors name keys `boom.<field>`; show them as `bodies.<name>.<field>`.
fn rename(e: CoreError, c: &Ctx) -> CoreError {
    match e {
        CoreError::Config { key, value, problem, allowed } => {
            let field = key.rsplit('.').next().unwrap_or(&key).to_string();
            CoreError::Config { key: c.shown(&field), value, problem, allowed }
        }
        other => other,
    }
}

fn rigid(c: &Ctx, mass_kg: f64, inertia: &InertiaSpec, cm: &[f64; 3]) -> Result<RigidBody, CoreError> {
    c.f("mass_kg", mass_kg)?;
    c.vec("cm_m", cm)?;
    let j = crate::scenario::check_inertia(&c.shown("inertia_kgm2"), "bodies.*.inertia_kgm2", inertia, true)?;
    Ok(RigidBody { mass_kg, inertia_kgm2: j, cm_m: Vector3::from(*cm) })
}

/// Build a ring with the spiral solvability checks; `rk_key` names the radius in messages.
pub(crate) fn build_ring(params: RingAntennaParams, law: Law, rk_key: &str) -> Result<RingAntenna, CoreError> {
    let rk = params.ring_radius_m;
    let bad = |problem: String, allowed: String| CoreError::config(rk_key, fmt_val(rk), problem, allowed);
    // The outer winding radius first: it is the binding condition for small rings.
    if let Ok(sp) = crate::mass::tape::TapeSpiral::new(
        params.tape_thickness_m,
        params.drum_core_radius_m,
        std::f64::consts::TAU * rk,
    ) {
        let r_out = sp.kappa_m * sp.phi_a_rad;
        if r_out.is_finite() && !(rk > r_out) {
            return Err(bad(
                format!(
                    "is not larger than the drum's outer winding radius at start ({r_out:.6} m for {:.6} m of tape)",
                    std::f64::consts::TAU * rk
                ),
                format!("ring_radius_m > {r_out:.6} m"),
            ));
        }
    }
    let ring = RingAntenna::with_law(params, law).map_err(|e| match e {
        CoreError::Config { problem, allowed, .. } => bad(problem, allowed),
        other => other,
    })?;
    let r_out = ring.kappa_m * ring.phi_a_rad;
    if !r_out.is_finite() {
        return Err(bad(
            "puts the stowed tape beyond double precision".into(),
            "a ring and a drum of physical size".into(),
        ));
    }
    if !(rk > r_out) {
        return Err(bad(
            format!(
                "is not larger than the drum's outer winding radius at start ({r_out:.6} m for {:.6} m of tape)",
                ring.tape_length_m
            ),
            format!("ring_radius_m > {r_out:.6} m"),
        ));
    }
    Ok(ring)
}

/// The timing of the `[deployment]` shorthand as a law.
pub(crate) fn deployment_law(t: &DeploymentTiming) -> Law {
    Law::Ramp(RampLaw { start_s: t.start_s, duration_s: t.duration_s, ramp_s: t.ramp_s, shape: t.shape })
}
