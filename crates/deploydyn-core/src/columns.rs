//! The column names of a run's output table: the fixed ones and those of the carried bodies, and
//! the rule that they are unique (a body's name must not repeat a column of the run).

use crate::error::{fmt_str, CoreError};
use crate::mass::bodies::Bodies;

/// The first 27 column names of the output table (the 0.1 `timeseries.csv` contract; a run
/// appends more, listed in `RunOutput::columns`).
pub const COLUMNS: [&str; 27] = [
    "t_s",
    "q0",
    "q1",
    "q2",
    "q3",
    "roll_deg",
    "pitch_deg",
    "yaw_deg",
    "wx_rad_s",
    "wy_rad_s",
    "wz_rad_s",
    "psi_rad",
    "s_m",
    "rk_m",
    "Jxx_kgm2",
    "Jyy_kgm2",
    "Jzz_kgm2",
    "Jxy_kgm2",
    "Jxz_kgm2",
    "Jyz_kgm2",
    "Krx_kgm2_s",
    "Kry_kgm2_s",
    "Krz_kgm2_s",
    "KNx_kgm2_s",
    "KNy_kgm2_s",
    "KNz_kgm2_s",
    "dKN_kgm2_s",
];
/// Number of base output columns.
pub const N_COLUMNS: usize = COLUMNS.len();

/// Columns appended after the 27 base columns on every run: the position of the system centre
/// of mass C relative to C1 in B [m].
pub const CM_COLUMNS: [&str; 3] = ["rCx_m", "rCy_m", "rCz_m"];
/// Columns of the system mass-property table (`RunOptions::massprops`): mass, the centre of
/// mass C relative to C1, Θ^C, dΘ^C/dt and K_r^C, dK_r^C/dt (B axes, derivatives taken in B),
/// at the output times — a prescribed-inertia input for other simulators.
pub const MASSPROPS_COLUMNS: [&str; 23] = [
    "t_s",
    "mass_kg",
    "rCx_m",
    "rCy_m",
    "rCz_m",
    "Jxx_kgm2",
    "Jyy_kgm2",
    "Jzz_kgm2",
    "Jxy_kgm2",
    "Jxz_kgm2",
    "Jyz_kgm2",
    "Jxx_dot_kgm2_s",
    "Jyy_dot_kgm2_s",
    "Jzz_dot_kgm2_s",
    "Jxy_dot_kgm2_s",
    "Jxz_dot_kgm2_s",
    "Jyz_dot_kgm2_s",
    "Krx_kgm2_s",
    "Kry_kgm2_s",
    "Krz_kgm2_s",
    "Krx_dot_kgm2_s2",
    "Kry_dot_kgm2_s2",
    "Krz_dot_kgm2_s2",
];

/// Columns appended when the gravity-gradient torque is on.
pub const GG_COLUMNS: [&str; 5] = ["Tgx_nm", "Tgy_nm", "Tgz_nm", "jacobi_j", "zenith_angle_deg"];

/// Every output column of a run with `bodies`, in order: the 27 base columns, the centre of
/// mass, each body's, and the gravity-gradient columns when that torque is on.
pub fn run_columns(bodies: &Bodies, gravity_gradient: bool) -> Vec<String> {
    let mut columns: Vec<String> = COLUMNS.iter().map(|c| c.to_string()).collect();
    columns.extend(CM_COLUMNS.iter().map(|c| c.to_string()));
    columns.extend(bodies.columns());
    if gravity_gradient {
        columns.extend(GG_COLUMNS.iter().map(|c| c.to_string()));
    }
    columns
}

/// Refuse a body whose columns repeat one of the run's (a hinge named `zenith` under gravity
/// gradient would write a second `zenith_angle_deg`): the error names the body.
pub fn check_unique(bodies: &Bodies, gravity_gradient: bool) -> Result<(), CoreError> {
    let mut fixed: Vec<&str> = COLUMNS.iter().chain(CM_COLUMNS.iter()).copied().collect();
    if gravity_gradient {
        fixed.extend(GG_COLUMNS.iter().copied());
    }
    let mut seen: Vec<(String, String)> = fixed.iter().map(|c| (c.to_string(), "the run".to_string())).collect();
    for b in &bodies.items {
        for c in b.columns() {
            if let Some((_, owner)) = seen.iter().find(|(s, _)| *s == c) {
                return Err(CoreError::config(
                    format!("bodies.{}.name", b.name),
                    fmt_str(&b.name),
                    format!("gives the column {c}, which {owner} already writes"),
                    "a body name whose columns are unique among the run's columns",
                ));
            }
            seen.push((c, format!("body {}", b.name)));
        }
    }
    Ok(())
}
