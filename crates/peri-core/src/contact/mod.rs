//! Contact between nodes without a live bond: crack faces, fragments, separate bodies
//! ([`short_range`]). Contact with rigid bodies is [`crate::bodies`].

pub(crate) mod short_range;
