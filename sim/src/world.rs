//! The Rapier world: ground plane at a slope, the robot's bodies and multibody joints with PD
//! motors, placed in a given pose with both soles flat on the ground.
//!
//! The world is rebuilt from scratch on every reset (tens of µs), which is what makes a reset
//! bit-identical to a fresh simulator.

use crate::config::SimConfig;
use crate::frame::Frame;
use crate::layout::Layout;
use crate::model::{Model, Primitive};
use rapier3d::glamx::{DQuat, DVec3, Mat3, Vec3};
use rapier3d::prelude::{
    ColliderBuilder, ColliderHandle, GenericJointBuilder, Group, InteractionGroups, InteractionTestMode, JointAxesMask,
    JointAxis, MassProperties, MotorModel, MultibodyDofCoupling, MultibodyJointHandle, PhysicsWorld, RigidBodyBuilder,
    RigidBodyHandle,
};

/// The first six generalized DoFs of a multibody with a free (dynamic) root are the root's.
const FREE_ROOT_DOFS: usize = 6;

pub struct World {
    pub physics: PhysicsWorld,
    /// One per `Layout::bodies`.
    pub bodies: Vec<RigidBodyHandle>,
    /// Colliders of each body (those that can touch the ground).
    pub body_colliders: Vec<Vec<ColliderHandle>>,
    /// Per URDF joint: its multibody joint when simulated.
    pub joints: Vec<Option<MultibodyJointHandle>>,
    /// Per URDF joint: simulated without a motor (a `<mimic>` follower under
    /// `SimConfig::mimic_constraint`, moved by the coupling constraint).
    pub motorless: Vec<bool>,
    pub ground: ColliderHandle,
    /// Ground frame in the world: x = uphill direction of the slope, z = ground normal,
    /// origin on the surface under the middle of the soles at reset.
    pub ground_frame: Frame,
}

