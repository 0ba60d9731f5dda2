//! Linear finite elements as nodes: each element of a mesh becomes one node at its
//! centroid with its exact volume.
//!
//! A hexahedron's corners map the reference cube trilinearly; the map's Jacobian
//! determinant is a polynomial of degree at most two in each reference coordinate, so the
//! 2 × 2 × 2 Gauss rule integrates the volume, and the first moments (degree three), exactly
//! (to round-off) even when its faces are not flat. A wedge and a pyramid are hexahedra
//! with corners repeated (their bounding faces are the same bilinear patches and
//! triangles), a tetrahedron has its determinant. Node orders are Gmsh's and Abaqus'
//! (which agree for these four): the first face's corners run counter-clockwise seen from
//! inside the element.

/// A linear volume element.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ElementKind {
    /// 4-node tetrahedron.
    Tetrahedron,
    /// 8-node hexahedron (brick).
    Hexahedron,
    /// 6-node wedge (triangular prism): corners 0–2 one triangle, 3–5 the other.
    Wedge,
    /// 5-node pyramid: corners 0–3 the base, 4 the apex.
    Pyramid,
}

impl ElementKind {
    /// How many corners it has.
    pub fn corners(self) -> usize {
        match self {
            ElementKind::Tetrahedron => 4,
            ElementKind::Hexahedron => 8,
            ElementKind::Wedge => 6,
            ElementKind::Pyramid => 5,
        }
    }

    /// Its name in messages.
    pub fn name(self) -> &'static str {
        match self {
            ElementKind::Tetrahedron => "tetrahedron",
            ElementKind::Hexahedron => "hexahedron",
            ElementKind::Wedge => "wedge",
            ElementKind::Pyramid => "pyramid",
        }
    }

    /// Its faces, as corner positions in the element (three or four each).
    pub fn faces(self) -> &'static [&'static [usize]] {
        match self {
            ElementKind::Tetrahedron => &[&[0, 2, 1], &[0, 1, 3], &[1, 2, 3], &[0, 3, 2]],
            ElementKind::Hexahedron => &[
                &[0, 3, 2, 1],
                &[4, 5, 6, 7],
                &[0, 1, 5, 4],
                &[1, 2, 6, 5],
                &[2, 3, 7, 6],
                &[3, 0, 4, 7],
            ],
            ElementKind::Wedge => &[
                &[0, 2, 1],
                &[3, 4, 5],
                &[0, 1, 4, 3],
                &[1, 2, 5, 4],
                &[2, 0, 3, 5],
            ],
            ElementKind::Pyramid => &[
                &[0, 3, 2, 1],
                &[0, 1, 4],
                &[1, 2, 4],
                &[2, 3, 4],
                &[3, 0, 4],
            ],
        }
    }
}

/// Why an element cannot become a node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ElementFault {
    /// Its corners are numbered the mirror way round: the volume comes out negative.
    Inverted {
        /// The (negative) volume [m³].
        volume: f64,
    },
    /// It folds over itself: the Jacobian changes sign inside it.
    Tangled,
    /// It encloses (next to) no volume: corners coincide or lie in a plane.
    Degenerate {
        /// The volume [m³].
        volume: f64,
    },
}

impl std::fmt::Display for ElementFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ElementFault::Inverted { volume } => write!(
                f,
                "it is inverted (volume {volume:e} m^3): its corners run the mirror way round"
            ),
            ElementFault::Tangled => write!(f, "it folds over itself (its Jacobian changes sign)"),
            ElementFault::Degenerate { volume } => write!(
                f,
                "it is degenerate (volume {volume:e} m^3): its corners coincide or lie in one plane"
            ),
        }
    }
}

/// The volume [m³] and centroid [m] of an element with corners `x` [m] (as many as
/// `kind` has, in its order).
pub fn volume_centroid(kind: ElementKind, x: &[[f64; 3]]) -> Result<(f64, [f64; 3]), ElementFault> {
    debug_assert_eq!(x.len(), kind.corners());
    let hex: [usize; 8] = match kind {
        ElementKind::Tetrahedron => return tetrahedron(x),
        ElementKind::Hexahedron => [0, 1, 2, 3, 4, 5, 6, 7],
        ElementKind::Wedge => [0, 1, 2, 2, 3, 4, 5, 5],
        ElementKind::Pyramid => [0, 1, 2, 3, 4, 4, 4, 4],
    };
    let c = hex.map(|i| x[i]);
    let size = extent(x);
    let g = 1.0 / 3f64.sqrt();
    let (mut volume, mut moment) = (0.0, [0.0; 3]);
    let (mut positive, mut negative) = (false, false);
    for a in [-g, g] {
        for b in [-g, g] {
            for s in [-g, g] {
                let (j, p) = trilinear(&c, [a, b, s]);
                // A collapsed corner has J = 0 at the corner, never at a Gauss point of
                // a sound element; round-off decides nothing here.
                positive |= j > 1e-12 * size.powi(3);
                negative |= j < -1e-12 * size.powi(3);
                volume += j;
                for k in 0..3 {
                    moment[k] += j * p[k];
                }
            }
        }
    }
    check(volume, size, positive && negative)?;
    Ok((volume, moment.map(|m| m / volume)))
}

fn tetrahedron(x: &[[f64; 3]]) -> Result<(f64, [f64; 3]), ElementFault> {
    let d = |i: usize| [0, 1, 2].map(|k| x[i][k] - x[0][k]);
    let volume = det([d(1), d(2), d(3)]) / 6.0;
    check(volume, extent(x), false)?;
    let centroid = [0, 1, 2].map(|k| 0.25 * (x[0][k] + x[1][k] + x[2][k] + x[3][k]));
    Ok((volume, centroid))
}

