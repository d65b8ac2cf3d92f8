//! Binding and serving.

use super::{AppState, ServerConfig, api};
use std::sync::Arc;

/// Bind and serve until Ctrl-C. Refuses a non-loopback address without an edit token.
pub async fn serve(config: ServerConfig) -> anyhow::Result<()> {
    if !config.addr.ip().is_loopback() && config.edit_token.is_none() {
        anyhow::bail!(
            "refusing to listen on {} without an edit token: pass --edit-token or set VLGLOC_EDIT_TOKEN (map changes will need it; reading will not)",
            config.addr
        );
    }
    let listener = tokio::net::TcpListener::bind(config.addr).await?;
    let local = listener.local_addr()?;
    eprintln!(
        "vlgloc editor on http://{local}/ (maps from {})",
        config.maps_dir.display()
    );
    if config.edit_token.is_some() {
        eprintln!(
            "map changes need the edit token (Authorization: Bearer …); reading and localizing do not"
        );
    } else {
        eprintln!("listening on loopback only: map changes need no token");
    }
    if config.web_dir.is_none() {
        eprintln!(
            "warning: the editor is not built (web/dist missing); run `bash run.sh` to build and serve it"
        );
    }
    let state = AppState::new(config).with_recorder()?;
    if let Some(r) = &state.recorder {
        match r.web_viewer_ports() {
            Some((grpc, web)) => eprintln!(
                "Rerun web viewer on http://{host}:{web}/?url=rerun%2Bhttp://{host}:{grpc}/proxy (each localization is its own recording)",
                host = state.config.rerun_web.bind_ip
            ),
            None => eprintln!("recording every localization to {:?}", state.config.rerun),
        }
    }
    let app = api::router(Arc::new(state));
    axum::serve(listener, app)
        .with_graceful_shutdown(async {
            let _ = tokio::signal::ctrl_c().await;
        })
        .await?;
    Ok(())
}
