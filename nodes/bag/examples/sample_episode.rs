//! Writes a realistic sample episode bag with every message type toddler
//! records, plus a JSON-lines sidecar (serde_json of the very same structs),
//! so third-party decoders can be compared with the writer field by field
//! (`tests/bags/selftest.sh`).
//!
//! ```text
//! cargo run -p toddler_bag --example sample_episode -- [OUT_DIR] [--steps N] [--urdf PATH] [--name NAME]
//! ```
//!
//! Output: `OUT_DIR/NAME.mcap` and `OUT_DIR/NAME.jsonl` (default NAME
//! `sample_episode`, OUT_DIR `bags/sample`, 300 steps of 10 ms). Sidecar lines,
//! in write order: `{"topic", "type", "log_time", "msg"}`.
//!
//! Topics: once at the start `/robot_description`, `/tf_static`, `/episode`
//! (START); every step `/clock /joint_states /imu /foot_pressure /ground_truth
//! /tf /joint_commands /reward /cpg_state /sim_status`; at the end `/episode`
//! (END), `/episode_summary`, `/policy`.
//!
//! The transforms are what robot_state_publisher would publish for the URDF in
//! `sim/urdf/nao.urdf` (read at run time): fixed joints and world → ground once on `/tf_static`,
//! `world → base_link` plus every movable joint on `/tf` each step, with the
//! joint angles of that step's `/joint_states`.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use toddler_bag::{EpisodeBag, OfferedQos};
use toddler_msgs::cdr::to_cdr;
use toddler_msgs::ros::{
    Clock, Header, Imu, JointState, Point, Pose, Quaternion, StringMsg, TFMessage, Time, Transform, TransformStamped,
    Vector3,
};
use toddler_msgs::{
    CpgState, EpisodeEvent, EpisodeSummary, FootPressure, GroundTruth, PolicyUpdate, RosMessage, SimStatus, StepReward,
};

/// 2026-01-01T00:00:00Z: real epoch time, so viewers show a sensible date.
const T0_NS: u64 = 1_767_225_600_000_000_000;
const DT_NS: u64 = 10_000_000;
const RUN_ID: &str = "sample-run";
const EPISODE: u32 = 7;
/// A retry, so the field is not its default in the bag.
const ATTEMPT: u32 = 1;
/// Larger than 2^53 on purpose: u64 must survive every decoder exactly.
const SEED: u64 = 12_345_678_901_234_567_890;
const SLOPE: f64 = 0.05235987755982989;

struct UrdfJoint {
    name: String,
    fixed: bool,
    parent: String,
    child: String,
    xyz: [f64; 3],
    rpy: [f64; 3],
    axis: [f64; 3],
    lower: f64,
    upper: f64,
}

/// Value of `attr="..."` inside `tag`, if present.
fn attr<'a>(tag: &'a str, attr: &str) -> Option<&'a str> {
    let key = format!("{attr}=\"");
    let start = tag.find(&key)? + key.len();
    let len = tag[start..].find('"')?;
    Some(&tag[start..start + len])
}

/// The first `<elem .../>` tag inside `body`.
fn element<'a>(body: &'a str, elem: &str) -> Option<&'a str> {
    let start = body.find(&format!("<{elem} "))?;
    let len = body[start..].find('>')?;
    Some(&body[start..start + len + 1])
}

fn triple(s: Option<&str>, default: [f64; 3]) -> [f64; 3] {
    let Some(s) = s else { return default };
    let v: Vec<f64> = s
        .split_whitespace()
        .map(|x| x.parse().expect("number in URDF"))
        .collect();
    [v[0], v[1], v[2]]
}

/// A deliberately small scan of the URDF's `<joint>` elements. The
/// validators parse the same text with a real XML parser and cross-check.
fn urdf_joints(urdf: &str) -> Vec<UrdfJoint> {
    let mut out = Vec::new();
    let mut rest = urdf;
    while let Some(start) = rest.find("<joint ") {
        let end = start + rest[start..].find("</joint>").expect("joint element closed");
        let body = &rest[start..end];
        let head = &body[..body.find('>').unwrap()];
        let origin = element(body, "origin").unwrap_or("");
        let limit = element(body, "limit").unwrap_or("");
        out.push(UrdfJoint {
            name: attr(head, "name").expect("joint name").to_string(),
            fixed: attr(head, "type") == Some("fixed"),
            parent: attr(element(body, "parent").expect("parent"), "link")
                .unwrap()
                .to_string(),
            child: attr(element(body, "child").expect("child"), "link")
                .unwrap()
                .to_string(),
            xyz: triple(attr(origin, "xyz"), [0.0; 3]),
            rpy: triple(attr(origin, "rpy"), [0.0; 3]),
            axis: triple(element(body, "axis").and_then(|a| attr(a, "xyz")), [1.0, 0.0, 0.0]),
            lower: attr(limit, "lower").map_or(0.0, |v| v.parse().unwrap()),
            upper: attr(limit, "upper").map_or(0.0, |v| v.parse().unwrap()),
        });
        rest = &rest[end..];
    }
    out
}

