//! Bonds are symmetric by construction: on random node clouds, odd lattice offsets, joins
//! and periodic images, every bond is stored from both ends (so the bond-end count is
//! even) and a free body's momentum is conserved to round-off while bonds break.

mod common;

use std::collections::HashMap;

use common::{body, cuboid, glass};
use peri_core::{Failure, NodeSource, Scenario, Simulation, Vec3};
use proptest::prelude::*;

/// Each bond end as (lower source, higher source, shift of the higher end relative to the
/// lower, in bits) with +1 from the lower end and −1 from the higher: every key sums to 0
/// when each bond is stored from both ends.
fn unpaired_ends(sim: &Simulation) -> usize {
    let nodes = sim.nodes();
    let bonds = sim.bonds();
    let n = nodes.n_owned;
    let origin = |k: usize| {
        if k < n {
            (k, [0.0; 3])
        } else {
            (nodes.ghost_source[k - n] as usize, nodes.ghost_shift[k - n])
        }
    };
    let mut count: HashMap<(usize, usize, [u64; 3]), i64> = HashMap::new();
    for i in 0..n {
        for k in bonds.range(i) {
            let (sj, shj) = origin(bonds.neighbour[k] as usize);
            let (lo, hi, sign) = if i < sj {
                ((i, [0.0; 3]), (sj, shj), 1)
            } else {
                ((sj, shj), (i, [0.0; 3]), -1)
            };
            let shift = [0, 1, 2].map(|a| (hi.1[a] - lo.1[a]).to_bits());
            *count.entry((lo.0, hi.0, shift)).or_default() += sign;
        }
    }
    count.values().map(|c| c.unsigned_abs() as usize).sum()
}

/// Σ m v [kg m/s] and Σ m |v| over the owned nodes.
fn momentum(sim: &Simulation) -> ([f64; 3], f64) {
    let nd = sim.nodes();
    let mut p = [0.0; 3];
    let mut scale = 0.0;
    for i in 0..nd.n_owned {
        let m = nd.density[i] * nd.volume(i);
        let v = nd.velocity[i];
        for k in 0..3 {
            p[k] += m * v[k];
        }
        scale += m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    }
    (p, scale)
}

/// Random velocities (≈ 10 m/s, enough to break bonds of critical stretch 5e-4), a run of
/// `steps`, and the largest relative change of a momentum component.
fn momentum_drift(sim: &mut Simulation, seed: u64, steps: u64) -> f64 {
    let mut s = seed | 1;
    for v in sim.nodes_mut().velocity.iter_mut() {
        for c in v.iter_mut() {
            *c = 20.0 * common::noise(&mut s);
        }
    }
    sim.refresh();
    let (p0, scale) = momentum(sim);
    sim.run(steps);
    let (p1, _) = momentum(sim);
    (0..3)
        .map(|k| (p1[k] - p0[k]).abs() / scale)
        .fold(0.0, f64::max)
}

/// Two bodies of one material joined at x = 0, each on its own lattice of spacing `dx`
/// [m] anchored at its own box's corner (the deck default), `cells` spacings long, with
/// horizon `m·dx`: with decimal spacings and whole m, nodes of one body lie a horizon from
/// nodes of the other to round-off, and which side of δ they fall on depends on the end
/// the distance is measured from unless it is decided on the pair.
fn joined_bars(dx: f64, cells: [f64; 3], m: f64) -> Scenario {
    let [l, w, h] = cells.map(|c| c * dx);
    Scenario {
        materials: vec![glass(Failure::CriticalStretch(5e-4))],
        bodies: vec![
            body("left", 0, cuboid([-l, 0.0, 0.0], [0.0, w, h]), dx, m),
            body("right", 0, cuboid([0.0, 0.0, 0.0], [l, w, h]), dx, m),
        ],
        joins: vec![[0, 1]],
        ..Default::default()
    }
}

