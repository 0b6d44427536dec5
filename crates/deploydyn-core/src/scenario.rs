//! The scenario: a serde description of one run, with the exact key names of the TOML contract
//! (units in the key names), its core-level validation, and the built-in paper scenario.
//!
//! The user-facing validation with "did you mean" suggestions lives in the Python package; the
//! checks here guarantee that whatever reaches the engine is finite and physical, so the engine
//! never panics on user input.

use crate::error::CoreError;
use crate::mass::law::RampShape;
use crate::mass::ring::{DeploymentTiming, RingAntenna, RingAntennaParams};
use crate::mass::Carrier;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};

/// Inertia given as principal moments or as a full 3×3 tensor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum InertiaSpec {
    /// `[Jxx, Jyy, Jzz]` principal moments about C1 [kg m²].
    Principal([f64; 3]),
    /// Full symmetric tensor about C1 [kg m²] (off-diagonals are tensor entries).
    Full([[f64; 3]; 3]),
}

impl InertiaSpec {
    /// As a matrix.
    pub fn matrix(&self) -> Matrix3<f64> {
        match self {
            InertiaSpec::Principal(d) => Matrix3::from_diagonal(&Vector3::new(d[0], d[1], d[2])),
            InertiaSpec::Full(m) => Matrix3::from_fn(|i, j| m[i][j]),
        }
    }
}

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
}

/// `[antenna]`: the ring antenna unwound from a tape drum.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AntennaSpec {
    /// μ [kg/m].
    pub tape_linear_density_kg_m: f64,
    /// δ [m].
    pub tape_thickness_m: f64,
    /// b [m].
    pub tape_width_m: f64,
    /// R_k [m].
    pub ring_radius_m: f64,
    /// r0 [m].
    pub drum_core_radius_m: f64,
    /// J_d [kg m²].
    pub drum_inertia_kgm2: f64,
    /// D in B [m].
    pub drum_center_m: [f64; 3],
}

/// `[deployment]`: timing of the drum-angle programme.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeploymentSpec {
    /// t0 [s].
    pub start_s: f64,
    /// T [s].
    pub duration_s: f64,
    /// τ [s].
    pub ramp_s: f64,
    /// "septic" | "cycloidal".
    #[serde(default = "default_shape")]
    pub ramp_shape: String,
}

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
    /// "rk4" | "dop853".
    pub method: String,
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

/// `[torque]`: external torque (zero unless configured).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TorqueSpec {
    /// Constant torque in body axes [N m].
    #[serde(default)]
    pub constant_body_nm: [f64; 3],
}

impl Default for TorqueSpec {
    fn default() -> Self {
        TorqueSpec { constant_body_nm: [0.0; 3] }
    }
}

/// One run, exactly as in a scenario TOML file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    /// Carrier.
    pub spacecraft: SpacecraftSpec,
    /// Ring antenna; `None` = rigid body of fixed geometry.
    #[serde(default)]
    pub antenna: Option<AntennaSpec>,
    /// Deployment timing (ignored without an antenna).
    pub deployment: DeploymentSpec,
    /// Orbit.
    pub orbit: OrbitSpec,
    /// Initial conditions.
    pub initial: InitialSpec,
    /// Integration and output.
    pub simulation: SimulationSpec,
    /// External torque.
    #[serde(default)]
    pub torque: TorqueSpec,
}

fn default_name() -> String {
    "DEPLOYDYN_SC".into()
}
fn default_id() -> String {
    "NONE".into()
}
fn default_shape() -> String {
    "septic".into()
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

/// Integration method.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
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

fn pos(key: &str, v: f64) -> Result<(), CoreError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(CoreError::config(key, v, "must be finite and > 0", "a finite number > 0"))
    }
}
fn nonneg(key: &str, v: f64) -> Result<(), CoreError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(CoreError::config(key, v, "must be finite and >= 0", "a finite number >= 0"))
    }
}
fn finite(key: &str, v: &[f64]) -> Result<(), CoreError> {
    match v.iter().find(|x| !x.is_finite()) {
        None => Ok(()),
        Some(x) => Err(CoreError::config(key, x, "is not finite", "finite numbers")),
    }
}

