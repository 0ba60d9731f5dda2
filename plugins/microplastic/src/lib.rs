//! Microplastic bonds (Silling & Askari 2004, §3 and Fig. 3): a bond is linear up to
//! the yield stretch s_y, then carries the constant force c·s_y; unloading follows the
//! elastic slope from wherever it yielded, leaving a permanent set s_p; the bond breaks
//! for good when its stretch passes s0. Yield is symmetric in compression. A yield
//! stretch above s0 is allowed: a fresh bond then breaks in tension before it can yield
//! there, and yields in compression (the seed's concrete, s_y = 0.00839 with s0 = 0.001,
//! reads so).
//!
//! Bond force density `f = c (s − s_p)` clamped to `[−c s_y, c s_y]`, with s_p moved so
//! that the clamp holds. Two state values per bond (0 when new): s_p, and the plastic
//! stretch accumulated over the bond's life, Σ|Δs_p|, for the work dissipated.
//!
//! Energy per node (each end holds half of its bonds'): stored `Σ c (s − s_p)² ξ V/4`,
//! dissipated `Σ c s_y ξ Σ|Δs_p| V/2` — a yielding bond's force c s_y times its plastic
//! extension ξ |Δs_p|.

use peri_plugin::{Bonds, Energy, Family, Material, Param};

/// The microplastic law with its two stretches.
pub struct Microplastic {
    yield_stretch: f64,
    break_stretch: f64,
}

impl Material for Microplastic {
    const NAME: &'static str = "microplastic";
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");
    const DOC: &'static str =
        "elastic to the yield stretch, then constant force, unloading with a permanent set; breaks past break_stretch";
    const PARAMS: &'static [Param] = &[
        Param::required(
            "yield_stretch",
            "1",
            "s_y: the bond yields past this stretch (> 0)",
        ),
        Param::required(
            "break_stretch",
            "1",
            "s0: the bond breaks past this stretch (> 0; at or below s_y, yield only in compression)",
        ),
    ];
    const STATE_SLOTS: usize = 2;

    fn create(p: &[f64]) -> Result<Self, String> {
        let (sy, s0) = (p[0], p[1]);
        if !(sy > 0.0 && sy.is_finite()) {
            return Err(format!("yield_stretch must be positive, got {sy}"));
        }
        if !(s0 > 0.0 && s0.is_finite()) {
            return Err(format!("break_stretch must be positive, got {s0}"));
        }
        Ok(Self {
            yield_stretch: sy,
            break_stretch: s0,
        })
    }

    fn forces(&self, b: &mut Bonds<'_>) {
        let (c, sy) = (b.micromodulus, self.yield_stretch);
        for k in 0..b.stretch.len() {
            let s = b.stretch[k];
            if s > self.break_stretch {
                b.broken[k] = 1;
                b.force[k] = 0.0;
                continue;
            }
            let [sp, flowed] = &mut b.state[2 * k..2 * k + 2] else {
                unreachable!("two slots a bond")
            };
            let elastic = s - *sp;
            let was = *sp;
            if elastic > sy {
                *sp = s - sy;
            } else if elastic < -sy {
                *sp = s + sy;
            }
            *flowed += (*sp - was).abs();
            b.force[k] = c * (s - *sp);
            b.broken[k] = 0;
        }
    }

    fn energy(&self, f: &Family<'_>, _: &[f64]) -> Option<Energy> {
        let (mut stored, mut flow) = (0.0, 0.0);
        for (k, ((&s, &xi), &v)) in f.stretch.iter().zip(f.length).zip(f.volume).enumerate() {
            let (sp, flowed) = (f.state[2 * k], f.state[2 * k + 1]);
            stored += (s - sp) * (s - sp) * xi * v;
            flow += flowed * xi * v;
        }
        let c = f.micromodulus;
        Some(Energy {
            stored: 0.25 * c * stored,
            dissipated: 0.5 * c * self.yield_stretch * flow,
        })
    }
}

peri_plugin::export_material!(Microplastic);
