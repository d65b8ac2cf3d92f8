//! The occluding geometry both visibility implementations share: every footprint boundary
//! as directed segments with the solid on their left (exteriors counter-clockwise, holes
//! clockwise), and optionally wall boundaries taken from the occupancy grid.
//!
//! Orientation matters: from a point outside every solid, the first boundary a ray crosses
//! is always one it *enters*, i.e. a segment whose solid side faces away from the viewer.
//! The table uses that to skip back-facing segments.

use super::{HIT_WALL, HitCode, MAX_FOOTPRINTS};
use crate::error::{Error, Result};
use crate::geometry::{Aabb, BoxBuckets, point_segment_distance};
use crate::map::footprints::{Polygon, signed_area};
use crate::map::{FootprintMap, OccupancyGrid};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    pub a: [f64; 2],
    pub b: [f64; 2],
    /// Footprint index or [`HIT_WALL`].
    pub owner: HitCode,
}

impl Segment {
    /// Whether `p` is strictly on the non-solid (right) side, i.e. sees the segment's front.
    pub fn faces(&self, p: [f64; 2]) -> bool {
        let e = [self.b[0] - self.a[0], self.b[1] - self.a[1]];
        e[0] * (p[1] - self.a[1]) - e[1] * (p[0] - self.a[0]) < 0.0
    }

    pub fn distance_to(&self, p: [f64; 2]) -> f64 {
        point_segment_distance(p, self.a, self.b)
    }
}

/// Walls for the optional occlusion model: occupied cells farther than `margin_m` from every
/// footprint (shelves are occupied in the SLAM map too; only the rest should occlude).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WallOcclusion {
    pub margin_m: f64,
}

impl Default for WallOcclusion {
    fn default() -> Self {
        WallOcclusion { margin_m: 0.3 }
    }
}

#[derive(Clone, Debug, Default)]
pub struct Scene {
    pub segments: Vec<Segment>,
    pub n_footprints: usize,
}

impl Scene {
    pub fn from_footprints(map: &FootprintMap) -> Result<Scene> {
        if map.footprints.len() > MAX_FOOTPRINTS {
            return Err(Error::invalid(format!(
                "the map has {} footprints; at most {MAX_FOOTPRINTS} are supported",
                map.footprints.len()
            )));
        }
        let mut segments = vec![];
        for (i, f) in map.footprints.iter().enumerate() {
            for poly in &f.polygons {
                push_polygon(&mut segments, poly, i as HitCode);
            }
        }
        Ok(Scene {
            segments,
            n_footprints: map.footprints.len(),
        })
    }

    /// The scene without the boundaries of `removed` footprints (their indices stay, so hit
    /// codes still name footprints of the full map). Walls are unchanged: the removed
    /// footprints' cells were not walls before either.
    pub fn without(mut self, removed: &[crate::map::FootprintIndex]) -> Scene {
        if !removed.is_empty() {
            self.segments
                .retain(|s| !removed.iter().any(|f| f.0 == s.owner));
        }
        self
    }

    /// Footprints plus wall boundaries from `grid` (see [`WallOcclusion`]).
    pub fn with_walls(
        map: &FootprintMap,
        grid: &OccupancyGrid,
        walls: WallOcclusion,
    ) -> Result<Scene> {
        let mut scene = Scene::from_footprints(map)?;
        let mask = wall_mask(map, &scene, grid, walls.margin_m);
        scene.segments.extend(mask_boundary(grid, &mask));
        Ok(scene)
    }
}

fn push_polygon(out: &mut Vec<Segment>, poly: &Polygon, owner: HitCode) {
    for (k, ring) in poly.rings().enumerate() {
        // Solid on the left: exterior counter-clockwise, holes clockwise.
        let want_ccw = k == 0;
        let ccw = signed_area(ring) > 0.0;
        let n = ring.len();
        for j in 0..n {
            let (a, b) = (ring[j], ring[(j + 1) % n]);
            let (a, b) = if ccw == want_ccw { (a, b) } else { (b, a) };
            out.push(Segment { a, b, owner });
        }
    }
}

