//! Thin DDS adapter for [`crate::lockstep`]: one request topic, one answer
//! topic, one responder. All protocol decisions (re-send, stale, duplicate)
//! are made by the DDS-free [`Requester`] / [`Responder`]; this file only
//! moves samples and waits on a mio `Poll`.
//!
//! Subscriptions notify edge-triggered, so every wake-up drains the reader
//! completely, and every wait is capped at [`MAX_WAIT`] so a shutdown request
//! is noticed even when the peer is gone.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use ros2_client::{Gid, Publisher, Subscription};
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::KitError;
use crate::lockstep::{Requester, RequesterStats, Responder, ResponderStats, Verdict};
use crate::shutdown::Shutdown;
use crate::waiter::{MAX_WAIT, Waiter};

fn waiter_on<M: DeserializeOwned>(sub: &mut Subscription<M>) -> Result<Waiter, KitError> {
    let mut waiter = Waiter::new()?;
    waiter.register(sub)?;
    Ok(waiter)
}

fn publish<M: Serialize + Clone>(p: &Publisher<M>, m: &M) -> Result<(), KitError> {
    p.publish(m.clone()).map_err(|e| KitError::Dds(format!("publish: {e}")))
}

/// Requesting side: `call` blocks until the answer for its key arrives.
pub struct LockstepClient<K, Req: Serialize, Ans> {
    publisher: Publisher<Req>,
    subscription: Subscription<Ans>,
    requester: Requester<K, Req>,
    key_of: fn(&Ans) -> K,
    waiter: Waiter,
}

impl<K, Req, Ans> LockstepClient<K, Req, Ans>
where
    K: Ord + Copy + std::fmt::Debug,
    Req: Serialize + Clone,
    Ans: DeserializeOwned + 'static,
{
    /// `key_of` extracts the key an answer refers to (e.g. its header stamp).
    pub fn new(
        publisher: Publisher<Req>,
        mut subscription: Subscription<Ans>,
        resend_timeout: Duration,
        key_of: fn(&Ans) -> K,
    ) -> Result<Self, KitError> {
        let waiter = waiter_on(&mut subscription)?;
        Ok(LockstepClient {
            publisher,
            subscription,
            requester: Requester::new(1, resend_timeout),
            key_of,
            waiter,
        })
    }

    /// Sends `request` for `key` and waits for its answer, re-sending after
    /// each timeout. `Ok(None)` when shutdown was requested meanwhile.
    pub fn call(&mut self, key: K, request: Req, shutdown: &Shutdown) -> Result<Option<Ans>, KitError> {
        let publisher = &self.publisher;
        self.requester
            .send(key, request, Instant::now(), |r| publish(publisher, r))?;
        loop {
            while let Some((answer, _)) = self
                .subscription
                .take()
                .map_err(|e| KitError::Dds(format!("take: {e}")))?
            {
                if self.requester.on_answer(0, (self.key_of)(&answer)) == Verdict::Completed {
                    return Ok(Some(answer));
                }
            }
            if shutdown.requested() {
                return Ok(None);
            }
            let now = Instant::now();
            self.requester.poll(now, |r| publish(publisher, r))?;
            let deadline = self.requester.deadline().unwrap_or(now + MAX_WAIT);
            self.waiter.wait(deadline.saturating_duration_since(now))?;
        }
    }

    pub fn stats(&self) -> RequesterStats {
        self.requester.stats()
    }
}

/// Answering side: each request is answered once per key; duplicates get the
/// cached answer.
///
/// Keys only grow *per requester*: a requester that restarts (a new process,
/// hence a new DDS writer) starts again from step 1, which a single
/// responder would ignore forever as stale. So the server keeps one
/// [`Responder`] per request writer (its GID).
pub struct LockstepServer<K, Req, Ans: Serialize> {
    subscription: Subscription<Req>,
    publisher: Publisher<Ans>,
    responders: BTreeMap<Gid, Responder<K, Ans>>,
    key_of: fn(&Req) -> K,
    waiter: Waiter,
}

impl<K, Req, Ans> LockstepServer<K, Req, Ans>
where
    K: Ord + Copy,
    Req: DeserializeOwned + 'static,
    Ans: Serialize + Clone,
{
    pub fn new(
        mut subscription: Subscription<Req>,
        publisher: Publisher<Ans>,
        key_of: fn(&Req) -> K,
    ) -> Result<Self, KitError> {
        let waiter = waiter_on(&mut subscription)?;
        Ok(LockstepServer {
            subscription,
            publisher,
            responders: BTreeMap::new(),
            key_of,
            waiter,
        })
    }

    /// Answers every request that is already waiting, then waits up to
    /// `timeout` (capped at [`MAX_WAIT`]) for more. Returns how many requests
    /// were handled (fresh, repeated or stale).
    pub fn serve_once(&mut self, timeout: Duration, mut handler: impl FnMut(&Req) -> Ans) -> Result<usize, KitError> {
        let mut handled = self.drain(&mut handler)?;
        if handled == 0 {
            self.waiter.wait(timeout)?;
            handled = self.drain(&mut handler)?;
        }
        Ok(handled)
    }

    /// Serves until shutdown is requested.
    pub fn serve(&mut self, shutdown: &Shutdown, mut handler: impl FnMut(&Req) -> Ans) -> Result<(), KitError> {
        while !shutdown.requested() {
            self.serve_once(MAX_WAIT, &mut handler)?;
        }
        Ok(())
    }

    fn drain(&mut self, handler: &mut impl FnMut(&Req) -> Ans) -> Result<usize, KitError> {
        let mut n = 0;
        while let Some((req, info)) = self
            .subscription
            .take()
            .map_err(|e| KitError::Dds(format!("take: {e}")))?
        {
            n += 1;
            let responder = self.responders.entry(info.publisher_gid()).or_default();
            if let Some(answer) = responder.handle((self.key_of)(&req), || handler(&req)).answer() {
                publish(&self.publisher, answer)?;
            }
        }
        Ok(n)
    }

    /// Totals over all requesters seen.
    pub fn stats(&self) -> ResponderStats {
        self.responders
            .values()
            .map(Responder::stats)
            .fold(ResponderStats::default(), |a, s| ResponderStats {
                computed: a.computed + s.computed,
                repeated: a.repeated + s.repeated,
                stale: a.stale + s.stale,
            })
    }
}
