//! The experiment schedules of SPEC section 6: flat ground from the initial
//! θ (experiment 1), and a slope run that starts from a given θ and makes the
//! ground steeper step by step (experiment 2).

/// The most slopes a schedule may list (learn.sh refuses more before anything starts).
pub const MAX_SLOPES: usize = 10_000;

/// Which slope each episode is run on.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    /// Slopes in the order they are visited (rad, positive = uphill).
    pub slopes: Vec<f64>,
    /// Episodes on each slope before moving to the next one; 0 = stay on a
    /// slope until the learner reports convergence.
    pub episodes_per_slope: u32,
    /// Also move on as soon as the learner reports convergence.
    pub advance_on_convergence: bool,
    /// Total episode cap of the run.
    pub max_episodes: u32,
}

/// Where a run is in its schedule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Position {
    pub slope_index: usize,
    /// Completed episodes on the current slope.
    pub on_slope: u32,
    /// Completed episodes in the run.
    pub done: u32,
}

impl Schedule {
    /// The slope of the next episode, or `None` when the run is over.
    pub fn next_slope(&self, pos: &Position) -> Option<f64> {
        if pos.done >= self.max_episodes {
            return None;
        }
        self.slopes.get(pos.slope_index).copied()
    }

    /// The slopes of the schedule that the episode cap left without a single
    /// episode when the run is over at `pos` (empty when the schedule itself
    /// ended, or the cap only cut the last slope's episodes short, as it
    /// does in a one-slope run).
    pub fn unvisited_at_cap(&self, pos: &Position) -> &[f64] {
        if pos.done < self.max_episodes {
            return &[];
        }
        let first = pos.slope_index + usize::from(pos.on_slope > 0);
        self.slopes.get(first..).unwrap_or(&[])
    }

    /// Advances after a completed episode; `learning_done` is the learner's
    /// verdict (converged, or its episode cap reached: θ is frozen on this slope).
    pub fn advance(&self, pos: &mut Position, learning_done: bool) {
        pos.done += 1;
        pos.on_slope += 1;
        let by_count = self.episodes_per_slope > 0 && pos.on_slope >= self.episodes_per_slope;
        let by_convergence = learning_done && (self.advance_on_convergence || self.episodes_per_slope == 0);
        if by_count || by_convergence {
            pos.slope_index += 1;
            pos.on_slope = 0;
        }
    }

    /// Parses `"a:b:step"` (inclusive range, e.g. `0.01:0.08:0.01`) or a
    /// comma list (`0,0.02,-0.03`) of slopes in rad.
    pub fn parse_slopes(text: &str) -> Result<Vec<f64>, String> {
        let num = |s: &str| {
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("slope schedule {text:?}: {s:?} is not a finite number"))
        };
        let parts: Vec<&str> = text.split(':').collect();
        let slopes = match parts[..] {
            [a, b, step] => {
                let (a, b, step) = (num(a)?, num(b)?, num(step)?);
                if step == 0.0 || (b - a) * step < 0.0 {
                    return Err(format!("slope schedule {text:?}: step {step} never reaches {b}"));
                }
                let n = ((b - a) / step + 1e-9).floor();
                if n >= MAX_SLOPES as f64 {
                    return Err(format!(
                        "slope schedule {text:?}: {} slopes, more than {MAX_SLOPES}",
                        n + 1.0
                    ));
                }
                (0..=n as usize)
                    .map(|i| ((a + step * i as f64) * 1e9).round() / 1e9)
                    .collect()
            }
            [_] if text.split(',').count() <= MAX_SLOPES => text.split(',').map(num).collect::<Result<Vec<_>, _>>()?,
            [_] => return Err(format!("slope schedule: more than {MAX_SLOPES} slopes")),
            _ => return Err(format!("slope schedule {text:?}: use a:b:step or a comma list")),
        };
        if let Some(s) = slopes.iter().find(|s| s.abs() > 0.5) {
            return Err(format!("slope schedule {text:?}: slope {s} rad is outside [-0.5, 0.5]"));
        }
        // 0.3 - 3 × 0.1 rounds to -0, which would be shown as "-0.0".
        Ok(slopes.into_iter().map(|s| if s == 0.0 { 0.0 } else { s }).collect())
    }
}
