//! Contact between nodes without a live bond: crack faces, fragments, separate bodies
//! ([`short_range`]). Contact with rigid bodies is [`crate::bodies`].

mod hash_grid;
pub(crate) mod short_range;
mod small_sort;

/// A fixed xorshift sequence, uniform in [0, 1), for the tests' point clouds.
#[cfg(test)]
fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    }
}
