//! Contract tests of the engine through its public API: the 0.1 output is reproduced bit for
//! bit, the `[antenna]` shorthand and `[[bodies]]` agree, torqued runs satisfy the momentum
//! balance and an analytic solution, table bodies and table laws reproduce the bodies they were
//! written from, scenario warnings and errors, the gravity-gradient summary, and cancellation.
//! Every test states its tolerance and the value measured when it was written. Run with
//! `--release` (the whole file takes a few seconds).

use deploydyn_core::mass::hinge::HingeSpec;
use deploydyn_core::mass::kinds::BodySpec;
use deploydyn_core::mass::law::{Law, RampLaw, RampShape};
use deploydyn_core::mass::law::{LawShape, LawSpec};
use deploydyn_core::mass::table::TableSpec;
use deploydyn_core::mass::table::TABLE_BODY_COLUMNS;
use deploydyn_core::mass::MassPropsProvider;
use deploydyn_core::scenario::{InertiaSpec, Method};
use deploydyn_core::sim::{run_opts, RunOptions};
use deploydyn_core::{run, CoreError, RunOutput, RunStatus, ScenarioSpec};
use serde_json::json;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

// ---------------------------------------------------------------------------------------------
// helpers

/// The 27 column names of the 0.1 `timeseries.csv`.
const COLUMNS_0_1: [&str; 27] = [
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

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

fn fnv_update(mut h: u64, x: f64) -> u64 {
    for b in x.to_bits().to_le_bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(FNV_PRIME);
    }
    h
}

/// 64-bit FNV-1a over the little-endian bytes of `f64::to_bits`, row-major, of the first 27
/// values of every row, plus one hash per column (for locating a difference).
fn fnv27(rows: &[&[f64]]) -> (u64, [u64; 27]) {
    let mut all = FNV_OFFSET;
    let mut cols = [FNV_OFFSET; 27];
    for r in rows {
        for (j, &x) in r[..27].iter().enumerate() {
            all = fnv_update(all, x);
            cols[j] = fnv_update(cols[j], x);
        }
    }
    (all, cols)
}

fn rows(out: &RunOutput) -> Vec<&[f64]> {
    out.data.chunks(out.columns.len()).collect()
}

/// The values of column `name` over the rows.
fn column(out: &RunOutput, name: &str) -> Vec<f64> {
    let j = out.columns.iter().position(|c| c == name).unwrap_or_else(|| panic!("no column {name}"));
    rows(out).iter().map(|r| r[j]).collect()
}

/// The paper scenario run by `method` (everything else as in [`ScenarioSpec::paper`]).
fn paper(method: Method) -> ScenarioSpec {
    let mut s = ScenarioSpec::paper();
    s.simulation.method = method;
    s
}

/// The paper carrier without the ring.
fn rigid() -> ScenarioSpec {
    let mut s = ScenarioSpec::paper();
    s.antenna = None;
    s.deployment = None;
    s
}

/// A per-process scratch directory under /tmp.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("deploydyn-contract-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// A septic law as a scenario `[bodies.law]`.
fn septic(start_s: f64, duration_s: f64, ramp_s: f64) -> LawSpec {
    LawSpec {
        start_s,
        duration_s: Some(duration_s),
        ramp_s: Some(ramp_s),
        shape: LawShape::Septic,
        file: None,
        knots: None,
    }
}

/// The +x panel of the staged scenario: 2 kg, turned 90 deg about +y through [0.25, 0, 0.25].
fn panel(law: LawSpec) -> HingeSpec {
    HingeSpec {
        name: "panel_px".into(),
        mass_kg: 2.0,
        inertia_kgm2: InertiaSpec::Principal([0.05, 0.02, 0.07]),
        cm_m: [0.3, 0.0, 0.25],
        hinge_point_m: [0.25, 0.0, 0.25],
        hinge_axis: [0.0, 1.0, 0.0],
        angle_deg: 90.0,
        size_m: None,
        law,
    }
}

/// The rigid paper carrier with one panel, RK4 h = 1 ms to 40 s, output every 0.1 s, a small
/// initial rate so the panel's reaction couples into all three axes.
fn one_panel(body: BodySpec) -> ScenarioSpec {
    let mut s = rigid();
    s.bodies = vec![body];
    s.simulation.t_end_s = 40.0;
    s.initial.rate_rel_orbital_rad_s = [0.002, 0.001, -0.003];
    s
}

/// max over rows and the three axes of |ω_a − ω_b| [rad/s].
fn max_rate_diff(a: &RunOutput, b: &RunOutput) -> f64 {
    assert_eq!(a.summary.n_rows, b.summary.n_rows);
    let mut worst = 0.0f64;
    for c in ["wx_rad_s", "wy_rad_s", "wz_rad_s"] {
        for (x, y) in column(a, c).iter().zip(column(b, c)) {
            worst = worst.max((x - y).abs());
        }
    }
    worst
}

// ---------------------------------------------------------------------------------------------
// 1. the 0.1 contract

