//! A carried body whose mass properties the user tabulates (docs/model.md, "Carried bodies", table).
//!
//! At sample times `t_i` the user gives, about C1 in B: the first moment S, the inertia tensor
//! Θ^{C1} (six entries; off-diagonals are tensor entries −Σ m x y) and the relative angular
//! momentum K_r^{C1}; the mass is a constant. Each of the twelve quantities is interpolated by
//! its own C² cubic spline with zero end slopes (see [`TableLaw`](crate::mass::law::TableLaw)), so
//! Ṡ, S̈, Θ̇ and K̇_r are the spline's exact derivatives. Before the first row the first row is
//! held, after the last row the last one, with zero derivatives.
//!
//! The derivatives come from the interpolant only: the user's K_r must be consistent with their
//! S and Θ (the motion they describe); nothing here can check that. Positive definiteness is
//! checked only at the rows ([`TableBody::min_eigen_check`]); the spline between rows may
//! overshoot slightly.

use super::BuildCtx;
use crate::error::{fmt_val, CoreError};
use crate::keys::KeyType::*;
use crate::keys::{k, KeyDoc};
use crate::mass::csvtable::read_csv_table;
use crate::mass::interp::{clamped_spline_m, cubic_eval, locate};
use crate::mass::law::Law;
use crate::mass::rigid;
use crate::mass::sketch::{Primitive, Role};
use crate::mass::{CarriedBody, MassProps, MassPropsProvider};
use crate::math::Jet;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// CSV columns of a table body, in this order in [`TableBody::new`]'s `values`.
pub const TABLE_BODY_COLUMNS: [&str; 13] = [
    "t_s",
    "Sx_kgm",
    "Sy_kgm",
    "Sz_kgm",
    "Jxx_kgm2",
    "Jyy_kgm2",
    "Jzz_kgm2",
    "Jxy_kgm2",
    "Jxz_kgm2",
    "Jyz_kgm2",
    "Krx_kgm2_s",
    "Kry_kgm2_s",
    "Krz_kgm2_s",
];

/// A row at which the carrier's inertia plus the table's is not positive definite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InertiaFault {
    /// 1-based row (the file line when loaded from CSV).
    pub row: usize,
    /// Sample time [s].
    pub t_s: f64,
    /// Smallest eigenvalue of the sum [kg m²].
    pub min_eigenvalue_kgm2: f64,
}

/// Mass properties interpolated from a table (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct TableBody {
    mass_kg: f64,
    t_s: Vec<f64>,
    /// Twelve columns of values, in [`TABLE_BODY_COLUMNS`] order after `t_s`.
    y: Vec<Vec<f64>>,
    /// Their spline second derivatives.
    m: Vec<Vec<f64>>,
    /// Row labels for messages (file lines or row numbers).
    rows: Vec<usize>,
}

impl TableBody {
    /// Build from the body mass [kg] (> 0), sample times `t_s` [s] (≥ 2, strictly increasing)
    /// and the twelve value columns in [`TABLE_BODY_COLUMNS`] order after `t_s` (S [kg m],
    /// Θ entries [kg m²], K_r [kg m²/s]). Errors name `key`, `source` and the 1-based row.
    pub fn new(mass_kg: f64, t_s: Vec<f64>, values: Vec<Vec<f64>>, key: &str, source: &str) -> Result<Self, CoreError> {
        let rows: Vec<usize> = (1..=t_s.len()).collect();
        Self::build(mass_kg, t_s, values, key, source, "row", rows)
    }

    /// Load from a CSV file with exactly the columns [`TABLE_BODY_COLUMNS`] (any order); errors
    /// name the file and the 1-based line.
    pub fn from_csv(path: &Path, key: &str, mass_kg: f64) -> Result<Self, CoreError> {
        let tab = read_csv_table(path, key, &TABLE_BODY_COLUMNS, &[])?;
        let mut cols = tab.columns;
        let t = cols.remove(0);
        Self::build(mass_kg, t, cols, key, &path.display().to_string(), "line", tab.lines)
    }

