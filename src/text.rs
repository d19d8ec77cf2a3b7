//! Words for messages: a count with its noun in the right number.

/// `n` and `noun`, singular for one: "1 segment", "3 segments", "0 segments", "1 class",
/// "2 classes". A noun ending in `s` takes `es`, any other `s`; the nouns of the messages are
/// regular.
pub fn count(n: usize, noun: &str) -> String {
    format!("{n} {}", noun_for(n, noun))
}

/// `noun` in the number `n` calls for, without the count (for a count set in a column of its
/// own): "segment" for 1, "segments" otherwise; "class", "classes".
pub fn noun_for(n: usize, noun: &str) -> String {
    match (n, noun.ends_with('s')) {
        (1, _) => noun.to_string(),
        (_, true) => format!("{noun}es"),
        (_, false) => format!("{noun}s"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_is_singular_and_every_other_count_plural() {
        assert_eq!(count(1, "segment"), "1 segment");
        assert_eq!(count(0, "segment"), "0 segments");
        assert_eq!(count(12, "segment"), "12 segments");
        assert_eq!(count(1, "class"), "1 class");
        assert_eq!(count(2, "class"), "2 classes");
        assert_eq!(noun_for(1, "segment"), "segment");
        assert_eq!(noun_for(4, "class"), "classes");
    }
}
