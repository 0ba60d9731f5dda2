//! The parser and checker never panic: random bytes, and random mutations of valid decks
//! (characters deleted, duplicated, replaced, lines swapped), all end in Ok or a
//! diagnostic that renders. A bounded run (a few thousand cases) goes with every test run.

use std::path::Path;

use peri_deck::load_str;
use proptest::prelude::*;

const VALID: &[&str] = &[
    include_str!("../../../decks/glass-hertz.peri"),
    include_str!("../../../decks/precracked-plate.peri"),
    include_str!("../../../decks/bimaterial-bar.peri"),
    include_str!("../../../decks/wave-in-a-bar.peri"),
    include_str!("../../../tests/decks/ok/every-feature.peri"),
];

/// Parse, check and render: the only acceptable outcomes are Ok and a diagnostic.
fn exercise(text: &str) {
    if let Err(e) = load_str(text, "fuzz.peri", Path::new("/nonexistent"), &[]) {
        let out = e.render();
        assert!(!out.is_empty());
    }
}

#[derive(Debug, Clone)]
enum Mutation {
    Delete(usize, usize),
    Duplicate(usize, usize),
    Replace(usize, char),
    SwapLines(usize, usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let ch = prop_oneof![
        Just('{'),
        Just('}'),
        Just('('),
        Just(')'),
        Just('='),
        Just(','),
        Just('#'),
        Just('"'),
        Just('-'),
        Just('^'),
        Just('*'),
        Just('/'),
        Just('e'),
        Just('.'),
        Just('0'),
        Just('m'),
        Just(' '),
        Just('\n'),
        Just('µ'),
        Just('9'),
        any::<char>(),
    ];
    prop_oneof![
        (any::<usize>(), 1..20usize).prop_map(|(a, n)| Mutation::Delete(a, n)),
        (any::<usize>(), 1..40usize).prop_map(|(a, n)| Mutation::Duplicate(a, n)),
        (any::<usize>(), ch).prop_map(|(a, c)| Mutation::Replace(a, c)),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapLines(a, b)),
    ]
}

fn apply(text: &str, muts: &[Mutation]) -> String {
    let mut chars: Vec<char> = text.chars().collect();
    for m in muts {
        if chars.is_empty() {
            break;
        }
        let at = |a: usize, len: usize| a % len;
        match *m {
            Mutation::Delete(a, n) => {
                let s = at(a, chars.len());
                let e = (s + n).min(chars.len());
                chars.drain(s..e);
            }
            Mutation::Duplicate(a, n) => {
                let s = at(a, chars.len());
                let e = (s + n).min(chars.len());
                let piece: Vec<char> = chars[s..e].to_vec();
                chars.splice(e..e, piece);
            }
            Mutation::Replace(a, c) => {
                let s = at(a, chars.len());
                chars[s] = c;
            }
            Mutation::SwapLines(a, b) => {
                let t: String = chars.iter().collect();
                let mut lines: Vec<&str> = t.lines().collect();
                if lines.len() > 1 {
                    let (x, y) = (at(a, lines.len()), at(b, lines.len()));
                    lines.swap(x, y);
                }
                chars = lines.join("\n").chars().collect();
            }
        }
    }
    chars.into_iter().collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4000, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        exercise(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn mutated_decks_never_panic(deck in 0..VALID.len(), muts in proptest::collection::vec(mutation(), 1..6)) {
        exercise(&apply(VALID[deck], &muts));
    }
}

#[test]
fn the_valid_seeds_are_valid() {
    for d in VALID {
        // The node-file deck needs its directory; the seeds here all use lattices.
        load_str(d, "seed.peri", Path::new("."), &[]).unwrap_or_else(|e| panic!("{}", e.render()));
    }
}
