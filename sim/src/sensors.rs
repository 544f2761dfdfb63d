//! What NAO senses (joint encoders, torso IMU, 8 FSRs) plus the ground truth the supervisor
//! and the reward need, read from the Rapier world.
//!
//! Foot forces are averaged over the physics steps of a control period (an FSR integrates the
//! load; one 5 ms sample would alias impacts). The accelerometer is the mean specific force over
//! the control period at the accelerometer frame: `Rᵀ·(Δv/T − g)`, so it reads +g·z_torso when
//! the robot stands still, as NAO's does.

use crate::config::SimConfig;
use crate::error::SimError;
use crate::frame::Frame;
use crate::layout::Layout;
use crate::model::Model;
use crate::world::World;
use rapier3d::glamx::{DQuat, DVec2, DVec3};

/// NAO's sensor frames in the URDF: sole and FSR frames of each foot (FSRs in NAOqi order
/// FrontLeft, FrontRight, RearLeft, RearRight), the accelerometer and gyrometer frames.
const FEET: [(&str, [&str; 4]); 2] = [
    (
        "l_sole",
        ["LFsrFL_frame", "LFsrFR_frame", "LFsrRL_frame", "LFsrRR_frame"],
    ),
    (
        "r_sole",
        ["RFsrFL_frame", "RFsrFR_frame", "RFsrRL_frame", "RFsrRR_frame"],
    ),
];
const ACCELEROMETER: &str = "ImuTorsoAccelerometer_frame";
const GYROMETER: &str = "ImuTorsoGyrometer_frame";
const TORSO: &str = "torso";

/// One sample of every sensor, taken at the end of a control period.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensors {
    /// Simulated time since reset, s.
    pub time: f64,
    /// The 26 NAOqi joints in `NaoSim::joint_names` order.
    pub joints: JointSensors,
    pub imu: Imu,
    /// `[left, right]`.
    pub feet: [Foot; 2],
    pub truth: GroundTruth,
}

