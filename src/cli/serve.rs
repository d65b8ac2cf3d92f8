//! `vlgloc serve`: the browser editor and its JSON API.

use anyhow::{Result, bail};
use clap::Args;
use std::path::{Path, PathBuf};
use std::time::Duration;
use vlgloc::limits::Limits;

#[derive(Args)]
pub struct ServeArgs {
    /// Directory of map directories (default: ./maps, else the bundled maps).
    #[arg(long)]
    maps: Option<PathBuf>,
    /// Address to listen on; any but a loopback address needs --edit-token.
    #[arg(long, default_value = "127.0.0.1:8080")]
    addr: std::net::SocketAddr,
    /// The built editor (default: web/dist next to the maps' parent, else the bundled one).
    #[arg(long)]
    web: Option<PathBuf>,
    /// Token required for map changes (`Authorization: Bearer <token>`); required when
    /// --addr is not a loopback address. Reading, localizing, advising and tracking need none.
    #[arg(long, env = "VLGLOC_EDIT_TOKEN", hide_env_values = true)]
    edit_token: Option<String>,
    /// A second token that may relabel footprints and change nothing else (no shapes, no
    /// new or deleted footprints): give it to floor staff. Needs --edit-token.
    #[arg(long, env = "VLGLOC_LABEL_TOKEN", hide_env_values = true)]
    label_token: Option<String>,
    /// A host name requests may be addressed to besides the bound address (and localhost on
    /// loopback), e.g. the name a reverse proxy forwards: `maps.store.lan` or
    /// `maps.store.lan:443`. Other Host headers are refused with 421 (DNS rebinding).
    /// Repeatable.
    #[arg(long = "allowed-host", value_name = "HOST")]
    allowed_hosts: Vec<String>,
    /// An origin whose pages may change maps and localize besides the editor's own, e.g.
    /// `https://tools.store.lan`. Repeatable.
    #[arg(long = "allowed-origin", value_name = "ORIGIN")]
    allowed_origins: Vec<String>,
    #[command(flatten)]
    limits: LimitArgs,
    /// Record every localization for Rerun, each as its own recording: `web` (host the
    /// Rerun web viewer; the editor links each run to it), `save:FILE.rrd` (one
    /// FILE-<recording id>.rrd per localization) or `connect[:URL]` (a running viewer).
    #[arg(long, value_name = "TARGET")]
    rerun: Option<vlgloc::viz::RerunTarget>,
    /// gRPC port of `--rerun web`.
    #[arg(long, default_value_t = 9876)]
    rerun_grpc_port: u16,
    /// Web viewer port of `--rerun web`.
    #[arg(long, default_value_t = 9090)]
    rerun_web_port: u16,
    /// Address the `--rerun web` servers listen on. They have no token, so they stay on
    /// loopback unless this says otherwise, whatever --addr is.
    #[arg(long, default_value = "127.0.0.1")]
    rerun_bind: std::net::IpAddr,
    /// Origin allowed to read the `--rerun web` stream besides localhost (e.g.
    /// http://192.168.1.5:8080 when the editor is opened from another machine). Repeatable.
    #[arg(long = "rerun-cors", value_name = "ORIGIN")]
    rerun_cors: Vec<String>,
    /// Append every answered localization (per camera: recognized, predicted at the
    /// estimate and at the ground truth) to the map's localizations.jsonl, for the
    /// advisor's confusion model (`vlgloc advise --log`, the editor's Advisor panel).
    #[arg(long)]
    log_localizations: bool,
    /// Bytes of one localization log file; it is then rotated once (localizations.1.jsonl).
    #[arg(long, default_value_t = vlgloc::advisor::log::DEFAULT_MAX_LOG_BYTES)]
    max_log_bytes: u64,
    /// Bytes of prepared maps (visibility table, likelihood field, hypothesis region) kept
    /// between requests; past it the least recently used map is prepared again when next
    /// asked for. The map just prepared is kept even when it alone is larger.
    #[arg(long, default_value_t = vlgloc::server::config::DEFAULT_MAX_PREPARED_BYTES)]
    max_prepared_bytes: usize,
    #[command(flatten)]
    prepared_cache: super::prepared_cache::PreparedCacheArgs,
}