fn qmul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    let [ax, ay, az, aw] = a;
    let [bx, by, bz, bw] = b;
    [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
}

fn axis_angle(axis: [f64; 3], angle: f64) -> [f64; 4] {
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let s = (angle / 2.0).sin() / n;
    [axis[0] * s, axis[1] * s, axis[2] * s, (angle / 2.0).cos()]
}

/// URDF rpy (fixed axes X, then Y, then Z) as a quaternion.
fn rpy_quat([r, p, y]: [f64; 3]) -> [f64; 4] {
    qmul(
        axis_angle([0.0, 0.0, 1.0], y),
        qmul(axis_angle([0.0, 1.0, 0.0], p), axis_angle([1.0, 0.0, 0.0], r)),
    )
}

fn quat([x, y, z, w]: [f64; 4]) -> Quaternion {
    Quaternion { x, y, z, w }
}

fn tf(stamp: Time, parent: &str, child: &str, t: [f64; 3], q: [f64; 4]) -> TransformStamped {
    TransformStamped {
        header: Header::new(stamp, parent),
        child_frame_id: child.to_string(),
        transform: Transform {
            translation: Vector3 {
                x: t[0],
                y: t[1],
                z: t[2],
            },
            rotation: quat(q),
        },
    }
}

/// The bag and its sidecar, written together so they cannot disagree.
struct Recorder {
    bag: EpisodeBag,
    sidecar: BufWriter<File>,
    counts: BTreeMap<String, u64>,
}

impl Recorder {
    fn put<M: RosMessage>(&mut self, topic: &str, qos: OfferedQos, t: u64, msg: &M) {
        self.bag
            .write(topic, M::TYPE_NAME, qos, t, &to_cdr(msg))
            .expect("write to bag");
        let line = serde_json::json!({ "topic": topic, "type": M::TYPE_NAME, "log_time": t, "msg": msg });
        writeln!(self.sidecar, "{line}").expect("write sidecar");
        *self.counts.entry(topic.to_string()).or_default() += 1;
    }
}

