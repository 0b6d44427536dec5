//! The scenario: a serde description of one run, with the exact key names of the TOML contract
//! (units in the key names), its core-level validation, and the built-in paper scenario.
//!
//! The user-facing validation with "did you mean" suggestions lives in the Python package; the
//! checks here guarantee that whatever reaches the engine is finite and physical, so the engine
//! never panics on user input.

use crate::error::{fmt_g4, fmt_str, fmt_val, CoreError};
use crate::mass::bodies::{Bodies, NamedBody};
use crate::mass::ctx::Ctx;
pub use crate::mass::kinds::ring::DeploymentSpec;
use crate::mass::kinds::ring::{self, RingAntenna, RingAntennaParams};
pub use crate::mass::kinds::BodySpec;
use crate::mass::law::RampShape;
pub use crate::mass::rigid::{check_inertia, InertiaSpec};
use crate::mass::{CarriedBody, Carrier};
use crate::schema;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// `[spacecraft]`: the carrier (bus + drum), origin C1 at its centre of mass.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpacecraftSpec {
    /// Carrier mass [kg].
    pub mass_kg: f64,
    /// Inertia about C1 [kg m²].
    pub inertia_kgm2: InertiaSpec,
    /// Object name (CCSDS OBJECT_NAME).
    #[serde(default = "default_name")]
    pub name: String,
    /// Object id (CCSDS OBJECT_ID).
    #[serde(default = "default_id")]
    pub id: String,
    /// Edges [m] of the carrier's box along B x, y, z, centred on C1: drawn by the report, and
    /// a carried body whose drawn shape enters it at an output time is a warning.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size_m: Option<[f64; 3]>,
}

/// `[antenna]`: the ring antenna unwound from a tape drum (the provider's own parameters).
pub type AntennaSpec = RingAntennaParams;

/// `[orbit]`: circular orbit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OrbitSpec {
    /// Altitude above the equatorial radius [m].
    pub altitude_m: f64,
    /// Inclination [deg].
    pub inclination_deg: f64,
    /// RAAN [deg].
    pub raan_deg: f64,
    /// Argument of latitude at t = 0 [deg].
    pub arg_latitude_deg: f64,
}

/// `[initial]`: initial attitude and rate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// Krylov angles roll, pitch, yaw of B relative to O [deg].
    pub krylov_angles_deg: [f64; 3],
    /// ω − ω_O in B axes [rad/s].
    pub rate_rel_orbital_rad_s: [f64; 3],
}

/// `[simulation]`: integration and output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSpec {
    /// End time [s].
    pub t_end_s: f64,
    /// Integrator.
    pub method: Method,
    /// RK4 step; DOP853 initial step [s].
    pub step_s: f64,
    /// DOP853 relative tolerance.
    pub rtol: f64,
    /// DOP853 absolute tolerance.
    pub atol: f64,
    /// Output interval [s].
    pub output_step_s: f64,
    /// Quaternion norm-correction gain k [1/s].
    #[serde(default = "default_gain")]
    pub norm_gain_per_s: f64,
    /// DOP853 maximum step [s].
    #[serde(default = "default_max_step")]
    pub max_step_s: f64,
    /// UTC epoch of t = 0 (ISO 8601), used by the CCSDS export.
    #[serde(default = "default_epoch")]
    pub epoch_utc: String,
    /// Relative momentum-error threshold above which a run is flagged "inaccurate".
    #[serde(default = "default_accuracy")]
    pub accuracy_rel_threshold: f64,
}

/// `[torque]`: external torques about C (none unless configured); they add up.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TorqueSpec {
    /// Constant torque in body axes [N m].
    #[serde(default)]
    pub constant_body_nm: [f64; 3],
    /// Gravity-gradient torque of the circular orbit (default off: the paper's torque-free case).
    #[serde(default)]
    pub gravity_gradient: bool,
}

/// A body axis, signed (`output.zenith_axis`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[allow(missing_docs)]
pub enum BodyAxis {
    #[serde(rename = "+x")]
    PlusX,
    #[serde(rename = "-x")]
    MinusX,
    #[serde(rename = "+y")]
    PlusY,
    #[serde(rename = "-y")]
    MinusY,
    #[default]
    #[serde(rename = "+z")]
    PlusZ,
    #[serde(rename = "-z")]
    MinusZ,
}

