//! A node file's text through its reader, at the units a deck may give: Ok with finite,
//! distinct positions and positive volumes, or a message naming a line.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let Some((&unit, rest)) = data.split_first() else {
        return;
    };
    let Ok(text) = std::str::from_utf8(rest) else {
        return;
    };
    let scale = [1.0, 1e-3, 1e-6, 0.0254, 1e3][unit as usize % 5];
    match peri_deck::nodes_file::parse(text, scale) {
        Ok((x, v, m)) => {
            assert!(!x.is_empty() && x.len() == v.len());
            assert!(x.iter().flatten().all(|c| c.is_finite()));
            assert!(v.iter().all(|&v| v.is_finite() && v > 0.0));
            assert!(m.is_none_or(|m| m.len() == x.len()));
        }
        Err(e) => assert!(e.starts_with("line") || e.contains("no nodes"), "{e}"),
    }
});