#[derive(Clone, Debug, PartialEq)]
pub struct JointSensors {
    /// rad. Welded joints read their fixed StandInit angle.
    pub position: Vec<f64>,
    /// rad/s.
    pub velocity: Vec<f64>,
    /// N·m: the servo law `clamp(kp·(target − q) − kd·q̇, ±effort)` at this state, i.e. the torque
    /// the motor applies (0 for welded joints, which no motor holds).
    pub effort: Vec<f64>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Imu {
    /// Torso orientation in the world (z up), quaternion `[x, y, z, w]`.
    pub orientation: [f64; 4],
    /// Gyrometer, rad/s, torso frame.
    pub angular_velocity: [f64; 3],
    /// Accelerometer, m/s², torso frame, specific force (gravity included: +9.81 up at rest).
    pub linear_acceleration: [f64; 3],
}

#[derive(Clone, Debug, PartialEq)]
pub struct Foot {
    /// FSR forces, N, in NAOqi order `[FrontLeft, FrontRight, RearLeft, RearRight]`.
    pub fsr: [f64; 4],
    /// Sum of the normal contact force, N.
    pub total: f64,
    /// `total > contact_threshold`.
    pub contact: bool,
    /// Centre of pressure in the sole frame (x forward, y left), m; `[0, 0]` without contact.
    pub cop: [f64; 2],
}

#[derive(Clone, Debug, PartialEq)]
pub struct GroundTruth {
    /// Torso frame origin, world, m.
    pub torso_position: [f64; 3],
    /// Torso orientation, world, `[x, y, z, w]`.
    pub torso_orientation: [f64; 4],
    /// Torso origin height above the ground along its normal, m.
    pub torso_height: f64,
    /// Whole-body centre of mass, world, m.
    pub com: [f64; 3],
    /// CoM height above the ground along its normal, m.
    pub com_height: f64,
    /// Torso origin displacement along the slope's uphill (walking) direction since reset, m.
    /// The torso, not the CoM, because that is what the creep criterion of issue 3 measures and
    /// what a tracker on the real robot would see; they differ by the CoM sway only.
    pub distance: f64,
    /// Angle between the torso z axis and the ground normal, rad.
    pub tilt: f64,
    /// Heading of the torso x axis in the ground plane, rad (0 = facing uphill/+x).
    pub yaw: f64,
}

struct FootRig {
    body: usize,
    sole_in_body: Frame,
    /// FSR rectangle in the sole frame: mean rear/front x, mean right/left y.
    x: [f64; 2],
    y: [f64; 2],
}

#[derive(Clone, Copy, Default)]
struct FootSum {
    fsr: [f64; 4],
    total: f64,
    moment: DVec2,
}

/// Resolved sensor geometry plus the per-control-period accumulators.
pub struct SensorRig {
    feet: [FootRig; 2],
    torso: usize,
    accelerometer: usize,
    gyrometer: usize,
    sums: [FootSum; 2],
    steps: usize,
    prev_accel_velocity: DVec3,
    distance_origin: f64,
}

impl SensorRig {
    pub fn new(model: &Model, layout: &Layout) -> Result<SensorRig, SimError> {
        let foot = |(sole, fsrs): (&str, [&str; 4])| -> Result<FootRig, SimError> {
            let sole = model.link(sole)?;
            let (body, sole_in_body) = layout.link_body[sole];
            let mut p = [DVec3::ZERO; 4];
            for (k, name) in fsrs.iter().enumerate() {
                let (b, f) = layout.link_body[model.link(name)?];
                if b != body {
                    return Err(SimError::Unsupported(format!("{name} is not on the body of its sole")));
                }
                p[k] = sole_in_body.inverse().point(f.pos);
            }
            Ok(FootRig {
                body,
                sole_in_body,
                x: [(p[2].x + p[3].x) / 2.0, (p[0].x + p[1].x) / 2.0],
                y: [(p[1].y + p[3].y) / 2.0, (p[0].y + p[2].y) / 2.0],
            })
        };
        Ok(SensorRig {
            feet: [foot(FEET[0])?, foot(FEET[1])?],
            torso: model.link(TORSO)?,
            accelerometer: model.link(ACCELEROMETER)?,
            gyrometer: model.link(GYROMETER)?,
            sums: [FootSum::default(); 2],
            steps: 0,
            prev_accel_velocity: DVec3::ZERO,
            distance_origin: 0.0,
        })
    }

    /// Call right after the world is (re)built: the robot is at rest, distance counts from here.
    pub fn reset(&mut self, world: &World, layout: &Layout) {
        self.sums = [FootSum::default(); 2];
        self.steps = 0;
        self.prev_accel_velocity = DVec3::ZERO;
        self.set_distance_origin(world, layout);
    }

    /// Walked distance counts from the torso's current position.
    pub fn set_distance_origin(&mut self, world: &World, layout: &Layout) {
        let torso = link_pose(world, layout, self.torso).pos;
        self.distance_origin = world.ground_frame.inverse().point(torso).x;
    }

    /// Adds the contact forces of the physics step just taken.
    pub fn accumulate(&mut self, world: &World, dt: f64) {
        let p = &world.physics;
        for (rig, sum) in self.feet.iter().zip(&mut self.sums) {
            let sole = (world.body_pose(rig.body) * rig.sole_in_body).inverse();
            for &c in &world.body_colliders[rig.body] {
                let Some(pair) = p.narrow_phase.contact_pair(world.ground, c) else {
                    continue;
                };
                let collider = Frame::from_rapier(p.colliders[c].position());
                for m in pair.solver_manifolds() {
                    for pt in &m.points {
                        let f = pt.data.impulse as f64 / dt;
                        if f <= 0.0 {
                            continue;
                        }
                        let local = if pair.collider1 == c { pt.local_p1 } else { pt.local_p2 };
                        let s = sole.point(collider.point(local.as_dvec3()));
                        let u = ((s.x - rig.x[0]) / (rig.x[1] - rig.x[0])).clamp(0.0, 1.0);
                        let v = ((s.y - rig.y[0]) / (rig.y[1] - rig.y[0])).clamp(0.0, 1.0);
                        let w = [u * v, u * (1.0 - v), (1.0 - u) * v, (1.0 - u) * (1.0 - v)];
                        for (fsr, wk) in sum.fsr.iter_mut().zip(w) {
                            *fsr += f * wk;
                        }
                        sum.total += f;
                        sum.moment += f * DVec2::new(s.x, s.y);
                    }
                }
            }
        }
        self.steps += 1;
    }

