//! `vlgloc check-map DIR`: a summary of a loaded map directory plus warnings about things
//! that load fine but are probably mistakes (footprints off the grid, overlapping or tiny
//! footprints, no footprints at all, an expensive rig).

use crate::geometry::{Aabb, point_segment_distance};
use crate::limits::Limits;
use crate::map::footprints::{Footprint, FootprintMap, Polygon};
use crate::map::occupancy::OccupancyGrid;
use crate::map::{MapDir, RIG_FILE};
use crate::rig::Rig;
use serde::Serialize;
use std::fmt;

/// Footprints smaller than this are unlikely to be hit by any camera ray.
const TINY_AREA_M2: f64 = 0.01;
/// More rays per camera than this makes every hypothesis expensive to score.
const MAX_SENSIBLE_RAYS: usize = 1000;
/// Geometric slack for the overlap test, so that footprints sharing an edge (shelves
/// side by side) do not count as overlapping.
const TOUCH_TOLERANCE_M: f64 = 1e-6;
/// How far edge midpoints are moved into a polygon to get points strictly inside it.
const INWARD_NUDGE_M: f64 = 1e-4;
/// Footprint pairs with overlapping boxes examined for overlap at most; beyond, the check
/// stops and says so (a pile of 20,000 squares has 200 million pairs).
const MAX_OVERLAP_PAIRS: usize = 200_000;
/// Vertex–vertex work of the exact overlap tests at most (each pair costs about the
/// product of its vertex counts).
const MAX_OVERLAP_WORK: u64 = 100_000_000;

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GridSummary {
    pub width: usize,
    pub height: usize,
    pub resolution_m: f64,
    pub origin: [f64; 3],
    /// Known and not occupied (values 0..=49; in a trinary map exactly the 0 cells).
    pub free_cells: usize,
    /// Values 50..=100, the scan model's occupied cells.
    pub occupied_cells: usize,
    /// Values −1 (and anything outside 0..=100).
    pub unknown_cells: usize,
    pub extent: Aabb,
}