impl World {
    /// Builds the world with the joints at `pose` (and targets = `pose`), soles flat on a ground
    /// tilted by `slope` rad about y (positive: uphill toward +x).
    pub fn build(
        model: &Model,
        layout: &Layout,
        cfg: &SimConfig,
        soles: [usize; 2],
        slope: f64,
        friction: f64,
        pose: &[f64],
    ) -> World {
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vec3::new(0.0, 0.0, -cfg.gravity as f32);
        let ip = &mut physics.integration_parameters;
        ip.dt = cfg.physics_dt as f32;
        ip.num_solver_iterations = cfg.solver_iterations;
        ip.num_internal_stabilization_iterations = cfg.stabilization_iterations;

        // Rotating about y by -slope turns +x into (cos s, 0, sin s): uphill toward +x.
        let ground_frame = Frame::from_rotation(DQuat::from_rotation_y(-slope));
        let ground_body = physics
            .bodies
            .insert(RigidBodyBuilder::fixed().pose(ground_frame.to_rapier()));
        let ground = physics.colliders.insert_with_parent(
            ColliderBuilder::cuboid(20.0, 20.0, 0.5)
                .translation(Vec3::new(0.0, 0.0, -0.5))
                .friction(friction as f32)
                .collision_groups(InteractionGroups::new(
                    Group::GROUP_2,
                    Group::GROUP_1,
                    InteractionTestMode::And,
                )),
            ground_body,
            &mut physics.bodies,
        );

        // Place the root so that the mid-point of the soles sits `spawn_clearance` above the ground
        // origin with the sole frames parallel to the ground (StandInit soles are parallel).
        let fk = model.forward_kinematics(pose);
        let [l, r] = soles.map(|s| fk[s]);
        let mid = Frame::new((l.pos + r.pos) / 2.0, l.rot);
        let root_world = ground_frame * Frame::from_translation(DVec3::Z * cfg.spawn_clearance) * mid.inverse();

        let robot_groups = InteractionGroups::new(Group::GROUP_1, Group::GROUP_2, InteractionTestMode::And);
        let mut bodies = Vec::with_capacity(layout.bodies.len());
        let mut body_colliders = vec![Vec::new(); layout.bodies.len()];
        for (b, bl) in layout.bodies.iter().enumerate() {
            let mut builder = RigidBodyBuilder::dynamic()
                .pose((root_world * fk[bl.root_link]).to_rapier())
                .can_sleep(false);
            if let Some(i) = bl.inertial {
                let m = i.inertia.as_mat3();
                builder = builder.additional_mass_properties(MassProperties::with_inertia_matrix(
                    i.com.as_vec3(),
                    i.mass as f32,
                    Mat3::from_cols(m.x_axis, m.y_axis, m.z_axis),
                ));
            }
            let handle = physics.bodies.insert(builder);
            for (link, (lb, in_body)) in model.links.iter().zip(&layout.link_body) {
                if *lb != b {
                    continue;
                }
                for (shape, origin) in &link.collisions {
                    let c = collider(shape)
                        .position((*in_body * *origin * axis_fix(shape)).to_rapier())
                        .density(0.0)
                        .friction(friction as f32)
                        .collision_groups(robot_groups);
                    body_colliders[b].push(physics.colliders.insert_with_parent(c, handle, &mut physics.bodies));
                }
            }
            bodies.push(handle);
        }

        let mut joints = vec![None; model.joints.len()];
        let motorless: Vec<bool> = model
            .joints
            .iter()
            .map(|j| cfg.mimic_constraint && j.mimic.is_some_and(|leader| layout.is_active[leader]))
            .collect();
        for &ji in &layout.active_joints {
            let j = &model.joints[ji];
            let rev = j.revolute.expect("active joints are revolute");
            // Rapier's revolute DoF is the x axis of the joint frames; turn x onto the URDF axis.
            let to_axis = Frame::from_rotation(DQuat::from_rotation_arc(DVec3::X, rev.axis));
            let (pb, parent_in_body) = layout.link_body[j.parent];
            let (cb, _) = layout.link_body[j.child];
            let mut data = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                .local_frame1((parent_in_body * j.origin * to_axis).to_rapier())
                .local_frame2(to_axis.to_rapier())
                .limits(JointAxis::AngX, [rev.lower as f32, rev.upper as f32])
                .contacts_enabled(false);
            if !motorless[ji] {
                data = data
                    .motor_model(JointAxis::AngX, MotorModel::ForceBased)
                    .motor_position(JointAxis::AngX, pose[ji] as f32, cfg.kp as f32, cfg.kd as f32)
                    .motor_max_force(JointAxis::AngX, rev.effort as f32);
            }
            joints[ji] = physics
                .multibody_joints
                .insert(bodies[pb], bodies[cb], data.build(), true);
        }
        for (ji, j) in model.joints.iter().enumerate() {
            if let (true, Some(leader)) = (motorless[ji], j.mimic) {
                couple(
                    &mut physics,
                    joints[leader].expect("leader simulated"),
                    joints[ji].expect("follower simulated"),
                );
            }
        }

        let mut world = World {
            physics,
            bodies,
            body_colliders,
            joints,
            motorless,
            ground,
            ground_frame,
        };
        world.set_multibody_state(layout, cfg, pose);
        world
    }

