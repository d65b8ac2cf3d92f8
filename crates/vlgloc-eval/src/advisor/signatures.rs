//! What every pose sees, before labels: its *footprint signature*, per camera the set of
//! footprints its rays hit first. Computed once per map geometry for a population of
//! uniform hypotheses (the localizer's sampler) and for the grid poses, and grouped, so a
//! relabel — which changes no footprint signature — only regroups
//! ([`super::groups::LabelGroups`]).
//!
//! The poses the advisor answers for are the grid poses followed by optional *probes*
//! (e.g. a dataset's ground-truth poses, to compare with an evaluation).
//!
//! Each distinct signature keeps the [`Moments`] of the population poses that have it and
//! their coarse bins (for counting modes); signatures seen only at grid poses have none.

use super::grid::{GridOptions, PoseGrid};
use super::modes::CoarseGrid;
use super::moments::Moments;
use rayon::prelude::*;
use std::collections::HashMap;
use std::time::Instant;
use vlgloc_core::geometry::Pose2f;
use vlgloc_core::localizer::PreparedMap;
use vlgloc_core::map::FootprintIndex;
use vlgloc_core::visibility::{HitCode, RayHit, RigRays, Visibility};
use vlgloc_core::{Error, Result};

const CHUNK: usize = 1 << 14;
/// Ends one camera's footprints in a signature key.
const CAMERA_END: u16 = u16::MAX;

/// The distinct footprint signatures of a map's population and grid poses.
pub struct FootprintSignatures {
    pub n_cameras: usize,
    pub n_footprints: usize,
    /// Signature keys: per camera its sorted footprints, each camera ended by `CAMERA_END`.
    keys: Vec<Box<[u16]>>,
    moments: Vec<Moments>,
    /// Per signature, its population's (coarse bin, poses) pairs, bins ascending.
    bins: Vec<Box<[(u32, u32)]>>,
    /// Per evaluation pose (grid poses, then probes), its signature.
    pose_signature: Vec<u32>,
    pub grid: PoseGrid,
    pub probes: Vec<Pose2f>,
    pub coarse: CoarseGrid,
    /// Hypotheses in the population, and its seed.
    pub population: usize,
    pub seed: u64,
    pub build_ms: f64,
}

/// What the population poses of one signature add up to while they are cast.
struct Accumulated {
    moments: Moments,
    bins: Vec<u32>,
}

impl Accumulated {
    /// No population pose yet (a signature seen only at evaluation poses keeps it so).
    fn empty() -> Accumulated {
        Accumulated {
            moments: Moments::default(),
            bins: vec![],
        }
    }
}

/// The distinct signatures numbered, with their moments and bins, and each evaluation
/// pose's signature id.
struct Numbered {
    keys: Vec<Box<[u16]>>,
    moments: Vec<Moments>,
    bins: Vec<Box<[(u32, u32)]>>,
    pose_signature: Vec<u32>,
}

impl FootprintSignatures {
    /// Cast the rig's rays from every population and grid pose through `vis` (the prepared
    /// map's fast table or exact casting) and group the poses by what they hit.
    pub fn build(
        prepared: &PreparedMap,
        vis: &dyn Visibility,
        options: &GridOptions,
        probes: &[Pose2f],
    ) -> Result<FootprintSignatures> {
        let t0 = Instant::now();
        if prepared.n_footprints == 0 {
            return Err(Error::invalid(
                "the map has no footprints: there is nothing the cameras could recognize",
            ));
        }
        let (step, headings, population) = options.resolve(prepared.space.area_m2())?;
        let grid = PoseGrid::new(prepared, step, headings)?;
        let coarse = CoarseGrid::new(prepared.bounds);
        let rays = &prepared.rays;
        let poses = prepared.space.sample(population, options.seed);
        let mut all = population_signatures(vis, rays, &coarse, &poses);
        let pose_keys = evaluation_keys(vis, rays, &grid, probes);
        for k in &pose_keys {
            all.entry(k.clone()).or_insert_with(Accumulated::empty);
        }
        let Numbered {
            keys,
            moments,
            bins,
            pose_signature,
        } = number_signatures(all, &pose_keys);
        Ok(FootprintSignatures {
            n_cameras: rays.cameras.len(),
            n_footprints: prepared.n_footprints,
            keys,
            moments,
            bins,
            pose_signature,
            grid,
            probes: probes.to_vec(),
            coarse,
            population,
            seed: options.seed,
            build_ms: t0.elapsed().as_secs_f64() * 1e3,
        })
    }

    /// Distinct signatures.
    pub fn len(&self) -> usize {
        self.keys.len()
    }

    pub fn is_empty(&self) -> bool {
        self.keys.is_empty()
    }

    /// The footprints camera after camera of signature `s`: `f(camera, footprint)`.
    pub fn for_each_footprint(&self, s: usize, mut f: impl FnMut(usize, FootprintIndex)) {
        let mut camera = 0;
        for &v in self.keys[s].iter() {
            if v == CAMERA_END {
                camera += 1;
            } else {
                f(camera, FootprintIndex(v));
            }
        }
    }

