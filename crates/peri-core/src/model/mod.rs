//! The model a scenario becomes: nodes ([`nodes`]) filled from the bodies ([`fill`]),
//! kinematic constraints and loads ([`constraints`]), periodic images ([`periodic`]), bond
//! properties per pair of classes ([`pairs`]) and the bonds themselves ([`bonds`]).
//! Built once; the step then changes positions, velocities and bond weights only.

pub mod bonds;
pub mod constraints;
pub(crate) mod fill;
pub mod nodes;
pub mod pairs;
pub(crate) mod periodic;
