//! Waiting on several DDS readers at once (subscriptions, service ends, raw
//! readers): one mio `Poll`, every wait capped so shutdown is noticed; and
//! draining them past undecodable samples ([`take`], [`take_with_info`],
//! [`undecodable`]).
//! Readers notify edge-triggered, so after a wake-up the caller drains every
//! reader it owns; the waiter only says "something may be ready".
//!
//! On a thread that runs its participant's RustDDS event loop inline (the
//! `dds_inline_event_loop` parameter) a wait is one pass of that loop
//! instead (`rustdds::spin_once`): the pass is what files samples in the
//! readers, so "something may be ready" holds after it just the same, and
//! the readers need not be registered (unregistered, they cost no
//! notification).

use std::collections::BTreeSet;
use std::sync::Mutex;
use std::time::Duration;

use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token, event::Source};
use ros2_client::{MessageInfo, ReadError, Subscription};
use serde::de::DeserializeOwned;

use crate::KitError;

/// The next sample of `sub` on `topic`, if any. One that cannot be decoded
/// (a foreign writer's malformed payload) is logged and skipped, as rclcpp
/// does: RustDDS consumes a sample whether it decodes or not, so it costs that
/// sample, not the node. Any other read error stops the node.
pub fn take<M: DeserializeOwned + 'static>(sub: &Subscription<M>, topic: &str) -> Result<Option<M>, KitError> {
    Ok(take_with_info(sub, topic)?.map(|(m, _)| m))
}

/// [`take`], with the sample's metadata (its writer, its source timestamp).
pub fn take_with_info<M: DeserializeOwned + 'static>(
    sub: &Subscription<M>,
    topic: &str,
) -> Result<Option<(M, MessageInfo)>, KitError> {
    loop {
        match sub.take() {
            Ok(sample) => return Ok(sample),
            Err(ReadError::Deserialization { reason }) => undecodable(topic, &reason),
            Err(e) => return Err(KitError::Dds(format!("{topic}: {e}"))),
        }
    }
}

/// Longest single wait, so that a shutdown request is seen promptly.
pub const MAX_WAIT: Duration = Duration::from_millis(100);

/// Logs a sample of `topic` that could not be decoded and was skipped: the
/// first of a topic as a warning, later ones as debug lines, so that a writer
/// sending them at the control rate does not flood the log.
pub fn undecodable(topic: &str, why: &dyn std::fmt::Display) {
    static WARNED: Mutex<BTreeSet<String>> = Mutex::new(BTreeSet::new());
    if WARNED.lock().map_or(true, |mut w| w.insert(topic.to_owned())) {
        tracing::warn!("{topic}: an undecodable sample skipped (later ones on this topic at debug level): {why}")
    } else {
        tracing::debug!("{topic}: an undecodable sample skipped: {why}")
    }
}

pub struct Waiter {
    poll: Poll,
    events: Events,
    next: usize,
}

impl Waiter {
    pub fn new() -> Result<Self, KitError> {
        let poll = Poll::new().map_err(|e| KitError::Other(format!("mio poll: {e}")))?;
        Ok(Waiter {
            poll,
            events: Events::with_capacity(64),
            next: 0,
        })
    }

    /// Registers a reader; its notifications wake [`wait`](Self::wait). On a
    /// thread that runs its event loop inline, nothing to do: that loop's
    /// pass is the wait, so only readers of that thread's participant may
    /// be waited for there.
    pub fn register(&mut self, source: &mut impl Source) -> Result<(), KitError> {
        if ros2_client::dds::rustdds::runs_inline_here() {
            return Ok(());
        }
        self.poll
            .registry()
            .register(source, Token(self.next), Interest::READABLE)
            .map_err(|e| KitError::Other(format!("mio register: {e}")))?;
        self.next += 1;
        Ok(())
    }

    /// Waits until a registered reader may have data or `timeout` (capped
    /// at [`MAX_WAIT`]) passes; on a thread that runs its event loop inline,
    /// runs one pass of it, which waits at most as long.
    pub fn wait(&mut self, timeout: Duration) -> Result<(), KitError> {
        if ros2_client::dds::rustdds::spin_once(timeout.min(MAX_WAIT)) {
            return Ok(());
        }
        match self.poll.poll(&mut self.events, Some(timeout.min(MAX_WAIT))) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Ok(()),
            Err(e) => Err(KitError::Other(format!("mio poll: {e}"))),
        }
    }
}
