//! The PMB bond force: one node's family, gathered.
//!
//! Seed eqs. 7–14: for each bond of node i with stretch `s = |ξ+η|/|ξ| − 1`,
//! force density `c s β V_j (ξ+η)/|ξ+η|`; the bond breaks for good when
//! `s > min(s0_i, s0_j)` with `s0_i = s00 − α s_min,i`, `s_min,i` being the least stretch
//! of node i's live bonds at the previous step, and s00, α those of the bond's pair. By
//! default ([`BreakOrder::NextStep`], as EMU and LAMMPS) a bond found past its threshold
//! still acts in that step and its stretch counts in the new s_min; with
//! [`BreakOrder::SameStep`] it is gone at once.
//!
//! Every node sums only its own bonds, in storage order, so its force does not depend on
//! how nodes are shared out among threads. The exact threshold needs `s_min,j` of the far
//! end; it is looked up only when the stretch passes a per-pair lower bound of all
//! thresholds, `s00 − α·max_k s_min,k`, which almost no bond does.

use super::isa::Isa;
#[cfg(target_arch = "x86_64")]
use super::pmb_x86 as x86;
use crate::input::BreakOrder;
use crate::model::bonds::family::{refined, WEIGHT_ONE};
use crate::model::pairs::PairProperties;

/// Pair properties laid out for the hot loop.
#[derive(Debug, Clone, Default)]
pub(crate) struct PairKernel {
    /// c / WEIGHT_ONE [N/m⁶]: the fixed-point weight scale folded in.
    pub c_scaled: Vec<f64>,
    /// `c_scaled` padded with zeros to 256 entries, one for every `u8` pair number, so
    /// that the vector paths gather from it unchecked ([`Self::c_table`]).
    c_table: Vec<f64>,
    pub s00: Vec<f64>,
    pub alpha: Vec<f64>,
    /// Lower bound of every threshold of the pair this step.
    pub lower: Vec<f64>,
    /// The least of `lower` over all pairs: one comparison screens a group of bonds.
    pub lowest: f64,
    /// `(s00, α)` when every pair has the same: the vector paths then test the exact
    /// thresholds of a group that passed the screen before they look at it lane by lane.
    pub uniform: Option<(f64, f64)>,
    /// Whether a bond that breaks still acts in the step it breaks in
    /// ([`BreakOrder::NextStep`]).
    pub acts_while_breaking: bool,
    /// The vector path that runs the bond groups.
    pub isa: Isa,
    /// Whether every bond is kept whatever its stretch (a relaxation's iterations): the
    /// screen is then +∞.
    pub holds: bool,
    /// The largest s_min of any node the bounds were last set from.
    pub max_s_min: f64,
}

impl PairKernel {
    pub fn new(pairs: &[PairProperties], order: BreakOrder) -> Self {
        Self {
            c_scaled: pairs.iter().map(|p| p.micromodulus / WEIGHT_ONE).collect(),
            c_table: (0..256)
                .map(|p| pairs.get(p).map_or(0.0, |p| p.micromodulus / WEIGHT_ONE))
                .collect(),
            s00: pairs.iter().map(|p| p.critical_stretch).collect(),
            alpha: pairs.iter().map(|p| p.compression).collect(),
            lower: pairs.iter().map(|p| p.critical_stretch).collect(),
            lowest: pairs
                .iter()
                .map(|p| p.critical_stretch)
                .fold(f64::INFINITY, f64::min),
            uniform: pairs
                .first()
                .map(|p| (p.critical_stretch, p.compression))
                .filter(|&u| {
                    pairs
                        .iter()
                        .all(|p| (p.critical_stretch, p.compression) == u)
                }),
            acts_while_breaking: order == BreakOrder::NextStep,
            isa: Isa::detect(),
            holds: false,
            max_s_min: 0.0,
        }
    }

    /// [`Self::c_scaled`] for every `u8` pair number (0 past the pairs).
    #[inline(always)]
    pub(crate) fn c_table(&self) -> &[f64; 256] {
        self.c_table.as_slice().try_into().unwrap_or(&[0.0; 256])
    }

    /// Sets the per-pair lower bounds from the largest s_min of any node.
    pub fn set_bounds(&mut self, max_s_min: f64) {
        self.max_s_min = max_s_min;
        for p in 0..self.s00.len() {
            self.lower[p] = if self.alpha[p] == 0.0 {
                self.s00[p]
            } else {
                self.s00[p] - self.alpha[p] * max_s_min
            };
        }
        self.lowest = match self.holds {
            true => f64::INFINITY,
            false => self.lower.iter().cloned().fold(f64::INFINITY, f64::min),
        };
    }

