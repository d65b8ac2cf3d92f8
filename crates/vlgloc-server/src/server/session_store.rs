//! The tracking sessions the server holds ([`SessionStore`]): id → session, when it was last
//! used and the particles it reserved.
//!
//! Invariants:
//! - at most `max_sessions` sessions are open or being created, and together they reserve
//!   at most `max_session_particles` poses: each its most particles plus its recovery
//!   proposals ([`vlgloc_core::mcl::particle_filter::FilterParams::most_poses`]), which is
//!   what bounds its memory (about 80 bytes a pose while it steps); a creation beyond
//!   either is refused before anything is allocated (the handler answers 503 with
//!   Retry-After);
//! - a session unused for `session_idle_timeout` is closed by the next sweep, which runs on
//!   every access to the store (so an idle session's memory is held until then, within the
//!   caps above); its id is then remembered (the last [`REMEMBERED`] closed ids) so that a
//!   late frame is told the session expired rather than that it never existed;
//! - a session belongs to the map it was created on: looked up under another map name it
//!   does not exist.
//!
//! A session's filter sits behind its own mutex, taken only on the one worker for a frame
//! ([`Session::tracked`] refuses anywhere else), so that frames of one session run one at a
//! time and in the order they were admitted, and no async handler waits for a step: what a
//! summary shows is a copy behind a lock of its own, updated at the end of each step.

use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};
use vlgloc_core::Pose2;
use vlgloc_core::localizer::{TrackingOptions, TrackingSession};
use vlgloc_core::map::MapDir;

/// Closed session ids remembered to tell "expired" from "never existed".
pub const REMEMBERED: usize = 1024;

/// A robot being tracked: what it was created on and with, fixed for its life; its filter,
/// for the worker; and what a summary shows.
pub struct Session {
    /// The map as loaded when the session was created (its labels and rig are the ones the
    /// session scores against, whatever is saved later).
    pub map: Arc<MapDir>,
    pub map_version: String,
    /// `vo`, `vs` or `mcl`.
    pub method: &'static str,
    pub created: Instant,
    /// The options the session was opened with.
    pub options: TrackingOptions,
    tracked: Mutex<Tracked>,
    summary: Mutex<Summary>,
}

/// What only the worker touches: the filter and the last answer, for its repeat.
pub struct Tracked {
    pub tracking: TrackingSession,
    /// The answer to the last frame, when it was sent with a `seq`.
    pub replay: Option<Replay>,
}

/// The last frame's answer as sent, and how a repeat of it is recognised.
pub struct Replay {
    pub seq: u64,
    pub id: Option<String>,
    pub t: Option<f64>,
    pub body: axum::body::Bytes,
}

/// What a summary shows, as of the end of the last step.
#[derive(Clone, Debug, Default)]
pub struct Summary {
    pub frames: usize,
    pub particles: usize,
    pub last: Option<LastFrame>,
}

/// The last frame's id, time, `seq` and estimate.
#[derive(Clone, Debug)]
pub struct LastFrame {
    pub id: String,
    pub t: f64,
    pub seq: Option<u64>,
    pub pose: Pose2,
    pub converged: bool,
}

/// Why [`Session::tracked`] did not lock the filter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unavailable {
    /// Not on the worker: an async handler must never wait for a step.
    OffWorker,
    /// A step panicked: the filter can no longer be trusted.
    Poisoned,
}

impl Session {
    pub fn new(
        tracking: TrackingSession,
        map: Arc<MapDir>,
        map_version: String,
        method: &'static str,
    ) -> Session {
        let summary = Summary {
            frames: tracking.frames(),
            particles: tracking.filter().len(),
            last: None,
        };
        Session {
            map,
            map_version,
            method,
            created: Instant::now(),
            options: tracking.options().clone(),
            tracked: Mutex::new(Tracked {
                tracking,
                replay: None,
            }),
            summary: Mutex::new(summary),
        }
    }

    /// The filter, for one step: only on the worker ([`super::flow::on_the_worker`]), where
    /// waiting for another step of the same session blocks no one but the queue.
    pub fn tracked(&self) -> Result<MutexGuard<'_, Tracked>, Unavailable> {
        if !super::flow::on_the_worker() {
            return Err(Unavailable::OffWorker);
        }
        self.tracked.lock().map_err(|_| Unavailable::Poisoned)
    }

    /// What a summary shows (held only to copy it, so never long).
    pub fn summary(&self) -> Summary {
        self.summary
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    pub fn set_summary(&self, summary: Summary) {
        *self.summary.lock().unwrap_or_else(PoisonError::into_inner) = summary;
    }
}

