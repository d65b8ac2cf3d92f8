//! The tracking sessions the server holds ([`SessionStore`]): id → session, when it was last
//! used and the particles it reserved.
//!
//! Invariants:
//! - at most `max_sessions` sessions are open or being created, and together they reserve
//!   at most `max_session_particles` particles (each its maximum, which is what bounds its
//!   memory: about 60 bytes a particle while it steps); a creation beyond either is refused
//!   before anything is allocated (the handler answers 503 with Retry-After);
//! - a session unused for `session_idle_timeout` is closed by the next sweep, which runs on
//!   every access to the store (so an idle session's memory is held until then, within the
//!   caps above); its id is then remembered (the last [`REMEMBERED`] closed ids) so that a
//!   late frame is told the session expired rather than that it never existed;
//! - a session belongs to the map it was created on: looked up under another map name it
//!   does not exist.
//!
//! The session itself sits behind its own mutex, taken on the one worker for a frame, so
//! that frames of one session run one at a time and in the order they were admitted.

use std::collections::{HashMap, VecDeque};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use vlgloc_core::localizer::TrackingSession;
use vlgloc_core::map::MapDir;

/// Closed session ids remembered to tell "expired" from "never existed".
pub const REMEMBERED: usize = 1024;

/// A robot being tracked: the library's session and what it was created on.
pub struct Session {
    pub tracking: TrackingSession,
    /// The map as loaded when the session was created (its labels and rig are the ones the
    /// session scores against, whatever is saved later).
    pub map: Arc<MapDir>,
    pub map_version: String,
    /// `vo`, `vs` or `mcl`.
    pub method: &'static str,
    pub created: Instant,
    /// The last frame's id, time and estimate.
    pub last: Option<(String, f64, vlgloc_core::Pose2, bool)>,
}

/// Why an id is no longer open.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Closed {
    Expired,
    Deleted,
}

/// What a lookup found.
pub enum Lookup {
    Open(Arc<Mutex<Session>>),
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
    session: Arc<Mutex<Session>>,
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

    /// Admit a creation of a session of at most `particles` particles, or say which cap it
    /// would pass (after closing the sessions that expired).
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
                session: Arc::new(Mutex::new(session)),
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
