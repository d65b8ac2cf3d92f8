//! # vlgloc — VLG-Loc global localization on labeled footprint maps
//!
//! Module layout follows the method (Aoki et al., "VLG-Loc: Vision-Language Global
//! Localization from Labeled Footprint Maps"). Each layer imports only the layers above it
//! in this list (ARCHITECTURE.md; checked by `tests/architecture.rs`):
//!
//! 1. [`error`], [`geometry`], [`files`], [`limits`]: the error type, poses and angles,
//!    atomic writes and image encoding, and the caps on what one request or map may cost.
//! 2. [`rig`], [`map`], [`observation`]: the camera rig (N cameras, K rays each), the
//!    labeled footprint map M = {(l_i, R_i)} with its occupancy grid and file formats, and
//!    what the robot observed (L_i per camera, the laser scan Z_s).
//! 3. [`visibility`]: simulated labels L̄_i(x): exact ray casting and the fast table.
//! 4. [`likelihood`]: S(x), p(Z|x) = σ(α(S − μ_S)), the scan likelihood field, the fusion.
//! 5. [`mcl`]: uniform hypotheses, scoring, estimators, heatmap.
//! 6. [`localizer`]: the pipeline tying these together for one query.
//! 7. [`baselines`], [`vlm`], [`sim`], [`dataset`]: CBGL and ICP; recognizers producing L_i
//!    from camera images (an OpenAI-compatible VLM, Tesseract OCR, replay); simulated worlds,
//!    sensors and the demo store; evaluation datasets (format, from simulation, from CARMEN).
//! 8. [`eval`], [`viz`], [`answer`], [`advisor`]: the paper's evaluation (runs, metrics,
//!    tables, plots, ablation), Rerun recordings, the one answer type of a localization
//!    request that the CLI and the server share, and the map advisor (where the robot will
//!    be lost, and which label edits fix it).
//! 9. [`server`]: the HTTP API behind the browser editor.
//!
//! The `vlgloc` binary (`src/main.rs`, `src/cli/`) sits on top and only parses arguments and
//! prints.

pub mod advisor;
pub mod answer;
pub mod baselines;
pub mod dataset;
pub mod error;
pub mod eval;
pub mod files;
pub mod geometry;
pub mod likelihood;
pub mod limits;
pub mod localizer;
pub mod map;
pub mod mcl;
pub mod observation;
pub mod rig;
pub mod server;
pub mod sim;
pub mod visibility;
pub mod viz;
pub mod vlm;

pub use error::{Error, Result};
pub use geometry::Pose2;