impl BodyAxis {
    /// The unit vector in B.
    pub fn unit_b(self) -> Vector3<f64> {
        match self {
            BodyAxis::PlusX => Vector3::x(),
            BodyAxis::MinusX => -Vector3::x(),
            BodyAxis::PlusY => Vector3::y(),
            BodyAxis::MinusY => -Vector3::y(),
            BodyAxis::PlusZ => Vector3::z(),
            BodyAxis::MinusZ => -Vector3::z(),
        }
    }
}

/// When the attitude error against `output.target_krylov_deg` is taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetAt {
    /// The last output row.
    #[default]
    TEnd,
    /// The first output row at or after the end of every programme.
    DeploymentEnd,
}

/// `[output]`: what the run reports besides the time series.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// Body axis whose angle to the local zenith is reported (`"+z"` by default).
    #[serde(default)]
    pub zenith_axis: BodyAxis,
    /// Zenith angle [deg] below which the last orbit counts as captured.
    #[serde(default = "default_capture")]
    pub capture_deg: f64,
    /// Wanted attitude relative to O as Krylov angles [deg]; the summary then reports
    /// `final_attitude_error_deg`, the rotation angle between B and it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_krylov_deg: Option<[f64; 3]>,
    /// When the attitude error is taken.
    #[serde(default)]
    pub target_at: TargetAt,
    /// Length W [s] of the closing window over which the summary reports
    /// `max_attitude_error_deg`, the largest error from the target over `[t_end − W, t_end]`
    /// (needs `target_krylov_deg`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_window_s: Option<f64>,
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec {
            zenith_axis: BodyAxis::default(),
            capture_deg: default_capture(),
            target_krylov_deg: None,
            target_at: TargetAt::default(),
            target_window_s: None,
        }
    }
}

fn default_capture() -> f64 {
    30.0
}

/// One run, exactly as in a scenario TOML file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    /// Carrier.
    pub spacecraft: SpacecraftSpec,
    /// Ring antenna shorthand (one body of kind `ring` named `antenna`); `None` = none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub antenna: Option<AntennaSpec>,
    /// Deployment timing of the `[antenna]` (required with it, an error without it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deployment: Option<DeploymentSpec>,
    /// Carried bodies (`[[bodies]]`), after the `[antenna]` shorthand.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub bodies: Vec<BodySpec>,
    /// Orbit.
    pub orbit: OrbitSpec,
    /// Initial conditions.
    pub initial: InitialSpec,
    /// Integration and output.
    pub simulation: SimulationSpec,
    /// External torques.
    #[serde(default)]
    pub torque: TorqueSpec,
    /// Output options.
    #[serde(default)]
    pub output: OutputSpec,
}

fn default_name() -> String {
    "DEPLOYDYN_SC".into()
}
fn default_id() -> String {
    "NONE".into()
}
fn default_gain() -> f64 {
    1.0
}
fn default_max_step() -> f64 {
    10.0
}
fn default_epoch() -> String {
    "2026-01-01T00:00:00".into()
}
fn default_accuracy() -> f64 {
    1e-6
}

/// Number of output rows of a run to `t_end_s` with rows every `output_step_s`:
/// `ceil(t_end/Δ) + 1` (t = 0, Δ, …, t_end; a relative slack of 1e-9 keeps 300/0.1 at 3001).
/// Saturates at `u64::MAX`.
pub fn output_rows(t_end_s: f64, output_step_s: f64) -> u64 {
    let r = t_end_s / output_step_s;
    let n = (r * (1.0 - GRID_SLACK)).ceil().max(1.0);
    if n >= 1.8e19 {
        u64::MAX
    } else {
        n as u64 + 1
    }
}

/// Integration method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Fixed-step RK4.
    Rk4,
    /// Adaptive DOP853.
    Dop853,
}

impl Method {
    /// Name as in the scenario file.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::Rk4 => "rk4",
            Method::Dop853 => "dop853",
        }
    }
}

/// Relative slack when counting output intervals (0.1 into 300 gives 3000, not 3001).
const GRID_SLACK: f64 = 1e-9;

/// `v` rounded to 12 significant digits (for suggested values in messages: 3 × 0.3 reads 0.9).
fn round12(v: f64) -> f64 {
    format!("{v:.11e}").parse().unwrap_or(v)
}

