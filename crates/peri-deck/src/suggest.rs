//! "Did you mean …?" for misspelled keys and names.

/// The candidate closest to `word`, if one is close enough to be a likely typo.
pub fn did_you_mean<'a>(
    word: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    // Close by edit distance (a letter or two for short words), or by Jaro–Winkler for
    // longer ones; ties go to the alphabetically first, so messages are stable.
    let limit = (word.chars().count() / 3).max(1);
    candidates
        .into_iter()
        .filter(|c| *c != word)
        .map(|c| {
            (
                strsim::levenshtein(word, c),
                strsim::jaro_winkler(word, c),
                c,
            )
        })
        .filter(|&(d, jw, _)| d <= limit || jw > 0.85)
        .min_by(|a, b| {
            a.0.cmp(&b.0)
                .then(b.1.total_cmp(&a.1))
                .then_with(|| a.2.cmp(b.2))
        })
        .map(|(_, _, c)| c)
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
        assert_eq!(did_you_mean("ddx", ["dx", "v0"]), Some("dx"));
        assert_eq!(did_you_mean("glas", ["glass", "steel"]), Some("glass"));
    }
}