    /// Keeps every bond whatever its stretch (`true`), or breaks them by their thresholds
    /// again.
    pub fn hold_bonds(&mut self, hold: bool) {
        self.holds = hold;
        self.set_bounds(self.max_s_min);
    }
}

/// The bond arrays of one node's family; `weight` is writable so bonds can break.
pub(crate) struct Family<'a> {
    pub neighbour: &'a [u32],
    pub inv_length: &'a [f32],
    pub inv_fix: &'a [i8],
    pub weight: &'a mut [u16],
    pub pair: &'a [u8],
}

impl Family<'_> {
    /// The family read only.
    #[inline(always)]
    pub(crate) fn slices(&self) -> crate::model::bonds::stiffness::FamilySlices<'_> {
        crate::model::bonds::stiffness::FamilySlices {
            neighbour: self.neighbour,
            inv_length: self.inv_length,
            inv_fix: self.inv_fix,
            weight: self.weight,
            pair: self.pair,
        }
    }
}

/// Bonds evaluated side by side: each lane keeps its own sums, added in a fixed order at
/// the end, so the result depends only on the family, never on threads or on the
/// instruction set that ran it.
pub(crate) const LANES: usize = 8;

/// How many groups past the screen a vector path keeps before it settles them.
const PENDING: usize = 16;

/// The groups of one family pass whose stretches passed the screen, kept for the exact
/// test until the loop is through them (or the room is full). In damaged material most
/// groups pass the screen (a live bond past s00 survives where compression at either end
/// raises its threshold: two groups in three in the fracture bench), and a branch on the
/// stretch there waits out the square root and is hard to predict; the loop instead
/// stores each group's stretches here and counts the slot only when the group passed,
/// with no branch. A bond found past its threshold still acts in the step it breaks in,
/// so settling later changes nothing the loop computes; groups are settled in order, so
/// the energy they release adds up in the order the portable path adds it.
///
/// The count of kept groups lives with the loop, not here (`n` below), so that it stays
/// in a register: the stores of the stretches through [`Self::slot`] could otherwise
/// overwrite it as far as the compiler knows, and it went back to memory at every group.
pub(crate) struct Pending {
    s: [std::mem::MaybeUninit<[f64; LANES]>; PENDING],
    /// Each kept group's first bond and the lanes that passed.
    at: [(u32, u8); PENDING],
}

impl Pending {
    #[inline(always)]
    pub(crate) fn new() -> Self {
        Self {
            s: [const { std::mem::MaybeUninit::uninit() }; PENDING],
            at: [(0, 0); PENDING],
        }
    }

    /// Where the next group's eight stretches go, `n` groups being kept (written whether
    /// or not it is kept).
    #[inline(always)]
    pub(crate) fn slot(&mut self, n: usize) -> *mut f64 {
        self.s[n].as_mut_ptr() as *mut f64
    }

    /// Keeps the group from `base` whose stretches were written to [`Self::slot`] if
    /// `lanes` (those past the screen) is not empty, counting it in `n`; returns whether
    /// the room is full.
    #[inline(always)]
    pub(crate) fn keep(&mut self, n: &mut usize, base: usize, lanes: u8) -> bool {
        self.at[*n] = (base as u32, lanes);
        *n += usize::from(lanes != 0);
        *n == PENDING
    }

    /// Settles the first `n` kept groups in order (the caller then counts none): where
    /// every pair has the same s00 and α, `exact(stretches, neighbours, (s00, α))` gives
    /// the lanes past their exact thresholds s00 − α max(s_min,i, s_min,j) (as `breaks`
    /// computes them; the vector paths compute them a vector at a time), so that the
    /// scalar test runs only for a group in which a bond does break. Returns whether one
    /// did.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn settle(
        &mut self,
        n: usize,
        (yi, s_min_i, state, s_min_prev): End<'_>,
        fam: &mut Family<'_>,
        k: &PairKernel,
        sums: &mut Sums,
        exact: impl Fn(&[f64; LANES], &[u32], (f64, f64)) -> u8,
    ) -> bool {
        let mut broke = false;
        for g in 0..n {
            // SAFETY: slots below n were written (`slot`) before `keep` counted them.
            let s = unsafe { self.s[g].assume_init_ref() };
            let (base, mut past) = (self.at[g].0 as usize, self.at[g].1);
            if let Some(uniform) = k.uniform {
                past &= exact(s, &fam.neighbour[base..base + LANES], uniform);
            }
            if past != 0 {
                broke |= break_lanes(s, base, yi, s_min_i, fam, state, s_min_prev, k, sums);
            }
        }
        broke
    }
}