/// Default limit on the number of output rows of one run.
pub const DEFAULT_MAX_ROWS: u64 = 10_000_000;
/// Limit on the number of fixed steps of one RK4 run.
pub const MAX_RK4_STEPS: f64 = 2e9;

fn chk(path: &str, v: f64) -> Result<f64, CoreError> {
    schema::check(path, path, v)
}

fn vec_finite(path: &str, v: &[f64]) -> Result<(), CoreError> {
    for (i, x) in v.iter().enumerate() {
        if !x.is_finite() {
            return Err(CoreError::config(format!("{path}[{i}]"), fmt_val(*x), "is not finite", schema::allowed(path)));
        }
    }
    Ok(())
}

/// Most output rows per body at which the interference with the carrier's box is checked.
pub const INTERFERENCE_MAX_ROWS: usize = 20_000;

/// A point strictly inside the box of half-edges `half` centred on C1 (by more than 1 µm in
/// every axis: a body resting on a face does not enter the box).
fn inside_box(p: &[f64; 3], half: &[f64; 3]) -> bool {
    (0..3).all(|i| p[i].abs() < half[i] - 1e-6)
}

/// What a validated scenario says about itself beyond errors: warnings for settings that are
/// allowed but probably not meant (a law cut off by `t_end_s`, one that never starts), and its
/// carried bodies, built once by the check and reused by the run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Checked {
    /// One line each, `key.path: what`.
    pub warnings: Vec<String>,
    /// The carried bodies, built and checked.
    pub bodies: Bodies,
}

impl ScenarioSpec {
    /// The paper's numerical example (docs/model.md, "The paper's numerical example").
    pub fn paper() -> Self {
        ScenarioSpec {
            spacecraft: SpacecraftSpec {
                mass_kg: 55.0,
                inertia_kgm2: InertiaSpec::Principal([4.0, 4.0, 6.0]),
                name: default_name(),
                id: default_id(),
                size_m: None,
            },
            antenna: Some(AntennaSpec {
                tape_linear_density_kg_m: 0.148,
                tape_thickness_m: 0.002,
                tape_width_m: 0.05,
                ring_radius_m: 15.0,
                drum_core_radius_m: 0.2,
                drum_inertia_kgm2: 0.01,
                drum_center_m: Vector3::new(1.0, 0.2, 0.2),
            }),
            deployment: Some(DeploymentSpec {
                start_s: 0.0,
                duration_s: 300.0,
                ramp_s: 50.0,
                ramp_shape: RampShape::Septic,
            }),
            bodies: vec![],
            orbit: OrbitSpec {
                altitude_m: 600000.0,
                inclination_deg: 1.0f64.to_degrees(),
                raan_deg: 0.0,
                arg_latitude_deg: 0.0,
            },
            initial: InitialSpec { krylov_angles_deg: [0.0; 3], rate_rel_orbital_rad_s: [0.0; 3] },
            simulation: SimulationSpec {
                t_end_s: 300.0,
                method: Method::Rk4,
                step_s: 0.001,
                rtol: 1e-12,
                atol: 1e-14,
                output_step_s: 0.1,
                norm_gain_per_s: default_gain(),
                max_step_s: default_max_step(),
                epoch_utc: default_epoch(),
                accuracy_rel_threshold: default_accuracy(),
            },
            torque: TorqueSpec::default(),
            output: OutputSpec::default(),
        }
    }

