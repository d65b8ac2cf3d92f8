//! # vlgloc — VLG-Loc global localization on labeled footprint maps
//!
//! Module layout follows the method (Aoki et al., "VLG-Loc: Vision-Language Global
//! Localization from Labeled Footprint Maps"):
//!
//! - [`map`]: the labeled footprint map M = {(l_i, R_i)}, the occupancy grid, file formats.
//! - [`rig`]: the camera rig (N cameras, K rays each).
//! - [`observation`]: L_i (recognized labels per camera) and the laser scan Z_s.
//! - [`visibility`]: simulated labels L̄_i(x): exact ray casting and the fast table.
//! - [`likelihood`]: S(x), p(Z|x) = σ(α(S − μ_S)), the scan likelihood field, the fusion.
//! - [`mcl`]: uniform hypotheses, scoring, estimators, heatmap.
//! - [`localizer`]: the pipeline tying these together for one query.
//! - [`sim`]: the bundled demo store generator and sensor simulation.
//! - [`eval`]: the paper's evaluation: datasets, MCL/CBGL/VO/VS runs, error metrics, tables,
//!   plots, label ablation.
//! - [`vlm`]: recognizers producing L_i from camera images: an OpenAI-compatible VLM, Tesseract
//!   OCR, or replayed detections, with an on-disk answer cache.

pub mod error;
pub mod eval;
pub mod geometry;
pub mod likelihood;
pub mod localizer;
pub mod map;
pub mod mcl;
pub mod observation;
pub mod poses_csv;
pub mod rig;
pub mod server;
pub mod sim;
pub mod visibility;
pub mod viz;
pub mod vlm;

pub use error::{Error, Result};
pub use geometry::Pose2;
