//! Drawing primitives of the carried bodies: each kind's `sketch(t)` returns its parts at one
//! time as points (and triangle faces) in B about C1, with a role that tells a drawing program
//! how to show them. The report, the plots and the summary draw these and nothing else, so a
//! body is drawn from the same geometry its mass properties come from (the same law, the same
//! splines).

use nalgebra::Vector3;
use serde::Serialize;

/// How a part is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// A drum: a closed mesh in the drum colour.
    Drum,
    /// A structural line in the body's colour (`size` = width in px).
    Line,
    /// A flat panel: a mesh in the body's colour, slightly transparent.
    Panel,
    /// A solid box: a flat-shaded mesh in the body's colour.
    Solid,
    /// The outline of a panel (dark, `size` = width in px).
    Outline,
    /// A point mass or a centre of mass (`size` = marker size in px).
    Point,
    /// A centre of mass known only from tabulated data (a diamond marker).
    Diamond,
}

/// One drawn part of a body at one time.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Primitive {
    /// What the part is, written after the body's name (`drum (tape still wound)`).
    pub label: &'static str,
    /// How it is shown.
    pub role: Role,
    /// Line width or marker size [px].
    pub size: f64,
    /// Part of the close-up of the bus (false: drawn in the whole-spacecraft view only).
    pub near: bool,
    /// Points (vertices of a mesh, vertices of a polyline, or markers) in B about C1 [m].
    pub points_m: Vec<[f64; 3]>,
    /// Triangles of a mesh (indices into `points_m`); empty for lines and markers.
    pub faces: Vec<[u32; 3]>,
}

impl Primitive {
    /// A part without faces.
    pub fn new(label: &'static str, role: Role, size: f64, near: bool, points: Vec<Vector3<f64>>) -> Self {
        Primitive { label, role, size, near, points_m: points.iter().map(|p| [p.x, p.y, p.z]).collect(), faces: vec![] }
    }
    /// A mesh.
    pub fn mesh(
        label: &'static str,
        role: Role,
        near: bool,
        (points, faces): (Vec<Vector3<f64>>, Vec<[u32; 3]>),
    ) -> Self {
        Primitive { faces, ..Primitive::new(label, role, 0.0, near, points) }
    }
}

/// Sides of a drawn drum.
impl Primitive {
    /// Points that stand for the primitive's extent: its points, 8 points along every segment
    /// of a polyline (lines and outlines), and a barycentric grid of 6 subdivisions over every
    /// face of a mesh. Enough to find a shape inside a box larger than a few grid cells.
    pub fn sample_points(&self) -> Vec<[f64; 3]> {
        let p = &self.points_m;
        let mut out = p.clone();
        let lerp = |a: &[f64; 3], b: &[f64; 3], s: f64| [0, 1, 2].map(|i| a[i] + s * (b[i] - a[i]));
        if self.faces.is_empty() && matches!(self.role, Role::Line | Role::Outline) {
            for w in p.windows(2) {
                out.extend((1..8).map(|k| lerp(&w[0], &w[1], k as f64 / 8.0)));
            }
        }
        const N: usize = 6;
        for f in &self.faces {
            let [a, b, c] = f.map(|i| p[i as usize]);
            for i in 0..=N {
                for j in 0..=N - i {
                    let (u, v) = (i as f64 / N as f64, j as f64 / N as f64);
                    out.push([0, 1, 2].map(|k| a[k] + u * (b[k] - a[k]) + v * (c[k] - a[k])));
                }
            }
        }
        out
    }
}

const DRUM_N: u32 = 28;
/// Points of a drawn circle.
pub const CIRCLE_N: usize = 121;

/// A unit vector perpendicular to the unit vector `e`.
pub fn perpendicular(e: &Vector3<f64>) -> Vector3<f64> {
    let i = (0..3).min_by(|&a, &b| e[a].abs().total_cmp(&e[b].abs())).unwrap_or(0);
    let trial = Vector3::ith(i, 1.0);
    let p = trial - trial.dot(e) * e;
    p / p.norm()
}

