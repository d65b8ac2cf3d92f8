//! Errors of recording.

#[derive(Debug, thiserror::Error)]
pub enum VizError {
    #[error("--rerun: vlgloc was built without the `rerun` feature (build with default features)")]
    NotBuilt,
    #[error("--rerun: {0}")]
    Rerun(String),
}
