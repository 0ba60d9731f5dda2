//! Warnings for values a deck may hold by mistake: they are valid, and the deck runs, but
//! few real problems have them — a bulk modulus of 14.9 Pa where GPa was meant, a
//! critical stretch of 5, a horizon of 40 spacings, a frame interval longer than the run.

use std::collections::HashMap;

use peri_core::{Failure, NodeSource, Stiffness};

use crate::ast::{Block, Entry, Span};
use crate::lowered::{CheckedDeck, Every, Output, RunLength};
use crate::Diagnostic;

/// Plausible bulk moduli [Pa]: from soft polymers to diamond, with room on both sides.
const MODULI: (f64, f64) = (1e6, 2e12);
/// The largest plausible critical stretch: brittle solids break at 10⁻⁴–10⁻², rubber far
/// later but not as PMB bonds.
const MAX_STRETCH: f64 = 0.1;
/// Plausible horizons in lattice spacings: fewer than 2 leaves too few bonds for the
/// bulk behaviour, more than 6 costs m³ for little.
const HORIZON_SPACINGS: (f64, f64) = (2.0, 6.0);

/// The warnings of a checked deck, whose blocks by kind are `blocks`.
pub(super) fn warnings(deck: &CheckedDeck, blocks: &HashMap<&str, Vec<&Block>>) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    let sc = &deck.scenario;
    let get = |k: &str| blocks.get(k).cloned().unwrap_or_default();
    // The smallest horizon over the bodies of each material [m].
    let mut horizon = vec![f64::INFINITY; sc.materials.len()];
    for b in &sc.bodies {
        horizon[b.material] = horizon[b.material].min(b.horizon);
    }
    for block in get("material") {
        let Some(name) = block.labels.first() else {
            continue;
        };
        let Some(k) = sc.materials.iter().position(|m| m.name == name.text) else {
            continue;
        };
        let m = &sc.materials[k];
        let delta = horizon[k];
        let bulk = match m.stiffness {
            Stiffness::BulkModulus(b) => Some(("bulk_modulus", b)),
            Stiffness::Micromodulus(c) if delta.is_finite() => Some((
                "micromodulus",
                c * std::f64::consts::PI * delta.powi(4) / 18.0,
            )),
            Stiffness::Micromodulus(_) => None,
        };
        if let Some((key, k)) = bulk.filter(|(_, k)| *k < MODULI.0 || *k > MODULI.1) {
            out.push(
                Diagnostic::new(
                    key_span(block, key),
                    format!("material `{}`: a bulk modulus of {k:.4e} Pa is outside the {:e}–{:e} Pa of real solids", m.name, MODULI.0, MODULI.1),
                    "check the unit",
                )
                .help("moduli of solids are usually given in GPa, e.g. `bulk_modulus = 14.9 GPa`")
                .warning(),
            );
        }
        let s00 = match (m.failure, m.stiffness) {
            (Failure::CriticalStretch(s), _) => Some(("critical_stretch", s)),
            (Failure::FractureEnergy(g), Stiffness::BulkModulus(k)) if delta.is_finite() => {
                Some(("fracture_energy", (5.0 * g / (9.0 * k * delta)).sqrt()))
            }
            _ => None,
        };
        if let Some((key, s)) = s00.filter(|(_, s)| *s > MAX_STRETCH) {
            out.push(
                Diagnostic::new(
                    key_span(block, key),
                    format!("material `{}`: a critical stretch of {s:.4} (bonds breaking at {:.0} % elongation) is far beyond brittle solids", m.name, 100.0 * s),
                    "check the value",
                )
                .help(format!("brittle solids break at stretches of 1e-4 to 1e-2; above {MAX_STRETCH} a PMB bond is not a model of much"))
                .warning(),
            );
        }
    }
    for (k, body) in sc.bodies.iter().enumerate() {
        let spacing = match &body.nodes {
            NodeSource::Lattice { spacing, .. } => *spacing,
            NodeSource::Explicit { volumes, .. } => {
                (volumes.iter().sum::<f64>() / volumes.len().max(1) as f64).cbrt()
            }
        };
        let m = body.horizon / spacing;
        if !(HORIZON_SPACINGS.0..=HORIZON_SPACINGS.1).contains(&m) {
            let block = blocks_of_bodies(&get("body"), deck, k);
            out.push(
                Diagnostic::new(
                    block.map_or(deck.body_spans[k], |b| key_span(b, "horizon")),
                    format!("body `{}`: a horizon of {m:.3} spacings is outside the usual {}–{}", body.name, HORIZON_SPACINGS.0, HORIZON_SPACINGS.1),
                    "check the value",
                )
                .help(if m < HORIZON_SPACINGS.0 {
                    "with fewer than 2 spacings a node has few bonds and the modulus and fracture are poorly resolved; 3 is usual"
                } else {
                    "bond count and cost grow as the cube of the horizon in spacings; 3 is usual"
                })
                .warning(),
            );
        }
    }
    // Output blocks with an `every`, in the order of the outputs that have one.
    let timed: Vec<&Block> = get("output")
        .iter()
        .flat_map(|b| &b.entries)
        .filter_map(|e| match e {
            Entry::Block(b) if has_key(b, "every") => Some(b),
            _ => None,
        })
        .collect();
    let everies = deck.outputs.iter().filter_map(|o| match o {
        Output::Vtk { every, .. } | Output::History { every, .. } => Some(*every),
        _ => None,
    });
    for (every, block) in everies.zip(timed) {
        let longer = match (every, deck.run) {
            (Every::Time(t), RunLength::Duration(d)) => t > d,
            (Every::Steps(n), RunLength::Steps(s)) => n > s,
            _ => false,
        };
        if longer {
            out.push(
                Diagnostic::new(
                    key_span(block, "every"),
                    format!(
                        "`{}` is written less often than once in the run",
                        block.kind.text
                    ),
                    "longer than the run",
                )
                .help("only the first state is written; make `every` shorter than the run's length")
                .warning(),
            );
        }
    }
    out
}

/// The span of `key`'s assignment in `block`, or the block's.
fn key_span(block: &Block, key: &str) -> Span {
    block
        .entries
        .iter()
        .find_map(|e| match e {
            Entry::Assign { key: k, .. } if k.text == key => Some(k.span),
            _ => None,
        })
        .unwrap_or(block.kind.span)
}

fn has_key(block: &Block, key: &str) -> bool {
    block
        .entries
        .iter()
        .any(|e| matches!(e, Entry::Assign { key: k, .. } if k.text == key))
}

/// The `body` block that made body `k` of the deck (by its span).
fn blocks_of_bodies<'a>(bodies: &[&'a Block], deck: &CheckedDeck, k: usize) -> Option<&'a Block> {
    bodies
        .iter()
        .copied()
        .find(|b| b.span == deck.body_spans[k])
}
