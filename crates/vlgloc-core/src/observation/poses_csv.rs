//! Pose lists as CSV with the header `x,y,theta` (metres, metres, radians), read with the
//! `csv` crate: a UTF-8 byte order mark, quoted fields, CRLF line ends and blank lines are
//! accepted; spaces around fields are ignored.

use crate::geometry::Pose2;
use crate::{Error, Result};
use std::path::Path;

const COLUMNS: [&str; 3] = ["x", "y", "theta"];

pub fn parse_poses_csv(text: &str, location: &str) -> Result<Vec<Pose2>> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let mut header_seen = false;
    let mut poses = vec![];
    for record in reader.records() {
        let record = record.map_err(|e| csv_error(text, location, &e))?;
        if record.iter().all(str::is_empty) {
            continue; // a line of spaces
        }
        let at = format!("{location}:{}", line_of(text, record.position()));
        if !header_seen {
            if record.iter().ne(COLUMNS) {
                return Err(Error::format(
                    at,
                    format!(
                        "header must be `x,y,theta`, got `{}`",
                        record.iter().collect::<Vec<_>>().join(",")
                    ),
                ));
            }
            header_seen = true;
            continue;
        }
        if record.len() != COLUMNS.len() {
            return Err(Error::format(
                at,
                format!("expected 3 fields x,y,theta, got {}", record.len()),
            ));
        }
        let mut v = [0.0; 3];
        for (k, (field, name)) in record.iter().zip(COLUMNS).enumerate() {
            v[k] = field
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    Error::format(
                        at.clone(),
                        format!("`{name}` is not a finite number: {field:?}"),
                    )
                })?;
        }
        poses.push(Pose2::new(v[0], v[1], v[2]));
    }
    if !header_seen {
        return Err(Error::format(
            location,
            "empty file: expected the header `x,y,theta`",
        ));
    }
    Ok(poses)
}

/// The line of `text` where a record starts. (The csv crate counts neither blank lines in
/// its line numbers nor in where a record starts, so it is counted here.)
fn line_of(text: &str, at: Option<&csv::Position>) -> usize {
    let bytes = text.as_bytes();
    let mut byte = at.map_or(0, |p| p.byte() as usize).min(bytes.len());
    while matches!(bytes.get(byte), Some(b'\n' | b'\r')) {
        byte += 1;
    }
    1 + bytes[..byte].iter().filter(|&&b| b == b'\n').count()
}

/// A `csv` reading error (only invalid UTF-8 here: the reader is flexible) at its line.
fn csv_error(text: &str, location: &str, e: &csv::Error) -> Error {
    let at = format!("{location}:{}", line_of(text, e.position()));
    match e.kind() {
        csv::ErrorKind::Utf8 { err, .. } => Error::format(
            at,
            format!(
                "`{}` is not UTF-8",
                COLUMNS.get(err.field()).unwrap_or(&"field")
            ),
        ),
        _ => Error::format(at, e.to_string()),
    }
}

pub fn load_poses_csv(path: &Path) -> Result<Vec<Pose2>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_poses_csv(&text, &path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_and_names_bad_lines() {
        let p = parse_poses_csv("x,y,theta\n1,2,0.5\n\n-1, 0 ,3\n", "p.csv").unwrap();
        assert_eq!(
            p,
            vec![Pose2::new(1.0, 2.0, 0.5), Pose2::new(-1.0, 0.0, 3.0)]
        );
        let e = parse_poses_csv("x,y,theta\n1,2,0.5\n1,nan,0\n", "p.csv").unwrap_err();
        assert!(
            e.to_string().contains("p.csv:3") && e.to_string().contains("`y`"),
            "{e}"
        );
        let e = parse_poses_csv("a,b\n", "p.csv").unwrap_err();
        assert!(e.to_string().contains("header"), "{e}");
    }
}
