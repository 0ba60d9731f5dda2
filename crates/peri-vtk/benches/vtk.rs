//! Frame output throughput: an n³ block (default n = 100, 10⁶ nodes) with every field,
//! captured, encoded and written for each compression.
//!
//! `cargo bench -p peri-vtk --bench vtk [-- n=100 frames=4]` prints one `key=value` line
//! per case, rates counting the frame's array data (points, fields, cells): `writer_*`
//! is one frame encoded and written on one thread; `capture_s` is what the stepping
//! thread spends per frame (computing the fields, in parallel); `pipeline_mb_per_s` is
//! the whole, capture and writer overlapping, over `frames` frames.

use std::time::Instant;

use peri_core::{Body, Failure, NodeSource, PmbMaterial, Scenario, Shape, Simulation, Vec3};
use peri_vtk::{Compression, Field, Frame, Series};

fn arg(args: &[String], key: &str, default: usize) -> usize {
    args.iter()
        .find_map(|a| a.strip_prefix(&format!("{key}=")))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (n, frames) = (arg(&args, "n", 100), arg(&args, "frames", 4));
    let dx = 1e-3;
    let sc = Scenario {
        materials: vec![PmbMaterial::new(
            "glass",
            2200.0,
            14.9e9,
            Failure::CriticalStretch(5e-4),
        )],
        bodies: vec![Body {
            name: "block".into(),
            material: 0,
            horizon: 3.0001 * dx,
            nodes: NodeSource::Lattice {
                shape: Shape::Box {
                    min: Vec3::zeros(),
                    max: Vec3::repeat(n as f64 * dx),
                },
                spacing: dx,
                anchor: None,
            },
            initial_velocity: [0.0; 3],
        }],
        ..Default::default()
    };
    let mut sim = Simulation::new(&sc, 0).expect("the bench block is valid");
    for (k, v) in sim.nodes_mut().velocity.iter_mut().enumerate() {
        *v = [1e-3 * (k % 7) as f64, 0.0, 1e-3 * (k % 3) as f64];
    }
    sim.run(2);
    let t = Instant::now();
    let probe = Frame::capture(&sim, &Field::ALL);
    println!(
        "case=vtk-capture nodes={} frame_mb={:.1} capture_s={:.3} (alone, every field)",
        sim.nodes().n_owned,
        probe.data_bytes() as f64 / 1e6,
        t.elapsed().as_secs_f64()
    );
    let t = Instant::now();
    let _ = Frame::capture(&sim, &[Field::Displacement, Field::Velocity, Field::Damage]);
    println!(
        "case=vtk-capture fields=displacement,velocity,damage capture_s={:.3}",
        t.elapsed().as_secs_f64()
    );
    for f in [Field::Stress, Field::BrokenBonds, Field::Damage] {
        let t = Instant::now();
        let _ = Frame::capture(&sim, &[f]);
        println!(
            "case=vtk-capture fields={} capture_s={:.3}",
            f.name(),
            t.elapsed().as_secs_f64()
        );
    }
    let dir = std::env::temp_dir().join(format!("peri-vtk-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    for compression in [Compression::None, Compression::Lz4, Compression::Zlib] {
        // The writer alone: encode and write one frame on this thread.
        let frame = Frame::capture(&sim, &Field::ALL);
        let bytes = frame.data_bytes();
        let path = dir.join("alone.vtu");
        let t = Instant::now();
        peri_vtk::frame::write_vtk(&path, frame.into_vtk(), compression).expect("writable");
        let alone = t.elapsed().as_secs_f64();
        let file_mb = std::fs::metadata(&path).unwrap().len() as f64 / 1e6;
        // The pipeline: capture on the stepping thread, encode and write on the writer's.
        let mut series = Series::create(&dir, "bench", compression).expect("temp dir");
        let mut capture = 0.0;
        let clock = Instant::now();
        for _ in 0..frames {
            let t = Instant::now();
            let frame = Frame::capture(&sim, &Field::ALL);
            capture += t.elapsed().as_secs_f64();
            series.submit(frame, None).expect("writable");
        }
        series.finish().expect("written");
        let total = clock.elapsed().as_secs_f64();
        println!(
            "case=vtk compression={} nodes={} frame_mb={:.1} file_mb={file_mb:.1} writer_s={alone:.3} writer_mb_per_s={:.1} frames={frames} capture_s={:.3} pipeline_mb_per_s={:.1}",
            format!("{compression:?}").to_lowercase(),
            sim.nodes().n_owned,
            bytes as f64 / 1e6,
            bytes as f64 / alone / 1e6,
            capture / frames as f64,
            (bytes * frames) as f64 / total / 1e6
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
