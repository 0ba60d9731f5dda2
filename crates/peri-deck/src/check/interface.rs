//! `interface A B { … }` (A–B bond properties) and `join A B {}` (bond two bodies).

use peri_core::Interface;

use super::context::*;
use super::Checker;
use crate::ast::{Block, Name};
use crate::units::Dim;

impl Checker<'_> {
    pub(super) fn interface(&mut self, b: &Block) -> Option<Interface> {
        let l = self.labels(b, 2, "two material names: `interface A B { … }`")?;
        let a = self.material_index(&l[0]);
        let bb = self.material_index(&l[1]);
        let mut f = self.fields(b, false);
        let micromodulus = match f.take("micromodulus") {
            Some(c) => Some(self.positive(&c, Dim::MICROMODULUS, "micromodulus")?),
            None => None,
        };
        let failure = self.failure(&mut f, b, false);
        let compression = match f.take("compression") {
            Some(c) => Some(self.non_negative(&c, "compression")?),
            None => None,
        };
        self.finish(
            f,
            &[
                "micromodulus",
                "critical_stretch",
                "fracture_energy",
                "compression",
            ],
        );
        Some(Interface {
            a: a?,
            b: bb?,
            micromodulus,
            failure,
            compression,
        })
    }

    pub(super) fn join(&mut self, b: &Block) -> Option<Vec<[usize; 2]>> {
        let l = self.labels(b, 2, "two body names: `join A B {}`")?;
        let f = self.fields(b, false);
        self.finish(f, &[]);
        let group = |c: &mut Self, n: &Name| match c.groups.iter().find(|(g, _)| g.text == n.text) {
            Some((_, ids)) => Some(ids.clone()),
            None => {
                let known: Vec<&str> = c.groups.iter().map(|(g, _)| g.text.as_str()).collect();
                let d = unknown_name(n, "body", &known);
                c.diags.push(d);
                None
            }
        };
        let (x, y) = (group(self, &l[0]), group(self, &l[1]));
        let (x, y) = (x?, y?);
        Some(
            x.iter()
                .flat_map(|&a| y.iter().map(move |&c| [a, c]))
                .collect(),
        )
    }
}
