//! Clean shutdown on SIGINT / SIGTERM.
//!
//! A signal only sets a flag; the node loop checks [`Shutdown::requested`]
//! (poll with a timeout, e.g. 100 ms) and returns normally, so every DDS
//! participant is dropped and RustDDS announces that it leaves (peers see the
//! node go at once instead of after the lease time). A second signal while the
//! first is being handled terminates the process at once (exit code 130), so
//! a stuck node can still be stopped with a second Ctrl-C.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use signal_hook::consts::{SIGINT, SIGTERM};

use crate::KitError;

/// Shared "please stop" flag, set by SIGINT/SIGTERM or by [`Shutdown::request`].
#[derive(Clone, Debug)]
pub struct Shutdown {
    flag: Arc<AtomicBool>,
}

impl Shutdown {
    /// Installs the SIGINT/SIGTERM handlers.
    pub fn install() -> Result<Self, KitError> {
        let flag = Arc::new(AtomicBool::new(false));
        for sig in [SIGINT, SIGTERM] {
            // Order matters: the conditional exit fires only if the flag is
            // already set, i.e. on the second signal.
            signal_hook::flag::register_conditional_shutdown(sig, 130, Arc::clone(&flag))
                .and_then(|_| signal_hook::flag::register(sig, Arc::clone(&flag)))
                .map_err(|e| KitError::Env(format!("cannot install signal handler: {e}")))?;
        }
        Ok(Shutdown { flag })
    }

    /// A flag not connected to signals (tests, in-process loops).
    pub fn manual() -> Self {
        Shutdown { flag: Arc::new(AtomicBool::new(false)) }
    }

    pub fn requested(&self) -> bool {
        self.flag.load(Ordering::Relaxed)
    }

    pub fn request(&self) {
        self.flag.store(true, Ordering::Relaxed);
    }
}
