//! The HTTP server behind the browser editor (axum on tokio): maps, versioned footprint
//! saves, and localization. It only moves data: every computation is a library call.
//!
//! Routes (all JSON unless noted; errors are `{"error", "detail"}`):
//!
//! | route | what |
//! |---|---|
//! | `GET /api/maps` | every map: name, version, footprint and label counts |
//! | `GET /api/maps/{name}` | footprints GeoJSON, rig, labels, grid extent, frames; `ETag` = version |
//! | `GET /api/maps/{name}/occupancy.png` | the occupancy grid as PNG (extent in the map JSON) |
//! | `PUT /api/maps/{name}/footprints` | save; needs `If-Match: <version>` (428 without, 409 when stale) |
//! | `GET /api/maps/{name}/history` | saved versions, oldest first |
//! | `POST /api/maps/{name}/history/{version}/restore` | make a saved version current (a new save) |
//! | `GET /api/maps/{name}/frames` and `/frames/{id}` | sample frames: detections, scan, ground truth |
//! | `GET /api/maps/{name}/frames/{id}/files/{file}` | a frame's file (camera images) |
//! | `POST /api/maps/{name}/localize` | JSON body or multipart upload; see [`api::LocalizeRequest`] |
//!
//! Bound to a non-loopback address, every request that changes a map needs the edit token
//! (`Authorization: Bearer <token>`); reading and localizing do not.

pub mod api;
pub mod error;
pub mod serve;
pub mod state;

pub use serve::serve;
pub use state::{AppState, ServerConfig};
