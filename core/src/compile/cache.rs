//! Compiled pieces kept for reuse within a memory budget: a mode met again is not compiled
//! again, and when what the cache holds exceeds its budget the pieces used least recently are
//! dropped (compiled again if they are needed again).
//!
//! Without a bound, a run that meets many modes keeps every one: the 10,000-inertia chain's
//! modes take some 40 MB each (mode and impulse problem), so a run meeting a new mode per
//! event grew by that much at every event.

use rustc_hash::FxHashMap as HashMap;
use std::collections::BTreeMap;
use std::hash::Hash;
use std::sync::{Mutex, MutexGuard};

/// The budget a system's cache starts with: 128 MiB.
pub(crate) const DEFAULT_BUDGET: usize = 128 << 20;

/// Values by key, each with its size in bytes, within a budget; shared by every run and
/// thread.
pub(crate) struct Cache<K, V> {
    state: Mutex<State<K, V>>,
}

struct State<K, V> {
    entries: HashMap<K, Entry<V>>,
    /// The keys by their last use, oldest first.
    by_use: BTreeMap<u64, K>,
    /// Counts uses, so that each use has its own place in `by_use`.
    clock: u64,
    /// What the entries hold together.
    bytes: usize,
    budget: usize,
}

struct Entry<V> {
    value: V,
    bytes: usize,
    used: u64,
}

impl<K: Hash + Eq + Clone, V: Clone> Cache<K, V> {
    /// An empty cache of `budget` bytes.
    pub(crate) fn new(budget: usize) -> Cache<K, V> {
        Cache {
            state: Mutex::new(State {
                entries: HashMap::default(),
                by_use: BTreeMap::new(),
                clock: 0,
                bytes: 0,
                budget,
            }),
        }
    }

    fn lock(&self) -> MutexGuard<'_, State<K, V>> {
        // A poisoned lock only means another thread panicked mid-update; the map is valid.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The value for `key`: the cached one, or the one `build` makes (outside the lock, so
    /// other threads go on) with its size in bytes, kept if the budget allows.
    pub(crate) fn get_or_build<E>(
        &self,
        key: K,
        build: impl FnOnce(&K) -> Result<(V, usize), E>,
    ) -> Result<V, E> {
        {
            let mut state = self.lock();
            if let Some(value) = state.touch(&key) {
                return Ok(value);
            }
        }
        let (value, bytes) = build(&key)?;
        let mut state = self.lock();
        // Another thread may have built it meanwhile: keep one.
        if let Some(value) = state.touch(&key) {
            return Ok(value);
        }
        state.clock += 1;
        let used = state.clock;
        state.by_use.insert(used, key.clone());
        state.bytes += bytes;
        state.entries.insert(
            key,
            Entry {
                value: value.clone(),
                bytes,
                used,
            },
        );
        let evicted = state.evict();
        drop(state);
        // Freed after the lock: a whole model's expressions take a while to free.
        drop(evicted);
        Ok(value)
    }

    /// Sets the budget, evicting at once what exceeds it.
    pub(crate) fn set_budget(&self, budget: usize) {
        let evicted = {
            let mut state = self.lock();
            state.budget = budget;
            state.evict()
        };
        drop(evicted);
    }

    /// The budget in bytes.
    pub(crate) fn budget(&self) -> usize {
        self.lock().budget
    }

    /// What the cached values hold, in bytes (by the sizes `build` gave).
    pub(crate) fn bytes(&self) -> usize {
        self.lock().bytes
    }

    /// How many cached values satisfy `filter`.
    pub(crate) fn count(&self, filter: impl Fn(&K) -> bool) -> usize {
        self.lock().entries.keys().filter(|k| filter(k)).count()
    }
}

impl<K: Hash + Eq + Clone, V: Clone> State<K, V> {
    /// The cached value for `key`, marked as just used.
    fn touch(&mut self, key: &K) -> Option<V> {
        self.clock += 1;
        let now = self.clock;
        let entry = self.entries.get_mut(key)?;
        let before = std::mem::replace(&mut entry.used, now);
        let value = entry.value.clone();
        if let Some(k) = self.by_use.remove(&before) {
            self.by_use.insert(now, k);
        }
        Some(value)
    }

    /// Removes the least recently used entries while they exceed the budget, keeping the
    /// most recent one whatever its size (its caller holds it anyway); returns them, for the
    /// caller to drop once it has released the lock.
    fn evict(&mut self) -> Vec<V> {
        let mut evicted = Vec::new();
        while self.bytes > self.budget && self.entries.len() > 1 {
            let Some((_, key)) = self.by_use.pop_first() else {
                break;
            };
            if let Some(entry) = self.entries.remove(&key) {
                self.bytes -= entry.bytes;
                evicted.push(entry.value);
            }
        }
        evicted
    }
}

impl<K, V> std::fmt::Debug for Cache<K, V> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let state = self.state.lock().unwrap_or_else(|p| p.into_inner());
        f.debug_struct("Cache")
            .field("entries", &state.entries.len())
            .field("bytes", &state.bytes)
            .field("budget", &state.budget)
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn put(c: &Cache<u32, u32>, key: u32, bytes: usize) -> u32 {
        c.get_or_build(key, |k| Ok::<_, ()>((*k * 10, bytes)))
            .unwrap()
    }

    #[test]
    fn the_least_recently_used_go_first_and_a_hit_is_not_built_again() {
        let c: Cache<u32, u32> = Cache::new(30);
        put(&c, 1, 10);
        put(&c, 2, 10);
        put(&c, 3, 10);
        assert_eq!(c.bytes(), 30);
        // 1 used again: 2 is now the oldest, and goes when 4 comes.
        assert_eq!(
            c.get_or_build(1, |_| -> Result<(u32, usize), ()> { panic!("built again") }),
            Ok(10)
        );
        put(&c, 4, 10);
        assert_eq!(c.bytes(), 30);
        let cached: Vec<u32> = (1..=4).filter(|k| c.count(|x| x == k) == 1).collect();
        assert_eq!(cached, [1, 3, 4]);
    }

    #[test]
    fn a_value_larger_than_the_budget_is_kept_alone_until_the_next() {
        let c: Cache<u32, u32> = Cache::new(25);
        put(&c, 1, 10);
        put(&c, 2, 40);
        assert_eq!((c.count(|_| true), c.bytes()), (1, 40));
        put(&c, 3, 5);
        assert_eq!((c.count(|_| true), c.bytes()), (1, 5));
        // A smaller budget evicts at once; a build that fails keeps nothing.
        put(&c, 4, 5);
        c.set_budget(5);
        assert_eq!((c.count(|k| *k == 4), c.bytes()), (1, 5));
        assert_eq!(
            c.get_or_build(9, |_| Err::<(u32, usize), _>("no")),
            Err("no")
        );
        assert_eq!(c.count(|k| *k == 9), 0);
    }
}
