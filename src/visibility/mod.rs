//! Simulated labels L̄_i(x): which footprints the rays of camera i would hit from pose x.
//!
//! Ray k = 0..K−1 of camera i leaves the camera position at yaw θ + φ_i − h/2 + k·h/(K−1)
//! and sees the label of the first footprint boundary it crosses within the camera's max
//! range. Two implementations answer this behind one trait, [`Visibility`]:
//! - [`exact::ExactVisibility`]: ray casting against the footprint polygons with parry2d
//!   (the reference);
//! - [`table::VisibilityTable`]: a precomputed first-hit table per grid cell and angle bin
//!   (the fast path; see its docs for the approximation).
//!
//! Both work on the same [`scene::Scene`] of boundary segments, optionally including walls.
//! Hits are footprint indices, never labels, so relabeling needs no recomputation.

pub mod exact;
pub mod scene;
pub mod table;

use crate::geometry::{Pose2, Pose2f};
use crate::map::{FootprintIndex, LabelId, LabelTable};
use crate::rig::Rig;

/// What one ray hits, encoded for hot loops: a footprint index, [`HIT_WALL`] or [`HIT_NONE`].
/// Codes use 15 bits, leaving the high bit free for the table's flags.
pub type HitCode = u16;
pub const HIT_NONE: HitCode = 0x7FFF;
pub const HIT_WALL: HitCode = 0x7FFE;
/// The largest number of footprints a map may have (indices must stay below the codes above).
pub const MAX_FOOTPRINTS: usize = HIT_WALL as usize;

/// What one ray sees.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(tag = "kind", content = "footprint", rename_all = "lowercase")]
pub enum RayHit {
    Nothing,
    Wall,
    Footprint(u16),
}

impl RayHit {
    pub fn from_code(code: HitCode) -> RayHit {
        match code {
            HIT_NONE => RayHit::Nothing,
            HIT_WALL => RayHit::Wall,
            i => RayHit::Footprint(i),
        }
    }

    pub fn footprint(self) -> Option<FootprintIndex> {
        match self {
            RayHit::Footprint(i) => Some(FootprintIndex(i)),
            _ => None,
        }
    }
}

/// A camera's rays in the robot frame, precomputed for scoring.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraRays {
    pub offset_m: [f32; 2],
    /// Ray yaws relative to the robot heading, radians.
    pub yaws_rad: Vec<f32>,
    /// Each yaw as a fraction of a turn in units of 2⁻³² ([`angle_to_turns`]), so angle sums
    /// wrap for free in integer arithmetic.
    pub yaw_turns: Vec<u32>,
    pub max_range_m: f32,
}

impl CameraRays {
    pub fn new(offset_m: [f32; 2], yaws_rad: Vec<f32>, max_range_m: f32) -> CameraRays {
        let yaw_turns = yaws_rad.iter().map(|&y| angle_to_turns(y as f64)).collect();
        CameraRays {
            offset_m,
            yaws_rad,
            yaw_turns,
            max_range_m,
        }
    }

    pub fn origin(&self, pose: Pose2f) -> [f32; 2] {
        if self.offset_m == [0.0, 0.0] {
            return [pose.x, pose.y];
        }
        let (s, c) = pose.theta.sin_cos();
        [
            pose.x + c * self.offset_m[0] - s * self.offset_m[1],
            pose.y + s * self.offset_m[0] + c * self.offset_m[1],
        ]
    }
}

/// An angle as a fraction of a turn in units of 2⁻³², wrapped: 0 is 0 rad, 2³¹ is π.
#[inline]
pub fn angle_to_turns(angle_rad: f64) -> u32 {
    const TURNS_PER_RAD: f64 = 4_294_967_296.0 / std::f64::consts::TAU;
    (angle_rad * TURNS_PER_RAD).round() as i64 as u32
}

/// (cos, sin) of an angle given in turns (2⁻³²), without calling into libm: a 1024-entry
/// table plus a third-order correction, accurate to f32 rounding.
#[inline]
pub fn turns_to_dir(turns: u32) -> [f32; 2] {
    const COARSE_BITS: u32 = 10;
    static COARSE: std::sync::LazyLock<Vec<[f64; 2]>> = std::sync::LazyLock::new(|| {
        (0..1u32 << COARSE_BITS)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / (1u32 << COARSE_BITS) as f64;
                [a.cos(), a.sin()]
            })
            .collect()
    });
    let [c0, s0] = COARSE[(turns >> (32 - COARSE_BITS)) as usize];
    const RAD_PER_TURN: f64 = std::f64::consts::TAU / 4_294_967_296.0;
    let d = (turns & ((1 << (32 - COARSE_BITS)) - 1)) as f64 * RAD_PER_TURN;
    // |d| < 2π/1024: the dropped terms are below 1e-10.
    let (cd, sd) = (1.0 - d * d * 0.5, d - d * d * d / 6.0);
    [(c0 * cd - s0 * sd) as f32, (s0 * cd + c0 * sd) as f32]
}

/// The rig's rays, one [`CameraRays`] per camera in rig order.
#[derive(Clone, Debug, PartialEq)]
pub struct RigRays {
    pub cameras: Vec<CameraRays>,
}

impl From<&Rig> for RigRays {
    fn from(rig: &Rig) -> Self {
        RigRays {
            cameras: rig
                .cameras
                .iter()
                .map(|c| {
                    CameraRays::new(
                        [c.offset_m[0] as f32, c.offset_m[1] as f32],
                        // Wrapped to (−π, π] so hot loops can assume a bounded yaw.
                        c.ray_yaws_rad()
                            .into_iter()
                            .map(|y| crate::geometry::wrap_angle(y) as f32)
                            .collect(),
                        c.max_range_m as f32,
                    )
                })
                .collect(),
        }
    }
}

impl RigRays {
    pub fn total_rays(&self) -> usize {
        self.cameras.iter().map(|c| c.yaws_rad.len()).sum()
    }

    /// Split a rig-ordered slice of per-ray values into one slice per camera.
    pub fn per_camera<'a, T>(&'a self, values: &'a [T]) -> impl Iterator<Item = &'a [T]> + 'a {
        let mut start = 0;
        self.cameras.iter().map(move |c| {
            let s = &values[start..start + c.yaws_rad.len()];
            start += c.yaws_rad.len();
            s
        })
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turns_round_trip_to_directions() {
        for i in 0..10_000 {
            let a = -7.0 + i as f64 * 14.0 / 10_000.0;
            let [c, s] = turns_to_dir(angle_to_turns(a));
            let err = (c as f64 - a.cos()).abs().max((s as f64 - a.sin()).abs());
            assert!(err < 2e-7, "{a}: {err}");
        }
        assert_eq!(angle_to_turns(std::f64::consts::PI), 1 << 31);
        assert_eq!(angle_to_turns(-std::f64::consts::FRAC_PI_2), 3 << 30);
    }
}
