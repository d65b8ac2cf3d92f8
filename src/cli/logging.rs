//! The log: one `tracing` subscriber on stderr, filtered by `RUST_LOG` (e.g.
//! `RUST_LOG=vlgloc=debug`); without it, `info` for the server (its access log) and `warn`
//! for the other commands.

use tracing_subscriber::EnvFilter;

pub fn install(default_level: &str) {
    let filter =
        EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(default_level));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(false)
        .try_init();
}