/// Node i's end of a family pass: its position and volume, its least stretch at the
/// last step, every node's state and every node's least stretch at the last step.
pub(crate) type End<'s> = ([f64; 4], f64, &'s [[f64; 4]], &'s [f64]);

/// The sums of each lane: force density [N/m³] and least stretch of the bonds that act;
/// and what the bonds broken in the pass held.
pub(crate) struct Sums {
    pub fx: [f64; LANES],
    pub fy: [f64; LANES],
    pub fz: [f64; LANES],
    pub s_min: [f64; LANES],
    pub released: Released,
}

/// What the bonds that broke at a node's end in a pass held there: their strain energy
/// density, the node's share (¼ c s² |ξ| β V_j each, as in
/// [`crate::Simulation::strain_energy_density`]) [J/m³], and their force density on the
/// node at the break [N/m³] (for the energy ledger's account of the step they break in).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Released {
    pub energy: f64,
    pub force: [f64; 3],
}

impl Released {
    /// Adds a bond of pair `p` at stretch `s`, weight `w`, length |ξ| `length` [m] and
    /// far volume `vj` [m³], whose force density on the node is `f` times the vector
    /// `d` to its far end [N/m³].
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn add(
        &mut self,
        s: f64,
        p: usize,
        w: u16,
        vj: f64,
        length: f64,
        f: f64,
        d: [f64; 3],
        k: &PairKernel,
    ) {
        self.energy += 0.25 * k.c_scaled[p] * s * s * w as f64 * vj * length;
        for c in 0..3 {
            self.force[c] += f * d[c];
        }
    }
}

/// The lanes' sum, in the fixed order every path and every loop uses.
#[inline(always)]
pub(crate) fn lane_sum(a: [f64; LANES]) -> f64 {
    ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7]))
}

impl Sums {
    /// The family's force density [N/m³], the least stretch of the bonds that act (0 when
    /// none does) and what the bonds broken held.
    #[inline(always)]
    pub(crate) fn finish(&self) -> ([f64; 3], f64, Released) {
        let s_min = self.s_min.iter().cloned().fold(f64::INFINITY, f64::min);
        let s_min = if s_min.is_finite() { s_min } else { 0.0 };
        let f = [lane_sum(self.fx), lane_sum(self.fy), lane_sum(self.fz)];
        (f, s_min, self.released)
    }

    pub(crate) fn new() -> Self {
        Self {
            fx: [0.0; LANES],
            fy: [0.0; LANES],
            fz: [0.0; LANES],
            s_min: [f64::INFINITY; LANES],
            released: Released::default(),
        }
    }
}

/// Force density [N/m³] on a node at `yi` from its family, breaking bonds past their
/// threshold; returns the force, the least stretch of the bonds that act (0 when none
/// does), whether a bond broke now and what the bonds broken now held ([`Released`]).
#[inline]
pub(crate) fn family_force(
    yi: [f64; 4],
    s_min_i: f64,
    mut fam: Family<'_>,
    state: &[[f64; 4]],
    s_min_prev: &[f64],
    k: &PairKernel,
) -> ([f64; 3], f64, bool, Released) {
    let found = pass(yi, s_min_i, &mut fam, state, s_min_prev, k);
    if found.2 && !k.acts_while_breaking {
        return same_step(yi, s_min_i, &mut fam, state, s_min_prev, k, found.3);
    }
    found
}

/// [`BreakOrder::SameStep`] once a bond broke: the pass again, in which the bonds just
/// broken weigh 0 and add nothing, as if they had broken before the step (they held
/// `released` in the first).
#[cold]
#[inline(never)]
fn same_step(
    yi: [f64; 4],
    s_min_i: f64,
    fam: &mut Family<'_>,
    state: &[[f64; 4]],
    s_min_prev: &[f64],
    k: &PairKernel,
    released: Released,
) -> ([f64; 3], f64, bool, Released) {
    let (f, s_min, _, _) = pass(yi, s_min_i, fam, state, s_min_prev, k);
    (f, s_min, true, released)
}

