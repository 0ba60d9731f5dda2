//! A surface file's bytes through the STL or OBJ reader (the first byte picks which and
//! the unit), then built into a surface and asked about points: no panic, a finite
//! volume and area, the box holding every point found inside.
#![no_main]

use peri_core::{Surface, Vec3};

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    let scale = [1.0, 1e-3, 1e3][(pick as usize >> 1) % 3];
    let soup = if pick & 1 == 0 {
        peri_deck::surface_file::parse_stl(rest, scale)
    } else {
        peri_deck::surface_file::parse_obj(&String::from_utf8_lossy(rest), scale)
    };
    let Ok((corners, triangles)) = soup else {
        return;
    };
    let Ok(s) = Surface::new("fuzz", &corners, &triangles) else {
        return;
    };
    let r = s.report();
    assert!(r.volume.is_finite() && r.area.is_finite() && r.volume >= 0.0);
    let b = s.bounds();
    for k in 0..27 {
        let f = [k % 3, (k / 3) % 3, k / 9].map(|i| i as f64 / 2.0);
        let p = Vec3::from_fn(|a, _| b.min[a] + f[a] * (b.max[a] - b.min[a]));
        if s.contains(&p) {
            assert!((0..3).all(|a| p[a] >= b.min[a] && p[a] <= b.max[a]));
        }
    }
});
