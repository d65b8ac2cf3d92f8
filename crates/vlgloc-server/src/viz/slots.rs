//! [`RecordingSlots`]: at most a fixed number of recordings written at once, each on its own
//! thread (timelines are thread-local, so one recording stays on one thread). When every
//! slot is taken the recording is skipped, never queued: a burst of localizations cannot
//! pile up threads or memory behind a slow viewer or disk.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

#[derive(Clone, Debug)]
pub struct RecordingSlots {
    max: usize,
    busy: Arc<AtomicUsize>,
}

impl RecordingSlots {
    pub fn new(max: usize) -> RecordingSlots {
        RecordingSlots {
            max: max.max(1),
            busy: Arc::new(AtomicUsize::new(0)),
        }
    }

    /// Recordings being written now.
    pub fn busy(&self) -> usize {
        self.busy.load(Ordering::Acquire)
    }

    /// Run `record` on a new thread if a slot is free (true), else drop it (false).
    pub fn spawn(&self, name: &str, record: impl FnOnce() + Send + 'static) -> bool {
        let taken = self
            .busy
            .fetch_update(Ordering::AcqRel, Ordering::Acquire, |n| {
                (n < self.max).then_some(n + 1)
            })
            .is_ok();
        if !taken {
            return false;
        }
        struct Release(Arc<AtomicUsize>);
        impl Drop for Release {
            fn drop(&mut self) {
                self.0.fetch_sub(1, Ordering::AcqRel);
            }
        }
        let release = Release(self.busy.clone());
        let spawned = std::thread::Builder::new()
            .name(format!("rec-{}", name.chars().take(10).collect::<String>()))
            .spawn(move || {
                let _release = release;
                record();
            });
        spawned.is_ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::mpsc;

    #[test]
    fn at_most_max_at_once() {
        let slots = RecordingSlots::new(2);
        let (go, wait) = mpsc::channel::<()>();
        let wait = Arc::new(std::sync::Mutex::new(wait));
        let mut started = 0;
        for i in 0..5 {
            let wait = wait.clone();
            if slots.spawn(&format!("t{i}"), move || {
                let _ = wait.lock().unwrap().recv();
            }) {
                started += 1;
            }
        }
        assert_eq!(started, 2);
        assert_eq!(slots.busy(), 2);
        go.send(()).unwrap();
        go.send(()).unwrap();
        let t = std::time::Instant::now();
        while slots.busy() > 0 && t.elapsed().as_secs() < 5 {
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        assert_eq!(slots.busy(), 0);
        assert!(slots.spawn("again", || {}));
    }
}
