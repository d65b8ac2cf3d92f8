//! # vlgloc-server — the HTTP API behind the browser editor, and Rerun recordings
//!
//! - [`viz`]: Rerun recordings of localizations, drives, evaluations and advice (feature
//!   `rerun`, on by default).
//! - [`server`]: the axum JSON API the editor uses; it moves data between HTTP and the
//!   crates below and holds no math.
//!
//! The top library crate: built on `vlgloc-core`, `vlgloc-perception`, `vlgloc-sim` and
//! `vlgloc-eval`.

pub mod server;
pub mod viz;
