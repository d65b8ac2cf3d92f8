//! Sensors simulated on the *true* geometry of an evaluation world (never on the map the
//! localizer gets):
//!
//! - [`TrueSensors::scan`]: a 2-D LiDAR cast exactly on the true walls and objects
//!   (Gaussian range noise, dropouts, range limits; [`LidarConfig`]);
//! - [`TrueSensors::visible`]: which labeled objects each camera can see. This is a
//!   higher-fidelity model than the localizer's (10 rays per camera against the annotated
//!   footprints, no walls): `rays_per_degree` dense rays, occlusion by every solid (walls and
//!   unlabeled clutter included), a minimum apparent angular size, and a detection
//!   probability falling linearly with range from `p_near` (up to `near_m`) to `p_far`
//!   (at the camera's max range) ([`RecognitionModel`]);
//! - [`place_people`]: unmapped people around the robot who block both.
//!
//! [`TrueSensors::detected`] also says where in each image an object is (its extent, from
//! the dense rays that see it). What the recognizer then reports is
//! [`super::recognizer::PerceptionModel::apply`] (labels) and
//! [`super::recognizer::PerceptionModel::apply_with_extents`] (labels and extents).

use super::lidar::{LidarConfig, scan_from_ranges};
use crate::sim::world::TrueWorld;
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use vlgloc_core::geometry::Pose2;
use vlgloc_core::observation::{Extent, Scan};
use vlgloc_core::rig::Rig;
use vlgloc_core::visibility::exact::ExactVisibility;
use vlgloc_core::visibility::scene::Scene;
use vlgloc_core::{Error, Result};

/// The camera visibility model of the simulator.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecognitionModel {
    pub rays_per_degree: f64,
    /// Objects narrower than this in the image are never recognized, degrees.
    pub min_apparent_deg: f64,
    pub p_near: f64,
    pub near_m: f64,
    /// Detection probability at the camera's max range.
    pub p_far: f64,
}

impl Default for RecognitionModel {
    fn default() -> Self {
        RecognitionModel {
            rays_per_degree: 2.0,
            min_apparent_deg: 3.0,
            p_near: 0.95,
            near_m: 3.0,
            p_far: 0.4,
        }
    }
}

impl RecognitionModel {
    pub fn validate(&self) -> Result<()> {
        let ok = self.rays_per_degree > 0.0
            && self.rays_per_degree <= 20.0
            && self.min_apparent_deg >= 0.0
            && (0.0..=1.0).contains(&self.p_near)
            && (0.0..=1.0).contains(&self.p_far)
            && self.near_m >= 0.0;
        ok.then_some(())
            .ok_or_else(|| Error::invalid(format!("recognition model out of range: {self:?}")))
    }

    /// Detection probability of an object whose nearest visible point is `range_m` away.
    pub fn p_detect(&self, range_m: f64, max_range_m: f64) -> f64 {
        if range_m <= self.near_m {
            return self.p_near;
        }
        let span = (max_range_m - self.near_m).max(1e-9);
        let t = ((range_m - self.near_m) / span).clamp(0.0, 1.0);
        self.p_near + t * (self.p_far - self.p_near)
    }
}

/// Exact sensors on a true world.
pub struct TrueSensors {
    vis: ExactVisibility,
    /// What the LiDAR sees (legged furniture as legs).
    lidar: ExactVisibility,
    /// Per solid: the label a camera recognizes, if any.
    recognizable: Vec<Option<String>>,
}

/// What one camera sees of one object.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeenObject {
    pub label: String,
    pub apparent_deg: f64,
    pub range_m: f64,
    /// Where in the image it is: from the first to the last dense ray that sees it, each
    /// widened by half a ray spacing (0 = the image's left edge).
    pub extent: Extent,
}

impl TrueSensors {
    pub fn new(world: &TrueWorld) -> Result<TrueSensors> {
        let solids = world.solids();
        let scene = Scene::from_footprints(&world.solid_footprints())?;
        let lidar = vlgloc_core::map::FootprintMap::new(
            world
                .lidar_solids()
                .into_iter()
                .enumerate()
                .map(|(i, ring)| {
                    vlgloc_core::map::Footprint::new(
                        format!("lidar-{i}"),
                        "solid",
                        vlgloc_core::map::Polygon {
                            exterior: ring,
                            holes: vec![],
                        },
                    )
                })
                .collect(),
        );
        Ok(TrueSensors {
            vis: ExactVisibility::new(&scene),
            lidar: ExactVisibility::new(&Scene::from_footprints(&lidar)?),
            recognizable: solids.into_iter().map(|s| s.recognizable).collect(),
        })
    }

