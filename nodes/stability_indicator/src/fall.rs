//! Fall detection: the paper's accelerometer rule (|accX| ≥ 25 or |accY| ≥ 50
//! in NAO units), on a low-passed signal, plus a geometric check (SPEC 10.5).

use crate::config::IndicatorConfig;

/// Why an episode ended early; `as_str` is what `StepReward.fall_reason` carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FallReason {
    AccX,
    AccY,
    Height,
    Tilt,
}

impl FallReason {
    pub fn as_str(&self) -> &'static str {
        match self {
            FallReason::AccX => "acc_x",
            FallReason::AccY => "acc_y",
            FallReason::Height => "height",
            FallReason::Tilt => "tilt",
        }
    }
}

/// First-order low-pass y += (x − y)·dt/(τ + dt), exact at τ = 0 (no filter).
#[derive(Debug, Clone, Default)]
pub struct LowPass {
    y: Option<f64>,
}

impl LowPass {
    pub fn update(&mut self, x: f64, dt: f64, tau: f64) -> f64 {
        let y = match self.y {
            None => x,
            Some(y) => y + (x - y) * dt / (tau + dt),
        };
        self.y = Some(y);
        y
    }
}

/// The fall rule: accelerometer thresholds on the (filtered) NAO-unit
/// readings first, as the paper has it, then the geometric check.
pub fn check(cfg: &IndicatorConfig, acc_x: f64, acc_y: f64, com_height: f64, tilt: f64) -> Option<FallReason> {
    if acc_x.abs() >= cfg.fall_acc_x {
        Some(FallReason::AccX)
    } else if acc_y.abs() >= cfg.fall_acc_y {
        Some(FallReason::AccY)
    } else if cfg.min_com_height > 0.0 && com_height < cfg.min_com_height {
        Some(FallReason::Height)
    } else if cfg.max_tilt > 0.0 && tilt > cfg.max_tilt {
        Some(FallReason::Tilt)
    } else {
        None
    }
}
