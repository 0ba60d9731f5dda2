//! Partial-volume factor β and the lattice calibration of the micromodulus.
//!
//! β is the fraction of node j's cell that lies inside node i's horizon. We use the
//! linear ramp over the last half spacing (as EMU and LAMMPS' PERI package do): bonds
//! exist only out to δ, β = 1 for |ξ| ≤ δ − h/2 and β = (δ + h/2 − |ξ|)/h beyond, so
//! β(δ) = ½. With δ = 3Δx this family has 122 bonds per interior node.
//!
//! Even with β, the lattice sum Σ_j |ξ_j| β_j V_j of an interior node differs from its
//! continuum value πδ⁴ (by −10 % at δ = 3Δx), and the bulk modulus with it. A body on a
//! simple cubic lattice therefore takes its micromodulus from the bulk modulus with the
//! factor κ = πδ⁴ / Σ_j |ξ_j| β_j Δx³ ([`lattice_calibration`]), which makes an interior
//! node's bulk modulus exact. κ = 1.111 at δ = 3Δx: the factor by which the micromoduli
//! listed by Silling & Askari (2004) exceed 18k/(πδ⁴), which suggests EMU did the same.

/// β for a bond of reference length `r` [m] in a horizon `delta` [m] on a grid of spacing
/// `h` [m]: 1 inside δ − h/2, a linear ramp down to ½ at δ, 0 beyond δ.
#[inline]
pub fn ramp(r: f64, delta: f64, h: f64) -> f64 {
    if r > delta {
        0.0
    } else if r <= delta - 0.5 * h {
        1.0
    } else {
        (delta + 0.5 * h - r) / h
    }
}

/// κ(m) = π m⁴ / Σ_n |n| β(|n|): the ratio of the continuum to the lattice value of
/// Σ |ξ| β V for an interior node of a simple cubic lattice with horizon m = δ/Δx.
pub fn lattice_calibration(m: f64) -> f64 {
    let reach = m.ceil() as i64;
    let mut sum = 0.0;
    for a in -reach..=reach {
        for b in -reach..=reach {
            for c in -reach..=reach {
                let r = ((a * a + b * b + c * c) as f64).sqrt();
                if r > 0.0 {
                    sum += r * ramp(r, m, 1.0);
                }
            }
        }
    }
    std::f64::consts::PI * m.powi(4) / sum
}

/// κ for nodes given one by one (a node file, a mesh's elements): πδ⁴ over the median of
/// Σ_j |ξ_ij| β_ij V_j across the body's interior nodes ([`interior_moment`]), β with the
/// pair's mean spacing as the bonds have it. On a simple cubic lattice this is
/// [`lattice_calibration`]; on a mesh's centroids it is the same correction measured on
/// its own nodes. A body too thin to have an interior takes the lattice value at its
/// mean spacing ∛(ΣV/n).
pub fn measured_calibration(positions: &[[f64; 3]], volumes: &[f64], delta: f64) -> f64 {
    match interior_moment(positions, volumes, delta) {
        Some(m) => std::f64::consts::PI * delta.powi(4) / m,
        None if positions.is_empty() => 1.0,
        None => {
            lattice_calibration(delta / (volumes.iter().sum::<f64>() / volumes.len() as f64).cbrt())
        }
    }
}

/// ∫ β dV [m³] over a whole horizon `delta` with the ramp of spacing `h` [m]: what
/// Σ_j β_ij V_j of an interior node approaches.
fn ramp_volume(delta: f64, h: f64) -> f64 {
    use std::f64::consts::PI;
    let (a, c) = ((delta - 0.5 * h).max(0.0), delta + 0.5 * h);
    let f = |r: f64| (c * r.powi(3) / 3.0 - r.powi(4) / 4.0) / h;
    4.0 / 3.0 * PI * a.powi(3) + 4.0 * PI * (f(delta) - f(a))
}

