//! Simulator settings with documented defaults (`serde` so the node can read them from YAML/params).

use serde::Deserialize;

/// Settings of one simulator instance. `Default` is the measured choice described in
/// `sim/README.md` ("Timing choice"); every field can be overridden when deserializing.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// Physics step, s. Must divide `control_period`. Default 5 ms: two physics steps per
    /// 10 ms control period (see README for the measurements behind it).
    pub physics_dt: f64,
    /// Control period, s: one `step_control` advances this much; NAOqi's DCM runs at 10 ms.
    pub control_period: f64,
    /// Rapier `num_solver_iterations`, i.e. substeps per physics step. Cost is proportional to it
    /// (the multibody mass matrix is rebuilt every substep).
    pub solver_iterations: usize,
    /// Rapier `num_internal_stabilization_iterations`. 0 removes the standing creep that motor
    /// constraints produce when friction is skipped in the biased pass (`shared/notes/sim2.md`).
    pub stabilization_iterations: usize,
    /// Servo stiffness, N·m/rad (PD toward the target).
    pub kp: f64,
    /// Servo damping, N·m·s/rad.
    pub kd: f64,
    /// Armature (reflected rotor inertia), kg·m², added to every simulated joint DoF. It
    /// stabilises the light leg links at large steps; NAO's geared motors have real armature.
    pub armature: f64,
    /// Friction coefficient used by `NaoSim::from_urdf_str` for the first reset.
    pub friction: f64,
    /// A foot is "in contact" when its total normal force exceeds this, N.
    pub contact_threshold: f64,
    /// Gravity, m/s².
    pub gravity: f64,
    /// Height of the soles above the ground at reset, m (so no contact starts penetrated).
    pub spawn_clearance: f64,
    /// A joint's limit constraint is armed only while the joint is within this angle of the
    /// limit, rad (checked every control period; `f64::INFINITY` = always armed). Unarmed
    /// limits save a constraint row each (~7 % of a step with all 12 leg limits).
    pub limit_margin: f64,
    /// How `<mimic>` joints (RHipYawPitch copies LHipYawPitch) are coupled. `false`: both
    /// joints keep their own motor and get the leader's target. `true`: a multibody DoF coupling
    /// constraint makes the angles equal and only the leader has a motor (one motor, as on NAO).
    /// See README for what each does to creep and cost.
    pub mimic_constraint: bool,
    /// URDF joints held rigidly at their StandInit angle; their links are merged into the
    /// parent body (fewer bodies, ~3.6x faster). They are still reported in the sensors and
    /// transforms at that angle. Default: head and arms (the gait moves only the legs).
    pub welded_joints: Vec<String>,
}

impl Default for SimConfig {
    fn default() -> Self {
        let upper_body = [
            "HeadYaw",
            "HeadPitch",
            "LShoulderPitch",
            "LShoulderRoll",
            "LElbowYaw",
            "LElbowRoll",
            "LWristYaw",
            "LHand",
            "RShoulderPitch",
            "RShoulderRoll",
            "RElbowYaw",
            "RElbowRoll",
            "RWristYaw",
            "RHand",
        ];
        SimConfig {
            physics_dt: 0.005,
            control_period: 0.01,
            solver_iterations: 1,
            stabilization_iterations: 0,
            kp: 200.0,
            kd: 20.0,
            armature: 0.01,
            friction: 1.0,
            contact_threshold: 1.0,
            gravity: 9.81,
            spawn_clearance: 0.0005,
            limit_margin: 0.2,
            mimic_constraint: false,
            welded_joints: upper_body.iter().map(|s| s.to_string()).collect(),
        }
    }
}

impl SimConfig {
    /// Physics steps per control period; checks that `physics_dt` divides `control_period` and
    /// that there is at least one solver iteration.
    pub fn steps_per_control(&self) -> Result<usize, String> {
        if self.solver_iterations == 0 {
            return Err("solver_iterations must be at least 1".to_string());
        }
        let n = (self.control_period / self.physics_dt).round();
        if n.is_nan() || n < 1.0 || (n * self.physics_dt - self.control_period).abs() > 1e-9 {
            return Err(format!(
                "physics_dt {} does not divide control_period {}",
                self.physics_dt, self.control_period
            ));
        }
        Ok(n as usize)
    }
}
