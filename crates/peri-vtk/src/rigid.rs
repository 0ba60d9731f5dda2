//! Rigid bodies as triangulated surfaces, so impactors, supports and indenters show in
//! ParaView beside the nodes. Spheres are latitude–longitude meshes, cylinders a side
//! band with two caps, boxes twelve triangles, and a plane a square of a given size
//! centred on the point of the plane nearest the model's centre. Each triangle carries
//! the cell field `rigid_body`: the body's index (impactors, then supports, then
//! indenters, as in `Simulation::rigid_bodies`).

use peri_core::RigidShape;
use vtkio::model::{Attribute, Attributes, CellType, VertexNumbers, Vtk};

use crate::frame::unstructured;

/// Segments around a circle.
const AROUND: usize = 32;
/// Segments from pole to pole of a sphere.
const POLE_TO_POLE: usize = 16;

/// A triangle mesh.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Vertices [m].
    pub points: Vec<[f64; 3]>,
    /// Triangles, as vertex indices.
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    fn vertex(&mut self, p: [f64; 3]) -> u32 {
        self.points.push(p);
        (self.points.len() - 1) as u32
    }
}

fn add(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}

/// Two unit vectors perpendicular to the unit vector `a` and to each other.
fn frame_around(a: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let t = if a[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let cross = |u: [f64; 3], v: [f64; 3]| {
        [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ]
    };
    let e1 = cross(a, t);
    let l = (e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]).sqrt();
    let e1 = e1.map(|c| c / l);
    (e1, cross(a, e1))
}

/// The surface of `shape` placed at `position`; a plane becomes a square of side `size`
/// [m] centred on the point of the plane nearest `centre`.
pub fn mesh(shape: RigidShape, position: [f64; 3], size: f64, centre: [f64; 3]) -> Mesh {
    let mut m = Mesh::default();
    match shape {
        RigidShape::Sphere { radius } => {
            let at = |m: &mut Mesh, th: f64, ph: f64| {
                m.vertex(add(
                    position,
                    [th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()],
                    radius,
                ))
            };
            let mut rows = Vec::new();
            for i in 0..=POLE_TO_POLE {
                let th = std::f64::consts::PI * i as f64 / POLE_TO_POLE as f64;
                let row: Vec<u32> = (0..AROUND)
                    .map(|j| at(&mut m, th, std::f64::consts::TAU * j as f64 / AROUND as f64))
                    .collect();
                rows.push(row);
            }
            for i in 0..POLE_TO_POLE {
                for j in 0..AROUND {
                    let k = (j + 1) % AROUND;
                    let (a, b, c, d) = (rows[i][j], rows[i][k], rows[i + 1][j], rows[i + 1][k]);
                    m.triangles.push([a, c, b]);
                    m.triangles.push([b, c, d]);
                }
            }
        }
        RigidShape::Cylinder {
            radius,
            length,
            axis,
        } => {
            let (e1, e2) = frame_around(axis);
            let ring = |m: &mut Mesh, h: f64| -> Vec<u32> {
                (0..AROUND)
                    .map(|j| {
                        let a = std::f64::consts::TAU * j as f64 / AROUND as f64;
                        let p = add(add(position, axis, h), e1, radius * a.cos());
                        m.vertex(add(p, e2, radius * a.sin()))
                    })
                    .collect()
            };
            let (lo, hi) = (ring(&mut m, -0.5 * length), ring(&mut m, 0.5 * length));
            let (c_lo, c_hi) = (
                m.vertex(add(position, axis, -0.5 * length)),
                m.vertex(add(position, axis, 0.5 * length)),
            );
            for j in 0..AROUND {
                let k = (j + 1) % AROUND;
                m.triangles.push([lo[j], lo[k], hi[j]]);
                m.triangles.push([lo[k], hi[k], hi[j]]);
                m.triangles.push([c_lo, lo[k], lo[j]]);
                m.triangles.push([c_hi, hi[j], hi[k]]);
            }
        }
        RigidShape::Box { size: s } => {
            for c in 0..8 {
                let corner = [0, 1, 2].map(|k| {
                    let sign = if c >> k & 1 == 1 { 0.5 } else { -0.5 };
                    position[k] + sign * s[k]
                });
                m.vertex(corner);
            }
            // Two triangles per face, corners numbered by their x, y, z bits.
            for q in [
                [0, 2, 3, 1],
                [4, 5, 7, 6],
                [0, 1, 5, 4],
                [2, 6, 7, 3],
                [0, 4, 6, 2],
                [1, 3, 7, 5],
            ] {
                m.triangles.push([q[0], q[1], q[2]]);
                m.triangles.push([q[0], q[2], q[3]]);
            }
        }
        RigidShape::Plane { normal } => {
            let d: f64 = (0..3).map(|k| (centre[k] - position[k]) * normal[k]).sum();
            let foot = add(centre, normal, -d);
            let (e1, e2) = frame_around(normal);
            let h = 0.5 * size;
            for (a, b) in [(-h, -h), (h, -h), (h, h), (-h, h)] {
                m.vertex(add(add(foot, e1, a), e2, b));
            }
            m.triangles.push([0, 1, 2]);
            m.triangles.push([0, 2, 3]);
        }
    }
    m
}

