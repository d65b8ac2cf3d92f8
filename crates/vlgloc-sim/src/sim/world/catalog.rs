//! The evaluation environments: their names, titles and layout seeds. Every world builder
//! and the true world itself name their environment; this module depends on none of them.

use serde::{Deserialize, Serialize};

/// The evaluation environments.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "kebab-case")]
pub enum Env {
    /// Uniform geometry, uniform appearance: identical columns in a regular pattern.
    UgUa,
    /// Uniform geometry, distinct appearance: regular bookshelves, each with its own letter.
    UgDa,
    /// Distinct geometry, uniform appearance: irregular furniture, repeated items.
    DgUa,
    /// Distinct geometry, distinct appearance: many varied objects.
    DgDa,
    /// The convenience store.
    Retail,
    /// The store with every label replaced by a distinct alphanumeric tile.
    RetailSubst,
    /// A small room for tests.
    Tiny,
    /// A 120 m × 84 m supermarket: beyond the paper, evaluated in a section of its own.
    Supermarket,
}

impl Env {
    pub const PAPER: [Env; 6] = [
        Env::UgUa,
        Env::UgDa,
        Env::DgUa,
        Env::DgDa,
        Env::Retail,
        Env::RetailSubst,
    ];

    /// The worlds beyond the paper's six, each evaluated in a section of its own
    /// (`vlgloc eval-all --env`, `vlgloc eval-tracking --env`).
    pub const BEYOND_PAPER: [Env; 1] = [Env::Supermarket];

    /// The command-line name (`ug-ua`, …).
    pub fn name(self) -> &'static str {
        match self {
            Env::UgUa => "ug-ua",
            Env::UgDa => "ug-da",
            Env::DgUa => "dg-ua",
            Env::DgDa => "dg-da",
            Env::Retail => "retail",
            Env::RetailSubst => "retail-subst",
            Env::Tiny => "tiny",
            Env::Supermarket => "supermarket",
        }
    }

    /// The paper's column heading.
    pub fn title(self) -> &'static str {
        match self {
            Env::UgUa => "UG/UA",
            Env::UgDa => "UG/DA",
            Env::DgUa => "DG/UA",
            Env::DgDa => "DG/DA",
            Env::Retail => "Retail",
            Env::RetailSubst => "Retail (subst.)",
            Env::Tiny => "Tiny",
            Env::Supermarket => "Supermarket",
        }
    }

    pub fn from_name(name: &str) -> Option<Env> {
        [Env::Tiny]
            .into_iter()
            .chain(Env::PAPER)
            .chain(Env::BEYOND_PAPER)
            .find(|e| e.name() == name)
    }

    /// The seed of the irregular layouts (the supermarket's too).
    pub fn default_layout_seed(self) -> u64 {
        match self {
            Env::DgUa => 11,
            Env::DgDa => 23,
            _ => 0,
        }
    }
}

impl std::fmt::Display for Env {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
