//! Matching the words read to labels: as consecutive words (a label may wrap onto the next
//! line), each word exactly, as singular/plural, or within a small edit distance
//! ([`crate::vlm::matching`]); the words left over are reported as unmatched. Matched words
//! with boxes give their label an extent: where its sign's words are. A sign is part of its
//! object, so the label may extend beyond it (the extents are reported as partial:
//! `unlocated`).

use crate::vlm::located::LocatedLabel;
use crate::vlm::matching::{self, LabelMatcher, MatchKind, NameMatch};
use crate::vlm::ocr_words::LocatedWord;
use vlgloc_core::observation::Extent;

/// The outcome of matching OCR text to labels (same shape as [`matching::Matched`]).
pub fn match_text(text: &str, matcher: &LabelMatcher) -> matching::Matched {
    // Words in reading order, with their line numbers.
    let mut words: Vec<(String, usize, Option<[f64; 2]>)> = vec![];
    for (line_no, line) in text.lines().enumerate() {
        for w in matching::fold(line).split_whitespace() {
            words.push((w.to_string(), line_no, None));
        }
    }
    match_words(&words, matcher).0
}

/// [`match_text`] on words with their extents in the image: also, per matched map label
/// (not excluded), the extent its words span, one per occurrence.
pub fn match_located_words(
    located: &[LocatedWord],
    matcher: &LabelMatcher,
) -> (matching::Matched, Vec<LocatedLabel>) {
    let mut words: Vec<(String, usize, Option<[f64; 2]>)> = vec![];
    for w in located {
        for t in matching::fold(&w.text).split_whitespace() {
            words.push((t.to_string(), w.line, Some(w.u)));
        }
    }
    match_words(&words, matcher)
}

/// Match words (folded text, line number, extent) to labels.
fn match_words(
    words: &[(String, usize, Option<[f64; 2]>)],
    matcher: &LabelMatcher,
) -> (matching::Matched, Vec<LocatedLabel>) {
    let mut used = vec![false; words.len()];
    let mut out = matching::Matched::default();
    let mut located = vec![];
    // Candidate labels, longest first (so `microwave oven` wins over a label `oven`).
    let cands = candidates(matcher);
    for (li, toks) in &cands {
        let label = matcher.label(*li);
        let fuzzy = !label.chars().any(|c| c.is_ascii_digit());
        let mut start = 0;
        while start < words.len() {
            // Either the label's words one per OCR word, or all of them run together.
            let (n, worst) = if let Some(worst) = match_run(words, &used, start, toks, fuzzy) {
                (toks.len(), worst)
            } else if toks.len() > 1
                && !used[start]
                && let Some(k) = word_match(&words[start].0, &toks.concat(), fuzzy)
            {
                (1, k)
            } else {
                start += 1;
                continue;
            };
            let given: Vec<&str> = words[start..start + n]
                .iter()
                .map(|w| w.0.as_str())
                .collect();
            for u in &mut used[start..start + n] {
                *u = true;
            }
            let span = words[start..start + n]
                .iter()
                .filter_map(|w| w.2)
                .reduce(|a, b| [a[0].min(b[0]), a[1].max(b[1])]);
            if let Some([u0, u1]) = span
                && !matcher.is_excluded(*li)
                && let Ok(extent) = Extent::new(u0, u1)
            {
                located.push(LocatedLabel {
                    label: label.to_string(),
                    extent,
                });
            }
            let target = if matcher.is_excluded(*li) {
                &mut out.excluded
            } else {
                &mut out.labels
            };
            target.push(label.to_string());
            if let Some((how, d)) = worst {
                let c = NameMatch {
                    given: given.join(" "),
                    label: label.to_string(),
                    how,
                    distance: d,
                };
                if !out.corrections.contains(&c) {
                    out.corrections.push(c);
                }
            }
            start += n;
        }
    }
    // Leftover words of three or more characters, grouped by line.
    unmatched_words(words, &used, &mut out);
    out.labels.sort();
    out.labels.dedup();
    out.excluded.sort();
    out.excluded.dedup();
    (out, located)
}

/// The labels' folded words, by label index; longest first (so `microwave oven` wins over
/// a label `oven`).
fn candidates(matcher: &LabelMatcher) -> Vec<(usize, Vec<String>)> {
    let mut cands: Vec<(usize, Vec<String>)> = (0..matcher.len())
        .map(|i| {
            (
                i,
                matching::fold(matcher.label(i))
                    .split_whitespace()
                    .map(str::to_string)
                    .collect(),
            )
        })
        .filter(|(_, t): &(usize, Vec<String>)| !t.is_empty())
        .collect();
    cands.sort_by_key(|(_, t)| std::cmp::Reverse(t.iter().map(String::len).sum::<usize>()));
    cands
}