    fn build(
        mass_kg: f64,
        t_s: Vec<f64>,
        y: Vec<Vec<f64>>,
        key: &str,
        source: &str,
        label: &str,
        rows: Vec<usize>,
    ) -> Result<Self, CoreError> {
        if !(mass_kg.is_finite() && mass_kg > 0.0) {
            return Err(CoreError::config(format!("{key}.mass_kg"), mass_kg, "is not a positive mass", "> 0 kg"));
        }
        let n = t_s.len();
        if n < 2 || y.len() != 12 || y.iter().any(|c| c.len() != n) {
            return Err(CoreError::config(
                key,
                source,
                format!("has {n} rows and {} value columns", y.len()),
                "at least two rows of t_s and twelve value columns",
            ));
        }
        for i in 0..n {
            let at = |what: &str| format!("{what} in {source} {label} {}", rows[i]);
            if !t_s[i].is_finite() {
                return Err(CoreError::config(key, t_s[i], at("time is not finite"), "finite t_s"));
            }
            if i > 0 && t_s[i] <= t_s[i - 1] {
                return Err(CoreError::config(key, t_s[i], at("time does not increase"), "strictly increasing t_s"));
            }
            for (j, col) in y.iter().enumerate() {
                if !col[i].is_finite() {
                    return Err(CoreError::config(
                        key,
                        col[i],
                        at(&format!("{} is not finite", TABLE_BODY_COLUMNS[j + 1])),
                        "finite numbers",
                    ));
                }
            }
        }
        let m = y.iter().map(|c| clamped_spline_m(&t_s, c)).collect();
        Ok(TableBody { mass_kg, t_s, y, m, rows })
    }

    /// Body mass [kg].
    pub fn mass_kg(&self) -> f64 {
        self.mass_kg
    }

    /// Sample times [s].
    pub fn times_s(&self) -> &[f64] {
        &self.t_s
    }

    /// The file line (or 1-based row) of sample `i`.
    pub fn row_line(&self, i: usize) -> usize {
        self.rows[i]
    }

    /// The tabulated inertia tensor about C1 at row index `i` (0-based) [kg m²].
    pub fn row_inertia_kgm2(&self, i: usize) -> Matrix3<f64> {
        let y = |k: usize| self.y[k][i];
        Matrix3::new(y(3), y(6), y(7), y(6), y(4), y(8), y(7), y(8), y(5))
    }

    /// First row at which `carrier_inertia_kgm2 + Θ_table` (about C1) is not positive definite
    /// (smallest eigenvalue ≤ 1e-12 of the largest entry), or `None` if every row is.
    pub fn min_eigen_check(&self, carrier_inertia_kgm2: &Matrix3<f64>) -> Option<InertiaFault> {
        for i in 0..self.t_s.len() {
            let sum = carrier_inertia_kgm2 + self.row_inertia_kgm2(i);
            let sym = 0.5 * (sum + sum.transpose());
            let ev = sym.symmetric_eigenvalues().min();
            if !(ev > 1e-12 * sym.abs().max()) {
                return Some(InertiaFault { row: self.rows[i], t_s: self.t_s[i], min_eigenvalue_kgm2: ev });
            }
        }
        None
    }

    /// The twelve interpolated quantities as jets at `t_s`.
    fn jets(&self, t_s: f64) -> [Jet; 12] {
        let n = self.t_s.len();
        let mut out = [Jet::c(0.0); 12];
        if t_s <= self.t_s[0] || t_s >= self.t_s[n - 1] {
            let i = if t_s <= self.t_s[0] { 0 } else { n - 1 };
            for (o, c) in out.iter_mut().zip(&self.y) {
                *o = Jet::c(c[i]);
            }
            return out;
        }
        let i = locate(&self.t_s, t_s);
        for ((o, y), m) in out.iter_mut().zip(&self.y).zip(&self.m) {
            *o = cubic_eval(&self.t_s, y, m, i, t_s);
        }
        out
    }
}

