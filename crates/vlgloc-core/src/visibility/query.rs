//! The one question both visibility implementations answer ([`Visibility`]), scoring many
//! poses at once ([`MarkCounter`] for label sets, [`RayValueCounter`] for a value per ray and
//! hit, [`MarkValueCounter`] for both), and what follows from it: L̄_i(x) ([`simulated_labels`]) and traced rays for
//! display ([`trace_rays`]).

use super::{HitCode, RayHit, RigRays, exact};
use crate::geometry::{Pose2, Pose2f};
use crate::map::{LabelId, LabelTable};

/// The one interface both visibility implementations offer.
pub trait Visibility: Send + Sync {
    /// What the ray from `origin` at map-frame yaw `angle_rad` hits first within `max_range_m`.
    fn first_hit(&self, origin: [f32; 2], angle_rad: f32, max_range_m: f32) -> HitCode;

    /// Hit codes of every ray of the rig at robot pose `pose`, camera after camera in rig
    /// order (`out.len() == rays.total_rays()`). Implementations may share work across rays.
    fn rig_hits(&self, rays: &RigRays, pose: Pose2f, out: &mut [HitCode]) {
        let mut k = 0;
        for cam in &rays.cameras {
            let origin = cam.origin(pose);
            for yaw in &cam.yaws_rad {
                out[k] = self.first_hit(origin, pose.theta + yaw, cam.max_range_m);
                k += 1;
            }
        }
    }

    /// Σ_i popcount(⋁_k marks_i(hit_ik)): for each camera, the number of distinct bits its
    /// rays touch, where `marks[i * stride + code]` is the bitset of hit code `code` for camera
    /// i and every code ≥ stride − 1 (walls, nothing) maps to `marks[i * stride + stride − 1]`,
    /// which must be 0: walls and empty space carry no label.
    /// With one bit per observed label this is the consistency score S(x); implementations
    /// fuse it into their ray loop.
    fn count_marked(
        &self,
        rays: &RigRays,
        pose: Pose2f,
        marks: &[u64],
        stride: usize,
        scratch: &mut Vec<HitCode>,
    ) -> u32 {
        scratch.resize(rays.total_rays(), 0);
        self.rig_hits(rays, pose, scratch);
        rays.per_camera(scratch)
            .enumerate()
            .map(|(i, hits)| {
                let m = &marks[i * stride..(i + 1) * stride];
                hits.iter()
                    .fold(0u64, |acc, &h| acc | m[(h as usize).min(stride - 1)])
                    .count_ones()
            })
            .sum()
    }

    /// A counter of [`Self::count_marked`] for the many poses of one query, prepared once
    /// (the table builds per-query lookup tables there) and then used from every thread.
    fn mark_counter<'a>(
        &'a self,
        rays: &'a RigRays,
        marks: &'a [u64],
        stride: usize,
    ) -> Box<dyn MarkCounter + 'a> {
        Box::new(EachPose {
            vis: self,
            rays,
            marks,
            stride,
        })
    }

    /// Σ_r values[r · stride + code_r]: a value for every ray r of `rays` (cameras after each
    /// other, in rig order) and what it hits, where every code ≥ stride − 1 (walls, nothing)
    /// reads `values[r · stride + stride − 1]`, which must be 0: a ray that hits no footprint
    /// carries no value. The extent score of [`crate::likelihood`] is this sum.
    fn sum_ray_values(
        &self,
        rays: &RigRays,
        pose: Pose2f,
        values: &[i8],
        stride: usize,
        scratch: &mut Vec<HitCode>,
    ) -> i32 {
        scratch.resize(rays.total_rays(), 0);
        self.rig_hits(rays, pose, scratch);
        scratch
            .iter()
            .enumerate()
            .map(|(r, &h)| values[r * stride + (h as usize).min(stride - 1)] as i32)
            .sum()
    }

    /// A counter of [`Self::count_marked`] and [`Self::sum_ray_values`] of the same `rays`
    /// for the many poses of one query (the consistency and extent scores together).
    fn mark_value_counter<'a>(
        &'a self,
        rays: &'a RigRays,
        marks: &'a [u64],
        marks_stride: usize,
        values: &'a [i8],
        values_stride: usize,
    ) -> Box<dyn MarkValueCounter + 'a> {
        Box::new(TwoPasses {
            marks: self.mark_counter(rays, marks, marks_stride),
            values: self.ray_value_counter(rays, values, values_stride),
        })
    }

    /// A counter of [`Self::sum_ray_values`] for the many poses of one query.
    fn ray_value_counter<'a>(
        &'a self,
        rays: &'a RigRays,
        values: &'a [i8],
        stride: usize,
    ) -> Box<dyn RayValueCounter + 'a> {
        Box::new(EachPoseValues {
            vis: self,
            rays,
            values,
            stride,
        })
    }
}

