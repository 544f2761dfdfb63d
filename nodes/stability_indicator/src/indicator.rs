//! The stability indicator's per-episode state: one [`StepReward`] per
//! control step, then an [`EpisodeSummary`].

use toddler_msgs::ros::{Header, Time};
use toddler_msgs::{EpisodeSummary, StepReward};

use crate::config::IndicatorConfig;
use crate::fall::{self, LowPass};
use crate::reward::{self, to_nao_units};

/// What the indicator reads each control step (from `imu` and `ground_truth`
/// of one stamp).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub stamp: Time,
    /// Torso accelerometer X (forward) and Y (left), m/s^2, gravity included.
    pub acc_x: f64,
    pub acc_y: f64,
    /// Centre-of-mass height along the slope normal (m).
    pub com_height: f64,
    /// Distance walked along the slope since the episode started (m).
    pub distance: f64,
    /// Torso tilt from the slope normal (rad).
    pub tilt: f64,
}

#[derive(Debug, Clone)]
pub struct StabilityIndicator {
    cfg: IndicatorConfig,
    episode: u32,
    attempt: u32,
    h_init: Option<f64>,
    last_t: Option<f64>,
    filt_x: LowPass,
    filt_y: LowPass,
    sum_r: f64,
    sum_acc: f64,
    sum_height: f64,
    sum_distance: f64,
    discounted: f64,
    discount: f64,
    distance: f64,
    fell: Option<fall::FallReason>,
    /// r of every step so far (their count is the step), for the summary.
    rewards: Vec<f64>,
}

impl StabilityIndicator {
    pub fn new(cfg: IndicatorConfig) -> Self {
        Self::fresh(cfg, 0, 0)
    }

    fn fresh(cfg: IndicatorConfig, episode: u32, attempt: u32) -> Self {
        StabilityIndicator {
            cfg,
            episode,
            attempt,
            h_init: None,
            last_t: None,
            filt_x: LowPass::default(),
            filt_y: LowPass::default(),
            sum_r: 0.0,
            sum_acc: 0.0,
            sum_height: 0.0,
            sum_distance: 0.0,
            discounted: 0.0,
            discount: 1.0,
            distance: 0.0,
            fell: None,
            rewards: Vec::new(),
        }
    }

    /// Starts attempt `attempt` of episode `episode`: H_init is taken from
    /// its first sample.
    pub fn begin_episode(&mut self, episode: u32, attempt: u32) {
        *self = Self::fresh(self.cfg.clone(), episode, attempt);
    }

    /// `(episode, attempt)` being scored.
    pub fn episode(&self) -> (u32, u32) {
        (self.episode, self.attempt)
    }

    /// Steps scored so far in this episode.
    pub fn steps(&self) -> u32 {
        self.rewards.len() as u32
    }

    /// The episode has ended by a fall; later samples are not scored.
    pub fn fallen(&self) -> bool {
        self.fell.is_some()
    }

    /// Eq. 30 for one control step, and the fall rule. At the step where the
    /// robot is found falling r_acc is 0 (Eq. 30 defines it only while
    /// |accX| < 25 and |accY| < 50), and that step is the episode's last.
    pub fn on_sample(&mut self, s: &Sample) -> StepReward {
        let t = s.stamp.as_secs_f64();
        let dt = self.last_t.map_or(0.0, |lt| (t - lt).max(0.0));
        self.last_t = Some(t);
        let h_init = *self.h_init.get_or_insert(s.com_height);
        let (raw_x, raw_y) = (to_nao_units(s.acc_x), to_nao_units(s.acc_y));
        let acc_x = self.filt_x.update(raw_x, dt, self.cfg.acc_filter_tau);
        let acc_y = self.filt_y.update(raw_y, dt, self.cfg.acc_filter_tau);
        let fell = fall::check(&self.cfg, acc_x, acc_y, s.com_height, s.tilt);
        let mut r = reward::reward(s.com_height, h_init, raw_x, raw_y, s.distance);
        let beyond = raw_x.abs() >= self.cfg.fall_acc_x || raw_y.abs() >= self.cfg.fall_acc_y;
        if fell.is_some() || (beyond && self.cfg.r_acc_zero_beyond_thresholds) {
            r.r_acc = 0.0;
        }
        let total = r.total();
        self.sum_r += total;
        self.sum_acc += r.r_acc;
        self.sum_height += r.r_height;
        self.sum_distance += r.r_distance;
        self.discounted += self.discount * total;
        self.discount *= self.cfg.gamma;
        self.distance = s.distance;
        self.fell = fell;
        let msg = StepReward {
            header: Header::new(s.stamp, ""),
            episode: self.episode,
            step: self.steps(),
            r_height: r.r_height,
            r_acc: r.r_acc,
            r_distance: r.r_distance,
            r: total,
            acc_x,
            acc_y,
            fell: fell.is_some(),
            fall_reason: fell.map(|f| f.as_str()).unwrap_or("").to_string(),
        };
        self.rewards.push(total);
        msg
    }

    /// The episode's summary: AR = mean reward per step, as the paper's
    /// 4.3–4.6 band implies (SPEC 10.7).
    pub fn summary(&self, stamp: Time) -> EpisodeSummary {
        let n = self.steps().max(1) as f64;
        EpisodeSummary {
            header: Header::new(stamp, ""),
            episode: self.episode,
            attempt: self.attempt,
            steps: self.steps(),
            ar: self.sum_r / n,
            discounted_return: self.discounted,
            mean_stability: self.sum_acc / n,
            mean_r_height: self.sum_height / n,
            mean_r_distance: self.sum_distance / n,
            distance: self.distance,
            fell: self.fell.is_some(),
            fall_reason: self.fell.map(|f| f.as_str()).unwrap_or("").to_string(),
            rewards: self.rewards.clone(),
        }
    }
}
