//! One VLG-Loc query end to end: prepare the map geometry once ([`prepared`]), then per
//! [`Query`] ([`query`]) resolve the observation, sample the seeded hypotheses, score them,
//! estimate and build the heatmap ([`localize`]); the evidence for recordings ([`layers`]),
//! why the answer is what it is ([`explain`]), the terms at given poses ([`pose_scores`]) and
//! the table's agreement with exact casting ([`agreement`]); where in the image each label
//! is, when the detections say so ([`extents`]).

pub mod agreement;
pub mod explain;
pub mod extents;
pub mod layers;
pub mod localize;
pub mod pose_scores;
pub mod prepared;
pub mod query;

pub use agreement::{Agreement, table_agreement};
pub use explain::{Explanation, explain};
pub use layers::{LAYER_HEATMAP_CELL_M, LAYER_PARTICLES, Layers};
pub use localize::{Localization, Timings, localize};
pub use pose_scores::{PoseScore, score_poses};
pub use prepared::{PrepareOptions, PreparedMap, geometry_key};
pub use query::{DEFAULT_HEATMAP_CELL_M, DEFAULT_HYPOTHESES, Query, VisibilityBackend};
