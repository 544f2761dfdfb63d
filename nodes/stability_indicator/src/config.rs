//! Parameters of the stability indicator, with the paper's values where it
//! gives them and the reason beside every choice it leaves open.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct IndicatorConfig {
    /// |accX| (NAO units) at or above which the robot is falling (paper: 25).
    pub fall_acc_x: f64,
    /// |accY| (NAO units) at or above which the robot is falling (paper: 50).
    pub fall_acc_y: f64,
    /// Time constant (s) of the first-order low-pass applied to the
    /// accelerometer before the fall rule; 0 = raw samples as printed.
    /// SPEC 10.5: the raw 100 Hz rule fires while the robot is upright
    /// (25 NAO units is only 3.5 m/s^2); NAO's own accelerometer is filtered.
    pub acc_filter_tau: f64,
    /// Geometric fall check: CoM height along the slope normal below this (m)
    /// ends the episode (standing CoM is ~0.27 m); 0 disables it.
    pub min_com_height: f64,
    /// Geometric fall check: torso tilt from the slope normal above this (rad)
    /// ends the episode; 0 disables it.
    pub max_tilt: f64,
    /// Discount γ of the return R = Σ γ^l r_l reported in the summary (the
    /// paper's α_l is not given; 1 = plain sum, as the learning spikes used).
    pub gamma: f64,
    /// Eq. 30 defines r_acc only while |accX| < 25 and |accY| < 50; with the
    /// raw rule every other reading ends the episode. With the low-passed rule
    /// a raw reading beyond the thresholds may not: false scores it by the
    /// cosine as any other (the default, what the experiments ran with), true
    /// scores it 0, as outside Eq. 30's domain.
    pub r_acc_zero_beyond_thresholds: bool,
}

impl Default for IndicatorConfig {
    fn default() -> Self {
        IndicatorConfig {
            fall_acc_x: 25.0,
            fall_acc_y: 50.0,
            acc_filter_tau: 0.1,
            min_com_height: 0.15,
            max_tilt: 0.8,
            gamma: 1.0,
            r_acc_zero_beyond_thresholds: false,
        }
    }
}

impl IndicatorConfig {
    /// The fall rule exactly as printed: raw accelerometer, no geometric check.
    pub fn paper() -> Self {
        IndicatorConfig {
            acc_filter_tau: 0.0,
            min_com_height: 0.0,
            max_tilt: 0.0,
            ..Self::default()
        }
    }
}
