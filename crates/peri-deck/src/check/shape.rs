//! Shapes: primitives (box, sphere, cylinder, half-space, wedge) and their compositions
//! (union, intersection, difference, translate).

use peri_core::Shape;

use super::context::*;
use super::Checker;
use crate::ast::Name;
use crate::diagnostic::Diagnostic;
use crate::eval::{CallArgs, Val, Value};
use crate::suggest::did_you_mean;
use crate::units::Dim;

impl Checker<'_> {
    pub(super) fn shape(&mut self, v: &Val) -> Option<Shape> {
        if let Value::Poison = v.v {
            return None;
        }
        let Some((name, args)) = call(v) else {
            self.diags.push(
                Diagnostic::new(v.span, "expected a shape", "not a shape")
                    .help("shapes: box(min, max), sphere(centre, radius), cylinder(base, axis, radius, height), half_space(point, normal), wedge(…), surface(\"part.stl\", unit = mm), set(\"NAME\") (a mesh's set), union(…), intersection(…), difference(a, b), translate(shape, by)"),
            );
            return None;
        };
        let (name, args) = (name.clone(), args.to_vec());
        let shape = match name.text.as_str() {
            "box" => self.box_shape(v, &name, &args)?,
            "sphere" => {
                let mut a = self.args(&name, &args, &["centre", "radius"]);
                let centre = self.vec_arg(&mut a, &name, "centre");
                let radius = self.len_arg(&mut a, &name, "radius");
                Shape::Sphere {
                    centre: centre?,
                    radius: radius?,
                }
            }
            "cylinder" => {
                let mut a = self.args(&name, &args, &["base", "axis", "radius", "height"]);
                let base = self.vec_arg(&mut a, &name, "base");
                let axis = self
                    .required_arg(&mut a, &name, "axis")
                    .and_then(|x| self.direction(&x));
                let radius = self.len_arg(&mut a, &name, "radius");
                let height = self.len_arg(&mut a, &name, "height");
                Shape::Cylinder {
                    base: base?,
                    axis: axis?,
                    radius: radius?,
                    height: height?,
                }
            }
            "half_space" => {
                let mut a = self.args(&name, &args, &["point", "normal"]);
                let point = self.vec_arg(&mut a, &name, "point");
                let normal = self
                    .required_arg(&mut a, &name, "normal")
                    .and_then(|x| self.direction(&x));
                Shape::HalfSpace {
                    point: point?,
                    normal: normal?,
                }
            }
            "wedge" => self.wedge(&name, &args)?,
            "surface" => self.surface_shape(&name, &args)?,
            "set" => self.set_region(&name, &args)?,
            "union" | "intersection" => self.all_of(v, &name, &args)?,
            "difference" => self.difference(v, &args)?,
            "translate" => self.translate(v, &name, &args)?,
            other => {
                let shapes = [
                    "box",
                    "sphere",
                    "cylinder",
                    "half_space",
                    "wedge",
                    "surface",
                    "set",
                    "union",
                    "intersection",
                    "difference",
                    "translate",
                ];
                let mut d =
                    Diagnostic::new(name.span, format!("unknown shape `{other}`"), "not a shape");
                d = match did_you_mean(other, shapes) {
                    Some(s) => d.help(format!("did you mean `{s}`?")),
                    None => d.help(format!("shapes: {}", shapes.join(", "))),
                };
                self.diags.push(d);
                return None;
            }
        };
        Some(shape)
    }

    /// `box(min, max)`, refused when empty.
    fn box_shape(&mut self, v: &Val, name: &Name, args: &CallArgs) -> Option<Shape> {
        let mut a = self.args(name, args, &["min", "max"]);
        let min = self.vec_arg(&mut a, name, "min");
        let max = self.vec_arg(&mut a, name, "max");
        let (min, max) = (min?, max?);
        if (0..3).any(|k| max[k] <= min[k]) {
            self.diags.push(
                Diagnostic::new(
                    v.span,
                    "the box is empty",
                    "max must exceed min in x, y and z",
                )
                .help("check the order of the corners"),
            );
            return None;
        }
        Some(Shape::Box { min, max })
    }

    /// `wedge(apex, opening, axis, angle, depth, length)`.
    fn wedge(&mut self, name: &Name, args: &CallArgs) -> Option<Shape> {
        let mut a = self.args(
            name,
            args,
            &["apex", "opening", "axis", "angle", "depth", "length"],
        );
        let apex = self.vec_arg(&mut a, name, "apex");
        let opening = self
            .required_arg(&mut a, name, "opening")
            .and_then(|x| self.direction(&x));
        let axis = self
            .required_arg(&mut a, name, "axis")
            .and_then(|x| self.direction(&x));
        let angle = self
            .required_arg(&mut a, name, "angle")
            .and_then(|x| self.positive(&x, Dim::NONE, "angle"));
        let depth = self.len_arg(&mut a, name, "depth");
        let length = self.len_arg(&mut a, name, "length");
        Some(Shape::Wedge {
            apex: apex?,
            opening: opening?,
            axis: axis?,
            angle: angle?,
            depth: depth?,
            length: length?,
        })
    }

    /// `union(…)` or `intersection(…)` of unnamed shapes.
    fn all_of(&mut self, v: &Val, name: &Name, args: &CallArgs) -> Option<Shape> {
        if args.is_empty() || args.iter().any(|(n, _)| n.is_some()) {
            self.diags.push(
                Diagnostic::new(
                    v.span,
                    format!("`{}` takes shapes, unnamed", name.text),
                    "shapes expected",
                )
                .help(format!("write `{}(box(…), sphere(…))`", name.text)),
            );
            return None;
        }
        let parts: Vec<Option<Shape>> = args.iter().map(|(_, s)| self.shape(s)).collect();
        let parts: Option<Vec<Shape>> = parts.into_iter().collect();
        Some(if name.text == "union" {
            Shape::Union(parts?)
        } else {
            Shape::Intersection(parts?)
        })
    }

    /// `difference(a, b)`: what remains of `a` with `b` cut away.
    fn difference(&mut self, v: &Val, args: &CallArgs) -> Option<Shape> {
        if args.len() != 2 || args.iter().any(|(n, _)| n.is_some()) {
            self.diags.push(
                Diagnostic::new(
                    v.span,
                    "`difference` takes two shapes: what remains, and what is cut away",
                    "two shapes expected",
                )
                .help("write `difference(box(…), wedge(…))`"),
            );
            return None;
        }
        let (a, b) = (self.shape(&args[0].1), self.shape(&args[1].1));
        Some(Shape::Difference(Box::new(a?), Box::new(b?)))
    }

    /// `translate(shape, by = (…))`.
    fn translate(&mut self, v: &Val, name: &Name, args: &CallArgs) -> Option<Shape> {
        let Some((first, rest)) = args.split_first().filter(|(f, _)| f.0.is_none()) else {
            self.diags.push(
                Diagnostic::new(
                    v.span,
                    "`translate` takes a shape then `by = (…)`",
                    "shape expected first",
                )
                .help("write `translate(sphere(…), by = (0, 0, 5 mm))`"),
            );
            return None;
        };
        let s = self.shape(&first.1);
        let mut a = self.args(name, rest, &["by"]);
        let by = self.vec_arg(&mut a, name, "by");
        Some(Shape::Translate(Box::new(s?), by?))
    }
}
