//! The results file's links to its figures: the figure folder relative to the file's own.

use std::path::Path;

/// Links from the results file to its figures.
pub(super) struct Links<'a> {
    pub(super) fig_dir: &'a Path,
    pub(super) out: &'a Path,
}

impl Links<'_> {
    /// `name` in the figure folder, relative to the results file's folder.
    pub(super) fn to(&self, name: &str) -> String {
        let dir = self
            .fig_dir
            .strip_prefix(self.out.parent().unwrap_or(Path::new("")))
            .unwrap_or(self.fig_dir);
        format!("{}/{name}", dir.display())
    }
}
