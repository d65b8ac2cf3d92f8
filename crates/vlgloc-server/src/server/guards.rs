//! What stops a web page from using the server through the visitor's browser:
//!
//! - **Host** (421): a request must be addressed to the bound address, to `localhost` when
//!   bound to loopback, or to a configured `--allowed-host`. A DNS-rebinding page reaches
//!   the server under its own name and is refused.
//! - **Origin** (403): a request that changes something (any method but GET, HEAD and
//!   OPTIONS) from a browser must come from the server's own origin or an
//!   `--allowed-origin`; `Sec-Fetch-Site: cross-site` is refused too. Clients that are not
//!   browsers send neither header and are unaffected.
//! - **Content-Type** (415, checked per route): a cross-site HTML form can only send
//!   `text/plain`, form-urlencoded or multipart bodies, so JSON routes insist on JSON.

use super::AppState;
use super::error::ApiError;
use axum::extract::{Request, State};
use axum::http::{HeaderMap, Method, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use std::net::{IpAddr, SocketAddr};
use std::sync::Arc;

/// The Host and Origin checks, as middleware.
pub async fn browser_guard(
    State(state): State<Arc<AppState>>,
    request: Request,
    next: Next,
) -> Response {
    let host = request
        .headers()
        .get(header::HOST)
        .and_then(|v| v.to_str().ok())
        .map(str::to_string)
        .or_else(|| request.uri().authority().map(|a| a.to_string()));
    let Some(host) =
        host.filter(|h| host_allowed(h, state.config.addr, &state.config.allowed_hosts))
    else {
        return ApiError::new(
            StatusCode::MISDIRECTED_REQUEST,
            "misdirected_request",
            format!(
                "this server answers requests for {} (and the names given with --allowed-host), not for the Host this request named",
                state.config.addr
            ),
        )
        .into_response();
    };
    if changes_state(request.method())
        && let Err(e) = origin_allowed(request.headers(), &host, &state.config.allowed_origins)
    {
        return e.into_response();
    }
    next.run(request).await
}

fn changes_state(method: &Method) -> bool {
    !matches!(*method, Method::GET | Method::HEAD | Method::OPTIONS)
}

/// `host[:port]` (IPv6 in brackets) into its parts.
fn split_host(host: &str) -> Option<(&str, Option<u16>)> {
    let host = host.trim();
    if let Some(rest) = host.strip_prefix('[') {
        let (ip, after) = rest.split_once(']')?;
        return match after.strip_prefix(':') {
            Some(p) => Some((ip, Some(p.parse().ok()?))),
            None if after.is_empty() => Some((ip, None)),
            None => None,
        };
    }
    match host.rsplit_once(':') {
        Some((name, p)) => Some((name, Some(p.parse().ok()?))),
        None => Some((host, None)),
    }
}

pub fn host_allowed(host: &str, bound: SocketAddr, allowed: &[String]) -> bool {
    let Some((name, port)) = split_host(host) else {
        return false;
    };
    if name.is_empty() {
        return false;
    }
    for a in allowed {
        match split_host(a) {
            Some((n, None)) if n.eq_ignore_ascii_case(name) => return true,
            Some((n, Some(p))) if n.eq_ignore_ascii_case(name) && Some(p) == port => {
                return true;
            }
            _ => {}
        }
    }
    let port_ok = port.unwrap_or(80) == bound.port();
    if let Ok(ip) = name.parse::<IpAddr>() {
        // An address literal cannot be rebound to another host by DNS.
        return port_ok
            && (bound.ip().is_unspecified()
                || ip == bound.ip()
                || (ip.is_loopback() && bound.ip().is_loopback()));
    }
    let localhost =
        name.eq_ignore_ascii_case("localhost") || name.to_ascii_lowercase().ends_with(".localhost");
    localhost && port_ok && (bound.ip().is_loopback() || bound.ip().is_unspecified())
}

fn origin_allowed(headers: &HeaderMap, host: &str, allowed: &[String]) -> Result<(), ApiError> {
    let refuse = |why: String| {
        Err(ApiError::new(
            StatusCode::FORBIDDEN,
            "cross_origin",
            format!(
                "{why}; pages of other origins may not change maps or localize (the server's operator can allow an origin with --allowed-origin)"
            ),
        ))
    };
    if let Some(origin) = headers.get(header::ORIGIN) {
        let origin = origin.to_str().unwrap_or("").trim();
        let own = [format!("http://{host}"), format!("https://{host}")];
        if own.iter().any(|o| o.eq_ignore_ascii_case(origin))
            || allowed
                .iter()
                .any(|a| a.trim_end_matches('/').eq_ignore_ascii_case(origin))
        {
            return Ok(());
        }
        return refuse(format!("the request comes from the page origin {origin:?}"));
    }
    match headers.get("sec-fetch-site").and_then(|v| v.to_str().ok()) {
        Some(site @ ("cross-site" | "same-site")) => {
            refuse(format!("the browser says the request is {site}"))
        }
        _ => Ok(()),
    }
}

/// The media type of a request (`application/json` of `application/json; charset=utf-8`),
/// lower-cased.
pub fn media_type(headers: &HeaderMap) -> Option<String> {
    headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .map(|v| {
            v.split(';')
                .next()
                .unwrap_or("")
                .trim()
                .to_ascii_lowercase()
        })
}

/// `application/json` or any `application/*+json` (such as `application/geo+json`).
pub fn is_json(media_type: &str) -> bool {
    media_type == "application/json"
        || (media_type.starts_with("application/") && media_type.ends_with("+json"))
}

/// Whether a request that takes JSON or camera images is a multipart upload; 415 when it is
/// neither (the localize and tracking-frame routes).
pub fn json_or_multipart(headers: &HeaderMap) -> Result<bool, ApiError> {
    let media = media_type(headers);
    let is_multipart = media.as_deref() == Some("multipart/form-data");
    if !is_multipart && !media.as_deref().is_some_and(is_json) {
        return Err(unsupported_media_type(
            media.as_deref(),
            "application/json or multipart/form-data",
        ));
    }
    Ok(is_multipart)
}

/// 415 naming what the route takes.
pub fn unsupported_media_type(got: Option<&str>, wanted: &str) -> ApiError {
    ApiError::new(
        StatusCode::UNSUPPORTED_MEDIA_TYPE,
        "unsupported_media_type",
        format!(
            "this route takes {wanted}, not {}",
            got.map_or_else(
                || "a body without Content-Type".to_string(),
                |t| format!("{t:?}")
            )
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hosts() {
        let lo: SocketAddr = "127.0.0.1:8080".parse().unwrap();
        let any: SocketAddr = "0.0.0.0:8080".parse().unwrap();
        let allowed = vec!["maps.example".to_string(), "proxy:443".to_string()];
        assert!(host_allowed("127.0.0.1:8080", lo, &[]));
        assert!(host_allowed("localhost:8080", lo, &[]));
        assert!(host_allowed("[::1]:8080", lo, &[]));
        assert!(!host_allowed("127.0.0.1:9999", lo, &[]));
        assert!(!host_allowed("attacker.example:8080", lo, &[]));
        assert!(!host_allowed(
            "localhost:8080",
            "192.168.1.5:8080".parse().unwrap(),
            &[]
        ));
        assert!(host_allowed("192.168.1.5:8080", any, &[]));
        assert!(host_allowed("maps.example", any, &allowed));
        assert!(host_allowed("MAPS.example:8443", any, &allowed));
        assert!(host_allowed("proxy:443", any, &allowed));
        assert!(!host_allowed("proxy:80", any, &allowed));
        assert!(!host_allowed("", lo, &[]));
    }

    #[test]
    fn origins() {
        let mut h = HeaderMap::new();
        assert!(origin_allowed(&h, "127.0.0.1:8080", &[]).is_ok());
        h.insert(header::ORIGIN, "http://127.0.0.1:8080".parse().unwrap());
        assert!(origin_allowed(&h, "127.0.0.1:8080", &[]).is_ok());
        h.insert(header::ORIGIN, "https://evil.example".parse().unwrap());
        assert!(origin_allowed(&h, "127.0.0.1:8080", &[]).is_err());
        assert!(origin_allowed(&h, "127.0.0.1:8080", &["https://evil.example/".into()]).is_ok());
        h.insert(header::ORIGIN, "null".parse().unwrap());
        assert!(origin_allowed(&h, "127.0.0.1:8080", &[]).is_err());
        let mut h = HeaderMap::new();
        h.insert("sec-fetch-site", "cross-site".parse().unwrap());
        assert!(origin_allowed(&h, "127.0.0.1:8080", &[]).is_err());
        assert_eq!(media_type(&HeaderMap::new()), None);
        assert!(is_json("application/geo+json") && !is_json("text/plain"));
    }
}
