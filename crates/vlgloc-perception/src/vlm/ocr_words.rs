//! The OCR's words with where they are: Tesseract's TSV output (one row per word with its
//! box), the text rebuilt from it (what `txt` output would print: a line per text line, a
//! blank line between paragraphs), and each word's horizontal extent in the camera image,
//! mapped back through the plate rectification when the words were read from the mosaic of
//! rectified sign plates ([`super::ocr`]).

use serde::{Deserialize, Serialize};

/// One word Tesseract read, with its box in the image it was given.
#[derive(Clone, Debug, PartialEq)]
pub struct TsvWord {
    pub text: String,
    /// (block, paragraph, line): which text line it is on.
    pub line: (u32, u32, u32),
    pub left: u32,
    pub top: u32,
    pub width: u32,
    pub height: u32,
}

/// The words of Tesseract's TSV output (level-5 rows with text), in reading order. Rows
/// that do not parse are skipped.
pub fn parse_tsv(tsv: &str) -> Vec<TsvWord> {
    let mut out = vec![];
    for row in tsv.lines().skip(1) {
        let cols: Vec<&str> = row.splitn(12, '\t').collect();
        if cols.len() < 12 || cols[0] != "5" {
            continue;
        }
        let n = |k: usize| cols[k].trim().parse::<u32>().ok();
        let text = cols[11].trim();
        let (Some(b), Some(p), Some(l), Some(left), Some(top), Some(w), Some(h)) =
            (n(2), n(3), n(4), n(6), n(7), n(8), n(9))
        else {
            continue;
        };
        if text.is_empty() {
            continue;
        }
        out.push(TsvWord {
            text: text.to_string(),
            line: (b, p, l),
            left,
            top,
            width: w,
            height: h,
        });
    }
    out
}

/// The text of the words: one line per text line, words separated by a space, a blank line
/// where a paragraph or block ends.
pub fn text_of(words: &[TsvWord]) -> String {
    let mut s = String::new();
    let mut last: Option<(u32, u32, u32)> = None;
    for w in words {
        match last {
            Some(l) if l == w.line => s.push(' '),
            Some(l) if (l.0, l.1) == (w.line.0, w.line.1) => s.push('\n'),
            Some(_) => s.push_str("\n\n"),
            None => {}
        }
        s.push_str(&w.text);
        last = Some(w.line);
    }
    s
}

/// A word with the line it is on (a running number) and its horizontal extent in the
/// camera image, as fractions of the image width (0 = left edge); what the cache keeps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LocatedWord {
    pub text: String,
    pub line: usize,
    pub u: [f64; 2],
}

/// Where the words of an image came from: the camera image itself (`width` pixels), or the
/// mosaic of rectified plates, each band mapping its columns back to image columns.
pub enum WordSource<'a> {
    Image { width: u32 },
    Mosaic { width: u32, bands: &'a [Band] },
}

/// One rectified plate in the mosaic: rows `top..top + height`, columns from `left`, and
/// for each of its columns the camera-image column it was sampled at.
pub struct Band {
    pub top: u32,
    pub height: u32,
    pub left: u32,
    pub source_x: Vec<f32>,
}

/// Each word with its line number and extent in the camera image. Words of a mosaic that
/// fall in no band (padding) are dropped.
pub fn locate_words(words: &[TsvWord], source: &WordSource) -> Vec<LocatedWord> {
    let mut lines: Vec<(u32, u32, u32)> = vec![];
    let mut out = vec![];
    for w in words {
        if lines.last() != Some(&w.line) {
            lines.push(w.line);
        }
        let line = lines.len() - 1;
        let u = match source {
            WordSource::Image { width } => {
                let wd = (*width).max(1) as f64;
                Some([w.left as f64 / wd, (w.left + w.width) as f64 / wd])
            }
            WordSource::Mosaic { width, bands } => {
                let mid = w.top + w.height / 2;
                bands
                    .iter()
                    .find(|b| (b.top..b.top + b.height).contains(&mid))
                    .and_then(|b| {
                        let n = b.source_x.len();
                        if n == 0 {
                            return None;
                        }
                        let col = |x: u32| (x.saturating_sub(b.left) as usize).min(n - 1);
                        let x0 = b.source_x[col(w.left)] as f64;
                        let x1 = b.source_x[col((w.left + w.width).saturating_sub(1))] as f64;
                        let wd = (*width).max(1) as f64;
                        Some([x0.min(x1) / wd, x0.max(x1) / wd])
                    })
            }
        };
        if let Some([a, b]) = u {
            out.push(LocatedWord {
                text: w.text.clone(),
                line,
                u: [a.clamp(0.0, 1.0), b.clamp(0.0, 1.0)],
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const TSV: &str = "level\tpage_num\tblock_num\tpar_num\tline_num\tword_num\tleft\ttop\twidth\theight\tconf\ttext
1\t1\t0\t0\t0\t0\t0\t0\t640\t480\t-1\t
5\t1\t1\t1\t1\t1\t30\t24\t60\t20\t96.0\tCUP
5\t1\t1\t1\t1\t2\t100\t24\t90\t20\t95.1\tNOODLE
5\t1\t1\t1\t2\t1\t30\t128\t80\t20\t91.0\tSNACK
5\t1\t2\t1\t1\t1\t30\t232\t80\t20\t90.0\tGUM
5\t1\t2\t1\t1\t2\t130\t232\t80\t20\t-1\t
";

    #[test]
    fn tsv_words_text_and_image_extents() {
        let words = parse_tsv(TSV);
        assert_eq!(words.len(), 4);
        assert_eq!(text_of(&words), "CUP NOODLE\nSNACK\n\nGUM");
        let located = locate_words(&words, &WordSource::Image { width: 640 });
        assert_eq!(located[1].u, [100.0 / 640.0, 190.0 / 640.0]);
        assert_eq!(
            located.iter().map(|w| w.line).collect::<Vec<_>>(),
            [0, 0, 1, 2]
        );
        // Through a mosaic: the first band's columns come from image columns 400 + j/2.
        let bands = [Band {
            top: 20,
            height: 40,
            left: 24,
            source_x: (0..200).map(|j| 400.0 + j as f32 / 2.0).collect(),
        }];
        let located = locate_words(
            &words,
            &WordSource::Mosaic {
                width: 640,
                bands: &bands,
            },
        );
        assert_eq!(located.len(), 2, "words outside every band are dropped");
        assert_eq!(
            located[0].u,
            [(400.0 + 3.0) / 640.0, (400.0 + 32.5) / 640.0]
        );
    }
}
