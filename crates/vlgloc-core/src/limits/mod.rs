//! How much one request, one map directory or one imported file may make the program do:
//! the caps ([`Limits`], one set used by the parsers, the validation and the server,
//! documented in the limits table of `docs/guide/server.md`; [`MAX_IMPORT_BYTES`] for the
//! importers) and the cancellation of work whose deadline passed or whose client went away
//! ([`Cancel`]).

pub mod cancel;
pub mod caps;

pub use cancel::Cancel;
pub use caps::{
    FEATURE_CAPACITY, Limits, MAX_COORDINATE_M, MAX_IMPORT_BYTES, MAX_MAP_EXTENT_M, VERTEX_CAPACITY,
};
