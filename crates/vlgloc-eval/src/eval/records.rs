//! The evaluation's CSV files, written and read with the `csv` crate: one record type per
//! file (`results.csv`, `frames.csv`, `ablation.csv`), the field names being the header.
//! Numbers are written with fixed decimals, so the files diff cleanly between runs; text
//! fields are quoted only when they hold a comma, a quote or a line break.

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize, Serializer};
use vlgloc_core::{Error, Result};

/// One row of `results.csv`: a method's summary on a dataset.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResultsRecord {
    pub dataset: String,
    pub method: String,
    pub frames: usize,
    #[serde(serialize_with = "dec4")]
    pub e_trans_mean: f64,
    #[serde(serialize_with = "dec4")]
    pub e_trans_std: f64,
    #[serde(serialize_with = "dec4")]
    pub e_trans_median: f64,
    #[serde(serialize_with = "dec4")]
    pub e_rot_mean: f64,
    #[serde(serialize_with = "dec4")]
    pub e_rot_std: f64,
    #[serde(serialize_with = "dec4")]
    pub e_rot_median: f64,
    #[serde(serialize_with = "dec4")]
    pub success_rate: f64,
    #[serde(serialize_with = "dec1")]
    pub time_ms_mean: f64,
    /// The labels excluded from the detections, joined by `|`.
    pub excluded_labels: String,
}

/// One row of `frames.csv`: a method's estimate for one frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameRecord {
    pub dataset: String,
    pub frame: String,
    pub index: usize,
    pub method: String,
    #[serde(serialize_with = "dec4")]
    pub x: f64,
    #[serde(serialize_with = "dec4")]
    pub y: f64,
    #[serde(serialize_with = "dec5")]
    pub theta: f64,
    #[serde(serialize_with = "dec4")]
    pub gt_x: f64,
    #[serde(serialize_with = "dec4")]
    pub gt_y: f64,
    #[serde(serialize_with = "dec5")]
    pub gt_theta: f64,
    #[serde(serialize_with = "dec4")]
    pub e_trans: f64,
    #[serde(serialize_with = "dec5")]
    pub e_rot: f64,
    pub ties: usize,
    #[serde(serialize_with = "dec1")]
    pub time_ms: f64,
    /// Standard deviations of the answer's covariance (empty for CBGL).
    #[serde(serialize_with = "opt_dec4")]
    pub sigma_x: Option<f64>,
    #[serde(serialize_with = "opt_dec4")]
    pub sigma_y: Option<f64>,
    #[serde(serialize_with = "opt_dec5")]
    pub sigma_theta: Option<f64>,
    /// The truth's Mahalanobis distance from the estimate under that covariance.
    #[serde(serialize_with = "opt_dec4")]
    pub mahalanobis: Option<f64>,
    /// … under the covariance of the answer's mode alone.
    #[serde(serialize_with = "opt_dec4")]
    pub mode_mahalanobis: Option<f64>,
    /// Whether the answer was flagged ambiguous (empty for CBGL).
    pub ambiguous: Option<bool>,
}

/// One row of `ablation.csv`: the method without one label.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AblationRecord {
    pub label: String,
    pub footprints: usize,
    #[serde(serialize_with = "dec4")]
    pub reported_share: f64,
    /// Empty when the dataset has no ground truth of what the cameras saw.
    #[serde(serialize_with = "opt_dec4")]
    pub precision: Option<f64>,
    #[serde(serialize_with = "dec4")]
    pub e_trans_mean: f64,
    #[serde(serialize_with = "dec4")]
    pub e_trans_std: f64,
    #[serde(serialize_with = "dec4")]
    pub e_rot_mean: f64,
    #[serde(serialize_with = "dec4")]
    pub e_rot_std: f64,
    #[serde(serialize_with = "dec4")]
    pub delta_trans_m: f64,
    #[serde(serialize_with = "dec4")]
    pub delta_rot_rad: f64,
}

/// A CSV record type and its header (the serde field names, checked by a test), written
/// even when there are no rows.
pub trait CsvRecord: Serialize {
    const HEADER: &'static [&'static str];
}

impl CsvRecord for ResultsRecord {
    const HEADER: &'static [&'static str] = &[
        "dataset",
        "method",
        "frames",
        "e_trans_mean",
        "e_trans_std",
        "e_trans_median",
        "e_rot_mean",
        "e_rot_std",
        "e_rot_median",
        "success_rate",
        "time_ms_mean",
        "excluded_labels",
    ];
}

impl CsvRecord for FrameRecord {
    const HEADER: &'static [&'static str] = &[
        "dataset",
        "frame",
        "index",
        "method",
        "x",
        "y",
        "theta",
        "gt_x",
        "gt_y",
        "gt_theta",
        "e_trans",
        "e_rot",
        "ties",
        "time_ms",
        "sigma_x",
        "sigma_y",
        "sigma_theta",
        "mahalanobis",
        "mode_mahalanobis",
        "ambiguous",
    ];
}

impl CsvRecord for AblationRecord {
    const HEADER: &'static [&'static str] = &[
        "label",
        "footprints",
        "reported_share",
        "precision",
        "e_trans_mean",
        "e_trans_std",
        "e_rot_mean",
        "e_rot_std",
        "delta_trans_m",
        "delta_rot_rad",
    ];
}

fn fixed<S: Serializer>(v: f64, decimals: usize, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(&format!("{v:.decimals$}"))
}

fn dec1<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    fixed(*v, 1, s)
}

fn dec4<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    fixed(*v, 4, s)
}

fn dec5<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    fixed(*v, 5, s)
}

