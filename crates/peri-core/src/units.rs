//! Internal units.
//!
//! peri-core works in SI throughout and never converts: lengths in metres [m], time in
//! seconds [s], mass in kilograms [kg], density in [kg/m³], moduli and stresses in pascals
//! [Pa], force density in [N/m³], micromodulus in [N/m⁶], fracture energy in [J/m²],
//! energy in joules [J], velocity in [m/s]. Stretch is dimensionless. Unit-bearing input
//! (decks) is converted to SI before it reaches this crate.