/// The words not `used`, of three or more characters, grouped by line, as `unmatched`.
fn unmatched_words(
    words: &[(String, usize, Option<[f64; 2]>)],
    used: &[bool],
    out: &mut matching::Matched,
) {
    let mut group: Vec<&str> = vec![];
    let mut group_line = usize::MAX;
    let flush = |g: &mut Vec<&str>, out: &mut matching::Matched| {
        if !g.is_empty() {
            let s = g.join(" ");
            if !out.unmatched.contains(&s) {
                out.unmatched.push(s);
            }
            g.clear();
        }
    };
    for (i, (w, line, _)) in words.iter().enumerate() {
        let keep = !used[i] && w.chars().filter(|c| c.is_alphanumeric()).count() >= 3;
        if !keep || *line != group_line {
            flush(&mut group, out);
        }
        if keep {
            group.push(w);
            group_line = *line;
        }
    }
    flush(&mut group, out);
}

/// How `word` matches the label word `tok`: `Some(None)` exactly, `Some(Some(kind, d))`
/// fuzzily, `None` not at all.
type WordMatch = Option<(MatchKind, usize)>;

fn word_match(word: &str, tok: &str, fuzzy: bool) -> Option<WordMatch> {
    if word == tok {
        return Some(None);
    }
    if !fuzzy {
        return None;
    }
    if matching::singular(word) == matching::singular(tok) {
        return Some(Some((
            MatchKind::Plural,
            matching::edit_distance(word, tok),
        )));
    }
    let d = matching::edit_distance(word, tok);
    let budget = matching::near_miss_budget(tok.chars().count().min(word.chars().count()));
    (d <= budget).then_some(Some((MatchKind::NearMiss, d)))
}

/// Whether `toks` match the unused words from `start` on; the worst correction if fuzzy.
fn match_run(
    words: &[(String, usize, Option<[f64; 2]>)],
    used: &[bool],
    start: usize,
    toks: &[String],
    fuzzy: bool,
) -> Option<WordMatch> {
    if start + toks.len() > words.len() {
        return None;
    }
    if toks.len() > 1 && fuzzy && used[start..start + toks.len()].iter().all(|u| !u) {
        // A multi-word label may also match as a phrase within the whole label's budget
        // (`cur moodle` → `cup noodle`), each word still within distance 2.
        let phrase: Vec<&str> = words[start..start + toks.len()]
            .iter()
            .map(|w| w.0.as_str())
            .collect();
        let (p, l) = (phrase.join(" "), toks.join(" "));
        let d = matching::edit_distance(&p, &l);
        let each_close = phrase
            .iter()
            .zip(toks)
            .all(|(a, b)| matching::edit_distance(a, b) <= 2);
        if d > 0 && each_close && d <= matching::near_miss_budget(l.chars().count()) {
            return Some(Some((MatchKind::NearMiss, d)));
        }
    }
    let mut worst: WordMatch = None;
    for (k, tok) in toks.iter().enumerate() {
        if used[start + k] {
            return None;
        }
        if let Some((how, d)) = word_match(&words[start + k].0, tok, fuzzy)?
            && worst.is_none_or(|(_, wd)| d >= wd)
        {
            worst = Some((how, d));
        }
    }
    Some(worst)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_matched_across_lines_and_near_misses() {
        let labels: Vec<String> = ["cup noodle", "snack", "microwave oven", "gum", "A7"]
            .map(String::from)
            .to_vec();
        let m = LabelMatcher::new(&labels, &["drink".to_string()]);
        let r = match_text(
            "CUP\nNOODLE\nSNACKS | DRINK\nMICROWAVE OVFN\nA7 A1\nxx Hello",
            &m,
        );
        assert_eq!(
            r.labels,
            vec!["A7", "cup noodle", "microwave oven", "snack"]
        );
        assert_eq!(r.excluded, vec!["drink"]);
        assert_eq!(r.unmatched, vec!["hello"]);
        assert!(
            r.corrections
                .iter()
                .any(|c| c.label == "microwave oven" && c.how == MatchKind::NearMiss)
        );
        let r = match_text("CUPNOODLE", &m);
        assert_eq!(r.labels, vec!["cup noodle"]);
    }
}
