//! Recursive coordinate bisection by bond ends, and the ghosts each part needs.

use peri_core::decomposition::{bisect, bond_ends, ghosts, plan};
use peri_core::{Body, Failure, NodeSource, PmbMaterial, Scenario, Shape, Simulation, Vec3};

fn cube(n: usize, periodic_x: bool) -> Simulation {
    let dx = 1e-3;
    let side = n as f64 * dx;
    let mut sc = Scenario {
        materials: vec![PmbMaterial::new(
            "glass",
            2200.0,
            14.9e9,
            Failure::CriticalStretch(1e-3),
        )],
        bodies: vec![Body {
            name: "cube".into(),
            material: 0,
            horizon: 3.0001 * dx,
            nodes: NodeSource::Lattice {
                shape: Shape::Box {
                    min: Vec3::zeros(),
                    max: Vec3::new(side, side, side),
                },
                spacing: dx,
                anchor: None,
            },
            initial_velocity: [0.0; 3],
        }],
        ..Default::default()
    };
    if periodic_x {
        sc.periodic[0] = Some([0.0, side]);
    }
    Simulation::new(&sc, 1).unwrap()
}

fn parts_of(sim: &Simulation, parts: usize) -> (Vec<u32>, Vec<u64>) {
    let n = sim.nodes().n_owned;
    let w = bond_ends(sim.bonds(), n);
    (bisect(&sim.nodes().reference[..n], &w, parts).unwrap(), w)
}

#[test]
fn parts_share_the_bond_ends_evenly_and_deterministically() {
    let sim = cube(12, false);
    let n = sim.nodes().n_owned;
    for parts in [2, 3, 4, 7] {
        let (part, w) = parts_of(&sim, parts);
        let total: u64 = w.iter().sum();
        let w_max = *w.iter().max().unwrap();
        let levels = (parts as f64).log2().ceil();
        let mut load = vec![0u64; parts];
        for i in 0..n {
            load[part[i] as usize] += w[i];
        }
        // Each cut is within one node's weight of its target; errors add over levels.
        for &l in &load {
            let err = (l as f64 - total as f64 / parts as f64).abs();
            assert!(err <= levels * w_max as f64, "{parts} parts: {load:?}");
        }
        assert_eq!(parts_of(&sim, parts).0, part, "the same parts every time");
    }
}

#[test]
fn the_ghosts_of_a_half_are_the_three_layers_across_the_cut() {
    // A 24³ cube cut in two: by symmetry the cut falls between layers 12 and 13 along x,
    // and a half's bonds reach 3 layers (δ = 3Δx) of 24² nodes of the other half.
    let sim = cube(24, false);
    let n = sim.nodes().n_owned;
    let (part, _) = parts_of(&sim, 2);
    for p in 0..2 {
        assert_eq!(part.iter().filter(|&&q| q == p).count(), n / 2);
        let g = ghosts(sim.nodes(), sim.bonds(), &part, p);
        assert_eq!(g.len(), 3 * 24 * 24, "part {p}");
        // Exactly the far ends of its bonds that cross: none of its own, none unbonded.
        let b = sim.bonds();
        for i in (0..n).filter(|&i| part[i] == p) {
            for k in b.range(i) {
                let j = sim.nodes().global_id[b.neighbour[k] as usize];
                assert_eq!(
                    part[j as usize] != p,
                    g.binary_search(&j).is_ok(),
                    "node {i}, bond to {j}"
                );
            }
        }
    }
}

#[test]
fn periodic_images_count_as_the_nodes_they_copy() {
    // Periodic in x and cut across x (the extents tie; the lowest axis wins): each half,
    // six layers thick, reaches three layers of the other at the cut and three more
    // across the period, through images that stand for owned nodes: all of the other half.
    let sim = cube(12, true);
    let n = sim.nodes().n_owned;
    assert!(sim.nodes().len() > n, "periodic images exist");
    let (part, _) = parts_of(&sim, 2);
    let g = ghosts(sim.nodes(), sim.bonds(), &part, 0);
    assert!(g.iter().all(|&j| (j as usize) < n && part[j as usize] == 1));
    assert_eq!(g.len(), 6 * 12 * 12);
}

#[test]
fn more_parts_than_nodes_is_refused() {
    let x = [[0.0; 3]; 3];
    let e = bisect(&x, &[1, 1, 1], 4).unwrap_err().to_string();
    assert!(e.contains("every part needs at least one node"), "{e}");
    assert!(bisect(&x, &[1, 1, 1], 0).is_err());
    assert_eq!(bisect(&x, &[1, 1, 1], 3).unwrap().len(), 3);
}

#[test]
fn a_plan_counts_what_bisection_and_the_ghost_search_give() {
    for periodic in [false, true] {
        let sim = cube(12, periodic);
        let (part, w) = parts_of(&sim, 5);
        let sizes = plan(sim.nodes(), sim.bonds(), 5).unwrap();
        assert_eq!(
            sizes.iter().map(|s| s.nodes).sum::<usize>(),
            sim.nodes().n_owned
        );
        assert_eq!(
            sizes.iter().map(|s| s.bond_ends).sum::<usize>(),
            sim.bonds().len()
        );
        for (p, s) in sizes.iter().enumerate() {
            let mine = (0..part.len()).filter(|&i| part[i] == p as u32);
            assert_eq!(s.nodes, mine.clone().count());
            assert_eq!(s.bond_ends as u64, mine.map(|i| w[i]).sum::<u64>());
            assert_eq!(
                s.ghosts,
                ghosts(sim.nodes(), sim.bonds(), &part, p as u32).len()
            );
            assert!(s.ghosts > 0);
        }
    }
}
