//! [`ServerConfig`]: where the maps are, where to listen, who may change maps (and who only
//! labels), which hosts
//! and origins browsers may use, and the [`Limits`].

use std::net::SocketAddr;
use std::path::PathBuf;
use vlgloc_core::limits::Limits;

#[derive(Clone)]
pub struct ServerConfig {
    pub maps_dir: PathBuf,
    pub addr: SocketAddr,
    /// The built editor (`web/dist`); `None` serves a page explaining how to build it.
    pub web_dir: Option<PathBuf>,
    /// Required for map changes when set (always set when not on loopback). Never logged:
    /// `Debug` shows `[redacted]`.
    pub edit_token: Option<String>,
    /// A second, label-only token (`--label-token`): saves made with it may change labels
    /// and nothing else (403 otherwise). Needs `edit_token`. Never logged.
    pub label_token: Option<String>,
    /// Host names (optionally `name:port`) requests may be addressed to besides the bound
    /// address and, on loopback, `localhost` (`--allowed-host`, e.g. the name a reverse
    /// proxy forwards). Anything else is refused with 421, which stops DNS rebinding.
    pub allowed_hosts: Vec<String>,
    /// Origins (`scheme://host[:port]`) whose pages may change maps and localize besides
    /// the server's own (`--allowed-origin`); other cross-origin changes get 403.
    pub allowed_origins: Vec<String>,
    /// Every cap of the server and the engine (the limits table of docs/guide/server.md).
    pub limits: Limits,
    /// Record every localization for Rerun (`--rerun`).
    pub rerun: Option<crate::viz::RerunTarget>,
    /// Ports and bind address of `--rerun web`: loopback unless `--rerun-bind` says
    /// otherwise, whatever `addr` is (the viewer and its gRPC stream have no token).
    pub rerun_web: crate::viz::WebViewerOptions,
    /// Append every answered localization to `<map>/localizations.jsonl`
    /// (`--log-localizations`, off by default): the advisor's evidence.
    pub log_localizations: bool,
    /// Size cap of one localization log file (it rotates once, so at most twice this).
    pub max_log_bytes: u64,
    /// Bytes of prepared maps kept between requests (`--max-prepared-bytes`), least
    /// recently used forgotten first ([`super::prepared_cache`]).
    pub max_prepared_bytes: usize,
    /// Prepared maps on disk (`--prepared-cache`), below the in-memory cache: a restarted
    /// server reads them instead of building. `None` (the default here) keeps them in
    /// memory only.
    pub prepared_store: Option<vlgloc_core::localizer::PreparedStore>,
}

/// 4 GiB: a few big stores' prepared geometry (the 120 m × 84 m supermarket world's is
/// 647 MB, `PreparedMap::memory_bytes`, docs/benchmarks.md).
pub const DEFAULT_MAX_PREPARED_BYTES: usize = 4 << 30;

impl ServerConfig {
    pub fn new(maps_dir: PathBuf, addr: SocketAddr) -> ServerConfig {
        ServerConfig {
            maps_dir,
            addr,
            web_dir: None,
            edit_token: None,
            label_token: None,
            allowed_hosts: vec![],
            allowed_origins: vec![],
            limits: Limits::default(),
            rerun: None,
            rerun_web: crate::viz::WebViewerOptions {
                bind_ip: "127.0.0.1".into(),
                grpc_port: 9876,
                web_port: 9090,
                cors_origins: vec![],
            },
            log_localizations: false,
            max_log_bytes: vlgloc_eval::advisor::log::DEFAULT_MAX_LOG_BYTES,
            max_prepared_bytes: DEFAULT_MAX_PREPARED_BYTES,
            prepared_store: None,
        }
    }
}

impl std::fmt::Debug for ServerConfig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ServerConfig")
            .field("maps_dir", &self.maps_dir)
            .field("addr", &self.addr)
            .field("web_dir", &self.web_dir)
            .field(
                "edit_token",
                &self.edit_token.as_ref().map(|_| "[redacted]"),
            )
            .field(
                "label_token",
                &self.label_token.as_ref().map(|_| "[redacted]"),
            )
            .field("allowed_hosts", &self.allowed_hosts)
            .field("allowed_origins", &self.allowed_origins)
            .field("limits", &self.limits)
            .field("rerun", &self.rerun)
            .field("rerun_web", &self.rerun_web)
            .field("log_localizations", &self.log_localizations)
            .field("max_log_bytes", &self.max_log_bytes)
            .finish()
    }
}
