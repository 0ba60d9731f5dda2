//! Units and dimensions of deck quantities.
//!
//! Every number is converted to SI on reading and carries its dimension as integer powers
//! of length, mass and time (angles are dimensionless; `deg` converts to radians), plus
//! a separate "steps" dimension for counts of time steps. A key that wants a pressure
//! refuses a density with a message that names both.

use std::fmt;

/// Powers of metre, kilogram, second and time step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Dim {
    /// Length exponent.
    pub l: i32,
    /// Mass exponent.
    pub m: i32,
    /// Time exponent.
    pub t: i32,
    /// Time-step count exponent.
    pub steps: i32,
}

impl Dim {
    /// Dimensionless.
    pub const NONE: Dim = Dim::new(0, 0, 0);
    /// Length [m].
    pub const LENGTH: Dim = Dim::new(1, 0, 0);
    /// Time [s].
    pub const TIME: Dim = Dim::new(0, 0, 1);
    /// Mass [kg].
    pub const MASS: Dim = Dim::new(0, 1, 0);
    /// Velocity [m/s].
    pub const VELOCITY: Dim = Dim::new(1, 0, -1);
    /// Density [kg/m³].
    pub const DENSITY: Dim = Dim::new(-3, 1, 0);
    /// Pressure, modulus, stress [Pa].
    pub const PRESSURE: Dim = Dim::new(-1, 1, -2);
    /// Energy per area (fracture energy) [J/m²].
    pub const ENERGY_PER_AREA: Dim = Dim::new(0, 1, -2);
    /// Micromodulus [N/m⁶].
    pub const MICROMODULUS: Dim = Dim::new(-5, 1, -2);
    /// Force density [N/m³].
    pub const FORCE_DENSITY: Dim = Dim::new(-2, 1, -2);
    /// Force [N].
    pub const FORCE: Dim = Dim::new(1, 1, -2);
    /// Stiffness [N/m], the same dimension as an energy per area.
    pub const STIFFNESS: Dim = Dim::ENERGY_PER_AREA;
    /// Stiffness of a quadratic penalty F = K p² [N/m²], the same dimension as a pressure.
    pub const QUADRATIC_STIFFNESS: Dim = Dim::PRESSURE;
    /// A count of time steps.
    pub const STEPS: Dim = Dim {
        l: 0,
        m: 0,
        t: 0,
        steps: 1,
    };

    /// Length, mass and time powers.
    pub const fn new(l: i32, m: i32, t: i32) -> Dim {
        Dim { l, m, t, steps: 0 }
    }

    /// Integer power.
    pub fn pow(self, p: i32) -> Dim {
        Dim {
            l: self.l * p,
            m: self.m * p,
            t: self.t * p,
            steps: self.steps * p,
        }
    }

    /// Inverse.
    pub fn inv(self) -> Dim {
        self.pow(-1)
    }

    /// The common name of the dimension, if it has one.
    pub fn name(self) -> Option<&'static str> {
        Some(match self {
            Dim::NONE => "a plain number",
            Dim::LENGTH => "a length",
            Dim::TIME => "a time",
            Dim::MASS => "a mass",
            Dim::VELOCITY => "a velocity",
            Dim::DENSITY => "a density",
            Dim::PRESSURE => "a pressure",
            Dim::ENERGY_PER_AREA => "an energy per area (or a stiffness)",
            Dim::MICROMODULUS => "a micromodulus",
            Dim::FORCE_DENSITY => "a force density",
            Dim::FORCE => "a force",
            Dim::STEPS => "a number of steps",
            _ => return None,
        })
    }

    /// An example unit for the dimension, for help lines.
    pub fn example(self) -> String {
        match self {
            Dim::NONE => "no unit".into(),
            Dim::LENGTH => "mm".into(),
            Dim::TIME => "us".into(),
            Dim::MASS => "g".into(),
            Dim::VELOCITY => "m/s".into(),
            Dim::DENSITY => "kg/m^3".into(),
            Dim::PRESSURE => "GPa".into(),
            Dim::ENERGY_PER_AREA => "J/m^2".into(),
            Dim::MICROMODULUS => "N/m^6".into(),
            Dim::FORCE_DENSITY => "N/m^3".into(),
            Dim::FORCE => "N".into(),
            Dim::STEPS => "steps".into(),
            d => d.si_unit(),
        }
    }

    /// The dimension written in SI base units, e.g. `kg m^-1 s^-2`.
    pub fn si_unit(self) -> String {
        let mut parts = Vec::new();
        for (sym, p) in [
            ("kg", self.m),
            ("m", self.l),
            ("s", self.t),
            ("steps", self.steps),
        ] {
            match p {
                0 => {}
                1 => parts.push(sym.to_owned()),
                p => parts.push(format!("{sym}^{p}")),
            }
        }
        if parts.is_empty() {
            "1".into()
        } else {
            parts.join(" ")
        }
    }
}