/// Occupied cells that are not within `margin_m` of a footprint. Each cell tests only the
/// footprints whose box, grown by the margin, may hold it, and only their own segments.
fn wall_mask(map: &FootprintMap, scene: &Scene, grid: &OccupancyGrid, margin_m: f64) -> Vec<bool> {
    use rayon::prelude::*;
    let boxes: Vec<_> = map.footprints.iter().map(|f| f.aabb()).collect();
    let grown: Vec<Aabb> = (boxes.iter())
        .map(|b| Aabb {
            min: [b.min[0] - margin_m, b.min[1] - margin_m],
            max: [b.max[0] + margin_m, b.max[1] + margin_m],
        })
        .collect();
    let buckets = BoxBuckets::new(&grown);
    let mut own: Vec<Vec<&Segment>> = vec![vec![]; map.footprints.len()];
    for s in &scene.segments {
        if let Some(list) = own.get_mut(s.owner as usize) {
            list.push(s);
        }
    }
    let near_footprint = |c: [f64; 2]| {
        buckets.candidates(c).iter().any(|&i| {
            let (i, bb) = (i as usize, &boxes[i as usize]);
            if c[0] < bb.min[0] - margin_m
                || c[0] > bb.max[0] + margin_m
                || c[1] < bb.min[1] - margin_m
                || c[1] > bb.max[1] + margin_m
            {
                return false;
            }
            map.footprints[i].contains(c) || own[i].iter().any(|s| s.distance_to(c) <= margin_m)
        })
    };
    let mut mask = vec![false; grid.width * grid.height];
    mask.par_chunks_mut(grid.width.max(1))
        .enumerate()
        .for_each(|(row, out)| {
            for (col, m) in out.iter_mut().enumerate() {
                let idx = grid.index(col, row);
                if OccupancyGrid::is_occupied_value(grid.cells[idx]) {
                    *m = !near_footprint(grid.cell_center(col, row));
                }
            }
        });
    mask
}

