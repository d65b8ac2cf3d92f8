//! Extent likelihood: *where* in the image each label was seen, not only whether.
//!
//! A detection may carry a horizontal extent `[u0, u1]` (0 = the image's left edge, the
//! counter-clockwise end of the field of view; [`crate::observation::Extent`]). Camera i at
//! yaw φ_i with field of view h sees image position u along the bearing
//! φ_i + h/2 − u·h (robot frame), so an extent is an interval of bearings. Extent scoring
//! casts M rays per camera across the field of view (ray k of M at image position
//! u_k = 1 − k/(M − 1), the rig's own ray formula; M defaults to the rig's rays) and asks of
//! each ray whether the label it hits agrees with the extents reported
//! ([`ray_agreement`], with a tolerance τ in degrees for imprecise extents):
//!
//! - **+1** when it hits label l and u_k lies inside one of l's extents shrunk by τ on both
//!   sides (the camera said l is there);
//! - **−1** when it hits label l, every report of l by this camera carried an extent, and
//!   u_k lies outside all of them grown by τ (the camera said l is elsewhere);
//! - **0** otherwise: walls and nothing, labels the camera did not report or reported
//!   without an extent, and rays within τ of an extent's edge.
//!
//! The extent score E(x) = Σ_i Σ_k v_ik(x) ([`extent_score`]) is added to the paper's
//! consistency score S(x) ([`super::vision::consistency_score`]) with weight 1/D: D agreeing
//! rays are worth one label. To keep the hot loops in integers the combined score is
//! T(x) = D·S(x) + E(x) + C ([`fused_score`]), C the number of extent rays (so T ≥ 0), and
//! the vision likelihood is σ((α/D)(T − μ_T)) = σ(α(S + E/D − μ)) ([`fused_alpha`]). With no
//! extents in the detections (or [`ExtentParams::enabled`] off) nothing of this runs and the
//! scores are the paper's, bit for bit.

use super::vision::ObservationMasks;
use crate::geometry::Pose2f;
use crate::map::LabelTable;
use crate::observation::{LabelExtents, ResolvedDetections};
use crate::visibility::{
    CameraRays, HitCode, MarkValueCounter, RayValueCounter, RigRays, Visibility,
};
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// τ, degrees: rays within τ of an extent's edge say nothing.
pub const DEFAULT_TOLERANCE_DEG: f64 = 4.0;
/// D: agreeing rays worth one label of S.
pub const DEFAULT_RAYS_PER_LABEL: u16 = 4;
/// M: extent rays per camera; 0 means the rig's own rays.
pub const DEFAULT_RAYS_PER_CAMERA: usize = 0;

/// The extent likelihood's parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExtentParams {
    /// Use the extents the detections carry; `false` scores the paper's label sets only.
    pub enabled: bool,
    /// τ, degrees: the tolerance for imprecise extents (rays within τ of an extent's edge
    /// are neither rewarded nor penalised).
    pub tolerance_deg: f64,
    /// M, rays per camera for extent scoring across its field of view; 0: the rig's rays.
    pub rays_per_camera: usize,
    /// D: how many agreeing rays are worth one label of S (the weight of E is 1/D).
    pub rays_per_label: u16,
}

impl Default for ExtentParams {
    fn default() -> Self {
        ExtentParams {
            enabled: true,
            tolerance_deg: DEFAULT_TOLERANCE_DEG,
            rays_per_camera: DEFAULT_RAYS_PER_CAMERA,
            rays_per_label: DEFAULT_RAYS_PER_LABEL,
        }
    }
}

impl ExtentParams {
    /// The parameters are usable: τ in [0, 90)°, M ≤ [`crate::limits::caps::MAX_EXTENT_RAYS`]
    /// and not 1, D ≥ 1. Messages name the field.
    pub fn validate(&self) -> Result<()> {
        if !(self.tolerance_deg.is_finite() && (0.0..90.0).contains(&self.tolerance_deg)) {
            return Err(Error::invalid(format!(
                "extent.tolerance_deg must be in [0, 90), got {}",
                self.tolerance_deg
            )));
        }
        let max = crate::limits::caps::MAX_EXTENT_RAYS;
        if self.rays_per_camera == 1 || self.rays_per_camera > max {
            return Err(Error::invalid(format!(
                "extent.rays_per_camera must be 0 (the rig's rays) or 2..={max}, got {}",
                self.rays_per_camera
            )));
        }
        if self.rays_per_label == 0 {
            return Err(Error::invalid("extent.rays_per_label must be at least 1"));
        }
        Ok(())
    }
}

