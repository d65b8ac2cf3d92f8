//! Matching the names a recognizer gave to map labels.
//!
//! In order: the exact label; the same after folding case, whitespace and punctuation
//! (`Staff only  Door` → `staff-only door`); singular/plural of the last word (`snacks` →
//! `snack`, `cup noodles` → `cup noodle`); a near miss within a small edit distance
//! (`choclate` → `chocolate`). A fuzzy match is accepted only when exactly one candidate
//! label qualifies at that step, and every accepted correction is reported. Labels containing
//! digits (codes such as `A7`) are only matched after folding, never fuzzily.

pub use vlgloc_core::observation::recognition::{MatchKind, NameMatch};

/// The outcome of matching one camera's names.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Matched {
    /// Matched candidate labels, distinct, sorted.
    pub labels: Vec<String>,
    /// Matched excluded labels, distinct, sorted.
    pub excluded: Vec<String>,
    /// Names matching no label, distinct, in the order given.
    pub unmatched: Vec<String>,
    pub corrections: Vec<NameMatch>,
}

/// Lower-case; every run of non-alphanumeric characters becomes one space; trimmed.
pub fn fold(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut space = false;
    for c in s.chars() {
        if c.is_alphanumeric() {
            if space && !out.is_empty() {
                out.push(' ');
            }
            space = false;
            out.extend(c.to_lowercase());
        } else {
            space = true;
        }
    }
    out
}

/// The singular of an English word, by the common suffix rules (good enough for labels).
pub fn singular(word: &str) -> String {
    let w = word;
    if w.len() > 4 && w.ends_with("ies") {
        return format!("{}y", &w[..w.len() - 3]);
    }
    for suffix in ["ches", "shes", "sses", "xes", "zes", "oes"] {
        if w.len() > suffix.len() + 1 && w.ends_with(suffix) {
            return w[..w.len() - 2].to_string();
        }
    }
    if w.len() > 3 && w.ends_with('s') && !w.ends_with("ss") && !w.ends_with("us") {
        return w[..w.len() - 1].to_string();
    }
    w.to_string()
}

/// `fold(s)` with the last word made singular.
fn singular_form(folded: &str) -> String {
    match folded.rsplit_once(' ') {
        Some((head, last)) => format!("{head} {}", singular(last)),
        None => singular(folded),
    }
}

