//! The evolving state of a simulation as bytes, and back: what a checkpoint holds.
//!
//! Only what changes as the run goes is stored — positions, velocities, accelerations,
//! least stretches, bond weights, bond-law and fatigue state, the contact lists exactly
//! as built, rigid bodies, schedule trackers, impact records, the energy ledger, time and
//! step. The rest
//! (nodes, families, pairs) is rebuilt from the same scenario, so a checkpoint is only
//! valid for the scenario that wrote it; the caller checks that (peri stores a hash of the
//! deck beside it). Restoring and stepping on gives the same bits as never stopping.
//!
//! Each component that changes says how it is saved and read back once, in its
//! [`Persist`] implementation; the owner only lists the components in order.
//! Layout: little-endian; each array is its length (u64) then its elements; a fixed
//! 8-byte tag opens the block so that a file of another kind is refused at once, and the
//! values are grouped in named sections, each with its CRC-32, all checked before a value
//! is read.

mod codec;

pub use codec::Section;
pub(crate) use codec::{Reader, Writer};

/// A component's evolving state, saved and read back in one place.
///
/// Reading is apart from installing: the owner reads every component and checks the whole
/// checkpoint first, then installs what it read, so a damaged file changes nothing.
pub(crate) trait Persist {
    /// What a list of these is called in messages ("impactors").
    const WHAT: &'static str;
    /// What [`Persist::read`] gives back, for [`Persist::install`].
    type Saved;
    /// Appends the state to `w`.
    fn save(&self, w: &mut Writer);
    /// Reads what [`Persist::save`] wrote, checking that it fits this component.
    fn read(&self, r: &mut Reader<'_>) -> Result<Self::Saved, String>;
    /// Makes what was read this component's state.
    fn install(&mut self, saved: Self::Saved);
}

/// A fixed list of components (the model says how many): the count, then each.
impl<T: Persist> Persist for Vec<T> {
    const WHAT: &'static str = T::WHAT;
    type Saved = Vec<T::Saved>;

    fn save(&self, w: &mut Writer) {
        w.u64(self.len() as u64);
        for x in self {
            x.save(w);
        }
    }

    fn read(&self, r: &mut Reader<'_>) -> Result<Self::Saved, String> {
        r.count(T::WHAT, self.len())?;
        self.iter().map(|x| x.read(r)).collect()
    }

    fn install(&mut self, saved: Self::Saved) {
        for (x, s) in self.iter_mut().zip(saved) {
            x.install(s);
        }
    }
}
