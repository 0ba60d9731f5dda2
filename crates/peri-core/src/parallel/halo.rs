//! The halo of one rank in a distributed run (seed §4): which nodes it keeps, the ghost
//! copies of other ranks' nodes it holds, and the exchange that keeps them current.
//!
//! - **Periodic images** that this rank's bonds reach come right after its own nodes, each
//!   a shifted copy of a node this rank holds (its own, or a bond ghost), as on one process.
//! - **Bond ghosts** are the nodes that the bonds of this rank's nodes (and the sources of
//!   its images) reach on other ranks. They are fixed for the run and come next, grouped by
//!   owner rank, ascending in global number within each.
//! - **Contact ghosts** are the other ranks' nodes within contact reach (plus the Verlet
//!   skin) of this rank's nodes in the *current* configuration. They are chosen again at
//!   every rebuild of the contact lists and come after the bond ghosts.
//!
//! Each step the ghosts' positions are exchanged after the drift, with LPS materials the
//! bond ghosts' dilatations before the bond loop (their weighted volumes once, at the
//! build), and their least stretches after the force pass. Values are copied, never recomputed, so both ends
//! of a bond across ranks see the same bits and break alike.

use crate::error::{CoreError, Result};
use crate::model::bonds::family::BondFamilies;
use crate::model::nodes::{GhostData, Nodes};
use crate::parallel::comm::{Comm, Link};

/// One rank's ghosts and their exchange.
#[derive(Debug, Default)]
pub(crate) struct Halo {
    /// Links of the exchange: the bond ghosts' (`..bond_links`), then the contact
    /// ghosts'. Send ranges index `send`; receive ranges count ghosts from the first.
    links: Vec<Link>,
    /// Owned nodes to send, link after link.
    send: Vec<u32>,
    bond_links: usize,
    bond_send: usize,
    /// Local number of the first exchanged ghost (after the owned nodes and the images).
    first: usize,
    /// Bond ghosts.
    pub n_bond: usize,
    out: Vec<f64>,
    inn: Vec<f64>,
}

/// Refuses a model that cannot be split over `ranks` ranks: fewer nodes than ranks, or
/// periodic images with node–node contact (`contact`).
pub(crate) fn check(nodes: &Nodes, contact: bool, ranks: usize) -> Result<()> {
    let n = nodes.n_owned;
    let refuse = |why: String| Err(CoreError::Ranks { ranks, why });
    if nodes.len() > n && contact {
        return refuse(
            "the model has periodic boundaries and node–node contact, which distributed runs \
             do not support together yet; run it on one process, or without contact"
                .into(),
        );
    }
    if ranks > n {
        return refuse(format!(
            "the model has {n} nodes, so some rank would own none; use at most {n} ranks"
        ));
    }
    Ok(())
}

/// This rank's part of the whole model `nodes` (built alike on every rank, [`check`]ed),
/// given the `part` of every node and the families `bonds` of the nodes `owned` (this
/// rank's, ascending; neighbours numbered as in `nodes`): its nodes, the periodic images
/// its bonds reach and its bond ghosts, the families renumbered to match, and the halo.
pub(crate) fn restrict(
    nodes: &Nodes,
    mut bonds: BondFamilies,
    owned: &[u32],
    part: &[u32],
    comm: &dyn Comm,
) -> (Nodes, BondFamilies, Halo) {
    let (ranks, me) = (comm.size(), comm.rank() as u32);
    let n = nodes.n_owned;
    // The images this rank's bonds reach (numbers from n on), and the other ranks' nodes
    // its bonds or its images' sources reach. (In the whole model a node's number is its
    // global number.)
    let mut images = Vec::new();
    let mut ghosts = Vec::new();
    for &j in &bonds.neighbour {
        let j = j as usize;
        if j >= n {
            images.push(j as u32);
        } else if part[j] != me {
            ghosts.push(j as u32);
        }
    }
    images.sort_unstable();
    images.dedup();
    ghosts.extend(
        images
            .iter()
            .map(|&j| nodes.ghost_source[j as usize - n])
            .filter(|&s| part[s as usize] != me),
    );
    ghosts.sort_unstable_by_key(|&g| (part[g as usize], g));
    ghosts.dedup();
    let mut local = vec![u32::MAX; nodes.len()];
    let ids: Vec<u32> = owned
        .iter()
        .chain(&images)
        .chain(&ghosts)
        .copied()
        .collect();
    for (k, &i) in ids.iter().enumerate() {
        local[i as usize] = k as u32;
    }
    let mut mine = nodes.gather(&ids);
    mine.n_owned = owned.len();
    for g in owned.len()..ids.len() {
        mine.family_weight[g] = 0.0;
        mine.velocity[g] = [0.0; 3];
    }
    for &j in &images {
        let at = j as usize - n;
        mine.ghost_source
            .push(local[nodes.ghost_source[at] as usize]);
        mine.ghost_shift.push(nodes.ghost_shift[at]);
    }

    for j in bonds.neighbour.iter_mut() {
        *j = local[*j as usize];
    }

    // Ask each owner for the ghosts it owns; learn what the others want of this rank.
    let mut ask = vec![Vec::new(); ranks];
    for &g in &ghosts {
        ask[part[g as usize] as usize].extend_from_slice(&(g as u64).to_le_bytes());
    }
    let asked = comm.all_to_all(ask);
    let mut halo = Halo {
        first: owned.len() + images.len(),
        n_bond: ghosts.len(),
        ..Default::default()
    };
    let mut first_ghost = 0;
    for (peer, wanted) in asked.iter().enumerate() {
        let start = halo.send.len();
        for c in wanted.chunks_exact(8) {
            let g = u64::from_le_bytes(c.try_into().expect("8 bytes")) as usize;
            halo.send.push(local[g]);
        }
        let from_peer = ghosts[first_ghost..]
            .iter()
            .take_while(|&&g| part[g as usize] as usize == peer)
            .count();
        if halo.send.len() > start || from_peer > 0 {
            halo.links.push(Link {
                peer,
                send: start..halo.send.len(),
                recv: first_ghost..first_ghost + from_peer,
            });
        }
        first_ghost += from_peer;
    }
    halo.bond_links = halo.links.len();
    halo.bond_send = halo.send.len();
    halo.size_buffers();
    (mine, bonds, halo)
}

