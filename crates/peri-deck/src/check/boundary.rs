//! Boundary conditions (`fixed`, `velocity`, `body_force`, `initial_velocity`),
//! `pre_crack` and `periodic` blocks.

use peri_core::{BoundaryCondition, PreCrack, Vec3};

use super::context::*;
use super::Checker;
use crate::ast::Block;
use crate::diagnostic::Diagnostic;
use crate::eval::{Val, Value};
use crate::units::Dim;

impl Checker<'_> {
    pub(super) fn boundary(&mut self, b: &Block) -> Option<BoundaryCondition> {
        let mut f = self.fields(b, false);
        let region = match f.take("region") {
            Some(r) => self.shape(&r),
            None => {
                self.missing(
                    b,
                    "region",
                    "e.g. `region = box(min = (0, 0, 0), max = (1 mm, 10 mm, 10 mm))`",
                );
                None
            }
        };
        let kind = b.kind.text.as_str();
        let value = if kind == "fixed" {
            None
        } else {
            f.take("value")
        };
        if kind != "fixed" && value.is_none() {
            let eg = match kind {
                "velocity" => "e.g. `value = (free, 1 m/s, free)`",
                "body_force" => "e.g. `value = (0, 0, -2e10 N/m^3)`",
                _ => "e.g. `value = (0, 0, -35 m/s)`",
            };
            self.missing(b, "value", eg);
        }
        let allowed: &[&str] = if kind == "fixed" {
            &["region"]
        } else {
            &["region", "value"]
        };
        self.finish(f, allowed);
        let region = region?;
        match kind {
            "fixed" => Some(BoundaryCondition::Fixed { region }),
            "velocity" => {
                let v = value?;
                let (velocity, components) = self.free_vector(&v)?;
                Some(BoundaryCondition::Velocity {
                    region,
                    velocity,
                    components,
                })
            }
            "body_force" => Some(BoundaryCondition::BodyForce {
                region,
                force_density: self.vector(&value?, Dim::FORCE_DENSITY, "value")?,
            }),
            _ => Some(BoundaryCondition::InitialVelocity {
                region,
                velocity: self.vector(&value?, Dim::VELOCITY, "value")?,
            }),
        }
    }

    /// A velocity with `free` components: `(free, 1 m/s, free)`.
    pub(super) fn free_vector(&mut self, v: &Val) -> Option<([f64; 3], [bool; 3])> {
        let Value::Tuple(items) = &v.v else {
            return self
                .vector(v, Dim::VELOCITY, "value")
                .map(|x| (x, [true; 3]));
        };
        if items.len() != 3 {
            return self
                .vector(v, Dim::VELOCITY, "value")
                .map(|x| (x, [true; 3]));
        }
        let (mut out, mut mask) = ([0.0; 3], [true; 3]);
        for (k, it) in items.iter().enumerate() {
            if word(it).as_deref() == Some("free") {
                mask[k] = false;
            } else {
                out[k] = self.component(it, Dim::VELOCITY, "value")?;
            }
        }
        Some((out, mask))
    }

    pub(super) fn pre_crack(&mut self, b: &Block) -> Option<PreCrack> {
        let mut f = self.fields(b, false);
        let mut get = |c: &mut Self, k: &str| match f.take(k) {
            Some(v) => c.vector(&v, Dim::LENGTH, k).map(Vec3::from),
            None => {
                c.missing(
                    b,
                    k,
                    "a pre-crack is a parallelogram: `origin`, `edge_a`, `edge_b` (lengths)",
                );
                None
            }
        };
        let (o, a, e) = (
            get(self, "origin"),
            get(self, "edge_a"),
            get(self, "edge_b"),
        );
        self.finish(f, &["origin", "edge_a", "edge_b"]);
        let (origin, edge_a, edge_b) = (o?, a?, e?);
        if edge_a.cross(&edge_b).norm() == 0.0 {
            self.diags.push(
                Diagnostic::new(
                    b.kind.span,
                    "the pre-crack has no area",
                    "edge_a and edge_b are parallel or zero",
                )
                .help("give two edges that span a plane"),
            );
            return None;
        }
        Some(PreCrack {
            origin,
            edge_a,
            edge_b,
        })
    }

    pub(super) fn periodic(&mut self, b: &Block, out: &mut [Option<[f64; 2]>; 3]) {
        let mut f = self.fields(b, false);
        for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
            if let Some(v) = f.take(axis) {
                let bounds = match &v.v {
                    Value::Tuple(items) if items.len() == 2 => {
                        let lo = self.component(&items[0], Dim::LENGTH, axis);
                        let hi = self.component(&items[1], Dim::LENGTH, axis);
                        lo.zip(hi)
                    }
                    _ => {
                        self.diags.push(
                            Diagnostic::new(
                                v.span,
                                format!("`{axis}` takes the period's bounds `(lo, hi)`"),
                                "not two lengths",
                            )
                            .help(format!("write e.g. `{axis} = (0, 8 mm)`")),
                        );
                        None
                    }
                };
                if let Some((lo, hi)) = bounds {
                    if hi <= lo {
                        self.diags.push(
                            Diagnostic::new(v.span, "the period is empty", "hi must exceed lo")
                                .help(format!("write e.g. `{axis} = (0, 8 mm)`")),
                        );
                    } else {
                        out[k] = Some([lo, hi]);
                    }
                }
            }
        }
        self.finish(f, &["x", "y", "z"]);
    }
}