/// Rows of the 0.1 paper runs (`ceil(300/0.1) + 1`).
const REF_ROWS: usize = 3001;
/// FNV-1a of the 27 columns of the 0.1 paper run, RK4 h = 1e-3 (/tmp/ref01/paper_rk4.csv).
const REF_RK4: u64 = 0x3fdd_ccbc_1f9b_1ba0;
/// The same for DOP853 rtol = 1e-12 (/tmp/ref01/paper_dop853.csv).
const REF_DOP853: u64 = 0xe33e_db5b_f5e1_dd6a;
/// Per-column FNV-1a of the 0.1 RK4 run (diagnostics: which column differs).
const REF_RK4_COLS: [u64; 27] = [
    0x39316aefcfe97c70,
    0x8c411a8f8f0267ae,
    0x235c1327e8dac1fa,
    0x3e14ffd7c8c1c24b,
    0x394792bc7265de16,
    0x2886974e6b0b3aa7,
    0x718e632c93cab045,
    0x497317318dbc7691,
    0x6ca90f0777760185,
    0x0574b954dd711681,
    0xae3502e5872bf05d,
    0x8bb2581a092495d1,
    0xe8e0ccf379fbdca0,
    0xbb4f9784d4556c5d,
    0xb0fa81b2fafce0df,
    0x377eaacb0b973b9f,
    0x57ee103d461626c2,
    0x78a7a986e1350ab2,
    0x78a7a986e1350ab2,
    0xc5f3afe34e9e59db,
    0x30e6590e2c8d0cc5,
    0x00e0ec82c2d58e62,
    0xe05ca8ab63f9802c,
    0xf9bf49b87a2c507a,
    0x3414b0f396817b5e,
    0x3a8a1372449c6f80,
    0xd48010b6a56ca4f1,
];
/// Per-column FNV-1a of the 0.1 DOP853 run.
const REF_DOP853_COLS: [u64; 27] = [
    0x39316aefcfe97c70,
    0x9fefcbc740ecdc92,
    0xc53e284c0fe82426,
    0x6c45479dd0ec28b9,
    0x7b441aeccb25f820,
    0xbc88a299658f8360,
    0x2204f3d512121d21,
    0x785868e12aad31dd,
    0x61908b5a2b024fbb,
    0x90835dc8abb6e516,
    0xbdd2f65ae2fc626a,
    0x8bb2581a092495d1,
    0xe8e0ccf379fbdca0,
    0xbb4f9784d4556c5d,
    0xb0fa81b2fafce0df,
    0x377eaacb0b973b9f,
    0x57ee103d461626c2,
    0x78a7a986e1350ab2,
    0x78a7a986e1350ab2,
    0xc5f3afe34e9e59db,
    0x30e6590e2c8d0cc5,
    0x00e0ec82c2d58e62,
    0xe05ca8ab63f9802c,
    0x2e44855f8b9e6e31,
    0xa7f990244a58c8bf,
    0xcc153cc22fc80e98,
    0x9fa467b3aeca0f24,
];

/// Parse a 0.1 CSV (header + rows of Python reprs, which round-trip exactly).
fn read_ref_csv(path: &str) -> Option<(Vec<String>, Vec<Vec<f64>>)> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header = lines.next()?.split(',').map(|s| s.trim().to_string()).collect();
    let data = lines.map(|l| l.split(',').map(|x| x.trim().parse::<f64>().unwrap()).collect()).collect();
    Some((header, data))
}

