//! [`PreparedMap`]: everything one query needs that depends only on the map *geometry*
//! (visibility table, likelihood field, sampling region). Labels are looked up per query, so
//! relabeling a footprint reuses it; [`geometry_key`] says when it must be rebuilt.

use super::query::VisibilityBackend;
use crate::geometry::Aabb;
use crate::likelihood::scan::{LikelihoodField, PreparedScan, ScanModelParams};
use crate::map::MapDir;
use crate::mcl::branch_bound::Pyramid;
use crate::mcl::hypotheses::HypothesisSpace;
use crate::visibility::exact::ExactVisibility;
use crate::visibility::scene::{Scene, WallOcclusion};
use crate::visibility::table::{TableConfig, VisibilityTable};
use crate::visibility::{RigRays, Visibility};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::time::Instant;

/// Options of the geometry preprocessing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrepareOptions {
    pub table: TableConfig,
    /// Walls occlude the cameras (default off, as in the paper).
    pub walls: Option<WallOcclusion>,
    pub max_occ_dist_m: f64,
    /// Build the fast table (skip it when only exact visibility is wanted).
    pub build_table: bool,
}

impl Default for PrepareOptions {
    fn default() -> Self {
        PrepareOptions {
            table: TableConfig::default(),
            walls: None,
            max_occ_dist_m: ScanModelParams::default().max_occ_dist_m,
            build_table: true,
        }
    }
}

/// A sampled hypothesis set with the (H, seed) it was drawn for.
pub(super) struct SampledHypotheses {
    count: usize,
    seed: u64,
    poses: Arc<Vec<crate::geometry::Pose2f>>,
}

/// Geometry-dependent precomputation for one map.
pub struct PreparedMap {
    /// The rig the rays come from.
    pub rig: crate::rig::Rig,
    pub rays: RigRays,
    pub exact: Arc<ExactVisibility>,
    /// Exact casting with the occupancy grid's walls occluding the cameras (the rescoring
    /// estimator's camera model); `exact` itself when walls already occlude, absent without
    /// a grid or a table.
    pub occluded: Option<Arc<ExactVisibility>>,
    pub table: Option<VisibilityTable>,
    pub field: Option<LikelihoodField>,
    pub space: HypothesisSpace,
    /// Extent of the hypothesis region (heatmap bounds).
    pub bounds: Aabb,
    pub n_footprints: usize,
    /// Footprints left out of the visibility geometry (`remove` exclusions), ascending.
    pub removed: Vec<crate::map::FootprintIndex>,
    pub prepare_ms: f64,
    /// `prepare_ms` by part.
    pub timings: PrepareTimings,
    /// The segments `exact` and the table were built on, and `occluded`'s when it has its
    /// own: what the disk cache stores in place of the casting trees.
    pub(super) scenes: [Option<Scene>; 2],
    /// The last sampled hypothesis set, (H, seed) → poses: reruns with another mode or label
    /// exclusion (ablations) skip resampling.
    pub(super) last_hypotheses: std::sync::Mutex<Option<SampledHypotheses>>,
    /// The last scan model's max-pooled log pz tables for `--search branch-and-bound`
    /// (~27 MB on the supermarket's 122 m × 86 m grid at 5 cm), built on first use.
    pub(super) last_pyramid: std::sync::Mutex<Option<(ScanTableKey, Arc<Pyramid>)>>,
}

type ScanTableKey = (ScanModelParams, f64);

impl PreparedMap {
    pub fn new(map: &MapDir, options: &PrepareOptions) -> Result<PreparedMap> {
        PreparedMap::with_removed(map, options, &[])
    }

    /// [`PreparedMap::new`] with the footprints `removed` left out of the visibility geometry
    /// (exclude mode `remove`, [`super::removed_footprints`]); the hypothesis region is the
    /// same as with them, so both score the same hypotheses.
    pub fn with_removed(
        map: &MapDir,
        options: &PrepareOptions,
        removed: &[crate::map::FootprintIndex],
    ) -> Result<PreparedMap> {
        let t0 = Instant::now();
        let mut timings = PrepareTimings::default();
        let parts = Geometry::of(map, options, removed, &mut timings)?;
        let table = timed(&mut timings.table_ms, || {
            parts.build_table(map, options).transpose()
        })?;
        let field = timed(&mut timings.field_ms, || {
            (map.occupancy.as_ref()).map(|g| LikelihoodField::new(g, options.max_occ_dist_m))
        });
        parts.finish(map, options, table, field, timings, t0)
    }

