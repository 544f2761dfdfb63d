//! Checkpoints: the learner's whole state (configuration, seed, θ, eNAC statistics, update-rule history and counters, CPG state, the open episode
//! if any, and the driving node's opaque annex) in `<run_dir>/learner_checkpoint.json`.
//!
//! Format: a one-line JSON header `{"format":"toddler_learner checkpoint","version":1,
//! "sha256":"<hex>"}`, a newline, then the state as JSON. The SHA-256 covers the
//! state's bytes. Floats round-trip exactly (serde_json `float_roundtrip`). Written
//! to a temporary file, fsynced, renamed over the old one, directory fsynced: a crash
//! leaves either the old or the new checkpoint, never a torn one.
//!
//! Loading never starts over silently: a file that is unreadable, truncated, edited,
//! of another version or written under another configuration is an error naming the
//! file and the problem.

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::config::LearnerConfig;
use crate::learner::LearnerState;

pub const FILE_NAME: &str = toddler_kit::LEARNER_CHECKPOINT_FILE;
pub const FORMAT: &str = "toddler_learner checkpoint";
/// Bump when [`LearnerState`]'s layout or meaning changes.
pub const VERSION: u32 = 1;

#[derive(Serialize, Deserialize)]
struct Header {
    format: String,
    version: u32,
    sha256: String,
}

#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("cannot read checkpoint {path}: {source}")]
    Io { path: PathBuf, source: io::Error },
    #[error("corrupt checkpoint {path}: {problem}")]
    Corrupt { path: PathBuf, problem: String },
    #[error("checkpoint {path} has format version {found}, this learner reads version {expected}")]
    Version { path: PathBuf, found: u32, expected: u32 },
    #[error(
        "checkpoint {path} was written with a different configuration ({differences}); use a new run directory or the same parameters"
    )]
    ConfigMismatch { path: PathBuf, differences: String },
    #[error("{0}")]
    Config(String),
}

pub fn path(run_dir: &Path) -> PathBuf {
    run_dir.join(FILE_NAME)
}

fn hex_sha256(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

/// Lower-case hex, two digits a byte.
pub(crate) fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The bytes of [`hex`]'s text; `None` for anything else.
pub(crate) fn unhex(s: &str) -> Option<Vec<u8>> {
    if !s.len().is_multiple_of(2) {
        return None;
    }
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(s.get(i..i + 2)?, 16).ok())
        .collect()
}

pub(crate) fn save(state: &LearnerState, run_dir: &Path) -> io::Result<()> {
    fs::create_dir_all(run_dir)?;
    let body = serde_json::to_vec(state).map_err(io::Error::other)?;
    let header = Header {
        format: FORMAT.into(),
        version: VERSION,
        sha256: hex_sha256(&body),
    };
    let target = path(run_dir);
    let tmp = run_dir.join(format!("{FILE_NAME}.tmp"));
    {
        let mut f = fs::File::create(&tmp)?;
        serde_json::to_writer(&mut f, &header).map_err(io::Error::other)?;
        f.write_all(b"\n")?;
        f.write_all(&body)?;
        f.sync_all()?;
    }
    fs::rename(&tmp, &target)?;
    fs::File::open(run_dir)?.sync_all()
}

pub(crate) fn load(run_dir: &Path, cfg: &LearnerConfig) -> Result<Option<LearnerState>, CheckpointError> {
    let path = path(run_dir);
    let bytes = match fs::read(&path) {
        Ok(b) => b,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(CheckpointError::Io { path, source }),
    };
    let corrupt = |problem: String| CheckpointError::Corrupt {
        path: path.clone(),
        problem,
    };
    let Some(nl) = bytes.iter().position(|&b| b == b'\n') else {
        return Err(corrupt("no header line (empty or truncated file)".into()));
    };
    let (head, body) = (&bytes[..nl], &bytes[nl + 1..]);
    let header: Header =
        serde_json::from_slice(head).map_err(|e| corrupt(format!("header line is not a checkpoint header: {e}")))?;
    if header.format != FORMAT {
        return Err(corrupt(format!("format is {:?}, expected {FORMAT:?}", header.format)));
    }
    if header.version != VERSION {
        return Err(CheckpointError::Version {
            path,
            found: header.version,
            expected: VERSION,
        });
    }
    let actual = hex_sha256(body);
    if actual != header.sha256 {
        return Err(corrupt(format!(
            "checksum mismatch (header {}, contents {actual}): the file was truncated or modified",
            header.sha256
        )));
    }
    let state: LearnerState =
        serde_json::from_slice(body).map_err(|e| corrupt(format!("state does not parse: {e}")))?;
    if &state.cfg != cfg {
        let a = serde_json::to_value(&state.cfg).expect("config serialises");
        let b = serde_json::to_value(cfg).expect("config serialises");
        let mut differences = Vec::new();
        diff("", &a, &b, &mut differences);
        return Err(CheckpointError::ConfigMismatch {
            path,
            differences: differences.join("; "),
        });
    }
    Ok(Some(state))
}

/// Paths where two JSON values differ, as "path: checkpoint X, given Y".
fn diff(at: &str, a: &serde_json::Value, b: &serde_json::Value, out: &mut Vec<String>) {
    use serde_json::Value::Object;
    match (a, b) {
        (Object(x), Object(y)) => {
            for (k, va) in x {
                let p = if at.is_empty() { k.clone() } else { format!("{at}.{k}") };
                match y.get(k) {
                    Some(vb) => diff(&p, va, vb, out),
                    None => out.push(format!("{p}: checkpoint {va}, given nothing")),
                }
            }
        }
        _ if a != b => out.push(format!("{at}: checkpoint {a}, given {b}")),
        _ => {}
    }
}
