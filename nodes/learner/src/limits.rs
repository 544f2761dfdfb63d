//! The joint limits the learner keeps its commands within: the `<limit lower upper>` of each
//! commanded joint in the robot's URDF. `nao_sim` rejects a command with a target outside them
//! (it does not guess what the controller meant), so the controller saturates, as a real
//! robot's controller does before its hardware interface.

use crate::learner::JOINT_NAMES;

/// `(lower, upper)` in rad for each joint of [`JOINT_NAMES`], in that order.
#[derive(Clone, Debug, PartialEq)]
pub struct JointLimits([(f64, f64); 12]);

impl JointLimits {
    /// The project's NAO URDF (`sim/urdf/nao.urdf`, the one `nao_sim` builds by default).
    pub fn builtin() -> Self {
        Self::from_urdf(include_str!("../../../sim/urdf/nao.urdf")).expect("the built-in URDF has every leg joint")
    }

    /// Reads the limits of the twelve leg joints from URDF text.
    pub fn from_urdf(urdf: &str) -> Result<Self, String> {
        let robot = urdf_rs::read_from_string(urdf).map_err(|e| format!("cannot parse the URDF: {e}"))?;
        let mut limits = [(0.0, 0.0); 12];
        for (limit, name) in limits.iter_mut().zip(JOINT_NAMES) {
            let joint = robot
                .joints
                .iter()
                .find(|j| j.name == name)
                .ok_or_else(|| format!("the URDF has no joint {name}"))?;
            let (lower, upper) = (joint.limit.lower, joint.limit.upper);
            if lower.is_nan() || upper.is_nan() || lower > upper {
                return Err(format!("joint {name}: limits [{lower}, {upper}] are empty"));
            }
            *limit = (lower, upper);
        }
        Ok(JointLimits(limits))
    }

    /// Clamps each target to its joint's limits; returns how many were outside.
    pub fn saturate(&self, positions: &mut [f64; 12]) -> usize {
        let mut outside = 0;
        for (p, &(lower, upper)) in positions.iter_mut().zip(&self.0) {
            let t = p.clamp(lower, upper);
            outside += usize::from(t != *p);
            *p = t;
        }
        outside
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_limits_are_the_urdf_ones() {
        let l = JointLimits::builtin();
        let knee = JOINT_NAMES.iter().position(|n| *n == "LKneePitch").unwrap();
        assert_eq!(l.0[knee], (-0.0923279, 2.11255));
    }

    #[test]
    fn saturate_clamps_only_what_is_outside() {
        let l = JointLimits::builtin();
        let knee = JOINT_NAMES.iter().position(|n| *n == "LKneePitch").unwrap();
        let mut p = [0.0; 12];
        p[knee] = 5.0;
        let inside = p;
        assert_eq!(l.saturate(&mut p), 1);
        assert_eq!(p[knee], 2.11255);
        assert!(p.iter().zip(inside).enumerate().all(|(i, (a, b))| i == knee || *a == b));
        assert_eq!(l.saturate(&mut p), 0, "saturated targets are within the limits");
    }

    #[test]
    fn a_urdf_without_a_leg_joint_is_refused() {
        let urdf = r#"<robot name="r"><link name="a"/></robot>"#;
        let e = JointLimits::from_urdf(urdf).unwrap_err();
        assert!(e.contains("no joint LHipYawPitch"), "{e}");
    }
}
