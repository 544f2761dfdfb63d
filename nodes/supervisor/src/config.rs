//! The supervisor's parameters (ROS parameters of the `supervisor` node).

use std::path::PathBuf;

use toddler_kit::KitError;
use toddler_kit::params::{ParamDecl, Params};
use toddler_msgs::ros::{Header, Time};
use toddler_msgs::{EpisodeEvent, ResetRequest, StepReward};

use crate::schedule::Schedule;

#[derive(Debug, Clone, PartialEq)]
pub struct SupervisorConfig {
    pub run_id: String,
    /// `<bags_dir>/<run_id>/` holds the episode files, the run summary and
    /// the learner's checkpoint.
    pub bags_dir: PathBuf,
    pub seed: u64,
    pub schedule: Schedule,
    /// Episode length limit in simulated seconds (paper: 30 s).
    pub episode_secs: f64,
    /// Control period in seconds; must equal the simulator's.
    pub control_period: f64,
    pub friction: f64,
    pub record: bool,
    /// Wall-clock seconds without progress after which an episode is aborted
    /// (a node died); the episode is then retried.
    pub episode_timeout: f64,
    pub progress: bool,
}

impl SupervisorConfig {
    pub fn decls() -> Vec<ParamDecl> {
        vec![
            ParamDecl::string(
                "run_id",
                "",
                "Name of the run directory under bags_dir (default: seed<seed>)",
            ),
            ParamDecl::string("bags_dir", "bags", "Where run directories are created"),
            ParamDecl::integer("seed", 1, "Seed of the run: episode seeds derive from it").int_range(0, i64::MAX),
            ParamDecl::integer("episodes", 100, "Cap on the number of episodes of the run").int_range(1, 1_000_000),
            ParamDecl::double(
                "episode_secs",
                30.0,
                "Episode length limit, simulated seconds (paper: 30)",
            )
            .range(0.01, 3600.0),
            ParamDecl::double(
                "control_period",
                0.01,
                "Control period, s (NAOqi DCM: 10 ms); must equal nao_sim's and the learner's",
            )
            .range(0.001, 0.1),
            ParamDecl::string(
                "slopes",
                "0",
                "Slope schedule, rad: a comma list or a:b:step (experiment 2: 0.01:0.08:0.01)",
            ),
            ParamDecl::integer(
                "episodes_per_slope",
                0,
                "Episodes per slope before the next; 0 = until the learner stops learning there (converged or its episode cap)",
            )
            .int_range(0, 1_000_000),
            ParamDecl::bool(
                "advance_on_convergence",
                true,
                "Move to the next slope as soon as the learner stops learning on it (converged or its episode cap)",
            ),
            ParamDecl::double("friction", 1.0, "Ground friction coefficient").range(0.0, 10.0),
            ParamDecl::bool("record", true, "Write one MCAP file per episode"),
            ParamDecl::double(
                "episode_timeout",
                10.0,
                "Wall seconds without progress before an episode is aborted (no step, no answer, or no tf_static of the episode's slope after the reset)",
            )
            .range(0.1, 3600.0),
            ParamDecl::bool("progress", true, "Show a progress bar on a terminal"),
        ]
    }

    pub fn from_params(p: &Params) -> Result<Self, KitError> {
        let seed = p.integer("seed") as u64;
        let run_id = match p.string("run_id") {
            "" => toddler_kit::default_run_id(seed),
            id if id.contains('/') || id.starts_with('.') => {
                return Err(p.refuse("run_id", format!("{id:?} must be a plain directory name")));
            }
            id => id.to_string(),
        };
        // Empty would put the run in the working directory, where the learner's
        // empty run_dir means bags/seed<seed>: the two would part.
        if p.string("bags_dir").is_empty() {
            return Err(p.refuse("bags_dir", "empty: give a directory (\".\" for the working directory)"));
        }
        let slopes = Schedule::parse_slopes(p.string("slopes")).map_err(|e| p.refuse("slopes", e))?;
        Ok(SupervisorConfig {
            run_id,
            bags_dir: PathBuf::from(p.string("bags_dir")),
            seed,
            schedule: Schedule {
                slopes,
                episodes_per_slope: p.integer("episodes_per_slope") as u32,
                advance_on_convergence: p.bool("advance_on_convergence"),
                max_episodes: p.integer("episodes") as u32,
            },
            episode_secs: p.double("episode_secs"),
            control_period: p.double("control_period"),
            friction: p.double("friction"),
            record: p.bool("record"),
            episode_timeout: p.double("episode_timeout"),
            progress: p.bool("progress"),
        })
    }

