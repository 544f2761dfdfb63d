//! The gate between joint commands and the servos: bad commands never reach the physics.
//!
//! A command is a list of joint names with one target each (a `JointState` with positions).
//! It is rejected whole, and the previous targets hold, if the lists differ in length, a name is
//! not one of the simulator's joints or comes twice, a position is NaN or infinite, or a position
//! lies outside the joint's URDF limits (a controller saturates its commands; the simulator does
//! not guess what an out-of-range one meant). Every case is counted; the node logs the first of
//! each kind and publishes the counters.

/// How many commands were accepted or rejected (by reason), since the simulator was built
/// (resets do not clear them).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CommandCounters {
    pub accepted: u64,
    pub rejected_length_mismatch: u64,
    pub rejected_unknown_joint: u64,
    pub rejected_duplicate_joint: u64,
    pub rejected_non_finite: u64,
    pub rejected_out_of_range: u64,
}

/// Why a command was rejected (the first problem found, checked in this order).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Rejection {
    #[error("{names} joint names but {positions} positions")]
    LengthMismatch { names: usize, positions: usize },
    #[error("unknown joint name {0:?}")]
    UnknownJoint(String),
    #[error("joint {0:?} named twice")]
    DuplicateJoint(String),
    #[error("non-finite target {value} for {joint}")]
    NonFinite { joint: String, value: f64 },
    #[error("target {value} for {joint} outside its limits [{lower}, {upper}]")]
    OutOfRange {
        joint: String,
        value: f64,
        lower: f64,
        upper: f64,
    },
}

impl Rejection {
    /// How many kinds of rejection there are.
    pub const KINDS: usize = 5;

    /// This rejection's kind, `0..KINDS`, in the order of the variants.
    pub fn kind(&self) -> usize {
        match self {
            Rejection::LengthMismatch { .. } => 0,
            Rejection::UnknownJoint(_) => 1,
            Rejection::DuplicateJoint(_) => 2,
            Rejection::NonFinite { .. } => 3,
            Rejection::OutOfRange { .. } => 4,
        }
    }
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

    /// Checks the whole command, then writes its targets and returns how many; on rejection
    /// `targets` is untouched.
    pub fn apply<S: AsRef<str>>(
        &mut self,
        names: &[S],
        positions: &[f64],
        targets: &mut [f64],
    ) -> Result<usize, Rejection> {
        let indices = self.validate(names, positions).inspect_err(|r| {
            let c = &mut self.counters;
            match r {
                Rejection::LengthMismatch { .. } => c.rejected_length_mismatch += 1,
                Rejection::UnknownJoint(_) => c.rejected_unknown_joint += 1,
                Rejection::DuplicateJoint(_) => c.rejected_duplicate_joint += 1,
                Rejection::NonFinite { .. } => c.rejected_non_finite += 1,
                Rejection::OutOfRange { .. } => c.rejected_out_of_range += 1,
            }
        })?;
        for (&i, &p) in indices.iter().zip(positions) {
            targets[i] = p;
        }
        self.counters.accepted += 1;
        Ok(indices.len())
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
        if let Some(k) = (1..indices.len()).find(|&k| indices[..k].contains(&indices[k])) {
            return Err(Rejection::DuplicateJoint(names[k].as_ref().to_string()));
        }
        if let Some((n, &value)) = names.iter().zip(positions).find(|(_, p)| !p.is_finite()) {
            return Err(Rejection::NonFinite {
                joint: n.as_ref().to_string(),
                value,
            });
        }
        let outside = indices.iter().zip(positions).find(|&(&i, &p)| {
            let (lower, upper) = self.limits[i];
            !(lower..=upper).contains(&p)
        });
        match outside {
            Some((&i, &value)) => {
                let (lower, upper) = self.limits[i];
                Err(Rejection::OutOfRange {
                    joint: self.names[i].clone(),
                    value,
                    lower,
                    upper,
                })
            }
            None => Ok(indices),
        }
    }
}
