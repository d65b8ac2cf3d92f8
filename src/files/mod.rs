//! Small shared file utilities at the bottom of the layering: crash-safe writes
//! ([`atomic`]) and image encoding ([`image`]).

pub mod atomic;
pub mod image;

pub use atomic::write_atomic;
