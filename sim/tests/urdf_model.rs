//! Issue 3: total mass and centre of mass of the simulated robot equal those computed from the
//! URDF file (computed here independently, straight from urdf-rs), and the transforms cover
//! every URDF joint and put both soles flat on the ground at reset.

mod common;
use common::*;
use rapier3d::glamx::{DQuat, DVec3};
use std::collections::HashMap;
use toddler_sim::{LinkTransform, STAND_INIT, WORLD_FRAME};

type Tf = (DQuat, DVec3);

fn compose(a: Tf, b: Tf) -> Tf {
    (a.0 * b.0, a.0 * b.1 + a.1)
}

fn rpy(r: [f64; 3]) -> DQuat {
    DQuat::from_rotation_z(r[2]) * DQuat::from_rotation_y(r[1]) * DQuat::from_rotation_x(r[0])
}

/// Pose of every URDF link in the root frame at StandInit, by plain recursion over urdf-rs data.
fn urdf_fk(robot: &urdf_rs::Robot) -> HashMap<String, Tf> {
    let mut poses = HashMap::new();
    let children: Vec<&str> = robot.joints.iter().map(|j| j.child.link.as_str()).collect();
    let root = robot
        .links
        .iter()
        .find(|l| !children.contains(&l.name.as_str()))
        .unwrap();
    poses.insert(root.name.clone(), (DQuat::IDENTITY, DVec3::ZERO));
    while poses.len() < robot.links.len() {
        for j in &robot.joints {
            let Some(&parent) = poses.get(&j.parent.link) else {
                continue;
            };
            let q = STAND_INIT.iter().find(|(n, _)| *n == j.name).map_or(0.0, |p| p.1);
            let origin = (rpy(j.origin.rpy.0), DVec3::from_array(j.origin.xyz.0));
            let motion = (
                DQuat::from_axis_angle(DVec3::from_array(j.axis.xyz.0).normalize(), q),
                DVec3::ZERO,
            );
            poses.insert(j.child.link.clone(), compose(compose(parent, origin), motion));
        }
    }
    poses
}

fn tf(t: &LinkTransform) -> Tf {
    let [x, y, z, w] = t.rotation;
    (DQuat::from_xyzw(x, y, z, w), DVec3::from_array(t.translation))
}

#[test]
fn mass_and_com_match_the_urdf() {
    let robot = urdf_rs::read_from_string(toddler_sim::NaoSim::default_urdf()).unwrap();
    let fk = urdf_fk(&robot);
    let (mut mass, mut moment) = (0.0, DVec3::ZERO);
    for l in &robot.links {
        let (r, p) = fk[&l.name];
        let m = l.inertial.mass.value;
        mass += m;
        moment += m * (r * DVec3::from_array(l.inertial.origin.xyz.0) + p);
    }
    let com_root = moment / mass;

    let sim = sim();
    let transforms = sim.transforms();
    assert_eq!(transforms[0].parent, WORLD_FRAME);
    let root_world = tf(&transforms[0]);
    let com_world = root_world.0 * com_root + root_world.1;
    let sim_com = DVec3::from_array(sim.sensors().truth.com);
    println!(
        "URDF mass {mass:.6} kg, sim {:.6} kg; CoM error {:.2e} m",
        sim.total_mass(),
        (sim_com - com_world).length()
    );
    assert!((sim.total_mass() - mass).abs() < 1e-9);
    assert!((sim_com - com_world).length() < 1e-5);
}

#[test]
fn transforms_cover_every_joint_and_soles_start_flat() {
    let robot = urdf_rs::read_from_string(toddler_sim::NaoSim::default_urdf()).unwrap();
    let sim = sim();
    let transforms = sim.transforms();
    assert_eq!(transforms.len(), robot.joints.len() + 1);
    for j in &robot.joints {
        assert!(
            transforms
                .iter()
                .any(|t| t.parent == j.parent.link && t.child == j.child.link),
            "{}",
            j.name
        );
    }
    // chain world -> ... -> sole through the published transforms
    let mut world: HashMap<String, Tf> = HashMap::new();
    world.insert(WORLD_FRAME.to_string(), (DQuat::IDENTITY, DVec3::ZERO));
    while world.len() < transforms.len() + 1 {
        for t in &transforms {
            if let Some(&p) = world.get(t.parent) {
                world.insert(t.child.to_string(), compose(p, tf(t)));
            }
        }
    }
    for sole in ["l_sole", "r_sole"] {
        let (r, p) = world[sole];
        println!("{sole}: height {:.5} m, normal {:?}", p.z, r * DVec3::Z);
        assert!((p.z - sim.config().spawn_clearance).abs() < 1e-6);
        assert!((r * DVec3::Z - DVec3::Z).length() < 1e-6);
    }
    assert_eq!(sim.joint_names().len(), 26);
}