#[test]
fn the_join_of_the_bimaterial_bar_is_symmetric() {
    // `decks/bimaterial-bar.peri`'s geometry: before, 39 of its bond ends had no partner.
    let sc = joined_bars(1e-3, [20.0, 6.0, 6.0], 3.0);
    let mut sim = Simulation::new(&sc, 1).unwrap();
    assert_eq!(sim.bonds().len(), 101_824);
    assert_eq!(unpaired_ends(&sim), 0);
    let drift = momentum_drift(&mut sim, 11, 300);
    assert!(drift < 1e-12, "momentum drift {drift:e}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn joined_lattices_bond_from_both_ends(
        dx in prop::sample::select(vec![0.1e-3, 0.3e-3, 0.5e-3, 0.7e-3, 1e-3, 1.1e-3, 1.5e-3, 2e-3, 2.5e-3, 3e-3]),
        lx in 5usize..14, ly in 3usize..7, lz in 3usize..7,
        m in prop::sample::select(vec![2.0, 2.5, 3.0, 3.0001, 4.0]),
        seed in any::<u64>(),
    ) {
        let sc = joined_bars(dx, [lx as f64, ly as f64, lz as f64], m);
        let mut sim = Simulation::new(&sc, 2).unwrap();
        prop_assert_eq!(sim.bonds().len() % 2, 0);
        prop_assert_eq!(unpaired_ends(&sim), 0);
        let drift = momentum_drift(&mut sim, seed, 100);
        prop_assert!(drift < 1e-12, "momentum drift {:e}", drift);
    }

    #[test]
    fn random_node_clouds_bond_from_both_ends(
        n in 50usize..400,
        spread in 1e-3f64..1e2,
        horizon_cells in 1.2f64..4.0,
        seed in any::<u64>(),
    ) {
        // Nodes anywhere in a box (far from the origin: large coordinates, small
        // spacings), some of them snapped to a grid so that many pairs sit at distances
        // equal to the horizon to round-off.
        let mut s = seed | 1;
        let h = spread / (n as f64).cbrt();
        let base = [spread * 37.0, -spread * 11.0, spread * 5.0];
        let positions: Vec<[f64; 3]> = (0..n)
            .map(|k| {
                let mut p = [0.0; 3];
                for (a, c) in p.iter_mut().enumerate() {
                    let u = common::noise(&mut s) + 0.5;
                    let x = if k % 3 == 0 { (u * 6.0).floor() * h } else { u * spread };
                    *c = base[a] + x;
                }
                p
            })
            .collect();
        let mut positions = positions;
        positions.sort_by(|a, b| a.partial_cmp(b).unwrap());
        positions.dedup();
        let volumes = vec![h * h * h; positions.len()];
        let mut b = body("cloud", 0, cuboid([0.0; 3], [1.0; 3]), h, horizon_cells);
        b.nodes = NodeSource::Explicit { positions, volumes };
        let sc = Scenario {
            materials: vec![glass(Failure::CriticalStretch(5e-4))],
            bodies: vec![b],
            timestep: peri_core::Timestep::Fixed(1e-9),
            ..Default::default()
        };
        match Simulation::new(&sc, 2) {
            Ok(mut sim) => {
                prop_assert_eq!(sim.bonds().len() % 2, 0);
                prop_assert_eq!(unpaired_ends(&sim), 0);
                let drift = momentum_drift(&mut sim, seed, 50);
                prop_assert!(drift < 1e-12, "momentum drift {:e}", drift);
            }
            // A cloud may be refused (nodes too close together); never asymmetric.
            Err(e) => prop_assert!(
                !matches!(e, peri_core::CoreError::AsymmetricBonds),
                "{}", e
            ),
        }
    }

    #[test]
    fn periodic_images_bond_from_both_ends(
        dx in 0.5e-3f64..2e-3,
        cells in 7usize..11,
        lo in -1.0f64..1.0,
        ox in 0.0f64..1.0,
        seed in any::<u64>(),
    ) {
        // A bar periodic along x: its period an odd multiple of the spacing, its bounds
        // anywhere, the lattice anchored off the bounds, so the images' coordinates carry
        // round-off that the nodes' own do not.
        let len = cells as f64 * dx;
        let (x0, x1) = (lo, lo + len);
        let mut b = body("bar", 0, cuboid([x0, 0.0, 0.0], [x1, 4.0 * dx, 4.0 * dx]), dx, 3.0);
        b.nodes = NodeSource::Lattice {
            shape: cuboid([x0, 0.0, 0.0], [x1, 4.0 * dx, 4.0 * dx]),
            spacing: dx,
            anchor: Some(Vec3::new(x0 + ox * dx, 0.5 * dx, 0.5 * dx)),
        };
        let sc = Scenario {
            materials: vec![glass(Failure::CriticalStretch(5e-4))],
            bodies: vec![b],
            periodic: [Some([x0, x1]), None, None],
            ..Default::default()
        };
        let mut sim = Simulation::new(&sc, 2).unwrap();
        prop_assert_eq!(sim.bonds().len() % 2, 0);
        prop_assert_eq!(unpaired_ends(&sim), 0);
        // Run-time stretch across a periodic face is computed from the shifted image, so
        // the two ends agree to round-off: momentum to a looser bound than elsewhere.
        let drift = momentum_drift(&mut sim, seed, 100);
        prop_assert!(drift < 1e-10, "momentum drift {:e}", drift);
    }
}