fn main() {
    let mut out_dir = PathBuf::from("bags/sample");
    let mut steps: u64 = 300;
    let mut urdf_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../sim/urdf/nao.urdf");
    let mut name = "sample_episode".to_string();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--steps" => steps = args.next().and_then(|v| v.parse().ok()).expect("--steps N"),
            "--urdf" => urdf_path = args.next().expect("--urdf PATH").into(),
            "--name" => name = args.next().expect("--name NAME"),
            "-h" | "--help" => {
                eprintln!("usage: sample_episode [OUT_DIR] [--steps N] [--urdf PATH] [--name NAME]");
                return;
            }
            s if s.starts_with('-') => panic!("unknown option {s}"),
            _ => out_dir = a.into(),
        }
    }
    assert!(steps >= 2, "--steps must be at least 2");
    let urdf = std::fs::read_to_string(&urdf_path).unwrap_or_else(|e| panic!("{}: {e}", urdf_path.display()));
    let joints = urdf_joints(&urdf);
    let movable: Vec<&UrdfJoint> = joints.iter().filter(|j| !j.fixed).collect();
    let names: Vec<String> = movable.iter().map(|j| j.name.clone()).collect();
    assert_eq!(names.len(), 26, "NAO H25 has 26 joints");
    let legs = ["HipPitch", "KneePitch", "AnklePitch", "HipRoll", "AnkleRoll"];

    std::fs::create_dir_all(&out_dir).expect("create output dir");
    let bag_path = out_dir.join(format!("{name}.mcap"));
    let sidecar_path = out_dir.join(format!("{name}.jsonl"));
    let theta_start: Vec<f64> = (0..9).map(|i| 0.5 - 0.1 * i as f64).collect();
    let metadata = BTreeMap::from([
        ("run_id".to_string(), RUN_ID.to_string()),
        ("episode".to_string(), EPISODE.to_string()),
        ("attempt".to_string(), ATTEMPT.to_string()),
        ("seed".to_string(), SEED.to_string()),
        ("slope".to_string(), SLOPE.to_string()),
        ("friction".to_string(), "1".to_string()),
        ("theta_start".to_string(), serde_json::to_string(&theta_start).unwrap()),
        (
            "software_version".to_string(),
            concat!("toddler ", env!("CARGO_PKG_VERSION"), " (sample_episode)").to_string(),
        ),
    ]);
    let mut rec = Recorder {
        bag: EpisodeBag::create(&bag_path, &metadata).expect("create bag"),
        sidecar: BufWriter::new(File::create(&sidecar_path).expect("create sidecar")),
        counts: BTreeMap::new(),
    };

    // Start of the episode: latched topics first, so each file opens on its own.
    let stamp0 = Time::from_nanos(T0_NS);
    rec.put(
        "/robot_description",
        OfferedQos::LATCHED,
        T0_NS,
        &StringMsg { data: urdf.clone() },
    );
    // As nao_sim: the fixed joints, then world → ground (about y by −slope).
    let statics: Vec<TransformStamped> = joints
        .iter()
        .filter(|j| j.fixed)
        .map(|j| tf(stamp0, &j.parent, &j.child, j.xyz, rpy_quat(j.rpy)))
        .chain([tf(
            stamp0,
            "world",
            "ground",
            [0.0; 3],
            axis_angle([0.0, 1.0, 0.0], -SLOPE),
        )])
        .collect();
    rec.put(
        "/tf_static",
        OfferedQos::LATCHED,
        T0_NS,
        &TFMessage { transforms: statics },
    );
    let max_steps = steps as u32;
    rec.put(
        "/episode",
        OfferedQos::EVENT,
        T0_NS,
        &EpisodeEvent {
            header: Header::new(stamp0, ""),
            run_id: RUN_ID.into(),
            episode: EPISODE,
            attempt: ATTEMPT,
            seed: SEED,
            phase: EpisodeEvent::PHASE_START,
            slope: SLOPE,
            friction: 1.0,
            max_steps,
            end_reason: String::new(),
            steps: 0,
        },
    );

    let mut rewards = Vec::new();
    let (mut sum_acc, mut sum_h, mut sum_d, mut discounted) = (0.0, 0.0, 0.0, 0.0);
    let mut distance = 0.0;
    let mut last_t = T0_NS;
    for k in 0..steps {
        let t_ns = T0_NS + k * DT_NS;
        last_t = t_ns;
        let stamp = Time::from_nanos(t_ns);
        let t = k as f64 * DT_NS as f64 * 1e-9;
        let w = 2.0 * std::f64::consts::PI * 1.2; // gait frequency, rad/s
        let phase = w * t;

        let q: Vec<f64> = movable
            .iter()
            .enumerate()
            .map(|(i, j)| {
                let mid = 0.5 * (j.lower + j.upper);
                let amp = 0.15 * (j.upper - j.lower).min(1.0);
                mid + amp * (phase + 0.37 * i as f64).sin()
            })
            .collect();
        let qd: Vec<f64> = movable
            .iter()
            .enumerate()
            .map(|(i, j)| 0.15 * (j.upper - j.lower).min(1.0) * w * (phase + 0.37 * i as f64).cos())
            .collect();
        let effort: Vec<f64> = qd.iter().map(|v| -0.05 * v).collect();

        rec.put("/clock", OfferedQos::CLOCK, t_ns, &Clock { clock: stamp });
        rec.put(
            "/joint_states",
            OfferedQos::SENSOR,
            t_ns,
            &JointState {
                header: Header::new(stamp, ""),
                name: names.clone(),
                position: q.clone(),
                velocity: qd.clone(),
                effort,
            },
        );

        let acc = Vector3 {
            x: 0.6 * (2.0 * phase).sin(),
            y: 0.9 * phase.cos(),
            z: 9.81 + 0.3 * (2.0 * phase).cos(),
        };
        let roll = 0.03 * phase.sin();
        let pitch = 0.05 + 0.02 * (2.0 * phase).sin();
        let orientation = rpy_quat([roll, pitch, 0.01 * t]);
        rec.put(
            "/imu",
            OfferedQos::SENSOR,
            t_ns,
            &Imu {
                header: Header::new(stamp, "ImuTorsoAccelerometer_frame"),
                orientation: quat(orientation),
                orientation_covariance: [1e-4, 0.0, 0.0, 0.0, 1e-4, 0.0, 0.0, 0.0, 1e-4],
                angular_velocity: Vector3 {
                    x: 0.03 * w * phase.cos(),
                    y: 0.04 * w * (2.0 * phase).cos(),
                    z: 0.01,
                },
                angular_velocity_covariance: [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                linear_acceleration: acc.clone(),
                linear_acceleration_covariance: [0.01, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.01],
            },
        );

        let left = 25.0 * (1.0 + phase.sin()).max(0.0);
        let right = 25.0 * (1.0 - phase.sin()).max(0.0);
        let split = |total: f64, s: f64| {
            [
                0.3 * total * (1.0 + s),
                0.2 * total,
                0.3 * total * (1.0 - s),
                0.2 * total,
            ]
        };
        rec.put(
            "/foot_pressure",
            OfferedQos::SENSOR,
            t_ns,
            &FootPressure {
                header: Header::new(stamp, ""),
                left_fsr: split(left, 0.2 * phase.cos()),
                right_fsr: split(right, -0.2 * phase.cos()),
                left_total: left,
                right_total: right,
                left_contact: left > 5.0,
                right_contact: right > 5.0,
                left_cop_x: if left > 5.0 { 0.01 * phase.cos() } else { 0.0 },
                left_cop_y: if left > 5.0 { 0.004 } else { 0.0 },
                right_cop_x: if right > 5.0 { -0.01 * phase.cos() } else { 0.0 },
                right_cop_y: if right > 5.0 { -0.004 } else { 0.0 },
            },
        );

        // Torso walks forward along the slope at ~5 cm/s with a little sway.
        distance = 0.05 * t + 0.002 * phase.sin();
        let base = [
            distance * SLOPE.cos(),
            0.01 * phase.sin(),
            0.333 + distance * SLOPE.sin() + 0.003 * (2.0 * phase).cos(),
        ];
        let com_height = 0.26 + 0.003 * (2.0 * phase).cos();
        rec.put(
            "/ground_truth",
            OfferedQos::SENSOR,
            t_ns,
            &GroundTruth {
                header: Header::new(stamp, "world"),
                torso_pose: Pose {
                    position: Point {
                        x: base[0],
                        y: base[1],
                        z: base[2],
                    },
                    orientation: quat(orientation),
                },
                com: Point {
                    x: base[0] + 0.005,
                    y: base[1],
                    z: base[2] - 0.07,
                },
                com_height,
                distance,
                tilt: (roll * roll + pitch * pitch).sqrt(),
                yaw: 0.01 * t,
                slope: SLOPE,
            },
        );

        let mut transforms = vec![tf(stamp, "world", "base_link", base, orientation)];
        for (j, qj) in movable.iter().zip(&q) {
            transforms.push(tf(
                stamp,
                &j.parent,
                &j.child,
                j.xyz,
                qmul(rpy_quat(j.rpy), axis_angle(j.axis, *qj)),
            ));
        }
        rec.put("/tf", OfferedQos::SENSOR, t_ns, &TFMessage { transforms });

        // Commands aim a little ahead of the measured positions (legs only).
        let cmd_names: Vec<String> = ["L", "R"]
            .iter()
            .flat_map(|s| legs.iter().map(move |l| format!("{s}{l}")))
            .collect();
        let cmd_pos: Vec<f64> = cmd_names
            .iter()
            .map(|n| {
                let i = names.iter().position(|x| x == n).expect("leg joint in URDF");
                q[i] + 0.01 * qd[i]
            })
            .collect();
        rec.put(
            "/joint_commands",
            OfferedQos::COMMAND,
            t_ns,
            &JointState {
                header: Header::new(stamp, ""),
                name: cmd_names,
                position: cmd_pos,
                velocity: vec![],
                effort: vec![],
            },
        );

        let acc_x = acc.x * 70.0 / 9.8;
        let acc_y = acc.y * 70.0 / 9.8;
        let r_height = com_height / 0.26 - 1.0;
        let r_acc = -(acc_x.abs() / 25.0 + acc_y.abs() / 50.0) * 0.1;
        let r_distance = 0.05 * DT_NS as f64 * 1e-9 * 10.0;
        let r = r_height + r_acc + r_distance;
        rewards.push(r);
        sum_acc += r_acc;
        sum_h += r_height;
        sum_d += r_distance;
        discounted += 0.99f64.powi(k as i32) * r;
        rec.put(
            "/reward",
            OfferedQos::SENSOR,
            t_ns,
            &StepReward {
                header: Header::new(stamp, ""),
                episode: EPISODE,
                step: k as u32,
                r_height,
                r_acc,
                r_distance,
                r,
                acc_x,
                acc_y,
                fell: false,
                fall_reason: String::new(),
            },
        );

        let z = [
            phase.cos(),
            -phase.cos(),
            (phase + std::f64::consts::PI).cos(),
            -(phase + std::f64::consts::PI).cos(),
        ];
        let s = [phase.sin(), -phase.sin(), -phase.sin(), phase.sin()];
        let arr12 = |scale: f64, off: f64| -> [f64; 12] {
            std::array::from_fn(|i| scale * (phase + off + 0.5 * i as f64).sin())
        };
        let offsets: [f64; 10] = std::array::from_fn(|i| 0.05 * (phase + 0.6 * i as f64).sin());
        rec.put(
            "/cpg_state",
            OfferedQos::SENSOR,
            t_ns,
            &CpgState {
                header: Header::new(stamp, ""),
                episode: EPISODE,
                step: k as u32,
                z,
                s,
                y: arr12(1.0, 0.0),
                tau: arr12(0.5, 0.1),
                x: arr12(0.2, 0.2),
                u: arr12(0.3, 0.3),
                u_posture: [0.02, -0.015],
                offsets,
            },
        );

        rec.put(
            "/sim_status",
            OfferedQos::SENSOR,
            t_ns,
            &SimStatus {
                header: Header::new(stamp, ""),
                physics_steps: (k + 1) * 10,
                commands_applied: k + 1,
                rejected_non_finite: 0,
                rejected_unknown_joint: 0,
                rejected_length_mismatch: 0,
                rejected_duplicate_joint: 0,
                rejected_out_of_range: k / 7,
            },
        );
    }

    // End of the episode (time limit), one step after the last sample.
    let t_end = last_t + DT_NS;
    let stamp_end = Time::from_nanos(t_end);
    let n = steps as f64;
    let ar = rewards.iter().sum::<f64>() / n;
    rec.put(
        "/episode",
        OfferedQos::EVENT,
        t_end,
        &EpisodeEvent {
            header: Header::new(stamp_end, ""),
            run_id: RUN_ID.into(),
            episode: EPISODE,
            attempt: ATTEMPT,
            seed: SEED,
            phase: EpisodeEvent::PHASE_END,
            slope: SLOPE,
            friction: 1.0,
            max_steps,
            end_reason: "time_limit".into(),
            steps: steps as u32,
        },
    );
    rec.put(
        "/episode_summary",
        OfferedQos::EVENT,
        t_end,
        &EpisodeSummary {
            header: Header::new(stamp_end, ""),
            episode: EPISODE,
            attempt: ATTEMPT,
            steps: steps as u32,
            ar,
            discounted_return: discounted,
            mean_stability: sum_acc / n,
            mean_r_height: sum_h / n,
            mean_r_distance: sum_d / n,
            distance,
            fell: false,
            fall_reason: String::new(),
            rewards,
        },
    );
    let w: Vec<f64> = (0..9).map(|i| 0.01 * (i as f64 - 4.0)).collect();
    let delta: Vec<f64> = w.iter().map(|x| 0.5 * x).collect();
    let theta: Vec<f64> = theta_start.iter().zip(&delta).map(|(a, b)| a + b).collect();
    rec.put(
        "/policy",
        OfferedQos::EVENT,
        t_end,
        &PolicyUpdate {
            header: Header::new(stamp_end, ""),
            episode: EPISODE,
            theta,
            w,
            delta,
            ar,
            gar: ar - 0.01,
            accepted: true,
            reason: "accepted".into(),
            fisher_rank: 9,
            fisher_condition: 123.456,
            updates: 3,
            consecutive_failures: 0,
            converged: false,
            episode_cap_reached: false,
        },
    );

    let Recorder {
        bag,
        mut sidecar,
        counts,
    } = rec;
    sidecar.flush().expect("flush sidecar");
    let total: u64 = counts.values().sum();
    let end = BTreeMap::from([
        ("complete".to_string(), "true".to_string()),
        ("steps".to_string(), steps.to_string()),
        ("end_reason".to_string(), "time_limit".to_string()),
        ("ar".to_string(), ar.to_string()),
    ]);
    let path = bag.finish(&end).expect("finish bag");
    let expect: Vec<String> = counts.iter().map(|(t, c)| format!("{t}={c}")).collect();
    println!("{}", path.display());
    println!("{}", sidecar_path.display());
    println!("messages={total}");
    println!("expect={}", expect.join(","));
}