    /// Parse from JSON text (the binding's exchange format). A structural error (unknown key,
    /// wrong type, unknown choice) names its key path.
    pub fn from_json(text: &str) -> Result<Self, CoreError> {
        let de = &mut serde_json::Deserializer::from_str(text);
        serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner().to_string();
            if path.is_empty() || path == "." {
                CoreError::Parse(inner)
            } else {
                let key = schema_path_of(&path);
                CoreError::config(path, "(as given)", inner, schema::allowed(&key))
            }
        })
    }

    /// As JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|_| "{}".into())
    }

    /// The integration method.
    pub fn method(&self) -> Result<Method, CoreError> {
        Ok(self.simulation.method)
    }

    /// Number of output rows: `ceil(t_end/Δ) + 1` ([`output_rows`]).
    pub fn n_output_rows(&self) -> u64 {
        output_rows(self.simulation.t_end_s, self.simulation.output_step_s)
    }

    /// The times the run observes: every output row and, with `output.target_window_s = W`,
    /// the integration's own points inside `[t_end − W, t_end]` between the rows (RK4: every step,
    /// as the loop divides each output interval; DOP853: its dense output at `step_s` spacing),
    /// where only the attitude error is taken. The flag is true for a row.
    pub fn observation_times(&self) -> (Vec<f64>, Vec<bool>) {
        let rows = self.output_times();
        let Some(w) = self.output.target_window_s else {
            let n = rows.len();
            return (rows, vec![true; n]);
        };
        let from = self.simulation.t_end_s - w;
        let h = self.simulation.step_s;
        let mut times = Vec::with_capacity(rows.len());
        let mut is_row = Vec::with_capacity(rows.len());
        times.push(rows[0]);
        is_row.push(true);
        for pair in rows.windows(2) {
            let (ta, tb) = (pair[0], pair[1]);
            if tb > from {
                let n = crate::integrate::rk4::steps_for_interval(tb - ta, h);
                let hi = (tb - ta) / n as f64;
                for k in 1..n {
                    times.push(ta + k as f64 * hi);
                    is_row.push(false);
                }
            }
            times.push(tb);
            is_row.push(true);
        }
        (times, is_row)
    }

    /// Output times `0, Δ, 2Δ, …, t_end` (Δ divides t_end, [`ScenarioSpec::check`]; the last row is t_end itself).
    pub fn output_times(&self) -> Vec<f64> {
        let n = self.n_output_rows() as usize;
        let dt = self.simulation.output_step_s;
        let mut v: Vec<f64> = (0..n - 1).map(|k| k as f64 * dt).collect();
        v.push(self.simulation.t_end_s);
        v
    }

    /// The circular orbit defining O.
    pub fn orbit(&self) -> crate::orbit::CircularOrbit {
        let o = &self.orbit;
        crate::orbit::CircularOrbit::new(
            o.altitude_m,
            o.raan_deg.to_radians(),
            o.inclination_deg.to_radians(),
            o.arg_latitude_deg.to_radians(),
        )
    }

    /// Carrier rigid body.
    pub fn carrier(&self) -> Carrier {
        Carrier { mass_kg: self.spacecraft.mass_kg, inertia_kgm2: self.spacecraft.inertia_kgm2.matrix() }
    }

    /// The body axis of `output.zenith_axis` as a unit vector in B.
    pub fn zenith_axis_b(&self) -> Result<Vector3<f64>, CoreError> {
        Ok(self.output.zenith_axis.unit_b())
    }

    /// The `[antenna]` + `[deployment]` shorthand as the ring body it stands for
    /// (`bodies[0] = ring "antenna"`), if given. A `[deployment]` without `[antenna]`, or the
    /// reverse, is an error.
    pub fn shorthand_ring(&self) -> Result<Option<ring::RingSpec>, CoreError> {
        match (&self.antenna, &self.deployment) {
            (Some(a), Some(d)) => Ok(Some(ring::desugar(a, d))),
            (Some(_), None) => {
                Err(CoreError::config("deployment", "(missing)", "is required with [antenna]", "a [deployment] table"))
            }
            (None, Some(_)) => Err(CoreError::config(
                "deployment",
                "(given)",
                "has no effect without [antenna]",
                "an [antenna] table with it, or [[bodies]] with their own [bodies.law]",
            )),
            (None, None) => Ok(None),
        }
    }

    /// The ring of the `[antenna]` shorthand, if any (built and checked).
    pub fn ring(&self) -> Result<Option<RingAntenna>, CoreError> {
        let Some(spec) = self.shorthand_ring()? else { return Ok(None) };
        let b = crate::mass::kinds::BuildCtx {
            ctx: Ctx::shorthand(ring::SHORTHAND_GROUPS),
            base_dir: None,
            carrier_inertia_kgm2: self.spacecraft.inertia_kgm2.matrix(),
        };
        ring::build(&spec, &b).map(Some)
    }

    /// Every carried body, built and checked: the `[antenna]` shorthand (the ring named
    /// `antenna`) first, then `[[bodies]]`. Names are unique.
    pub fn bodies(&self) -> Result<Bodies, CoreError> {
        let carrier = self.spacecraft.inertia_kgm2.matrix();
        let mut items: Vec<NamedBody> = vec![];
        if let Some(spec) = self.shorthand_ring()? {
            let b = BodySpec::Ring(spec);
            items.push(b.build(Some(Ctx::shorthand(ring::SHORTHAND_GROUPS)), None, carrier)?);
        }
        for b in &self.bodies {
            let nb = b.build(None, None, carrier)?;
            if items.iter().any(|x| x.name == nb.name) {
                return Err(CoreError::config(
                    format!("bodies.{}.name", nb.name),
                    fmt_str(&nb.name),
                    if nb.name == "antenna" {
                        "duplicates the body of the [antenna] table"
                    } else {
                        "duplicates another body's name"
                    },
                    "a name unique among the bodies",
                ));
            }
            items.push(nb);
        }
        Ok(Bodies::new(items))
    }

    /// Core-level validation with the default row limit.
    pub fn validate(&self) -> Result<(), CoreError> {
        self.check(DEFAULT_MAX_ROWS).map(|_| ())
    }

    /// Validate every rule (bounds from [`crate::schema`], cross-key rules, the bodies, the row
    /// and step limits), build the bodies once and collect the warnings.
    pub fn check(&self, max_rows: u64) -> Result<Checked, CoreError> {
        self.check_spacecraft()?;
        self.check_orbit_initial_output()?;
        self.check_output_grid()?;
        self.check_steps()?;
        self.check_limits(max_rows)?;
        let bodies = self.bodies()?;
        self.check_table_rows_about_c(&bodies)?;
        crate::columns::check_unique(&bodies, self.torque.gravity_gradient)?;
        let mut warnings = self.law_warnings(&bodies);
        warnings.extend(self.interference_warnings(&bodies));
        Ok(Checked { warnings, bodies })
    }

    fn check_spacecraft(&self) -> Result<(), CoreError> {
        let sc = &self.spacecraft;
        chk("spacecraft.mass_kg", sc.mass_kg)?;
        if let Some(size) = sc.size_m {
            for (i, x) in size.iter().enumerate() {
                if !(x.is_finite() && *x > 0.0 && *x <= 1e4) {
                    return Err(CoreError::config(
                        format!("spacecraft.size_m[{i}]"),
                        fmt_val(*x),
                        "is not a box edge",
                        "three edges > 0 and <= 10000 m (x, y, z)",
                    ));
                }
            }
        }
        check_inertia("spacecraft.inertia_kgm2", &schema::allowed("spacecraft.inertia_kgm2"), &sc.inertia_kgm2, false)?;
        for (key, v) in [("spacecraft.name", &sc.name), ("spacecraft.id", &sc.id)] {
            if v.trim().is_empty() {
                return Err(CoreError::config(key, fmt_str(v), "is empty", "a non-empty ASCII string"));
            }
            if !v.chars().all(|c| c.is_ascii() && !c.is_ascii_control()) {
                return Err(CoreError::config(
                    key,
                    fmt_str(v),
                    "is not printable ASCII (the CCSDS AEM is ASCII)",
                    "printable ASCII characters",
                ));
            }
            if v.trim() != v {
                // CCSDS KVN values are trimmed by readers: the AEM would read back another name
                return Err(CoreError::config(
                    key,
                    fmt_str(v),
                    "has leading or trailing blanks, which the CCSDS files do not keep",
                    "a non-empty ASCII string without leading or trailing blanks",
                ));
            }
        }
        Ok(())
    }

    fn check_orbit_initial_output(&self) -> Result<(), CoreError> {
        let o = &self.orbit;
        chk("orbit.altitude_m", o.altitude_m)?;
        chk("orbit.inclination_deg", o.inclination_deg)?;
        chk("orbit.raan_deg", o.raan_deg)?;
        chk("orbit.arg_latitude_deg", o.arg_latitude_deg)?;
        vec_finite("initial.krylov_angles_deg", &self.initial.krylov_angles_deg)?;
        vec_finite("initial.rate_rel_orbital_rad_s", &self.initial.rate_rel_orbital_rad_s)?;
        vec_finite("torque.constant_body_nm", &self.torque.constant_body_nm)?;
        self.zenith_axis_b()?;
        chk("output.capture_deg", self.output.capture_deg)?;
        if let Some(t) = &self.output.target_krylov_deg {
            vec_finite("output.target_krylov_deg", t)?;
        }
        if let Some(w) = self.output.target_window_s {
            let t_end = self.simulation.t_end_s;
            if !(w.is_finite() && w > 0.0 && w <= t_end) {
                return Err(CoreError::config(
                    "output.target_window_s",
                    fmt_val(w),
                    "is not a window within the run",
                    format!("0 < target_window_s <= simulation.t_end_s = {} s", fmt_val(t_end)),
                ));
            }
            if self.output.target_krylov_deg.is_none() {
                return Err(CoreError::config(
                    "output.target_window_s",
                    fmt_val(w),
                    "has no effect without output.target_krylov_deg",
                    "output.target_krylov_deg = [roll, pitch, yaw] with it, or no target_window_s",
                ));
            }
        }
        Ok(())
    }

    /// The simulation keys' bounds and the output grid: rows at k·Δ, Δ dividing t_end.
    fn check_output_grid(&self) -> Result<(), CoreError> {
        let s = &self.simulation;
        chk("simulation.t_end_s", s.t_end_s)?;
        chk("simulation.step_s", s.step_s)?;
        chk("simulation.output_step_s", s.output_step_s)?;
        chk("simulation.rtol", s.rtol)?;
        chk("simulation.atol", s.atol)?;
        chk("simulation.max_step_s", s.max_step_s)?;
        chk("simulation.accuracy_rel_threshold", s.accuracy_rel_threshold)?;
        chk("simulation.norm_gain_per_s", s.norm_gain_per_s)?;
        if !(s.output_step_s <= s.t_end_s) {
            return Err(CoreError::config(
                "simulation.output_step_s",
                fmt_val(s.output_step_s),
                format!("exceeds simulation.t_end_s ({})", fmt_val(s.t_end_s)),
                format!("0 < output_step_s <= {} s", fmt_val(s.t_end_s)),
            ));
        }
        // Rows are at k·Δ and the run ends on the last one: Δ must divide t_end (to 1e-9 of a
        // step). A short last interval would put a row at t_end off the grid and leave times such
        // as 3 × 0.3 = 0.8999999999999999 beside it; we reject instead of rounding, so every
        // row is at k·Δ exactly as computed (and the paper's columns stay those of 0.1).
        let r = s.t_end_s / s.output_step_s;
        if (r - r.round()).abs() > GRID_SLACK * r.max(1.0) {
            let (lo, hi) = (r.floor().max(1.0), r.ceil());
            return Err(CoreError::config(
                "simulation.output_step_s",
                fmt_val(s.output_step_s),
                format!("does not divide simulation.t_end_s = {} ({} output intervals)", fmt_val(s.t_end_s), fmt_g4(r)),
                format!(
                    "a divisor of t_end_s such as {} or {} s, or t_end_s = {} or {} s",
                    fmt_val(round12(s.t_end_s / hi)),
                    fmt_val(round12(s.t_end_s / lo)),
                    fmt_val(round12(lo * s.output_step_s)),
                    fmt_val(round12(hi * s.output_step_s))
                ),
            ));
        }
        Ok(())
    }

    /// The integration step against the grid, the floor of representable steps, the RK4
    /// stability of the norm correction and the epoch.
    fn check_steps(&self) -> Result<(), CoreError> {
        let s = &self.simulation;
        if !(s.step_s <= s.output_step_s) {
            return Err(CoreError::config(
                "simulation.step_s",
                fmt_val(s.step_s),
                format!("exceeds simulation.output_step_s ({})", fmt_val(s.output_step_s)),
                format!("0 < step_s <= {} s", fmt_val(s.output_step_s)),
            ));
        }
        let floor = 1e-12 * s.t_end_s.max(1.0);
        for (key, v) in [("simulation.step_s", s.step_s), ("simulation.max_step_s", s.max_step_s)] {
            if v < floor {
                return Err(CoreError::config(
                    key,
                    fmt_val(v),
                    format!("is below 1e-12 x max(t_end_s, 1 s) = {} s, too small to advance time", fmt_val(floor)),
                    format!(">= {} s", fmt_val(floor)),
                ));
            }
        }
        if s.method == Method::Rk4 && !(s.norm_gain_per_s * s.step_s < 2.0) {
            return Err(CoreError::config(
                "simulation.norm_gain_per_s",
                fmt_val(s.norm_gain_per_s),
                format!(
                    "times simulation.step_s ({}) is {}, unstable for rk4",
                    fmt_val(s.step_s),
                    fmt_val(s.norm_gain_per_s * s.step_s)
                ),
                format!("0 <= norm_gain_per_s < {} 1/s (k*h < 2)", fmt_val(2.0 / s.step_s)),
            ));
        }
        crate::orbit::check_epoch(&s.epoch_utc)?;
        Ok(())
    }

    /// The limits on output rows and RK4 steps.
    fn check_limits(&self, max_rows: u64) -> Result<(), CoreError> {
        let s = &self.simulation;
        let rows = self.n_output_rows();
        if rows > max_rows {
            return Err(CoreError::config(
                "simulation.output_step_s",
                fmt_val(s.output_step_s),
                format!(
                    "gives {rows} output rows over t_end_s={} s, more than the limit of {max_rows} rows",
                    fmt_val(s.t_end_s)
                ),
                format!("at most {max_rows} rows (raise the limit with --max-rows / max_rows=)"),
            ));
        }
        if s.method == Method::Rk4 {
            let steps = s.t_end_s / s.step_s;
            if steps > MAX_RK4_STEPS {
                return Err(CoreError::config(
                    "simulation.step_s",
                    fmt_val(s.step_s),
                    format!(
                        "gives {} RK4 steps over t_end_s={} s, more than the limit of {} steps",
                        fmt_g4(steps),
                        fmt_val(s.t_end_s),
                        fmt_g4(MAX_RK4_STEPS)
                    ),
                    format!("step_s >= {} s, or method = \"dop853\"", fmt_g4(s.t_end_s / MAX_RK4_STEPS)),
                ));
            }
        }
        Ok(())
    }

    /// At every sample of a table body, the whole system's inertia about its centre of mass C
    /// must be positive definite (the body's own check is about C1: a first moment that moves C
    /// far from a small inertia passed it and failed the run at t = 0 with no row).
    fn check_table_rows_about_c(&self, bodies: &Bodies) -> Result<(), CoreError> {
        use crate::mass::bodies::Body;
        use crate::mass::{MassPropsProvider, SystemProps};
        let carrier = self.carrier();
        for nb in &bodies.items {
            let Body::Table(tb) = &nb.body else { continue };
            for (i, &t) in tb.times_s().iter().enumerate() {
                if SystemProps::aggregate(&carrier, &bodies.mass_props(t), t).is_err() {
                    return Err(CoreError::config(
                        format!("bodies.{}.file", nb.name),
                        format!("line {} (t = {} s)", tb.row_line(i), fmt_val(t)),
                        "gives, with the carrier and the other bodies, a system inertia about the system's centre of \
                         mass C that is not positive definite (the first moment S moves C away from where the \
                         inertia is)",
                        "a first moment S and inertia J about C1 that a mass distribution can have: \
                         J - (|S|^2 E - S S^T)/m positive definite",
                    ));
                }
            }
        }
        Ok(())
    }

    /// With `spacecraft.size_m`: the first output time at which a body's drawn shape
    /// ([`crate::mass::CarriedBody::sketch`], sampled along its lines and over its faces; a
    /// drum is part of the carrier and not checked) lies inside the carrier's box, one warning
    /// per body. A body only moves within its programme's
    /// span, so the rows checked are those within it, the first row and the first row after it
    /// (at most [`INTERFERENCE_MAX_ROWS`] rows per body, evenly chosen, beyond that).
    fn interference_warnings(&self, bodies: &Bodies) -> Vec<String> {
        let Some(size) = self.spacecraft.size_m else { return vec![] };
        let half = size.map(|x| 0.5 * x);
        let times = self.output_times();
        let mut warnings = vec![];
        for nb in &bodies.items {
            let (t0, t1) = nb.body.motion_span_s();
            let mut idx: Vec<usize> = (0..times.len()).filter(|&i| times[i] >= t0 && times[i] <= t1).collect();
            if idx.len() > INTERFERENCE_MAX_ROWS {
                let n = idx.len();
                idx = (0..INTERFERENCE_MAX_ROWS).map(|k| idx[k * (n - 1) / (INTERFERENCE_MAX_ROWS - 1)]).collect();
            }
            idx.insert(0, 0);
            if let Some(after) = times.iter().position(|&t| t > t1) {
                idx.push(after);
            }
            let hit = idx.into_iter().find_map(|i| {
                nb.body
                    .sketch(times[i])
                    .iter()
                    .filter(|p| p.role != crate::mass::sketch::Role::Drum) // a drum is part of the carrier
                    .find_map(|p| p.sample_points().into_iter().find(|q| inside_box(q, &half)))
                    .map(|q| (times[i], q))
            });
            if let Some((t, q)) = hit {
                warnings.push(format!(
                    "bodies.{}: its drawn shape enters the carrier's box (spacecraft.size_m = [{}, {}, {}] m) at \
                     t = {} s, at ({}, {}, {}) m from C1",
                    nb.name,
                    fmt_val(size[0]),
                    fmt_val(size[1]),
                    fmt_val(size[2]),
                    fmt_val(t),
                    fmt_g4(q[0]),
                    fmt_g4(q[1]),
                    fmt_g4(q[2]),
                ));
            }
        }
        warnings
    }

    /// A programme that never starts before `t_end_s`, or is cut off by it; a table law not
    /// interpolated as its key documents ([`crate::mass::law::Law::note`]).
    fn law_warnings(&self, bodies: &Bodies) -> Vec<String> {
        let s = &self.simulation;
        let mut warnings = vec![];
        for nb in &bodies.items {
            let (start, end) = nb.body.motion_span_s();
            let key = if nb.name == "antenna" && self.antenna.is_some() {
                "deployment".to_string()
            } else {
                format!("bodies.{}.law", nb.name)
            };
            if let Some(note) = nb.body.law().and_then(|l| l.note()) {
                warnings.push(format!("{key}: {note}"));
            }
            if nb.body.law().is_some() {
                if start >= s.t_end_s {
                    warnings.push(format!(
                        "{key}: starts at {} s, at or after simulation.t_end_s = {} s: the body never deploys",
                        fmt_val(start),
                        fmt_val(s.t_end_s)
                    ));
                } else if end > s.t_end_s * (1.0 + 1e-12) {
                    warnings.push(format!(
                        "{key}: ends at {} s, after simulation.t_end_s = {} s: the deployment is cut off",
                        fmt_val(end),
                        fmt_val(s.t_end_s)
                    ));
                }
            }
        }
        warnings
    }
}

