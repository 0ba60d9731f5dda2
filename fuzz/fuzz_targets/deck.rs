//! A deck's text through the parser and the checker: Ok, or a diagnostic that renders.
#![no_main]

use std::path::Path;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Err(e) = peri_deck::load_str(text, "fuzz.peri", Path::new("/nonexistent"), &[]) {
        assert!(!e.render().is_empty());
    }
});
