//! `If-Match` (RFC 9110 §13.1.1): `*`, or a comma-separated list of entity tags, compared
//! strongly, so a weak tag (`W/"…"`) never matches. Several `If-Match` lines form one list.
//! A bare version without quotes is accepted as a strong tag, as earlier clients sent it.

use super::error::ApiError;
use axum::http::{HeaderMap, StatusCode, header};
use vlgloc_core::map::versions::BasedOn;

/// The versions a change may replace, or 428 when the request has no `If-Match`.
pub fn required_if_match(headers: &HeaderMap, what: &str) -> Result<BasedOn, ApiError> {
    if_match(headers)?.ok_or_else(|| {
        ApiError::new(
            StatusCode::PRECONDITION_REQUIRED,
            "precondition_required",
            format!("{what} needs If-Match: \"<version>\" (the ETag of GET /api/maps/{{name}}) so that a stale change cannot overwrite someone else's"),
        )
    })
}

/// The parsed `If-Match`, `None` when absent; 400 when malformed.
pub fn if_match(headers: &HeaderMap) -> Result<Option<BasedOn>, ApiError> {
    let mut tags = vec![];
    let mut any = false;
    let mut present = false;
    for value in headers.get_all(header::IF_MATCH) {
        present = true;
        let text = value
            .to_str()
            .map_err(|_| ApiError::bad_request("If-Match is not visible ASCII"))?;
        for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            match parse_item(item) {
                Some(Item::Any) => any = true,
                Some(Item::Strong(t)) => tags.push(t.to_string()),
                Some(Item::Weak) => {}
                None => {
                    return Err(ApiError::bad_request(format!(
                        "If-Match: {item:?} is not an entity tag; send \"<version>\" (quoted) or *"
                    )));
                }
            }
        }
    }
    Ok(present.then_some(if any {
        BasedOn::Any
    } else {
        BasedOn::OneOf(tags)
    }))
}

enum Item<'a> {
    Any,
    Strong(&'a str),
    /// Never matches under the strong comparison.
    Weak,
}

fn parse_item(item: &str) -> Option<Item<'_>> {
    if item == "*" {
        return Some(Item::Any);
    }
    // etagc: %x21 / %x23-7E / obs-text (no DQUOTE, no space).
    fn quoted(s: &str) -> Option<&str> {
        let etagc = |b: u8| b == 0x21 || (0x23..=0x7E).contains(&b) || b >= 0x80;
        s.strip_prefix('"')
            .and_then(|s| s.strip_suffix('"'))
            .filter(|inner| inner.bytes().all(etagc))
    }
    if let Some(rest) = item.strip_prefix("W/") {
        return quoted(rest).map(|_| Item::Weak);
    }
    if let Some(tag) = quoted(item) {
        return Some(Item::Strong(tag));
    }
    let bare = !item.is_empty()
        && item
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'-' | b'_' | b'.'));
    bare.then_some(Item::Strong(item))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(values: &[&str]) -> Result<Option<BasedOn>, u16> {
        let mut h = HeaderMap::new();
        for v in values {
            h.append(header::IF_MATCH, v.parse().unwrap());
        }
        if_match(&h).map_err(|e| e.status.as_u16())
    }

    #[test]
    fn tags_lists_stars_and_weak_tags() {
        assert_eq!(parse(&[]), Ok(None));
        assert_eq!(parse(&["\"ab\""]), Ok(Some(BasedOn::version("ab"))));
        assert_eq!(parse(&["ab12"]), Ok(Some(BasedOn::version("ab12"))));
        assert_eq!(parse(&["*"]), Ok(Some(BasedOn::Any)));
        assert_eq!(
            parse(&["\"a\", W/\"b\"", "\"c\""]),
            Ok(Some(BasedOn::OneOf(vec!["a".into(), "c".into()])))
        );
        assert_eq!(parse(&["W/\"b\""]), Ok(Some(BasedOn::OneOf(vec![]))));
        assert_eq!(parse(&["not a tag"]), Err(400));
        assert_eq!(parse(&["\"unterminated"]), Err(400));
    }
}
