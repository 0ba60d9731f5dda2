//! Checkpoints, damaged: the first byte picks how.
//!
//! - 0: the rest is a whole checkpoint file (header and state), read by `peri inspect`'s
//!   reader and restored into a small model.
//! - 1: edits to a real state of that model (flip, cut, insert), restored as they are:
//!   the checksums must refuse them.
//! - 2: the same edits with every section's CRC-32 made right again, so that the readers
//!   behind the checksums see the damage: a state written by another deck, or by a bug.
//!
//! Whatever the bytes, restoring never panics, and a refused state changes nothing.
#![no_main]

use std::path::Path;
use std::sync::{Mutex, OnceLock};

use peri_core::Simulation;

/// A block struck by a sphere, a few steps in, with contact on: every section present.
const DECK: &str = r#"
material glass { density = 2200 kg/m^3  bulk_modulus = 14.9 GPa  critical_stretch = 1e-3 }
body block { material = glass  lattice = cubic(spacing = 1 mm)  horizon = 3.0001 mm
             shape = box(min = (0, 0, 0), max = (6 mm, 6 mm, 3 mm)) }
impactor ball { shape = sphere(radius = 2 mm)  mass = 1 g  position = (3 mm, 3 mm, 5.01 mm)
                velocity = (0, 0, -50 m/s) }
run { steps = 40  contact = true }
"#;

struct Model {
    sim: Simulation,
    state: Vec<u8>,
}

fn model() -> &'static Mutex<Model> {
    static M: OnceLock<Mutex<Model>> = OnceLock::new();
    M.get_or_init(|| {
        let deck =
            peri_deck::load_str(DECK, "fuzz.peri", Path::new("."), &[]).expect("the deck checks");
        let mut sim = Simulation::new(&deck.scenario, 1).expect("the model builds");
        sim.run(20);
        let state = sim.save_state().expect("it saves");
        Mutex::new(Model { sim, state })
    })
}

/// `state` with the edits of `ops` (6 bytes each: what, where (u32), value).
fn edited(state: &[u8], ops: &[u8]) -> Vec<u8> {
    let mut s = state.to_vec();
    for op in ops.chunks_exact(6) {
        let at = u32::from_le_bytes(op[1..5].try_into().unwrap()) as usize % (s.len() + 1);
        match op[0] % 3 {
            0 if at < s.len() => s[at] ^= op[5].max(1),
            1 => s.truncate(at),
            _ => s.insert(at, op[5]),
        }
    }
    s
}

/// Every section's CRC-32 recomputed, as far as the frames can be walked.
fn resealed(mut s: Vec<u8>) -> Vec<u8> {
    let word = |s: &[u8], at: usize| -> Option<usize> {
        Some(u64::from_le_bytes(s.get(at..at + 8)?.try_into().ok()?) as usize)
    };
    let mut at = 8;
    while let Some(n) = word(&s, at).filter(|&n| n <= 64) {
        let Some(len) = word(&s, at + 8 + n) else {
            break;
        };
        let Some(end) = (at + 16 + n).checked_add(len).filter(|&e| e + 4 <= s.len()) else {
            break;
        };
        let crc = crc32fast::hash(&s[at..end]);
        s[end..end + 4].copy_from_slice(&crc.to_le_bytes());
        at = end + 4;
    }
    s
}

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let mut m = model().lock().unwrap_or_else(|e| e.into_inner());
    let bytes = match mode % 3 {
        0 => {
            let _ = peri_cli::runner::describe_checkpoint(rest);
            rest.to_vec()
        }
        1 => edited(&m.state, rest),
        _ => resealed(edited(&m.state, rest)),
    };
    let _ = Simulation::inspect_state(&bytes);
    let before = m.sim.save_state().expect("it saves");
    match m.sim.restore_state(&bytes) {
        Err(e) => {
            assert!(!e.is_empty());
            assert!(
                m.sim.save_state().expect("it saves") == before,
                "a refused state changed the model"
            );
        }
        Ok(()) => {
            // Accepted: the model must still step (or stop with a fault), then go back.
            m.sim.run(2);
            let good = m.state.clone();
            m.sim.restore_state(&good).expect("the real state restores");
        }
    }
});
