//! The poses the advisor answers for ([`PoseGrid`]): a lattice over the hypothesis region
//! (free space outside every footprint) times evenly spaced headings, and how dense it and
//! the population of hypotheses are by default ([`GridOptions`]).

use serde::{Deserialize, Serialize};
use vlgloc_core::geometry::Pose2f;
use vlgloc_core::localizer::PreparedMap;
use vlgloc_core::{Error, Result};

/// Free area up to which the fine defaults apply (0.25 m, 16 headings).
const SMALL_MAP_M2: f64 = 200.0;
/// Positions a large map's lattice aims at.
const LARGE_MAP_POSITIONS: f64 = 8000.0;
/// Hypotheses of the population per square metre of free floor, and its bounds.
const POPULATION_PER_M2: f64 = 4000.0;
const MIN_POPULATION: usize = 100_000;
const MAX_POPULATION: usize = 1_000_000;

/// How densely the advisor samples poses. `None` fields follow the map's free area.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GridOptions {
    /// Lattice spacing of the grid positions, metres (default 0.25 m; coarser on maps of
    /// more than 200 m² so the lattice holds about 8,000 positions).
    pub step_m: Option<f64>,
    /// Headings per position (default 16; 8 on maps of more than 200 m²).
    pub headings: Option<usize>,
    /// Uniform hypotheses whose predicted labels stand for the localizer's (default
    /// 4,000 per m² of free floor, between 100,000 and 1,000,000).
    pub population: Option<usize>,
    /// Seed of the population (the localizer's sampler, [`vlgloc_core::mcl::hypotheses`]).
    pub seed: u64,
}

impl GridOptions {
    /// (step, headings, population) for a free area.
    pub fn resolve(&self, free_area_m2: f64) -> Result<(f64, usize, usize)> {
        let small = free_area_m2 <= SMALL_MAP_M2;
        let step = self.step_m.unwrap_or_else(|| {
            if small {
                0.25
            } else {
                ((free_area_m2 / LARGE_MAP_POSITIONS).sqrt() * 20.0)
                    .round()
                    .max(5.0)
                    / 20.0
            }
        });
        let headings = self.headings.unwrap_or(if small { 16 } else { 8 });
        let population = self.population.unwrap_or_else(|| {
            ((free_area_m2 * POPULATION_PER_M2) as usize).clamp(MIN_POPULATION, MAX_POPULATION)
        });
        if !(step.is_finite() && step >= 0.01) {
            return Err(Error::invalid(format!(
                "advisor grid step {step} m: give at least 0.01 m"
            )));
        }
        if !(1..=360).contains(&headings) {
            return Err(Error::invalid(format!(
                "advisor grid: {headings} headings; give 1 to 360"
            )));
        }
        if !(1000..=10_000_000).contains(&population) {
            return Err(Error::invalid(format!(
                "advisor population of {population} hypotheses; give 1,000 to 10,000,000"
            )));
        }
        Ok((step, headings, population))
    }
}

/// The most grid poses (lattice positions × headings, before the free-space filter).
pub const MAX_GRID_POSES: usize = 4_000_000;

/// Grid poses: every lattice position inside the hypothesis region, each at every heading.
/// Pose `k` is position `k / headings` at heading `k % headings`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PoseGrid {
    pub step_m: f64,
    /// Lower-left corner of lattice cell (0, 0); positions are cell centres.
    pub origin: [f64; 2],
    pub cols: usize,
    pub rows: usize,
    /// Headings, radians, in [−π, π).
    pub headings: Vec<f64>,
    /// Positions inside the region, with their lattice cell (row-major index).
    pub positions: Vec<[f64; 2]>,
    pub cells: Vec<u32>,
}

impl PoseGrid {
    /// The lattice over the prepared map's bounds, keeping positions in its hypothesis region.
    pub fn new(prepared: &PreparedMap, step_m: f64, headings: usize) -> Result<PoseGrid> {
        let b = prepared.bounds;
        let cols = ((b.width() / step_m).ceil() as usize).max(1);
        let rows = ((b.height() / step_m).ceil() as usize).max(1);
        // Bounded before anything is allocated: a request chooses the step and headings.
        if cols.saturating_mul(rows).saturating_mul(headings) > MAX_GRID_POSES {
            return Err(Error::invalid(format!(
                "advisor grid of {cols} × {rows} positions × {headings} headings is more than {MAX_GRID_POSES} poses: give a coarser step or fewer headings"
            )));
        }
        let mut positions = vec![];
        let mut cells = vec![];
        for r in 0..rows {
            for c in 0..cols {
                let p = [
                    b.min[0] + (c as f64 + 0.5) * step_m,
                    b.min[1] + (r as f64 + 0.5) * step_m,
                ];
                if prepared.space.contains(p) {
                    positions.push(p);
                    cells.push((r * cols + c) as u32);
                }
            }
        }
        if positions.is_empty() {
            return Err(Error::invalid(format!(
                "no advisor grid position at {step_m} m falls in the free space: give a finer step"
            )));
        }
        let headings = (0..headings)
            .map(|k| -std::f64::consts::PI + k as f64 * std::f64::consts::TAU / headings as f64)
            .collect();
        Ok(PoseGrid {
            step_m,
            origin: b.min,
            cols,
            rows,
            headings,
            positions,
            cells,
        })
    }

    pub fn len(&self) -> usize {
        self.positions.len() * self.headings.len()
    }

    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Grid pose `k`.
    pub fn pose(&self, k: usize) -> Pose2f {
        let h = self.headings.len();
        let p = self.positions[k / h];
        Pose2f {
            x: p[0] as f32,
            y: p[1] as f32,
            theta: self.headings[k % h] as f32,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_follow_the_free_area() {
        let o = GridOptions::default();
        assert_eq!(o.resolve(50.0).unwrap(), (0.25, 16, 200_000));
        let (step, headings, population) = o.resolve(2005.0).unwrap();
        assert_eq!((headings, population), (8, 1_000_000));
        assert!((step - 0.5).abs() < 1e-12, "{step}");
        assert!(
            GridOptions {
                headings: Some(0),
                ..o
            }
            .resolve(50.0)
            .is_err()
        );
    }
}
