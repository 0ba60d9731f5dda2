//! Rigid bodies: `impactor`, `support` and `indenter` blocks, their shapes and paths.

use peri_core::{RigidShape, Shape, Waypoint};

use super::context::*;
use super::Checker;
use crate::ast::{Block, Name};
use crate::diagnostic::Diagnostic;
use crate::eval::{Val, Value};
use crate::suggest::did_you_mean;
use crate::units::{show, Dim};

impl Checker<'_> {
    pub(super) fn impactor(
        &mut self,
        b: &Block,
        taken: Vec<Name>,
    ) -> Option<(Name, peri_core::Impactor)> {
        let name = self.unique_name(b, taken)?;
        let mut f = self.fields(b, false);
        let shape = match f.take("shape") {
            Some(v) => self.rigid_shape(&v, false),
            None => {
                self.missing(b, "shape", "e.g. `shape = sphere(radius = 5 mm)`");
                None
            }
        };
        let mut req = |c: &mut Self, key: &str, eg: &str| {
            let v = f.take(key);
            if v.is_none() {
                c.missing(b, key, eg);
            }
            v
        };
        let mass = req(self, "mass", "e.g. `mass = 4.16 g`")
            .and_then(|v| self.positive(&v, Dim::MASS, "mass"));
        let position = req(self, "position", "e.g. `position = (0, 0, 5.05 mm)`")
            .and_then(|v| self.vector(&v, Dim::LENGTH, "position"));
        let velocity = match f.take("velocity") {
            Some(v) => self.vector(&v, Dim::VELOCITY, "velocity"),
            None => Some([0.0; 3]),
        };
        let stiffness = match f.take("stiffness") {
            Some(v) => Some(self.positive(&v, Dim::STIFFNESS, "stiffness")?),
            None => None,
        };
        let mut schedule = match f.take("impacts") {
            Some(v) => Some(peri_core::Schedule::new(
                self.count(&v, "impacts")?.min(u32::MAX as u64) as u32,
            )),
            None => None,
        };
        let eg = "give both, e.g. `rest_time = 5 ms  rest_decay = 0.5 ms`";
        match (f.take("rest_time"), f.take("rest_decay")) {
            (None, None) => {}
            (Some(t), Some(d)) => {
                // A rest time of 0 is no rest (so that `--set` can switch one off).
                let time = match self.quantity(&t, Dim::TIME, "rest_time") {
                    Some(x) if x >= 0.0 => Some(x),
                    Some(x) => {
                        self.diags.push(
                            Diagnostic::new(t.span, "`rest_time` must be zero or positive", format!("{} s < 0", show(x)))
                                .help("0 strikes again at once; e.g. `rest_time = 5 ms` lets the target settle"),
                        );
                        None
                    }
                    None => None,
                };
                let decay = self.positive(&d, Dim::TIME, "rest_decay");
                match (&mut schedule, time, decay) {
                    (Some(_), Some(0.0), Some(_)) => {}
                    (Some(s), Some(time), Some(decay)) => {
                        s.rest = Some(peri_core::Rest { time, decay })
                    }
                    (None, _, _) => self.diags.push(
                        Diagnostic::new(t.span, "a rest between impacts needs impacts", "no `impacts` on this impactor")
                            .help("add `impacts = N` (N ≥ 2 for a rest to happen), or drop `rest_time` and `rest_decay`"),
                    ),
                    _ => {}
                }
            }
            (Some(v), None) | (None, Some(v)) => self.diags.push(
                Diagnostic::new(
                    v.span,
                    "`rest_time` and `rest_decay` go together",
                    "only one of them",
                )
                .help(eg),
            ),
        }
        if let Some(r) = f.take("rest") {
            self.relaxed_rest(&r, &mut schedule);
        }
        if let Some(e) = f.take("impact_end") {
            use peri_core::ImpactEnd;
            let ends = ImpactEnd::ALL.map(|e| (e.name(), e));
            let end = self.one_of(&e, "impact_end", &ends,
                "`first_stop` (the default): an impact ends when the impactor first comes to rest or has rebounded; `settled`: once it has been away from the target or slow for 20 steps running");
            match (&mut schedule, end) {
                (Some(s), Some(end)) => s.end = end,
                (None, Some(_)) => self.diags.push(
                    Diagnostic::new(
                        e.span,
                        "an impact end needs impacts",
                        "no `impacts` on this impactor",
                    )
                    .help("add `impacts = N`, or drop `impact_end`"),
                ),
                _ => {}
            }
        }
        self.finish(
            f,
            &[
                "shape",
                "mass",
                "position",
                "velocity",
                "stiffness",
                "impacts",
                "rest_time",
                "rest_decay",
                "rest",
                "impact_end",
            ],
        );
        let imp = peri_core::Impactor {
            name: name.text.clone(),
            shape: shape?,
            mass: mass?,
            position: position?,
            velocity: velocity?,
            stiffness,
            schedule,
        };
        Some((name, imp))
    }

    pub(super) fn support(&mut self, b: &Block) -> Option<peri_core::Support> {
        let l = self.labels(b, 1, "one name: `support NAME { … }`")?;
        let mut f = self.fields(b, false);
        let placed = match f.take("shape") {
            Some(v) => match self.shape(&v)? {
                Shape::HalfSpace { point, normal } => Some((
                    RigidShape::Plane {
                        normal: normal.into(),
                    },
                    point,
                )),
                Shape::Box { min, max } => Some((
                    RigidShape::Box {
                        size: (max - min).into(),
                    },
                    0.5 * (min + max),
                )),
                Shape::Sphere { centre, radius } => Some((RigidShape::Sphere { radius }, centre)),
                Shape::Cylinder {
                    base,
                    axis,
                    radius,
                    height,
                } => Some((
                    RigidShape::Cylinder {
                        radius,
                        length: height,
                        axis: axis.into(),
                    },
                    base + 0.5 * height * axis.normalize(),
                )),
                _ => {
                    self.diags.push(
                        Diagnostic::new(
                            v.span,
                            "a support is a `half_space`, `box`, `sphere` or `cylinder`",
                            "not a support shape",
                        )
                        .help("write e.g. `shape = half_space(point = (0, 0, 0), normal = z)`"),
                    );
                    None
                }
            },
            None => {
                self.missing(
                    b,
                    "shape",
                    "e.g. `shape = half_space(point = (0, 0, 0), normal = z)`",
                );
                None
            }
        };
        let stiffness = match f.take("stiffness") {
            Some(v) => Some(self.positive(&v, Dim::STIFFNESS, "stiffness")?),
            None => None,
        };
        self.finish(f, &["shape", "stiffness"]);
        let (shape, position) = placed?;
        Some(peri_core::Support {
            name: l[0].text.clone(),
            shape,
            position: position.into(),
            stiffness,
        })
    }

    /// A rigid body's shape, centred on its position: `sphere(radius)`, `cylinder(radius,
    /// height, axis)`, `box(size)`, and with `plane`, `plane(normal)`.
    pub(super) fn rigid_shape(&mut self, v: &Val, plane: bool) -> Option<RigidShape> {
        let choices = if plane {
            "`sphere(radius)`, `cylinder(radius, height, axis)`, `box(size)` or `plane(normal)`"
        } else {
            "`sphere(radius)`, `cylinder(radius, height, axis)` or `box(size)`"
        };
        let Some((n, args)) = call(v) else {
            if v.v != Value::Poison {
                self.diags.push(
                    Diagnostic::new(v.span, format!("a rigid shape is {choices}"), "not a shape")
                        .help(
                        "write e.g. `shape = sphere(radius = 5 mm)`; it is centred on `position`",
                    ),
                );
            }
            return None;
        };
        let (n, args) = (n.clone(), args.to_vec());
        match n.text.as_str() {
            "sphere" => {
                let mut a = self.args(&n, &args, &["radius"]);
                let radius = self.len_arg(&mut a, &n, "radius")?;
                Some(RigidShape::Sphere { radius })
            }
            "cylinder" => {
                let mut a = self.args(&n, &args, &["radius", "height", "axis"]);
                let radius = self.len_arg(&mut a, &n, "radius");
                let height = self.len_arg(&mut a, &n, "height");
                let axis = self
                    .required_arg(&mut a, &n, "axis")
                    .and_then(|x| self.direction(&x));
                Some(RigidShape::Cylinder {
                    radius: radius?,
                    length: height?,
                    axis: axis?.into(),
                })
            }
            "box" => {
                let mut a = self.args(&n, &args, &["size"]);
                let size = self.required_arg(&mut a, &n, "size")?;
                let size = self.vector(&size, Dim::LENGTH, "size")?;
                if size.iter().any(|&x| x <= 0.0) {
                    self.diags.push(
                        Diagnostic::new(
                            args[0].1.span,
                            "every edge of a box must be positive",
                            "not a box",
                        )
                        .help("write e.g. `box(size = (10 mm, 10 mm, 5 mm))`"),
                    );
                    return None;
                }
                Some(RigidShape::Box { size })
            }
            "plane" if plane => {
                let mut a = self.args(&n, &args, &["normal"]);
                let normal = self
                    .required_arg(&mut a, &n, "normal")
                    .and_then(|x| self.direction(&x))?;
                Some(RigidShape::Plane {
                    normal: normal.into(),
                })
            }
            other => {
                let d = Diagnostic::new(
                    n.span,
                    format!("`{other}` is not a rigid shape"),
                    "unknown shape",
                );
                let known: &[&str] = if plane {
                    &["sphere", "cylinder", "box", "plane"]
                } else {
                    &["sphere", "cylinder", "box"]
                };
                self.diags
                    .push(match did_you_mean(other, known.iter().copied()) {
                        Some(s) if s != other => {
                            d.help(format!("did you mean `{s}`? shapes are {choices}"))
                        }
                        _ if other == "plane" => {
                            d.help(format!("an impactor must be bounded: {choices}"))
                        }
                        _ => d.help(format!("shapes are {choices}")),
                    });
                None
            }
        }
    }

    pub(super) fn indenter(&mut self, b: &Block) -> Option<peri_core::Indenter> {
        let l = self.labels(b, 1, "one name: `indenter NAME { … }`")?;
        let mut f = self.fields(b, false);
        let shape = match f.take("shape") {
            Some(v) => self.rigid_shape(&v, true),
            None => {
                self.missing(b, "shape", "e.g. `shape = sphere(radius = 2 mm)`");
                None
            }
        };
        let path = match f.take("path") {
            Some(v) => self.path(&v),
            None => {
                self.missing(
                    b,
                    "path",
                    "e.g. `path = ((0 s, (0, 0, 2 mm)), (1 ms, (0, 0, 1 mm)))`",
                );
                None
            }
        };
        let stiffness = match f.take("stiffness") {
            Some(v) => match v.v {
                Value::Num { dim, .. } if dim != Dim::QUADRATIC_STIFFNESS && dim != Dim::NONE => {
                    self.diags.push(
                        Diagnostic::new(
                            v.span,
                            "an indenter's `stiffness` is K of F = K p², in N/m^2",
                            format!("this is {}", dim.name().unwrap_or("another quantity")),
                        )
                        .help("write e.g. `stiffness = 1e12 N/m^2`, or leave it out for the default from the material"),
                    );
                    None
                }
                _ => Some(self.positive(&v, Dim::QUADRATIC_STIFFNESS, "stiffness")?),
            },
            None => None,
        };
        self.finish(f, &["shape", "path", "stiffness"]);
        Some(peri_core::Indenter {
            name: l[0].text.clone(),
            shape: shape?,
            path: path?,
            stiffness,
        })
    }

    /// `((t, (x, y, z)), …)`: waypoints with strictly increasing times.
    pub(super) fn path(&mut self, v: &Val) -> Option<Vec<Waypoint>> {
        let eg = "write e.g. `path = ((0 s, (0, 0, 2 mm)), (1 ms, (0, 0, 1 mm)))`: (time, position) pairs";
        let items = match &v.v {
            Value::Tuple(items) => items.clone(),
            Value::Poison => return None,
            _ => {
                self.diags.push(
                    Diagnostic::new(
                        v.span,
                        "a path is a list of (time, position) waypoints",
                        "not a path",
                    )
                    .help(eg),
                );
                return None;
            }
        };
        // One waypoint alone reads as the pair itself: `((0 s, (0, 0, 0)))` is `(0 s, (…))`.
        let points: Vec<Val> = match items.as_slice() {
            [t, p]
                if matches!(p.v, Value::Tuple(ref c) if c.len() == 3)
                    && !matches!(t.v, Value::Tuple(_)) =>
            {
                vec![v.clone()]
            }
            _ => items,
        };
        let mut out: Vec<Waypoint> = Vec::new();
        let mut ok = true;
        for w in &points {
            let Value::Tuple(pair) = &w.v else {
                self.diags.push(
                    Diagnostic::new(w.span, "a waypoint is (time, position)", "not a waypoint")
                        .help(eg),
                );
                ok = false;
                continue;
            };
            let [t, p] = pair.as_slice() else {
                self.diags.push(
                    Diagnostic::new(w.span, "a waypoint is (time, position)", "not two items")
                        .help(eg),
                );
                ok = false;
                continue;
            };
            let (Some(time), Some(position)) = (
                self.quantity(t, Dim::TIME, "time"),
                self.vector(p, Dim::LENGTH, "position"),
            ) else {
                ok = false;
                continue;
            };
            if let Some(last) = out.last() {
                if time <= last.time {
                    self.diags.push(
                        Diagnostic::new(
                            t.span,
                            "waypoint times must increase",
                            "not after the one before",
                        )
                        .help("list the waypoints in time order, each later than the last"),
                    );
                    ok = false;
                }
            }
            out.push(Waypoint { time, position });
        }
        (ok && !out.is_empty()).then_some(out)
    }
}