/// Whether the AVX-512 path's unchecked gathers can address `state` and `s_min_prev`.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn gatherable(state: &[[f64; 4]], s_min_prev: &[f64]) -> bool {
    state.len() <= x86::MAX_GATHERED_NODES && s_min_prev.len() >= state.len()
}

/// One pass over the family in the EMU order: a bond found past its threshold is marked
/// broken (weight 0) but still acts and counts in the least stretch. Whole groups of
/// [`LANES`] bonds go to the vector path the kernel was given; the rest, one per lane.
#[inline(always)]
fn pass(
    yi: [f64; 4],
    s_min_i: f64,
    fam: &mut Family<'_>,
    state: &[[f64; 4]],
    s_min_prev: &[f64],
    k: &PairKernel,
) -> ([f64; 3], f64, bool, Released) {
    let n = fam.neighbour.len();
    let full = n / LANES * LANES;
    let mut sums = Sums::new();
    let mut broke = match k.isa {
        Isa::Portable => groups(yi, s_min_i, fam, full, state, s_min_prev, k, &mut sums),
        // SAFETY: the kernel holds a path only after the CPU was found to have it.
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe {
            x86::groups_avx2(yi, s_min_i, fam, full, state, s_min_prev, k, &mut sums)
        },
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 if gatherable(state, s_min_prev) => {
            // SAFETY: as above; the gathers' i32 offsets 4·j + 3 fit (see
            // MAX_GATHERED_NODES), s_min_prev covers every node the state does, and every
            // neighbour index is below the state's length (checked when the simulation
            // was built).
            unsafe { x86::groups_avx512(yi, s_min_i, fam, full, state, s_min_prev, k, &mut sums) }
        }
        // More nodes than the gathers can address: AVX2, which the AVX-512 path requires.
        // SAFETY: a CPU with AVX-512 was found to have AVX2 too (`Isa::supported`).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => unsafe {
            x86::groups_avx2(yi, s_min_i, fam, full, state, s_min_prev, k, &mut sums)
        },
        #[cfg(not(target_arch = "x86_64"))]
        _ => unreachable!("no vector path off x86-64"),
    };
    let (nb, il, wt, pr) = (
        &fam.neighbour[..n],
        &fam.inv_length[..n],
        &mut fam.weight[..n],
        &fam.pair[..n],
    );
    for (l, b) in (full..n).enumerate() {
        if wt[b] == 0 {
            continue;
        }
        let j = nb[b] as usize;
        let yj = state[j];
        let (dx, dy, dz) = (yj[0] - yi[0], yj[1] - yi[1], yj[2] - yi[2]);
        let r = (dx * dx + dy * dy + dz * dz).sqrt();
        let s = r * refined(il[b], fam.inv_fix[b]) - 1.0;
        let p = pr[b] as usize;
        let f = k.c_scaled[p] * s * wt[b] as f64 * yj[3] / r;
        if s > k.lowest && breaks(s, p, s_min_i, j, s_min_prev, k) {
            let length = 1.0 / refined(il[b], fam.inv_fix[b]);
            let d = [dx, dy, dz];
            sums.released.add(s, p, wt[b], yj[3], length, f, d, k);
            wt[b] = 0;
            broke = true;
        }
        sums.fx[l] += f * dx;
        sums.fy[l] += f * dy;
        sums.fz[l] += f * dz;
        sums.s_min[l] = sums.s_min[l].min(s);
    }
    let (f, s_min, released) = sums.finish();
    (f, s_min, broke, released)
}

