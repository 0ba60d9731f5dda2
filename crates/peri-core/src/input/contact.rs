//! Short-range contact between nodes as the scenario switches it on (the force itself is
//! [`crate::contact`]).

/// Short-range contact settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactSettings {
    /// c_s / c, the contact stiffness relative to the micromodulus; default 15.
    pub stiffness_factor: f64,
    /// Verlet-list skin as a fraction of the node spacing; default 0.5.
    pub skin: f64,
}

impl Default for ContactSettings {
    fn default() -> Self {
        Self {
            stiffness_factor: 15.0,
            skin: 0.5,
        }
    }
}