impl Halo {
    fn size_buffers(&mut self) {
        let ghosts = self.links.last().map_or(0, |l| l.recv.end).max(self.n_bond);
        self.out.resize(3 * self.send.len(), 0.0);
        self.inn.resize(3 * ghosts, 0.0);
    }

    /// Brings every ghost's position up to date from its owner.
    pub fn positions(&mut self, nodes: &mut Nodes, comm: &dyn Comm) {
        if self.links.is_empty() {
            return;
        }
        for (o, &i) in self.out.chunks_exact_mut(3).zip(&self.send) {
            o.copy_from_slice(&nodes.state[i as usize][..3]);
        }
        comm.exchange(&self.links, 3, &self.out, &mut self.inn);
        for (g, v) in self.inn.chunks_exact(3).enumerate() {
            nodes.state[self.first + g][..3].copy_from_slice(v);
        }
    }

    /// Brings a per-node value of the bond ghosts up to date from their owners: the least
    /// stretch every step, the LPS dilatation every step and weighted volume once.
    pub fn bond_values(&mut self, values: &mut [f64], comm: &dyn Comm) {
        if self.bond_links == 0 {
            return;
        }
        let send = &self.send[..self.bond_send];
        for (o, &i) in self.out.iter_mut().zip(send) {
            *o = values[i as usize];
        }
        comm.exchange(
            &self.links[..self.bond_links],
            1,
            &self.out[..send.len()],
            &mut self.inn[..self.n_bond],
        );
        values[self.first..self.first + self.n_bond].copy_from_slice(&self.inn[..self.n_bond]);
    }

    /// For each rank, this rank's nodes within `radius` [m] (current positions) of the
    /// box around that rank's nodes, less those it holds as bond ghosts already: the
    /// contact ghosts to send it.
    pub fn contact_selection(&self, nodes: &Nodes, radius: f64, comm: &dyn Comm) -> Vec<Vec<u32>> {
        let (ranks, me, n) = (comm.size(), comm.rank(), nodes.n_owned);
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for y in &nodes.state[..n] {
            for k in 0..3 {
                lo[k] = lo[k].min(y[k]);
                hi[k] = hi[k].max(y[k]);
            }
        }
        let mut mine = Vec::with_capacity(48);
        for v in lo.iter().chain(&hi) {
            mine.extend_from_slice(&v.to_le_bytes());
        }
        let boxes = comm.all_to_all(vec![mine; ranks]);
        let mut lists = vec![Vec::new(); ranks];
        for (peer, b) in boxes.iter().enumerate() {
            if peer == me {
                continue;
            }
            let v: Vec<f64> = b
                .chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
                .collect();
            let sent = self.links[..self.bond_links]
                .iter()
                .find(|l| l.peer == peer)
                .map_or(&[][..], |l| &self.send[l.send.clone()]);
            lists[peer] = (0..n as u32)
                .filter(|&i| {
                    let y = nodes.state[i as usize];
                    (0..3).all(|k| y[k] >= v[k] - radius && y[k] <= v[3 + k] + radius)
                        && sent.binary_search(&i).is_err()
                })
                .collect();
        }
        lists
    }

    /// Replaces the contact ghosts: sends each rank the nodes `lists[rank]` (of this
    /// rank's, ascending) and appends what the others send here, by rank.
    pub fn install_contact_ghosts(
        &mut self,
        nodes: &mut Nodes,
        lists: &[Vec<u32>],
        comm: &dyn Comm,
    ) {
        nodes.truncate(self.first + self.n_bond);
        self.links.truncate(self.bond_links);
        self.send.truncate(self.bond_send);
        let out = lists
            .iter()
            .map(|l| {
                let mut b = Vec::with_capacity(8 * GhostData::WORDS * l.len());
                l.iter()
                    .for_each(|&i| nodes.ghost_data(i as usize).pack(&mut b));
                b
            })
            .collect();
        let got = comm.all_to_all(out);
        let mut first = self.n_bond;
        for (peer, (l, bytes)) in lists.iter().zip(&got).enumerate() {
            let start = self.send.len();
            self.send.extend_from_slice(l);
            let before = nodes.len();
            GhostData::unpack(bytes).for_each(|g| nodes.push_ghost(&g));
            let count = nodes.len() - before;
            if !l.is_empty() || count > 0 {
                self.links.push(Link {
                    peer,
                    send: start..self.send.len(),
                    recv: first..first + count,
                });
            }
            first += count;
        }
        self.size_buffers();
    }

    /// The contact ghosts this rank sends, by rank (what [`Halo::install_contact_ghosts`]
    /// was given), to write into a checkpoint.
    pub fn contact_lists(&self, ranks: usize) -> Vec<Vec<u32>> {
        let mut lists = vec![Vec::new(); ranks];
        for l in &self.links[self.bond_links..] {
            lists[l.peer] = self.send[l.send.clone()].to_vec();
        }
        lists
    }
}