/// Why an id is no longer open.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Closed {
    Expired,
    Deleted,
}

/// What a lookup found.
pub enum Lookup {
    Open(Arc<Session>),
    Closed(Closed),
    Unknown,
}

/// Why a session cannot be created now.
#[derive(Debug, PartialEq, Eq)]
pub enum Full {
    Count { max: usize },
    Particles { max: usize, reserved: usize },
}

struct Entry {
    map: String,
    session: Arc<Session>,
    last_used: Instant,
    particles: usize,
}

#[derive(Default)]
struct Inner {
    open: HashMap<String, Entry>,
    /// Creations admitted but not yet inserted: their count and particles.
    pending: (usize, usize),
    closed: VecDeque<(String, Closed)>,
}

impl Inner {
    fn reserved_particles(&self) -> usize {
        self.open.values().map(|e| e.particles).sum::<usize>() + self.pending.1
    }

    fn remember(&mut self, id: String, why: Closed) {
        if self.closed.len() >= REMEMBERED {
            self.closed.pop_front();
        }
        self.closed.push_back((id, why));
    }

    fn sweep(&mut self, now: Instant, idle: Duration) {
        let expired: Vec<String> = self
            .open
            .iter()
            .filter(|(_, e)| now.saturating_duration_since(e.last_used) >= idle)
            .map(|(id, _)| id.clone())
            .collect();
        for id in expired {
            self.open.remove(&id);
            tracing::info!(
                "tracking session {id} expired after {} s idle",
                idle.as_secs_f64()
            );
            self.remember(id, Closed::Expired);
        }
    }
}

/// The bounded store of tracking sessions (see the module).
pub struct SessionStore {
    inner: Mutex<Inner>,
    max_sessions: usize,
    max_particles: usize,
    idle: Duration,
}

/// A place for one session being created, holding its share of the caps until it is
/// inserted or dropped.
pub struct Reservation {
    store: Arc<SessionStore>,
    particles: usize,
    live: bool,
}

impl Drop for Reservation {
    fn drop(&mut self) {
        if self.live {
            let mut inner = self.store.inner.lock().unwrap();
            inner.pending.0 -= 1;
            inner.pending.1 -= self.particles;
        }
    }
}

/// The store's counts, for `/healthz` and summaries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Usage {
    pub sessions: usize,
    pub particles: usize,
}

impl SessionStore {
    pub fn new(limits: &vlgloc_core::limits::Limits) -> SessionStore {
        SessionStore {
            inner: Mutex::default(),
            max_sessions: limits.max_sessions,
            max_particles: limits.max_session_particles,
            idle: limits.session_idle_timeout,
        }
    }

    pub fn idle_timeout(&self) -> Duration {
        self.idle
    }

    /// Admit a creation of a session of at most `particles` poses (particles and recovery
    /// proposals), or say which cap it would pass (after closing the sessions that expired).
    pub fn reserve(self: &Arc<Self>, particles: usize) -> Result<Reservation, Full> {
        let mut inner = self.inner.lock().unwrap();
        inner.sweep(Instant::now(), self.idle);
        if inner.open.len() + inner.pending.0 >= self.max_sessions {
            return Err(Full::Count {
                max: self.max_sessions,
            });
        }
        let reserved = inner.reserved_particles();
        if reserved + particles > self.max_particles {
            return Err(Full::Particles {
                max: self.max_particles,
                reserved,
            });
        }
        inner.pending.0 += 1;
        inner.pending.1 += particles;
        Ok(Reservation {
            store: self.clone(),
            particles,
            live: true,
        })
    }

    /// Open the session a reservation was for; its new id (128 random bits, hex).
    pub fn insert(&self, mut reservation: Reservation, map: &str, session: Session) -> String {
        let id = format!("{:032x}", rand::random::<u128>());
        let mut inner = self.inner.lock().unwrap();
        inner.pending.0 -= 1;
        inner.pending.1 -= reservation.particles;
        reservation.live = false;
        inner.open.insert(
            id.clone(),
            Entry {
                map: map.to_string(),
                session: Arc::new(session),
                last_used: Instant::now(),
                particles: reservation.particles,
            },
        );
        id
    }