    pub fn moments(&self, s: usize) -> &Moments {
        &self.moments[s]
    }

    pub fn bins(&self, s: usize) -> &[(u32, u32)] {
        &self.bins[s]
    }

    /// Evaluation poses: the grid's, then the probes.
    pub fn poses(&self) -> usize {
        self.pose_signature.len()
    }

    /// Evaluation pose `k`.
    pub fn pose(&self, k: usize) -> Pose2f {
        match k.checked_sub(self.grid.len()) {
            None => self.grid.pose(k),
            Some(p) => self.probes[p],
        }
    }

    /// The signature of evaluation pose `k`.
    pub fn pose_signature(&self, k: usize) -> usize {
        self.pose_signature[k] as usize
    }
}

/// The signatures of the population `poses`, each with its poses' moments and coarse bins.
/// Chunks are cast in parallel and merged in order, so the sums are deterministic.
fn population_signatures(
    vis: &dyn Visibility,
    rays: &RigRays,
    coarse: &CoarseGrid,
    poses: &[Pose2f],
) -> HashMap<Box<[u16]>, Accumulated> {
    let chunks: Vec<HashMap<Box<[u16]>, Accumulated>> = poses
        .par_chunks(CHUNK)
        .map(|chunk| {
            let mut hits = vec![0 as HitCode; rays.total_rays()];
            let mut key = vec![];
            let mut out: HashMap<Box<[u16]>, Accumulated> = HashMap::new();
            for &p in chunk {
                signature_key(vis, rays, p, &mut hits, &mut key);
                let acc = out
                    .entry(key.as_slice().into())
                    .or_insert_with(Accumulated::empty);
                acc.moments.add(&Moments::of(p));
                acc.bins.push(coarse.cell_of(p.x as f64, p.y as f64));
            }
            out
        })
        .collect();
    let mut all: HashMap<Box<[u16]>, Accumulated> = HashMap::new();
    for chunk in chunks {
        for (k, a) in chunk {
            match all.get_mut(&k) {
                Some(acc) => {
                    acc.moments.add(&a.moments);
                    acc.bins.extend(a.bins);
                }
                None => {
                    all.insert(k, a);
                }
            }
        }
    }
    all
}

/// The signature key of every evaluation pose: the grid's, then the probes.
fn evaluation_keys(
    vis: &dyn Visibility,
    rays: &RigRays,
    grid: &PoseGrid,
    probes: &[Pose2f],
) -> Vec<Box<[u16]>> {
    let n_grid = grid.len();
    let pose = |k: usize| {
        if k < n_grid {
            grid.pose(k)
        } else {
            probes[k - n_grid]
        }
    };
    (0..n_grid + probes.len())
        .into_par_iter()
        .map_init(
            || (vec![0 as HitCode; rays.total_rays()], vec![]),
            |(hits, key), k| {
                signature_key(vis, rays, pose(k), hits, key);
                key.as_slice().into()
            },
        )
        .collect()
}

/// Number the signatures in key order (ids independent of hashing and threads), count each
/// one's poses per coarse bin, and look up the id of every evaluation pose's key.
fn number_signatures(all: HashMap<Box<[u16]>, Accumulated>, pose_keys: &[Box<[u16]>]) -> Numbered {
    let mut entries: Vec<(Box<[u16]>, Accumulated)> = all.into_iter().collect();
    entries.par_sort_unstable_by(|a, b| a.0.cmp(&b.0));
    let index: HashMap<&[u16], u32> = entries
        .iter()
        .enumerate()
        .map(|(i, (k, _))| (&**k, i as u32))
        .collect();
    let pose_signature = pose_keys.iter().map(|k| index[&**k]).collect();
    drop(index);
    let (mut keys, mut moments, mut bins) = (vec![], vec![], vec![]);
    for (k, mut a) in entries {
        keys.push(k);
        moments.push(a.moments);
        a.bins.sort_unstable();
        let mut counted: Vec<(u32, u32)> = vec![];
        for c in a.bins {
            match counted.last_mut() {
                Some((last, n)) if *last == c => *n += 1,
                _ => counted.push((c, 1)),
            }
        }
        bins.push(counted.into_boxed_slice());
    }
    Numbered {
        keys,
        moments,
        bins,
        pose_signature,
    }
}

/// The signature key of pose `p`: per camera the distinct footprints its rays hit first.
fn signature_key(
    vis: &dyn Visibility,
    rays: &RigRays,
    p: Pose2f,
    hits: &mut [HitCode],
    key: &mut Vec<u16>,
) {
    key.clear();
    vis.rig_hits(rays, p, hits);
    for cam in rays.per_camera(hits) {
        let start = key.len();
        key.extend(
            cam.iter()
                .filter_map(|&h| RayHit::from_code(h).footprint())
                .map(|f| f.0),
        );
        key[start..].sort_unstable();
        let mut w = start;
        for r in start..key.len() {
            if w == start || key[r] != key[w - 1] {
                key[w] = key[r];
                w += 1;
            }
        }
        key.truncate(w);
        key.push(CAMERA_END);
    }
}