/// The caps of [`Limits`], one flag each (the limits table of docs/guide/server.md).
#[derive(Args)]
struct LimitArgs {
    /// Bytes of a footprints file (a save's body, or on disk) and of a map's other files.
    #[arg(long, default_value_t = Limits::default().max_map_bytes)]
    max_map_bytes: usize,
    /// Footprints per map (at most 32766).
    #[arg(long, default_value_t = Limits::default().max_features)]
    max_features: usize,
    /// Vertices of all footprints of a map (at most 65534).
    #[arg(long, default_value_t = Limits::default().max_vertices)]
    max_vertices: usize,
    /// Characters of a label, id, detected name or excluded label.
    #[arg(long, default_value_t = Limits::default().max_label_chars)]
    max_label_chars: usize,
    /// Pixels of a map image.
    #[arg(long, default_value_t = Limits::default().max_grid_cells)]
    max_grid_cells: usize,
    /// Cameras of a rig, detection lists, uploaded images.
    #[arg(long, default_value_t = Limits::default().max_cameras)]
    max_cameras: usize,
    /// Warnings listed per map (the rest are counted in one line).
    #[arg(long, default_value_t = Limits::default().max_warnings)]
    max_warnings: usize,
    /// Bytes of a request body (a multipart upload with its images).
    #[arg(long, default_value_t = Limits::default().max_body_bytes)]
    max_body_bytes: usize,
    /// Bytes of a JSON localize body, or of a JSON part of an upload.
    #[arg(long, default_value_t = Limits::default().max_json_bytes)]
    max_json_bytes: usize,
    /// Names per detection list, and labels to exclude.
    #[arg(long, default_value_t = Limits::default().max_names)]
    max_names: usize,
    /// Extents ({"label", "extent"} entries) per detection list.
    #[arg(long, default_value_t = Limits::default().max_extents)]
    max_extents: usize,
    /// Pose hypotheses of one localization.
    #[arg(long, default_value_t = Limits::default().max_hypotheses)]
    max_hypotheses: usize,
    /// Cells of a heatmap.
    #[arg(long, default_value_t = Limits::default().max_heatmap_cells)]
    max_heatmap_cells: usize,
    /// Beams of a laser scan.
    #[arg(long, default_value_t = Limits::default().max_scan_beams)]
    max_scan_beams: usize,
    /// Bytes of one uploaded camera image.
    #[arg(long, default_value_t = Limits::default().max_image_bytes)]
    max_image_bytes: usize,
    /// Pixels along the longer side of an uploaded camera image.
    #[arg(long, default_value_t = Limits::default().max_image_side)]
    max_image_side: u32,
    /// Open connections; beyond, a new connection gets 503 and is closed.
    #[arg(long, default_value_t = Limits::default().max_connections)]
    max_connections: usize,
    /// Requests handled at once; beyond, 503 with Retry-After.
    #[arg(long, default_value_t = Limits::default().max_in_flight)]
    max_in_flight: usize,
    /// Localizations running or waiting before the server answers 503.
    #[arg(long, default_value_t = Limits::default().max_queue)]
    max_queue: usize,
    /// Map loads, checks and saves running at once (the rest wait).
    #[arg(long, default_value_t = Limits::default().max_map_jobs)]
    max_map_jobs: usize,
    /// Rerun recordings written at once; further runs are not recorded.
    #[arg(long, default_value_t = Limits::default().max_recordings)]
    max_recordings: usize,
    /// Seconds a client has to send a request's headers (and to start the next request on
    /// a kept-alive connection).
    #[arg(long, default_value_t = Limits::default().header_timeout.as_secs_f64())]
    header_timeout: f64,
    /// Seconds one request may take, recognition included; then 503.
    #[arg(long, default_value_t = Limits::default().request_timeout.as_secs_f64())]
    request_timeout: f64,
    /// Tracking sessions open at once; beyond, creating one answers 503.
    #[arg(long, default_value_t = Limits::default().max_sessions)]
    max_sessions: usize,
    /// Particles all tracking sessions may hold together, recovery proposals included (each
    /// reserves its most particles plus its proposals); one session at most this; beyond,
    /// 503.
    #[arg(long, default_value_t = Limits::default().max_session_particles)]
    max_session_particles: usize,
    /// Seconds without a frame after which a tracking session is closed.
    #[arg(long, default_value_t = Limits::default().session_idle_timeout.as_secs_f64())]
    session_idle_timeout: f64,
    /// Saved versions kept per map besides the current one.
    #[arg(long, default_value_t = Limits::default().history_keep)]
    history_keep: usize,
    /// Days a saved version is kept (never the current one).
    #[arg(long, default_value_t = Limits::default().history_max_age.as_secs_f64() / 86400.0)]
    history_max_age_days: f64,
}