    /// The max-pooled log pz tables of `scan`'s model on this map's field (the last model's
    /// are kept: a server's queries and a session's frames share them).
    pub fn pyramid_for(&self, scan: &PreparedScan) -> Arc<Pyramid> {
        let key = scan.table_key();
        let mut last = self.last_pyramid.lock().unwrap();
        if let Some((k, p)) = &*last
            && *k == key
        {
            return p.clone();
        }
        let pyramid = Arc::new(Pyramid::new(&scan.grid()));
        *last = Some((key, pyramid.clone()));
        pyramid
    }

    /// The H hypotheses of `seed` (a pure function of both; the last set is kept).
    pub fn hypotheses(&self, count: usize, seed: u64) -> Arc<Vec<crate::geometry::Pose2f>> {
        let mut last = self.last_hypotheses.lock().unwrap();
        if let Some(h) = &*last
            && (h.count, h.seed) == (count, seed)
        {
            return h.poses.clone();
        }
        let poses = Arc::new(self.space.sample(count, seed));
        *last = Some(SampledHypotheses {
            count,
            seed,
            poses: poses.clone(),
        });
        poses
    }

    /// Heap bytes held, approximately (the table, the exact geometry, the likelihood field,
    /// the hypothesis region, the last hypothesis set, branch and bound's pooled tables):
    /// what a cache of prepared maps counts.
    pub fn memory_bytes(&self) -> usize {
        let occluded = match &self.occluded {
            Some(o) if !Arc::ptr_eq(o, &self.exact) => o.memory_bytes(),
            _ => 0,
        };
        let hypotheses = self
            .last_hypotheses
            .lock()
            .unwrap()
            .as_ref()
            .map_or(0, |h| {
                h.poses.len() * std::mem::size_of::<crate::geometry::Pose2f>()
            });
        let scenes: usize = (self.scenes.iter().flatten())
            .map(|s| s.segments.len() * std::mem::size_of::<crate::visibility::scene::Segment>())
            .sum();
        self.table.as_ref().map_or(0, VisibilityTable::memory_bytes)
            + self.exact.memory_bytes()
            + scenes
            + occluded
            + self.field.as_ref().map_or(0, LikelihoodField::memory_bytes)
            + self.space.memory_bytes()
            + hypotheses
            + (self.last_pyramid.lock().unwrap().as_ref()).map_or(0, |(_, p)| p.memory_bytes())
    }

    /// The fast table when built, else exact casting.
    pub fn visibility(&self, backend: VisibilityBackend) -> &dyn Visibility {
        match (backend, &self.table) {
            (VisibilityBackend::Fast, Some(t)) => t,
            _ => self.exact.as_ref(),
        }
    }
}

/// A key that changes exactly when what [`PreparedMap`] depends on changes: footprint
/// geometry (not labels), the rig and the occupancy grid. Relabeling keeps the key.
pub fn geometry_key(map: &MapDir, options: &PrepareOptions) -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    hash_geometry(map, options, &mut h);
    std::hash::Hasher::finish(&h)
}

/// Feed `h` what [`geometry_key`] keys; the disk cache feeds a stable hash the same.
pub fn hash_geometry(map: &MapDir, options: &PrepareOptions, h: &mut impl std::hash::Hasher) {
    use std::hash::Hash;
    for f in &map.footprints.footprints {
        for poly in &f.polygons {
            for ring in poly.rings() {
                ring.len().hash(h);
                for p in ring {
                    p[0].to_bits().hash(h);
                    p[1].to_bits().hash(h);
                }
            }
        }
        0xF00Du16.hash(h);
    }
    serde_json::to_string(&map.rig).unwrap_or_default().hash(h);
    serde_json::to_string(options).unwrap_or_default().hash(h);
    if let Some(g) = &map.occupancy {
        (g.width, g.height, g.resolution_m.to_bits()).hash(h);
        g.origin.iter().for_each(|o| o.to_bits().hash(h));
        g.cells.hash(h);
    }
}

/// How long each part of the preparation took, ms; what [`PreparedMap::prepare_ms`] sums.
/// Parts read from the disk cache count in `load_ms` instead of their own.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct PrepareTimings {
    /// Boundary segments and exact casting (parry2d's tree).
    pub exact_ms: f64,
    pub space_ms: f64,
    pub table_ms: f64,
    pub field_ms: f64,
    /// Exact casting with the grid's walls (the rescoring estimator's camera model).
    pub occluded_ms: f64,
    /// Reading the cached parts from disk.
    pub load_ms: f64,
}

