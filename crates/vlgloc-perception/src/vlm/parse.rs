//! Reading the list of names out of a model's answer, whether or not the server honoured the
//! JSON schema: JSON (`{"objects": [...]}`, a bare array, or any object holding one array of
//! strings), JSON inside code fences or surrounded by prose, truncated JSON (its quoted
//! strings), and free text lists (comma, semicolon, newline or bullet separated; "and").
//! With `--vlm-extents` each name may come with its horizontal extent `[u0, u1]`: objects
//! `{"label": …, "extent": [u0, u1]}` (also `name`/`object`, `box`/`bbox`/`x`/`range`), a
//! map `{"snack": [u0, u1]}`, or text such as `snack [0.1, 0.3]`.

use serde_json::Value;

/// How the answer was read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AnswerFormat {
    /// The whole answer was the requested JSON object.
    Schema,
    /// JSON of another shape, in code fences or among prose.
    Json,
    /// JSON that did not parse (e.g. truncated); its quoted strings were taken.
    BrokenJson,
    /// A free-text list.
    Text,
    /// Nothing (an empty answer, or "none").
    Empty,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ParsedAnswer {
    pub names: Vec<String>,
    /// `extents[j]`: the raw `[u0, u1]` given with `names[j]`, if any (not yet validated);
    /// empty when no name has one.
    pub extents: Vec<Option<[f64; 2]>>,
    pub format: AnswerFormat,
}

/// Names with their raw extents, while reading an answer.
type Entries = Vec<(String, Option<[f64; 2]>)>;

/// The member name the schema asks for.
pub const OBJECTS_KEY: &str = "objects";

/// The `response_format` of a request: an object with one member `objects`, an array whose
/// items are the label enum.
pub fn response_format(labels: &[String]) -> Value {
    serde_json::json!({
        "type": "json_schema",
        "json_schema": {
            "name": "visible_objects",
            "strict": true,
            "schema": {
                "type": "object",
                "properties": {
                    OBJECTS_KEY: {
                        "type": "array",
                        "items": {"type": "string", "enum": labels},
                    }
                },
                "required": [OBJECTS_KEY],
                "additionalProperties": false,
            }
        }
    })
}

/// The `response_format` of a request that also asks for extents (`--vlm-extents`): an
/// object with one member `objects`, an array of `{"label": <label enum>, "extent": [u0,
/// u1]}`.
pub fn response_format_with_extents(labels: &[String]) -> Value {
    serde_json::json!({
        "type": "json_schema",
        "json_schema": {
            "name": "visible_objects_with_extents",
            "strict": true,
            "schema": {
                "type": "object",
                "properties": {
                    OBJECTS_KEY: {
                        "type": "array",
                        "items": {
                            "type": "object",
                            "properties": {
                                "label": {"type": "string", "enum": labels},
                                "extent": {
                                    "type": "array",
                                    "items": {"type": "number"},
                                    "minItems": 2,
                                    "maxItems": 2,
                                },
                            },
                            "required": ["label", "extent"],
                            "additionalProperties": false,
                        },
                    }
                },
                "required": [OBJECTS_KEY],
                "additionalProperties": false,
            }
        }
    })
}

/// `[u0, u1]` of two numbers.
fn pair(v: &Value) -> Option<[f64; 2]> {
    match v.as_array()?.as_slice() {
        [a, b] => Some([a.as_f64()?, b.as_f64()?]),
        _ => None,
    }
}

