//! # vlgloc-core — VLG-Loc's method, without I/O services
//!
//! The method of Aoki et al., "VLG-Loc: Vision-Language Global Localization from Labeled
//! Footprint Maps", as layers, each importing only the layers above it in this list
//! (ARCHITECTURE.md; `tests/architecture.rs` checks the order inside this crate):
//!
//! 1. [`error`], [`geometry`], [`files`], [`limits`]: the error type, poses and angles,
//!    atomic writes and image encoding, and the caps on what one request or map may cost.
//! 2. [`rig`], [`map`], [`observation`]: the camera rig (N cameras, K rays each), the
//!    labeled footprint map M = {(l_i, R_i)} with its occupancy grid and file formats, and
//!    what the robot observed (L_i per camera and the recognition behind it, the scan Z_s).
//! 3. [`visibility`]: simulated labels L̄_i(x): exact ray casting and the fast table.
//! 4. [`likelihood`]: S(x), p(Z|x) = σ(α(S − μ_S)), the scan likelihood field, the fusion.
//! 5. [`mcl`]: uniform hypotheses, scoring, estimators, heatmap, the particle filter.
//! 6. [`localizer`]: the pipeline tying these together for one query, and tracking.
//! 7. [`answer`]: the one answer type of a localization request, which the CLI and the
//!    server share.
//!
//! No HTTP, async runtime, database, plotting or network client is a dependency of this
//! crate: recognizers, simulation, evaluation and the server are crates above it.

pub mod answer;
pub mod error;
pub mod files;
pub mod geometry;
pub mod likelihood;
pub mod limits;
pub mod localizer;
pub mod map;
pub mod mcl;
pub mod observation;
pub mod rig;
pub mod visibility;

pub use error::{Error, Result};
pub use geometry::Pose2;