/// The 0.1 paper outputs, RK4 h = 1e-3 and DOP853 rtol = 1e-12: the first 27 columns carry the
/// 0.1 names and the run's FNV-1a hash over their bits equals that of the 0.1 CSV.
/// Tolerance: none (bit-identical). Measured: both hashes equal (RK4 0x3fddccbc1f9b1ba0, DOP853
/// 0xe33edb5bf5e1dd6a, 3001 rows each; the Rust hash of the parsed CSVs equals the Python one). When /tmp/ref01 is present the constants are first
/// checked against the CSVs; on a mismatch the first differing row and column are reported
/// (from the CSV when present, else the differing columns from the per-column hashes).
#[test]
fn paper_27_columns_bit_identical_to_0_1() {
    for (method, file, want, want_cols) in [
        (Method::Rk4, "/tmp/ref01/paper_rk4.csv", REF_RK4, REF_RK4_COLS),
        (Method::Dop853, "/tmp/ref01/paper_dop853.csv", REF_DOP853, REF_DOP853_COLS),
    ] {
        let reference = read_ref_csv(file);
        if let Some((header, data)) = &reference {
            assert_eq!(header, &COLUMNS_0_1, "{file}");
            let r: Vec<&[f64]> = data.iter().map(|v| v.as_slice()).collect();
            assert_eq!(r.len(), REF_ROWS, "{file}");
            assert!(r.iter().all(|x| x.len() == 27), "{file}");
            let (h, hc) = fnv27(&r);
            assert_eq!((h, hc), (want, want_cols), "{file}: the embedded constants do not match the file");
        }
        let spec = paper(method);
        assert_eq!(spec.simulation.rtol, 1e-12);
        let out = run(&spec, true).unwrap();
        assert_eq!(out.summary.status, RunStatus::Ok, "{method:?}: {:?}", out.summary.message);
        assert_eq!(&out.columns[..27], &COLUMNS_0_1);
        let r = rows(&out);
        assert_eq!(r.len(), REF_ROWS, "{method:?}");
        let (h, hc) = fnv27(&r);
        if h != want {
            let differing: Vec<&str> = (0..27).filter(|&j| hc[j] != want_cols[j]).map(|j| COLUMNS_0_1[j]).collect();
            let mut first = String::from(if reference.is_some() {
                "no value differs from the CSV (the embedded constants are stale)"
            } else {
                "no reference CSV to locate the row"
            });
            if let Some((_, data)) = &reference {
                'rows: for (i, (a, b)) in r.iter().zip(data).enumerate() {
                    for j in 0..27 {
                        if a[j].to_bits() != b[j].to_bits() {
                            first = format!(
                                "first difference at row {i} (t = {}), column {}: run {:e} vs 0.1 {:e}",
                                b[0], COLUMNS_0_1[j], a[j], b[j]
                            );
                            break 'rows;
                        }
                    }
                }
            }
            panic!("{method:?}: hash {h:#018x} != 0.1 {want:#018x}; differing columns {differing:?}; {first}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 2. shorthand and [[bodies]]

/// The paper ring as one `[[bodies]]` entry (kind "ring", name "antenna", septic law 0/300/50
/// s), given as JSON with the TOML key names, equals the `[antenna]` + `[deployment]` paper
/// scenario. Tolerance: none (bit-identical data, identical columns; RK4 h = 1e-3). Measured:
/// identical (all 3001 × 34 values).
#[test]
fn ring_through_bodies_equals_antenna_shorthand() {
    let shorthand = ScenarioSpec::paper();
    let mut v: serde_json::Value = serde_json::from_str(&shorthand.to_json()).unwrap();
    let a = v["antenna"].clone();
    let o = v.as_object_mut().unwrap();
    o.remove("antenna");
    o.remove("deployment");
    let mut ring = json!({
        "kind": "ring",
        "name": "antenna",
        "law": {"start_s": 0.0, "duration_s": 300.0, "ramp_s": 50.0, "shape": "septic"},
    });
    for (k, x) in a.as_object().unwrap() {
        ring[k] = x.clone();
    }
    o.insert("bodies".into(), json!([ring]));
    let bodies = ScenarioSpec::from_json(&v.to_string()).unwrap();
    assert!(bodies.antenna.is_none() && bodies.deployment.is_none());
    assert_eq!(bodies.bodies.len(), 1);
    assert_eq!(bodies.bodies[0].kind(), "ring");
    let (a, b) = (run(&shorthand, true).unwrap(), run(&bodies, true).unwrap());
    assert_eq!(a.columns, b.columns);
    assert_eq!(a.data.len(), b.data.len());
    println!("ring via [[bodies]]: {} rows x {} columns compared", a.summary.n_rows, a.columns.len());
    for (i, (x, y)) in a.data.iter().zip(&b.data).enumerate() {
        let n = a.columns.len();
        assert!(x.to_bits() == y.to_bits(), "row {} column {}: {x:e} vs {y:e}", i / n, a.columns[i % n]);
    }
    assert_eq!(a.summary.max_dkn_kgm2_s.to_bits(), b.summary.max_dkn_kgm2_s.to_bits());
    assert_eq!(a.summary.bodies, b.summary.bodies);
}

// ---------------------------------------------------------------------------------------------
// 3. constant torque

/// A rigid axisymmetric carrier diag(4, 4, 6) spinning about body z at ω_z0 = 0.05 rad/s (the
/// rate relative to O is [0, −ω_o, ω_z0] at zero Krylov angles), under a constant body torque
/// [0, 0, 0.01] N m for 100 s: ω_z = ω_z0 + M t / J_z exactly, ω_x = ω_y = 0.
/// Tolerances: status "ok"; balance max dKN ≤ 1e-9 kg m²/s; |ω_z − analytic| ≤ 1e-12 relative
/// and |ω_x|, |ω_y| ≤ 1e-12 rad/s at every row; RK4 h = 1e-2 and DOP853 rtol 1e-12.
/// Measured: RK4 max dKN 1.7e-14, ω_z error 8.5e-14 relative (round-off over 10^4 steps);
/// DOP853 max dKN 9.0e-16, ω_z error 1.0e-15; ω_x, ω_y exactly 0 for both; |∫ m_N dt| = M t
/// within 9.4e-14 (RK4) and 6.7e-16 kg m²/s (DOP853).
#[test]
fn constant_torque_balance_is_ok_and_analytic() {
    let (wz0, m, jz, t_end) = (0.05, 0.01, 6.0, 100.0);
    for method in [Method::Rk4, Method::Dop853] {
        let mut s = rigid();
        s.spacecraft.inertia_kgm2 = InertiaSpec::Principal([4.0, 4.0, jz]);
        let wo = s.orbit().rate_rad_s;
        s.initial.rate_rel_orbital_rad_s = [0.0, -wo, wz0];
        s.torque.constant_body_nm = [0.0, 0.0, m];
        s.simulation.method = method;
        s.simulation.t_end_s = t_end;
        s.simulation.step_s = 1e-2;
        s.simulation.output_step_s = 1.0;
        let out = run(&s, true).unwrap();
        let sm = &out.summary;
        assert_eq!(sm.status, RunStatus::Ok, "{method:?}: {:?}", sm.message);
        assert!(sm.message.is_none(), "{method:?}: {:?}", sm.message);
        let (t, wx, wy, wz) =
            (column(&out, "t_s"), column(&out, "wx_rad_s"), column(&out, "wy_rad_s"), column(&out, "wz_rad_s"));
        let (mut e_z, mut e_xy) = (0.0f64, 0.0f64);
        for (((t, wx), wy), wz) in t.iter().zip(&wx).zip(&wy).zip(&wz) {
            let exact = wz0 + m * t / jz;
            e_z = e_z.max((wz - exact).abs() / exact);
            e_xy = e_xy.max(wx.abs()).max(wy.abs());
        }
        let f = sm.final_state;
        assert_eq!(f.t_s, t_end);
        let final_rel = (f.omega_rad_s[2] - (wz0 + m * t_end / jz)).abs() / (wz0 + m * t_end / jz);
        // the impulse integrated alongside: |∫ m_N dt| = M t (the torque axis is inertially fixed)
        let imp = sm.impulse_n_kgm2_s;
        let imp_err = ((imp[0] * imp[0] + imp[1] * imp[1] + imp[2] * imp[2]).sqrt() - m * t_end).abs();
        println!(
            "{method:?}: max dKN {:.2e} kg m^2/s, wz rel err {e_z:.2e} (final {final_rel:.2e}), |wx|,|wy| {e_xy:.2e}, |impulse| err {imp_err:.2e}",
            sm.max_dkn_kgm2_s
        );
        assert!(sm.max_dkn_kgm2_s <= 1e-9, "{method:?}: {}", sm.max_dkn_kgm2_s);
        assert!(e_z <= 1e-12 && final_rel <= 1e-12, "{method:?}: {e_z:e} {final_rel:e}");
        assert!(e_xy <= 1e-12, "{method:?}: {e_xy:e}");
        assert!(imp_err <= 1e-9, "{method:?}: {imp_err:e}");
    }
}

// ---------------------------------------------------------------------------------------------
// 4. staged deployment of three bodies

/// The paper ring (shorthand, starting at 60 s, 300 s long, ramp 50 s) and two hinged panels
/// (2 kg, 90 deg about ±y, from 10 s for 20 s, ramp 5 s), t_end 400 s, RK4 h = 1e-3, given as
/// JSON. Tolerance: max dKN ≤ 4e-10 kg m²/s (the paper's accuracy figure); every body complete;
/// final panel angle 90 deg within 1e-12. Measured: max dKN 5.8e-13 kg m²/s, status ok, no
/// warnings, final angles 90 deg.
#[test]
fn staged_three_body_momentum() {
    let mut v: serde_json::Value = serde_json::from_str(&ScenarioSpec::paper().to_json()).unwrap();
    v["deployment"]["start_s"] = json!(60.0);
    v["simulation"]["t_end_s"] = json!(400.0);
    let law = json!({"start_s": 10.0, "duration_s": 20.0, "ramp_s": 5.0, "shape": "septic"});
    v["bodies"] = json!([
        {"kind": "hinge", "name": "panel_px", "mass_kg": 2.0, "inertia_kgm2": [0.05, 0.02, 0.07],
         "cm_m": [0.3, 0.0, 0.25], "hinge_point_m": [0.25, 0.0, 0.25], "hinge_axis": [0.0, 1.0, 0.0],
         "angle_deg": 90.0, "law": law},
        {"kind": "hinge", "name": "panel_mx", "mass_kg": 2.0, "inertia_kgm2": [0.05, 0.02, 0.07],
         "cm_m": [-0.3, 0.0, 0.25], "hinge_point_m": [-0.25, 0.0, 0.25], "hinge_axis": [0.0, -1.0, 0.0],
         "angle_deg": 90.0, "law": law},
    ]);
    let s = ScenarioSpec::from_json(&v.to_string()).unwrap();
    assert_eq!(s.bodies.len(), 2);
    assert!(s.check(u64::MAX).unwrap().warnings.is_empty());
    let out = run(&s, true).unwrap();
    let sm = &out.summary;
    println!("staged: max dKN {:.3e} kg m^2/s, status {:?}, warnings {:?}", sm.max_dkn_kgm2_s, sm.status, sm.warnings);
    assert_eq!(sm.status, RunStatus::Ok, "{:?}", sm.message);
    assert!(sm.max_dkn_kgm2_s <= 4e-10, "{}", sm.max_dkn_kgm2_s);
    assert!(sm.deployment_complete);
    let names: Vec<&str> = sm.bodies.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(names, ["antenna", "panel_px", "panel_mx"]);
    assert!(sm.bodies.iter().all(|b| b.deployment_complete), "{:?}", sm.bodies);
    assert_eq!(sm.bodies[0].span_s, (60.0, 360.0));
    for c in ["panel_px_progress", "panel_px_angle_deg", "panel_mx_progress", "panel_mx_angle_deg"] {
        assert!(out.columns.iter().any(|x| x == c), "{c} missing from {:?}", out.columns);
    }
    for name in ["panel_px", "panel_mx"] {
        let angle = column(&out, &format!("{name}_angle_deg"));
        let progress = column(&out, &format!("{name}_progress"));
        assert!((angle.last().unwrap() - 90.0).abs() <= 1e-12, "{name}: {}", angle.last().unwrap());
        assert_eq!(*progress.last().unwrap(), 1.0);
        assert_eq!(angle[0], 0.0);
        let b = sm.bodies.iter().find(|b| b.name == name).unwrap();
        assert!((b.final_coordinate - 90.0).abs() <= 1e-12 && b.final_progress == 1.0, "{b:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// 5–6. tables reproduce what they were written from

/// A hinge's own properties (S, Θ^{C1}, K_r^{C1}) written every 10 ms from 0 to 40 s (the
/// motion is 10–30 s) to a CSV, read back as a `table` body of the same 2 kg: the body rates of
/// the two runs (RK4 h = 1e-3, 40 s) agree. Tolerance: 1e-6 rad/s at every output row.
/// Measured: 1.5e-15 rad/s (peak |ω| 4.2e-3 rad/s); the same panel held stowed differs from the
/// deploying one by 1.1e-3 rad/s, so the comparison is not vacuous.
#[test]
fn table_body_reproduces_hinge_run() {
    let hinge = BodySpec::Hinge(panel(septic(10.0, 20.0, 5.0)));
    let built = hinge.build(None, None, nalgebra::Matrix3::identity()).unwrap();
    let mut text = String::from("# panel_px hinge, own mass properties about C1 every 10 ms\n");
    text.push_str(&TABLE_BODY_COLUMNS.join(","));
    text.push('\n');
    for i in 0..=4000 {
        let t = i as f64 * 0.01;
        let p = built.body.mass_props(t);
        let (s, j, k) = (p.first_moment_kgm, p.inertia_kgm2, p.h_rel_kgm2_s);
        let _ = write!(text, "{t}");
        for x in [s.x, s.y, s.z, j[(0, 0)], j[(1, 1)], j[(2, 2)], j[(0, 1)], j[(0, 2)], j[(1, 2)], k.x, k.y, k.z] {
            let _ = write!(text, ",{x}");
        }
        text.push('\n');
    }
    let path = scratch("panel_table_body.csv");
    std::fs::write(&path, text).unwrap();
    let table =
        BodySpec::Table(TableSpec { name: "panel_px".into(), mass_kg: 2.0, file: path.to_str().unwrap().into() });
    let (a, b) = (run(&one_panel(hinge), true).unwrap(), run(&one_panel(table), true).unwrap());
    assert_eq!(a.summary.status, RunStatus::Ok, "{:?}", a.summary.message);
    assert_eq!(b.summary.status, RunStatus::Ok, "{:?}", b.summary.message);
    let d = max_rate_diff(&a, &b);
    let peak = a.summary.max_omega_rad_s;
    println!("table body vs hinge: max |dw| {d:.3e} rad/s (peak |w| {peak:.3e} rad/s)");
    assert!(d <= 1e-6, "{d:e}");
    assert_eq!(b.summary.bodies[0].kind, "table");
    assert_eq!(b.summary.bodies[0].span_s, (0.0, 40.0));
    // the comparison is not vacuous: the same panel held stowed (angle 0) gives other rates
    let mut stowed = panel(septic(10.0, 20.0, 5.0));
    stowed.angle_deg = 0.0;
    let held = run(&one_panel(BodySpec::Hinge(stowed)), true).unwrap();
    let moved = max_rate_diff(&a, &held);
    println!("  (deploying vs stowed panel: {moved:.3e} rad/s)");
    assert!(moved > 1e-6, "{moved:e}");
}

/// B20 of the 0.2 robustness report: an RK4 step of 0.5 s over a 0.1 s, 3600° hinge programme
/// ended "ok" with the whole deployment stepped over (the momentum balance cannot notice). Such
/// a run is now "inaccurate", naming the body and the step that resolves it; a step that gives
/// the programme 10 000 steps is "ok", and so the status is not set by the step alone.
#[test]
fn an_rk4_step_over_a_whole_programme_is_inaccurate() {
    let mut p = panel(septic(10.0, 0.1, 0.05));
    p.angle_deg = 3600.0;
    let mut s = one_panel(BodySpec::Hinge(p));
    s.simulation.step_s = 0.5;
    s.simulation.output_step_s = 0.5;
    s.simulation.t_end_s = 20.0;
    s.initial.rate_rel_orbital_rad_s = [0.0; 3];
    let out = run(&s, false).unwrap();
    assert!(out.summary.max_dkn_kgm2_s < 1e-12, "{}", out.summary.max_dkn_kgm2_s); // the balance holds
    assert_eq!(out.summary.status, RunStatus::Inaccurate);
    let m = out.summary.message.unwrap();
    assert!(
        m.contains("bodies.panel_px's programme (0.1 s, 10.0 to 10.1 s)") && m.contains("step_s <= 0.025 s"),
        "{m}"
    );
    s.simulation.step_s = 1e-5;
    s.simulation.t_end_s = 10.5;
    let fine = run(&s, false).unwrap();
    assert_eq!(fine.summary.status, RunStatus::Ok, "{:?}", fine.summary.message);
}

/// B20 of the 0.2 robustness report: a 1 kg table body at S = (100, 0, 0) kg m with a tiny J
/// passes the C1 check (carrier + J is positive definite) but the system inertia about C is not
/// (C moves 1.8 m out, and the table's J cannot hold the parallel-axis term): the scenario is
/// refused naming the file's line, instead of a run that fails at t = 0 with no row. The same
/// table with the inertia of a point mass at S/m (J = m(|r|²E − r rᵀ), positive semi-definite
/// about C) is accepted and runs.
#[test]
fn a_table_body_that_puts_c_outside_its_inertia_is_refused() {
    let dir = scratch("far_table");
    std::fs::create_dir_all(&dir).unwrap();
    let header = TABLE_BODY_COLUMNS.join(",");
    let far = dir.join("far.csv");
    std::fs::write(
        &far,
        format!("{header}\n0,100,0,0,1e-3,1e-3,1e-3,0,0,0,0,0,0\n10,100,0,0,1e-3,1e-3,1e-3,0,0,0,0,0,0\n"),
    )
    .unwrap();
    let spec = |file: &std::path::Path| {
        let mut s = rigid();
        s.bodies =
            vec![BodySpec::Table(TableSpec { name: "far".into(), mass_kg: 1.0, file: file.to_str().unwrap().into() })];
        s.simulation.t_end_s = 10.0;
        s
    };
    let e = spec(&far).validate().unwrap_err().to_string();
    assert!(e.starts_with("bodies.far.file: line 2 (t = 0.0 s) gives, with the carrier and the other bodies"), "{e}");
    assert!(e.contains("not positive definite") && e.contains("; allowed: "), "{e}");
    // a point mass of 1 kg at r = (100, 0, 0) m: J = m(|r|² E − r rᵀ) = diag(0, 1e4, 1e4) about C1
    let point = dir.join("point.csv");
    std::fs::write(&point, format!("{header}\n0,100,0,0,0,1e4,1e4,0,0,0,0,0,0\n10,100,0,0,0,1e4,1e4,0,0,0,0,0,0\n"))
        .unwrap();
    let out = run(&spec(&point), false).unwrap();
    assert_eq!(out.summary.status, RunStatus::Ok, "{:?}", out.summary.message);
}

/// A hinge whose law is `shape = "table"`, fed from a CSV of the septic law's own progress, rate
/// and acceleration (t_s from the law start, every 10 ms over its 20 s), reproduces the run of
/// the septic-law hinge (RK4 h = 1e-3, 40 s). Tolerance: 1e-8 rad/s at every output row.
/// Measured: 2.4e-17 rad/s; hinge angle columns within 2.8e-14 deg (tolerance 1e-9 deg).
#[test]
fn table_law_reproduces_septic() {
    let (start, dur, ramp) = (10.0, 20.0, 5.0);
    let law = Law::Ramp(RampLaw { start_s: start, duration_s: dur, ramp_s: ramp, shape: RampShape::Septic });
    let mut text = String::from("t_s,progress,progress_rate_1_s,progress_accel_1_s2\n");
    for i in 0..=2000 {
        let t = i as f64 * 0.01;
        let p = law.progress(start + t);
        let _ = writeln!(text, "{t},{},{},{}", p.v, p.d, p.dd);
    }
    let path = scratch("septic_progress.csv");
    std::fs::write(&path, text).unwrap();
    let table_law = LawSpec {
        start_s: start,
        duration_s: None,
        ramp_s: None,
        shape: LawShape::Table,
        file: Some(path.to_str().unwrap().into()),
        knots: None,
    };
    let a = run(&one_panel(BodySpec::Hinge(panel(septic(start, dur, ramp)))), true).unwrap();
    let b = run(&one_panel(BodySpec::Hinge(panel(table_law))), true).unwrap();
    assert_eq!(a.summary.status, RunStatus::Ok, "{:?}", a.summary.message);
    assert_eq!(b.summary.status, RunStatus::Ok, "{:?}", b.summary.message);
    assert_eq!(a.columns, b.columns);
    let d = max_rate_diff(&a, &b);
    let da = column(&a, "panel_px_angle_deg")
        .iter()
        .zip(column(&b, "panel_px_angle_deg"))
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    println!("table law vs septic: max |dw| {d:.3e} rad/s, max |d angle| {da:.3e} deg");
    assert!(d <= 1e-8, "{d:e}");
    assert!(da <= 1e-9, "{da:e}");
    assert_eq!(b.summary.bodies[0].span_s, (10.0, 30.0));
    assert!(b.summary.bodies[0].deployment_complete);
}

// ---------------------------------------------------------------------------------------------
// 7. warnings and errors of the scenario

/// A deployment longer than the run warns "cut off" (under the key `deployment`) and is not
/// complete; one starting at t_end warns "never deploys"; `[deployment]` without `[antenna]` is
/// a Config error of key `deployment`. Tolerance: exact strings/flags. Measured: as asserted.
#[test]
fn deployment_cut_off_warns() {
    let mut s = ScenarioSpec::paper();
    s.deployment.as_mut().unwrap().duration_s = 400.0;
    let w = s.check(u64::MAX).unwrap().warnings;
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].starts_with("deployment:") && w[0].contains("cut off"), "{w:?}");
    // the run: DOP853 (the flag does not depend on the method), no rows
    s.simulation.method = Method::Dop853;
    s.simulation.rtol = 1e-9;
    let sm = run(&s, false).unwrap().summary;
    assert!(!sm.deployment_complete);
    assert!(!sm.bodies[0].deployment_complete);
    assert!(sm.bodies[0].final_progress < 1.0, "{}", sm.bodies[0].final_progress);
    assert!(sm.warnings.iter().any(|x| x.contains("cut off")), "{:?}", sm.warnings);

    let mut s = ScenarioSpec::paper();
    s.deployment.as_mut().unwrap().start_s = 400.0;
    let w = s.check(u64::MAX).unwrap().warnings;
    assert!(w.len() == 1 && w[0].starts_with("deployment:") && w[0].contains("never deploys"), "{w:?}");

    let mut s = ScenarioSpec::paper();
    s.antenna = None;
    match s.check(u64::MAX) {
        Err(CoreError::Config { key, .. }) => assert_eq!(key, "deployment"),
        other => panic!("expected a Config error of key deployment, got {other:?}"),
    }
    assert!(matches!(run(&s, false), Err(CoreError::Config { key, .. }) if key == "deployment"));
}

// ---------------------------------------------------------------------------------------------
// 8. gravity gradient

/// A rigid body diag(5, 6, 4) kg m² with its principal axes along O at t = 0 (the zenith axis z
/// is the minimum axis: the stable Lagrange attitude), a small initial rate relative to O
/// [2e-5, 2e-5, 2e-5] rad/s, gravity gradient on, DOP853 rtol 1e-12, 3 orbits, output 60 s.
/// Tolerances: the gravity-gradient columns present; libration "captured"; Jacobi relative drift
/// ≤ 1e-10. With the gravity gradient off, the first 27 columns equal bit for bit those of the
/// scenario without a `[torque]` table. Measured: status ok, captured (zenith angle
/// 0.28–1.83 deg over the last orbit), Jacobi drift 1.5e-15, max |T_g| 1.5e-7 N m; the
/// torque-off runs are bit-identical.
#[test]
fn gravity_gradient_summary() {
    let base = || {
        let mut s = rigid();
        s.spacecraft.inertia_kgm2 = InertiaSpec::Principal([5.0, 6.0, 4.0]);
        s.initial.rate_rel_orbital_rad_s = [2e-5, 2e-5, 2e-5];
        s.simulation.method = Method::Dop853;
        s.simulation.t_end_s = 3.0 * std::f64::consts::TAU / s.orbit().rate_rad_s;
        // about a minute, dividing three orbits (the output step must divide t_end)
        s.simulation.output_step_s = s.simulation.t_end_s / (s.simulation.t_end_s / 60.0).ceil();
        s.simulation.step_s = 1e-3;
        s
    };
    let mut on = base();
    on.torque.gravity_gradient = true;
    let out = run(&on, true).unwrap();
    let sm = &out.summary;
    for c in ["Tgx_nm", "Tgy_nm", "Tgz_nm", "jacobi_j", "zenith_angle_deg"] {
        assert!(out.columns.iter().any(|x| x == c), "{c} missing from {:?}", out.columns);
    }
    let lib = sm.libration.as_ref().expect("libration block");
    let drift = sm.jacobi_rel_drift.expect("jacobi drift");
    println!(
        "gravity gradient: status {:?}, libration {} (zenith {:.3}..{:.3} deg), jacobi drift {drift:.2e}, max Tg {:.2e} N m, dKN {:.2e}",
        sm.status,
        lib.state,
        lib.min_zenith_angle_deg,
        lib.max_zenith_angle_deg,
        sm.max_gg_torque_nm.unwrap_or(f64::NAN),
        sm.max_dkn_kgm2_s
    );
    assert_eq!(sm.status, RunStatus::Ok, "{:?}", sm.message);
    assert_eq!(lib.state, "captured");
    assert!(lib.max_zenith_angle_deg > 0.0, "the perturbation must show");
    assert!(drift <= 1e-10, "{drift:e}");
    assert!(sm.max_gg_torque_nm.unwrap() > 0.0);

    // gravity gradient off: a [torque] table with nothing in it changes nothing
    let plain: serde_json::Value = serde_json::from_str(&base().to_json()).unwrap();
    let mut without = plain.clone();
    without.as_object_mut().unwrap().remove("torque");
    let mut off = plain;
    off["torque"] = json!({"gravity_gradient": false, "constant_body_nm": [0.0, 0.0, 0.0]});
    let without = ScenarioSpec::from_json(&without.to_string()).unwrap();
    let off = ScenarioSpec::from_json(&off.to_string()).unwrap();
    let (a, b) = (run(&without, true).unwrap(), run(&off, true).unwrap());
    assert!(!b.columns.iter().any(|c| c == "Tgx_nm") && b.summary.libration.is_none());
    assert_eq!(a.columns, b.columns);
    let (ra, rb) = (rows(&a), rows(&b));
    assert_eq!(ra.len(), rb.len());
    assert_eq!(fnv27(&ra), fnv27(&rb));
    assert!(ra.iter().zip(&rb).all(|(x, y)| x[..27].iter().zip(&y[..27]).all(|(p, q)| p.to_bits() == q.to_bits())));
    // and the torque does something: the gravity-gradient run differs from the torque-free one
    assert_ne!(fnv27(&rows(&out)).0, fnv27(&ra).0);
}

// ---------------------------------------------------------------------------------------------
// 9. cancellation

/// A long RK4 run (the paper scenario to 1e5 s, ~1e8 steps) is cancelled from another thread
/// after 50 ms: it returns `Err(CoreError::Cancelled)`. Tolerance: within 1 s of the flag (the
/// design target is 0.2 s; 1 s keeps a loaded CI machine green). Measured: 0.21–0.24 ms after
/// the flag (returned 52–55 ms after the start).
#[test]
fn cancel_flag_stops_a_run() {
    let mut s = ScenarioSpec::paper();
    s.simulation.t_end_s = 1e5;
    s.simulation.output_step_s = 1.0;
    let flag = Arc::new(AtomicBool::new(false));
    let opts = RunOptions { keep_rows: false, cancel: Some(flag.clone()), ..RunOptions::default() };
    let setter = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(50));
        flag.store(true, Ordering::Relaxed);
        Instant::now()
    });
    let started = Instant::now();
    let result = run_opts(&s, &opts);
    let returned = Instant::now();
    let set_at = setter.join().unwrap();
    let latency = returned.saturating_duration_since(set_at);
    println!(
        "cancel: returned {:.3} s after the start, {:.3} ms after the flag",
        (returned - started).as_secs_f64(),
        latency.as_secs_f64() * 1e3
    );
    assert!(matches!(result, Err(CoreError::Cancelled)), "{:?}", result.map(|o| o.summary.status));
    assert!(returned >= set_at, "the run ended before the flag was set");
    assert!(latency < Duration::from_secs(1), "{latency:?}");
}

/// `final_attitude_error_deg`: zero against the run's own final Krylov angles (to 1e-9 deg) and
/// exactly 5 deg against a target 5 deg further in pitch (R = Ry(θ)Rx(φ)Rz(ψ), so the offset is
/// the rotation Ry(5°) itself); at "deployment_end" the time is the first row after every
/// programme has ended.
#[test]
fn attitude_error_against_a_target() {
    let mut s = ScenarioSpec::paper();
    s.simulation.method = Method::Dop853;
    s.simulation.t_end_s = 320.0;
    let base = run(&s, false).unwrap().summary;
    let k = base.final_state.krylov_deg;
    s.output.target_krylov_deg = Some(k);
    let e0 = run(&s, false).unwrap().summary.attitude_error.unwrap();
    assert!(e0.0 < 1e-9, "{e0:?}");
    assert_eq!(e0.1, 320.0);
    s.output.target_krylov_deg = Some([k[0], k[1] + 5.0, k[2]]);
    let e5 = run(&s, false).unwrap().summary.attitude_error.unwrap();
    assert!((e5.0 - 5.0).abs() < 1e-9, "{e5:?}");
    s.output.target_at = deploydyn_core::scenario::TargetAt::DeploymentEnd;
    let ed = run(&s, false).unwrap().summary.attitude_error.unwrap();
    assert_eq!(ed.1, 300.0);
    let bad = s.to_json().replace("\"deployment_end\"", "\"whenever\"");
    assert!(ScenarioSpec::from_json(&bad).is_err());
}

/// Several bodies: the precomputed sum of the resting bodies plus the moving ones equals the
/// body-by-body sum (to round-off, 1e-13 relative) at 4000 times through every phase, and
/// exactly at the events (where the body-by-body path is taken).
#[test]
fn resting_bodies_sum_equals_the_body_by_body_sum() {
    use deploydyn_core::mass::MassPropsProvider;
    let mut v: serde_json::Value = serde_json::from_str(&ScenarioSpec::paper().to_json()).unwrap();
    v["deployment"]["start_s"] = json!(60.0);
    v["simulation"]["t_end_s"] = json!(400.0);
    let law = json!({"start_s": 10.0, "duration_s": 20.0, "ramp_s": 5.0, "shape": "septic"});
    let law2 = json!({"start_s": 100.0, "duration_s": 40.0, "ramp_s": 5.0, "shape": "cycloidal"});
    v["bodies"] = json!([
        {"kind": "hinge", "name": "a", "mass_kg": 2.0, "inertia_kgm2": [0.05, 0.02, 0.07],
         "cm_m": [0.3, 0.0, 0.25], "hinge_point_m": [0.25, 0.0, 0.25], "hinge_axis": [0.0, 1.0, 0.0],
         "angle_deg": 90.0, "law": law},
        {"kind": "slide", "name": "b", "mass_kg": 1.0, "inertia_kgm2": [0.01, 0.01, 0.01],
         "cm_m": [0.0, 0.2, 0.0], "direction": [0.0, 1.0, 0.0], "distance_m": 0.5, "law": law2},
    ]);
    let s = ScenarioSpec::from_json(&v.to_string()).unwrap();
    let bodies = s.bodies().unwrap();
    let n = bodies.items.len();
    assert_eq!(n, 3);
    let mut times: Vec<f64> = (0..4000).map(|k| -5.0 + 0.1 * k as f64).collect();
    times.extend([10.0, 30.0, 60.0, 100.0, 140.0, 360.0]);
    for t in times {
        let fast = bodies.mass_props(t);
        let mut slow = bodies.body_props(0, t);
        for i in 1..n {
            slow = slow.add(&bodies.body_props(i, t));
        }
        let scale = slow.inertia_kgm2.abs().max();
        assert!((fast.inertia_kgm2 - slow.inertia_kgm2).abs().max() <= 1e-13 * scale, "Θ at {t}");
        let ds = (fast.inertia_dot_kgm2_s - slow.inertia_dot_kgm2_s).abs().max();
        assert!(ds <= 1e-13 * scale.max(1.0), "Θ' at {t}");
        assert!(
            (fast.first_moment_kgm - slow.first_moment_kgm).norm() <= 1e-13 * slow.first_moment_kgm.norm(),
            "S at {t}"
        );
        assert!(
            (fast.h_rel_kgm2_s - slow.h_rel_kgm2_s).norm() <= 1e-13 * slow.h_rel_kgm2_s.norm().max(1.0),
            "K at {t}"
        );
        assert!((fast.mass_kg - slow.mass_kg).abs() <= 1e-13 * slow.mass_kg);
    }
}

/// Column names are unique whatever the bodies are called (B5 of the 0.2 robustness report): a
/// hinge named `zenith` writes `zenith_angle_deg`, which the gravity gradient also writes, so it
/// is refused with its name under gravity gradient, and accepted without it.
#[test]
fn a_body_name_that_repeats_a_column_is_refused() {
    let mut body = panel(septic(10.0, 20.0, 5.0));
    body.name = "zenith".into();
    let mut s = one_panel(BodySpec::Hinge(body));
    s.torque.gravity_gradient = false;
    assert!(s.validate().is_ok());
    s.torque.gravity_gradient = true;
    let e = s.validate().unwrap_err().to_string();
    assert!(
        e.starts_with("bodies.zenith.name: 'zenith' gives the column zenith_angle_deg, which the run already writes"),
        "{e}"
    );
    let mut a = panel(septic(10.0, 20.0, 5.0));
    a.name = "psi".into();
    let mut s = one_panel(BodySpec::Hinge(a));
    s.torque.gravity_gradient = true;
    assert!(s.validate().is_ok(), "psi_progress and psi_angle_deg repeat nothing");
}