/// Product of quantities.
impl std::ops::Mul for Dim {
    type Output = Dim;
    fn mul(self, o: Dim) -> Dim {
        Dim {
            l: self.l + o.l,
            m: self.m + o.m,
            t: self.t + o.t,
            steps: self.steps + o.steps,
        }
    }
}

impl fmt::Display for Dim {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.name() {
            Some(n) if *self != Dim::NONE => write!(f, "{n} ({})", self.example()),
            Some(n) => write!(f, "{n}"),
            None => write!(f, "a quantity in {}", self.si_unit()),
        }
    }
}

/// The factor to SI and the dimension of a unit name the grammar accepts.
pub fn unit(name: &str) -> (f64, Dim) {
    let n = Dim::NONE;
    match name {
        "km" => (1e3, Dim::LENGTH),
        "m" => (1.0, Dim::LENGTH),
        "cm" => (1e-2, Dim::LENGTH),
        "mm" => (1e-3, Dim::LENGTH),
        "um" | "µm" | "μm" => (1e-6, Dim::LENGTH),
        "nm" => (1e-9, Dim::LENGTH),
        "s" => (1.0, Dim::TIME),
        "ms" => (1e-3, Dim::TIME),
        "us" | "µs" | "μs" => (1e-6, Dim::TIME),
        "ns" => (1e-9, Dim::TIME),
        "kg" => (1.0, Dim::MASS),
        "g" => (1e-3, Dim::MASS),
        "mg" => (1e-6, Dim::MASS),
        "N" => (1.0, Dim::FORCE),
        "kN" => (1e3, Dim::FORCE),
        "MN" => (1e6, Dim::FORCE),
        "Pa" => (1.0, Dim::PRESSURE),
        "kPa" => (1e3, Dim::PRESSURE),
        "MPa" => (1e6, Dim::PRESSURE),
        "GPa" => (1e9, Dim::PRESSURE),
        "J" => (1.0, Dim::new(2, 1, -2)),
        "kJ" => (1e3, Dim::new(2, 1, -2)),
        "mJ" => (1e-3, Dim::new(2, 1, -2)),
        "rad" => (1.0, n),
        "deg" => (std::f64::consts::PI / 180.0, n),
        "step" | "steps" => (1.0, Dim::STEPS),
        other => unreachable!("the grammar admits no unit `{other}`"),
    }
}

/// True for names the grammar reads as units, which therefore cannot be variables.
pub fn is_unit_name(name: &str) -> bool {
    matches!(
        name,
        "km" | "m"
            | "cm"
            | "mm"
            | "um"
            | "µm"
            | "μm"
            | "nm"
            | "s"
            | "ms"
            | "us"
            | "µs"
            | "μs"
            | "ns"
            | "kg"
            | "g"
            | "mg"
            | "N"
            | "kN"
            | "MN"
            | "Pa"
            | "kPa"
            | "MPa"
            | "GPa"
            | "J"
            | "kJ"
            | "mJ"
            | "rad"
            | "deg"
            | "step"
            | "steps"
    )
}

