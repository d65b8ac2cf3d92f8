//! Options shared by every command that evaluates the likelihood, and preparing the map.

use super::choice::choice;
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use vlgloc::localizer::{ExcludeMode, PrepareOptions, PreparedMap, Search, VisibilityBackend};
use vlgloc::map::MapDir;
use vlgloc::visibility::scene::WallOcclusion;

#[derive(Args)]
pub struct ModelArgs {
    /// The map directory.
    #[arg(long)]
    pub map: PathBuf,
    /// Labels to drop from the observation (the "without snack" ablation); a label the map
    /// lacks is an error. Repeatable.
    #[arg(long = "exclude-label", value_name = "LABEL")]
    pub exclude_labels: Vec<String>,
    /// What excluding a label does to its footprints: unlabel (they still block the
    /// cameras) or remove (rays pass through them).
    #[arg(long, value_parser = choice::<ExcludeMode>(), default_value = "unlabel")]
    pub exclude_mode: ExcludeMode,
    /// α, slope of the vision likelihood σ(α(S − μ_S)); `localize` needs it finite and
    /// greater than 0.
    #[arg(long, default_value_t = vlgloc::likelihood::vision::DEFAULT_ALPHA)]
    pub alpha: f64,
    /// λ of the fusion log p = log p_vision + (1/λ) log p_scan; `localize` needs it finite
    /// and greater than 0.
    #[arg(long, default_value_t = vlgloc::likelihood::fusion::DEFAULT_LAMBDA)]
    pub lambda: f64,
    /// Visibility implementation for the simulated labels. Default: fast for `localize`,
    /// exact for `score`.
    #[arg(long, value_parser = choice::<VisibilityBackend>())]
    pub visibility: Option<VisibilityBackend>,
    /// Let walls (occupied cells farther than the margin from every footprint) occlude the
    /// cameras; the margin defaults to 0.3 m. Off unless given, as in the paper.
    #[arg(long, value_name = "MARGIN_M", num_args = 0..=1, default_missing_value = "0.3")]
    pub walls: Option<f64>,
    #[command(flatten)]
    pub prepared_cache: super::prepared_cache::PreparedCacheArgs,
}

/// The extent likelihood's options (detections that say where in the image each label is).
/// `--search`, shared by `localize` and `eval`.
#[derive(Args, Clone, Copy, Debug)]
pub struct SearchArgs {
    /// How scan and fused answers are searched for; the answer's `search` says which ran.
    /// Vision mode and --no-refine always sample
    #[arg(long, value_parser = choice::<Search>(), default_value = "sampled")]
    pub search: Search,
}

#[derive(Args, Clone, Debug)]
pub struct ExtentArgs {
    /// Score the labels only, as in the paper, even when the detections carry extents.
    #[arg(long)]
    pub ignore_extents: bool,
    /// τ, degrees: rays within τ of a reported extent's edge say nothing (imprecise extents).
    #[arg(long, value_name = "DEG", default_value_t = vlgloc::likelihood::extent::DEFAULT_TOLERANCE_DEG)]
    pub extent_tolerance: f64,
    /// Extent rays per camera across its field of view (0: the rig's rays).
    #[arg(long, value_name = "M", default_value_t = vlgloc::likelihood::extent::DEFAULT_RAYS_PER_CAMERA)]
    pub extent_rays: usize,
    /// D: how many agreeing extent rays are worth one label of S.
    #[arg(long, value_name = "D", default_value_t = vlgloc::likelihood::extent::DEFAULT_RAYS_PER_LABEL)]
    pub extent_rays_per_label: u16,
}

impl ExtentArgs {
    pub fn params(&self) -> vlgloc::likelihood::extent::ExtentParams {
        vlgloc::likelihood::extent::ExtentParams {
            enabled: !self.ignore_extents,
            tolerance_deg: self.extent_tolerance,
            rays_per_camera: self.extent_rays,
            rays_per_label: self.extent_rays_per_label,
        }
    }
}

impl ModelArgs {
    /// Load and prepare the map (without the excluded labels' footprints in `remove` mode);
    /// `default_visibility` when `--visibility` is absent.
    pub fn prepare(
        &self,
        default_visibility: VisibilityBackend,
    ) -> Result<(MapDir, PreparedMap, VisibilityBackend)> {
        let map = MapDir::load(&self.map)?;
        let visibility = self.visibility.unwrap_or(default_visibility);
        let options = PrepareOptions {
            walls: self.walls.map(|margin_m| WallOcclusion { margin_m }),
            build_table: visibility == VisibilityBackend::Fast,
            ..Default::default()
        };
        let removed = vlgloc::localizer::removed_footprints(
            &map.footprints,
            &self.exclude_labels,
            self.exclude_mode,
        )?;
        let (prepared, _) = self.prepared_cache.prepare(&map, &options, &removed)?;
        Ok((map, prepared, visibility))
    }
}