/// A camera's field of view from its rays (the rig's formula puts the first ray at
/// φ − h/2 and the last at φ + h/2): (φ − h/2, h) in radians, robot frame. `None` for a
/// camera with a single ray, whose field of view the rays do not tell.
pub fn field_of_view(cam: &CameraRays) -> Option<(f64, f64)> {
    let (first, last) = (*cam.yaws_rad.first()? as f64, *cam.yaws_rad.last()? as f64);
    if cam.yaws_rad.len() < 2 {
        return None;
    }
    Some((first, (last - first).rem_euclid(std::f64::consts::TAU)))
}

/// Image position of ray k of M: u_k = 1 − k/(M − 1) (ray 0 at the clockwise end, the
/// image's right edge).
pub fn ray_position(k: usize, m: usize) -> f64 {
    if m < 2 {
        return 0.5;
    }
    1.0 - k as f64 / (m - 1) as f64
}

/// The extent rays: `per_camera` rays (0: as many as the rig's) across each camera's field
/// of view, with the rig's offsets and ranges.
pub fn extent_rays(rig: &RigRays, per_camera: usize) -> Result<RigRays> {
    let cameras = rig
        .cameras
        .iter()
        .enumerate()
        .map(|(i, cam)| {
            if per_camera == 0 || per_camera == cam.yaws_rad.len() {
                if cam.yaws_rad.len() < 2 {
                    return Err(single_ray(i));
                }
                return Ok(cam.clone());
            }
            let (start, h) = field_of_view(cam).ok_or_else(|| single_ray(i))?;
            let m = per_camera;
            let yaws = (0..m)
                .map(|k| crate::geometry::wrap_angle(start + h * (1.0 - ray_position(k, m))) as f32)
                .collect();
            Ok(CameraRays::new(cam.offset_m, yaws, cam.max_range_m))
        })
        .collect::<Result<_>>()?;
    Ok(RigRays { cameras })
}

fn single_ray(camera: usize) -> Error {
    Error::invalid(format!(
        "camera {camera} casts a single ray, so its field of view is unknown and extents cannot be placed; give it rays ≥ 2 in rig.json, or send the labels without extents"
    ))
}

/// v ∈ {−1, 0, +1} of a ray at image position `u` that hits a label reported with
/// `extents` by its camera (`tolerance` τ as a fraction of the image width): +1 inside an
/// extent shrunk by τ, −1 outside every extent grown by τ when every report of the label
/// had an extent, else 0. See the module docs.
pub fn ray_agreement(u: f64, extents: &LabelExtents, tolerance: f64) -> i8 {
    let inside = extents
        .extents
        .iter()
        .any(|e| u >= e.u0 + tolerance && u <= e.u1 - tolerance);
    if inside {
        return 1;
    }
    let near = extents
        .extents
        .iter()
        .any(|e| u >= e.u0 - tolerance && u <= e.u1 + tolerance);
    if extents.complete && !near { -1 } else { 0 }
}

/// One query's extent observation, laid out for scoring: the extent rays and, per ray,
/// the agreement value of hitting each footprint.
#[derive(Clone, Debug)]
pub struct ExtentObservation {
    /// M rays per camera across its field of view.
    pub rays: RigRays,
    /// Ray-major: `values[ray * stride + footprint]`, `stride = footprints + 1`, the last
    /// entry of each ray 0 (walls and nothing).
    values: Vec<i8>,
    stride: usize,
    /// C: the number of extent rays (each adds at least −1).
    pub offset: u32,
    /// D.
    pub rays_per_label: u16,
    pub params: ExtentParams,
}

