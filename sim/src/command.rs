//! The gate between joint commands and the servos: bad commands never reach the physics.
//!
//! A command is a list of joint names with one target each (a `JointState` with positions).
//! It is rejected whole, and the previous targets hold, if the lists differ in length, a name is
//! not one of the simulator's joints, or a position is NaN or infinite. Targets outside the URDF
//! limits are clamped to them. Every case is counted; the node logs the first of each kind and
//! publishes the counters.

/// How many commands were accepted or rejected (by reason) and how many targets were clamped,
/// since the simulator was built (resets do not clear them).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CommandCounters {
    pub accepted: u64,
    pub rejected_length_mismatch: u64,
    pub rejected_unknown_joint: u64,
    pub rejected_non_finite: u64,
    /// Individual target values clamped to a joint limit (in accepted commands).
    pub clamped_targets: u64,
}

/// Why a command was rejected (the first problem found, checked in this order).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Rejection {
    #[error("{names} joint names but {positions} positions")]
    LengthMismatch { names: usize, positions: usize },
    #[error("unknown joint name {0:?}")]
    UnknownJoint(String),
    #[error("non-finite target {value} for {joint}")]
    NonFinite { joint: String, value: f64 },
}

/// What an accepted command did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CommandOutcome {
    /// Targets set.
    pub set: usize,
    /// Of those, clamped to a limit.
    pub clamped: usize,
}

pub struct CommandFilter {
    names: Vec<String>,
    limits: Vec<(f64, f64)>,
    counters: CommandCounters,
}

impl CommandFilter {
    /// `names[i]` has limits `limits[i]`; targets are indexed the same way.
    pub fn new(names: Vec<String>, limits: Vec<(f64, f64)>) -> Self {
        CommandFilter {
            names,
            limits,
            counters: CommandCounters::default(),
        }
    }

    pub fn counters(&self) -> &CommandCounters {
        &self.counters
    }

    /// Checks the whole command, then writes the (clamped) targets; on rejection `targets` is
    /// untouched.
    pub fn apply<S: AsRef<str>>(
        &mut self,
        names: &[S],
        positions: &[f64],
        targets: &mut [f64],
    ) -> Result<CommandOutcome, Rejection> {
        let indices = self.validate(names, positions).inspect_err(|r| {
            let c = &mut self.counters;
            match r {
                Rejection::LengthMismatch { .. } => c.rejected_length_mismatch += 1,
                Rejection::UnknownJoint(_) => c.rejected_unknown_joint += 1,
                Rejection::NonFinite { .. } => c.rejected_non_finite += 1,
            }
        })?;
        let mut clamped = 0;
        for (i, &p) in indices.into_iter().zip(positions) {
            let (lo, hi) = self.limits[i];
            let t = p.clamp(lo, hi);
            clamped += usize::from(t != p);
            targets[i] = t;
        }
        self.counters.accepted += 1;
        self.counters.clamped_targets += clamped as u64;
        Ok(CommandOutcome {
            set: positions.len(),
            clamped,
        })
    }

    fn validate<S: AsRef<str>>(&self, names: &[S], positions: &[f64]) -> Result<Vec<usize>, Rejection> {
        if names.len() != positions.len() {
            return Err(Rejection::LengthMismatch {
                names: names.len(),
                positions: positions.len(),
            });
        }
        let indices = names
            .iter()
            .map(|n| {
                let n = n.as_ref();
                self.names
                    .iter()
                    .position(|m| m == n)
                    .ok_or_else(|| Rejection::UnknownJoint(n.to_string()))
            })
            .collect::<Result<Vec<_>, _>>()?;
        match names.iter().zip(positions).find(|(_, p)| !p.is_finite()) {
            Some((n, &value)) => Err(Rejection::NonFinite {
                joint: n.as_ref().to_string(),
                value,
            }),
            None => Ok(indices),
        }
    }
}
