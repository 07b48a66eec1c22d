//! A process-wide, bounded store of things made once and shared (the projector's pattern, the
//! sensor's reference image): the same key gives the same `Arc`.

use std::sync::{Arc, Mutex};

/// The last `keep` values made, by key (compared with `==`; a few entries, so a list).
pub struct Kept<K, V> {
    made: Mutex<Vec<(K, Arc<V>)>>,
    keep: usize,
}

impl<K: PartialEq, V> Kept<K, V> {
    /// An empty store of at most `keep` values.
    pub const fn new(keep: usize) -> Self {
        Kept {
            made: Mutex::new(Vec::new()),
            keep,
        }
    }

    /// The value kept for `key`, or `make()`'s, kept. `make` runs without the lock held (two
    /// threads may both make one; the first kept is the one both get).
    pub fn get_or_make(&self, key: K, make: impl FnOnce() -> V) -> Arc<V> {
        let found =
            |made: &Vec<(K, Arc<V>)>| made.iter().find(|(k, _)| *k == key).map(|(_, v)| v.clone());
        // A poisoned lock only means another thread panicked holding it: the list is still a
        // list of finished values.
        if let Some(v) = found(&self.made.lock().unwrap_or_else(|e| e.into_inner())) {
            return v;
        }
        let made = Arc::new(make());
        let mut list = self.made.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(v) = found(&list) {
            return v;
        }
        if list.len() >= self.keep {
            list.remove(0);
        }
        list.push((key, made.clone()));
        made
    }
}
