//! What a distributed run needs from its message-passing layer (seed §4; issue 9).
//!
//! The core does not link MPI: it talks to a [`Comm`], and the MPI backend (the `peri`
//! CLI's `mpi` feature, over rsmpi) implements it. One process alone is [`Solo`], which
//! does nothing, so the serial path and the distributed path are the same code.
//!
//! Every method is **collective**: each rank of the job must call it, in the same order,
//! or the job hangs. The simulation keeps to that by deciding everything that changes
//! the control flow (a failure, a stale contact list, the end of an impact) from values
//! every rank holds alike.

use std::ops::Range;

use crate::parallel::exact_sum::ExactSum;

/// One neighbour of the step's exchange: the items of the send buffer that go to `peer`
/// and the items of the receive buffer its message fills (an item is `width` values).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Link {
    /// The other rank.
    pub peer: usize,
    /// Items sent to it.
    pub send: Range<usize>,
    /// Items received from it.
    pub recv: Range<usize>,
}

/// Collective operations over the ranks of a job.
pub trait Comm: Send + Sync {
    /// This process's rank, 0..[`Comm::size`].
    fn rank(&self) -> usize;
    /// Ranks in the job.
    fn size(&self) -> usize;
    /// Element-wise maximum over the ranks, in place.
    fn max_f64(&self, values: &mut [f64]);
    /// Element-wise sum over the ranks, in place (integers: exact in any order).
    fn sum_i64(&self, values: &mut [i64]);
    /// Sends `out[r]` to rank r, for every r (`out.len()` = size); returns what each rank
    /// sent to this one, by rank. For set-up and rare rebuilds: it allocates.
    fn all_to_all(&self, out: Vec<Vec<u8>>) -> Vec<Vec<u8>>;
    /// The step's exchange with the neighbours in `links`: sends each link's items of
    /// `send` and receives into its items of `recv` (`width` values an item), the sizes
    /// agreed beforehand on both sides. Allocates nothing.
    fn exchange(&self, links: &[Link], width: usize, send: &[f64], recv: &mut [f64]);
    /// Ends every process of the job at once, after `why` is printed: for errors that
    /// cannot be made collective (a panic), so that no rank waits forever for another.
    fn abort(&self, why: &str) -> !;
}

/// A job of one process: every collective is the identity.
#[derive(Debug, Clone, Copy, Default)]
pub struct Solo;

impl Comm for Solo {
    fn rank(&self) -> usize {
        0
    }

    fn size(&self) -> usize {
        1
    }

    fn max_f64(&self, _: &mut [f64]) {}

    fn sum_i64(&self, _: &mut [i64]) {}

    fn all_to_all(&self, out: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        out
    }

    fn exchange(&self, links: &[Link], _: usize, _: &[f64], _: &mut [f64]) {
        debug_assert!(links.is_empty(), "one process has no neighbours");
    }

    fn abort(&self, why: &str) -> ! {
        // A closed stderr must not turn the exit into a panic.
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), "error: {why}");
        std::process::exit(1)
    }
}

/// The least of `x` over the ranks.
pub fn min_f64(comm: &dyn Comm, x: f64) -> f64 {
    let mut v = [-x];
    comm.max_f64(&mut v);
    -v[0]
}

/// The greatest of `x` over the ranks.
pub fn max_f64(comm: &dyn Comm, x: f64) -> f64 {
    let mut v = [x];
    comm.max_f64(&mut v);
    v[0]
}

/// Whether `x` holds on any rank.
pub fn any(comm: &dyn Comm, x: bool) -> bool {
    max_f64(comm, x as u8 as f64) > 0.0
}

/// The sum of `x` over the ranks.
pub fn sum_u64(comm: &dyn Comm, x: u64) -> u64 {
    let mut v = [x as i64];
    comm.sum_i64(&mut v);
    v[0] as u64
}

/// The error of the lowest rank that has one, with that rank, on every rank; `None` on
/// every rank when no rank has one.
pub fn first_error(comm: &dyn Comm, mine: Option<String>) -> Option<(usize, String)> {
    if !any(comm, mine.is_some()) {
        return None;
    }
    if comm.size() == 1 {
        return mine.map(|e| (0, e));
    }
    let bytes = mine.map(String::into_bytes).unwrap_or_default();
    let all = comm.all_to_all(vec![bytes; comm.size()]);
    let found = all
        .iter()
        .enumerate()
        .find(|(_, m)| !m.is_empty())
        .map(|(k, m)| (k, String::from_utf8_lossy(m).into_owned()));
    Some(found.unwrap_or((0, "an unexplained error".into())))
}

/// The numbers of the lowest rank that has some, bit for bit, on every rank; `None` on
/// every rank when no rank has any. For the few values that name one thing the whole job
/// must report alike (a node, a pair of nodes), found on whichever rank holds it.
pub fn first_numbers(comm: &dyn Comm, mine: Option<&[f64]>) -> Option<Vec<f64>> {
    let text = mine.map(|v| {
        v.iter()
            .map(|x| x.to_bits().to_string())
            .collect::<Vec<_>>()
            .join(" ")
    });
    let (_, text) = first_error(comm, text)?;
    Some(
        text.split(' ')
            .filter_map(|t| t.parse::<u64>().ok())
            .map(f64::from_bits)
            .collect(),
    )
}

/// The exact sums `totals` over the ranks, each rounded once at the end (collective).
pub fn sum_exact<const K: usize>(comm: &dyn Comm, totals: &[ExactSum; K]) -> [f64; K] {
    let parts = ExactSum::PARTS;
    let mut flat = vec![0; K * parts];
    for (k, t) in totals.iter().enumerate() {
        t.export(&mut flat[k * parts..(k + 1) * parts]);
    }
    comm.sum_i64(&mut flat);
    std::array::from_fn(|k| ExactSum::import(&flat[k * parts..(k + 1) * parts]).value())
}

/// An error that can cross ranks: written as text on the failing rank ([`RankError::encode`])
/// and read back on every rank ([`RankError::decode`]), so that every rank ends alike.
pub trait RankError: Sized {
    /// The error as text, to send.
    fn encode(&self) -> String;
    /// What `encode` wrote on rank `rank` of `ranks` (named when there are several).
    fn decode(rank: usize, ranks: usize, text: &str) -> Self;
}

/// A plain message: named by its rank when there are several.
impl RankError for String {
    fn encode(&self) -> String {
        self.clone()
    }

    fn decode(rank: usize, ranks: usize, text: &str) -> Self {
        match (text.is_empty(), ranks > 1) {
            (true, _) => "an unexplained error".into(),
            (false, true) => format!("rank {rank}: {text}"),
            (false, false) => text.to_owned(),
        }
    }
}

/// Makes a result collective: `Ok` on every rank when every rank has `Ok`, otherwise the
/// error of the lowest failing rank (named when there are several ranks) on every rank.
/// The one agreement helper: the core's errors are strings, the CLI's its own kind.
pub fn agree<T, E: RankError>(
    comm: &dyn Comm,
    r: std::result::Result<T, E>,
) -> std::result::Result<T, E> {
    let (ok, mine) = match r {
        Ok(v) => (Some(v), None),
        Err(e) => (None, Some(e.encode())),
    };
    match (first_error(comm, mine), ok) {
        (None, Some(v)) => Ok(v),
        (Some((rank, text)), _) => Err(E::decode(rank, comm.size(), &text)),
        // (No rank failed yet none has a value: cannot happen; said as such if it does.)
        (None, None) => Err(E::decode(comm.rank(), 1, "")),
    }
}