/// Boundary of a cell mask as directed segments (solid on the left), with collinear unit
/// edges merged into runs so a straight wall is a handful of segments.
fn mask_boundary(grid: &OccupancyGrid, mask: &[bool]) -> Vec<Segment> {
    let (w, h) = (grid.width as i64, grid.height as i64);
    let solid = |c: i64, r: i64| c >= 0 && r >= 0 && c < w && r < h && mask[(r * w + c) as usize];
    let mut out = vec![];
    let mut emit = |g0: [f64; 2], g1: [f64; 2]| {
        out.push(Segment {
            a: grid.grid_to_world(g0),
            b: grid.grid_to_world(g1),
            owner: HIT_WALL,
        })
    };
    // Horizontal edges: between row r-1 and r, along y = r.
    for r in 0..=h {
        let mut run: Option<(i64, bool)> = None; // (start col, solid above)
        for c in 0..=w {
            let edge = if c < w {
                let (below, above) = (solid(c, r - 1), solid(c, r));
                (below != above).then_some(above)
            } else {
                None
            };
            match (run, edge) {
                (Some((_, up)), Some(e)) if up == e => {}
                _ => {
                    if let Some((c0, up)) = run.take() {
                        let (x0, x1, y) = (c0 as f64, c as f64, r as f64);
                        // Walking +x has +y on the left: solid above walks right, solid below walks left.
                        if up {
                            emit([x0, y], [x1, y])
                        } else {
                            emit([x1, y], [x0, y])
                        }
                    }
                    run = edge.map(|e| (c, e));
                }
            }
        }
    }
    // Vertical edges: between col c-1 and c, along x = c.
    for c in 0..=w {
        let mut run: Option<(i64, bool)> = None; // (start row, solid to the right)
        for r in 0..=h {
            let edge = if r < h {
                let (left, right) = (solid(c - 1, r), solid(c, r));
                (left != right).then_some(right)
            } else {
                None
            };
            match (run, edge) {
                (Some((_, right)), Some(e)) if right == e => {}
                _ => {
                    if let Some((r0, right)) = run.take() {
                        let (y0, y1, x) = (r0 as f64, r as f64, c as f64);
                        // Walking −y has +x on the left: solid to the right walks down.
                        if right {
                            emit([x, y1], [x, y0])
                        } else {
                            emit([x, y0], [x, y1])
                        }
                    }
                    run = edge.map(|e| (r, e));
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::{Footprint, occupancy};

    #[test]
    fn the_indexed_wall_mask_equals_testing_every_footprint() {
        // Every cell occupied, footprints in a row with rotated ones among them: the mask
        // must be what testing each cell against every footprint and segment gives.
        let mut grid =
            OccupancyGrid::new_filled(160, 90, 0.05, [-0.4, -0.3, 0.0], occupancy::OCCUPIED);
        grid.cells[5] = occupancy::FREE;
        let footprints = (0..12)
            .map(|i| {
                let (x, y) = (0.6 * i as f64, 0.4 + 0.2 * (i % 3) as f64);
                let mut poly = Polygon::rectangle([x, y], [x + 0.4, y + 2.0]);
                if i % 4 == 1 {
                    let (s, c) = (0.3f64.sin(), 0.3f64.cos());
                    poly.exterior.iter_mut().for_each(|p| {
                        *p = [
                            x + c * (p[0] - x) - s * (p[1] - y),
                            y + s * (p[0] - x) + c * (p[1] - y),
                        ]
                    });
                }
                Footprint::new(format!("f{i}"), "x", poly)
            })
            .collect();
        let map = FootprintMap::new(footprints);
        let scene = Scene::from_footprints(&map).unwrap();
        let margin = 0.3;
        let every = |c: [f64; 2]| {
            map.footprints.iter().enumerate().any(|(i, f)| {
                let bb = f.aabb();
                let near_box = c[0] >= bb.min[0] - margin
                    && c[0] <= bb.max[0] + margin
                    && c[1] >= bb.min[1] - margin
                    && c[1] <= bb.max[1] + margin;
                near_box
                    && (f.contains(c)
                        || (scene.segments.iter())
                            .any(|s| s.owner as usize == i && s.distance_to(c) <= margin))
            })
        };
        let mask = wall_mask(&map, &scene, &grid, margin);
        let mut walls = 0;
        for row in 0..grid.height {
            for col in 0..grid.width {
                let i = grid.index(col, row);
                let expected = OccupancyGrid::is_occupied_value(grid.cells[i])
                    && !every(grid.cell_center(col, row));
                assert_eq!(mask[i], expected, "cell ({col}, {row})");
                walls += usize::from(expected);
            }
        }
        assert!(
            walls > 1000 && walls < grid.cells.len() - 1000,
            "{walls} walls"
        );
    }

    #[test]
    fn segments_have_solid_on_the_left() {
        // A clockwise rectangle gets reversed.
        let mut poly = Polygon::rectangle([0.0, 0.0], [1.0, 1.0]);
        poly.exterior.reverse();
        let map = FootprintMap::new(vec![Footprint::new("a", "x", poly)]);
        let scene = Scene::from_footprints(&map).unwrap();
        assert_eq!(scene.segments.len(), 4);
        let outside = [2.0, 0.5];
        let facing = scene.segments.iter().filter(|s| s.faces(outside)).count();
        assert_eq!(
            facing, 1,
            "from the right, only the east edge faces the viewer"
        );
        assert!(scene.segments.iter().all(|s| !s.faces([0.5, 0.5])));
    }

    #[test]
    fn wall_block_becomes_four_merged_edges_facing_out() {
        let mut grid = OccupancyGrid::new_filled(10, 10, 0.1, [0.0, 0.0, 0.0], occupancy::FREE);
        for r in 2..5 {
            for c in 3..7 {
                let i = grid.index(c, r);
                grid.cells[i] = occupancy::OCCUPIED;
            }
        }
        let scene =
            Scene::with_walls(&FootprintMap::default(), &grid, WallOcclusion::default()).unwrap();
        assert_eq!(scene.segments.len(), 4);
        for s in &scene.segments {
            assert!(
                !s.faces([0.5, 0.35]),
                "inside the block nothing faces: {s:?}"
            );
        }
        assert_eq!(
            scene
                .segments
                .iter()
                .filter(|s| s.faces([0.5, 0.9]))
                .count(),
            1
        );
    }
}