impl ScenarioSpec {
    /// The paper's numerical example (MODEL-NOTES, "The paper's numerical example").
    pub fn paper() -> Self {
        ScenarioSpec {
            spacecraft: SpacecraftSpec {
                mass_kg: 55.0,
                inertia_kgm2: InertiaSpec::Principal([4.0, 4.0, 6.0]),
                name: default_name(),
                id: default_id(),
            },
            antenna: Some(AntennaSpec {
                tape_linear_density_kg_m: 0.148,
                tape_thickness_m: 0.002,
                tape_width_m: 0.05,
                ring_radius_m: 15.0,
                drum_core_radius_m: 0.2,
                drum_inertia_kgm2: 0.01,
                drum_center_m: [1.0, 0.2, 0.2],
            }),
            deployment: DeploymentSpec { start_s: 0.0, duration_s: 300.0, ramp_s: 50.0, ramp_shape: default_shape() },
            orbit: OrbitSpec {
                altitude_m: 600000.0,
                inclination_deg: 1.0f64.to_degrees(),
                raan_deg: 0.0,
                arg_latitude_deg: 0.0,
            },
            initial: InitialSpec { krylov_angles_deg: [0.0; 3], rate_rel_orbital_rad_s: [0.0; 3] },
            simulation: SimulationSpec {
                t_end_s: 300.0,
                method: "rk4".into(),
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
        }
    }

    /// Parse from JSON text (the binding's exchange format).
    pub fn from_json(text: &str) -> Result<Self, CoreError> {
        serde_json::from_str(text).map_err(|e| CoreError::Parse(e.to_string()))
    }

    /// As JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("scenario serialises")
    }

    /// The integration method.
    pub fn method(&self) -> Result<Method, CoreError> {
        match self.simulation.method.as_str() {
            "rk4" => Ok(Method::Rk4),
            "dop853" => Ok(Method::Dop853),
            m => Err(CoreError::config("simulation.method", format!("{m:?}"), "is unknown", "\"rk4\", \"dop853\"")),
        }
    }

    /// The ramp shape.
    pub fn ramp_shape(&self) -> Result<RampShape, CoreError> {
        match self.deployment.ramp_shape.as_str() {
            "septic" => Ok(RampShape::Septic),
            "cycloidal" => Ok(RampShape::Cycloidal),
            m => Err(CoreError::config(
                "deployment.ramp_shape",
                format!("{m:?}"),
                "is unknown",
                "\"septic\", \"cycloidal\"",
            )),
        }
    }

    /// Number of output rows: `ceil(t_end/Δ) + 1`.
    pub fn n_output_rows(&self) -> u64 {
        let r = self.simulation.t_end_s / self.simulation.output_step_s;
        ((r * (1.0 - GRID_SLACK)).ceil().max(1.0)) as u64 + 1
    }

    /// Output times `0, Δ, 2Δ, …, t_end` (the last interval may be shorter).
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

    /// The ring deployer, if any.
    pub fn ring(&self) -> Result<Option<RingAntenna>, CoreError> {
        let Some(a) = &self.antenna else { return Ok(None) };
        let params = RingAntennaParams {
            tape_linear_density_kg_m: a.tape_linear_density_kg_m,
            tape_thickness_m: a.tape_thickness_m,
            tape_width_m: a.tape_width_m,
            ring_radius_m: a.ring_radius_m,
            drum_core_radius_m: a.drum_core_radius_m,
            drum_inertia_kgm2: a.drum_inertia_kgm2,
            drum_center_m: Vector3::from(a.drum_center_m),
        };
        let timing = DeploymentTiming {
            start_s: self.deployment.start_s,
            duration_s: self.deployment.duration_s,
            ramp_s: self.deployment.ramp_s,
            shape: self.ramp_shape()?,
        };
        RingAntenna::new(params, timing).map(Some)
    }

