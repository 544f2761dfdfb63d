//! The run summary: one JSON line per episode in `<run dir>/summary.jsonl`,
//! appended and flushed as each episode ends, so a stopped run keeps every
//! finished row and a restarted supervisor knows where to continue.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use toddler_msgs::{EpisodeEvent, EpisodeSummary, PolicyUpdate};

/// A row's floating-point fields may be NaN (no GAR before the first episode
/// of a task; an aborted episode's AR). JSON has no NaN: serde_json writes it
/// as `null`, and this reads `null` back as NaN, so every row the supervisor
/// writes can be read again when the run resumes.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRow {
    pub episode: u32,
    /// The episode's own seed (it drives the simulator's reset), derived from
    /// the run seed and the episode number; the run seed is in every bag's
    /// metadata (`run_seed`).
    pub seed: u64,
    pub slope: f64,
    pub steps: u32,
    /// "time_limit", "fell:<reason>", or "aborted:<why>".
    pub end_reason: String,
    pub fell: bool,
    /// Distance along the slope (m), from ground truth.
    #[serde(deserialize_with = "nan_if_null")]
    pub distance: f64,
    /// The indicator's mean stability term of Eq. 30 over the episode (paper
    /// Fig. 7: stability against distance); absent in older summaries.
    #[serde(default, deserialize_with = "nan_if_null")]
    pub stability: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub ar: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub gar: f64,
    pub accepted: bool,
    pub decision: String,
    /// θ after the learner's decision on this episode.
    pub theta: Vec<f64>,
    pub updates: u32,
    pub converged: bool,
    /// The learner's episode cap was reached (absent in older summaries).
    #[serde(default)]
    pub episode_cap_reached: bool,
    /// Wall-clock seconds the episode took (not part of the determinism check).
    pub wall_secs: f64,
    /// The episode's bag, relative to the run directory.
    pub bag: String,
}

impl EpisodeRow {
    /// A finished episode's row: its END event (episode, seed, slope, steps,
    /// end reason), the supervisor's own fall flag, distance, wall time and
    /// bag, the learner's decision and the indicator's summary.
    pub fn finished(
        end: &EpisodeEvent,
        fell: bool,
        distance: f64,
        policy: &PolicyUpdate,
        summary: &EpisodeSummary,
        wall_secs: f64,
        bag: String,
    ) -> EpisodeRow {
        EpisodeRow {
            episode: end.episode,
            seed: end.seed,
            slope: end.slope,
            steps: end.steps,
            end_reason: end.end_reason.clone(),
            fell,
            distance,
            stability: summary.mean_stability,
            ar: policy.ar,
            gar: policy.gar,
            accepted: policy.accepted,
            decision: policy.reason.clone(),
            theta: policy.theta.clone(),
            updates: policy.updates,
            converged: policy.converged,
            episode_cap_reached: policy.episode_cap_reached,
            wall_secs,
            bag,
        }
    }

    /// The learner has stopped learning on this slope: converged, or its episode
    /// cap reached. What an until-converged schedule moves on by.
    pub fn learning_done(&self) -> bool {
        self.converged || self.episode_cap_reached
    }

    /// Why a run that completed ended, after its `last` row: the run's own
    /// episode cap (`capped`), the learner stopping on the last slope, or the
    /// slope schedule's end.
    pub fn run_ended_by(last: Option<&EpisodeRow>, capped: bool) -> String {
        match last {
            _ if capped => "its episode cap".to_string(),
            Some(r) if r.converged => format!("the learner converged in episode {} on the last slope", r.episode),
            Some(r) if r.episode_cap_reached => {
                format!(
                    "the learner's episode cap (max_episodes), reached in episode {}",
                    r.episode
                )
            }
            _ => "the end of its slope schedule".to_string(),
        }
    }
}

pub struct RunSummary {
    path: PathBuf,
    file: File,
    /// What a crash in the middle of an append left after the last whole
    /// line, until [`repair`](Self::repair).
    torn: Option<Torn>,
}

/// A last line without its newline.
enum Torn {
    /// A whole row (among those [`RunSummary::open`] returned): it gets its
    /// newline.
    Row,
    /// Part of a row, cut off at this length of the file, with why it does
    /// not parse.
    Partial { keep: u64, why: String },
}

impl RunSummary {
    pub const FILE: &'static str = toddler_kit::RUN_SUMMARY_FILE;

    /// Opens (creating if needed) the summary of `run_dir` and returns the
    /// rows already in it, changing nothing in it. A last line without its
    /// newline is what a crash in the middle of [`append`](Self::append)
    /// leaves: a whole row counts, and [`repair`](Self::repair) gives it its
    /// newline; a partial one does not, and `repair` cuts it off.
    pub fn open(run_dir: &Path) -> Result<(RunSummary, Vec<EpisodeRow>), String> {
        let path = run_dir.join(Self::FILE);
        let at = |e: std::io::Error| format!("{}: {e}", path.display());
        let text = match std::fs::read(&path) {
            Ok(bytes) => bytes,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
            Err(e) => return Err(at(e)),
        };
        let (lines, tail) = toddler_kit::summary_rows(&text);
        let mut rows = Vec::new();
        for (n, line) in lines {
            let row = serde_json::from_slice(line)
                .map_err(|e| format!("{}:{n}: not a run-summary row: {e}", path.display()))?;
            rows.push(row);
        }
        let whole = text.len() - tail.len();
        let torn = if tail.iter().all(u8::is_ascii_whitespace) {
            None
        } else {
            match serde_json::from_slice::<EpisodeRow>(tail) {
                Ok(row) => {
                    rows.push(row);
                    Some(Torn::Row)
                }
                Err(e) => Some(Torn::Partial {
                    keep: whole as u64,
                    why: e.to_string(),
                }),
            }
        };
        let file = OpenOptions::new().create(true).append(true).open(&path).map_err(at)?;
        Ok((RunSummary { path, file, torn }, rows))
    }

    /// Mends what [`open`](Self::open) found torn (once this supervisor
    /// knows the run is its own: another could be writing that row). A
    /// partial row's episode then runs again, and the learner, which had
    /// decided it, repeats its decision, as after a stop between the
    /// decision and the row.
    pub fn repair(&mut self) -> Result<(), String> {
        let at = |e: std::io::Error| format!("{}: {e}", self.path.display());
        match self.torn.take() {
            None => return Ok(()),
            Some(Torn::Row) => self.file.write_all(b"\n").map_err(at)?,
            Some(Torn::Partial { keep, why }) => {
                tracing::warn!(
                    "{}: its last row was cut off ({why}; a crash while it was written): dropped, and its \
                     episode runs again",
                    self.path.display()
                );
                self.file.set_len(keep).map_err(at)?;
            }
        }
        self.file.sync_data().map_err(at)
    }

    pub fn append(&mut self, row: &EpisodeRow) -> Result<(), String> {
        // One write with its newline: a crash leaves no row without it.
        let mut line = serde_json::to_vec(row).map_err(|e| e.to_string())?;
        line.push(b'\n');
        self.file
            .write_all(&line)
            .and_then(|()| self.file.sync_data())
            .map_err(|e| format!("{}: {e}", self.path.display()))
    }
}
