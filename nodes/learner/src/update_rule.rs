//! When θ may move (paper Section 3.1.1, SPEC 4 "Update rule", from CACLA's
//! positive-TD idea): update only when an evaluation's AR beats the GAR, count the
//! failures, stop after K in a row or at an episode cap. A new task (a new slope)
//! starts the count, the GAR history and the cap again.
//!
//! An *evaluation* is `episodes_per_evaluation` consecutive episodes with the same θ;
//! its AR is their mean AR. The AR of one episode is (1/H) Σ_l γ^l r_l (the paper's
//! "average reward"); GAR is the mean AR of the previous evaluations (all of them, or
//! the last N).

use serde::{Deserialize, Serialize};

use crate::config::LearningConfig;

/// Why learning has stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Finish {
    /// K consecutive evaluations failed AR > GAR.
    Converged,
    /// The episode cap was reached.
    EpisodeCap,
}

/// The verdict on one episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Gate {
    /// More episodes with this θ are to come.
    Evaluating,
    /// Fewer than `min_episodes` episodes in the statistics: θ stays, not a failure.
    TooFewEpisodes,
    /// AR > GAR: θ moves.
    Passed,
    /// AR ≤ GAR (or no GAR yet): θ stays; one more consecutive failure.
    Failed,
}

/// The AR > GAR bookkeeping.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UpdateRule {
    /// AR of every completed evaluation, oldest first.
    history: Vec<f64>,
    /// ARs of the episodes of the evaluation in progress.
    pending: Vec<f64>,
    episodes: u32,
    updates: u32,
    consecutive_failures: u32,
    finish: Option<Finish>,
    /// `updates` when the current task began: the step decay counts the task's own
    /// updates. 0 in checkpoints from before tasks existed, i.e. one task.
    #[serde(default)]
    task_start_updates: u32,
}

/// What [`UpdateRule::judge`] decided, with the numbers it used.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Judgement {
    pub gate: Gate,
    /// The episode's AR while evaluating, else the evaluation's mean AR.
    pub ar: f64,
    /// GAR before this evaluation; `None` before the first completed evaluation.
    pub gar: Option<f64>,
}

impl UpdateRule {
    pub fn updates(&self) -> u32 {
        self.updates
    }

    pub fn consecutive_failures(&self) -> u32 {
        self.consecutive_failures
    }

    pub fn finish(&self) -> Option<Finish> {
        self.finish
    }

    /// GAR = ⟨AR⟩ over the previous evaluations, or over the last `window` of them.
    pub fn gar(&self, window: Option<u32>) -> Option<f64> {
        let start = match window {
            Some(n) => self.history.len().saturating_sub(n as usize),
            None => 0,
        };
        let h = &self.history[start..];
        (!h.is_empty()).then(|| h.iter().sum::<f64>() / h.len() as f64)
    }

    /// Starts a new task: the failure streak, convergence, the GAR history, the
    /// episode count of the cap and the step decay begin again. The update count
    /// goes on.
    pub fn new_task(&mut self) {
        *self = UpdateRule {
            updates: self.updates,
            task_start_updates: self.updates,
            ..UpdateRule::default()
        };
    }

    /// Records one finished episode with average reward `ar`; `episodes_in_statistics`
    /// counts the eNAC episodes including this one. Must not be called once
    /// [`finish`](Self::finish) is set.
    pub fn judge(&mut self, cfg: &LearningConfig, ar: f64, episodes_in_statistics: u64) -> Judgement {
        debug_assert!(self.finish.is_none());
        self.episodes += 1;
        let gar = self.gar(cfg.gar_window);
        self.pending.push(ar);
        if self.pending.len() < cfg.episodes_per_evaluation as usize {
            return Judgement {
                gate: Gate::Evaluating,
                ar,
                gar,
            };
        }
        let ar = self.pending.iter().sum::<f64>() / self.pending.len() as f64;
        self.pending.clear();
        self.history.push(ar);
        let gate = if episodes_in_statistics < cfg.min_episodes as u64 {
            Gate::TooFewEpisodes
        } else if gar.is_some_and(|g| ar > g) {
            self.consecutive_failures = 0;
            self.updates += 1;
            Gate::Passed
        } else {
            self.consecutive_failures += 1;
            Gate::Failed
        };
        if self.consecutive_failures >= cfg.max_consecutive_failures {
            self.finish = Some(Finish::Converged);
        } else if self.episodes >= cfg.max_episodes {
            self.finish = Some(Finish::EpisodeCap);
        }
        Judgement { gate, ar, gar }
    }

    /// Step multiplier for the update [`judge`](Self::judge) just passed: 1, or
    /// 1/(1 + n/k) with `step_decay = Some(k)` and n the updates made before it
    /// (SPEC 10.3's ε/(1 + updates/5) for k = 5), counted within the task.
    pub fn step_scale(&self, cfg: &LearningConfig) -> f64 {
        let task_updates = self.updates - self.task_start_updates;
        match cfg.step_decay {
            Some(k) => 1.0 / (1.0 + task_updates.saturating_sub(1) as f64 / k),
            None => 1.0,
        }
    }
}
