//! The HTTP server behind the browser editor (axum on hyper and tokio): maps, versioned
//! footprint saves, and localization. It only moves data: every computation is a library
//! call.
//!
//! Routes (JSON unless noted; errors are RFC 9457 `application/problem+json` with `type`,
//! `title`, `status`, `error` and `detail`):
//!
//! | route | what |
//! |---|---|
//! | `GET /healthz` | `{"status": "ok", …}` with the queue and in-flight counts, the sessions, the prepared maps kept and their bytes |
//! | `GET /api/auth` | `{token_required, label_token, role}`: what this request's token may change (`edit`, `label`, null) |
//! | `GET /api/maps` | every map: name, version, footprint and label counts |
//! | `GET /api/maps/{name}` | footprints GeoJSON, rig, labels, grid extent, frames, warnings; `ETag` = version |
//! | `GET /api/maps/{name}/occupancy.png` | the occupancy grid as PNG (extent in the map JSON) |
//! | `PUT /api/maps/{name}/footprints` | save (`application/geo+json`); needs `If-Match` (428 without, 412 when stale) |
//! | `GET`, `PUT`, `DELETE /api/maps/{name}/backdrop` | the floor-plan image (PNG/JPEG body; edit token) |
//! | `PUT /api/maps/{name}/backdrop/alignment` | `{pairs: [{image: [u, v], map: [x, y]}, …], opacity}`: 2 pairs fit a similarity, 3+ an affine |
//! | `GET /api/maps/{name}/history` | saved versions, oldest first |
//! | `POST /api/maps/{name}/history/{version}/restore` | make a saved version current (a new save); needs `If-Match` |
//! | `POST /api/maps/{name}/plan` | import a store plan (`text/csv` body; `?merge=true`, `?dry_run=true`): the footprints become the plan's, or only its fixtures' are replaced; answers the [`vlgloc_core::map::plan::PlanSummary`] (added, replaced, unchanged, removed); needs `If-Match` unless a dry run; see [`plans`] |
//! | `GET /api/maps/{name}/frames` and `/frames/{id}` | sample frames: detections, scan, ground truth |
//! | `GET /api/maps/{name}/frames/{id}/files/{file}` | a frame's file (camera images) |
//! | `POST /api/maps/{name}/localize` | JSON body or multipart upload; see [`api::LocalizeRequest`] |
//! | `POST /api/maps/{name}/advise` | the map advisor on the saved or a what-if map; see [`advise::AdviseRequest`]; `"progress": true` streams JSON lines (the layer band by band, the candidates, then the answer; see [`advise`]) |
//! | `GET /api/maps/{name}/drives` and `/drives/{drive}` | recorded drives (datasets in `<map>/drives/`): frames with time, odometry, detections, scan, ground truth |
//! | `POST /api/maps/{name}/sessions` | open a tracking session (201 with its id); see [`sessions`] |
//! | `POST /api/maps/{name}/sessions/{id}/frames` | one frame (JSON or multipart with images): the estimate, covariance, particles; with `seq` (the frame's index) a repeat of the last frame is answered again, not applied again, and any other `seq` but the next is a 409 `frame_out_of_order`; past its deadline, 503 and nothing applied |
//! | `GET`, `DELETE /api/maps/{name}/sessions/{id}` | a session's summary as of its last frame (never waits for a running one); close it (204) |
//!
//! Every request is checked for its Host (421) and, when it changes something, its Origin
//! (403) ([`guards`]); is admitted or refused with 503 and `Retry-After` ([`flow`]); has a
//! deadline; and is logged with a request id ([`trace`]). Bound to a non-loopback address,
//! every request that changes a map needs the edit token (`Authorization: Bearer <token>`,
//! [`auth`]), or the label-only token, whose saves may change labels only (403
//! `label_only` otherwise); reading, localizing, advising and tracking need neither. The caps are
//! [`vlgloc_core::limits::Limits`]. With `--log-localizations` every answered localization is
//! appended to the map's `localizations.jsonl` (bounded), the advisor's evidence.

pub mod advise;
pub mod api;
pub mod auth;
pub mod backdrops;
pub mod config;
pub mod drives;
pub mod error;
pub mod flow;
pub mod frames;
pub mod guards;
pub mod localize;
pub mod maps;
pub mod plans;
pub mod preconditions;
pub mod prepared_cache;
pub mod saves;
pub mod serve;
pub mod session_store;
pub mod sessions;
pub mod state;
pub mod support;
pub mod trace;

pub use config::ServerConfig;
pub use serve::{serve, serve_on};
pub use state::AppState;