impl GridSummary {
    pub fn of(grid: &OccupancyGrid) -> GridSummary {
        let unknown = |v: i8| !(0..=100).contains(&v);
        let occupied_cells = grid.count(|v| !unknown(v) && OccupancyGrid::is_occupied_value(v));
        let unknown_cells = grid.count(unknown);
        GridSummary {
            width: grid.width,
            height: grid.height,
            resolution_m: grid.resolution_m,
            origin: grid.origin,
            free_cells: grid.cells.len() - occupied_cells - unknown_cells,
            occupied_cells,
            unknown_cells,
            extent: grid.extent(),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MapReport {
    pub name: String,
    pub grid: Option<GridSummary>,
    /// Distinct labels with their number of footprints, sorted by label.
    pub labels: Vec<(String, usize)>,
    pub footprints: usize,
    pub warnings: Vec<String>,
    pub rig: Rig,
    pub rig_from_file: bool,
}

pub fn check_map(map: &MapDir) -> MapReport {
    check_map_within(map, &Limits::default())
}

/// [`check_map`] listing at most `limits.max_warnings` warnings (then one line saying how
/// many more there are), in time O(n log n) in the footprints and vertices, plus a bounded
/// amount of exact overlap testing.
pub fn check_map_within(map: &MapDir, limits: &Limits) -> MapReport {
    let footprints = &map.footprints;
    let mut warnings = Vec::new();
    if footprints.is_empty() {
        warnings.push(
            "no footprints: this is a scan-only map, camera labels cannot help localization"
                .to_string(),
        );
    }
    if let Some(grid) = &map.occupancy {
        if grid.count(OccupancyGrid::is_free_value) == 0 {
            warnings.push(
                "the occupancy grid has no free cells, so there is nowhere to place hypotheses"
                    .into(),
            );
        }
        warnings.extend(validate_footprints_against_grid(footprints, grid));
    }
    for f in &footprints.footprints {
        if f.label.trim() != f.label {
            warnings.push(format!(
                "{}: the label has leading or trailing whitespace and will not match a recognized label",
                describe(f)
            ));
        }
        let area: f64 = f.polygons.iter().map(Polygon::area_m2).sum();
        if area < TINY_AREA_M2 {
            warnings.push(format!(
                "{} is tiny ({area:.4} m² < {TINY_AREA_M2} m²); camera rays will rarely hit it",
                describe(f)
            ));
        }
    }
    for c in &map.rig.cameras {
        if c.rays > MAX_SENSIBLE_RAYS {
            warnings.push(format!(
                "camera {:?} casts {} rays (more than {MAX_SENSIBLE_RAYS}); scoring hypotheses will be slow",
                c.name, c.rays
            ));
        }
    }
    // Half the list for the warnings so far, the rest for overlaps and their summary.
    let max = limits.max_warnings.max(2);
    cap_warnings(&mut warnings, max / 2);
    let room = max.saturating_sub(warnings.len() + 1).max(1);
    warnings.extend(overlap_warnings(footprints, room));
    cap_warnings(&mut warnings, max);
    MapReport {
        name: map.name(),
        grid: map.occupancy.as_ref().map(GridSummary::of),
        labels: footprints.label_counts().into_iter().collect(),
        footprints: footprints.footprints.len(),
        warnings,
        rig: map.rig.clone(),
        rig_from_file: map.rig_from_file,
    }
}

fn describe(f: &Footprint) -> String {
    format!("footprint {:?} (label {:?})", f.id, f.label)
}

/// Warnings for footprints lying partly or wholly outside the grid. The test runs in grid
/// coordinates, so it is exact for rotated grids too.
pub fn validate_footprints_against_grid(fp: &FootprintMap, grid: &OccupancyGrid) -> Vec<String> {
    let (w, h) = (grid.width as f64, grid.height as f64);
    let inside_grid = |p: &[f64; 2]| {
        let g = grid.world_to_grid(*p);
        (0.0..=w).contains(&g[0]) && (0.0..=h).contains(&g[1])
    };
    let corners = [[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]].map(|g| grid.grid_to_world(g));
    let extent = grid.extent();
    let mut warnings = Vec::new();
    for f in &fp.footprints {
        let exteriors = || f.polygons.iter().map(|p| &p.exterior);
        let (inside, total) = exteriors().flatten().fold((0, 0), |(inside, total), p| {
            (inside + usize::from(inside_grid(p)), total + 1)
        });
        if inside == total {
            continue;
        }
        let touches_grid = inside > 0
            || corners.iter().any(|&c| f.contains(c))
            || exteriors().any(|ring| {
                ring_edges(ring).any(|(a, b)| {
                    (0..4).any(|k| {
                        crate::map::ring::segments_intersect(a, b, corners[k], corners[(k + 1) % 4])
                    })
                })
            });
        let how = if touches_grid { "partly" } else { "wholly" };
        warnings.push(format!(
            "{} lies {how} outside the occupancy grid (x {} … {} m, y {} … {} m)",
            describe(f),
            extent.min[0],
            extent.max[0],
            extent.min[1],
            extent.max[1]
        ));
    }
    warnings
}

fn ring_edges(ring: &[[f64; 2]]) -> impl Iterator<Item = ([f64; 2], [f64; 2])> + '_ {
    (0..ring.len()).map(move |i| (ring[i], ring[(i + 1) % ring.len()]))
}

/// Keep the first `max - 1` warnings and say how many more there were.
pub fn cap_warnings(warnings: &mut Vec<String>, max: usize) {
    if warnings.len() > max {
        let more = warnings.len() - (max - 1);
        warnings.truncate(max - 1);
        warnings.push(format!("… and {more} more warnings"));
    }
}

/// "a overlaps b" for footprint pairs whose interiors intersect, at most `max` of them
/// listed, then one line with the count of the rest. Candidate pairs come from an R-tree of
/// the footprints' boxes; the exact tests stop after [`MAX_OVERLAP_PAIRS`] pairs or
/// [`MAX_OVERLAP_WORK`] work, and the last line says so.
fn overlap_warnings(fp: &FootprintMap, max: usize) -> Vec<String> {
    use rstar::primitives::{GeomWithData, Rectangle};
    use rstar::{AABB, RTree};
    let boxes: Vec<Aabb> = fp.footprints.iter().map(Footprint::aabb).collect();
    let vertices: Vec<u64> = fp
        .footprints
        .iter()
        .map(|f| {
            f.polygons
                .iter()
                .flat_map(|p| p.rings())
                .map(|r| r.len() as u64)
                .sum()
        })
        .collect();
    let tree = RTree::bulk_load(
        boxes
            .iter()
            .enumerate()
            .filter(|(_, b)| b.min[0] <= b.max[0] && b.min[1] <= b.max[1])
            .map(|(i, b)| GeomWithData::new(Rectangle::from_corners(b.min, b.max), i))
            .collect(),
    );
    let mut warnings = Vec::new();
    let (mut found, mut examined, mut work) = (0usize, 0usize, 0u64);
    let mut stopped = false;
    'all: for i in 0..fp.footprints.len() {
        let b = &boxes[i];
        if !(b.min[0] <= b.max[0] && b.min[1] <= b.max[1]) {
            continue;
        }
        let mut partners: Vec<usize> = tree
            .locate_in_envelope_intersecting(&AABB::from_corners(b.min, b.max))
            .map(|g| g.data)
            .filter(|&j| j > i)
            .collect();
        partners.sort_unstable();
        for j in partners {
            if !boxes_overlap(&boxes[i], &boxes[j]) {
                continue;
            }
            let cost = vertices[i] * vertices[j];
            if examined >= MAX_OVERLAP_PAIRS || work + cost > MAX_OVERLAP_WORK {
                stopped = true;
                break 'all;
            }
            examined += 1;
            work += cost;
            let (a, b) = (&fp.footprints[i], &fp.footprints[j]);
            if footprints_overlap(a, b) {
                found += 1;
                if found <= max {
                    warnings.push(format!("{} overlaps {}", describe(a), describe(b)));
                }
            }
        }
    }
    let more = found.saturating_sub(max);
    match (more, stopped) {
        (0, false) => {}
        (n, false) => warnings.push(format!("… and {n} more overlapping footprint pairs")),
        (n, true) => warnings.push(format!(
            "… and {}more overlapping footprint pairs: the overlap check stopped after examining {examined} pairs",
            if n > 0 { format!("at least {n} ") } else { String::new() }
        )),
    }
    warnings
}

/// Overlap by more than the touch tolerance on both axes.
fn boxes_overlap(a: &Aabb, b: &Aabb) -> bool {
    (0..2).all(|k| a.min[k].max(b.min[k]) + TOUCH_TOLERANCE_M < a.max[k].min(b.max[k]))
}

fn footprints_overlap(a: &Footprint, b: &Footprint) -> bool {
    a.polygons.iter().any(|pa| {
        b.polygons
            .iter()
            .any(|pb| boxes_overlap(&pa.aabb(), &pb.aabb()) && polygons_overlap(pa, pb))
    })
}

/// Whether the interiors of two polygons intersect: a vertex of one strictly inside the
/// other, edges crossing properly, or (for coincident polygons, where neither happens) a
/// point just inside an edge of one strictly inside the other.
fn polygons_overlap(a: &Polygon, b: &Polygon) -> bool {
    let vertices = |p: &Polygon| p.rings().flatten().copied().collect::<Vec<_>>();
    if vertices(a).into_iter().any(|v| strictly_inside(b, v))
        || vertices(b).into_iter().any(|v| strictly_inside(a, v))
    {
        return true;
    }
    let crossing = a.rings().any(|ra| {
        ring_edges(ra).any(|(p, q)| {
            b.rings()
                .any(|rb| ring_edges(rb).any(|(r, s)| edges_cross_properly(p, q, r, s)))
        })
    });
    crossing
        || inward_edge_points(a).any(|p| strictly_inside(b, p))
        || inward_edge_points(b).any(|p| strictly_inside(a, p))
}

fn strictly_inside(polygon: &Polygon, p: [f64; 2]) -> bool {
    polygon.contains(p)
        && polygon.rings().all(|ring| {
            ring_edges(ring).all(|(a, b)| point_segment_distance(p, a, b) > TOUCH_TOLERANCE_M)
        })
}

/// Edge midpoints moved a little to the polygon's inner side of each edge.
fn inward_edge_points(polygon: &Polygon) -> impl Iterator<Item = [f64; 2]> + '_ {
    polygon
        .rings()
        .flat_map(|ring| ring_edges(ring))
        .filter_map(|(a, b)| {
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let length = dx.hypot(dy);
            if length <= 2.0 * INWARD_NUDGE_M {
                return None;
            }
            let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
            let normal = [-dy / length * INWARD_NUDGE_M, dx / length * INWARD_NUDGE_M];
            [
                [mid[0] + normal[0], mid[1] + normal[1]],
                [mid[0] - normal[0], mid[1] - normal[1]],
            ]
            .into_iter()
            .find(|&p| strictly_inside(polygon, p))
        })
}

