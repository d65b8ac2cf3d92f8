//! The map advisor: where on a map VLG-Loc will be lost, and which label edits fix it
//! (the paper's open problem, "the automatic optimization of the abstraction level").
//!
//! - What every pose sees, label-free, once per map geometry ([`signatures`], over the
//!   poses of [`grid`]); relabels and exclusions only regroup it ([`labeling`], [`groups`]).
//! - The localizability of every pose with perfect detections and under a recognizer's
//!   [`confusion`] model — from a confusion file, a simulated dataset's perception settings,
//!   or measured ([`evidence`]) from the localization [`log`] — ([`outcomes`],
//!   [`localizability`](mod@localizability)), summarised by [`moments`] and [`modes`]; per label, what the model
//!   says ([`diagnosis`]).
//! - Label [`edits`] and their predicted effect ([`suggest`], each candidate reassessed ([`reassess`](mod@reassess))
//!   at the poses it can change); the one answer ([`advise`](mod@advise))
//!   and its image layer ([`render`]).

pub mod advise;
pub mod confusion;
pub mod diagnosis;
pub mod edits;
pub mod evidence;
pub mod grid;
pub mod groups;
pub mod labeling;
pub mod localizability;
pub mod log;
pub mod modes;
pub mod moments;
pub mod outcomes;
pub mod reassess;
pub mod render;
pub mod signatures;
pub mod suggest;

pub use advise::{Advice, AdviceProgress, AdviseOptions, advise, advise_with_progress};
pub use confusion::{ConfusionModel, LabelConfusion};
pub use edits::{Edit, LabelState, Relabel};
pub use grid::{GridOptions, PoseGrid};
pub use groups::LabelGroups;
pub use labeling::Labeling;
pub use localizability::{
    COVERED_M, LAYER_BANDS, Localizability, PoseValue, Summary, localizability,
    localizability_changed_at, localizability_in_bands,
};
pub use log::{LocalizationLog, LogRecord};
pub use outcomes::{Face, Outcomes};
pub use reassess::{changed_poses, reassess};
pub use signatures::FootprintSignatures;
pub use suggest::{Suggestion, assess};
