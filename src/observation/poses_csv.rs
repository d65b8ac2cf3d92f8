//! Pose lists as CSV with the header `x,y,theta` (metres, metres, radians).

use crate::geometry::Pose2;
use crate::{Error, Result};
use std::path::Path;

pub fn parse_poses_csv(text: &str, location: &str) -> Result<Vec<Pose2>> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        return Err(Error::format(
            location,
            "empty file: expected the header `x,y,theta`",
        ));
    };
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    if cols != ["x", "y", "theta"] {
        return Err(Error::format(
            format!("{location}:1"),
            format!("header must be `x,y,theta`, got `{}`", header.trim()),
        ));
    }
    lines
        .map(|(i, line)| {
            let at = format!("{location}:{}", i + 1);
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            if fields.len() != 3 {
                return Err(Error::format(
                    at,
                    format!("expected 3 fields x,y,theta, got {}", fields.len()),
                ));
            }
            let mut v = [0.0; 3];
            for (k, (f, name)) in fields.iter().zip(["x", "y", "theta"]).enumerate() {
                v[k] = f
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| {
                        Error::format(
                            at.clone(),
                            format!("`{name}` is not a finite number: {f:?}"),
                        )
                    })?;
            }
            Ok(Pose2::new(v[0], v[1], v[2]))
        })
        .collect()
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
