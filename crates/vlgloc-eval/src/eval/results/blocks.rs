//! Blocks of the results file that a command other than `eval-all`'s paper run writes: the
//! tracking section (`eval-tracking`), the long runs on the real logs after it (by hand),
//! and each world beyond the paper's six with its
//! tracking (`eval-all --env`, `eval-tracking --worlds`). Each lies between its two
//! markers; a command replaces its own blocks and keeps the others.

/// A block: its markers and its heading.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Block {
    pub begin: &'static str,
    pub end: &'static str,
    pub heading: &'static str,
}

/// The tracking section of the paper's worlds and the real logs.
pub const TRACKING: Block = Block {
    begin: "<!-- tracking:begin -->",
    end: "<!-- tracking:end -->",
    heading: "## Tracking (particle filter with odometry)",
};

/// Long runs of `vlgloc track` on the real logs (written by hand from its `--json`, after
/// the tracking section; no command rewrites it).
pub const TRACKING_LOGS: Block = Block {
    begin: "<!-- tracking-logs:begin -->",
    end: "<!-- tracking-logs:end -->",
    heading: "### Holding a found robot on the real logs",
};

/// The supermarket's section: the world, the paper's methods and the answers on it.
pub const SUPERMARKET: Block = Block {
    begin: "<!-- supermarket:begin -->",
    end: "<!-- supermarket:end -->",
    heading: "## At a supermarket's size",
};

/// Tracking on the supermarket, right after its section.
pub const SUPERMARKET_TRACKING: Block = Block {
    begin: "<!-- supermarket-tracking:begin -->",
    end: "<!-- supermarket-tracking:end -->",
    heading: "### Tracking at a supermarket's size",
};

/// Every block `eval-all`'s paper run keeps, in the order they are put back (a block whose
/// predecessor is there goes after it).
pub const KEPT: [Block; 4] = [TRACKING, TRACKING_LOGS, SUPERMARKET, SUPERMARKET_TRACKING];

impl Block {
    /// Where this block lies in `text` (from its begin marker to the end of its end marker).
    fn span(&self, text: &str) -> Option<(usize, usize)> {
        let a = text.find(self.begin)?;
        let b = text[a..].find(self.end)? + a + self.end.len();
        Some((a, b))
    }

    /// `results` with `section` (markers included) in place of this block, else after the
    /// block `after` when there is one, else before `## Discussion`, else at the end.
    pub fn insert(&self, results: &str, section: &str, after: Option<&Block>) -> String {
        let section = section.trim_end();
        if let Some((a, b)) = self.span(results) {
            let tail = results[b..].strip_prefix('\n').unwrap_or(&results[b..]);
            return format!("{}{section}\n{tail}", &results[..a]);
        }
        if let Some((_, b)) = after.and_then(|p| p.span(results)) {
            let tail = results[b..].trim_start_matches('\n');
            return format!("{}\n\n{section}\n\n{tail}", &results[..b]);
        }
        match results.find("## Discussion") {
            Some(i) => format!("{}{section}\n\n{}", &results[..i], &results[i..]),
            None => format!("{}\n{section}\n", results.trim_end()),
        }
    }

    /// `generated` with this block of `previous`, if it had one.
    pub fn keep(&self, generated: &str, previous: &str, after: Option<&Block>) -> String {
        match self.span(previous) {
            Some((a, b)) => self.insert(generated, &previous[a..b], after),
            None => generated.to_string(),
        }
    }
}

/// `generated` with every block of [`KEPT`] that `previous` has.
pub fn keep_all(generated: &str, previous: &str) -> String {
    let mut out = generated.to_string();
    for (i, block) in KEPT.iter().enumerate() {
        // After the nearest block before it that is there.
        let after = KEPT[..i].iter().rev().find(|b| b.span(&out).is_some());
        out = block.keep(&out, previous, after);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn block(b: &Block, body: &str) -> String {
        format!("{}\n{body}\n{}", b.begin, b.end)
    }

    #[test]
    fn blocks_replace_their_predecessors_and_keep_one_another() {
        let doc = "# R\n\n| a |\n\n## Discussion\n\nnotes\n";
        let one = TRACKING.insert(doc, &block(&TRACKING, "t"), None);
        assert_eq!(
            one,
            format!(
                "# R\n\n| a |\n\n{}\n\n## Discussion\n\nnotes\n",
                block(&TRACKING, "t")
            )
        );
        let two = SUPERMARKET.insert(&one, &block(&SUPERMARKET, "s"), Some(&TRACKING));
        let three = SUPERMARKET_TRACKING.insert(
            &two,
            &block(&SUPERMARKET_TRACKING, "st"),
            Some(&SUPERMARKET),
        );
        let want = format!(
            "# R\n\n| a |\n\n{}\n\n{}\n\n{}\n\n## Discussion\n\nnotes\n",
            block(&TRACKING, "t"),
            block(&SUPERMARKET, "s"),
            block(&SUPERMARKET_TRACKING, "st")
        );
        assert_eq!(three, want);
        // Rewriting one block leaves the others alone.
        let four = SUPERMARKET.insert(&three, &block(&SUPERMARKET, "s2"), Some(&TRACKING));
        assert_eq!(four, three.replace("\ns\n", "\ns2\n"));
        // eval-all regenerates the rest and keeps every block, in order.
        assert_eq!(keep_all(doc, &three), three);
        assert_eq!(keep_all(doc, doc), doc);
    }
}
