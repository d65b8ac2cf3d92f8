//! Binding and serving: one HTTP/1.1 connection loop on hyper with the transport limits
//! axum's `serve` does not offer: a header-read timeout (slowloris; it also closes idle
//! kept-alive connections), a cap on open connections (beyond it a new connection gets a
//! 503 and is closed), a cap on a connection's lifetime, and graceful shutdown.

use super::error::PROBLEM_JSON;
use super::{AppState, ServerConfig, api};
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::server::graceful::GracefulShutdown;
use hyper_util::service::TowerToHyperService;
use std::future::Future;
use std::sync::Arc;
use std::time::Duration;
use tokio::io::AsyncWriteExt;
use tokio::net::TcpListener;
use tokio::sync::Semaphore;

/// Bind and serve until Ctrl-C. Refuses a non-loopback address without an edit token.
pub async fn serve(mut config: ServerConfig) -> anyhow::Result<()> {
    if !config.addr.ip().is_loopback() && config.edit_token.is_none() {
        anyhow::bail!(
            "refusing to listen on {} without an edit token: pass --edit-token or set VLGLOC_EDIT_TOKEN (map changes will need it; reading will not)",
            config.addr
        );
    }
    if config.label_token.is_some() && config.edit_token.is_none() {
        anyhow::bail!(
            "--label-token needs --edit-token too: without an edit token every client may change everything, so a label-only token would restrict no one"
        );
    }
    if config.label_token.is_some() && config.label_token == config.edit_token {
        anyhow::bail!("--label-token must differ from --edit-token");
    }
    config.limits.validate().map_err(anyhow::Error::msg)?;
    let listener = TcpListener::bind(config.addr).await?;
    config.addr = listener.local_addr()?;
    eprintln!(
        "vlgloc editor on http://{}/ (maps from {})",
        config.addr,
        config.maps_dir.display()
    );
    if config.edit_token.is_some() {
        eprintln!(
            "map changes need the edit token (Authorization: Bearer …); reading and localizing do not"
        );
        if config.label_token.is_some() {
            eprintln!("the label-only token may relabel footprints and change nothing else");
        }
    } else {
        eprintln!("listening on loopback only: map changes need no token");
    }
    if config.web_dir.is_none() {
        eprintln!(
            "warning: the editor is not built (web/dist missing); run `bash run.sh` to build and serve it"
        );
    }
    remove_temp_files(&config);
    let state = AppState::new(config).with_recorder()?;
    if let Some(r) = &state.recorder {
        match r.web_viewer_ports() {
            Some((grpc, web)) => {
                let host = &state.config.rerun_web.bind_ip;
                eprintln!(
                    "Rerun web viewer on http://{host}:{web}/?url=rerun%2Bhttp://{host}:{grpc}/proxy (each localization is its own recording)"
                );
                if !state.config.addr.ip().is_loopback()
                    && host
                        .parse::<std::net::IpAddr>()
                        .is_ok_and(|ip| ip.is_loopback())
                {
                    eprintln!(
                        "note: the Rerun viewer and its gRPC stream have no token, so they stay on {host} although the editor listens on {}; pass --rerun-bind <ip> to expose them",
                        state.config.addr
                    );
                }
            }
            None => eprintln!("recording every localization to {:?}", state.config.rerun),
        }
    }
    serve_on(listener, Arc::new(state), shutdown_signal()).await?;
    Ok(())
}

/// Ctrl-C (SIGINT), or SIGTERM on Unix (systemd's, Docker's and Kubernetes' stop signal):
/// either stops the server gracefully.
async fn shutdown_signal() {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{SignalKind, signal};
        if let Ok(mut term) = signal(SignalKind::terminate()) {
            tokio::select! {
                _ = tokio::signal::ctrl_c() => {}
                _ = term.recv() => {}
            }
            return;
        }
    }
    let _ = tokio::signal::ctrl_c().await;
}

/// What interrupted saves left in the map directories (a crash between writing a
/// temporary file and renaming it).
fn remove_temp_files(config: &ServerConfig) {
    let Ok(entries) = std::fs::read_dir(&config.maps_dir) else {
        return;
    };
    for dir in entries
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.is_dir())
    {
        match vlgloc_core::map::versions::remove_temp_files(&dir) {
            Ok(removed) => {
                for p in removed {
                    tracing::info!("removed {}, left by an interrupted save", p.display());
                }
            }
            Err(e) => tracing::warn!("cleaning {}: {e}", dir.display()),
        }
    }
}

/// Serve `state`'s router on `listener` until `shutdown` completes, then let open
/// connections finish (at most 10 s).
pub async fn serve_on(
    listener: TcpListener,
    state: Arc<AppState>,
    shutdown: impl Future<Output = ()>,
) -> std::io::Result<()> {
    let limits = state.config.limits.clone();
    let service = TowerToHyperService::new(api::router(state));
    let mut http = hyper::server::conn::http1::Builder::new();
    http.timer(TokioTimer::new())
        .header_read_timeout(limits.header_timeout)
        .max_buf_size(64 * 1024);
    let connections = Arc::new(Semaphore::new(limits.max_connections));
    // A connection is closed after this long whatever it does (a client that never reads
    // its response holds a slot no longer than this).
    let lifetime = (limits.request_timeout * 10).max(Duration::from_secs(60));
    let graceful = GracefulShutdown::new();
    tokio::pin!(shutdown);
    loop {
        let (stream, peer) = tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok(a) => a,
                Err(e) => {
                    // Out of file descriptors and the like: back off instead of spinning.
                    tracing::warn!("accept: {e}");
                    tokio::time::sleep(Duration::from_millis(50)).await;
                    continue;
                }
            },
            () = &mut shutdown => break,
        };
        let Ok(permit) = connections.clone().try_acquire_owned() else {
            tracing::warn!(
                "refused a connection from {peer}: {} are open (--max-connections)",
                limits.max_connections
            );
            tokio::spawn(refuse(stream, limits.max_connections));
            continue;
        };
        let _ = stream.set_nodelay(true);
        let conn = http.serve_connection(TokioIo::new(stream), service.clone());
        let watched = graceful.watch(conn);
        tokio::spawn(async move {
            let _permit = permit;
            match tokio::time::timeout(lifetime, watched).await {
                Ok(Err(e)) => tracing::debug!("connection from {peer}: {e}"),
                Err(_) => tracing::debug!("connection from {peer} closed after {lifetime:?}"),
                Ok(Ok(())) => {}
            }
        });
    }
    drop(listener);
    tokio::select! {
        () = graceful.shutdown() => {}
        () = tokio::time::sleep(Duration::from_secs(10)) => {
            tracing::warn!("connections still open after 10 s; closing");
        }
    }
    Ok(())
}

/// Answer a connection beyond the cap with a 503 problem and close it.
async fn refuse(mut stream: tokio::net::TcpStream, max: usize) {
    let body = serde_json::json!({
        "type": "about:blank",
        "title": "Service Unavailable",
        "status": 503,
        "error": "busy",
        "detail": format!("the server has {max} connections open (--max-connections); retry shortly"),
    })
    .to_string();
    let response = format!(
        "HTTP/1.1 503 Service Unavailable\r\nContent-Type: {PROBLEM_JSON}\r\nRetry-After: 1\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
    let _ = tokio::time::timeout(Duration::from_secs(2), async {
        let _ = stream.write_all(response.as_bytes()).await;
        let _ = stream.shutdown().await;
    })
    .await;
}
