//! [`Cancel`]: stop work whose deadline passed or whose client went away. Long loops call
//! [`Cancel::is_cancelled`] between chunks; the server cancels when a request's future is
//! dropped (the client disconnected, or the request deadline fired).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

/// A cancellation flag with an optional deadline; clones share the flag. The default never
/// cancels.
#[derive(Clone, Debug, Default)]
pub struct Cancel {
    inner: Option<Arc<Inner>>,
}

#[derive(Debug)]
struct Inner {
    flag: AtomicBool,
    deadline: Option<Instant>,
    /// Checks still answered "go on" ([`Cancel::after_checks`]).
    checks_left: Option<AtomicUsize>,
}

impl Cancel {
    /// Never cancelled.
    pub fn never() -> Cancel {
        Cancel::default()
    }

    /// Cancelled by [`Cancel::cancel`], or once `deadline` has passed.
    pub fn new(deadline: Option<Instant>) -> Cancel {
        Cancel {
            inner: Some(Arc::new(Inner {
                flag: AtomicBool::new(false),
                deadline,
                checks_left: None,
            })),
        }
    }

    /// Cancelled from its (n+1)-th check on, as if its deadline passed right then: a
    /// computation stopped at each of its check points in turn, reproducibly (how the tests
    /// show that a stop anywhere leaves no trace).
    pub fn after_checks(n: usize) -> Cancel {
        Cancel {
            inner: Some(Arc::new(Inner {
                flag: AtomicBool::new(false),
                deadline: None,
                checks_left: Some(AtomicUsize::new(n)),
            })),
        }
    }

    pub fn cancel(&self) {
        if let Some(i) = &self.inner {
            i.flag.store(true, Ordering::Relaxed);
        }
    }

    pub fn is_cancelled(&self) -> bool {
        let Some(i) = &self.inner else {
            return false;
        };
        if i.flag.load(Ordering::Relaxed) {
            return true;
        }
        if let Some(left) = &i.checks_left
            && left
                .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |n| n.checked_sub(1))
                .is_err()
        {
            i.flag.store(true, Ordering::Relaxed);
            return true;
        }
        i.deadline.is_some_and(|d| Instant::now() >= d)
    }

    pub fn deadline(&self) -> Option<Instant> {
        self.inner.as_ref().and_then(|i| i.deadline)
    }

    /// An error naming `what` was stopped, when cancelled.
    pub fn check(&self, what: &str) -> crate::Result<()> {
        if self.is_cancelled() {
            Err(crate::Error::invalid(format!(
                "{what} was cancelled: the request's deadline passed or its client went away"
            )))
        } else {
            Ok(())
        }
    }

    /// A guard that cancels when dropped, unless [`CancelOnDrop::disarm`]ed: hold it in a
    /// request's future, so that dropping the future stops the work it started.
    pub fn on_drop(&self) -> CancelOnDrop {
        CancelOnDrop {
            cancel: Some(self.clone()),
        }
    }
}

/// Two handles are equal when they share the flag (or both never cancel).
impl PartialEq for Cancel {
    fn eq(&self, other: &Cancel) -> bool {
        match (&self.inner, &other.inner) {
            (None, None) => true,
            (Some(a), Some(b)) => Arc::ptr_eq(a, b),
            _ => false,
        }
    }
}

/// See [`Cancel::on_drop`].
#[derive(Debug)]
pub struct CancelOnDrop {
    cancel: Option<Cancel>,
}

impl CancelOnDrop {
    pub fn disarm(mut self) {
        self.cancel = None;
    }
}

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        if let Some(c) = &self.cancel {
            c.cancel();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn flags_deadlines_and_guards() {
        assert!(!Cancel::never().is_cancelled());
        let c = Cancel::new(None);
        let shared = c.clone();
        drop(c.on_drop());
        assert!(shared.is_cancelled());
        assert!(
            shared
                .check("scoring")
                .unwrap_err()
                .to_string()
                .contains("scoring")
        );
        let c = Cancel::new(None);
        c.on_drop().disarm();
        assert!(!c.is_cancelled());
        let c = Cancel::new(Some(Instant::now() - Duration::from_millis(1)));
        assert!(c.is_cancelled());
        // Two checks pass, then every one stops.
        let c = Cancel::after_checks(2);
        assert!(!c.is_cancelled() && !c.clone().is_cancelled());
        assert!(c.is_cancelled() && c.is_cancelled());
    }
}
