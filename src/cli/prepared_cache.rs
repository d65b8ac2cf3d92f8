//! `--prepared-cache DIR` / `--no-prepared-cache`: where commands keep prepared maps on disk
//! (`localizer::prepared_store`), shared by every command that prepares a map.

use anyhow::{Context, Result};
use clap::Args;
use std::path::PathBuf;
use vlgloc::localizer::{PrepareOptions, PreparedMap, PreparedStore, StoreReport};
use vlgloc::map::{FootprintIndex, MapDir};

#[derive(Args, Clone, Debug)]
pub struct PreparedCacheArgs {
    /// Directory of prepared maps kept between runs (visibility table, hypothesis region),
    /// keyed by the map's geometry, rig and settings (default $XDG_CACHE_HOME/vlgloc/prepared
    /// or ~/.cache/vlgloc/prepared).
    #[arg(long, env = "VLGLOC_PREPARED_CACHE", value_name = "DIR")]
    prepared_cache: Option<PathBuf>,
    /// Neither read nor write prepared maps on disk (also VLGLOC_NO_CACHE=1).
    #[arg(long, env = "VLGLOC_NO_CACHE", action = clap::ArgAction::SetTrue, value_parser = clap::builder::FalseyValueParser::new())]
    no_prepared_cache: bool,
}

impl PreparedCacheArgs {
    /// The store these flags name, if any.
    pub fn store(&self) -> Option<PreparedStore> {
        if self.no_prepared_cache {
            return None;
        }
        (self.prepared_cache.clone())
            .or_else(vlgloc::localizer::prepared_store::default_dir)
            .map(PreparedStore::new)
    }

    /// The prepared map, from the store when it has it (else built and written there); the
    /// store's warnings go to stderr.
    pub fn prepare(
        &self,
        map: &MapDir,
        options: &PrepareOptions,
        removed: &[FootprintIndex],
    ) -> Result<(PreparedMap, Option<StoreReport>)> {
        let context = || format!("preparing map {}", map.dir.display());
        let Some(store) = self.store() else {
            let p = PreparedMap::with_removed(map, options, removed).with_context(context)?;
            return Ok((p, None));
        };
        let (p, report) = store.prepare(map, options, removed).with_context(context)?;
        for w in &report.warnings {
            eprintln!("warning: {w}");
        }
        Ok((p, Some(report)))
    }
}