    /// Takes the sample at the end of a control period (clears the foot accumulators).
    /// `joints` is the already-read joint state (see `NaoSim`).
    pub fn sample(
        &mut self,
        world: &World,
        layout: &Layout,
        cfg: &SimConfig,
        time: f64,
        joints: JointSensors,
    ) -> Sensors {
        let (period, gravity) = (cfg.control_period, cfg.gravity);
        let bodies = &world.physics.bodies;
        let steps = self.steps.max(1) as f64;
        let feet = self.sums.map(|s| {
            let total = s.total / steps;
            let cop = if s.total > 0.0 { s.moment / s.total } else { DVec2::ZERO };
            Foot {
                fsr: s.fsr.map(|f| f / steps),
                total,
                contact: total > cfg.contact_threshold,
                cop: cop.to_array(),
            }
        });
        self.sums = [FootSum::default(); 2];
        self.steps = 0;

        let accel = link_pose(world, layout, self.accelerometer);
        let rb = &bodies[world.bodies[layout.link_body[self.accelerometer].0]];
        let omega = rb.angvel().as_dvec3();
        let v = rb.linvel().as_dvec3() + omega.cross(accel.pos - rb.center_of_mass().as_dvec3());
        let specific = (v - self.prev_accel_velocity) / period + DVec3::Z * gravity;
        self.prev_accel_velocity = v;
        let gyro = link_pose(world, layout, self.gyrometer);

        let torso = link_pose(world, layout, self.torso);
        let ground_inv = world.ground_frame.inverse();
        let torso_g = ground_inv * torso;
        let com = whole_body_com(world, layout);
        let heading = torso_g.rot * DVec3::X;
        Sensors {
            time,
            joints,
            imu: Imu {
                orientation: quat(torso.rot),
                angular_velocity: (gyro.rot.inverse() * omega).to_array(),
                linear_acceleration: (accel.rot.inverse() * specific).to_array(),
            },
            feet,
            truth: GroundTruth {
                torso_position: torso.pos.to_array(),
                torso_orientation: quat(torso.rot),
                torso_height: torso_g.pos.z,
                com: com.to_array(),
                com_height: ground_inv.point(com).z,
                distance: torso_g.pos.x - self.distance_origin,
                tilt: (torso_g.rot * DVec3::Z).z.clamp(-1.0, 1.0).acos(),
                yaw: heading.y.atan2(heading.x),
            },
        }
    }
}

/// World pose of a URDF link.
pub fn link_pose(world: &World, layout: &Layout, link: usize) -> Frame {
    let (b, in_body) = layout.link_body[link];
    world.body_pose(b) * in_body
}

fn whole_body_com(world: &World, layout: &Layout) -> DVec3 {
    let (mut m, mut mc) = (0.0, DVec3::ZERO);
    for (b, bl) in layout.bodies.iter().enumerate() {
        if let Some(i) = bl.inertial {
            m += i.mass;
            mc += i.mass * world.body_pose(b).point(i.com);
        }
    }
    mc / m
}

fn quat(q: DQuat) -> [f64; 4] {
    [q.x, q.y, q.z, q.w]
}
