//! Lockstep request/answer, keyed by stamp or sequence, without DDS.
//!
//! Measured RustDDS behaviour (see the README) shows that a "reliable" sample
//! can arrive late, twice, or never. Lockstep therefore never trusts one
//! delivery:
//! - the [`Requester`] keeps the outstanding request and re-sends it when no
//!   answer came within a wall-clock timeout; answers for older keys (stale)
//!   and second answers for the current key (duplicates) are counted and
//!   ignored;
//! - the [`Responder`] caches its answer for the newest key and answers a
//!   duplicate request from the cache, never computing it twice (the
//!   computation may advance state, e.g. a learner's CPG), and ignores
//!   requests older than the newest key.
//!
//! Keys must grow strictly from request to request. When stamps restart (a new
//! episode resets sim time), use a key such as `(episode, stamp)` or call
//! `reset` on both sides.
//!
//! Both halves are generic over a send closure, so they are unit-tested here
//! without DDS; [`crate::lockstep_dds`] is the thin DDS adapter.

use std::time::{Duration, Instant};

/// What the requester made of one received answer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// The answer completed the outstanding request (all parties answered).
    Completed,
    /// Accepted; other parties still have to answer the same key.
    Partial,
    /// This party already answered the current key (a re-sent answer).
    Duplicate,
    /// The key is older than the outstanding one (a late answer).
    Stale,
    /// No request with this key was ever sent (newer than outstanding), or the
    /// party index is out of range.
    Unexpected,
}

/// Counters for diagnostics and tests.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RequesterStats {
    pub requests: u64,
    pub resends: u64,
    pub duplicates: u64,
    pub stale: u64,
    pub unexpected: u64,
}

struct Pending<K, Req> {
    key: K,
    request: Req,
    answered: Vec<bool>,
    sent_at: Instant,
}

/// The side that asks and waits: one outstanding key at a time, answered by
/// `parties` independent responders (e.g. learner and stability indicator).
pub struct Requester<K, Req> {
    parties: usize,
    timeout: Duration,
    pending: Option<Pending<K, Req>>,
    /// Newest key sent so far (completed or not), for stale detection.
    last_key: Option<K>,
    /// True when the request for `last_key` has been completed.
    last_completed: bool,
    stats: RequesterStats,
}

impl<K: Ord + Copy + std::fmt::Debug, Req> Requester<K, Req> {
    pub fn new(parties: usize, timeout: Duration) -> Self {
        assert!(parties > 0, "a lockstep request needs at least one party");
        Requester {
            parties,
            timeout,
            pending: None,
            last_key: None,
            last_completed: false,
            stats: Default::default(),
        }
    }

    /// Sends the request for `key` (strictly greater than every earlier key)
    /// and makes it the outstanding one. An unfinished earlier request is
    /// abandoned.
    pub fn send<E>(
        &mut self,
        key: K,
        request: Req,
        now: Instant,
        mut send: impl FnMut(&Req) -> Result<(), E>,
    ) -> Result<(), E> {
        if let Some(last) = self.last_key {
            assert!(key > last, "lockstep keys must grow: {key:?} after {last:?}");
        }
        send(&request)?;
        self.stats.requests += 1;
        self.last_key = Some(key);
        self.last_completed = false;
        self.pending = Some(Pending {
            key,
            request,
            answered: vec![false; self.parties],
            sent_at: now,
        });
        Ok(())
    }

    /// Classifies an answer from `party` for `key`.
    pub fn on_answer(&mut self, party: usize, key: K) -> Verdict {
        let verdict = self.classify(party, key);
        match verdict {
            Verdict::Duplicate => self.stats.duplicates += 1,
            Verdict::Stale => self.stats.stale += 1,
            Verdict::Unexpected => self.stats.unexpected += 1,
            Verdict::Completed | Verdict::Partial => {}
        }
        verdict
    }

    fn classify(&mut self, party: usize, key: K) -> Verdict {
        if party >= self.parties {
            return Verdict::Unexpected;
        }
        let Some(last) = self.last_key else {
            return Verdict::Unexpected;
        };
        if key < last {
            return Verdict::Stale;
        }
        if key > last {
            return Verdict::Unexpected;
        }
        let Some(p) = self.pending.as_mut() else {
            // `key == last` and nothing pending: the request completed earlier.
            return if self.last_completed {
                Verdict::Duplicate
            } else {
                Verdict::Unexpected
            };
        };
        if p.answered[party] {
            return Verdict::Duplicate;
        }
        p.answered[party] = true;
        if p.answered.iter().all(|a| *a) {
            self.pending = None;
            self.last_completed = true;
            Verdict::Completed
        } else {
            Verdict::Partial
        }
    }