/// The schema as JSON: a list of key objects with `path, kinds, type, unit, required, gt, ge, lt,
/// le, choices, extra, doc, allowed, default` (defaults of top-level keys from the paper
/// scenario, of body keys from their rows).
pub fn schema_json() -> String {
    let paper: serde_json::Value = serde_json::from_str(&ScenarioSpec::paper().to_json()).unwrap_or_default();
    let list: Vec<serde_json::Value> = schema::keys()
        .iter()
        .map(|kd| {
            let mut v = serde_json::to_value(kd).unwrap_or_default();
            let default = if kd.path.starts_with("bodies.") {
                schema::row_default(kd).unwrap_or(serde_json::Value::Null)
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

/// The schema path of a message path (`bodies[2].law.shape` -> `bodies.*.law.shape`).
fn schema_path_of(path: &str) -> String {
    let mut out = String::new();
    let mut chars = path.chars().peekable();
    while let Some(c) = chars.next() {
        if c == '[' {
            for d in chars.by_ref() {
                if d == ']' {
                    break;
                }
            }
            if out.ends_with("bodies") {
                out.push_str(".*");
            }
        } else {
            out.push(c);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_round_trips_through_json_and_validates() {
        let p = ScenarioSpec::paper();
        p.validate().unwrap();
        let back = ScenarioSpec::from_json(&p.to_json()).unwrap();
        assert_eq!(p, back);
        assert_eq!(p.n_output_rows(), 3001);
        let t = p.output_times();
        assert_eq!(t.len(), 3001);
        assert_eq!(*t.last().unwrap(), 300.0);
    }

    #[test]
    fn bad_values_name_their_key() {
        let mut p = ScenarioSpec::paper();
        p.antenna.as_mut().unwrap().tape_thickness_m = 0.3;
        let e = p.validate().unwrap_err().to_string();
        assert!(e.starts_with("antenna.tape_thickness_m: 0.3"), "{e}");
        let mut p = ScenarioSpec::paper();
        p.spacecraft.inertia_kgm2 = InertiaSpec::Principal([1.0, 1.0, 3.0]);
        assert!(p.validate().unwrap_err().to_string().starts_with("spacecraft.inertia_kgm2"));
        let e = ScenarioSpec::from_json(r#"{"spacecraft": {"mass_kgg": 1}}"#).unwrap_err().to_string();
        assert!(e.contains("mass_kgg"), "{e}");
    }
}
