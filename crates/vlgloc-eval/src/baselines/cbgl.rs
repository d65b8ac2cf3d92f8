//! CBGL (Filotheou et al., "CBGL: Fast Monte Carlo Passive Global Localisation of 2D LIDAR
//! Sensor", IROS 2024), the scan-only baseline of the evaluation.
//!
//! 1. Positions uniform over the free space at `dl` per m² (drawn from the same seeded
//!    [`HypothesisSpace`] as the other methods' hypotheses, headings discarded).
//! 2. One panoramic virtual scan per position, at the real scan's angular increment, by
//!    ray marching on the Euclidean distance field of the occupancy grid ([`DistanceField`]).
//!    A virtual ray that hits nothing reads the maximum range (as CBGL's range_libc caster
//!    returns it), so a virtual range is always valid and validity is decided by the real
//!    scan; otherwise places that see mostly nothing (free space observed through a
//!    doorway, outside the building) would compare few rays and rank first.
//! 3. Each panoramic scan is rotated into `da` orientations θ_j = 2πj/da, which gives
//!    positions × da pose hypotheses; each is ranked by
//!    CAER = Σ_i |s_r\[i\] − s_v\[i\]| over the rays i where both the real range s_r\[i\] and the
//!    virtual range s_v\[i\] are valid (the ray of real beam i at θ_j uses the panoramic ray
//!    nearest in angle).
//! 4. The `k` hypotheses of least CAER are refined by point-to-line ICP of the real scan
//!    against the map ([`super::icp`]); each refined pose is rescored by CAER against a
//!    virtual scan cast at exactly that pose, and the best is the estimate. A refinement that
//!    leaves the free space is discarded (the candidate keeps its unrefined pose).
//!
//! The panoramic scans depend only on the map, the positions and the scan geometry, so
//! [`Cbgl`] caches the last set; the timings report whether it was reused.

use crate::baselines::icp::{IcpParams, IcpResult, MapLines, icp_point_to_line};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::{Arc, Mutex};
use std::time::Instant;
use vlgloc_core::geometry::{Pose2, wrap_angle};
use vlgloc_core::map::OccupancyGrid;
use vlgloc_core::map::grid::DistanceField;
use vlgloc_core::mcl::hypotheses::HypothesisSpace;
use vlgloc_core::observation::Scan;
use vlgloc_core::{Error, Result};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CbglParams {
    /// Positions per m² of free space.
    pub dl: f64,
    /// Orientations per position.
    pub da: usize,
    /// Hypotheses refined by ICP.
    pub k: usize,
    pub icp: IcpParams,
}

impl Default for CbglParams {
    fn default() -> Self {
        CbglParams {
            dl: 15.0,
            da: 32,
            k: 10,
            icp: IcpParams::default(),
        }
    }
}

impl CbglParams {
    pub fn validate(&self) -> Result<()> {
        if !(self.dl.is_finite() && self.dl > 0.0) {
            return Err(Error::invalid(format!(
                "cbgl: dl must be positive, got {}",
                self.dl
            )));
        }
        if self.da == 0 || self.da > 100_000 {
            return Err(Error::invalid(format!(
                "cbgl: da must be 1..=100000, got {}",
                self.da
            )));
        }
        if self.k == 0 {
            return Err(Error::invalid("cbgl: k must be at least 1"));
        }
        Ok(())
    }
}

/// What CBGL precomputes per map.
pub struct CbglMap {
    pub field: DistanceField,
    pub lines: MapLines,
    pub space: HypothesisSpace,
    grid_free: Vec<bool>,
    grid: OccupancyGrid,
    pub prepare_ms: f64,
}

impl CbglMap {
    /// `space` is the sampling region (free space outside the footprints, as for the other
    /// methods).
    pub fn new(grid: &OccupancyGrid, space: HypothesisSpace) -> CbglMap {
        let t0 = Instant::now();
        let field = DistanceField::new(grid);
        let lines = MapLines::new(grid, 1.0);
        CbglMap {
            field,
            lines,
            space,
            grid_free: grid
                .cells
                .iter()
                .map(|&v| OccupancyGrid::is_free_value(v))
                .collect(),
            grid: OccupancyGrid {
                cells: vec![],
                ..grid.clone()
            },
            prepare_ms: t0.elapsed().as_secs_f64() * 1e3,
        }
    }

    /// Free area the positions are drawn over, m².
    pub fn free_area_m2(&self) -> f64 {
        self.space.area_m2()
    }

    fn is_free(&self, p: [f64; 2]) -> bool {
        match self.grid.world_to_cell(p) {
            Some((c, r)) => self.grid_free[r * self.grid.width + c],
            None => false,
        }
    }

