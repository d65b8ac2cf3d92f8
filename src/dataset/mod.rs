//! Evaluation datasets on disk: the format ([`format`]: `dataset.json`, `frames.jsonl`,
//! `map/`, `truth/`), datasets from simulation ([`from_sim`], `vlgloc sim`) and from
//! corrected CARMEN laser logs ([`carmen`], `vlgloc import carmen`).

pub mod carmen;
pub mod format;
pub mod from_sim;
