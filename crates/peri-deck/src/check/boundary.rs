//! Boundary conditions (`fixed`, `velocity`, `body_force`, `traction`,
//! `initial_velocity`) with their amplitudes, `no_fail`, `pre_crack` and `periodic` blocks.

use peri_core::{Amplitude, BoundaryCondition, PreCrack, Shape, Vec3};

use super::context::*;
use super::Checker;
use crate::ast::Block;
use crate::diagnostic::Diagnostic;
use crate::eval::{Val, Value};
use crate::units::{show, Dim};

impl Checker<'_> {
    /// The block's `region`, or a diagnostic with the example `eg` where it has none.
    fn region(&mut self, f: &mut Fields<'_>, b: &Block, eg: &str) -> Option<Shape> {
        match f.take("region") {
            Some(r) => self.shape(&r),
            None => {
                self.missing(b, "region", eg);
                None
            }
        }
    }

    pub(super) fn boundary(&mut self, b: &Block) -> Option<BoundaryCondition> {
        let mut f = self.fields(b, false);
        let eg = "e.g. `region = box(min = (0, 0, 0), max = (1 mm, 10 mm, 10 mm))`";
        let region = self.region(&mut f, b, eg);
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
                "traction" => "e.g. `value = (0, 0, -5 MPa)`",
                _ => "e.g. `value = (0, 0, -35 m/s)`",
            };
            self.missing(b, "value", eg);
        }
        let timed = matches!(kind, "velocity" | "body_force" | "traction");
        // (Not taken where there is none to have: `finish` then reports it.)
        let amplitude = match timed.then(|| f.take("amplitude")).flatten() {
            Some(a) => self.amplitude(&a),
            None => Some(Amplitude::constant()),
        };
        let normal = match (
            kind,
            (kind == "traction").then(|| f.take("normal")).flatten(),
        ) {
            ("traction", Some(n)) => self.direction(&n),
            ("traction", None) => {
                self.missing(
                    b,
                    "normal",
                    "the face's outward normal, e.g. `normal = z` or `normal = (0, 0, -1)`",
                );
                None
            }
            _ => None,
        };
        let depth = match (kind == "traction").then(|| f.take("depth")).flatten() {
            Some(d) => self.positive(&d, Dim::LENGTH, "depth").map(Some),
            None => Some(None),
        };
        let allowed: &[&str] = match kind {
            "fixed" => &["region"],
            "initial_velocity" => &["region", "value"],
            "traction" => &["region", "normal", "depth", "value", "amplitude"],
            _ => &["region", "value", "amplitude"],
        };
        self.finish(f, allowed);
        let (region, amplitude) = (region?, amplitude?);
        match kind {
            "fixed" => Some(BoundaryCondition::Fixed { region }),
            "velocity" => {
                let v = value?;
                let (velocity, components) = self.free_vector(&v)?;
                Some(BoundaryCondition::Velocity {
                    region,
                    velocity,
                    components,
                    amplitude,
                })
            }
            "body_force" => Some(BoundaryCondition::BodyForce {
                region,
                force_density: self.vector(&value?, Dim::FORCE_DENSITY, "value")?,
                amplitude,
            }),
            "traction" => Some(BoundaryCondition::Traction {
                region,
                depth: depth?,
                traction: self.vector(&value?, Dim::PRESSURE, "value")?,
                normal: normal?,
                amplitude,
            }),
            _ => Some(BoundaryCondition::InitialVelocity {
                region,
                velocity: self.vector(&value?, Dim::VELOCITY, "value")?,
            }),
        }
    }

    /// `ramp(rise = …, hold = …, fall = …)` or `table((t, a), …)`.
    fn amplitude(&mut self, v: &Val) -> Option<Amplitude> {
        const HELP: &str = "write `amplitude = ramp(rise = 10 us)` (up to 1, then held), `ramp(rise = 10 us, hold = 50 us, fall = 10 us)` or `table((0 s, 0), (10 us, 1), (60 us, 1), (70 us, 0))`";
        let Some((name, args)) = call(v) else {
            if v.v != Value::Poison {
                self.diags.push(
                    Diagnostic::new(
                        v.span,
                        "an amplitude is `ramp(…)` or `table(…)`",
                        "not an amplitude",
                    )
                    .help(HELP),
                );
            }
            return None;
        };
        let (name, args) = (name.clone(), args.to_vec());
        match name.text.as_str() {
            "ramp" => {
                let mut a = self.args(&name, &args, &["rise", "hold", "fall"]);
                let rise = self
                    .required_arg(&mut a, &name, "rise")
                    .and_then(|x| self.positive(&x, Dim::TIME, "rise"));
                let hold = a
                    .remove("hold")
                    .map(|x| self.positive(&x, Dim::TIME, "hold"));
                let fall = a
                    .remove("fall")
                    .map(|x| self.positive(&x, Dim::TIME, "fall"));
                if matches!(hold, Some(None)) || matches!(fall, Some(None)) {
                    return None;
                }
                Some(Amplitude::ramp(
                    rise?,
                    hold.flatten(),
                    fall.flatten().unwrap_or(0.0),
                ))
            }
            "table" => {
                let mut points: Vec<[f64; 2]> = Vec::new();
                for (label, p) in &args {
                    if let Some(l) = label {
                        self.diags.push(
                            Diagnostic::new(l.span, "`table` takes points, not names", "a name")
                                .help(HELP),
                        );
                        return None;
                    }
                    let point = match &p.v {
                        Value::Tuple(items) if items.len() == 2 => {
                            let t = self.component(&items[0], Dim::TIME, "time");
                            let f = self.quantity(&items[1], Dim::NONE, "factor");
                            t.zip(f)
                        }
                        _ => {
                            self.diags.push(
                                Diagnostic::new(
                                    p.span,
                                    "a point of a table is `(time, factor)`",
                                    "not (t, a)",
                                )
                                .help(HELP),
                            );
                            None
                        }
                    }?;
                    if let Some(last) = points.last().filter(|last| point.0 < last[0]) {
                        self.diags.push(
                            Diagnostic::new(
                                p.span,
                                "the table's times must not go back",
                                format!("{} s comes after {} s", show(point.0), show(last[0])),
                            )
                            .help("list the points in time order; two at one time make a jump"),
                        );
                        return None;
                    }
                    points.push([point.0, point.1]);
                }
                if points.is_empty() {
                    self.diags.push(
                        Diagnostic::new(name.span, "the table has no points", "empty").help(HELP),
                    );
                    return None;
                }
                Some(Amplitude::table(points))
            }
            _ => {
                self.diags.push(
                    Diagnostic::new(
                        name.span,
                        format!("no amplitude `{}`", name.text),
                        "not an amplitude",
                    )
                    .help(HELP),
                );
                None
            }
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

    /// `no_fail { region = SHAPE }`: bonds with an end in it never break.
    pub(super) fn no_fail(&mut self, b: &Block) -> Option<Shape> {
        let mut f = self.fields(b, false);
        let eg = "where bonds must hold, e.g. `region = box(min = (-1 m, 38 mm, -1 m), max = (1 m, 1 m, 1 m))`";
        let region = self.region(&mut f, b, eg);
        self.finish(f, &["region"]);
        region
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