    /// Core-level validation: everything the engine needs to be finite and physical.
    pub fn validate(&self) -> Result<(), CoreError> {
        let sc = &self.spacecraft;
        pos("spacecraft.mass_kg", sc.mass_kg)?;
        let j = sc.inertia_kgm2.matrix();
        finite("spacecraft.inertia_kgm2", j.as_slice())?;
        if (j - j.transpose()).abs().max() > 1e-9 * j.abs().max() {
            return Err(CoreError::config(
                "spacecraft.inertia_kgm2",
                format!("{:?}", sc.inertia_kgm2),
                "is not symmetric",
                "a symmetric tensor",
            ));
        }
        let eig = SymmetricEigen::new(j).eigenvalues;
        let (mut e0, mut e1, mut e2) = (eig[0], eig[1], eig[2]);
        if e0 > e1 {
            std::mem::swap(&mut e0, &mut e1)
        }
        if e1 > e2 {
            std::mem::swap(&mut e1, &mut e2)
        }
        if e0 > e1 {
            std::mem::swap(&mut e0, &mut e1)
        }
        if !(e0 > 0.0) || e2 > (e0 + e1) * (1.0 + 1e-12) {
            return Err(CoreError::config(
                "spacecraft.inertia_kgm2",
                format!("{:?}", sc.inertia_kgm2),
                "is not a physical inertia tensor",
                "positive principal moments satisfying the triangle inequality",
            ));
        }
        if let Some(a) = &self.antenna {
            pos("antenna.tape_linear_density_kg_m", a.tape_linear_density_kg_m)?;
            pos("antenna.tape_thickness_m", a.tape_thickness_m)?;
            pos("antenna.tape_width_m", a.tape_width_m)?;
            pos("antenna.ring_radius_m", a.ring_radius_m)?;
            pos("antenna.drum_core_radius_m", a.drum_core_radius_m)?;
            nonneg("antenna.drum_inertia_kgm2", a.drum_inertia_kgm2)?;
            finite("antenna.drum_center_m", &a.drum_center_m)?;
            if a.tape_thickness_m >= a.drum_core_radius_m {
                return Err(CoreError::config(
                    "antenna.tape_thickness_m",
                    a.tape_thickness_m,
                    "is not thin against the drum core",
                    format!("< drum_core_radius_m = {}", a.drum_core_radius_m),
                ));
            }
            let d = &self.deployment;
            nonneg("deployment.start_s", d.start_s)?;
            pos("deployment.duration_s", d.duration_s)?;
            pos("deployment.ramp_s", d.ramp_s)?;
            if d.ramp_s > 0.5 * d.duration_s {
                return Err(CoreError::config(
                    "deployment.ramp_s",
                    d.ramp_s,
                    "is too long",
                    format!("<= duration_s/2 = {}", 0.5 * d.duration_s),
                ));
            }
            self.ramp_shape()?;
            let ring = self.ring()?.expect("antenna present");
            let r_outer = ring.kappa_m * ring.phi_a_rad;
            if a.ring_radius_m <= r_outer {
                return Err(CoreError::config(
                    "antenna.ring_radius_m",
                    a.ring_radius_m,
                    "does not exceed the drum's outer winding radius",
                    format!("> {r_outer} m"),
                ));
            }
        }
        let o = &self.orbit;
        pos("orbit.altitude_m", o.altitude_m)?;
        finite("orbit.inclination_deg", &[o.inclination_deg])?;
        finite("orbit.raan_deg", &[o.raan_deg])?;
        finite("orbit.arg_latitude_deg", &[o.arg_latitude_deg])?;
        finite("initial.krylov_angles_deg", &self.initial.krylov_angles_deg)?;
        finite("initial.rate_rel_orbital_rad_s", &self.initial.rate_rel_orbital_rad_s)?;
        finite("torque.constant_body_nm", &self.torque.constant_body_nm)?;
        let s = &self.simulation;
        pos("simulation.t_end_s", s.t_end_s)?;
        pos("simulation.step_s", s.step_s)?;
        pos("simulation.output_step_s", s.output_step_s)?;
        pos("simulation.rtol", s.rtol)?;
        pos("simulation.atol", s.atol)?;
        pos("simulation.max_step_s", s.max_step_s)?;
        pos("simulation.accuracy_rel_threshold", s.accuracy_rel_threshold)?;
        nonneg("simulation.norm_gain_per_s", s.norm_gain_per_s)?;
        let method = self.method()?;
        if s.step_s > s.output_step_s {
            return Err(CoreError::config(
                "simulation.step_s",
                s.step_s,
                "exceeds the output step",
                format!("<= output_step_s = {}", s.output_step_s),
            ));
        }
        if s.output_step_s > s.t_end_s {
            return Err(CoreError::config(
                "simulation.output_step_s",
                s.output_step_s,
                "exceeds the run length",
                format!("<= t_end_s = {}", s.t_end_s),
            ));
        }
        if method == Method::Rk4 && s.norm_gain_per_s * s.step_s >= 2.0 {
            return Err(CoreError::config(
                "simulation.norm_gain_per_s",
                s.norm_gain_per_s,
                "makes the RK4 norm correction unstable",
                format!("< 2/step_s = {}", 2.0 / s.step_s),
            ));
        }
        Ok(())
    }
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