/// A drum (cylinder) of `radius` and `width` about the unit `axis` through `center`: `DRUM_N`
/// vertices at each end, then the two cap centres; triangles of the side and both caps.
pub fn drum(center: &Vector3<f64>, axis: &Vector3<f64>, radius: f64, width: f64) -> (Vec<Vector3<f64>>, Vec<[u32; 3]>) {
    let u = perpendicular(axis);
    let w = axis.cross(&u);
    let half = 0.5 * width * axis;
    let ring: Vec<Vector3<f64>> = (0..DRUM_N)
        .map(|k| {
            let th = std::f64::consts::TAU * k as f64 / DRUM_N as f64;
            radius * (th.cos() * u + th.sin() * w)
        })
        .collect();
    let mut v: Vec<Vector3<f64>> = ring.iter().map(|r| r + center - half).collect();
    v.extend(ring.iter().map(|r| r + center + half));
    v.push(center - half);
    v.push(center + half);
    let n = DRUM_N;
    let mut f = vec![];
    for a in 0..n {
        let b = (a + 1) % n;
        f.push([a, b, n + a]);
        f.push([b, n + b, n + a]);
        f.push([2 * n, b, a]);
        f.push([2 * n + 1, n + a, n + b]);
    }
    (v, f)
}

/// A circle of `radius` about `center` in the plane spanned by the unit vectors `u`, `w`
/// (closed: the first point repeated at the end).
pub fn circle(center: &Vector3<f64>, u: &Vector3<f64>, w: &Vector3<f64>, radius: f64) -> Vec<Vector3<f64>> {
    (0..CIRCLE_N)
        .map(|k| {
            let th = std::f64::consts::TAU * k as f64 / (CIRCLE_N - 1) as f64;
            center + radius * (th.cos() * u + th.sin() * w)
        })
        .collect()
}

/// A box with edges `dims` along the rows `frame[0..3]` (unit vectors), centred on `center`:
/// 8 vertices (index `4 ix + 2 iy + iz`) and 12 triangles.
pub fn cuboid(center: &Vector3<f64>, frame: &[Vector3<f64>; 3], dims: [f64; 3]) -> (Vec<Vector3<f64>>, Vec<[u32; 3]>) {
    let mut v = vec![];
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                v.push(
                    center
                        + sx * 0.5 * dims[0] * frame[0]
                        + sy * 0.5 * dims[1] * frame[1]
                        + sz * 0.5 * dims[2] * frame[2],
                );
            }
        }
    }
    let f = vec![
        [0, 1, 3],
        [0, 3, 2],
        [4, 6, 7],
        [4, 7, 5],
        [0, 4, 5],
        [0, 5, 1],
        [2, 3, 7],
        [2, 7, 6],
        [0, 2, 6],
        [0, 6, 4],
        [1, 5, 7],
        [1, 7, 3],
    ];
    (v, f)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drum_has_the_radius_and_width_asked_for() {
        let c = Vector3::new(1.0, 0.2, 0.2);
        let a = Vector3::new(0.0, 1.0, 0.0);
        let (v, f) = drum(&c, &a, 0.3, 0.05);
        assert_eq!(v.len(), 2 * DRUM_N as usize + 2);
        assert_eq!(f.len(), 4 * DRUM_N as usize);
        for p in &v[..2 * DRUM_N as usize] {
            let d = p - c;
            let along = d.dot(&a);
            assert!((along.abs() - 0.025).abs() < 1e-15);
            assert!(((d - along * a).norm() - 0.3).abs() < 1e-15);
        }
        assert!(f.iter().flatten().all(|&i| (i as usize) < v.len()));
    }

    #[test]
    fn cuboid_edges() {
        let fr = [Vector3::x(), Vector3::y(), Vector3::z()];
        let (v, _) = cuboid(&Vector3::zeros(), &fr, [2.0, 4.0, 6.0]);
        assert_eq!(v[7], Vector3::new(1.0, 2.0, 3.0));
        assert_eq!(v[0], Vector3::new(-1.0, -2.0, -3.0));
    }
}
