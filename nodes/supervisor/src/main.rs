//! The `supervisor` node: runs the experiment episode by episode over DDS
//! (docs/protocol.md) and records each episode to its own MCAP file.

mod raw;
mod run;

use std::process::ExitCode;

use toddler_kit::Kit;
use toddler_supervisor::SupervisorConfig;

fn main() -> ExitCode {
    toddler_kit::run(|| {
        let kit = Kit::from_env("supervisor", SupervisorConfig::decls())?;
        let cfg = SupervisorConfig::from_params(kit.params())?;
        run::Run::new(kit, cfg)?.execute()
    })
}
