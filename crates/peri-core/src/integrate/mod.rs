//! Time integration: velocity Verlet ([`velocity_verlet`]) over fixed node ranges shared
//! among threads ([`chunks`]).

pub(crate) mod chunks;
pub(crate) mod velocity_verlet;
