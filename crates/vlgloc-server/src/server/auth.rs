//! The tokens: map changes carry `Authorization: Bearer <token>` when an edit token is
//! configured. The edit token may change anything; the optional label-only token
//! (`--label-token`) may relabel footprints and nothing else, which the save path enforces
//! against the version on disk ([`vlgloc_core::map::versions::SavePolicy`]). Tokens are compared
//! in constant time (their SHA-256 digests, so neither content nor length leaks through
//! timing) and never logged.

use super::AppState;
use super::error::ApiError;
use axum::http::{HeaderMap, StatusCode, header};
use sha2::{Digest, Sha256};
use subtle::ConstantTimeEq;
use vlgloc_core::map::versions::SavePolicy;

/// Who is asking to change a map.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// The edit token, or no token configured: any change.
    Edit,
    /// The label-only token: relabelling only.
    LabelOnly,
}

impl Role {
    pub fn save_policy(self) -> SavePolicy {
        match self {
            Role::Edit => SavePolicy::Any,
            Role::LabelOnly => SavePolicy::LabelsOnly,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Role::Edit => "edit",
            Role::LabelOnly => "label",
        }
    }
}

/// Map changes need a token when an edit token is configured; which one decides the role.
pub fn authorize(state: &AppState, headers: &HeaderMap) -> Result<Role, ApiError> {
    let Some(token) = &state.config.edit_token else {
        return Ok(Role::Edit);
    };
    let given = headers
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(bearer);
    // Both comparisons always run, so timing does not tell which token was close.
    let edit = given.is_some_and(|g| tokens_match(g, token));
    let label = match (&state.config.label_token, given) {
        (Some(t), Some(g)) => tokens_match(g, t),
        _ => false,
    };
    if edit {
        Ok(Role::Edit)
    } else if label {
        Ok(Role::LabelOnly)
    } else {
        let detail = if state.config.label_token.is_some() {
            "changing a map needs the edit token or the label-only token: Authorization: Bearer <token>"
        } else {
            "changing a map needs the edit token: Authorization: Bearer <token>"
        };
        Err(ApiError::new(
            StatusCode::UNAUTHORIZED,
            "unauthorized",
            detail,
        ))
    }
}

/// The role a request's token would have, without refusing: `None` when a token is needed
/// and this one is missing or wrong (for `GET /api/auth`, so the editor can tell staff what
/// they may do before they try).
pub fn role_of(state: &AppState, headers: &HeaderMap) -> Option<Role> {
    authorize(state, headers).ok()
}

/// `GET /api/auth`: whether changes need a token, and what this request's token may do
/// (`"edit"`, `"label"`, or null when it is missing or wrong).
pub(super) async fn role(
    axum::extract::State(state): axum::extract::State<std::sync::Arc<AppState>>,
    headers: HeaderMap,
) -> axum::Json<serde_json::Value> {
    axum::Json(serde_json::json!({
        "token_required": state.config.edit_token.is_some(),
        "label_token": state.config.label_token.is_some(),
        "role": role_of(&state, &headers).map(Role::name),
    }))
}

/// The credentials of `Bearer <token>` (the scheme is case-insensitive).
fn bearer(value: &str) -> Option<&str> {
    let (scheme, token) = value.trim().split_once(' ')?;
    scheme.eq_ignore_ascii_case("bearer").then(|| token.trim())
}

pub fn tokens_match(given: &str, expected: &str) -> bool {
    let (a, b) = (
        Sha256::digest(given.as_bytes()),
        Sha256::digest(expected.as_bytes()),
    );
    bool::from(a.as_slice().ct_eq(b.as_slice()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bearer_tokens() {
        assert_eq!(bearer("Bearer abc"), Some("abc"));
        assert_eq!(bearer("bearer  abc "), Some("abc"));
        assert_eq!(bearer("Basic abc"), None);
        assert!(tokens_match("abc", "abc"));
        assert!(!tokens_match("abc", "abcd"));
        assert!(!tokens_match("", "abc"));
    }
}
