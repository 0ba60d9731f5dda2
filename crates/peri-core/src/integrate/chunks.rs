//! How the step is shared out: a fixed list of node ranges ("chunks") of about
//! [`CHUNK_BOND_ENDS`] bond ends each, one parallel task a chunk. Each task writes only
//! the slots of its own nodes and of their bonds ([`Disjoint`]), so no write races and a
//! fixed order of every per-node sum: the results do not depend on the thread count.

use std::ops::Range;

use crate::model::bonds::BondFamilies;

/// Bond ends per parallel task in the step.
const CHUNK_BOND_ENDS: usize = 16 * 1024;

/// Raw access to a slice shared among tasks that touch disjoint ranges of it.
#[derive(Clone, Copy)]
pub(crate) struct Disjoint<T>(*mut T, usize);

// SAFETY: a `Disjoint` only hands out ranges, and every caller hands each range to one
// task (chunks never overlap), so no element is ever reached from two threads at once.
unsafe impl<T: Send> Send for Disjoint<T> {}
// SAFETY: as above.
unsafe impl<T: Send> Sync for Disjoint<T> {}

impl<T> Disjoint<T> {
    pub fn new(s: &mut [T]) -> Self {
        Self(s.as_mut_ptr(), s.len())
    }

    /// # Safety
    /// No two live slices from one `Disjoint` may overlap, and the slice must not outlive
    /// the borrow it was made from.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn slice(&self, r: Range<usize>) -> &mut [T] {
        assert!(r.start <= r.end && r.end <= self.1);
        // SAFETY: in bounds (checked), disjoint by the caller's contract.
        unsafe { std::slice::from_raw_parts_mut(self.0.add(r.start), r.end - r.start) }
    }
}

/// Node ranges of about [`CHUNK_BOND_ENDS`] bond ends each.
pub(crate) fn chunk_ranges(bonds: &BondFamilies, n: usize) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    let mut start = 0;
    while start < n {
        let mut end = start + 1;
        while end < n
            && (bonds.offsets[end] - bonds.offsets[start]) as usize + 1 < CHUNK_BOND_ENDS
            && end - start < 4096
        {
            end += 1;
        }
        out.push(start..end);
        start = end;
    }
    out
}
