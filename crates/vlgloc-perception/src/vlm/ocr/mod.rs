//! The offline recognizer: Tesseract reads the text in each camera image, and the words are
//! matched to the map's labels. Needs no network or API key, only Debian's `tesseract-ocr`
//! (`tesseract` on the PATH, or `VLGLOC_TESSERACT`), run as a subprocess per image
//! ([`process`]).
//!
//! Each image is searched for sign plates, which are rectified ([`plates`]) and read by
//! Tesseract ([`read`]); the words are matched to the map's labels ([`words`]) by the
//! recognizer ([`recognizer`]), which also caches what it read.

pub mod plates;
pub mod process;
pub mod read;
pub mod recognizer;
pub mod words;

pub use plates::{Plate, find_plates};
pub use process::{run_tesseract, tesseract_available, tesseract_version};
pub use read::{Read, read_image};
pub use recognizer::OcrRecognizer;
pub use words::{match_located_words, match_text};