    /// Range along map yaw `angle` from `origin` to the first true solid the LiDAR sees.
    pub fn range(&self, origin: [f64; 2], angle: f64, max_range_m: f64) -> Option<f64> {
        let r = self.lidar.cast(
            [origin[0] as f32, origin[1] as f32],
            angle as f32,
            max_range_m as f32,
        );
        (r.hit != vlgloc_core::visibility::HIT_NONE).then_some(r.distance_m as f64)
    }

    /// A LiDAR scan at `pose` (laser at the robot centre), like
    /// [`super::on_map::simulate_scan`] but on the true geometry.
    pub fn scan(&self, pose: Pose2, cfg: &LidarConfig, rng: &mut impl Rng) -> Scan {
        self.scan_among(pose, cfg, &[], rng)
    }

    /// [`TrueSensors::scan`] with unmapped round obstacles (people: centre, radius) in the way.
    pub fn scan_among(
        &self,
        pose: Pose2,
        cfg: &LidarConfig,
        people: &[([f64; 2], f64)],
        rng: &mut impl Rng,
    ) -> Scan {
        scan_from_ranges(pose, cfg, rng, |angle| {
            let static_hit = self.range([pose.x, pose.y], angle, cfg.range_max_m);
            match (
                static_hit,
                first_circle_hit([pose.x, pose.y], angle, people),
            ) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b.filter(|&b| b < cfg.range_max_m)),
            }
        })
    }

    /// Per camera, the labeled objects in view that are large enough, with their apparent
    /// size and range (before the detection probability is applied), sorted by label.
    pub fn in_view(
        &self,
        rig: &Rig,
        pose: Pose2,
        model: &RecognitionModel,
    ) -> Vec<Vec<SeenObject>> {
        self.in_view_among(rig, pose, model, &[])
    }

    /// [`TrueSensors::in_view`] with people blocking the view.
    pub fn in_view_among(
        &self,
        rig: &Rig,
        pose: Pose2,
        model: &RecognitionModel,
        people: &[([f64; 2], f64)],
    ) -> Vec<Vec<SeenObject>> {
        rig.cameras
            .iter()
            .map(|cam| {
                let origin = cam.position(&pose);
                let rays = ((cam.hfov_deg * model.rays_per_degree).round() as usize).max(2);
                let step_deg = cam.hfov_deg / (rays - 1) as f64;
                // Per solid: rays that see it, nearest range, first and last ray index.
                let mut seen: BTreeMap<usize, (usize, f64, usize, usize)> = BTreeMap::new();
                for k in 0..rays {
                    let yaw = pose.theta
                        + (cam.yaw_deg - cam.hfov_deg / 2.0 + k as f64 * step_deg).to_radians();
                    let r = self.vis.cast(
                        [origin[0] as f32, origin[1] as f32],
                        yaw as f32,
                        cam.max_range_m as f32,
                    );
                    if r.hit == vlgloc_core::visibility::HIT_NONE {
                        continue;
                    }
                    if first_circle_hit(origin, yaw, people)
                        .is_some_and(|d| d < r.distance_m as f64)
                    {
                        continue;
                    }
                    let e = seen
                        .entry(r.hit as usize)
                        .or_insert((0, f64::INFINITY, k, k));
                    e.0 += 1;
                    e.1 = e.1.min(r.distance_m as f64);
                    e.3 = k;
                }
                // Ray k looks at image position 1 − k/(rays − 1) (ray 0 at the right edge).
                let u = |k: f64| (1.0 - k / (rays - 1) as f64).clamp(0.0, 1.0);
                let mut out: Vec<SeenObject> = seen
                    .into_iter()
                    .filter_map(|(solid, (n, range, first, last))| {
                        let label = self.recognizable.get(solid)?.clone()?;
                        let apparent_deg = n as f64 * step_deg;
                        (apparent_deg >= model.min_apparent_deg).then_some(SeenObject {
                            label,
                            apparent_deg,
                            range_m: range,
                            extent: Extent {
                                u0: u(last as f64 + 0.5),
                                u1: u(first as f64 - 0.5),
                            },
                        })
                    })
                    .collect();
                out.sort_by(|a, b| a.label.cmp(&b.label).then(a.range_m.total_cmp(&b.range_m)));
                out
            })
            .collect()
    }

    /// Per camera, the distinct labels recognized (each object in view detected with
    /// [`RecognitionModel::p_detect`]), sorted. Draws one value per object in view.
    pub fn visible(
        &self,
        rig: &Rig,
        pose: Pose2,
        model: &RecognitionModel,
        people: &[([f64; 2], f64)],
        rng: &mut impl Rng,
    ) -> Vec<Vec<String>> {
        labels_of(&self.detected(rig, pose, model, people, rng))
    }

    /// Per camera, the objects in view that are detected ([`RecognitionModel::p_detect`]),
    /// sorted by label: what [`TrueSensors::visible`] reports, with each object's extent.
    /// Draws exactly what `visible` draws.
    pub fn detected(
        &self,
        rig: &Rig,
        pose: Pose2,
        model: &RecognitionModel,
        people: &[([f64; 2], f64)],
        rng: &mut impl Rng,
    ) -> Vec<Vec<SeenObject>> {
        self.in_view_among(rig, pose, model, people)
            .into_iter()
            .zip(&rig.cameras)
            .map(|(objs, cam)| {
                objs.into_iter()
                    .filter(|o| rng.random::<f64>() < model.p_detect(o.range_m, cam.max_range_m))
                    .collect()
            })
            .collect()
    }
}

