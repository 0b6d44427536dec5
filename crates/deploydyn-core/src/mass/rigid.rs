//! What every rigid carried body shares (the hinge's and the slide's body, the table body's
//! mass): the inertia given as moments or a tensor and its physical checks, a rigid body's mass
//! properties about C1, and their schema rows and rules.

use super::ctx::Ctx;
use super::MassProps;
use crate::error::{fmt_val, CoreError};
use crate::keys::KeyType::*;
use crate::keys::{k, KeyDoc, MAX_MASS_KG, MIN_MASS_KG};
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

/// Mass properties of a rigid body of its own: mass, centre of mass and inertia about it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidBody {
    /// Mass [kg] (> 0).
    pub mass_kg: f64,
    /// Inertia tensor about the body's own centre of mass, B axes, stowed pose [kg m²]
    /// (symmetric; off-diagonals are tensor entries −Σ m x y).
    pub inertia_kgm2: Matrix3<f64>,
    /// Centre of mass in B relative to C1, stowed pose [m].
    pub cm_m: Vector3<f64>,
}

/// Mass properties about C1 of a rigid body with centre of mass `c` (jets per component) [m],
/// own inertia `i` [kg m²] with derivative `i_dot` [kg m²/s], angular velocity relative to B
/// `w` [rad/s] and its derivative `w_dot` [rad/s²]:
/// `S = m c`, `Θ = I + m(|c|²E − ccᵀ)`, `K_r = I ω + m c × ċ` and their exact derivatives.
#[allow(clippy::too_many_arguments)]
pub fn rigid_body_props(
    m: f64,
    c: Vector3<f64>,
    c_dot: Vector3<f64>,
    c_ddot: Vector3<f64>,
    i: Matrix3<f64>,
    i_dot: Matrix3<f64>,
    w: Vector3<f64>,
    w_dot: Vector3<f64>,
) -> MassProps {
    let e = Matrix3::identity();
    MassProps {
        mass_kg: m,
        first_moment_kgm: m * c,
        first_moment_dot_kgm_s: m * c_dot,
        first_moment_ddot_kgm_s2: m * c_ddot,
        inertia_kgm2: i + m * (c.dot(&c) * e - c * c.transpose()),
        inertia_dot_kgm2_s: i_dot + m * (2.0 * c.dot(&c_dot) * e - c_dot * c.transpose() - c * c_dot.transpose()),
        h_rel_kgm2_s: i * w + m * c.cross(&c_dot),
        h_rel_dot_kgm2_s2: i_dot * w + i * w_dot + m * c.cross(&c_ddot),
    }
}

/// Check an inertia given as moments or a tensor: finite, symmetric, positive definite, and
/// satisfying the triangle inequalities of a physical body. `shown` names the key, `allowed` is
/// its row's text.
pub fn check_inertia(
    shown: &str,
    allowed: &str,
    inertia: &InertiaSpec,
    allow_flat: bool,
) -> Result<Matrix3<f64>, CoreError> {
    let allowed = allowed.to_string();
    let text = match inertia {
        InertiaSpec::Principal(d) => format!("{d:?}"),
        InertiaSpec::Full(m) => format!("{m:?}"),
    };
    let bad = |problem: String| Err(CoreError::config(shown, &text, problem, allowed.clone()));
    let j = inertia.matrix();
    for (i, x) in j.iter().enumerate() {
        if !x.is_finite() {
            return Err(CoreError::config(format!("{shown}[{}]", i), fmt_val(*x), "is not finite", allowed.clone()));
        }
    }
    let scale = j.abs().max();
    if scale > 1e12 {
        return bad(format!("has entries above 1e12 kg m^2 ({})", fmt_val(scale)));
    }
    if let InertiaSpec::Principal(d) = inertia {
        for (i, m) in d.iter().enumerate() {
            if !(*m > 0.0 || (allow_flat && *m == 0.0)) {
                let rule =
                    if allow_flat { "must be >= 0 (0 for a point mass or a thin rod's axis)" } else { "must be > 0" };
                return Err(CoreError::config(format!("{shown}[{i}]"), fmt_val(*m), rule, allowed.clone()));
            }
        }
    }
    for (r, c) in [(0, 1), (0, 2), (1, 2)] {
        if (j[(r, c)] - j[(c, r)]).abs() > 1e-9 * scale {
            return bad(format!(
                "is not symmetric: [{r}][{c}]={} but [{c}][{r}]={} (relative tolerance 1e-9)",
                fmt_val(j[(r, c)]),
                fmt_val(j[(c, r)])
            ));
        }
    }
    let sym = (j + j.transpose()) * 0.5;
    let mut e: Vec<f64> = SymmetricEigen::new(sym).eigenvalues.iter().copied().collect();
    e.sort_by(|a, b| a.total_cmp(b));
    if !(e[0] > 0.0 || (allow_flat && e[0] >= -1e-12 * scale)) {
        return bad(if allow_flat {
            format!("is not positive semi-definite (eigenvalues {e:?})")
        } else {
            format!("is not positive definite (eigenvalues {e:?})")
        });
    }
    let total = e.iter().map(|x| x.abs()).sum::<f64>();
    if e[2] > e[0] + e[1] + 1e-12 * total {
        return bad(format!(
            "violates the triangle inequality: the largest principal moment {} exceeds the sum of the other two ({})",
            fmt_val(e[2]),
            fmt_val(e[0] + e[1])
        ));
    }
    Ok(sym)
}

/// The mass key (hinge, slide, table).
pub const MASS_KEYS: &[KeyDoc] =
    &[k("bodies.*.mass_kg", Float, "kg", "body mass").ge(MIN_MASS_KG).le(MAX_MASS_KG).req()];

/// The rigid body's inertia and centre of mass (hinge, slide).
pub const RIGID_KEYS: &[KeyDoc] = &[
    k("bodies.*.inertia_kgm2", Inertia, "kg m^2", "inertia about the body's own centre of mass, B axes, stowed pose")
        .req(),
    k("bodies.*.cm_m", Vec3, "m", "the body's centre of mass in B (about C1), stowed pose").req(),
];

/// The drawing size of a panel or a box (hinge, slide).
pub const SIZE_KEYS: &[KeyDoc] = &[k("bodies.*.size_m", Vec2, "m", "panel or box size, for drawing only")];

/// Check the rigid-body keys (`mass_kg`, `inertia_kgm2`, `cm_m`) and build the body.
pub fn rigid(c: &Ctx, mass_kg: f64, inertia: &InertiaSpec, cm: &[f64; 3]) -> Result<RigidBody, CoreError> {
    c.f("mass_kg", mass_kg)?;
    c.vec("cm_m", cm)?;
    let j = check_inertia(&c.shown("inertia_kgm2"), &c.allowed("inertia_kgm2"), inertia, true)?;
    Ok(RigidBody { mass_kg, inertia_kgm2: j, cm_m: Vector3::from(*cm) })
}

/// Check an optional drawing size.
pub fn check_size(c: &Ctx, size: &Option<[f64; 2]>) -> Result<(), CoreError> {
    match size {
        Some(sz) => c.vec("size_m", sz),
        None => Ok(()),
    }
}