impl ExtentObservation {
    /// The tables for `observed`'s extents, or `None` when there are none (or extents are
    /// disabled): then the vision score is the paper's.
    pub fn new(
        observed: &ResolvedDetections,
        labels: &LabelTable,
        rig: &RigRays,
        params: &ExtentParams,
    ) -> Result<Option<ExtentObservation>> {
        params.validate()?;
        if !params.enabled || !observed.has_extents() {
            return Ok(None);
        }
        let rays = extent_rays(rig, params.rays_per_camera)?;
        let stride = labels.footprint_label.len() + 1;
        let mut values = vec![0i8; rays.total_rays() * stride];
        let mut r = 0;
        for (i, cam) in rays.cameras.iter().enumerate() {
            let m = cam.yaws_rad.len();
            let h = field_of_view(cam).map_or(0.0, |(_, h)| h);
            let tolerance = if h > 0.0 {
                params.tolerance_deg.to_radians() / h
            } else {
                0.0
            };
            let reported = observed.extents.get(i).map_or(&[][..], Vec::as_slice);
            for k in 0..m {
                let u = ray_position(k, m);
                let row = &mut values[(r + k) * stride..(r + k + 1) * stride];
                for (f, label) in labels.footprint_label.iter().enumerate() {
                    if let Some(ext) = reported.iter().find(|e| e.label == *label) {
                        row[f] = ray_agreement(u, ext, tolerance);
                    }
                }
            }
            r += m;
        }
        Ok(Some(ExtentObservation {
            offset: rays.total_rays() as u32,
            rays,
            values,
            stride,
            rays_per_label: params.rays_per_label,
            params: *params,
        }))
    }

    /// v of extent ray `ray` (rig order, camera after camera) hitting `code`.
    pub fn value(&self, ray: usize, code: HitCode) -> i8 {
        self.values[ray * self.stride + (code as usize).min(self.stride - 1)]
    }

    /// The largest T = D·S + E + C can reach when S ≤ `max_score`; must fit a u16.
    pub fn check_range(&self, max_score: u32) -> Result<()> {
        let top = self.rays_per_label as u64 * max_score as u64 + 2 * self.offset as u64;
        if top > u16::MAX as u64 {
            return Err(Error::invalid(format!(
                "extent scoring: D·S + 2·rays = {top} exceeds {}; use fewer extent rays or a smaller extent.rays_per_label",
                u16::MAX
            )));
        }
        Ok(())
    }
}

/// E(x) = Σ_i Σ_k v_ik(x), the extent score of pose x (see the module docs).
#[inline]
pub fn extent_score<V: Visibility + ?Sized>(
    vis: &V,
    obs: &ExtentObservation,
    pose: Pose2f,
    scratch: &mut Vec<HitCode>,
) -> i32 {
    vis.sum_ray_values(&obs.rays, pose, &obs.values, obs.stride, scratch)
}

/// E(x) for the many poses of one query: `sum_many(poses, out)` gives exactly
/// [`extent_score`] of each pose, through the implementation's fastest path.
pub fn extent_counter<'a, V: Visibility + ?Sized>(
    vis: &'a V,
    obs: &'a ExtentObservation,
) -> Box<dyn RayValueCounter + 'a> {
    vis.ray_value_counter(&obs.rays, &obs.values, obs.stride)
}

/// S(x) and E(x) together for the many poses of one query whose extent rays are the rig's
/// rays (`rays`): `count_and_sum_many` gives exactly [`super::vision::consistency_score`]
/// and [`extent_score`] of each pose, reading each ray's hit once where the implementation
/// can.
pub fn vision_and_extent_counter<'a, V: Visibility + ?Sized>(
    vis: &'a V,
    rays: &'a RigRays,
    masks: &'a ObservationMasks,
    obs: &'a ExtentObservation,
) -> Box<dyn MarkValueCounter + 'a> {
    let (marks, stride) = masks.marks();
    vis.mark_value_counter(rays, marks, stride, &obs.values, obs.stride)
}

/// T(x) = D·S(x) + E(x) + C: the vision score with extents, in units of 1/D label,
/// never negative. [`ExtentObservation::check_range`] keeps it within a u16.
#[inline]
pub fn fused_score(score: u16, extent: i32, obs: &ExtentObservation) -> u16 {
    let t = obs.rays_per_label as i64 * score as i64 + extent as i64 + obs.offset as i64;
    t.clamp(0, u16::MAX as i64) as u16
}

