//! Where recordings go: `--rerun save:FILE.rrd | connect[:URL] | web`, and the server's
//! recorder that gives every request its own recording.

use super::VizError;
#[cfg(feature = "rerun")]
use super::record::{HostedViewer, host_web_viewer};
use std::path::PathBuf;

/// Default address of a running viewer (`rerun` listens there).
pub const DEFAULT_VIEWER_URL: &str = "rerun+http://127.0.0.1:9876/proxy";

/// Where `--rerun` sends recordings.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RerunTarget {
    /// `save:FILE.rrd` — a recording file (for the server: one file per localization,
    /// `FILE-<recording id>.rrd`).
    Save(PathBuf),
    /// `connect[:URL]` — stream to a running viewer.
    Connect(String),
    /// `web` (server only) — host a gRPC server and the Rerun web viewer.
    Web,
}

impl std::str::FromStr for RerunTarget {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        if let Some(path) = s.strip_prefix("save:") {
            if path.is_empty() {
                return Err("`save:` needs a file name, e.g. save:run.rrd".into());
            }
            return Ok(RerunTarget::Save(PathBuf::from(path)));
        }
        if s == "connect" {
            return Ok(RerunTarget::Connect(DEFAULT_VIEWER_URL.into()));
        }
        if let Some(url) = s.strip_prefix("connect:") {
            if !url.starts_with("rerun+http://") && !url.starts_with("rerun+https://") {
                return Err(format!(
                    "`{url}` is not a viewer address; expected e.g. {DEFAULT_VIEWER_URL}"
                ));
            }
            return Ok(RerunTarget::Connect(url.into()));
        }
        if s == "web" {
            return Ok(RerunTarget::Web);
        }
        Err(format!(
            "`{s}` is not a Rerun target; use save:FILE.rrd, connect[:URL] or web"
        ))
    }
}

/// Where `vlgloc serve --rerun …` sends each localization, as its own recording.
#[derive(Debug)]
pub enum ServerRecorder {
    /// One `<stem>-<recording id>.rrd` per localization next to the given path.
    Save(PathBuf),
    /// Stream every recording to a running viewer.
    Connect(String),
    /// Recordings go to the hosted gRPC server that the hosted web viewer shows.
    #[cfg(feature = "rerun")]
    Web(HostedViewer),
}

/// Ports and bind address for `--rerun web`.
#[derive(Clone, Debug)]
pub struct WebViewerOptions {
    pub bind_ip: String,
    pub grpc_port: u16,
    pub web_port: u16,
    /// Origins besides localhost that may read the gRPC stream (the editor's origin when it
    /// is not served from localhost).
    pub cors_origins: Vec<String>,
}

impl ServerRecorder {
    /// Start recording to `target` (hosting the viewer for `web`).
    pub fn start(target: &RerunTarget, web: &WebViewerOptions) -> Result<Self, VizError> {
        if !cfg!(feature = "rerun") {
            return Err(VizError::NotBuilt);
        }
        Ok(match target {
            RerunTarget::Save(p) => ServerRecorder::Save(p.clone()),
            RerunTarget::Connect(url) => ServerRecorder::Connect(url.clone()),
            #[cfg(feature = "rerun")]
            RerunTarget::Web => ServerRecorder::Web(host_web_viewer(
                &web.bind_ip,
                web.grpc_port,
                web.web_port,
                web.cors_origins.clone(),
            )?),
            #[cfg(not(feature = "rerun"))]
            RerunTarget::Web => {
                let _ = web;
                return Err(VizError::NotBuilt);
            }
        })
    }

    /// The target of recording `recording_id`.
    pub fn target_for(&self, recording_id: &str) -> RerunTarget {
        match self {
            ServerRecorder::Save(path) => {
                let stem = path
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "vlgloc".into());
                RerunTarget::Save(path.with_file_name(format!("{stem}-{recording_id}.rrd")))
            }
            ServerRecorder::Connect(url) => RerunTarget::Connect(url.clone()),
            #[cfg(feature = "rerun")]
            ServerRecorder::Web(v) => RerunTarget::Connect(v.proxy_url.clone()),
        }
    }

    /// (gRPC port, web viewer port) when the server hosts the web viewer.
    pub fn web_viewer_ports(&self) -> Option<(u16, u16)> {
        match self {
            #[cfg(feature = "rerun")]
            ServerRecorder::Web(v) => Some((v.grpc_port, v.web_port)),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_parse_and_bad_ones_say_why() {
        assert_eq!(
            "save:out/run.rrd".parse(),
            Ok(RerunTarget::Save("out/run.rrd".into()))
        );
        assert_eq!(
            "connect".parse(),
            Ok(RerunTarget::Connect(DEFAULT_VIEWER_URL.into()))
        );
        assert_eq!(
            "connect:rerun+http://10.0.0.2:9876/proxy".parse(),
            Ok(RerunTarget::Connect(
                "rerun+http://10.0.0.2:9876/proxy".into()
            ))
        );
        assert_eq!("web".parse(), Ok(RerunTarget::Web));
        for bad in ["save:", "connect:http://x", "rrd", ""] {
            let e = bad.parse::<RerunTarget>().unwrap_err();
            assert!(!e.is_empty(), "{bad}");
        }
    }
}
