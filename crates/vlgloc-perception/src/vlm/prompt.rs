//! The paper's prompt, and the one instruction added to it when extents are asked for.

/// The paper's prompt; `[OBJECT LIST]` is replaced by the labels.
pub const PROMPT_TEMPLATE: &str = "You are an image recognition assistant. From the list below, identify only the objects that are clearly visible in the image. Include partially visible objects. Do not include any object if you are not confident it is present. Object list: [OBJECT LIST]";

/// The prompt for a label list: [`PROMPT_TEMPLATE`] with the labels as a JSON array of
/// strings (unambiguous even when a label contains a comma).
pub fn prompt(labels: &[String]) -> String {
    let list = serde_json::to_string(labels).expect("strings serialise");
    PROMPT_TEMPLATE.replace("[OBJECT LIST]", &list)
}

/// The one instruction added after the paper's prompt when extents are asked for
/// (`--vlm-extents`).
pub const EXTENT_INSTRUCTION: &str = "For each object, also give its horizontal extent in the image as [left, right], fractions of the image width from 0 (left edge) to 1 (right edge), answering {\"objects\": [{\"label\": ..., \"extent\": [left, right]}]}.";

/// The prompt that also asks for extents: [`prompt`] followed by [`EXTENT_INSTRUCTION`].
pub fn prompt_with_extents(labels: &[String]) -> String {
    format!("{} {EXTENT_INSTRUCTION}", prompt(labels))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prompt_is_the_papers_with_the_labels() {
        let p = prompt(&["snack".into(), "cup noodle".into()]);
        assert!(p.starts_with("You are an image recognition assistant. From the list below"));
        assert!(p.ends_with(r#"Object list: ["snack","cup noodle"]"#), "{p}");
        let e = prompt_with_extents(&["snack".into()]);
        assert_eq!(
            e,
            format!("{} {EXTENT_INSTRUCTION}", prompt(&["snack".into()]))
        );
        assert!(e.starts_with(PROMPT_TEMPLATE.split("[OBJECT LIST]").next().unwrap()));
    }
}
