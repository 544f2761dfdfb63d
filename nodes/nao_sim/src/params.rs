//! The `nao_sim` node's ROS parameters and the [`Stepper`] they configure
//! (what the node and the in-process loop both run).

use std::time::Duration;

use toddler_kit::KitError;
use toddler_kit::params::{ParamDecl, Params};
use toddler_sim::{NaoSim, SimConfig};

use crate::Stepper;

/// Every parameter of the node, with its description.
pub fn decls() -> Vec<ParamDecl> {
    let d = SimConfig::default();
    vec![
        // A lockstep node waits for its samples on its main thread.
        toddler_kit::inline_event_loop_decl(true),
        toddler_kit::sched::sched_slice_decl(),
        ParamDecl::double(
            "physics_dt",
            d.physics_dt,
            "Physics step, s; must divide control_period (see sim/README.md)",
        )
        .range(1e-4, 0.05),
        ParamDecl::double(
            "control_period",
            d.control_period,
            "Control period, s (NAOqi DCM: 10 ms)",
        )
        .range(1e-3, 0.1),
        ParamDecl::integer(
            "solver_iterations",
            d.solver_iterations as i64,
            "Rapier substeps per physics step",
        )
        .int_range(1, 64),
        ParamDecl::integer(
            "stabilization_iterations",
            d.stabilization_iterations as i64,
            "Rapier stabilisation iterations (0 removes the creep)",
        )
        .int_range(0, 16),
        ParamDecl::double("kp", d.kp, "Servo stiffness, N m/rad").range(0.0, 1e5),
        ParamDecl::double("kd", d.kd, "Servo damping, N m s/rad").range(0.0, 1e4),
        ParamDecl::double("armature", d.armature, "Armature per joint DoF, kg m^2").range(0.0, 1.0),
        ParamDecl::double(
            "contact_threshold",
            d.contact_threshold,
            "Foot contact when its normal force exceeds this, N",
        )
        .range(0.0, 100.0),
        ParamDecl::bool(
            "mimic_constraint",
            d.mimic_constraint,
            "Couple RHipYawPitch to LHipYawPitch by a constraint (else: same target)",
        ),
        ParamDecl::string("urdf_file", "", "Robot model; empty = the built-in sim/urdf/nao.urdf"),
        ParamDecl::double(
            "settle_secs",
            0.2,
            "StandInit simulated after each reset, before t = 0 (not published)",
        )
        .range(0.0, 10.0),
        ParamDecl::double(
            "resend_timeout",
            0.05,
            "Wall-clock seconds before an unanswered sample is sent again",
        )
        .range(0.001, 60.0),
        ParamDecl::integer(
            "status_every",
            100,
            "Publish sim_status every this many steps (and at episode end)",
        )
        .int_range(1, 1_000_000),
    ]
}

/// The simulator's configuration; a `physics_dt` that does not divide
/// `control_period` is refused.
fn sim_config(p: &Params) -> Result<SimConfig, KitError> {
    let cfg = SimConfig {
        physics_dt: p.double("physics_dt"),
        control_period: p.double("control_period"),
        solver_iterations: p.integer("solver_iterations") as usize,
        stabilization_iterations: p.integer("stabilization_iterations") as usize,
        kp: p.double("kp"),
        kd: p.double("kd"),
        armature: p.double("armature"),
        contact_threshold: p.double("contact_threshold"),
        mimic_constraint: p.bool("mimic_constraint"),
        ..SimConfig::default()
    };
    // Its only other refusal, no solver iteration, is outside the declared range.
    cfg.steps_per_control().map_err(|_| {
        p.refuse(
            "physics_dt",
            format!(
                "{} s does not divide control_period {} s",
                cfg.physics_dt, cfg.control_period
            ),
        )
    })?;
    Ok(cfg)
}

/// The robot model (`urdf_file`, or the built-in one) and the stepper that
/// simulates it with these parameters.
pub fn stepper(p: &Params) -> Result<Stepper, KitError> {
    let cfg = sim_config(p)?;
    let urdf = match p.string("urdf_file") {
        "" => NaoSim::default_urdf().to_string(),
        path => {
            std::fs::read_to_string(path).map_err(|e| p.refuse("urdf_file", format!("cannot read {path:?}: {e}")))?
        }
    };
    let sim = NaoSim::from_urdf_str(&urdf, cfg).map_err(|e| match p.string("urdf_file") {
        "" => KitError::Other(format!("robot model: {e}")),
        path => p.refuse("urdf_file", format!("{path:?} is no NAO model: {e}")),
    })?;
    let resend = Duration::from_secs_f64(p.double("resend_timeout"));
    Stepper::new(
        sim,
        &urdf,
        resend,
        p.double("settle_secs"),
        p.integer("status_every") as u32,
    )
    .map_err(KitError::Other)
}
