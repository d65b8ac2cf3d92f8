//! Recording localizations for the Rerun viewer (`--rerun`).
//!
//! One entity tree, in map metres:
//!
//! | entity | archetype | what |
//! |---|---|---|
//! | `map/occupancy` | EncodedImage (PNG) | the occupancy grid, placed by a transform |
//! | `map/footprints` | LineStrips2D | closed footprint rings, labelled |
//! | `localization/heatmap/{vision,scan,fused}` | Image (RGBA) | max over θ of each term |
//! | `localization/particles` | Points2D | the best hypotheses, coloured by likelihood |
//! | `localization/estimate`, `localization/ground_truth` | Arrows2D | poses |
//! | `localization/global_estimate` | Arrows2D | the global step's pose, when refined |
//! | `localization/uncertainty` | Ellipses2D, Transform3D | the answer's 3-σ covariance ellipse (orange when ambiguous), placed and turned by its transform |
//! | `localization/modes` | Points2D | the modes among the best hypotheses, sized by share |
//! | `localization/rays/{estimate,ground_truth}` | LineStrips2D | every camera ray |
//! | `cameras/<name>/image`, `cameras/<name>/labels` | EncodedImage, TextDocument | what each camera saw and what the map predicts |
//! | `settings` | TextDocument | mode, hypotheses, seed, exclusions, recognizer, the search that ran (branch and bound: roots, nodes, lattice poses), timings |
//! | `eval/…` on timeline `frame` | Arrows2D, Scalars | `vlgloc eval`: estimates and errors per method |
//! | `advisor/localizability`, `advisor/suggestions` | EncodedImage (PNG), TextDocument | `vlgloc advise`: expected error per position, the ranked suggestions |
//! | `tracking/…` on timeline `frame` | Points2D, Arrows2D, LineStrips2D, Ellipses2D, StateChange, Scalars, TextDocument | `vlgloc track` and `vlgloc ros2 --rerun`: particles, estimate and truth with trails, ellipse, the state (`tracking/state`: converged, ambiguous, recovering, lost; a state timeline in the layout), error, the global hypotheses a lost filter injected (`tracking/injected_count`), the motion noise, the recovery and the vision likelihood (`tracking/settings`) ([`tracking_record`]) |
//!
//! Rerun's 2-D views have y pointing down while the map frame has y up; [`to_view`] is the
//! one place where the y axis is flipped.
//!
//! The Rerun SDK is behind the `rerun` cargo feature (on by default). Without it, parsing a
//! `--rerun` target still works and opening it is a clear error.

#[cfg(feature = "rerun")]
mod record;
#[cfg(feature = "rerun")]
pub use record::*;

pub mod advice_record;
pub mod error;
pub mod localization_record;
pub mod recording_id;
pub mod slots;
pub mod target;
pub mod tracking_record;
pub mod view;

pub use advice_record::{LOCALIZABILITY_ENTITY, SUGGESTIONS_ENTITY, record_advice};
pub use error::VizError;
pub use localization_record::LocalizationRecord;
#[cfg(not(feature = "rerun"))]
pub use localization_record::{record_eval, record_localization};
pub use recording_id::new_recording_id;
pub use slots::RecordingSlots;
pub use target::{DEFAULT_VIEWER_URL, RerunTarget, ServerRecorder, WebViewerOptions};
pub use tracking_record::{LiveTrackingRecording, record_tracking};
pub use view::to_view;
