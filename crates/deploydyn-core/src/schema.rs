//! The scenario schema: every key of the TOML contract with its type, unit, default, bounds or
//! choices and a one-line description ([`KeyDoc`] rows). It is the single source of the per-key
//! rules: validation reads the bounds from it, and the Python package builds its key table,
//! `deploydyn config show`, the README reference table and the JSON Schema from
//! [`crate::scenario::schema_json`].
//!
//! The rows live with what they describe: the top-level keys here, the `[antenna]` and
//! `[deployment]` shorthand in [`crate::mass::kinds::ring`], and each body kind's keys in its own
//! file under [`crate::mass::kinds`]. [`keys`] assembles them once; a body key shared by several
//! kinds (the tape keys, the rigid-body keys, the law keys) is one row whose `kinds` lists them.
//!
//! Paths: top-level keys are `table.key`; keys of the `[[bodies]]` array of tables are written
//! `bodies.*.key` (in messages `*` is the body's name), law keys `bodies.*.law.key`.

use crate::error::{fmt_val, CoreError};
use crate::keys::KeyType::*;
use crate::keys::{k, DefaultValue};
pub use crate::keys::{KeyDoc, KeyType, MAX_LENGTH_M, MAX_MASS_KG, MIN_MASS_KG};
use crate::mass::kinds;
use std::sync::OnceLock;

/// Body axes for `output.zenith_axis`.
pub const AXES: &[&str] = &["+x", "-x", "+y", "-y", "+z", "-z"];

/// The carrier's keys (first in the table).
const SPACECRAFT_KEYS: &[KeyDoc] = &[
    k("spacecraft.mass_kg", Float, "kg", "carrier mass (bus + drum, without tape)").ge(MIN_MASS_KG).le(MAX_MASS_KG),
    k("spacecraft.inertia_kgm2", Inertia, "kg m^2", "carrier inertia about C1: principal moments or a 3x3 tensor"),
    k("spacecraft.name", Str, "", "object name written to outputs (CCSDS OBJECT_NAME)")
        .extra("non-empty printable ASCII"),
    k(
        "spacecraft.size_m",
        Vec3,
        "m",
        "edges of the carrier's box along B x, y, z, centred on C1 (drawing; a body entering it warns)",
    ),
    k("spacecraft.id", Str, "", "object identifier written to outputs (CCSDS OBJECT_ID)")
        .extra("non-empty printable ASCII"),
];

/// The top-level keys after the `[antenna]` / `[deployment]` shorthand.
const TOP_KEYS: &[KeyDoc] = &[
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
    k(
        "output.target_window_s",
        Float,
        "s",
        "closing window [t_end - W, t_end] over which max_attitude_error_deg is taken (needs target_krylov_deg)",
    )
    .gt(0.0),
];

/// Every key of the scenario contract, in the order of `config show`: the top-level keys, then
/// the body keys (`name`, `kind`, each kind's keys in the order of the list of kinds, a shared
/// key where it first appears, the law keys last).
pub fn keys() -> &'static [KeyDoc] {
    static TABLE: OnceLock<Vec<KeyDoc>> = OnceLock::new();
    TABLE.get_or_init(assemble)
}

fn assemble() -> Vec<KeyDoc> {
    let mut out: Vec<KeyDoc> = vec![];
    out.extend_from_slice(SPACECRAFT_KEYS);
    out.extend_from_slice(kinds::ring::SHORTHAND_KEYS);
    out.extend_from_slice(TOP_KEYS);
    out.extend(kinds::COMMON_KEYS.iter().map(|r| KeyDoc { kinds: kinds::KIND_NAMES, ..*r }));
    let mut body: Vec<(KeyDoc, Vec<&'static str>)> = vec![];
    for (kind, groups) in kinds::KIND_KEYS {
        for row in groups.iter().flat_map(|g| g.iter()) {
            match body.iter_mut().find(|(r, _)| r.path == row.path) {
                Some((_, ks)) => ks.push(kind),
                None => body.push((*row, vec![kind])),
            }
        }
    }
    // Stable: the law keys (shared by every moving kind) after the kinds' own keys.
    body.sort_by_key(|(r, _)| r.path.starts_with("bodies.*.law."));
    for (row, ks) in body {
        // Leaked once per process (the table is built once): rows keep `&'static` kind lists.
        let ks: &'static [&'static str] = Box::leak(ks.into_boxed_slice());
        out.push(KeyDoc { kinds: ks, ..row });
    }
    out
}

/// The schema entry of a path (`bodies.<name>.x` is looked up as `bodies.*.x`).
pub fn key(path: &str) -> Option<&'static KeyDoc> {
    keys().iter().find(|k| k.path == path)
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

/// The default written in a row (body keys), as JSON.
pub fn row_default(kd: &KeyDoc) -> Option<serde_json::Value> {
    kd.default.map(DefaultValue::to_json)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::{fmt_g4, fmt_num, fmt_str, fmt_val};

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
        let paths: std::collections::HashSet<_> = keys().iter().map(|k| k.path).collect();
        assert_eq!(paths.len(), keys().len(), "duplicate schema paths");
        let angle = key("bodies.*.angle_deg").expect("hinge key");
        assert_eq!(angle.kinds, &["hinge"]);
        let tape = key("bodies.*.tape_thickness_m").expect("tape key");
        assert_eq!(tape.kinds, &["ring", "boom"]);
        let law = key("bodies.*.law.shape").expect("law key");
        assert_eq!(law.kinds, &["ring", "boom", "hinge", "slide"]);
        let mass = key("bodies.*.mass_kg").expect("mass key");
        assert_eq!(mass.kinds, &["hinge", "slide", "table"]);
    }
}
