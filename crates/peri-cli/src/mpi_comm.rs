//! The MPI backend (feature `mpi`): [`peri_core::comm::Comm`] over rsmpi and the
//! system's MPI library. `mpirun -np 4 peri run DECK` runs the deck over four ranks; a
//! `peri` built with this feature but started without `mpirun` is a job of one rank.
//!
//! MPI is started with `MPI_THREAD_SERIALIZED`: the calls come from whichever thread runs
//! the step (a worker of the rayon pool), never from two at once. The step's exchange
//! uses non-blocking sends and receives over requests kept between steps, so it allocates
//! nothing.

use std::sync::Mutex;

use mpi::collective::SystemOperation;
use mpi::datatype::{Partition, PartitionMut};
use mpi::environment::{Threading, Universe};
use mpi::ffi;
use mpi::topology::{Communicator, SimpleCommunicator};
use mpi::traits::*;
use mpi::Count;
use peri_core::comm::{Comm, Link};

/// The world communicator of an MPI job.
pub struct Mpi {
    world: SimpleCommunicator,
    /// Requests of the step's exchange, reused.
    requests: Mutex<Vec<ffi::MPI_Request>>,
    /// Copies of reduction inputs (MPI has no in-place reduction in rsmpi), reused.
    scratch_f64: Mutex<Vec<f64>>,
    scratch_i64: Mutex<Vec<i64>>,
    /// Kept last: finalises MPI when dropped.
    _universe: Universe,
}

// SAFETY: MPI runs with MPI_THREAD_SERIALIZED (checked in `init`), and every method takes
// one of the mutexes or is called by the one thread that steps the simulation, so no two
// threads are ever inside MPI at once.
unsafe impl Send for Mpi {}
// SAFETY: as above.
unsafe impl Sync for Mpi {}

impl Mpi {
    /// Starts MPI; an error when it cannot (it was started already, or gives too little
    /// thread support).
    pub fn init() -> Result<Self, String> {
        let (universe, threading) = mpi::initialize_with_threading(Threading::Serialized)
            .ok_or("MPI could not be initialised (was it started twice?)")?;
        if threading < Threading::Serialized {
            return Err(format!(
                "this MPI library offers thread support {threading:?}; peri needs Serialized (MPI_THREAD_SERIALIZED)"
            ));
        }
        Ok(Self {
            world: universe.world(),
            requests: Mutex::new(Vec::new()),
            scratch_f64: Mutex::new(Vec::new()),
            scratch_i64: Mutex::new(Vec::new()),
            _universe: universe,
        })
    }
}

/// Ends the whole job at once (for a panic on one rank: no other may wait for it).
pub fn abort_job() -> ! {
    // SAFETY: MPI_Abort may be called at any time after MPI_Init, from any thread.
    unsafe {
        ffi::MPI_Abort(ffi::RSMPI_COMM_WORLD, 70);
    }
    std::process::exit(70)
}

fn count(n: usize) -> Count {
    Count::try_from(n).expect("a message of more than 2^31 values")
}

impl Comm for Mpi {
    fn rank(&self) -> usize {
        self.world.rank() as usize
    }

    fn size(&self) -> usize {
        self.world.size() as usize
    }

    fn max_f64(&self, values: &mut [f64]) {
        let mut s = self.scratch_f64.lock().unwrap_or_else(|e| e.into_inner());
        s.clear();
        s.extend_from_slice(values);
        self.world
            .all_reduce_into(&s[..], values, SystemOperation::max());
    }

    fn sum_i64(&self, values: &mut [i64]) {
        let mut s = self.scratch_i64.lock().unwrap_or_else(|e| e.into_inner());
        s.clear();
        s.extend_from_slice(values);
        self.world
            .all_reduce_into(&s[..], values, SystemOperation::sum());
    }

    fn all_to_all(&self, out: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        let size = self.size();
        let send_counts: Vec<Count> = out.iter().map(|m| count(m.len())).collect();
        let mut recv_counts = vec![0 as Count; size];
        self.world
            .all_to_all_into(&send_counts[..], &mut recv_counts[..]);
        let displs = |c: &[Count]| -> Vec<Count> {
            c.iter()
                .scan(0, |acc, &x| {
                    let d = *acc;
                    *acc += x;
                    Some(d)
                })
                .collect()
        };
        let (sd, rd) = (displs(&send_counts), displs(&recv_counts));
        // One spare byte each: two empty buffers would share a dangling address, which
        // MPI takes for an aliased (in-place) call and refuses.
        let mut flat: Vec<u8> = out.concat();
        flat.push(0);
        let total: usize = recv_counts.iter().map(|&c| c as usize).sum();
        let mut inn = vec![0u8; total + 1];
        {
            let send = Partition::new(&flat[..], &send_counts[..], &sd[..]);
            let mut recv = PartitionMut::new(&mut inn[..], &recv_counts[..], &rd[..]);
            self.world.all_to_all_varcount_into(&send, &mut recv);
        }
        (0..size)
            .map(|r| inn[rd[r] as usize..rd[r] as usize + recv_counts[r] as usize].to_vec())
            .collect()
    }

    fn exchange(&self, links: &[Link], width: usize, send: &[f64], recv: &mut [f64]) {
        let mut req = self.requests.lock().unwrap_or_else(|e| e.into_inner());
        req.clear();
        let comm = self.world.as_raw();
        for l in links {
            let r = &mut recv[width * l.recv.start..width * l.recv.end];
            let mut q = std::mem::MaybeUninit::<ffi::MPI_Request>::uninit();
            // SAFETY: `r` outlives the request (it is waited for below, before this
            // function returns), and only this receive writes to it.
            unsafe {
                ffi::MPI_Irecv(
                    r.as_mut_ptr().cast(),
                    count(r.len()),
                    ffi::RSMPI_DOUBLE,
                    l.peer as i32,
                    7,
                    comm,
                    q.as_mut_ptr(),
                );
                req.push(q.assume_init());
            }
        }
        for l in links {
            let s = &send[width * l.send.start..width * l.send.end];
            let mut q = std::mem::MaybeUninit::<ffi::MPI_Request>::uninit();
            // SAFETY: `s` outlives the request, which is waited for below.
            unsafe {
                ffi::MPI_Isend(
                    s.as_ptr().cast(),
                    count(s.len()),
                    ffi::RSMPI_DOUBLE,
                    l.peer as i32,
                    7,
                    comm,
                    q.as_mut_ptr(),
                );
                req.push(q.assume_init());
            }
        }
        // SAFETY: every request was started above; the buffers are still borrowed.
        unsafe {
            ffi::MPI_Waitall(
                count(req.len()),
                req.as_mut_ptr(),
                ffi::RSMPI_STATUSES_IGNORE,
            );
        }
    }

    fn abort(&self, why: &str) -> ! {
        crate::say_err!("error (rank {}): {why}", self.rank());
        abort_job()
    }
}