/// Names in a JSON value, each with its extent when given: an array of strings or objects,
/// an object's `objects` (or its only array member), a map of names to extents, or a single
/// string.
fn names_in_json(v: &Value) -> Option<Entries> {
    match v {
        Value::Array(items) => Some(
            items
                .iter()
                .filter_map(|i| match i {
                    Value::String(s) => Some((s.clone(), None)),
                    // [{"name": "snack", "extent": [0.1, 0.3]}, ...]
                    Value::Object(o) => ["name", "label", "object"]
                        .iter()
                        .find_map(|k| o.get(*k).and_then(Value::as_str))
                        .map(|n| {
                            let extent = ["extent", "box", "bbox", "x", "range"]
                                .iter()
                                .find_map(|k| o.get(*k).and_then(pair));
                            (n.to_string(), extent)
                        }),
                    _ => None,
                })
                .collect(),
        ),
        Value::Object(o) => {
            if let Some(v) = o.get(OBJECTS_KEY) {
                return names_in_json(v);
            }
            // {"snack": [0.1, 0.3], "drink": [0.5, 0.9]}
            if !o.is_empty() && o.values().all(|v| pair(v).is_some()) {
                return Some(o.iter().map(|(k, v)| (k.clone(), pair(v))).collect());
            }
            let arrays: Vec<&Value> = o.values().filter(|v| v.is_array()).collect();
            match arrays.as_slice() {
                [one] => names_in_json(one),
                _ => None,
            }
        }
        Value::String(s) => Some(vec![(s.clone(), None)]),
        Value::Null => Some(vec![]),
        _ => None,
    }
}

