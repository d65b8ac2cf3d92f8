//! One VLG-Loc query end to end: prepare the map geometry once ([`prepared`], kept on disk
//! by [`prepared_store`]), then per
//! [`Query`] ([`query`]) resolve the observation, sample the seeded hypotheses, score them,
//! estimate and build the heatmap ([`localize()`]); the evidence for recordings ([`layers`]),
//! why the answer is what it is ([`explain()`]), the terms at given poses ([`pose_terms`]) and
//! the table's agreement with exact casting ([`agreement`]); what excluding a label means
//! ([`exclude`]); where in the image each label is, when the detections say so
//! ([`extents`]); a robot followed frame by frame with a particle filter over the same
//! likelihoods ([`tracker`]), and what a client may ask of one, as the server and
//! `vlgloc track` take it ([`session_request`]).

pub mod agreement;
pub mod exclude;
pub mod explain;
pub mod extents;
pub mod layers;
pub mod localize;
pub mod pose_terms;
pub mod prepared;
pub mod prepared_store;
pub mod query;
pub mod refinement;
pub mod session_request;
pub mod tracker;
pub mod vision_term;

pub use agreement::{Agreement, table_agreement};
pub use exclude::{ExcludeMode, removed_footprints};
pub use explain::{Explanation, explain};
pub use layers::{LAYER_HEATMAP_CELL_M, LAYER_PARTICLES, Layers};
pub use localize::{Localization, Timings, localize};
pub use pose_terms::{PoseTerms, terms_at_poses};
pub use prepared::{PrepareOptions, PrepareTimings, PreparedMap, geometry_key};
pub use prepared_store::{PreparedStore, StoreReport};
pub use query::{DEFAULT_HEATMAP_CELL_M, DEFAULT_HYPOTHESES, Query, Search, VisibilityBackend};
pub use refinement::Refinement;
pub use session_request::{SessionRequest, SessionStart};
pub use tracker::{TrackFrame, TrackStep, TrackingOptions, TrackingSession, VisionLikelihood};
pub use vision_term::VisionTerm;
