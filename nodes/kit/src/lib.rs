//! toddler_kit: what every toddler node process shares.
//!
//! - [`context`]: DDS participant from `ROS_DOMAIN_ID` / `ROS_AUTOMATIC_DISCOVERY_RANGE`, loopback by default
//! - [`args`], [`params`], [`names`]: the `--ros-args` subset, typed validated parameters, name resolution
//! - [`qos`]: the named QoS profiles; [`service`]: the service wire mapping
//! - [`clock`]: `use_sim_time` from `/clock` (`rosgraph_msgs/msg/Clock`)
//! - [`logging`]: `tracing` to stderr and `/rosout`; [`shutdown`]: SIGINT/SIGTERM/SIGHUP
//! - [`lockstep`], [`sync`]: DDS-free step protocol and exact-time join; [`lockstep_dds`]: their DDS adapter
//! - [`Kit`]: all of it for one node; [`run`]: a `main` that turns errors into one line and an exit code

pub mod args;
pub mod clock;
pub mod context;
pub mod lockstep;
pub mod lockstep_dds;
pub mod logging;
pub mod names;
mod node;
pub mod param_services;
pub mod params;
pub mod qos;
pub mod sched;
pub mod service;
pub mod shutdown;
pub mod sync;
pub mod waiter;

pub use node::{CHECK_PARAMS, INLINE_EVENT_LOOP, Kit, Setup, inline_event_loop_decl};
/// Publishes made inside leave in one pass of the participant's event loop,
/// one datagram per destination (the patched RustDDS, `third_party/README.md`):
/// wrap the samples of one step in it.
pub use rustdds::coalesce_writes;

/// The run directory's summary, one JSON row per finished episode: the
/// supervisor writes it; the learner counts its rows against its checkpoint
/// when a run resumes.
pub const RUN_SUMMARY_FILE: &str = "summary.jsonl";

/// The learner's checkpoint in the run directory, written at its first
/// decision and after every later one: the supervisor takes a run that has
/// one for a run under way, even before its first summary row.
pub const LEARNER_CHECKPOINT_FILE: &str = "learner_checkpoint.json";

/// The rows of a run summary's bytes, as both nodes read them: the
/// non-blank lines that end with a newline, with their line numbers (from
/// 1); and what follows the last newline, which a crash in the middle of a
/// row's write leaves (empty when none).
pub fn summary_rows(text: &[u8]) -> (Vec<(usize, &[u8])>, &[u8]) {
    let whole = text.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let rows = text[..whole]
        .split(|&b| b == b'\n')
        .enumerate()
        .filter(|(_, l)| !l.trim_ascii().is_empty())
        .map(|(i, l)| (i + 1, l))
        .collect();
    (rows, &text[whole..])
}

/// A run's directory when neither the learner's `run_dir` nor the
/// supervisor's `run_id` and `bags_dir` say otherwise.
pub fn default_run_dir(seed: u64) -> std::path::PathBuf {
    std::path::Path::new("bags").join(default_run_id(seed))
}

/// A run's name when none is given: after its seed.
pub fn default_run_id(seed: u64) -> String {
    format!("seed{seed}")
}

use std::process::ExitCode;

/// Everything that stops a node at start-up or at run time. Each variant's
/// text is one line that names the culprit.
#[derive(Debug, thiserror::Error)]
pub enum KitError {
    #[error("{0}")]
    Args(String),
    #[error("{0}")]
    Param(String),
    #[error("{0}")]
    Env(String),
    #[error("{0}")]
    Name(String),
    #[error("DDS: {0}")]
    Dds(String),
    #[error("{0}")]
    Other(String),
}

/// The ROS 2 distro this build talks to (the `jazzy` or `humble` feature).
pub const ROS_DISTRO: &str = if cfg!(feature = "humble") { "humble" } else { "jazzy" };

/// Exit code for bad command line, parameters or environment.
pub const EXIT_USAGE: u8 = 2;
/// Exit code for a failure at run time.
pub const EXIT_FAILURE: u8 = 1;

/// Runs a node's body; on error prints `<program>: error: <one line>` to
/// stderr and returns a non-zero exit code (2 for usage errors).
pub fn run(body: impl FnOnce() -> Result<(), KitError>) -> ExitCode {
    match body() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let prog = std::env::args().next().unwrap_or_default();
            let prog = std::path::Path::new(&prog)
                .file_name()
                .map(|s| s.to_string_lossy().into_owned());
            logging::write_stderr(
                format!(
                    "{}: error: {}\n",
                    prog.unwrap_or_default(),
                    e.to_string().replace('\n', " ")
                )
                .as_bytes(),
            );
            let code = match e {
                KitError::Args(_) | KitError::Param(_) | KitError::Env(_) | KitError::Name(_) => EXIT_USAGE,
                KitError::Dds(_) | KitError::Other(_) => EXIT_FAILURE,
            };
            ExitCode::from(code)
        }
    }
}
