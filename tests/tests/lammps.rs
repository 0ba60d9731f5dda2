//! peri against LAMMPS' PERI package on the cross-check cases of `tests/lammps/`: the same
//! nodes, micromodulus, horizon, thresholds and time step in both codes. Compared with the
//! stored LAMMPS output (`reference.txt`, rewritten by `cargo xtask lammps`):
//!
//! - displacements before the first break, within 1e-5 of the largest displacement
//!   (peri stores β in 16-bit fixed point, 6·10⁻⁵ apart; the rounding of the partial
//!   bonds' β stiffens the horizon shell by a few 10⁻⁵, which moves the displacements by
//!   about 5·10⁻⁶ of the largest: see docs/lammps.md);
//! - the broken bonds at the fracture onset: the same nodes with the same share of their
//!   bonds broken;
//! - the summed damage through early fracture, within 3 %.

use std::collections::HashMap;
use std::path::Path;

use peri_core::Simulation;
use peri_tests::lammps::{cases, deck, Reference};

/// Displacement error allowed, over the largest displacement: the 16-bit β's share.
const DISPLACEMENT_TOLERANCE: f64 = 1e-5;

/// Reference position rounded to 0.1 µm: the key that finds a LAMMPS atom's peri node.
fn key(x: [f64; 3]) -> [i64; 3] {
    x.map(|c| (c * 1e7).round() as i64)
}

/// Each node's share of its bonds broken (LAMMPS' damage on one lattice).
fn shares(sim: &Simulation) -> Vec<f64> {
    let b = sim.bonds();
    (0..sim.nodes().n_owned)
        .map(|i| {
            let r = b.range(i);
            let n = r.len();
            let broken = b.weight[r].iter().filter(|&&w| w == 0).count();
            if n == 0 {
                0.0
            } else {
                broken as f64 / n as f64
            }
        })
        .collect()
}

struct Outcome {
    /// Largest displacement error over the largest displacement, per frame.
    displacement: Vec<(u64, f64)>,
    /// Nodes whose damage differs, per damage frame.
    damage_mismatch: Vec<(u64, usize, usize)>,
    /// Worst relative difference of the summed damage, and its step.
    worst_sum: (f64, u64, f64, f64),
}

fn compare(case: &Path) -> Outcome {
    let name = case.file_name().unwrap().to_string_lossy().into_owned();
    let reference = Reference::read(&case.join("reference.txt")).unwrap_or_else(|e| panic!("{e}"));
    let checked = peri_deck::load(&deck(case), &[]).unwrap_or_else(|e| panic!("{}", e.render()));
    let mut sim = Simulation::new(&checked.scenario, 1).unwrap();
    let nodes = sim.nodes();
    let index: HashMap<[i64; 3], usize> = (0..nodes.n_owned)
        .map(|i| (key(nodes.reference[i]), i))
        .collect();
    let rows = &reference.displacements[0].rows;
    assert_eq!(
        rows.len(),
        nodes.n_owned,
        "{name}: LAMMPS has {} atoms, peri {} nodes",
        rows.len(),
        nodes.n_owned
    );
    let node: HashMap<u64, usize> = rows
        .iter()
        .map(|&(id, x, _)| {
            let i = *index
                .get(&key(x))
                .unwrap_or_else(|| panic!("{name}: LAMMPS atom {id} at {x:?} m has no peri node"));
            (id, i)
        })
        .collect();
    let mut out = Outcome {
        displacement: Vec::new(),
        damage_mismatch: Vec::new(),
        worst_sum: (0.0, 0, 0.0, 0.0),
    };
    for &(step, lmp_sum) in &reference.sums {
        if step > sim.step_count() {
            sim.run(step - sim.step_count());
        }
        let d = shares(&sim);
        let sum: f64 = d.iter().sum();
        let rel = (sum - lmp_sum).abs() / lmp_sum.max(1e-300);
        if (sum - lmp_sum).abs() > 1e-9 && rel > out.worst_sum.0 {
            out.worst_sum = (rel, step, sum, lmp_sum);
        }
        for f in reference.displacements.iter().filter(|f| f.step == step) {
            let big = f
                .rows
                .iter()
                .map(|r| r.2.iter().map(|c| c * c).sum::<f64>().sqrt())
                .fold(0.0, f64::max);
            let err = f
                .rows
                .iter()
                .map(|&(id, _, u)| {
                    let p = sim.nodes().displacement(node[&id]);
                    (0..3).map(|k| (p[k] - u[k]).powi(2)).sum::<f64>().sqrt()
                })
                .fold(0.0, f64::max);
            out.displacement.push((step, err / big));
        }
        for f in reference.damage.iter().filter(|f| f.step == step) {
            let lmp: HashMap<usize, f64> = f.rows.iter().map(|&(id, x)| (node[&id], x)).collect();
            let peri_damaged = d.iter().filter(|&&x| x > 0.0).count();
            let differ = (0..d.len())
                .filter(|i| (d[*i] - lmp.get(i).copied().unwrap_or(0.0)).abs() > 1e-9)
                .count();
            out.damage_mismatch
                .push((step, differ, peri_damaged.max(lmp.len())));
        }
    }
    eprintln!(
        "{name}: onset at step {}; displacement error / largest {:?}; damaged nodes that differ (step, differ, damaged) {:?}; worst summed-damage difference {:.2e} at step {} ({:.4} vs LAMMPS {:.4})",
        reference.onset, out.displacement, out.damage_mismatch, out.worst_sum.0, out.worst_sum.1, out.worst_sum.2, out.worst_sum.3
    );
    out
}

#[test]
fn peri_agrees_with_lammps_on_every_cross_check_case() {
    let all = cases();
    let mut failures = Vec::new();
    for case in &all {
        let name = case.file_name().unwrap().to_string_lossy().into_owned();
        let o = compare(case);
        for &(step, e) in &o.displacement {
            if e > DISPLACEMENT_TOLERANCE {
                failures.push(format!(
                    "{name}: displacements at step {step} differ by {e:.2e} of the largest"
                ));
            }
        }
        if let Some(&(step, differ, _)) = o.damage_mismatch.first() {
            if differ > 0 {
                failures.push(format!("{name}: at the onset frame (step {step}) {differ} nodes have other bonds broken"));
            }
        }
        if o.worst_sum.0 > 0.03 {
            failures.push(format!(
                "{name}: summed damage {:.4} vs LAMMPS {:.4} at step {} ({:.1} %)",
                o.worst_sum.2,
                o.worst_sum.3,
                o.worst_sum.1,
                100.0 * o.worst_sum.0
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(
        all.len() >= 4,
        "the suite has {} cases, expected at least 4",
        all.len()
    );
}