/// [`Visibility::count_marked`] and [`Visibility::sum_ray_values`] of the same rays for many
/// poses of one query, in one pass where the implementation can.
pub trait MarkValueCounter: Sync {
    /// `counts[k]` (saturated at `u16::MAX`) and `sums[k]` for `poses[k]`: exactly the
    /// per-pose counts and sums.
    fn count_and_sum_many(&self, poses: &[Pose2f], counts: &mut [u16], sums: &mut [i32]);
}

/// The default [`MarkValueCounter`]: a [`MarkCounter`] pass, then a [`RayValueCounter`] pass.
pub struct TwoPasses<'a> {
    pub marks: Box<dyn MarkCounter + 'a>,
    pub values: Box<dyn RayValueCounter + 'a>,
}

impl MarkValueCounter for TwoPasses<'_> {
    fn count_and_sum_many(&self, poses: &[Pose2f], counts: &mut [u16], sums: &mut [i32]) {
        self.marks.count_many(poses, counts);
        self.values.sum_many(poses, sums);
    }
}

/// [`Visibility::sum_ray_values`] for many poses of one query.
pub trait RayValueCounter: Sync {
    /// `out[k]` for `poses[k]`: exactly the per-pose sums.
    fn sum_many(&self, poses: &[Pose2f], out: &mut [i32]);
}

/// The default [`RayValueCounter`]: [`Visibility::sum_ray_values`] pose by pose.
pub struct EachPoseValues<'a, V: ?Sized> {
    pub vis: &'a V,
    pub rays: &'a RigRays,
    pub values: &'a [i8],
    pub stride: usize,
}

impl<V: Visibility + ?Sized> RayValueCounter for EachPoseValues<'_, V> {
    fn sum_many(&self, poses: &[Pose2f], out: &mut [i32]) {
        let mut scratch = Vec::new();
        for (o, &pose) in out.iter_mut().zip(poses) {
            *o = self
                .vis
                .sum_ray_values(self.rays, pose, self.values, self.stride, &mut scratch);
        }
    }
}

/// [`Visibility::count_marked`] for many poses of one query.
pub trait MarkCounter: Sync {
    /// `out[k]` for `poses[k]`, saturated at `u16::MAX`; exactly the per-pose counts.
    fn count_many(&self, poses: &[Pose2f], out: &mut [u16]);
}

/// The default [`MarkCounter`]: [`Visibility::count_marked`] pose by pose.
pub struct EachPose<'a, V: ?Sized> {
    pub vis: &'a V,
    pub rays: &'a RigRays,
    pub marks: &'a [u64],
    pub stride: usize,
}

impl<V: Visibility + ?Sized> MarkCounter for EachPose<'_, V> {
    fn count_many(&self, poses: &[Pose2f], out: &mut [u16]) {
        let mut scratch = Vec::new();
        for (o, &pose) in out.iter_mut().zip(poses) {
            let n = self
                .vis
                .count_marked(self.rays, pose, self.marks, self.stride, &mut scratch);
            *o = n.min(u16::MAX as u32) as u16;
        }
    }
}

/// L̄_i(x) for every camera: the distinct labels the rays of each camera hit, sorted.
pub fn simulated_labels<V: Visibility + ?Sized>(
    vis: &V,
    rays: &RigRays,
    labels: &LabelTable,
    pose: Pose2,
) -> Vec<Vec<LabelId>> {
    let mut hits = vec![0; rays.total_rays()];
    vis.rig_hits(rays, Pose2f::from(pose), &mut hits);
    rays.per_camera(&hits)
        .map(|out| {
            let mut ids: Vec<LabelId> = out
                .iter()
                .filter_map(|&h| RayHit::from_code(h).footprint())
                .map(|f| labels.label_of(f))
                .collect();
            ids.sort();
            ids.dedup();
            ids
        })
        .collect()
}

/// One ray of a camera at a pose, for display: where it went and what it hit.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RayTrace {
    pub camera: usize,
    pub from: [f64; 2],
    pub to: [f64; 2],
    pub hit: RayHit,
    /// The label of the hit footprint, if any.
    pub label: Option<String>,
}

/// Trace every ray of the rig at `pose` with exact casting.
pub fn trace_rays(
    exact: &exact::ExactVisibility,
    rays: &RigRays,
    labels: &LabelTable,
    pose: Pose2,
) -> Vec<RayTrace> {
    let pf = Pose2f::from(pose);
    let mut out = vec![];
    for (i, cam) in rays.cameras.iter().enumerate() {
        let o = cam.origin(pf);
        for yaw in &cam.yaws_rad {
            let a = pf.theta + yaw;
            let r = exact.cast(o, a, cam.max_range_m);
            let hit = RayHit::from_code(r.hit);
            out.push(RayTrace {
                camera: i,
                from: [o[0] as f64, o[1] as f64],
                to: [
                    (o[0] + r.distance_m * a.cos()) as f64,
                    (o[1] + r.distance_m * a.sin()) as f64,
                ],
                hit,
                label: hit
                    .footprint()
                    .map(|f| labels.name(labels.label_of(f)).to_string()),
            });
        }
    }
    out
}