/// Levenshtein distance (characters).
pub fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for i in 1..=a.len() {
        cur[0] = i;
        for j in 1..=b.len() {
            let sub = prev[j - 1] + usize::from(a[i - 1] != b[j - 1]);
            cur[j] = sub.min(prev[j] + 1).min(cur[j - 1] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// The largest edit distance accepted as a near miss of a label of `len` characters:
/// none below 5 characters, 1 up to 9, 2 beyond.
pub fn near_miss_budget(len: usize) -> usize {
    match len {
        0..=4 => 0,
        5..=9 => 1,
        _ => 2,
    }
}

/// The labels a recognizer may report, with their folded forms precomputed.
#[derive(Clone, Debug)]
pub struct LabelMatcher {
    /// (label, excluded?, folded, singular form, fuzzy allowed)
    entries: Vec<(String, bool, String, String, bool)>,
}

impl LabelMatcher {
    pub fn new(labels: &[String], excluded: &[String]) -> LabelMatcher {
        let entries = labels
            .iter()
            .map(|l| (l, false))
            .chain(excluded.iter().map(|l| (l, true)))
            .map(|(l, ex)| {
                let f = fold(l);
                let s = singular_form(&f);
                let fuzzy = !l.chars().any(|c| c.is_ascii_digit());
                (l.clone(), ex, f, s, fuzzy)
            })
            .collect();
        LabelMatcher { entries }
    }

    /// The label `name` stands for, and how, or `None`.
    pub fn match_name(&self, name: &str) -> Option<(usize, Option<NameMatch>)> {
        let name = name.trim();
        if let Some(i) = self.entries.iter().position(|e| e.0 == name) {
            return Some((i, None));
        }
        let f = fold(name);
        if f.is_empty() {
            return None;
        }
        let unique = |hits: Vec<usize>| (hits.len() == 1).then(|| hits[0]);
        let report = |i: usize, how: MatchKind, distance: usize| {
            Some((
                i,
                Some(NameMatch {
                    given: name.to_string(),
                    label: self.entries[i].0.clone(),
                    how,
                    distance,
                }),
            ))
        };
        let folded: Vec<usize> = (0..self.entries.len())
            .filter(|&i| self.entries[i].2 == f)
            .collect();
        if let Some(i) = unique(folded) {
            return report(i, MatchKind::Folded, 0);
        }
        let s = singular_form(&f);
        let plural: Vec<usize> = (0..self.entries.len())
            .filter(|&i| self.entries[i].4 && self.entries[i].3 == s)
            .collect();
        if let Some(i) = unique(plural) {
            return report(i, MatchKind::Plural, edit_distance(&f, &self.entries[i].2));
        }
        let near: Vec<(usize, usize)> = (0..self.entries.len())
            .filter(|&i| self.entries[i].4)
            .map(|i| (i, edit_distance(&f, &self.entries[i].2)))
            .filter(|&(i, d)| {
                d <= near_miss_budget(self.entries[i].2.chars().count().min(f.chars().count()))
            })
            .collect();
        if near.len() == 1 {
            return report(near[0].0, MatchKind::NearMiss, near[0].1);
        }
        None
    }

    /// Number of candidate labels (map labels, then excluded ones).
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    pub fn label(&self, i: usize) -> &str {
        &self.entries[i].0
    }

    pub fn is_excluded(&self, i: usize) -> bool {
        self.entries[i].1
    }

    /// Match every name of one camera.
    pub fn match_all<S: AsRef<str>>(&self, names: &[S]) -> Matched {
        let mut m = Matched::default();
        let mut seen_unmatched = std::collections::HashSet::new();
        for name in names {
            let name = name.as_ref().trim();
            if name.is_empty() {
                continue;
            }
            match self.match_name(name) {
                Some((i, correction)) => {
                    let target = if self.is_excluded(i) {
                        &mut m.excluded
                    } else {
                        &mut m.labels
                    };
                    target.push(self.label(i).to_string());
                    if let Some(c) = correction
                        && !m.corrections.contains(&c)
                    {
                        m.corrections.push(c);
                    }
                }
                None => {
                    if seen_unmatched.insert(name.to_string()) {
                        m.unmatched.push(name.to_string());
                    }
                }
            }
        }
        m.labels.sort();
        m.labels.dedup();
        m.excluded.sort();
        m.excluded.dedup();
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels() -> Vec<String> {
        [
            "snack",
            "cup noodle",
            "chocolate",
            "gum",
            "staff-only door",
            "microwave oven",
            "rice ball",
            "A7",
            "A1",
        ]
        .map(String::from)
        .to_vec()
    }

    #[test]
    fn folding_plural_and_near_misses() {
        let m = LabelMatcher::new(&labels(), &["drink".to_string()]);
        let r = m.match_all(&[
            "Snacks",
            "  CUP NOODLES ",
            "choclate",
            "Staff Only Door",
            "drinks",
            "gym",
            "a7",
            "A8",
            "rice ball",
            "microwave",
        ]);
        assert_eq!(
            r.labels,
            vec![
                "A7",
                "chocolate",
                "cup noodle",
                "rice ball",
                "snack",
                "staff-only door"
            ]
        );
        assert_eq!(r.excluded, vec!["drink"]);
        assert_eq!(r.unmatched, vec!["gym", "A8", "microwave"]);
        let how: Vec<(&str, MatchKind)> = r
            .corrections
            .iter()
            .map(|c| (c.given.as_str(), c.how))
            .collect();
        assert!(how.contains(&("Snacks", MatchKind::Plural)), "{how:?}");
        assert!(how.contains(&("choclate", MatchKind::NearMiss)), "{how:?}");
        assert!(
            how.contains(&("Staff Only Door", MatchKind::Folded)),
            "{how:?}"
        );
        assert!(how.contains(&("a7", MatchKind::Folded)), "{how:?}");
    }

    #[test]
    fn ambiguous_near_misses_stay_unmatched() {
        let l: Vec<String> = ["bread", "breed"].map(String::from).to_vec();
        let m = LabelMatcher::new(&l, &[]);
        assert_eq!(m.match_all(&["breod"]).unmatched, vec!["breod"]);
        assert_eq!(m.match_all(&["bread"]).labels, vec!["bread"]);
    }

    #[test]
    fn singulars() {
        assert_eq!(singular("noodles"), "noodle");
        assert_eq!(singular("candies"), "candy");
        assert_eq!(singular("boxes"), "box");
        assert_eq!(singular("glass"), "glass");
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }
}
