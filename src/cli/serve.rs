//! `vlgloc serve`: the browser editor and its JSON API.

use anyhow::{Result, bail};
use clap::Args;
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct ServeArgs {
    /// Directory of map directories (default: ./maps, else the bundled maps).
    #[arg(long)]
    maps: Option<PathBuf>,
    #[arg(long, default_value = "127.0.0.1:8080")]
    addr: std::net::SocketAddr,
    /// The built editor (default: web/dist next to the maps' parent, else the bundled one).
    #[arg(long)]
    web: Option<PathBuf>,
    /// Token required for map changes; required when --addr is not a loopback address.
    #[arg(long, env = "VLGLOC_EDIT_TOKEN", hide_env_values = true)]
    edit_token: Option<String>,
    /// Localizations running or waiting before the server answers 503.
    #[arg(long, default_value_t = 4)]
    max_queue: usize,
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
    /// Origin allowed to read the `--rerun web` stream besides localhost (e.g.
    /// http://192.168.1.5:8080 when the editor is opened from another machine). Repeatable.
    #[arg(long = "rerun-cors", value_name = "ORIGIN")]
    rerun_cors: Vec<String>,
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
    config.max_queue = args.max_queue;
    config.rerun = args.rerun;
    config.rerun_web.grpc_port = args.rerun_grpc_port;
    config.rerun_web.web_port = args.rerun_web_port;
    config.rerun_web.cors_origins = args.rerun_cors;
    let runtime = tokio::runtime::Runtime::new()?;
    runtime.block_on(vlgloc::server::serve(config))
}
