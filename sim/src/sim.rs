//! `NaoSim`: the simulator facade the `nao_sim` node (and the tests) drive.

use crate::command::{CommandCounters, CommandFilter, Rejection};
use crate::config::SimConfig;
use crate::error::SimError;
use crate::layout::Layout;
use crate::model::Model;
use crate::pose::stand_init;
use crate::sensors::{SensorRig, Sensors, link_pose};
use crate::servo::Servos;
use crate::transforms::{GROUND_FRAME, LinkTransform, WORLD_FRAME, link_transforms};
use crate::world::World;
use std::time::Instant;

/// A NAO on a tilted plane, stepped in control periods.
///
/// Usage: build once, `reset` per episode, then per control period `command` (optional, the
/// last accepted targets hold), `step_control`, `sensors`. Same inputs give bit-identical
/// outputs, also across resets (the world is rebuilt on reset).
pub struct NaoSim {
    model: Model,
    cfg: SimConfig,
    layout: Layout,
    soles: [usize; 2],
    /// StandInit angle of every URDF joint (0 for fixed joints).
    pose: Vec<f64>,
    names: Vec<String>,
    world: World,
    servos: Servos,
    filter: CommandFilter,
    rig: SensorRig,
    steps_per_control: usize,
    ticks: u64,
    /// Physics steps since the simulator was built (all episodes).
    physics_steps: u64,
    sensors: Sensors,
    /// Angle of every URDF joint at the last sample, for the transforms.
    angles: Vec<f64>,
    step_times_us: Option<Vec<f64>>,
}

