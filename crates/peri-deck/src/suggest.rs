//! "Did you mean …?" for misspelled keys and names.

/// The candidate closest to `word`, if one is close enough to be a likely typo.
pub fn did_you_mean<'a>(
    word: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    candidates
        .into_iter()
        .map(|c| (strsim::jaro_winkler(word, c), c))
        .filter(|&(score, _)| score > 0.8)
        .max_by(|a, b| a.0.total_cmp(&b.0).then_with(|| b.1.cmp(a.1)))
        .map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_typos_and_ignores_strangers() {
        let keys = ["density", "bulk_modulus", "fracture_energy"];
        assert_eq!(did_you_mean("densty", keys), Some("density"));
        assert_eq!(did_you_mean("bulk_modulous", keys), Some("bulk_modulus"));
        assert_eq!(did_you_mean("colour", keys), None);
    }
}
