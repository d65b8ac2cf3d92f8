//! Small shared file utilities at the bottom of the layering: crash-safe writes
//! ([`atomic`]), reads within a size limit ([`bounded`]), image encoding ([`image`]) and
//! checksummed little-endian binary files ([`binary`]).

pub mod atomic;
pub mod binary;
pub mod bounded;
pub mod image;

pub use atomic::{remove_stale_temp_files, write_atomic, write_atomic_streamed};
pub use bounded::{read_text_within, read_within};