    pub fn run_dir(&self) -> PathBuf {
        self.bags_dir.join(&self.run_id)
    }

    /// The run's settings in effect, in one line for the log: what a
    /// params file and the command line made of the defaults.
    pub fn describe(&self) -> String {
        let s = &self.schedule;
        let slopes = match s.slopes.as_slice() {
            [one] => format!("slope {one}"),
            [first, .., last] if s.slopes.len() > 6 => {
                format!("{} slopes from {first} to {last}", s.slopes.len())
            }
            all => format!("slopes {all:?}"),
        };
        let on = if s.slopes.len() == 1 { "it" } else { "each" };
        let per_slope = match (s.slopes.len(), s.episodes_per_slope) {
            (1, 0) => String::new(),
            (_, 0) => ", each until the learner stops learning on it".to_string(),
            (_, n) if s.advance_on_convergence => format!(", at most {n} episode{} on {on}", plural(n)),
            (_, n) => format!(", {n} episode{} on {on}", plural(n)),
        };
        format!(
            "run {}: seed {}, at most {} episode{} of {} s ({} steps of {} s), {slopes}{per_slope}, friction {}, {}",
            self.run_id,
            self.seed,
            s.max_episodes,
            plural(s.max_episodes),
            self.episode_secs,
            self.max_steps(),
            self.control_period,
            self.friction,
            if self.record { "recorded" } else { "not recorded" }
        )
    }

    /// Control steps of a full-length episode.
    pub fn max_steps(&self) -> u32 {
        (self.episode_secs / self.control_period).round().max(1.0) as u32
    }

    /// Simulated time of episode `episode`'s first sample. The run keeps one
    /// timeline: episode k starts at k · (⌈episode_secs⌉ + 1) s, so `/clock`
    /// never runs backwards, a retried episode keeps its times, and several
    /// bags of a run opened together in Foxglove line up one after another.
    pub fn episode_start(&self, episode: u32) -> Time {
        let stride = self.episode_secs.ceil() as u64 + 1;
        Time::from_nanos(episode as u64 * stride * 1_000_000_000)
    }

    /// The seed of episode `episode` (drives the simulator's reset).
    pub fn episode_seed(&self, episode: u32) -> u64 {
        self.seed.wrapping_mul(1_000_003).wrapping_add(episode as u64)
    }

    /// The `episode` event of `phase` for attempt `attempt` of episode
    /// `episode` on `slope`.
    #[allow(clippy::too_many_arguments)]
    pub fn event(
        &self,
        episode: u32,
        attempt: u32,
        slope: f64,
        phase: u8,
        stamp: Time,
        steps: u32,
        end_reason: &str,
    ) -> EpisodeEvent {
        EpisodeEvent {
            header: Header::new(stamp, ""),
            run_id: self.run_id.clone(),
            episode,
            attempt,
            seed: self.episode_seed(episode),
            phase,
            slope,
            friction: self.friction,
            max_steps: self.max_steps(),
            end_reason: end_reason.to_string(),
            steps,
        }
    }

    /// The END event of an episode whose last reward is `last`: its steps, and
    /// its end reason (`fell:<reason>` or `time_limit`).
    pub fn end_event(&self, episode: u32, attempt: u32, slope: f64, last: &StepReward) -> EpisodeEvent {
        let reason = if last.fell {
            format!("fell:{}", last.fall_reason)
        } else {
            "time_limit".to_string()
        };
        self.event(
            episode,
            attempt,
            slope,
            EpisodeEvent::PHASE_END,
            last.header.stamp,
            last.step + 1,
            &reason,
        )
    }

    /// The simulator's reset for attempt `attempt` of episode `episode` on `slope`.
    pub fn reset_request(&self, episode: u32, attempt: u32, slope: f64) -> ResetRequest {
        ResetRequest {
            slope,
            friction: self.friction,
            seed: self.episode_seed(episode),
            episode,
            attempt,
            max_steps: self.max_steps(),
            start: self.episode_start(episode),
        }
    }
}

fn plural(n: u32) -> &'static str {
    if n == 1 { "" } else { "s" }
}
