//! Bond forces: the PMB kernel over one node's family ([`pmb`]), the general path for
//! families with plugin laws or fatigue ([`general`]), and the one gather → law → scatter
//! helper every batch call to a law goes through ([`batch`]).

pub(crate) mod batch;
pub(crate) mod general;
pub mod isa;
pub(crate) mod laws;
pub(crate) mod lps;
#[cfg(target_arch = "x86_64")]
mod lps_x86;
pub(crate) mod pmb;
#[cfg(target_arch = "x86_64")]
pub(crate) mod pmb_x86;