/// Segments `pq` and `rs` cross with each endpoint clearly on its side of the other line.
fn edges_cross_properly(p: [f64; 2], q: [f64; 2], r: [f64; 2], s: [f64; 2]) -> bool {
    let side = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        let length = (b[0] - a[0]).hypot(b[1] - a[1]);
        if length == 0.0 {
            return 0.0;
        }
        let d = ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])) / length;
        if d.abs() <= TOUCH_TOLERANCE_M {
            0.0
        } else {
            d.signum()
        }
    };
    side(p, q, r) * side(p, q, s) < 0.0 && side(r, s, p) * side(r, s, q) < 0.0
}

impl fmt::Display for MapReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "map {:?}", self.name)?;
        match &self.grid {
            Some(g) => {
                writeln!(
                    f,
                    "  occupancy grid: {} × {} cells of {} m, origin ({}, {}, {} rad)",
                    g.width, g.height, g.resolution_m, g.origin[0], g.origin[1], g.origin[2]
                )?;
                writeln!(
                    f,
                    "    extent x {} … {} m, y {} … {} m",
                    g.extent.min[0], g.extent.max[0], g.extent.min[1], g.extent.max[1]
                )?;
                writeln!(
                    f,
                    "    cells: {} free, {} occupied, {} unknown",
                    g.free_cells, g.occupied_cells, g.unknown_cells
                )?;
            }
            None => writeln!(f, "  occupancy grid: none (no map.yaml)")?,
        }
        writeln!(
            f,
            "  footprints: {} with {} distinct labels",
            self.footprints,
            self.labels.len()
        )?;
        let label_width = self
            .labels
            .iter()
            .map(|(l, _)| l.chars().count() + 2)
            .max()
            .unwrap_or(0);
        for (label, count) in &self.labels {
            writeln!(f, "    {:<label_width$}  × {count}", format!("{label:?}"))?;
        }
        let source = if self.rig_from_file {
            RIG_FILE
        } else {
            "default, no rig.json"
        };
        writeln!(
            f,
            "  rig ({source}): {} cameras, {} rays in total",
            self.rig.cameras.len(),
            self.rig.total_rays()
        )?;
        for c in &self.rig.cameras {
            writeln!(
                f,
                "    {:?}: yaw {}°, hfov {}°, {} rays, range {} m, offset ({}, {}) m",
                c.name, c.yaw_deg, c.hfov_deg, c.rays, c.max_range_m, c.offset_m[0], c.offset_m[1]
            )?;
        }
        if self.warnings.is_empty() {
            writeln!(f, "  warnings: none")
        } else {
            writeln!(f, "  warnings ({}):", self.warnings.len())?;
            for w in &self.warnings {
                writeln!(f, "    - {w}")?;
            }
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::occupancy::FREE;

    fn square(id: &str, label: &str, min: [f64; 2], side: f64) -> Footprint {
        Footprint::new(
            id,
            label,
            Polygon::rectangle(min, [min[0] + side, min[1] + side]),
        )
    }

    fn map_dir(footprints: Vec<Footprint>, grid: Option<OccupancyGrid>) -> MapDir {
        MapDir {
            dir: "maps/test".into(),
            occupancy: grid,
            footprints: FootprintMap::new(footprints),
            rig: Rig::default(),
            rig_from_file: false,
        }
    }

    #[test]
    fn footprints_off_the_grid_are_reported() {
        // 10 × 10 m grid from (0, 0).
        let grid = OccupancyGrid::new_filled(100, 100, 0.1, [0.0, 0.0, 0.0], FREE);
        let fp = FootprintMap::new(vec![
            square("in", "a", [1.0, 1.0], 1.0),
            square("edge", "a", [9.5, 1.0], 1.0),
            square("out", "b", [20.0, 20.0], 1.0),
            square("cover", "c", [-1.0, -1.0], 12.0),
        ]);
        let w = validate_footprints_against_grid(&fp, &grid);
        assert_eq!(w.len(), 3, "{w:?}");
        assert!(w[0].contains(r#""edge""#) && w[0].contains("partly"));
        assert!(w[1].contains(r#""out" (label "b")"#) && w[1].contains("wholly"));
        assert!(w[2].contains(r#""cover""#) && w[2].contains("partly"));
    }

    #[test]
    fn overlap_but_not_touching() {
        let cross_a = Footprint::new("h", "x", Polygon::rectangle([0.0, 1.0], [3.0, 2.0]));
        let cross_b = Footprint::new("v", "x", Polygon::rectangle([1.0, 0.0], [2.0, 3.0]));
        let touching = square("t", "y", [3.0, 1.0], 1.0);
        let duplicate = square("d1", "z", [10.0, 10.0], 1.0);
        let duplicate2 = square("d2", "z", [10.0, 10.0], 1.0);
        let w = overlap_warnings(
            &FootprintMap::new(vec![cross_a, cross_b, touching, duplicate, duplicate2]),
            100,
        );
        assert_eq!(w.len(), 2, "{w:?}");
        assert!(w[0].contains(r#""h""#) && w[0].contains(r#""v""#));
        assert!(w[1].contains(r#""d1""#) && w[1].contains(r#""d2""#));
    }

    #[test]
    fn report_warns_and_displays() {
        let grid = OccupancyGrid::new_filled(20, 10, 0.5, [0.0, 0.0, 0.0], FREE);
        let report = check_map(&map_dir(
            vec![square("s", "snack", [1.0, 1.0], 0.05)],
            Some(grid),
        ));
        assert_eq!(report.labels, vec![("snack".to_string(), 1)]);
        assert!(
            report.warnings.iter().any(|w| w.contains("tiny")),
            "{:?}",
            report.warnings
        );
        let grid = report.grid.as_ref().unwrap();
        assert_eq!(
            (grid.free_cells, grid.occupied_cells, grid.unknown_cells),
            (200, 0, 0)
        );
        let text = report.to_string();
        assert!(
            text.contains("20 × 10 cells") && text.contains(r#""snack""#) && text.contains("tiny"),
            "{text}"
        );

        let report = check_map(&map_dir(
            vec![],
            Some(OccupancyGrid::new_filled(2, 2, 1.0, [0.0; 3], FREE)),
        ));
        assert!(report.warnings.iter().any(|w| w.contains("scan-only")));
        assert!(serde_json::to_value(&report).unwrap()["grid"]["extent"]["max"][0] == 2.0);
    }
}
