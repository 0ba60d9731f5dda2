//! What makes results the same bits on any thread and rank count: an exact,
//! order-independent sum ([`exact_sum`]), what a distributed run needs of MPI ([`comm`];
//! the backend lives in the CLI), recursive bisection by bond ends ([`decomposition`]) and
//! one rank's part of the model with its ghosts and their exchange (`halo`).

pub mod comm;
pub mod decomposition;
pub mod exact_sum;
pub(crate) mod halo;
