//! Load cycles for fatigue (Silling & Askari's remaining-life model): at the end of each
//! cycle every fatiguing bond's stretch range goes to its law ([`crate::forces::laws`]).

use std::sync::Arc;

use super::Simulation;

impl Simulation {
    /// Ends a load cycle for fatigue: each fatiguing bond's stretch range over the cycle
    /// goes to its fatigue law (with the cycles the material says one stands for), bonds
    /// whose life is spent break, and the next cycle starts. Called at the end of each
    /// impact of a schedule; call it yourself for other loadings. Nothing happens without
    /// fatigue.
    pub fn end_cycle(&mut self) {
        if !self.laws.fatigue() || self.laws.error.first.is_some() {
            return;
        }
        let pool = Arc::clone(&self.pool);
        let Simulation {
            laws,
            bonds,
            pairs,
            chunks,
            broke,
            ..
        } = self;
        pool.install(|| laws.cycle(bonds, pairs, chunks, broke));
        self.laws.error.take(&*self.ranks.comm);
        self.laws.cycles += 1;
        // Spent bonds broke outside the force pass.
        self.refresh_bond_stiffness();
    }
}