    /// Multibody coordinates start at 0 and override the body poses: set them to `pose`, then
    /// armature on the joint DoFs and no damping on the free root (the air does not brake NAO).
    fn set_multibody_state(&mut self, layout: &Layout, cfg: &SimConfig, pose: &[f64]) {
        let mj = &mut self.physics.multibody_joints;
        let Some(root) = mj.rigid_body_link(self.bodies[0]).copied() else {
            return;
        };
        let mut disp = Vec::new();
        for &ji in &layout.active_joints {
            let h = self.joints[ji].expect("active joint handle");
            let (mb, link) = mj.get(h).expect("joint in multibody");
            disp.push((mb.link(link).expect("link").assembly_id(), pose[ji] as f32));
        }
        let mb = mj.get_multibody_mut(root.multibody).expect("robot multibody");
        let mut coords = vec![0.0f32; mb.ndofs()];
        for (dof, q) in disp {
            coords[dof] = q;
        }
        mb.apply_displacements(&coords);
        for d in 0..mb.ndofs() {
            if d < FREE_ROOT_DOFS {
                mb.damping_mut()[d] = 0.0;
            } else {
                mb.armature_mut()[d] = cfg.armature as f32;
            }
        }
        mb.forward_kinematics(&self.physics.bodies, true);
        mb.update_rigid_bodies(&mut self.physics.bodies, true);
    }

    /// New servo target for a simulated joint with a motor.
    pub fn set_target(&mut self, joint: usize, target: f64, cfg: &SimConfig) {
        if let (Some(h), false) = (self.joints[joint], self.motorless[joint]) {
            let (mb, link) = self.physics.multibody_joints.get_mut(h).expect("joint in multibody");
            let data = &mut mb.link_mut(link).expect("link").joint.data;
            data.set_motor_position(JointAxis::AngX, target as f32, cfg.kp as f32, cfg.kd as f32);
        }
    }

    /// Switches a simulated joint's limit constraint on or off (limits stay as built).
    pub fn arm_limit(&mut self, joint: usize, on: bool) {
        if let Some(h) = self.joints[joint] {
            let (mb, link) = self.physics.multibody_joints.get_mut(h).expect("joint in multibody");
            let data = &mut mb.link_mut(link).expect("link").joint.data;
            data.limit_axes.set(JointAxesMask::ANG_X, on);
        }
    }

    /// Constant force on a body's centre of mass, world frame, N (replaces the previous one).
    pub fn set_body_force(&mut self, body: usize, force: [f64; 3]) {
        let rb = &mut self.physics.bodies[self.bodies[body]];
        rb.reset_forces(true);
        rb.add_force(DVec3::from_array(force).as_vec3(), true);
    }

    pub fn step(&mut self) {
        self.physics.step();
    }

    /// World pose of a body frame.
    pub fn body_pose(&self, body: usize) -> Frame {
        Frame::from_rapier(self.physics.bodies[self.bodies[body]].position())
    }
}

/// `q_follower = q_leader` as a multibody DoF coupling (revolute DoF: local DoF 0, spatial
/// axis 3 = AngX).
fn couple(physics: &mut PhysicsWorld, leader: MultibodyJointHandle, follower: MultibodyJointHandle) {
    let mj = &mut physics.multibody_joints;
    let (_, link1) = mj.get(leader).expect("leader in multibody");
    let (mb, link2) = mj.get_mut(follower).expect("follower in multibody");
    let angular_x = JointAxis::AngX as usize;
    mb.add_dof_coupling(MultibodyDofCoupling {
        link1,
        dof1: 0,
        axis1: angular_x,
        link2,
        dof2: 0,
        axis2: angular_x,
        coeff: 1.0,
        offset: 0.0,
    });
}

fn collider(shape: &Primitive) -> ColliderBuilder {
    match *shape {
        Primitive::Box { half_extents: h } => ColliderBuilder::cuboid(h.x as f32, h.y as f32, h.z as f32),
        Primitive::Cylinder { radius, half_length } => ColliderBuilder::cylinder(half_length as f32, radius as f32),
        Primitive::Sphere { radius } => ColliderBuilder::ball(radius as f32),
    }
}

/// Rapier cylinders run along their local y, URDF cylinders along z: rotate y onto z.
fn axis_fix(shape: &Primitive) -> Frame {
    match shape {
        Primitive::Cylinder { .. } => Frame::from_rotation(DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2)),
        _ => Frame::IDENTITY,
    }
}