/// The portable path: bonds `0..full` in groups of [`LANES`], lane `l` taking bond
/// `base + l`. Every vector path does these operations, in this order, lane by lane.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn groups(
    yi: [f64; 4],
    s_min_i: f64,
    fam: &mut Family<'_>,
    full: usize,
    state: &[[f64; 4]],
    s_min_prev: &[f64],
    k: &PairKernel,
    sums: &mut Sums,
) -> bool {
    let (nb, il, pr) = (fam.neighbour, fam.inv_length, fam.pair);
    let mut broke = false;
    let lower = k.lowest;
    let mut base = 0;
    while base < full {
        if all_broken(fam.weight, base) {
            base += LANES;
            continue;
        }
        let mut dx = [0.0; LANES];
        let mut dy = [0.0; LANES];
        let mut dz = [0.0; LANES];
        let mut vj = [0.0; LANES];
        let mut w = [0.0; LANES];
        let mut c = [0.0; LANES];
        let mut inv = [0.0; LANES];
        for l in 0..LANES {
            let b = base + l;
            let yj = state[nb[b] as usize];
            dx[l] = yj[0] - yi[0];
            dy[l] = yj[1] - yi[1];
            dz[l] = yj[2] - yi[2];
            vj[l] = yj[3];
            w[l] = fam.weight[b] as f64;
            inv[l] = refined(il[b], fam.inv_fix[b]);
            c[l] = k.c_scaled[pr[b] as usize];
        }
        let mut r = [0.0; LANES];
        let mut s = [0.0; LANES];
        let mut past = false;
        for l in 0..LANES {
            r[l] = (dx[l] * dx[l] + dy[l] * dy[l] + dz[l] * dz[l]).sqrt();
            s[l] = r[l] * inv[l] - 1.0;
            past |= s[l] > lower && w[l] != 0.0;
        }
        if past {
            broke |= break_lanes(&s, base, yi, s_min_i, fam, state, s_min_prev, k, sums);
        }
        for l in 0..LANES {
            let f = c[l] * s[l] * w[l] * vj[l] / r[l];
            sums.fx[l] += f * dx[l];
            sums.fy[l] += f * dy[l];
            sums.fz[l] += f * dz[l];
            sums.s_min[l] = if w[l] != 0.0 {
                sums.s_min[l].min(s[l])
            } else {
                sums.s_min[l]
            };
        }
        base += LANES;
    }
    broke
}

/// Whether a family whose bonds' weights are `wt` holds no live bond.
#[inline]
pub(crate) fn none_live(wt: &[u16]) -> bool {
    wt.iter().all(|&w| w == 0)
}

/// Whether the group of bonds from `base` is broken through. Every path skips such a
/// group: its bonds would add exactly 0 to the lanes' sums (which are never −0), so
/// skipping changes no bit, and debris, where most groups are broken, costs nothing.
#[inline(always)]
pub(crate) fn all_broken(wt: &[u16], base: usize) -> bool {
    // One OR of the eight (a single 128-bit test), not eight branches.
    wt[base..base + LANES].iter().fold(0, |a, &w| a | w) == 0
}

/// The exact test for a group of bonds from `base` whose stretches `s` passed the
/// screen: a live bond past its threshold gets weight 0, the energy it held added to
/// [`Sums::released`]. Returns whether one broke.
#[allow(clippy::too_many_arguments)]
#[inline(never)]
pub(crate) fn break_lanes(
    s: &[f64; LANES],
    base: usize,
    yi: [f64; 4],
    s_min_i: f64,
    fam: &mut Family<'_>,
    state: &[[f64; 4]],
    s_min_prev: &[f64],
    k: &PairKernel,
    sums: &mut Sums,
) -> bool {
    let mut broke = false;
    for (l, &s) in s.iter().enumerate() {
        let b = base + l;
        let (j, p, w) = (
            fam.neighbour[b] as usize,
            fam.pair[b] as usize,
            fam.weight[b],
        );
        if w != 0 && breaks(s, p, s_min_i, j, s_min_prev, k) {
            let length = 1.0 / refined(fam.inv_length[b], fam.inv_fix[b]);
            let yj = state[j];
            let d = [yj[0] - yi[0], yj[1] - yi[1], yj[2] - yi[2]];
            let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let f = k.c_scaled[p] * s * w as f64 * yj[3] / r;
            sums.released.add(s, p, w, yj[3], length, f, d, k);
            fam.weight[b] = 0;
            broke = true;
        }
    }
    broke
}

/// The exact test: `s > min(s0_i, s0_j)` with `s0 = s00 − α s_min` of the bond's pair.
#[inline]
pub(crate) fn breaks(
    s: f64,
    p: usize,
    s_min_i: f64,
    j: usize,
    s_min_prev: &[f64],
    k: &PairKernel,
) -> bool {
    if s <= k.lower[p] {
        return false;
    }
    let thr = if k.alpha[p] == 0.0 {
        k.s00[p]
    } else {
        k.s00[p] - k.alpha[p] * s_min_i.max(s_min_prev[j])
    };
    s > thr
}