fn check(volume: f64, size: f64, tangled: bool) -> Result<(), ElementFault> {
    if tangled {
        Err(ElementFault::Tangled)
    } else if volume.abs() <= 1e-9 * size.powi(3) || !volume.is_finite() {
        Err(ElementFault::Degenerate { volume })
    } else if volume < 0.0 {
        Err(ElementFault::Inverted { volume })
    } else {
        Ok(())
    }
}

/// The largest extent of the corners along an axis [m].
fn extent(x: &[[f64; 3]]) -> f64 {
    (0..3)
        .map(|k| {
            let lo = x.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
            let hi = x.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max);
            hi - lo
        })
        .fold(0.0, f64::max)
}

fn det(m: [[f64; 3]; 3]) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// The Jacobian determinant and the point of the trilinear map of corners `c` at
/// reference coordinates `r` in [−1, 1]³.
fn trilinear(c: &[[f64; 3]; 8], r: [f64; 3]) -> (f64, [f64; 3]) {
    const SIGN: [[f64; 3]; 8] = [
        [-1.0, -1.0, -1.0],
        [1.0, -1.0, -1.0],
        [1.0, 1.0, -1.0],
        [-1.0, 1.0, -1.0],
        [-1.0, -1.0, 1.0],
        [1.0, -1.0, 1.0],
        [1.0, 1.0, 1.0],
        [-1.0, 1.0, 1.0],
    ];
    let mut jac = [[0.0; 3]; 3]; // jac[d][k] = ∂x_k/∂r_d
    let mut p = [0.0; 3];
    for (n, s) in SIGN.iter().enumerate() {
        let f = [0, 1, 2].map(|d| 1.0 + s[d] * r[d]);
        let w = 0.125 * f[0] * f[1] * f[2];
        let dw = [
            0.125 * s[0] * f[1] * f[2],
            0.125 * f[0] * s[1] * f[2],
            0.125 * f[0] * f[1] * s[2],
        ];
        for k in 0..3 {
            p[k] += w * c[n][k];
            for d in 0..3 {
                jac[d][k] += dw[d] * c[n][k];
            }
        }
    }
    (det(jac), p)
}

#[cfg(test)]
mod tests {
    use super::*;

    const UNIT_HEX: [[f64; 3]; 8] = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 1.0],
        [1.0, 1.0, 1.0],
        [0.0, 1.0, 1.0],
    ];

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-14
    }

    #[test]
    fn the_four_kinds_have_their_volumes_and_centroids() {
        let (v, c) = volume_centroid(ElementKind::Hexahedron, &UNIT_HEX).unwrap();
        assert!(close(v, 1.0) && c.iter().all(|&x| close(x, 0.5)));
        let tet = [UNIT_HEX[0], UNIT_HEX[1], UNIT_HEX[3], UNIT_HEX[4]];
        let (v, c) = volume_centroid(ElementKind::Tetrahedron, &tet).unwrap();
        assert!(close(v, 1.0 / 6.0) && c.iter().all(|&x| close(x, 0.25)));
        let wedge = [
            UNIT_HEX[0],
            UNIT_HEX[1],
            UNIT_HEX[3],
            UNIT_HEX[4],
            UNIT_HEX[5],
            UNIT_HEX[7],
        ];
        let (v, c) = volume_centroid(ElementKind::Wedge, &wedge).unwrap();
        assert!(
            close(v, 0.5) && close(c[0], 1.0 / 3.0) && close(c[1], 1.0 / 3.0) && close(c[2], 0.5)
        );
        let pyramid = [
            UNIT_HEX[0],
            UNIT_HEX[1],
            UNIT_HEX[2],
            UNIT_HEX[3],
            [0.5, 0.5, 1.0],
        ];
        let (v, c) = volume_centroid(ElementKind::Pyramid, &pyramid).unwrap();
        assert!(
            close(v, 1.0 / 3.0) && close(c[0], 0.5) && close(c[2], 0.25),
            "{v} {c:?}"
        );
    }

    #[test]
    fn a_warped_hexahedron_has_the_volume_of_its_five_tetrahedra_plus_the_warp() {
        // Lift one top corner: the top face is a bilinear patch, not a plane. The exact
        // volume of the trilinear brick is 1 + h/4 (the patch's mean height rises by h/4).
        let mut x = UNIT_HEX;
        let h = 0.3;
        x[6][2] += h;
        let (v, c) = volume_centroid(ElementKind::Hexahedron, &x).unwrap();
        assert!(close(v, 1.0 + h / 4.0), "{v}");
        assert!(c[0] > 0.5 && c[1] > 0.5);
    }

    #[test]
    fn inverted_tangled_and_flat_elements_are_refused() {
        let mut mirror = UNIT_HEX;
        mirror.swap(1, 3);
        mirror.swap(5, 7);
        assert!(matches!(
            volume_centroid(ElementKind::Hexahedron, &mirror),
            Err(ElementFault::Inverted { .. })
        ));
        let mut tangled = UNIT_HEX;
        tangled.swap(6, 7);
        assert_eq!(
            volume_centroid(ElementKind::Hexahedron, &tangled),
            Err(ElementFault::Tangled)
        );
        let flat = [UNIT_HEX[0], UNIT_HEX[1], UNIT_HEX[2], UNIT_HEX[3]];
        assert!(matches!(
            volume_centroid(ElementKind::Tetrahedron, &flat),
            Err(ElementFault::Degenerate { .. })
        ));
    }
}