fn seconds(flag: &str, s: f64) -> Result<Duration> {
    match Duration::try_from_secs_f64(s) {
        Ok(d) if !d.is_zero() => Ok(d),
        _ => bail!("{flag} must be a positive number of seconds, got {s}"),
    }
}

impl LimitArgs {
    fn limits(&self) -> Result<Limits> {
        let l = Limits {
            max_map_bytes: self.max_map_bytes,
            max_features: self.max_features,
            max_vertices: self.max_vertices,
            max_label_chars: self.max_label_chars,
            max_grid_cells: self.max_grid_cells,
            max_cameras: self.max_cameras,
            max_warnings: self.max_warnings,
            max_body_bytes: self.max_body_bytes,
            max_json_bytes: self.max_json_bytes,
            max_names: self.max_names,
            max_extents: self.max_extents,
            max_hypotheses: self.max_hypotheses,
            max_heatmap_cells: self.max_heatmap_cells,
            max_scan_beams: self.max_scan_beams,
            max_image_bytes: self.max_image_bytes,
            max_image_side: self.max_image_side,
            max_connections: self.max_connections,
            max_in_flight: self.max_in_flight,
            max_queue: self.max_queue,
            max_map_jobs: self.max_map_jobs,
            max_recordings: self.max_recordings,
            header_timeout: seconds("--header-timeout", self.header_timeout)?,
            request_timeout: seconds("--request-timeout", self.request_timeout)?,
            max_sessions: self.max_sessions,
            max_session_particles: self.max_session_particles,
            session_idle_timeout: seconds("--session-idle-timeout", self.session_idle_timeout)?,
            history_keep: self.history_keep,
            history_max_age: seconds(
                "--history-max-age-days",
                self.history_max_age_days * 86400.0,
            )?,
        };
        l.validate().map_err(anyhow::Error::msg)?;
        Ok(l)
    }
}

pub fn run(args: ServeArgs) -> Result<()> {
    let bundled = Path::new(env!("CARGO_MANIFEST_DIR"));
    let maps = args.maps.unwrap_or_else(|| {
        let here = PathBuf::from("maps");
        if here.is_dir() {
            here
        } else {
            bundled.join("maps")
        }
    });
    if !maps.is_dir() {
        bail!("{}: no such maps directory", maps.display());
    }
    let web = args.web.or_else(|| {
        [PathBuf::from("web/dist"), bundled.join("web/dist")]
            .into_iter()
            .find(|p| p.join("index.html").exists())
    });
    let mut config = vlgloc::server::ServerConfig::new(maps, args.addr);
    config.web_dir = web;
    config.edit_token = args.edit_token.filter(|t| !t.is_empty());
    config.label_token = args.label_token.filter(|t| !t.is_empty());
    config.allowed_hosts = args.allowed_hosts;
    config.allowed_origins = args.allowed_origins;
    config.limits = args.limits.limits()?;
    config.rerun = args.rerun;
    config.rerun_web.bind_ip = args.rerun_bind.to_string();
    config.rerun_web.grpc_port = args.rerun_grpc_port;
    config.rerun_web.web_port = args.rerun_web_port;
    config.rerun_web.cors_origins = args.rerun_cors;
    config.log_localizations = args.log_localizations;
    config.max_log_bytes = args.max_log_bytes;
    config.max_prepared_bytes = args.max_prepared_bytes;
    config.prepared_store = args.prepared_cache.store();
    let runtime = tokio::runtime::Runtime::new()?;
    runtime.block_on(vlgloc::server::serve(config))
}
