//! The built-in demonstration problem, until decks can say it.
//!
//! Dynamic crack growth in a pre-cracked glass plate pulled apart, in the geometry of the
//! crack-branching problem of Ha & Bobaru (2010): a 100 × 40 × 2 mm soda-lime glass plate
//! (thicker when Δx > 0.5 mm: four layers at least) with a 50 mm edge crack on its
//! mid-line. Grips one horizon deep along both long edges move apart at
//! [`GRIP_SPEED`] each, and the plate starts in the matching uniform stretching motion
//! ([`start_stretching`]), so no shock leaves the grips and the crack runs from the tip of
//! the pre-crack.

use peri_core::{
    Body, BoundaryCondition, Failure, NodeSource, PmbMaterial, PreCrack, Scenario, Shape,
    Simulation, Timestep, Vec3,
};

/// Plate size [m]: length (x), width (y); the thickness is max(2 mm, 4Δx).
pub const PLATE: [f64; 2] = [0.100, 0.040];
/// Length of the pre-crack from the left edge [m].
pub const CRACK_LENGTH: f64 = 0.050;
/// Speed of each grip [m/s].
pub const GRIP_SPEED: f64 = 0.1;

/// The plate with lattice spacing `dx` [m] and horizon 3Δx.
pub fn precracked_plate(dx: f64) -> Scenario {
    let [lx, ly] = PLATE;
    let lz = 0.002f64.max(4.0 * dx);
    // Soda-lime glass: E = 72 GPa, so k = E/(3(1 − 2ν)) = 48 GPa for bond-based PD's
    // ν = 1/4; ρ = 2440 kg/m³, G = 3.8 J/m².
    let glass = PmbMaterial::new("glass", 2440.0, 48e9, Failure::FractureEnergy(3.8));
    let depth = 3.0 * dx;
    let grip = |y0: f64, y1: f64, vy: f64| BoundaryCondition::Velocity {
        region: Shape::Box {
            min: Vec3::new(-1.0, y0, -1.0),
            max: Vec3::new(1.0, y1, 1.0),
        },
        velocity: [0.0, vy, 0.0],
        components: [false, true, false],
    };
    Scenario {
        materials: vec![glass],
        bodies: vec![Body {
            name: "plate".into(),
            material: 0,
            horizon: 3.0001 * dx,
            nodes: NodeSource::Lattice {
                shape: Shape::Box {
                    min: Vec3::zeros(),
                    max: Vec3::new(lx, ly, lz),
                },
                spacing: dx,
                anchor: None,
            },
            initial_velocity: [0.0; 3],
        }],
        boundary_conditions: vec![
            grip(ly - depth, 1.0, GRIP_SPEED),
            grip(-1.0, depth, -GRIP_SPEED),
        ],
        pre_cracks: vec![PreCrack {
            origin: Vec3::new(-dx, 0.5 * ly, -dx),
            edge_a: Vec3::new(CRACK_LENGTH + dx, 0.0, 0.0),
            edge_b: Vec3::new(0.0, 0.0, lz + 2.0 * dx),
        }],
        timestep: Timestep::Auto { safety: 0.8 },
        ..Default::default()
    }
}

/// Gives the plate between the grips the velocity field of uniform stretching, matching
/// the grips at their inner edges (`dx` [m] as given to [`precracked_plate`]).
pub fn start_stretching(sim: &mut Simulation, dx: f64) {
    let half = 0.5 * PLATE[1];
    let nodes = sim.nodes_mut();
    for (v, x) in nodes.velocity.iter_mut().zip(&nodes.reference) {
        v[1] = GRIP_SPEED * ((x[1] - half) / (half - 3.0 * dx)).clamp(-1.0, 1.0);
    }
    sim.refresh();
}
