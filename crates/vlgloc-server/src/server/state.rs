//! The server's shared state: per-map save locks, prepared geometry and advisor
//! signatures, the admission semaphores (requests in flight, localizations queued, map
//! jobs), the recorder, the localization logs, the tracking sessions.

use super::ServerConfig;
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use tokio::sync::Semaphore;

pub struct AppState {
    pub config: ServerConfig,
    /// One lock per map serialises its saves (check version, then write).
    pub(super) map_locks: Mutex<HashMap<String, Arc<tokio::sync::Mutex<()>>>>,
    /// Prepared geometry per map, keyed by [`vlgloc_core::localizer::geometry_key`],
    /// bounded in bytes (`max_prepared_bytes`).
    pub(super) prepared: super::prepared_cache::PreparedCache,
    /// The advisor's signatures per map, keyed by geometry and grid.
    pub(super) advisor:
        Mutex<HashMap<String, (u64, Arc<vlgloc_eval::advisor::FootprintSignatures>)>>,
    /// Localization logs per map (`--log-localizations`).
    logs: Mutex<HashMap<String, Arc<vlgloc_eval::advisor::LocalizationLog>>>,
    /// Requests being handled (`max_in_flight`); beyond, 503.
    pub(super) in_flight: Arc<Semaphore>,
    /// Admission: permits for localizations running or waiting (`max_queue`).
    pub(super) queue: Arc<Semaphore>,
    /// One localization at a time: each one already uses every core.
    pub(super) worker: Arc<Semaphore>,
    /// Map loads, validations and saves running off the async runtime (`max_map_jobs`).
    pub(super) map_jobs: Arc<Semaphore>,
    /// Where each localization's recording goes, when `--rerun` is on.
    pub recorder: Option<crate::viz::ServerRecorder>,
    /// Recordings being written (`max_recordings`).
    pub(super) recording_slots: crate::viz::RecordingSlots,
    /// Tracking sessions (`max_sessions`, `max_session_particles`, `session_idle_timeout`).
    pub(super) sessions: Arc<super::session_store::SessionStore>,
}

impl AppState {
    pub fn new(config: ServerConfig) -> AppState {
        let l = &config.limits;
        AppState {
            in_flight: Arc::new(Semaphore::new(l.max_in_flight.max(1))),
            queue: Arc::new(Semaphore::new(l.max_queue.max(1))),
            worker: Arc::new(Semaphore::new(1)),
            map_jobs: Arc::new(Semaphore::new(l.max_map_jobs.max(1))),
            recording_slots: crate::viz::RecordingSlots::new(l.max_recordings),
            sessions: Arc::new(super::session_store::SessionStore::new(l)),
            map_locks: Default::default(),
            prepared: super::prepared_cache::PreparedCache::new(config.max_prepared_bytes),
            advisor: Default::default(),
            logs: Default::default(),
            recorder: None,
            config,
        }
    }

    /// Start the configured Rerun recorder (hosting the web viewer for `--rerun web`).
    pub fn with_recorder(mut self) -> anyhow::Result<AppState> {
        if let Some(target) = &self.config.rerun {
            self.recorder = Some(crate::viz::ServerRecorder::start(
                target,
                &self.config.rerun_web,
            )?);
        }
        Ok(self)
    }

    /// The localization log of map `name` (in its directory `dir`).
    pub(super) fn localization_log(
        &self,
        name: &str,
        dir: &std::path::Path,
    ) -> Arc<vlgloc_eval::advisor::LocalizationLog> {
        self.logs
            .lock()
            .unwrap()
            .entry(name.to_string())
            .or_insert_with(|| {
                Arc::new(vlgloc_eval::advisor::LocalizationLog::new(
                    dir.join(vlgloc_eval::advisor::log::LOG_FILE),
                    self.config.max_log_bytes,
                ))
            })
            .clone()
    }

    pub(super) fn map_lock(&self, name: &str) -> Arc<tokio::sync::Mutex<()>> {
        self.map_locks
            .lock()
            .unwrap()
            .entry(name.to_string())
            .or_default()
            .clone()
    }
}