    /// The session `id` of map `map`, marked as used now.
    pub fn get(&self, map: &str, id: &str) -> Lookup {
        let now = Instant::now();
        let mut inner = self.inner.lock().unwrap();
        inner.sweep(now, self.idle);
        match inner.open.get_mut(id) {
            Some(e) if e.map == map => {
                e.last_used = now;
                Lookup::Open(e.session.clone())
            }
            Some(_) => Lookup::Unknown,
            None => match inner.closed.iter().rev().find(|(c, _)| c == id) {
                Some((_, why)) => Lookup::Closed(*why),
                None => Lookup::Unknown,
            },
        }
    }

    /// Mark `id` as used now (after a frame that took a while).
    pub fn touch(&self, id: &str) {
        if let Some(e) = self.inner.lock().unwrap().open.get_mut(id) {
            e.last_used = Instant::now();
        }
    }

    /// Seconds until `id` expires unless used.
    pub fn expires_in(&self, id: &str) -> Option<Duration> {
        let inner = self.inner.lock().unwrap();
        let e = inner.open.get(id)?;
        Some(self.idle.saturating_sub(e.last_used.elapsed()))
    }

    /// Close session `id` of map `map`; whether it was open.
    pub fn remove(&self, map: &str, id: &str) -> bool {
        let mut inner = self.inner.lock().unwrap();
        inner.sweep(Instant::now(), self.idle);
        if inner.open.get(id).is_some_and(|e| e.map == map) {
            inner.open.remove(id);
            inner.remember(id.to_string(), Closed::Deleted);
            true
        } else {
            false
        }
    }

    /// Close a session whose state can no longer be trusted (a step panicked).
    pub fn discard(&self, id: &str) {
        let mut inner = self.inner.lock().unwrap();
        if inner.open.remove(id).is_some() {
            inner.remember(id.to_string(), Closed::Deleted);
        }
    }

    pub fn usage(&self) -> Usage {
        let mut inner = self.inner.lock().unwrap();
        inner.sweep(Instant::now(), self.idle);
        Usage {
            sessions: inner.open.len(),
            particles: inner.reserved_particles(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vlgloc_core::likelihood::Objective;
    use vlgloc_core::limits::Cancel;
    use vlgloc_core::localizer::{PrepareOptions, PreparedMap};
    use vlgloc_core::map::{Footprint, FootprintMap, Polygon};
    use vlgloc_core::mcl::particle_filter::FilterParams;

    fn session() -> Session {
        let map = MapDir {
            dir: "in-memory".into(),
            occupancy: None,
            // Two shelves with the aisle between them, where the hypotheses lie.
            footprints: FootprintMap::new(vec![
                Footprint::new("f0", "milk", Polygon::rectangle([0.0, 0.0], [1.0, 5.0])),
                Footprint::new("f1", "tea", Polygon::rectangle([4.0, 0.0], [5.0, 5.0])),
            ]),
            rig: vlgloc_core::rig::Rig::default(),
            rig_from_file: false,
        };
        let prepared = Arc::new(PreparedMap::new(&map, &PrepareOptions::default()).unwrap());
        let options = TrackingOptions {
            objective: Objective::Vision,
            filter: FilterParams {
                initial_particles: 200,
                min_particles: 100,
                max_particles: 200,
                ..Default::default()
            },
            ..Default::default()
        };
        let tracking =
            TrackingSession::new(&map.footprints, prepared, options, &Cancel::never()).unwrap();
        Session::new(tracking, Arc::new(map), "v1".into(), "vo")
    }

    #[test]
    fn the_filter_is_locked_on_the_worker_only_and_the_summary_anywhere() {
        let s = session();
        // Off the worker (an async handler's thread): refused, never waited for.
        assert_eq!(s.tracked().err(), Some(Unavailable::OffWorker));
        assert_eq!(s.summary().particles, 200);
        let frames = super::super::flow::as_the_worker(|| {
            let tracked = s.tracked().unwrap();
            // The summary is behind its own lock: readable while the filter is held.
            assert_eq!(s.summary().frames, 0);
            tracked.tracking.frames()
        });
        assert_eq!(frames, 0);
        // The mark ends with the job.
        assert!(!super::super::flow::on_the_worker());
        assert_eq!(s.tracked().err(), Some(Unavailable::OffWorker));
    }
}