    /// Virtual ranges of `scan`'s beams for a laser at `laser` (map frame). A ray that hits
    /// nothing within the range (or leaves the map) reads the maximum range, as CBGL's ray
    /// caster (range_libc) gives it, so every virtual ray is valid.
    pub fn virtual_scan(&self, laser: Pose2, scan: &Scan) -> Vec<Option<f64>> {
        (0..scan.ranges.len())
            .map(|i| {
                Some(
                    self.field
                        .march(
                            [laser.x, laser.y],
                            laser.theta + scan.beam_angle(i),
                            scan.range_max,
                        )
                        .unwrap_or(scan.range_max),
                )
            })
            .collect()
    }

    /// CAER of `scan` against the virtual scan at `laser`, and the number of rays compared.
    pub fn caer_at(&self, laser: Pose2, scan: &Scan) -> (f64, usize) {
        caer(&scan.ranges, &self.virtual_scan(laser, scan), |r| {
            scan.is_valid_range(r)
        })
    }
}

/// CAER = Σ_i |s_r\[i\] − s_v\[i\]| over the rays where both ranges are valid, and the number of
/// such rays. `real_valid` decides validity of a real range; a virtual range is valid when
/// present.
pub fn caer(
    real: &[Option<f64>],
    virtual_ranges: &[Option<f64>],
    real_valid: impl Fn(Option<f64>) -> bool,
) -> (f64, usize) {
    let (mut sum, mut n) = (0.0, 0);
    for (r, v) in real.iter().zip(virtual_ranges) {
        if let (true, Some(v)) = (real_valid(*r), v) {
            sum += (r.expect("valid") - v).abs();
            n += 1;
        }
    }
    (sum, n)
}

/// Panoramic virtual scans at a set of positions.
pub struct PanoramicScans {
    pub positions: Vec<[f64; 2]>,
    pub rays: usize,
    pub increment_rad: f64,
    pub range_max_m: f64,
    /// `positions × rays`, ray j at map yaw j·increment; the range max where nothing is hit.
    ranges: Vec<f32>,
    pub build_ms: f64,
}

impl PanoramicScans {
    pub fn build(
        map: &CbglMap,
        positions: Vec<[f64; 2]>,
        rays: usize,
        range_max_m: f64,
    ) -> PanoramicScans {
        let t0 = Instant::now();
        let increment = std::f64::consts::TAU / rays as f64;
        let mut ranges = vec![0f32; positions.len() * rays];
        ranges
            .par_chunks_mut(rays)
            .zip(positions.par_iter())
            .for_each(|(out, p)| {
                for (j, o) in out.iter_mut().enumerate() {
                    *o = map
                        .field
                        .march(*p, j as f64 * increment, range_max_m)
                        .unwrap_or(range_max_m) as f32;
                }
            });
        PanoramicScans {
            positions,
            rays,
            increment_rad: increment,
            range_max_m,
            ranges,
            build_ms: t0.elapsed().as_secs_f64() * 1e3,
        }
    }

    pub fn ranges_at(&self, position: usize) -> &[f32] {
        &self.ranges[position * self.rays..(position + 1) * self.rays]
    }
}