/// `f()`, its wall time added to `ms`.
pub(super) fn timed<T>(ms: &mut f64, f: impl FnOnce() -> T) -> T {
    let t = Instant::now();
    let out = f();
    *ms += t.elapsed().as_secs_f64() * 1e3;
    out
}

/// The cheap parts every preparation builds, cached or not: the scene and its exact casting,
/// the sampling region, the rays.
struct Geometry {
    scene: Scene,
    exact: Arc<ExactVisibility>,
    space: HypothesisSpace,
    bounds: Aabb,
    rays: RigRays,
    removed: Vec<crate::map::FootprintIndex>,
}

impl Geometry {
    fn of(
        map: &MapDir,
        options: &PrepareOptions,
        removed: &[crate::map::FootprintIndex],
        timings: &mut PrepareTimings,
    ) -> Result<Geometry> {
        let (scene, exact) = timed(&mut timings.exact_ms, || -> Result<_> {
            let scene = match (&options.walls, &map.occupancy) {
                (Some(w), Some(grid)) => Scene::with_walls(&map.footprints, grid, *w)?,
                (Some(_), None) => {
                    return Err(Error::invalid(
                        "wall occlusion needs an occupancy grid (map.yaml)",
                    ));
                }
                (None, _) => Scene::from_footprints(&map.footprints)?,
            }
            .without(removed);
            let exact = Arc::new(ExactVisibility::new(&scene));
            Ok((scene, exact))
        })?;
        let space = timed(&mut timings.space_ms, || {
            HypothesisSpace::new(map.occupancy.as_ref(), &map.footprints)
        })?;
        let mut removed = removed.to_vec();
        removed.sort();
        removed.dedup();
        Ok(Geometry {
            scene,
            exact,
            space,
            bounds: match &map.occupancy {
                Some(g) => g.extent(),
                None => map.footprints.aabb(),
            },
            rays: RigRays::from(&map.rig),
            removed,
        })
    }

    /// The fast table, when the options ask for one and the map has footprints.
    fn build_table(
        &self,
        map: &MapDir,
        options: &PrepareOptions,
    ) -> Option<Result<VisibilityTable>> {
        if !options.build_table || map.footprints.is_empty() {
            return None;
        }
        let in_region = |p: [f64; 2]| self.space.contains(p);
        Some(VisibilityTable::build(
            &self.scene,
            self.exact.clone(),
            self.bounds,
            &in_region,
            table_range_m(map),
            options.table,
        ))
    }

    /// The prepared map of these parts, the occluded exact geometry built here.
    fn finish(
        self,
        map: &MapDir,
        options: &PrepareOptions,
        table: Option<VisibilityTable>,
        field: Option<LikelihoodField>,
        mut timings: PrepareTimings,
        t0: Instant,
    ) -> Result<PreparedMap> {
        let occluded_scene = timed(&mut timings.occluded_ms, || -> Result<_> {
            Ok(match (&options.walls, &map.occupancy) {
                (None, Some(grid)) if table.is_some() => Some(Scene::with_walls(
                    &map.footprints,
                    grid,
                    WallOcclusion::default(),
                )?),
                _ => None,
            })
        })?;
        let occluded = timed(&mut timings.occluded_ms, || {
            match (&options.walls, &map.occupancy, &occluded_scene) {
                (Some(_), Some(_), _) => Some(self.exact.clone()),
                (_, _, Some(scene)) => Some(Arc::new(ExactVisibility::new(scene))),
                _ => None,
            }
        });
        Ok(PreparedMap {
            rig: map.rig.clone(),
            rays: self.rays,
            exact: self.exact,
            occluded,
            table,
            field,
            space: self.space,
            bounds: self.bounds,
            n_footprints: map.footprints.footprints.len(),
            removed: self.removed,
            prepare_ms: t0.elapsed().as_secs_f64() * 1e3,
            timings,
            scenes: [Some(self.scene), occluded_scene],
            last_hypotheses: Default::default(),
            last_pyramid: Default::default(),
        })
    }
}

/// The range the table is built for: the rig's longest camera range.
fn table_range_m(map: &MapDir) -> f64 {
    (map.rig.cameras.iter())
        .map(|c| c.max_range_m)
        .fold(0.0, f64::max)
}
