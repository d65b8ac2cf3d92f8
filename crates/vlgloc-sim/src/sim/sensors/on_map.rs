//! Sensors simulated on the map itself, as the localizer models them: the LiDAR cast on
//! the occupancy grid, and a perfect recognizer that reports the simulated labels L̄_i(x)
//! of the footprints. The demo store's sample frames and the tests use them; the evaluation
//! worlds use [`super::true_geometry`] instead.

use super::lidar::{LidarConfig, scan_from_ranges};
use rand::Rng;
use vlgloc_core::geometry::Pose2;
use vlgloc_core::map::grid::cast_grid_ray;
use vlgloc_core::map::{LabelTable, OccupancyGrid};
use vlgloc_core::observation::{Detections, Extent, Scan};
use vlgloc_core::visibility::{HitCode, RigRays, Visibility, simulated_labels};

/// Simulate one scan of a laser at the robot's centre (`pose: None` in the scan) at `pose`.
///
/// Beam `i` looks at robot-frame angle `−fov/2 + i·fov/beams` (for 360°: −π, …, π − 1°).
/// Each beam is cast on the grid with [`cast_grid_ray`], gets additive Gaussian noise, and
/// is `None` ("no return") when it drops out, hits nothing within range, or its noisy range
/// falls outside `[range_min, range_max)`. Every beam draws the same number of random
/// values, so a seed always gives the same noise per beam. Ranges are rounded to 0.1 mm.
pub fn simulate_scan(
    grid: &OccupancyGrid,
    pose: Pose2,
    cfg: &LidarConfig,
    rng: &mut impl Rng,
) -> Scan {
    scan_from_ranges(pose, cfg, rng, |angle| {
        cast_grid_ray(grid, [pose.x, pose.y], angle, cfg.range_max_m)
    })
}

/// A perfect recognizer: per camera, the names of the labels its rays hit from `pose`
/// (L̄_i(x), distinct and sorted by label), in rig order.
pub fn simulate_detections(
    vis: &dyn Visibility,
    rays: &RigRays,
    labels: &LabelTable,
    pose: Pose2,
) -> Detections {
    Detections {
        extents: vec![],
        cameras: simulated_labels(vis, rays, labels, pose)
            .into_iter()
            .map(|ids| {
                ids.into_iter()
                    .map(|id| labels.name(id).to_string())
                    .collect()
            })
            .collect(),
    }
}

/// A perfect recognizer that also says where each label is: the labels of
/// [`simulate_detections`] (so S is unchanged), each with one extent per run of consecutive
/// rays, among `rays_per_camera` rays across the camera's field of view
/// ([`vlgloc_core::likelihood::extent::extent_rays`]), that hit footprints of that label; a run
/// spans from its first to its last ray, widened by half a ray spacing on each side. A label
/// hit by the rig's rays but by none of the dense ones is reported without an extent.
pub fn simulate_detections_with_extents(
    vis: &dyn Visibility,
    rays: &RigRays,
    labels: &LabelTable,
    pose: Pose2,
    rays_per_camera: usize,
) -> vlgloc_core::Result<Detections> {
    let plain = simulate_detections(vis, rays, labels, pose);
    let dense = vlgloc_core::likelihood::extent::extent_rays(rays, rays_per_camera)?;
    let mut hits: Vec<HitCode> = vec![0; dense.total_rays()];
    vis.rig_hits(&dense, pose.into(), &mut hits);
    let mut out = Detections::default();
    let mut first = 0;
    for (i, (names, cam)) in plain.cameras.iter().zip(&dense.cameras).enumerate() {
        let m = cam.yaws_rad.len();
        let cam_hits = &hits[first..first + m];
        first += m;
        // Ray k looks at image position 1 − k/(m − 1): ray 0 at the right edge.
        let u = |k: f64| (1.0 - k / (m - 1) as f64).clamp(0.0, 1.0);
        let label_at = |k: usize| {
            vlgloc_core::visibility::RayHit::from_code(cam_hits[k])
                .footprint()
                .map(|f| labels.name(labels.label_of(f)))
        };
        for name in names {
            let mut found = false;
            let mut k = 0;
            while k < m {
                if label_at(k) != Some(name.as_str()) {
                    k += 1;
                    continue;
                }
                let start = k;
                while k + 1 < m && label_at(k + 1) == Some(name.as_str()) {
                    k += 1;
                }
                let extent = Extent::new(u(k as f64 + 0.5), u(start as f64 - 0.5))
                    .map_err(vlgloc_core::Error::invalid)?;
                out.push(i, name.clone(), Some(extent));
                found = true;
                k += 1;
            }
            if !found {
                out.push(i, name.clone(), None);
            }
        }
        if names.is_empty() {
            out.cameras.resize(out.cameras.len().max(i + 1), vec![]);
        }
    }
    if out.has_extents() {
        out.extents.resize(out.cameras.len(), vec![]);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn scan_fields_follow_laser_scan_conventions() {
        let g = OccupancyGrid::test_room();
        let cfg = LidarConfig::default();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let s = simulate_scan(
            &g,
            Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2),
            &cfg,
            &mut rng,
        );
        s.validate("sim").unwrap();
        assert_eq!(s.ranges.len(), 360);
        assert!((s.angle_min + std::f64::consts::PI).abs() < 1e-12);
        assert!((s.angle_increment - 1f64.to_radians()).abs() < 1e-12);
        assert_eq!(s.pose, None);
        // Beam 180 looks along the heading (+y): the north wall is 0.9 m away.
        let r = s.ranges[180].unwrap();
        assert!((r - 0.9).abs() < 0.05, "{r}");
        let mut rng2 = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        assert_eq!(
            s,
            simulate_scan(
                &g,
                Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2),
                &cfg,
                &mut rng2
            )
        );
    }
}