/// One of the k refined hypotheses.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CbglCandidate {
    /// Laser pose before refinement (a position and one of the da orientations).
    pub initial: Pose2,
    pub initial_caer: f64,
    /// Laser pose after ICP (the initial pose when ICP left the free space).
    pub refined: Pose2,
    /// CAER at the refined pose, against a virtual scan cast there.
    pub refined_caer: f64,
    pub compared_rays: usize,
    pub icp: IcpResult,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct CbglTimings {
    pub positions_ms: f64,
    pub virtual_scans_ms: f64,
    /// Whether the panoramic scans came from the cache (then `virtual_scans_ms` is 0).
    pub virtual_scans_cached: bool,
    pub caer_ms: f64,
    pub icp_ms: f64,
    pub total_ms: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CbglResult {
    /// Robot pose estimate.
    pub pose: Pose2,
    /// CAER of the estimate.
    pub caer: f64,
    pub positions: usize,
    pub hypotheses: usize,
    /// Refined candidates, best first.
    pub candidates: Vec<CbglCandidate>,
    pub timings: CbglTimings,
}

/// The cache key of a set of panoramic scans.
#[derive(Clone, Copy, Debug, PartialEq)]
struct PanoKey {
    count: usize,
    seed: u64,
    rays: usize,
    range_max_bits: u64,
}

/// CBGL over one map, caching the last panoramic scans.
pub struct Cbgl {
    pub map: CbglMap,
    pub params: CbglParams,
    cache: Mutex<Option<(PanoKey, Arc<PanoramicScans>)>>,
}

impl Cbgl {
    pub fn new(map: CbglMap, params: CbglParams) -> Result<Cbgl> {
        params.validate()?;
        Ok(Cbgl {
            map,
            params,
            cache: Mutex::new(None),
        })
    }

    /// Number of positions for this map: dl × free area, at least 1.
    pub fn position_count(&self) -> usize {
        ((self.params.dl * self.map.free_area_m2()).round() as usize).max(1)
    }

    /// Localize `scan` (positions drawn with `seed`).
    pub fn localize(&self, scan: &Scan, seed: u64) -> Result<CbglResult> {
        let t_total = Instant::now();
        scan.validate("scan")?;
        let inc = scan.angle_increment.abs();
        let rays = (std::f64::consts::TAU / inc).round() as usize;
        if !(8..=100_000).contains(&rays) {
            return Err(Error::invalid(format!(
                "cbgl: the scan's angle_increment {} rad gives {rays} panoramic rays; need 8..=100000",
                scan.angle_increment
            )));
        }
        let mut timings = CbglTimings::default();
        let key = PanoKey {
            count: self.position_count(),
            seed,
            rays,
            range_max_bits: scan.range_max.to_bits(),
        };
        let cached = {
            let c = self.cache.lock().expect("cache lock");
            c.as_ref()
                .filter(|(k, _)| *k == key)
                .map(|(_, p)| p.clone())
        };
        let pano = match cached {
            Some(p) => {
                timings.virtual_scans_cached = true;
                p
            }
            None => {
                let t = Instant::now();
                let positions: Vec<[f64; 2]> = self
                    .map
                    .space
                    .sample(key.count, seed)
                    .into_iter()
                    .map(|p| [p.x as f64, p.y as f64])
                    .collect();
                timings.positions_ms = ms(t);
                let p = Arc::new(PanoramicScans::build(
                    &self.map,
                    positions,
                    rays,
                    scan.range_max,
                ));
                timings.virtual_scans_ms = p.build_ms;
                *self.cache.lock().expect("cache lock") = Some((key, p.clone()));
                p
            }
        };
        let mut result = localize_with(&self.map, &pano, scan, &self.params)?;
        timings.caer_ms = result.timings.caer_ms;
        timings.icp_ms = result.timings.icp_ms;
        timings.total_ms = ms(t_total);
        result.timings = timings;
        Ok(result)
    }
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Steps 3 and 4 on given panoramic scans (built at `scan`'s angular increment).
pub fn localize_with(
    map: &CbglMap,
    pano: &PanoramicScans,
    scan: &Scan,
    params: &CbglParams,
) -> Result<CbglResult> {
    params.validate()?;
    let laser_in_robot = scan.laser_pose();
    let beams = valid_beams(scan);
    if beams.is_empty() {
        return Err(Error::invalid(
            "cbgl: the scan has no valid range to compare",
        ));
    }
    if pano.positions.is_empty() {
        return Err(Error::invalid("cbgl: no positions"));
    }
    let orientations: Vec<f64> = (0..params.da)
        .map(|j| wrap_angle(std::f64::consts::TAU * j as f64 / params.da as f64))
        .collect();
    let index = panoramic_indices(pano, &beams, &orientations);
    let real: Vec<f32> = beams.iter().map(|b| b.range_m).collect();

    let t = Instant::now();
    let k = params.k.min(pano.positions.len() * params.da);
    let top = least_caer(pano, &index, &real, k);
    let caer_ms = ms(t);

    // The real scan's points in the laser frame, for ICP.
    let points: Vec<[f64; 2]> = beams
        .iter()
        .map(|b| {
            let (a, r) = (b.angle_rad, b.range_m as f64);
            [r * a.cos(), r * a.sin()]
        })
        .collect();
    let t = Instant::now();
    let mut candidates = refine(map, pano, scan, &points, &orientations, &top, &params.icp);
    let icp_ms = ms(t);
    candidates.sort_by(|a, b| {
        a.refined_caer
            .total_cmp(&b.refined_caer)
            .then(a.initial_caer.total_cmp(&b.initial_caer))
    });
    let best = candidates.first().expect("k ≥ 1 candidates");
    // The hypotheses are laser poses; the robot pose is laser ∘ (laser in robot)⁻¹.
    let pose = best.refined.compose(&inverse(&laser_in_robot));
    Ok(CbglResult {
        pose,
        caer: best.refined_caer,
        positions: pano.positions.len(),
        hypotheses: pano.positions.len() * params.da,
        timings: CbglTimings {
            caer_ms,
            icp_ms,
            ..Default::default()
        },
        candidates,
    })
}

/// A real beam with a valid range.
#[derive(Clone, Copy)]
struct Beam {
    /// In the laser frame.
    angle_rad: f64,
    range_m: f32,
}

/// The beams of `scan` whose range is valid, in order.
fn valid_beams(scan: &Scan) -> Vec<Beam> {
    (0..scan.ranges.len())
        .filter(|&i| scan.is_valid_range(scan.ranges[i]))
        .map(|i| Beam {
            angle_rad: scan.beam_angle(i),
            range_m: scan.ranges[i].expect("valid") as f32,
        })
        .collect()
}

/// Per orientation, the panoramic ray nearest in angle to each beam.
fn panoramic_indices(pano: &PanoramicScans, beams: &[Beam], orientations: &[f64]) -> Vec<Vec<u32>> {
    let n = pano.rays as i64;
    orientations
        .iter()
        .map(|&th| {
            beams
                .iter()
                .map(|b| {
                    let k = ((th + b.angle_rad) / pano.increment_rad).round() as i64;
                    k.rem_euclid(n) as u32
                })
                .collect()
        })
        .collect()
}

/// A hypothesis ranked by CAER: (CAER, position, orientation).
type Ranked = (f32, u32, u32);

/// Step 3: the `k` hypotheses of least CAER, best first (ties broken by position, then
/// orientation, so the answer does not depend on the threads). `index` is
/// [`panoramic_indices`], `real` the beams' ranges.
fn least_caer(pano: &PanoramicScans, index: &[Vec<u32>], real: &[f32], k: usize) -> Vec<Ranked> {
    let better =
        |a: &Ranked, b: &Ranked| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2));
    (0..pano.positions.len())
        .into_par_iter()
        .fold(Vec::new, |mut acc: Vec<Ranked>, p| {
            let v = pano.ranges_at(p);
            for (o, idx) in index.iter().enumerate() {
                let mut sum = 0.0f32;
                for (r, &j) in real.iter().zip(idx) {
                    sum += (r - v[j as usize]).abs();
                }
                push_top(&mut acc, (sum, p as u32, o as u32), k, better);
            }
            acc
        })
        .reduce(Vec::new, |mut a, b| {
            for c in b {
                push_top(&mut a, c, k, better);
            }
            a
        })
}

/// Step 4: each of `top` refined by ICP of the scan's `points` (laser frame), kept only
/// inside the free space, and rescored by CAER at the pose it ends at.
fn refine(
    map: &CbglMap,
    pano: &PanoramicScans,
    scan: &Scan,
    points: &[[f64; 2]],
    orientations: &[f64],
    top: &[Ranked],
    icp_params: &IcpParams,
) -> Vec<CbglCandidate> {
    top.par_iter()
        .map(|&(c, p, o)| {
            let pos = pano.positions[p as usize];
            let initial = Pose2::new(pos[0], pos[1], orientations[o as usize]);
            let icp = icp_point_to_line(&map.lines, points, initial, icp_params);
            let refined = if icp.pose.is_finite() && map.is_free([icp.pose.x, icp.pose.y]) {
                icp.pose
            } else {
                initial
            };
            let (refined_caer, compared_rays) = map.caer_at(refined, scan);
            CbglCandidate {
                initial,
                initial_caer: c as f64,
                refined,
                refined_caer,
                compared_rays,
                icp,
            }
        })
        .collect()
}

fn inverse(p: &Pose2) -> Pose2 {
    let (s, c) = p.theta.sin_cos();
    Pose2::new(-(c * p.x + s * p.y), s * p.x - c * p.y, -p.theta)
}

/// Keep the `k` best (smallest by `better`) in `acc`, sorted.
fn push_top<T: Copy>(
    acc: &mut Vec<T>,
    c: T,
    k: usize,
    better: impl Fn(&T, &T) -> std::cmp::Ordering,
) {
    if acc.len() == k {
        if better(&c, acc.last().expect("k ≥ 1")) != std::cmp::Ordering::Less {
            return;
        }
        acc.pop();
    }
    let at = acc.partition_point(|x| better(x, &c) == std::cmp::Ordering::Less);
    acc.insert(at, c);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_composes_to_identity() {
        let p = Pose2::new(0.3, -0.2, 0.7);
        let q = p.compose(&inverse(&p));
        assert!(q.x.abs() < 1e-12 && q.y.abs() < 1e-12 && q.theta.abs() < 1e-12);
    }

    #[test]
    fn top_k_keeps_the_smallest() {
        let mut acc = vec![];
        for v in [5, 3, 9, 1, 4, 1] {
            push_top(&mut acc, v, 3, |a: &i32, b: &i32| a.cmp(b));
        }
        assert_eq!(acc, vec![1, 1, 3]);
    }
}
