//! A mesh file's bytes through the Gmsh or Abaqus reader (the first byte picks which and
//! the unit): Ok with finite centroids, positive finite volumes and sets of existing
//! elements, or a message.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    let ext = if pick & 1 == 0 { "msh" } else { "inp" };
    let scale = [1.0, 1e-3, 1e-6, 0.0254][(pick as usize >> 1) % 4];
    match peri_deck::mesh_file::parse(rest, ext, scale) {
        Ok(m) => {
            assert!(!m.positions.is_empty() && m.positions.len() == m.volumes.len());
            assert!(m.positions.iter().flatten().all(|c| c.is_finite()));
            assert!(m.volumes.iter().all(|&v| v.is_finite() && v > 0.0));
            let n = m.positions.len() as u32;
            assert!(m.sets.values().all(|s| !s.is_empty() && s.iter().all(|&e| e < n)));
            assert_eq!(m.kinds.iter().sum::<usize>(), m.positions.len());
        }
        Err(e) => assert!(!e.is_empty()),
    }
});