/// The slope applied to T: α/D, so that σ((α/D)(T − μ_T)) = σ(α(S + E/D − μ)).
pub fn fused_alpha(alpha: f64, obs: &ExtentObservation) -> f64 {
    alpha / obs.rays_per_label as f64
}

/// S + E/D from T (for reports): the vision score with extents in units of labels.
pub fn score_in_labels(fused: f64, obs: &ExtentObservation) -> f64 {
    (fused - obs.offset as f64) / obs.rays_per_label as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::map::LabelId;
    use crate::observation::Extent;

    fn ext(label: u16, spans: &[(f64, f64)], complete: bool) -> LabelExtents {
        LabelExtents {
            label: LabelId(label),
            extents: spans.iter().map(|&(u0, u1)| Extent { u0, u1 }).collect(),
            complete,
        }
    }

    #[test]
    fn agreement_inside_outside_and_in_the_tolerance_band() {
        let e = ext(0, &[(0.2, 0.5)], true);
        assert_eq!(ray_agreement(0.35, &e, 0.05), 1);
        assert_eq!(
            ray_agreement(0.22, &e, 0.05),
            0,
            "near the edge: no information"
        );
        assert_eq!(ray_agreement(0.52, &e, 0.05), 0);
        assert_eq!(ray_agreement(0.9, &e, 0.05), -1);
        // Also reported without an extent: it may be elsewhere, so no penalty.
        let partial = ext(0, &[(0.2, 0.5)], false);
        assert_eq!(ray_agreement(0.9, &partial, 0.05), 0);
        assert_eq!(ray_agreement(0.35, &partial, 0.05), 1);
        // Two extents of one label.
        let two = ext(0, &[(0.0, 0.2), (0.7, 1.0)], true);
        assert_eq!(ray_agreement(0.85, &two, 0.05), 1);
        assert_eq!(ray_agreement(0.45, &two, 0.05), -1);
    }

    #[test]
    fn extent_rays_span_the_field_of_view_left_to_right() {
        let rig = crate::rig::Rig::default();
        let rays = RigRays::from(&rig);
        let ext = extent_rays(&rays, 0).unwrap();
        assert_eq!(ext, rays, "M = 0 is the rig's own rays");
        let dense = extent_rays(&rays, 30).unwrap();
        let left = &dense.cameras[1];
        assert_eq!(left.yaws_rad.len(), 30);
        // Ray 0 at the clockwise end (u = 1, the right edge), the last at the left edge.
        assert!((left.yaws_rad[0] as f64 - (120.0f64 - 43.5).to_radians()).abs() < 1e-5);
        assert!((left.yaws_rad[29] as f64 - (120.0f64 + 43.5).to_radians()).abs() < 1e-5);
        assert_eq!(ray_position(0, 30), 1.0);
        assert_eq!(ray_position(29, 30), 0.0);
        // The rear camera's field of view wraps through ±π.
        let back = RigRays {
            cameras: vec![CameraRays::new([0.0, 0.0], vec![3.0, -3.0], 10.0)],
        };
        let (start, h) = field_of_view(&back.cameras[0]).unwrap();
        assert!((start - 3.0).abs() < 1e-6 && (h - (std::f64::consts::TAU - 6.0)).abs() < 1e-5);
        let single = RigRays {
            cameras: vec![CameraRays::new([0.0, 0.0], vec![0.0], 10.0)],
        };
        assert!(
            extent_rays(&single, 0)
                .unwrap_err()
                .to_string()
                .contains("single ray")
        );
    }

    #[test]
    fn fused_score_and_slope_are_the_weighted_sum() {
        let obs = ExtentObservation {
            rays: RigRays { cameras: vec![] },
            values: vec![0],
            stride: 1,
            offset: 30,
            rays_per_label: 4,
            params: ExtentParams::default(),
        };
        let t = fused_score(3, -5, &obs);
        assert_eq!(t, 4 * 3 - 5 + 30);
        assert_eq!(score_in_labels(t as f64, &obs), 3.0 - 5.0 / 4.0);
        assert_eq!(fused_alpha(0.5, &obs), 0.125);
        assert!(obs.check_range(17000).is_err());
        assert!(obs.check_range(10).is_ok());
        let bad = ExtentParams {
            rays_per_camera: 1,
            ..Default::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("rays_per_camera")
        );
    }
}
