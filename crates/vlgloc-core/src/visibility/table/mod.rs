//! Fast visibility: a first-hit table precomputed per grid cell and angle bin.
//!
//! For every table cell whose centre can host a camera (the caller's region: free space
//! outside every footprint) and each of B equally spaced directions, the table stores which
//! boundary segment the ray from the cell centre crosses first within the max range. A query
//! at (p, a) reads the entry of p's cell at the bin nearest to a.
//!
//! **Where the approximation errs, and how it is contained.** An entry is exact for the ray
//! from the cell centre along the bin direction. A real query differs by up to half a cell
//! in position and half a bin in angle, which matters only for rays grazing a silhouette —
//! the corner where the first-hit footprint changes. At build time every entry whose owner
//! differs from its neighbours (bins k ± 1 in the same cell, bin k in the 4 adjacent cells)
//! is flagged *unsure*. Sure entries answer with one lookup. An unsure entry holds the index
//! of its *candidates* — the segments stored at bins k − 1, k, k + 1, deduplicated within
//! blocks of about a metre (one list for the whole map when it fits) — and is resolved
//! exactly for the actual ray against them: the nearest one the ray really crosses wins.
//! Scoring skips that resolution when none of the candidates' owners could add a label the
//! camera has not already matched, which changes no score. (Should a block have more distinct
//! candidate sets than an entry can index, the rest cast exactly.) The remaining disagreement
//! with exact casting comes from rays whose true first hit is none of those three segments
//! (thin features seen between samples, rays grazing along an edge); `vlgloc check-map
//! --agreement` measures it.
//!
//! **Scoring many poses** ([`Visibility::mark_counter`](crate::visibility::Visibility::mark_counter)) builds, once per query, a lookup from
//! every possible entry to the bits it adds (`PackedMarks`), so the hot loop is one table read,
//! one lookup and one OR per ray, with no branch; the unsure rays of a camera are resolved
//! only when their candidates could add a label, after its loop. It returns exactly what
//! [`Visibility::count_marked`](crate::visibility::Visibility::count_marked) returns for each pose.
//!
//! **Values per ray** ([`Visibility::ray_value_counter`](crate::visibility::Visibility::ray_value_counter), the extent score) take the same
//! read per ray and one lookup into that ray's row of values, alone or together with the
//! marks in one pass ([`Visibility::mark_value_counter`](crate::visibility::Visibility::mark_value_counter)); see `values.rs`.
//!
//! Positions outside the table (camera offsets into shelves, poses outside the region) and
//! cameras whose max range differs from the table's fall back to exact casting, so the table
//! never answers for a place it was not built for. Entries are segment ids whose owners are
//! footprint indices, so relabeling footprints never invalidates the table.
//!
//! Files: `lookup.rs` (the table and one ray's lookup), `build.rs` (cells and budget),
//! `sweep.rs` (the first hit per cell and bin), `entries.rs` (the entries and candidate sets,
//! streamed band by band), `reference.rs` (the build before it streamed, which the tests
//! hold it to bit for bit), `marks.rs` (the packed
//! per-query marks and the label counter), `values.rs` (the value counters), `stored.rs` (the
//! table on disk, for the prepared-map cache).

mod build;
mod entries;
mod lookup;
mod marks;
mod stored;
mod sweep;
mod values;

#[cfg(test)]
mod reference;
#[cfg(test)]
mod tests;

pub use lookup::{MAX_TABLE_SEGMENTS, TableConfig, VisibilityTable};