/// Free text with extents in brackets: `snack [0.1, 0.3], drink [0.5, 0.7]` (the names are
/// what stands between the brackets); `None` when no bracket holds two numbers.
fn located_text(text: &str) -> Option<Entries> {
    let mut out = vec![];
    let mut rest = text;
    let mut name_start = 0usize;
    let mut consumed = 0usize;
    while let Some(open) = rest.find(['[', '(']) {
        let close_char = if rest.as_bytes()[open] == b'[' {
            ']'
        } else {
            ')'
        };
        let Some(len) = rest[open..].find(close_char) else {
            break;
        };
        let inner = &rest[open + 1..open + len];
        let nums: Vec<f64> = inner
            .split([',', ';', '-', '–'])
            .map(|t| t.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .unwrap_or_default();
        let at = consumed + open;
        if nums.len() == 2 {
            let name = text[name_start..at]
                .trim()
                .trim_start_matches([',', ';', '.', '\n'])
                .trim();
            let names = text_list(name);
            if let Some(last) = names.last() {
                for n in &names[..names.len() - 1] {
                    out.push((n.clone(), None));
                }
                out.push((last.clone(), Some([nums[0], nums[1]])));
            }
            name_start = at + len + 1;
        }
        consumed += open + len + 1;
        rest = &text[consumed..];
    }
    if out.iter().all(|(_, e)| e.is_none()) {
        return None;
    }
    out.extend(
        text_list(&text[name_start..])
            .into_iter()
            .map(|n| (n, None)),
    );
    Some(out)
}

/// Contents of fenced code blocks (```json … ```).
fn fenced_blocks(text: &str) -> Vec<&str> {
    let mut out = vec![];
    let mut rest = text;
    while let Some(start) = rest.find("```") {
        let after = &rest[start + 3..];
        // Skip the info string (e.g. `json`) up to the end of the line.
        let body_start = after.find('\n').map(|i| i + 1).unwrap_or(0);
        let body = &after[body_start..];
        match body.find("```") {
            Some(end) => {
                out.push(&body[..end]);
                rest = &body[end + 3..];
            }
            None => {
                out.push(body);
                break;
            }
        }
    }
    out
}

/// The first balanced `{…}` or `[…]` span that parses as JSON holding names.
fn embedded_json(text: &str) -> Option<Entries> {
    let bytes = text.as_bytes();
    for (start, &b) in bytes.iter().enumerate() {
        if b != b'{' && b != b'[' {
            continue;
        }
        let (open, close) = if b == b'{' {
            (b'{', b'}')
        } else {
            (b'[', b']')
        };
        let mut depth = 0usize;
        let mut in_str = false;
        let mut escaped = false;
        for (i, &c) in bytes.iter().enumerate().skip(start) {
            if in_str {
                match c {
                    _ if escaped => escaped = false,
                    b'\\' => escaped = true,
                    b'"' => in_str = false,
                    _ => {}
                }
                continue;
            }
            match c {
                b'"' => in_str = true,
                _ if c == open => depth += 1,
                _ if c == close => {
                    depth -= 1;
                    if depth == 0 {
                        if let Ok(v) = serde_json::from_str::<Value>(&text[start..=i])
                            && let Some(n) = names_in_json(&v)
                        {
                            return Some(n);
                        }
                        break;
                    }
                }
                _ => {}
            }
        }
    }
    None
}

/// Double-quoted strings of broken JSON, leaving out object keys.
fn quoted_strings(text: &str) -> Vec<String> {
    let mut out = vec![];
    let chars: Vec<char> = text.chars().collect();
    let mut i = 0;
    while i < chars.len() {
        if chars[i] != '"' {
            i += 1;
            continue;
        }
        let mut s = String::new();
        let mut j = i + 1;
        let mut closed = false;
        while j < chars.len() {
            match chars[j] {
                '\\' if j + 1 < chars.len() => {
                    s.push(chars[j + 1]);
                    j += 2;
                    continue;
                }
                '"' => {
                    closed = true;
                    break;
                }
                c => s.push(c),
            }
            j += 1;
        }
        let next = chars[(j + 1).min(chars.len())..]
            .iter()
            .find(|c| !c.is_whitespace());
        if closed && next != Some(&':') {
            out.push(s);
        }
        i = j + 1;
    }
    out
}

fn is_none_answer(s: &str) -> bool {
    let f = super::matching::fold(s);
    matches!(
        f.as_str(),
        "" | "none" | "nothing" | "n a" | "no objects" | "no object" | "null" | "empty"
    ) || f.starts_with("none of the")
        || f.starts_with("no objects")
        || f.starts_with("i don t see any")
        || f.starts_with("there are no")
}

/// Split a free-text answer into names.
fn text_list(text: &str) -> Vec<String> {
    let mut names = vec![];
    for line in text.lines() {
        let line = line.trim();
        // Drop a lead-in such as "Visible objects:".
        let line = match line.rsplit_once(':') {
            Some((_, tail)) if !tail.trim().is_empty() => tail,
            Some(_) => continue,
            None => line,
        };
        for part in line.split([',', ';', '|']) {
            for piece in split_and(part) {
                let p = piece
                    .trim()
                    .trim_start_matches(|c: char| {
                        c == '-'
                            || c == '*'
                            || c == '•'
                            || c.is_ascii_digit()
                            || c == '.'
                            || c == ')'
                            || c.is_whitespace()
                    })
                    .trim_matches(|c: char| {
                        c.is_whitespace()
                            || matches!(
                                c,
                                '"' | '\'' | '`' | '.' | '[' | ']' | '(' | ')' | '{' | '}'
                            )
                    });
                if !p.is_empty() && !is_none_answer(p) {
                    names.push(p.to_string());
                }
            }
        }
    }
    names
}

/// "a and b" → ["a", "b"] (only " and " as a whole word).
fn split_and(s: &str) -> Vec<&str> {
    let mut out = vec![];
    let mut rest = s;
    loop {
        let lower = rest.to_lowercase();
        match lower.find(" and ") {
            Some(i) => {
                out.push(&rest[..i]);
                rest = &rest[i + 5..];
            }
            None => {
                let t = rest.trim_start();
                out.push(t.strip_prefix("and ").unwrap_or(t));
                return out;
            }
        }
    }
}

/// Read the names (and any extents) out of an answer.
pub fn parse_answer(raw: &str) -> ParsedAnswer {
    let text = raw.trim();
    let done = |entries: Entries, format| {
        let (names, extents): (Vec<String>, Vec<Option<[f64; 2]>>) = entries.into_iter().unzip();
        ParsedAnswer {
            format: if names.is_empty() {
                AnswerFormat::Empty
            } else {
                format
            },
            extents: if extents.iter().any(Option::is_some) {
                extents
            } else {
                vec![]
            },
            names,
        }
    };
    let plain = |names: Vec<String>| names.into_iter().map(|n| (n, None)).collect::<Entries>();
    if is_none_answer(text) {
        return done(vec![], AnswerFormat::Empty);
    }
    if let Ok(v) = serde_json::from_str::<Value>(text) {
        let schema = v.get(OBJECTS_KEY).is_some_and(Value::is_array);
        if let Some(n) = names_in_json(&v) {
            return done(
                n,
                if schema {
                    AnswerFormat::Schema
                } else {
                    AnswerFormat::Json
                },
            );
        }
    }
    for block in fenced_blocks(text) {
        if let Ok(v) = serde_json::from_str::<Value>(block.trim())
            && let Some(n) = names_in_json(&v)
        {
            return done(n, AnswerFormat::Json);
        }
    }
    // `snack [0.1, 0.3], drink [0.5, 0.9]`: prose with extents, no JSON object.
    if !text.contains('{')
        && !text.starts_with('[')
        && let Some(entries) = located_text(text)
    {
        return done(entries, AnswerFormat::Text);
    }
    if let Some(n) = embedded_json(text) {
        return done(n, AnswerFormat::Json);
    }
    let unfenced: String = if text.contains("```") {
        fenced_blocks(text).join("\n")
    } else {
        text.to_string()
    };
    let t = unfenced.trim();
    if t.starts_with('{') || t.starts_with('[') {
        return done(plain(quoted_strings(t)), AnswerFormat::BrokenJson);
    }
    done(plain(text_list(t)), AnswerFormat::Text)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(raw: &str) -> (Vec<String>, AnswerFormat) {
        let p = parse_answer(raw);
        (p.names, p.format)
    }

    #[test]
    fn schema_json_and_fences() {
        assert_eq!(
            names(r#"{"objects": ["snack", "drink"]}"#),
            (vec!["snack".into(), "drink".into()], AnswerFormat::Schema)
        );
        assert_eq!(names(r#"["gum"]"#).0, vec!["gum"]);
        assert_eq!(
            names("Here you go:\n```json\n{\"visible\": [\"bread\"]}\n```").0,
            vec!["bread"]
        );
        assert_eq!(
            names(r#"Sure! {"objects": ["rice ball"]} Hope that helps."#).0,
            vec!["rice ball"]
        );
        assert_eq!(names(r#"{"objects": []}"#).1, AnswerFormat::Empty);
    }

    #[test]
    fn extents_in_json_and_text() {
        let p = parse_answer(
            r#"{"objects": [{"label": "snack", "extent": [0.1, 0.3]}, {"label": "drink", "extent": [0.5, 0.9]}]}"#,
        );
        assert_eq!(p.format, AnswerFormat::Schema);
        assert_eq!(p.names, vec!["snack", "drink"]);
        assert_eq!(p.extents, vec![Some([0.1, 0.3]), Some([0.5, 0.9])]);
        let p = parse_answer("```json\n{\"snack\": [0.1, 0.3], \"gum\": [0.6, 0.7]}\n```");
        assert_eq!(p.names, vec!["snack", "gum"]);
        assert_eq!(p.extents, vec![Some([0.1, 0.3]), Some([0.6, 0.7])]);
        let p = parse_answer(r#"[{"name": "bread", "bbox": [0.2, 0.4]}, "gum"]"#);
        assert_eq!(p.extents, vec![Some([0.2, 0.4]), None]);
        let p = parse_answer("Visible: snack [0.10, 0.30], drink (0.5, 0.9) and gum");
        assert_eq!(p.names, vec!["snack", "drink", "gum"]);
        assert_eq!(p.extents, vec![Some([0.1, 0.3]), Some([0.5, 0.9]), None]);
        // Without extents nothing changes.
        let p = parse_answer(r#"{"objects": ["snack"]}"#);
        assert!(p.extents.is_empty());
        let p = parse_answer("snack, drink (2 shelves) and gum");
        assert_eq!(p.names.len(), 3);
        assert!(p.extents.is_empty());
    }

    #[test]
    fn broken_json_keeps_its_strings() {
        assert_eq!(
            names(r#"{"objects": ["snack", "cup noodle""#),
            (
                vec!["snack".into(), "cup noodle".into()],
                AnswerFormat::BrokenJson
            )
        );
    }

    #[test]
    fn free_text_lists() {
        assert_eq!(
            names("snack, drink and gum.").0,
            vec!["snack", "drink", "gum"]
        );
        assert_eq!(
            names("Visible objects:\n- Snack\n- Cup noodle\n2. bread").0,
            vec!["Snack", "Cup noodle", "bread"]
        );
        assert_eq!(
            names("Visible: register; microwave oven").0,
            vec!["register", "microwave oven"]
        );
        assert_eq!(names("").1, AnswerFormat::Empty);
        assert_eq!(names("None.").1, AnswerFormat::Empty);
        assert_eq!(
            names("None of the objects are visible.").0,
            Vec::<String>::new()
        );
    }
}