impl Checker<'_> {
    /// `rest = relax` or `rest = relax(tolerance = …, max_iterations = …)`: between impacts
    /// the target is relaxed to equilibrium, instead of damped for `rest_time`.
    fn relaxed_rest(&mut self, r: &Val, schedule: &mut Option<peri_core::Schedule>) {
        let help = "write `rest = relax` (or `relax(tolerance = 1e-5, max_iterations = 100000)`) to bring the target to equilibrium between impacts, or `rest_time` with `rest_decay` to damp it for a time";
        let mut args = match (word(r).as_deref(), call(r)) {
            (Some("relax"), _) => Default::default(),
            (_, Some((name, args))) if name.text == "relax" => {
                let (name, args) = (name.clone(), args.to_vec());
                self.args(&name, &args, &["tolerance", "max_iterations"])
            }
            _ => {
                self.diags.push(
                    Diagnostic::new(r.span, "`rest` is `relax` or `relax(…)`", "not a rest")
                        .help(help),
                );
                return;
            }
        };
        let Some(rest) = self.relaxation_settings(&mut args) else {
            return;
        };
        match schedule {
            Some(s) if s.rest.is_some() => self.diags.push(
                Diagnostic::new(
                    r.span,
                    "a rest is damped for a time or relaxed, not both",
                    "second rest",
                )
                .help("keep `rest = relax`, or `rest_time` with `rest_decay`"),
            ),
            Some(s) => s.relax = Some(rest),
            None => self.diags.push(
                Diagnostic::new(
                    r.span,
                    "a rest between impacts needs impacts",
                    "no `impacts` on this impactor",
                )
                .help("add `impacts = N` (N ≥ 2 for a rest to happen), or drop `rest`"),
            ),
        }
    }
}
