//! The ground truth of a simulated world: walls and objects, each object a set of solid
//! parts, some labeled, and what the LiDAR and the cameras can see of them.

use super::catalog::Env;
use super::rasterize::rasterize;
use super::shapes::{rect, round};
use serde::{Deserialize, Serialize};
use vlgloc_core::geometry::{Aabb, Pose2};
use vlgloc_core::map::{Footprint, FootprintMap, OccupancyGrid, Polygon};

/// A solid convex or simple polygon (counter-clockwise ring, not closed), optionally labeled.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Part {
    /// `None` for unlabeled clutter: it occludes and is in the occupancy grid, but is never
    /// annotated or recognized.
    pub label: Option<String>,
    pub ring: Vec<[f64; 2]>,
    /// What a 2-D LiDAR mounted low sees of it: the whole outline, or only its legs (tables,
    /// chairs, desks: a leg at each corner, a pedestal for round tops).
    #[serde(default, skip_serializing_if = "is_solid")]
    pub lidar: LidarProfile,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LidarProfile {
    #[default]
    Solid,
    Legs,
}

fn is_solid(p: &LidarProfile) -> bool {
    *p == LidarProfile::Solid
}

/// Edge of a square leg, metres.
pub const LEG_M: f64 = 0.05;

/// The legs of a part: a square leg inset at each corner of a 4-vertex outline, else a
/// pedestal at the centroid.
pub fn legs(ring: &[[f64; 2]]) -> Vec<Vec<[f64; 2]>> {
    let n = ring.len() as f64;
    let c = [
        ring.iter().map(|p| p[0]).sum::<f64>() / n,
        ring.iter().map(|p| p[1]).sum::<f64>() / n,
    ];
    if ring.len() != 4 {
        return vec![round(c, 0.1, 8)];
    }
    ring.iter()
        .map(|p| {
            let (dx, dy) = (c[0] - p[0], c[1] - p[1]);
            let d = dx.hypot(dy).max(1e-9);
            let inset = (0.06 / d).min(0.4);
            let q = [p[0] + dx * inset, p[1] + dy * inset];
            rect(
                [q[0] - LEG_M / 2.0, q[1] - LEG_M / 2.0],
                [q[0] + LEG_M / 2.0, q[1] + LEG_M / 2.0],
            )
        })
        .collect()
}

/// One physical object: its parts share one annotation error.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldObject {
    pub id: String,
    /// What it is (`column`, `gondola`, `chair`, …).
    pub kind: String,
    /// Whether its true outline is a rectangle (annotators reproduce those well).
    pub rectangular: bool,
    pub parts: Vec<Part>,
}

/// The ground truth of a simulated world.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrueWorld {
    pub env: Env,
    pub layout_seed: u64,
    /// The floor: free space is the floor minus every solid.
    pub floor: Aabb,
    /// Wall rectangles (outer walls lie outside the floor, interior walls on it).
    pub walls: Vec<Vec<[f64; 2]>>,
    pub objects: Vec<WorldObject>,
}

impl TrueWorld {
    /// Every solid as a footprint (walls labeled `wall`, clutter `clutter:<kind>`), for ray
    /// casting against the true geometry. Part `k` of the result is [`TrueWorld::solids`]`[k]`.
    pub fn solid_footprints(&self) -> FootprintMap {
        FootprintMap::new(
            self.solids()
                .into_iter()
                .enumerate()
                .map(|(i, s)| Footprint::new(format!("solid-{i}"), s.label, ring_polygon(s.ring)))
                .collect(),
        )
    }

    /// What the LiDAR sees: walls, solid parts, and the legs of legged parts.
    pub fn lidar_solids(&self) -> Vec<Vec<[f64; 2]>> {
        let mut out = self.walls.clone();
        for o in &self.objects {
            for p in &o.parts {
                match p.lidar {
                    LidarProfile::Solid => out.push(p.ring.clone()),
                    LidarProfile::Legs => out.extend(legs(&p.ring)),
                }
            }
        }
        out
    }

    /// Walls then object parts, with the label a recognizer could report (`None` for walls
    /// and clutter). Cameras see every part whole.
    pub fn solids(&self) -> Vec<Solid> {
        let mut out: Vec<Solid> = self
            .walls
            .iter()
            .map(|w| Solid {
                label: "wall".into(),
                recognizable: None,
                ring: w.clone(),
            })
            .collect();
        for o in &self.objects {
            for p in &o.parts {
                out.push(Solid {
                    label: p
                        .label
                        .clone()
                        .unwrap_or_else(|| format!("clutter:{}", o.kind)),
                    recognizable: p.label.clone(),
                    ring: p.ring.clone(),
                });
            }
        }
        out
    }

    /// The true labeled regions as a footprint map (for inspection; never given to the
    /// localizer).
    pub fn true_footprints(&self) -> FootprintMap {
        let mut fps = vec![];
        for o in &self.objects {
            for (k, p) in o.parts.iter().enumerate() {
                if let Some(l) = &p.label {
                    fps.push(Footprint::new(
                        part_id(o, k),
                        l.clone(),
                        ring_polygon(p.ring.clone()),
                    ));
                }
            }
        }
        FootprintMap::new(fps)
    }

    /// Distinct true labels, sorted.
    pub fn labels(&self) -> Vec<String> {
        let mut l: Vec<String> = self
            .objects
            .iter()
            .flat_map(|o| o.parts.iter().filter_map(|p| p.label.clone()))
            .collect();
        l.sort();
        l.dedup();
        l
    }

    /// Floor area minus solids, approximately (by the 5 cm raster).
    pub fn free_area_m2(&self) -> f64 {
        let g = rasterize(self, 0.05);
        g.count(OccupancyGrid::is_free_value) as f64 * 0.0025
    }
}

/// A solid of the true world.
#[derive(Clone, Debug, PartialEq)]
pub struct Solid {
    /// A name for the footprint built from it.
    pub label: String,
    /// The label a recognizer reports when it sees it (`None`: walls, clutter).
    pub recognizable: Option<String>,
    pub ring: Vec<[f64; 2]>,
}

pub(super) fn part_id(o: &WorldObject, k: usize) -> String {
    if o.parts.len() == 1 {
        o.id.clone()
    } else {
        format!("{}-{k}", o.id)
    }
}

pub(super) fn ring_polygon(ring: Vec<[f64; 2]>) -> Polygon {
    Polygon {
        exterior: ring,
        holes: vec![],
    }
}

pub(super) fn object(id: String, kind: &str, rectangular: bool, parts: Vec<Part>) -> WorldObject {
    WorldObject {
        id,
        kind: kind.into(),
        rectangular,
        parts,
    }
}

pub(super) fn labeled(label: &str, ring: Vec<[f64; 2]>) -> Part {
    Part {
        label: Some(label.into()),
        ring,
        lidar: LidarProfile::Solid,
    }
}

/// A pose inside the floor, for sanity checks of generated trajectories.
pub fn on_floor(world: &TrueWorld, p: &Pose2) -> bool {
    world.floor.contains([p.x, p.y])
}