/// The median Σ_j |ξ_ij| β_ij V_j [m⁴] over the interior nodes of a node cloud, from at
/// most 4 096 nodes taken at an even stride, or `None` when none is interior. A node is
/// interior when its family is whole: as full as a horizon (Σ_j β_ij V_j at least 97 % of
/// ∫ β dV; a node a spacing under a face has about 85 %) and balanced (its first moment
/// |Σ_j ξ_ij β_ij V_j| at most 2 % of δ Σ_j β_ij V_j; about 15 % a spacing under a face).
pub fn interior_moment(positions: &[[f64; 3]], volumes: &[f64], delta: f64) -> Option<f64> {
    let n = positions.len();
    if n == 0 {
        return None;
    }
    let cbrt: Vec<f64> = volumes.iter().map(|v| v.cbrt()).collect();
    // Cells of one horizon, keyed by integer coordinates.
    let cell = |p: &[f64; 3]| p.map(|x| (x / delta).floor() as i64);
    let mut grid: rustc_hash::FxHashMap<[i64; 3], Vec<u32>> = Default::default();
    for (k, p) in positions.iter().enumerate() {
        grid.entry(cell(p)).or_default().push(k as u32);
    }
    let stride = n.div_ceil(4096);
    // Σ |ξ| β V of the whole families.
    let sums: Vec<f64> = (0..n)
        .step_by(stride)
        .filter_map(|i| {
            let (p, c) = (&positions[i], cell(&positions[i]));
            let (mut vol, mut moment, mut first) = (0.0, 0.0, [0.0; 3]);
            for dz in -1..=1 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let Some(list) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) else {
                            continue;
                        };
                        for &j in list {
                            let j = j as usize;
                            let d = [0, 1, 2].map(|k| positions[j][k] - p[k]);
                            let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                            if j == i || r > delta {
                                continue;
                            }
                            let bv = ramp(r, delta, 0.5 * (cbrt[i] + cbrt[j])) * volumes[j];
                            vol += bv;
                            moment += r * bv;
                            for k in 0..3 {
                                first[k] += d[k] * bv;
                            }
                        }
                    }
                }
            }
            let off = (first[0] * first[0] + first[1] * first[1] + first[2] * first[2]).sqrt();
            let whole = vol >= 0.97 * ramp_volume(delta, cbrt[i]);
            (whole && off <= 0.02 * delta * vol).then_some(moment)
        })
        .collect();
    let mut moments = sums;
    if moments.is_empty() {
        return None;
    }
    moments.sort_unstable_by(f64::total_cmp);
    Some(moments[moments.len() / 2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measured_calibration_is_the_lattice_one_on_a_lattice() {
        let h = 1e-3;
        let mut p = Vec::new();
        // 20³ nodes: the 14³ with whole families outnumber those two spacings under a face
        // (balanced too, short of one half-weighted bond along the axis).
        for k in 0..20 {
            for j in 0..20 {
                for i in 0..20 {
                    p.push([i as f64 * h, j as f64 * h, k as f64 * h]);
                }
            }
        }
        let v = vec![h * h * h; p.len()];
        assert!(interior_moment(&p, &v, 3.0001 * h).is_some());
        let measured = measured_calibration(&p, &v, 3.0001 * h);
        assert!(
            (measured / lattice_calibration(3.0001) - 1.0).abs() < 1e-12,
            "{measured}"
        );
        // Too thin for an interior (three layers): the lattice value at its spacing.
        let slab: Vec<[f64; 3]> = p.iter().copied().filter(|x| x[2] < 2.5 * h).collect();
        assert_eq!(interior_moment(&slab, &v[..slab.len()], 3.0001 * h), None);
        let measured = measured_calibration(&slab, &v[..slab.len()], 3.0001 * h);
        assert!((measured / lattice_calibration(3.0001) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn ramp_is_one_inside_and_half_at_the_horizon() {
        assert_eq!(ramp(2.0, 3.0, 1.0), 1.0);
        assert!((ramp(3.0, 3.0, 1.0) - 0.5).abs() < 1e-15);
        assert_eq!(ramp(3.01, 3.0, 1.0), 0.0);
    }

    #[test]
    fn calibration_matches_the_micromoduli_of_the_seed_paper() {
        // Seed paper: c = 1.27e22 N/m^6 for k = 162 GPa, δ = 3 mm, i.e. 1.11 × 18k/(πδ⁴).
        let k = 162e9;
        let delta: f64 = 3e-3;
        let ratio = 1.27e22 / (18.0 * k / (std::f64::consts::PI * delta.powi(4)));
        let kappa = lattice_calibration(3.0001);
        assert!((kappa - 1.1109).abs() < 1e-3, "κ = {kappa}");
        assert!(
            (ratio - kappa).abs() < 0.01,
            "paper ratio {ratio}, κ {kappa}"
        );
    }
}