impl MassPropsProvider for TableBody {
    fn mass_props(&self, t_s: f64) -> MassProps {
        let j = self.jets(t_s);
        let mat = |f: fn(&Jet) -> f64| {
            let (xx, yy, zz, xy, xz, yz) = (f(&j[3]), f(&j[4]), f(&j[5]), f(&j[6]), f(&j[7]), f(&j[8]));
            Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
        };
        let vec = |k: usize, f: fn(&Jet) -> f64| Vector3::new(f(&j[k]), f(&j[k + 1]), f(&j[k + 2]));
        MassProps {
            mass_kg: self.mass_kg,
            first_moment_kgm: vec(0, |x| x.v),
            first_moment_dot_kgm_s: vec(0, |x| x.d),
            first_moment_ddot_kgm_s2: vec(0, |x| x.dd),
            inertia_kgm2: mat(|x| x.v),
            inertia_dot_kgm2_s: mat(|x| x.d),
            h_rel_kgm2_s: vec(9, |x| x.v),
            h_rel_dot_kgm2_s2: vec(9, |x| x.d),
        }
    }
    /// First and last sample (inside, every quantity is C²; see [`crate::mass::law::TableLaw`]).
    fn breakpoints_s(&self) -> Vec<f64> {
        vec![self.t_s[0], self.t_s[self.t_s.len() - 1]]
    }
    fn static_after_s(&self) -> f64 {
        self.t_s[self.t_s.len() - 1]
    }
}

impl CarriedBody for TableBody {
    fn law(&self) -> Option<&Law> {
        None
    }
    /// Fraction of the table's time span elapsed, clipped to `[0, 1]`.
    fn progress(&self, t_s: f64) -> f64 {
        let (a, b) = (self.t_s[0], self.t_s[self.t_s.len() - 1]);
        ((t_s - a) / (b - a)).clamp(0.0, 1.0)
    }
    fn coordinate_name(&self) -> Option<&'static str> {
        None
    }
    fn motion_span_s(&self) -> (f64, f64) {
        (self.t_s[0], self.t_s[self.t_s.len() - 1])
    }
    /// The centre of mass S(t)/m from the same splines the mass properties come from.
    fn sketch(&self, t_s: f64) -> Vec<Primitive> {
        let c = self.mass_props(t_s).first_moment_kgm / self.mass_kg;
        vec![Primitive::new("(table body, centre of mass S/m)", Role::Diamond, 7.0, false, vec![c])]
    }
}

// ---- the scenario side: `kind = "table"` --------------------------------------------------

/// What the kind is called in titles ("a tabulated body deployment").
pub const TITLE: &str = "tabulated body";

/// `kind = "table"`: mass properties about C1 from a CSV table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableSpec {
    /// Unique body name.
    pub name: String,
    /// Mass [kg] (constant).
    pub mass_kg: f64,
    /// CSV of the mass properties about C1 in B ([`TABLE_BODY_COLUMNS`]).
    pub file: String,
}

/// The table body's own key.
const OWN_KEYS: &[KeyDoc] =
    &[k("bodies.*.file", Path, "", "CSV of mass properties about C1: t_s,Sx_kgm,...,Jxx_kgm2,...,Krx_kgm2_s,...")
        .req()];

/// The table body's schema rows.
pub const KEYS: &[&[KeyDoc]] = &[rigid::MASS_KEYS, OWN_KEYS];

