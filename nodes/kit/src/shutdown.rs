//! Clean shutdown on SIGINT / SIGTERM / SIGHUP.
//!
//! A signal only sets a flag; the node loop checks [`Shutdown::requested`]
//! (poll with a timeout, e.g. 100 ms) and returns normally, so every DDS
//! participant is dropped and RustDDS announces that it leaves (peers see the
//! node go at once instead of after the lease time). A second signal more than
//! [`FORCE_AFTER`] after the first terminates the process at once (exit code
//! 130), so a stuck node can still be stopped with a second Ctrl-C. Signals
//! that arrive together count as one: a terminal's Ctrl-C reaches the whole
//! process group, and `launch-scripts/learn.sh` forwards it to its nodes as
//! SIGTERM a moment later; that pair must not kill a node that is finishing
//! its episode's bag. SIGHUP (the terminal closed, an ssh session dropped)
//! stops a node the same way, so the supervisor still finishes its bag,
//! unless it was ignored when the node started (`nohup`), which stays so.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};

use crate::KitError;

/// A second stop signal later than this after the first exits at once.
pub const FORCE_AFTER: Duration = Duration::from_secs(1);

/// Shared "please stop" flag, set by SIGINT/SIGTERM/SIGHUP.
#[derive(Clone, Debug)]
pub struct Shutdown {
    flag: Arc<AtomicBool>,
}

impl Shutdown {
    /// Installs the SIGINT/SIGTERM/SIGHUP handlers.
    pub fn install() -> Result<Self, KitError> {
        let flag = Arc::new(AtomicBool::new(false));
        let base = Instant::now();
        // Time of the first signal, ns since `base` + 1 (0 = none yet).
        let first = Arc::new(AtomicU64::new(0));
        let hup = if ignored(SIGHUP) { None } else { Some(SIGHUP) };
        for sig in [Some(SIGINT), Some(SIGTERM), hup].into_iter().flatten() {
            let (flag, first) = (Arc::clone(&flag), Arc::clone(&first));
            let handler = move || {
                // Only atomics and the monotonic clock (clock_gettime, which
                // is async-signal-safe) in here.
                let now = base.elapsed().as_nanos() as u64 + 1;
                match first.compare_exchange(0, now, Ordering::SeqCst, Ordering::SeqCst) {
                    Ok(_) => flag.store(true, Ordering::SeqCst),
                    Err(t0) if now.saturating_sub(t0) > FORCE_AFTER.as_nanos() as u64 => {
                        signal_hook::low_level::exit(130)
                    }
                    Err(_) => {}
                }
            };
            // SAFETY: the handler only touches atomics and reads the
            // monotonic clock; low_level::exit is _exit(2).
            unsafe { signal_hook::low_level::register(sig, handler) }
                .map_err(|e| KitError::Env(format!("cannot install signal handler: {e}")))?;
        }
        Ok(Shutdown { flag })
    }

    /// A flag not connected to signals (tests, in-process loops).
    pub fn manual() -> Self {
        Shutdown {
            flag: Arc::new(AtomicBool::new(false)),
        }
    }

    pub fn requested(&self) -> bool {
        self.flag.load(Ordering::Relaxed)
    }
}

/// Whether `sig` was set to be ignored when the process started (`nohup`
/// ignores SIGHUP for the program it starts).
fn ignored(sig: i32) -> bool {
    // SAFETY: a null new action only reads the current one into `old`.
    unsafe {
        let mut old: libc::sigaction = std::mem::zeroed();
        libc::sigaction(sig, std::ptr::null(), &mut old) == 0 && old.sa_sigaction == libc::SIG_IGN
    }
}