/// All `bodies` as one unstructured grid of triangles with the cell field `rigid_body`;
/// planes are drawn `size` [m] across around `centre`.
pub fn surfaces(bodies: &[(RigidShape, [f64; 3])], size: f64, centre: [f64; 3]) -> Vtk {
    let (mut points, mut connectivity, mut id) = (Vec::new(), Vec::new(), Vec::new());
    for (k, &(shape, position)) in bodies.iter().enumerate() {
        let m = mesh(shape, position, size, centre);
        let base = (points.len() / 3) as u64;
        points.extend(m.points.iter().flatten());
        for t in &m.triangles {
            connectivity.extend(t.iter().map(|&v| base + v as u64));
            id.push(k as u32);
        }
    }
    let cells = id.len();
    unstructured(
        points,
        VertexNumbers::XML {
            connectivity,
            offsets: (1..=cells as u64).map(|c| 3 * c).collect(),
        },
        vec![CellType::Triangle; cells],
        Attributes {
            point: vec![],
            cell: vec![Attribute::scalars("rigid_body", 1).with_data(id)],
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Signed volume of a closed mesh (divergence theorem) [m³].
    fn volume(m: &Mesh) -> f64 {
        m.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| m.points[v as usize]);
                (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                    + a[2] * (b[0] * c[1] - b[1] * c[0]))
                    / 6.0
            })
            .sum()
    }

    #[test]
    fn closed_meshes_enclose_their_shapes_volume() {
        // Outward-oriented triangles give the volume with a + sign; tessellation error
        // of 32 segments is below 1 % for the cylinder and 2 % for the sphere.
        let p = [1.0, -2.0, 0.5];
        let sphere = mesh(RigidShape::Sphere { radius: 2.0 }, p, 0.0, p);
        let v = 4.0 / 3.0 * std::f64::consts::PI * 8.0;
        assert!(
            (volume(&sphere) / v - 1.0).abs() < 0.02,
            "{}",
            volume(&sphere)
        );
        let cyl = RigidShape::Cylinder {
            radius: 1.0,
            length: 3.0,
            axis: [0.0, 0.6, 0.8],
        };
        let v = std::f64::consts::PI * 3.0;
        assert!((volume(&mesh(cyl, p, 0.0, p)) / v - 1.0).abs() < 0.01);
        let bx = RigidShape::Box {
            size: [1.0, 2.0, 3.0],
        };
        assert!((volume(&mesh(bx, p, 0.0, p)) - 6.0).abs() < 1e-12);
    }
}