/// Check every rule of a table body and build it: the file's rows, and at every row an inertia
/// about C1 that keeps carrier + table positive definite.
pub fn build(s: &TableSpec, b: &BuildCtx) -> Result<TableBody, CoreError> {
    let c = &b.ctx;
    c.f("mass_kg", s.mass_kg)?;
    let path = crate::mass::resolve(b.base_dir, &s.file);
    let tb = TableBody::from_csv(&path, &c.shown("file"), s.mass_kg)?;
    if let Some(f) = tb.min_eigen_check(&b.carrier_inertia_kgm2) {
        return Err(c.err(
            "file",
            format!("row {} (t = {} s)", f.row, fmt_val(f.t_s)),
            format!(
                "gives, with the carrier, an inertia about C1 that is not positive definite (smallest eigenvalue {})",
                fmt_val(f.min_eigenvalue_kgm2)
            ),
            "table inertias that keep carrier + table positive definite at every row",
        ));
    }
    Ok(tb)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mass::hinge::Hinge;
    use crate::mass::law::{RampLaw, RampShape};
    use crate::mass::rigid::RigidBody;
    use crate::mass::testutil::{cloud, cloud_props, fmt_e, max_rel_diff, worst_fd_errors};
    use std::fmt::Write as _;

    fn hinge() -> Hinge {
        let pts = cloud();
        let (m, c0, i0) = cloud_props(&pts);
        let law = Law::Ramp(RampLaw { start_s: 1.0, duration_s: 40.0, ramp_s: 12.0, shape: RampShape::Septic });
        Hinge::new(
            RigidBody { mass_kg: m, inertia_kgm2: i0, cm_m: c0 },
            Vector3::new(0.5, -0.4, 0.3),
            Vector3::new(0.3, 1.0, -0.4),
            2.4,
            law,
        )
    }

    fn row_values(p: &MassProps) -> [f64; 12] {
        let (s, j, k) = (p.first_moment_kgm, p.inertia_kgm2, p.h_rel_kgm2_s);
        [s.x, s.y, s.z, j[(0, 0)], j[(1, 1)], j[(2, 2)], j[(0, 1)], j[(0, 2)], j[(1, 2)], k.x, k.y, k.z]
    }

    fn temp(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("deploydyn-table-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    /// Write the hinge's own properties at 10 ms rows to a CSV file, load it, compare.
    fn hinge_table() -> (Hinge, TableBody) {
        let h = hinge();
        let mut text = String::from("# hinge written at 10 ms\n");
        text.push_str(&TABLE_BODY_COLUMNS.join(","));
        text.push('\n');
        for i in 0..=4200 {
            let t = i as f64 * 0.01;
            let v = row_values(&h.mass_props(t));
            let _ = write!(text, "{t}");
            for x in v {
                let _ = write!(text, ",{x}");
            }
            text.push('\n');
        }
        let path = temp("hinge.csv");
        std::fs::write(&path, text).unwrap();
        let tb = TableBody::from_csv(&path, "bodies[0]", h.body.mass_kg).unwrap();
        (h, tb)
    }

    #[test]
    fn reproduces_the_hinge_it_was_written_from() {
        let (h, tb) = hinge_table();
        let mut worst = [0.0f64; 7];
        let scale = {
            let mut s = [0.0f64; 7];
            for i in 0..400 {
                let p = h.mass_props(0.1 * i as f64 + 0.003);
                let v = [
                    p.first_moment_kgm.norm(),
                    p.first_moment_dot_kgm_s.norm(),
                    p.first_moment_ddot_kgm_s2.norm(),
                    p.inertia_kgm2.abs().max(),
                    p.inertia_dot_kgm2_s.abs().max(),
                    p.h_rel_kgm2_s.norm(),
                    p.h_rel_dot_kgm2_s2.norm(),
                ];
                for k in 0..7 {
                    s[k] = s[k].max(v[k]);
                }
            }
            s
        };
        for i in 0..2000 {
            let t = -1.0 + 0.02237 * i as f64;
            let d = max_rel_diff(&tb.mass_props(t), &h.mass_props(t), &scale);
            for k in 0..7 {
                worst[k] = worst[k].max(d[k]);
            }
        }
        println!("table body vs hinge, max error / max magnitude (S,S',S'',Θ,Θ',K,K') {}", fmt_e(&worst));
        assert!(worst[0] < 1e-9 && worst[3] < 1e-9 && worst[5] < 1e-8, "{worst:?}");
        assert!(worst[1] < 1e-6 && worst[4] < 1e-6 && worst[6] < 1e-5 && worst[2] < 1e-4, "{worst:?}");
        assert_eq!(crate::mass::KindName::kind(&tb), "table");
        assert_eq!(tb.motion_span_s(), (0.0, 42.0));
        assert_eq!(tb.progress(21.0), 0.5);
        assert_eq!(tb.progress(-3.0), 0.0);
        assert!(tb.law().is_none() && tb.coordinate_name().is_none());
        // held outside the table, with zero derivatives
        let (a, b) = (tb.mass_props(50.0), h.mass_props(42.0));
        assert!((a.inertia_kgm2 - b.inertia_kgm2).abs().max() < 1e-12 && a.h_rel_dot_kgm2_s2 == Vector3::zeros());
    }

    /// Inside one interval the spline is a cubic, so an 8th-order difference with its stencil in
    /// that interval is exact up to round-off.
    #[test]
    fn derivatives_match_high_order_finite_differences() {
        let (_, tb) = hinge_table();
        let f = |t: f64| tb.mass_props(t);
        let times: Vec<f64> = (0..25).map(|i| 0.005 + 0.01 * (67 * i + 13) as f64).collect(); // interval midpoints inside (0, 42)
        let rel = worst_fd_errors(&f, &times, 1e-3);
        println!("table body FD rel errors S' {:.2e} S'' {:.2e} Θ' {:.2e} K' {:.2e}", rel[0], rel[1], rel[2], rel[3]);
        assert!(rel.iter().all(|&x| x < 1e-7), "{rel:?}");
    }

    /// The drawn centre of mass is the table's own: at every sample time (where the spline
    /// passes through the rows) the sketch's point equals the row's S divided by the mass.
    #[test]
    fn sketch_is_the_tabulated_centre_of_mass_at_the_rows() {
        let t = vec![0.0, 1.0, 2.5, 4.0];
        let mut v = vec![vec![0.0; 4]; 12];
        for (i, &ti) in t.iter().enumerate() {
            v[0][i] = 2.0 * (0.3 + 0.5 * ti); // S = m c with m = 2 kg, c moving along x
            v[1][i] = 2.0 * 0.05;
            v[2][i] = 2.0 * (0.2 - 0.1 * ti * ti);
            for col in &mut v[3..6] {
                col[i] = 1.0 + ti; // positive moments
            }
        }
        let tb = TableBody::new(2.0, t.clone(), v, "bodies.truss.file", "rows").unwrap();
        for &ti in &t {
            let p = tb.sketch(ti);
            assert_eq!(p.len(), 1);
            let c = p[0].points_m[0];
            let want = [0.3 + 0.5 * ti, 0.05, 0.2 - 0.1 * ti * ti];
            for k in 0..3 {
                assert!((c[k] - want[k]).abs() < 1e-14, "t = {ti}: {c:?} vs {want:?}");
            }
        }
    }

    #[test]
    fn rejects_bad_rows_and_finds_indefinite_inertia() {
        let t = vec![0.0, 1.0, 2.0];
        let good = || vec![vec![0.0; 3]; 12];
        let mut v = good();
        v[4][2] = f64::NAN;
        let e = TableBody::new(1.0, t.clone(), v, "bodies[2]", "tab.csv").unwrap_err().to_string();
        assert!(e.contains("Jyy_kgm2") && e.contains("tab.csv row 3") && e.contains("bodies[2]"), "{e}");
        let e = TableBody::new(1.0, vec![0.0, 1.0, 1.0], good(), "b", "tab.csv").unwrap_err().to_string();
        assert!(e.contains("does not increase") && e.contains("row 3"), "{e}");
        // a file: non-increasing time is caught with its line
        let path = temp("bad.csv");
        let mut text = TABLE_BODY_COLUMNS.join(",") + "\n";
        text += "0,0,0,0,1,1,1,0,0,0,0,0,0\n2,0,0,0,1,1,1,0,0,0,0,0,0\n1,0,0,0,1,1,1,0,0,0,0,0,0\n";
        std::fs::write(&path, &text).unwrap();
        let e = TableBody::from_csv(&path, "b", 1.0).unwrap_err().to_string();
        assert!(e.contains("bad.csv") && e.contains("line 4"), "{e}");
        // inertia: row 2 has Jxx = −5, the carrier has 4
        let mut v = good();
        for c in &mut v[3..6] {
            *c = vec![1.0, 1.0, 1.0];
        }
        v[3][1] = -5.0;
        let tb = TableBody::new(1.0, t, v, "b", "x").unwrap();
        let f = tb.min_eigen_check(&Matrix3::from_diagonal(&Vector3::new(4.0, 4.0, 6.0))).unwrap();
        assert_eq!((f.row, f.t_s), (2, 1.0));
        assert!((f.min_eigenvalue_kgm2 + 1.0).abs() < 1e-12);
        assert!(tb.min_eigen_check(&Matrix3::from_diagonal(&Vector3::new(6.0, 4.0, 6.0))).is_none());
    }
}