/// A number as a message shows it: ten significant digits at most, trailing zeros
/// dropped, so that `5 us` read as 4.9999999999999996e-6 s shows as `5e-6` and 15 m/s as
/// `15` (plain decimals from 0.01 to 1e6, else `me±n`).
pub fn show(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return format!("{x}");
    }
    let s = format!("{x:.9e}");
    let (m, e) = s.split_once('e').expect("an exponent in {:e}");
    let m = m.trim_end_matches('0').trim_end_matches('.');
    let e: i32 = e.parse().expect("a whole exponent");
    if (-2..6).contains(&e) {
        let rounded: f64 = format!("{m}e{e}").parse().expect("a number");
        format!("{rounded}")
    } else {
        format!("{m}e{e}")
    }
}

/// Every unit a deck may write, grouped by what it measures, for help lines.
pub const ACCEPTED: &str = "length m km cm mm um (µm) nm; time s ms us (µs) ns; mass kg g mg; force N kN MN; pressure Pa kPa MPa GPa; energy J kJ mJ; angle rad deg; a count of time steps steps (step); and products and quotients of them (kg/m^3, J/m^2, m/s)";

/// What to write instead of a unit peri does not read: the nearest unit it reads, or
/// for a common unit of another system its value in SI.
pub fn instead_of(name: &str) -> String {
    let foreign = match name {
        "psi" => Some("1 psi = 6.894757 kPa"),
        "ksi" => Some("1 ksi = 6.894757 MPa"),
        "bar" => Some("1 bar = 100 kPa"),
        "in" | "inch" | "inches" => Some("1 in = 25.4 mm"),
        "ft" | "foot" | "feet" => Some("1 ft = 304.8 mm"),
        "lb" | "lbs" | "lbm" => Some("1 lb = 453.59237 g"),
        "lbf" => Some("1 lbf = 4.448222 N"),
        "min" => Some("1 min = 60 s"),
        "h" | "hr" => Some("1 h = 3600 s"),
        "micron" | "microns" => Some("1 micron = 1 um"),
        "sec" | "secs" => Some("write `s`"),
        "msec" => Some("write `ms`"),
        "usec" | "microsec" => Some("write `us`"),
        "nsec" => Some("write `ns`"),
        "degree" | "degrees" => Some("write `deg`"),
        _ => None,
    };
    if let Some(f) = foreign {
        return f.to_owned();
    }
    let names = [
        "km", "m", "cm", "mm", "um", "nm", "s", "ms", "us", "ns", "kg", "g", "mg", "N", "kN", "MN",
        "Pa", "kPa", "MPa", "GPa", "J", "kJ", "mJ", "rad", "deg", "steps",
    ];
    // Case first (`gpa`, `MM`), then spelling.
    if let Some(n) = names.iter().find(|n| n.eq_ignore_ascii_case(name)) {
        return format!("did you mean `{n}`? (units are case-sensitive)");
    }
    match crate::suggest::did_you_mean(name, names.iter().copied()) {
        Some(n) => format!("did you mean `{n}`?"),
        None => "write the value in a unit peri reads".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::show;

    #[test]
    fn numbers_show_as_they_were_written() {
        assert_eq!(show(5.0 * 1e-6), "5e-6");
        assert_eq!(show(15.0), "15");
        assert_eq!(show(0.25), "0.25");
        assert_eq!(show(-2.5e-3), "-2.5e-3");
        assert_eq!(show(0.05), "0.05");
        assert_eq!(show(14.9e9), "1.49e10");
        assert_eq!(show(1.0 / 3.0), "0.3333333333");
        assert_eq!(show(0.0), "0");
        assert_eq!(show(f64::INFINITY), "inf");
    }
}