impl NaoSim {
    /// The project's NAO H25 V5 URDF (`sim/urdf/nao.urdf`).
    pub fn default_urdf() -> &'static str {
        include_str!("../urdf/nao.urdf")
    }

    /// Builds the simulator from URDF text and resets it to StandInit on flat ground with
    /// `cfg.friction`.
    pub fn from_urdf_str(urdf: &str, cfg: SimConfig) -> Result<NaoSim, SimError> {
        let steps_per_control = cfg.steps_per_control().map_err(SimError::Config)?;
        let model = Model::parse(urdf)?;
        let pose: Vec<f64> = model
            .joints
            .iter()
            .map(|j| if j.revolute.is_some() { stand_init(&j.name) } else { 0.0 })
            .collect();
        let mut welded = vec![false; model.joints.len()];
        for name in &cfg.welded_joints {
            let j = model
                .joints
                .iter()
                .position(|j| &j.name == name && j.revolute.is_some())
                .ok_or_else(|| SimError::Config(format!("welded joint {name} is not a revolute URDF joint")))?;
            welded[j] = true;
        }
        let layout = Layout::new(&model, &welded, &pose);
        let soles = [model.link("l_sole")?, model.link("r_sole")?];
        let servos = Servos::new(&model, &pose);
        let names: Vec<String> = servos.actuated.iter().map(|&j| model.joints[j].name.clone()).collect();
        let limits = servos
            .actuated
            .iter()
            .map(|&j| model.joints[j].revolute.map(|r| (r.lower, r.upper)).expect("revolute"))
            .collect();
        let filter = CommandFilter::new(names.clone(), limits);
        let mut rig = SensorRig::new(&model, &layout)?;
        let fresh = Fresh::build(&model, &layout, &cfg, soles, &pose, &mut rig, 0.0, cfg.friction);
        Ok(NaoSim {
            model,
            cfg,
            layout,
            soles,
            pose,
            names,
            world: fresh.world,
            servos: fresh.servos,
            filter,
            rig,
            steps_per_control,
            ticks: 0,
            physics_steps: 0,
            sensors: fresh.sensors,
            angles: fresh.angles,
            step_times_us: None,
        })
    }

    /// Rebuilds the world: StandInit, targets = StandInit, both soles flat on a ground tilted by
    /// `slope` rad (positive = uphill toward +x, the walking direction), friction coefficient
    /// `friction`; time and walked distance restart at 0. Command counters are kept.
    pub fn reset(&mut self, slope: f64, friction: f64) {
        let f = Fresh::build(
            &self.model,
            &self.layout,
            &self.cfg,
            self.soles,
            &self.pose,
            &mut self.rig,
            slope,
            friction,
        );
        (self.world, self.servos, self.sensors, self.angles) = (f.world, f.servos, f.sensors, f.angles);
        self.ticks = 0;
    }

    /// The 26 NAOqi joints in URDF order: the order of `Sensors::joints` and of targets.
    pub fn joint_names(&self) -> &[String] {
        &self.names
    }

    /// Sets targets for the named joints (others keep theirs) and returns how many. Rejected
    /// whole, previous targets holding, on length mismatch, unknown or repeated name, non-finite
    /// value or a value outside the joint's URDF limits. Targets of welded joints are accepted
    /// and have no effect.
    pub fn command<S: AsRef<str>>(&mut self, names: &[S], positions: &[f64]) -> Result<usize, Rejection> {
        self.filter.apply(names, positions, &mut self.servos.targets)
    }

    /// Current targets, `joint_names` order.
    pub fn targets(&self) -> &[f64] {
        &self.servos.targets
    }

    pub fn counters(&self) -> &CommandCounters {
        self.filter.counters()
    }

    /// Advances one control period (`steps_per_control` physics steps) and samples the sensors.
    pub fn step_control(&mut self) {
        self.servos
            .apply(&mut self.world, &self.model, &self.cfg, &self.sensors.joints);
        for _ in 0..self.steps_per_control {
            match &mut self.step_times_us {
                Some(times) => {
                    let t0 = Instant::now();
                    self.world.step();
                    times.push(t0.elapsed().as_secs_f64() * 1e6);
                }
                None => self.world.step(),
            }
            self.rig.accumulate(&self.world, self.cfg.physics_dt);
        }
        self.physics_steps += self.steps_per_control as u64;
        self.ticks += 1;
        self.take_sample();
    }

    fn take_sample(&mut self) {
        let time = self.time();
        (self.sensors, self.angles) = sample(
            &self.world,
            &self.model,
            &self.layout,
            &self.cfg,
            &self.pose,
            &self.servos,
            &mut self.rig,
            time,
        );
    }

    /// Makes the current state the episode start without touching the physics: time and walked
    /// distance restart at 0 (e.g. after letting the robot settle following `reset`). The
    /// current sample is relabelled accordingly.
    pub fn restart_clock(&mut self) {
        self.ticks = 0;
        self.rig.set_distance_origin(&self.world, &self.layout);
        self.sensors.time = 0.0;
        self.sensors.truth.distance = 0.0;
    }

    /// Physics steps taken since the simulator was built (over all episodes).
    pub fn physics_steps(&self) -> u64 {
        self.physics_steps
    }

    /// Simulated time since reset (or `restart_clock`), s.
    pub fn time(&self) -> f64 {
        self.ticks as f64 * self.cfg.control_period
    }

    /// The sample taken at the end of the last control period, or at reset (then: no contact
    /// forces yet, since no physics step has run).
    pub fn sensors(&self) -> &Sensors {
        &self.sensors
    }

    /// world → root link, then every URDF joint's parent → child, at the last sample.
    pub fn transforms(&self) -> Vec<LinkTransform<'_>> {
        let root = link_pose(&self.world, &self.layout, self.model.root);
        link_transforms(&self.model, root, &self.angles)
    }

    /// world → ground: the ground plane's frame at this episode's slope.
    pub fn ground_transform(&self) -> LinkTransform<'static> {
        LinkTransform::new(WORLD_FRAME, GROUND_FRAME, self.world.ground_frame)
    }

    /// Applies a constant external force, N (world frame), at the torso body's centre of mass
    /// until changed; `[0, 0, 0]` removes it. For push experiments (`examples/timing_study.rs`); a reset
    /// clears it.
    pub fn set_torso_force(&mut self, force: [f64; 3]) {
        self.world.set_body_force(0, force);
    }

    /// Total mass of the simulated bodies, kg.
    pub fn total_mass(&self) -> f64 {
        self.layout
            .bodies
            .iter()
            .filter_map(|b| b.inertial)
            .map(|i| i.mass)
            .sum()
    }

    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    /// Starts recording the wall time of every physics step (for the benchmark).
    pub fn record_step_times(&mut self) {
        self.step_times_us = Some(Vec::new());
    }

    /// Physics step times recorded since `record_step_times`, µs.
    pub fn step_times_us(&self) -> &[f64] {
        self.step_times_us.as_deref().unwrap_or(&[])
    }
}

/// The state right after a (re)build: world, StandInit targets, first sample.
struct Fresh {
    world: World,
    servos: Servos,
    sensors: Sensors,
    angles: Vec<f64>,
}

impl Fresh {
    #[allow(clippy::too_many_arguments)]
    fn build(
        model: &Model,
        layout: &Layout,
        cfg: &SimConfig,
        soles: [usize; 2],
        pose: &[f64],
        rig: &mut SensorRig,
        slope: f64,
        friction: f64,
    ) -> Fresh {
        let world = World::build(model, layout, cfg, soles, slope, friction, pose);
        let servos = Servos::new(model, pose);
        rig.reset(&world, layout);
        let (sensors, angles) = sample(&world, model, layout, cfg, pose, &servos, rig, 0.0);
        Fresh {
            world,
            servos,
            sensors,
            angles,
        }
    }
}

/// Sensors plus the angle of every URDF joint (for the transforms).
#[allow(clippy::too_many_arguments)]
fn sample(
    world: &World,
    model: &Model,
    layout: &Layout,
    cfg: &SimConfig,
    pose: &[f64],
    servos: &Servos,
    rig: &mut SensorRig,
    time: f64,
) -> (Sensors, Vec<f64>) {
    let (joints, angles) = servos.read(world, model, layout, pose, cfg);
    let sensors = rig.sample(world, layout, cfg, time, joints);
    (sensors, angles)
}