/// The distinct labels of each camera's detected objects, sorted.
pub fn labels_of(detected: &[Vec<SeenObject>]) -> Vec<Vec<String>> {
    detected
        .iter()
        .map(|objs| {
            let mut labels: Vec<String> = objs.iter().map(|o| o.label.clone()).collect();
            labels.dedup();
            labels
        })
        .collect()
}

/// Distance along map yaw `angle` from `origin` to the nearest circle (centre, radius) the
/// ray enters, if any.
pub fn first_circle_hit(origin: [f64; 2], angle: f64, circles: &[([f64; 2], f64)]) -> Option<f64> {
    let d = [angle.cos(), angle.sin()];
    circles
        .iter()
        .filter_map(|(c, r)| {
            let o = [origin[0] - c[0], origin[1] - c[1]];
            let b = o[0] * d[0] + o[1] * d[1];
            let disc = b * b - (o[0] * o[0] + o[1] * o[1] - r * r);
            if disc < 0.0 {
                return None;
            }
            let t = -b - disc.sqrt();
            (t > 0.0).then_some(t)
        })
        .min_by(f64::total_cmp)
}

/// People standing around the robot: each of `count` people is placed uniformly within
/// `radius_m` of `pose` on a free cell of `grid` (full geometry), at least 0.6 m from the
/// robot; radius 0.22 m. Draws the same number of values whatever is rejected.
pub fn place_people(
    grid: &vlgloc_core::map::OccupancyGrid,
    pose: Pose2,
    count: usize,
    radius_m: f64,
    rng: &mut impl Rng,
) -> Vec<([f64; 2], f64)> {
    const R: f64 = 0.22;
    let mut out: Vec<([f64; 2], f64)> = vec![];
    for _ in 0..count {
        let mut chosen = None;
        for _ in 0..20 {
            let (u, a): (f64, f64) = (rng.random(), rng.random());
            let r = 0.6 + (radius_m - 0.6).max(0.0) * u.sqrt();
            let a = a * std::f64::consts::TAU;
            let p = [pose.x + r * a.cos(), pose.y + r * a.sin()];
            let free_around = [[0.0, 0.0], [R, 0.0], [-R, 0.0], [0.0, R], [0.0, -R]]
                .iter()
                .all(|o| {
                    grid.world_to_cell([p[0] + o[0], p[1] + o[1]])
                        .and_then(|(c, rr)| grid.get(c as i64, rr as i64))
                        .is_some_and(vlgloc_core::map::OccupancyGrid::is_free_value)
                });
            let apart = out
                .iter()
                .all(|(q, _)| (q[0] - p[0]).hypot(q[1] - p[1]) > 2.0 * R + 0.1);
            if chosen.is_none() && free_around && apart {
                chosen = Some(p);
            }
        }
        if let Some(p) = chosen {
            out.push((p, R));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::world::{Env, generate};

    #[test]
    fn walls_occlude_and_small_things_are_not_seen() {
        let w = generate(Env::Tiny);
        let s = TrueSensors::new(&w).unwrap();
        let rig = Rig::default();
        // In the middle of the room facing +y: box `c` ahead at the north wall.
        let seen = s.in_view(
            &rig,
            Pose2::new(3.0, 1.0, 0.0),
            &RecognitionModel::default(),
        );
        assert!(seen[0].iter().any(|o| o.label == "d") || seen[0].iter().any(|o| o.label == "b"));
        // The scan hits the east wall 3 m away.
        let r = s.range([3.0, 2.8], 0.0, 20.0).unwrap();
        assert!((r - 3.0).abs() < 1e-4, "{r}");
        let huge = RecognitionModel {
            min_apparent_deg: 200.0,
            ..Default::default()
        };
        assert!(
            s.in_view(&rig, Pose2::new(3.0, 1.0, 0.0), &huge)
                .iter()
                .all(|c| c.is_empty())
        );
    }
}