    /// Re-sends the outstanding request if its timeout has passed. Returns
    /// whether it re-sent.
    pub fn poll<E>(&mut self, now: Instant, mut send: impl FnMut(&Req) -> Result<(), E>) -> Result<bool, E> {
        let timeout = self.timeout;
        let Some(p) = self.pending.as_mut() else {
            return Ok(false);
        };
        if now.duration_since(p.sent_at) < timeout {
            return Ok(false);
        }
        send(&p.request)?;
        p.sent_at = now;
        self.stats.resends += 1;
        Ok(true)
    }

    /// When [`poll`](Self::poll) will next re-send, if a request is outstanding.
    pub fn deadline(&self) -> Option<Instant> {
        self.pending.as_ref().map(|p| p.sent_at + self.timeout)
    }

    /// The outstanding key, if any.
    pub fn waiting_for(&self) -> Option<K> {
        self.pending.as_ref().map(|p| p.key)
    }

    pub fn stats(&self) -> RequesterStats {
        self.stats
    }

    /// Forgets all keys (e.g. when stamps restart with a new episode).
    pub fn reset(&mut self) {
        self.pending = None;
        self.last_key = None;
        self.last_completed = false;
    }
}

/// How the responder treated one request.
#[derive(Debug, PartialEq, Eq)]
pub enum Reply<'a, A> {
    /// A new key: the answer was computed now. Send it.
    Fresh(&'a A),
    /// The newest key again: the cached answer, not recomputed. Send it again,
    /// since the first copy may be what got lost.
    Repeat(&'a A),
    /// Older than the newest key: a late duplicate. Send nothing.
    Stale,
}

impl<A> Reply<'_, A> {
    /// The answer to send, if any.
    pub fn answer(&self) -> Option<&A> {
        match self {
            Reply::Fresh(a) | Reply::Repeat(a) => Some(a),
            Reply::Stale => None,
        }
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ResponderStats {
    pub computed: u64,
    pub repeated: u64,
    pub stale: u64,
}

/// The side that answers: idempotent per key.
pub struct Responder<K, A> {
    last: Option<(K, A)>,
    stats: ResponderStats,
}

impl<K: Ord + Copy, A> Default for Responder<K, A> {
    fn default() -> Self {
        Responder {
            last: None,
            stats: Default::default(),
        }
    }
}

impl<K: Ord + Copy, A> Responder<K, A> {
    pub fn new() -> Self {
        Self::default()
    }

    /// Answers the request for `key`; `compute` runs only for a new key.
    pub fn handle(&mut self, key: K, compute: impl FnOnce() -> A) -> Reply<'_, A> {
        match self.last.as_ref().map(|(k, _)| key.cmp(k)) {
            Some(std::cmp::Ordering::Less) => {
                self.stats.stale += 1;
                Reply::Stale
            }
            Some(std::cmp::Ordering::Equal) => {
                self.stats.repeated += 1;
                Reply::Repeat(&self.last.as_ref().expect("just matched").1)
            }
            Some(std::cmp::Ordering::Greater) | None => {
                self.stats.computed += 1;
                self.last = Some((key, compute()));
                Reply::Fresh(&self.last.as_ref().expect("just set").1)
            }
        }
    }

    pub fn stats(&self) -> ResponderStats {
        self.stats
    }

    /// The newest key answered, so a node that joins several inputs per key
    /// can tell a re-sent input of that key from the first input of the next.
    pub fn last_key(&self) -> Option<K> {
        self.last.as_ref().map(|(k, _)| *k)
    }

    /// Forgets the cached answer (e.g. when stamps restart with a new episode).
    pub fn reset(&mut self) {
        self.last = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::VecDeque;

    const T: Duration = Duration::from_millis(10);

    #[test]
    fn resends_after_timeout_until_answered() {
        let t0 = Instant::now();
        let mut sent = Vec::new();
        let mut r = Requester::<u64, &str>::new(1, T);
        r.send(1, "req1", t0, |q| {
            sent.push(*q);
            Ok::<_, ()>(())
        })
        .unwrap();
        assert!(
            !r.poll(t0 + T / 2, |q| {
                sent.push(*q);
                Ok::<_, ()>(())
            })
            .unwrap()
        );
        assert!(
            r.poll(t0 + T, |q| {
                sent.push(*q);
                Ok::<_, ()>(())
            })
            .unwrap()
        );
        assert_eq!(r.deadline(), Some(t0 + 2 * T));
        assert_eq!(sent, vec!["req1", "req1"]);
        assert_eq!(r.on_answer(0, 1), Verdict::Completed);
        assert_eq!(r.on_answer(0, 1), Verdict::Duplicate);
        assert!(
            !r.poll(t0 + 10 * T, |_| Ok::<_, ()>(())).unwrap(),
            "nothing outstanding"
        );
        assert_eq!(r.stats().resends, 1);
    }

    #[test]
    fn stale_duplicate_and_unexpected_answers_are_ignored() {
        let t0 = Instant::now();
        let mut r = Requester::<u64, ()>::new(2, T);
        r.send(5, (), t0, |_| Ok::<_, ()>(())).unwrap();
        assert_eq!(r.on_answer(0, 4), Verdict::Stale);
        assert_eq!(r.on_answer(0, 6), Verdict::Unexpected);
        assert_eq!(r.on_answer(2, 5), Verdict::Unexpected);
        assert_eq!(r.on_answer(0, 5), Verdict::Partial);
        assert_eq!(r.on_answer(0, 5), Verdict::Duplicate);
        assert_eq!(r.waiting_for(), Some(5));
        assert_eq!(r.on_answer(1, 5), Verdict::Completed);
        assert_eq!(r.waiting_for(), None);
        let s = r.stats();
        assert_eq!((s.stale, s.duplicates, s.unexpected), (1, 1, 2));
    }

    #[test]
    fn responder_answers_duplicates_from_cache() {
        let mut calls = 0;
        let mut r = Responder::<u64, u64>::new();
        assert_eq!(
            r.handle(1, || {
                calls += 1;
                10
            }),
            Reply::Fresh(&10)
        );
        assert_eq!(
            r.handle(1, || {
                calls += 1;
                99
            }),
            Reply::Repeat(&10)
        );
        assert_eq!(
            r.handle(2, || {
                calls += 1;
                20
            }),
            Reply::Fresh(&20)
        );
        assert_eq!(
            r.handle(1, || {
                calls += 1;
                99
            }),
            Reply::Stale
        );
        assert_eq!(calls, 2);
        r.reset();
        assert_eq!(r.handle(1, || 11), Reply::Fresh(&11));
    }

    /// A lossy, duplicating, reordering channel between the two halves: every
    /// step still completes exactly once, in order, and the responder computes
    /// each key exactly once.
    #[test]
    fn survives_loss_duplication_and_delay() {
        let mut rng = 0x2545_f491_4f6c_dd1du64;
        let mut rand = move || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            rng % 100
        };
        let mut now = Instant::now();
        let mut req = Requester::<u64, u64>::new(1, T);
        let mut resp = Responder::<u64, u64>::new();
        let mut to_resp: VecDeque<u64> = VecDeque::new();
        let mut to_req: VecDeque<u64> = VecDeque::new();
        let mut computed = Vec::new();
        let mut completed = Vec::new();
        fn wire(q: u64, r: u64, to: &mut VecDeque<u64>) {
            if r >= 20 {
                to.push_back(q); // 20 % lost
            }
            if r >= 90 {
                to.push_back(q); // 10 % duplicated
            }
        }
        for step in 1..=2000u64 {
            let r = rand();
            req.send(step, step, now, |q| {
                wire(*q, r, &mut to_resp);
                Ok::<_, ()>(())
            })
            .unwrap();
            while req.waiting_for().is_some() {
                now += Duration::from_millis(3);
                if let Some(q) = to_resp.pop_front()
                    && let Some(a) = resp
                        .handle(q, || {
                            computed.push(q);
                            q * 2
                        })
                        .answer()
                {
                    wire(*a, rand(), &mut to_req);
                }
                if let Some(a) = to_req.pop_front()
                    && req.on_answer(0, a / 2) == Verdict::Completed
                {
                    completed.push(a / 2);
                }
                let r = rand();
                req.poll(now, |q| {
                    wire(*q, r, &mut to_resp);
                    Ok::<_, ()>(())
                })
                .unwrap();
            }
        }
        let expect: Vec<u64> = (1..=2000).collect();
        assert_eq!(completed, expect);
        assert_eq!(computed, expect);
        assert!(
            req.stats().resends > 100,
            "the channel really lost messages: {:?}",
            req.stats()
        );
    }
}
