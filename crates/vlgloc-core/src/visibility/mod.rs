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
pub mod query;
pub mod rays;
pub mod scene;
pub mod table;

pub use query::{
    EachPose, EachPoseValues, MarkCounter, MarkValueCounter, RayTrace, RayValueCounter, TwoPasses,
    Visibility, simulated_labels, trace_rays,
};
pub use rays::{
    CameraRays, HIT_NONE, HIT_WALL, HitCode, MAX_FOOTPRINTS, RayHit, RigRays, angle_to_turns,
    turns_to_dir,
};
