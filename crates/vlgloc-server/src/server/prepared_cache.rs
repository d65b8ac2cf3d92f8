//! The prepared maps the server keeps between requests, bounded in bytes
//! (`--max-prepared-bytes`): when a new one would pass the budget, the least recently used
//! are forgotten first. A forgotten map that a request still uses stays alive through that
//! request's `Arc` and is freed when it ends. The map just prepared is always kept, so a
//! single map larger than the budget is kept alone rather than prepared again per request.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use vlgloc_core::localizer::PreparedMap;

/// What the cache weighs its entries by.
pub trait Weighed {
    /// Heap bytes held, approximately.
    fn memory_bytes(&self) -> usize;
}

impl Weighed for PreparedMap {
    fn memory_bytes(&self) -> usize {
        PreparedMap::memory_bytes(self)
    }
}

/// Prepared values per slot (a map's name, or its `remove` variant), each valid for one
/// geometry key.
pub struct PreparedCache<T: Weighed = PreparedMap> {
    inner: Mutex<Inner<T>>,
    max_bytes: usize,
}

struct Inner<T> {
    entries: HashMap<String, Entry<T>>,
    /// Incremented at every use: an entry's `used` orders the evictions.
    clock: u64,
}

struct Entry<T> {
    key: u64,
    value: Arc<T>,
    bytes: usize,
    used: u64,
}

/// The cache's counts, for `/healthz`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CacheUsage {
    pub maps: usize,
    pub bytes: usize,
}

impl<T: Weighed> PreparedCache<T> {
    pub fn new(max_bytes: usize) -> PreparedCache<T> {
        PreparedCache {
            inner: Mutex::new(Inner {
                entries: HashMap::new(),
                clock: 0,
            }),
            max_bytes,
        }
    }

    /// The value of `slot` when it was prepared for `key` (its weight is measured again:
    /// a prepared map keeps its last hypothesis set).
    pub fn get(&self, slot: &str, key: u64) -> Option<Arc<T>> {
        let mut inner = self.inner.lock().unwrap();
        inner.clock += 1;
        let clock = inner.clock;
        let e = inner.entries.get_mut(slot).filter(|e| e.key == key)?;
        e.used = clock;
        e.bytes = e.value.memory_bytes();
        Some(e.value.clone())
    }

    /// Keep `value` as `slot`'s for `key`, then forget the least recently used others
    /// while the total passes the budget.
    pub fn insert(&self, slot: &str, key: u64, value: Arc<T>) {
        let mut inner = self.inner.lock().unwrap();
        inner.clock += 1;
        let entry = Entry {
            key,
            bytes: value.memory_bytes(),
            value,
            used: inner.clock,
        };
        inner.entries.insert(slot.to_string(), entry);
        while inner.entries.values().map(|e| e.bytes).sum::<usize>() > self.max_bytes {
            let oldest = (inner.entries.iter())
                .filter(|(s, _)| s.as_str() != slot)
                .min_by_key(|(_, e)| e.used)
                .map(|(s, _)| s.clone());
            match oldest {
                Some(s) => inner.entries.remove(&s),
                None => break,
            };
        }
    }

    pub fn usage(&self) -> CacheUsage {
        let inner = self.inner.lock().unwrap();
        CacheUsage {
            maps: inner.entries.len(),
            bytes: inner.entries.values().map(|e| e.bytes).sum(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Blob(usize);

    impl Weighed for Blob {
        fn memory_bytes(&self) -> usize {
            self.0
        }
    }

    #[test]
    fn the_least_recently_used_is_forgotten_first_and_the_budget_holds() {
        let c = PreparedCache::new(100);
        c.insert("a", 1, Arc::new(Blob(40)));
        c.insert("b", 1, Arc::new(Blob(40)));
        // `a` used after `b`: `b` is the one to go.
        assert!(c.get("a", 1).is_some());
        c.insert("c", 1, Arc::new(Blob(40)));
        assert!(c.get("b", 1).is_none());
        assert!(c.get("a", 1).is_some() && c.get("c", 1).is_some());
        assert_eq!(c.usage(), CacheUsage { maps: 2, bytes: 80 });
    }

    #[test]
    fn a_stale_key_misses_and_a_map_over_the_budget_is_kept_alone() {
        let c = PreparedCache::new(100);
        c.insert("a", 1, Arc::new(Blob(40)));
        assert!(c.get("a", 2).is_none(), "another geometry key");
        c.insert("big", 1, Arc::new(Blob(500)));
        assert!(c.get("a", 1).is_none());
        assert!(c.get("big", 1).is_some());
        assert_eq!(
            c.usage(),
            CacheUsage {
                maps: 1,
                bytes: 500
            }
        );
        // Replacing a slot's value replaces its weight.
        c.insert("big", 2, Arc::new(Blob(10)));
        assert_eq!(c.usage(), CacheUsage { maps: 1, bytes: 10 });
    }
}
