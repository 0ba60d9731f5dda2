//! Bond forces: the PMB kernel over one node's family ([`pmb`]), the general path for
//! families with plugin laws or fatigue ([`general`]), and the one gather → law → scatter
//! helper every batch call to a law goes through ([`batch`]).

pub(crate) mod batch;
pub(crate) mod general;
pub(crate) mod laws;
pub(crate) mod pmb;
