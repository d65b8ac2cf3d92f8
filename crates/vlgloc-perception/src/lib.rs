//! # vlgloc-perception — recognizers: L_i from camera images
//!
//! [`vlm`]: which map labels each camera sees, from one image per camera — an
//! OpenAI-compatible vision-language model (the paper's GPT-4.1 by default), Tesseract OCR,
//! or recorded detections. Built on `vlgloc-core` (the map's labels, the observation types);
//! the localizer never knows which backend ran.

pub mod vlm;
