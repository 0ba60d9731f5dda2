//! The `peri` command-line program.

fn main() {
    println!("peri {}", env!("CARGO_PKG_VERSION"));
}
