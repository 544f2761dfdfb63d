//! Exact-time synchronizer: joins several topics by header stamp.
//!
//! The learner needs `joint_states`, `imu` and `foot_pressure` of the *same*
//! sim step. They arrive on separate DDS topics in any order, possibly twice
//! (lockstep re-sends) or not at all. [`ExactSync`] holds partial sets keyed
//! by stamp and emits a set as soon as every slot is filled — like ROS
//! `message_filters::TimeSynchronizer`, but DDS-free and deterministic.
//!
//! Rules: a message for a key older than the newest emitted set is stale and
//! dropped; a second message for an already-filled slot replaces nothing
//! (duplicates are identical re-sends); when a set is emitted, every older
//! partial set is dropped (in lockstep it can never complete); at most
//! `max_pending` partial sets are kept, the oldest go first.
//!
//! Slots carry one message type `M`; with several topic types, use an enum,
//! e.g. `enum Sensor { Joints(JointState), Imu(Imu), Feet(FootPressure) }`.

use std::collections::BTreeMap;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SyncStats {
    pub emitted: u64,
    pub duplicates: u64,
    pub stale: u64,
    /// Partial sets discarded because a newer set completed or the pending
    /// limit was reached.
    pub dropped_sets: u64,
}

pub struct ExactSync<K, M> {
    slots: usize,
    max_pending: usize,
    pending: BTreeMap<K, Vec<Option<M>>>,
    last_emitted: Option<K>,
    stats: SyncStats,
}

impl<K: Ord + Copy, M> ExactSync<K, M> {
    pub fn new(slots: usize, max_pending: usize) -> Self {
        assert!(slots > 0 && max_pending > 0);
        ExactSync {
            slots,
            max_pending,
            pending: BTreeMap::new(),
            last_emitted: None,
            stats: Default::default(),
        }
    }

    /// Offers the message of `slot` (0-based topic index) for `key`. Returns
    /// the complete set, in slot order, when this message completes it.
    pub fn push(&mut self, slot: usize, key: K, msg: M) -> Option<(K, Vec<M>)> {
        assert!(slot < self.slots, "slot {slot} out of range");
        if self.last_emitted.is_some_and(|last| key <= last) {
            self.stats.stale += 1;
            return None;
        }
        let slots = self.slots;
        let set = self
            .pending
            .entry(key)
            .or_insert_with(|| (0..slots).map(|_| None).collect());
        if set[slot].is_some() {
            self.stats.duplicates += 1;
            return None;
        }
        set[slot] = Some(msg);
        if set.iter().all(Option::is_some) {
            let set = self.pending.remove(&key).expect("present");
            let older = self.pending.range(..key).count();
            self.stats.dropped_sets += older as u64;
            self.pending = self.pending.split_off(&key);
            self.last_emitted = Some(key);
            self.stats.emitted += 1;
            return Some((key, set.into_iter().map(|m| m.expect("complete")).collect()));
        }
        while self.pending.len() > self.max_pending {
            self.pending.pop_first();
            self.stats.dropped_sets += 1;
        }
        None
    }

    pub fn stats(&self) -> SyncStats {
        self.stats
    }

    /// Forgets everything (e.g. when stamps restart with a new episode).
    pub fn reset(&mut self) {
        self.pending.clear();
        self.last_emitted = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joins_by_key_in_any_order() {
        let mut s = ExactSync::<u64, &str>::new(3, 8);
        assert_eq!(s.push(1, 10, "imu10"), None);
        assert_eq!(s.push(0, 11, "js11"), None);
        assert_eq!(s.push(0, 10, "js10"), None);
        assert_eq!(s.push(2, 10, "fp10"), Some((10, vec!["js10", "imu10", "fp10"])));
        assert_eq!(s.push(2, 11, "fp11"), None);
        assert_eq!(s.push(1, 11, "imu11"), Some((11, vec!["js11", "imu11", "fp11"])));
    }

    #[test]
    fn drops_duplicates_stale_and_superseded_sets() {
        let mut s = ExactSync::<u64, u32>::new(2, 2);
        s.push(0, 1, 0);
        s.push(0, 2, 0);
        assert_eq!(s.push(0, 2, 9), None, "duplicate");
        assert_eq!(s.push(1, 2, 1), Some((2, vec![0, 1])));
        assert_eq!(s.push(1, 1, 1), None, "stale: older than the emitted set");
        s.push(0, 3, 0);
        s.push(0, 4, 0);
        s.push(0, 5, 0); // exceeds max_pending: key 3 dropped
        assert_eq!(s.push(1, 3, 1), None);
        assert_eq!(s.push(1, 5, 1), Some((5, vec![0, 1])));
        let st = s.stats();
        assert_eq!((st.emitted, st.duplicates, st.stale), (2, 1, 1));
        assert_eq!(
            st.dropped_sets,
            1 /* key 1 */ + 2 /* key 3 twice via limit */ + 1 /* key 4 */
        );
    }
}