fn opt_dec4<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
    match v {
        Some(v) => fixed(*v, 4, s),
        None => s.serialize_str(""),
    }
}

fn opt_dec5<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
    match v {
        Some(v) => fixed(*v, 5, s),
        None => s.serialize_str(""),
    }
}

/// `records` as CSV text with the header line, `\n` line ends.
pub fn to_csv<T: CsvRecord>(records: &[T]) -> String {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    // Written explicitly so a file without rows still has its header.
    w.write_record(T::HEADER).expect("writing to memory");
    for r in records {
        w.serialize(r).expect("records serialise to memory");
    }
    let bytes = w.into_inner().expect("flushing to memory");
    String::from_utf8(bytes).expect("records are UTF-8")
}

/// Read CSV text with a header line into records; errors name `location`, the line and,
/// where known, the field.
pub fn from_csv<T: DeserializeOwned>(text: &str, location: &str) -> Result<Vec<T>> {
    let mut r = csv::Reader::from_reader(text.as_bytes());
    r.deserialize()
        .map(|row| row.map_err(|e| csv_error(text, location, &e)))
        .collect()
}

/// A `csv` error in `text` as a format error at `location:line`, naming the field when the
/// csv crate knows it. (The line is counted here: the csv crate's own count skips blank
/// lines.)
fn csv_error(text: &str, location: &str, e: &csv::Error) -> Error {
    let at = match e.position() {
        Some(p) => {
            let bytes = text.as_bytes();
            let mut byte = (p.byte() as usize).min(bytes.len());
            while matches!(bytes.get(byte), Some(b'\n' | b'\r')) {
                byte += 1;
            }
            let line = 1 + bytes[..byte].iter().filter(|&&b| b == b'\n').count();
            format!("{location}:{line}")
        }
        None => location.to_string(),
    };
    let detail = match e.kind() {
        csv::ErrorKind::Deserialize { err, .. } => match err.field() {
            Some(f) => format!("field {}: {}", f + 1, err.kind()),
            None => err.kind().to_string(),
        },
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => format!("expected {expected_len} fields, got {len}"),
        csv::ErrorKind::Utf8 { err, .. } => {
            format!("field {}: not UTF-8 ({err})", err.field() + 1)
        }
        _ => e.to_string(),
    };
    Error::format(at, detail)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_are_quoted_only_when_needed_and_read_back() {
        let rows = vec![AblationRecord {
            label: "say \"hi\", then".into(),
            footprints: 2,
            reported_share: 0.5,
            precision: None,
            e_trans_mean: 1.0,
            e_trans_std: 0.25,
            e_rot_mean: 0.125,
            e_rot_std: 0.0,
            delta_trans_m: -0.5,
            delta_rot_rad: 1.0 / 3.0,
        }];
        let text = to_csv(&rows);
        assert_eq!(
            text.lines().nth(1),
            Some("\"say \"\"hi\"\", then\",2,0.5000,,1.0000,0.2500,0.1250,0.0000,-0.5000,0.3333")
        );
        let back: Vec<AblationRecord> = from_csv(&text, "a.csv").unwrap();
        assert_eq!(back[0].label, rows[0].label);
        assert_eq!(back[0].precision, None);
        assert_eq!(back[0].delta_rot_rad, 0.3333);
        let e = from_csv::<AblationRecord>(&text.replace(",2,", ",two,"), "a.csv").unwrap_err();
        assert!(e.to_string().starts_with("a.csv:2: field 2"), "{e}");
        assert_eq!(
            to_csv::<AblationRecord>(&[]),
            AblationRecord::HEADER.join(",") + "\n"
        );
    }

    /// The header the csv crate derives from the field names.
    fn serde_header<T: Serialize>(record: &T) -> String {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.serialize(record).unwrap();
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        text.lines().next().unwrap().to_string()
    }

    #[test]
    fn headers_are_the_field_names() {
        let results = ResultsRecord {
            dataset: "d".into(),
            method: "vo".into(),
            frames: 1,
            e_trans_mean: 0.0,
            e_trans_std: 0.0,
            e_trans_median: 0.0,
            e_rot_mean: 0.0,
            e_rot_std: 0.0,
            e_rot_median: 0.0,
            success_rate: 0.0,
            time_ms_mean: 0.0,
            excluded_labels: String::new(),
        };
        assert_eq!(serde_header(&results), ResultsRecord::HEADER.join(","));
        let frame = FrameRecord {
            dataset: "d".into(),
            frame: "f".into(),
            index: 0,
            method: "vo".into(),
            x: 0.0,
            y: 0.0,
            theta: 0.0,
            gt_x: 0.0,
            gt_y: 0.0,
            gt_theta: 0.0,
            e_trans: 0.0,
            e_rot: 0.0,
            ties: 1,
            time_ms: 0.0,
            sigma_x: Some(0.1),
            sigma_y: None,
            sigma_theta: None,
            mahalanobis: Some(f64::INFINITY),
            mode_mahalanobis: None,
            ambiguous: Some(true),
        };
        assert_eq!(serde_header(&frame), FrameRecord::HEADER.join(","));
        let ablation = AblationRecord {
            label: "l".into(),
            footprints: 0,
            reported_share: 0.0,
            precision: Some(1.0),
            e_trans_mean: 0.0,
            e_trans_std: 0.0,
            e_rot_mean: 0.0,
            e_rot_std: 0.0,
            delta_trans_m: 0.0,
            delta_rot_rad: 0.0,
        };
        assert_eq!(serde_header(&ablation), AblationRecord::HEADER.join(","));
    }
}
