//! Small shared file utilities at the bottom of the layering: crash-safe writes
//! ([`atomic`]), reads within a size limit ([`bounded`]) and image encoding ([`image`]).

pub mod atomic;
pub mod bounded;
pub mod image;

pub use atomic::{remove_stale_temp_files, write_atomic};
pub use bounded::{read_text_within, read_within};
