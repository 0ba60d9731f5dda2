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

#[cfg(test)]
mod tests {
    use super::*;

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
