//! Contact between nodes without a live bond: crack faces, fragments, separate bodies
//! ([`short_range`]). Contact with rigid bodies is [`crate::bodies`].

mod hash_grid;
pub(crate) mod short_range;
