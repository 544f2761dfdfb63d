//! The `supervisor` node: runs the experiment episode by episode over DDS
//! (docs/protocol.md) and records each episode to its own MCAP file.

mod raw;
mod run;

use std::process::ExitCode;

use toddler_kit::Kit;
use toddler_kit::shutdown::Shutdown;
use toddler_supervisor::SupervisorConfig;

/// Exit code of a run stopped by SIGINT/SIGTERM/SIGHUP before its end (128 + SIGINT,
/// as a shell reports it), so a launcher can tell it from a completed run.
const EXIT_INTERRUPTED: u8 = 130;

fn main() -> ExitCode {
    let mut completed = true;
    let code = toddler_kit::run(|| {
        let setup = Kit::setup_from_env("supervisor", SupervisorConfig::decls())?;
        let cfg = SupervisorConfig::from_params(setup.params())?;
        if setup.check_only() {
            return Ok(());
        }
        let kit = setup
            .clock_latency_budget(run::WATCH_POLL)
            .start(Shutdown::install()?)?;
        completed = run::Run::new(kit, cfg)?.execute()?;
        Ok(())
    });
    if completed {
        code
    } else {
        ExitCode::from(EXIT_INTERRUPTED)
    }
}
