//! Writes deliberately faulty bags, the negative controls of
//! `tests/bags/selftest.sh`: each has one fault a validator must catch.
//!
//! ```text
//! cargo run -p toddler_bag --example negative_bags -- OUT_DIR [--urdf PATH]
//! ```
//!
//! - `empty_first_chunk.mcap`: metadata written between the channel and the
//!   first message (mcap-rust closes the chunk), so the first chunk holds no
//!   message and its index says 0..0: Lichtblick/Foxglove then play from 1970.
//!   Written with the `mcap` crate directly, since `EpisodeBag` prevents it.
//! - `wrong_type_hash.mcap`: the same /clock channel without that fault, but
//!   its `topic_type_hash` is `std_msgs/msg/Header`'s.
//! - `trailing_bytes.mcap`: one StepReward payload with 8 bytes too many.
//! - `stamp_mismatch.mcap`: one JointState whose header stamp is 1 ns off its log time.
//! - `missing_tf_joint.mcap`: the URDF, but /tf lacks the `LHand` joint.
//! - `mesh_urdf.mcap`: a URDF link drawn with a `<mesh>`.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use toddler_bag::{EpisodeBag, OfferedQos};
use toddler_msgs::RosMessage;
use toddler_msgs::StepReward;
use toddler_msgs::cdr::to_cdr;
use toddler_msgs::ros::{
    Clock, Header, JointState, Quaternion, StringMsg, TFMessage, Time, Transform, TransformStamped, Vector3,
};

const T0: u64 = 1_767_225_600_000_000_000;
const DT: u64 = 10_000_000;

fn meta() -> BTreeMap<String, String> {
    BTreeMap::from([("episode".to_string(), "0".to_string())])
}

/// A /clock bag written with the `mcap` crate directly; `empty_chunk` puts
/// the `episode` metadata record between the channel and the first message,
/// and the channel's `topic_type_hash` is that of `hash_of`.
fn clock_bag(path: &Path, empty_chunk: bool, hash_of: &str) {
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(Some(mcap::Compression::Zstd))
        .create(BufWriter::new(File::create(path).unwrap()))
        .unwrap();
    let episode = mcap::records::Metadata {
        name: "episode".into(),
        metadata: meta(),
    };
    if !empty_chunk {
        // Before any other record: a metadata record closes the open chunk.
        w.write_metadata(&episode).unwrap();
    }
    let text = toddler_msgs::definition::schema_text(Clock::TYPE_NAME).unwrap();
    let sid = w.add_schema(Clock::TYPE_NAME, "ros2msg", text.as_bytes()).unwrap();
    let md = BTreeMap::from([
        ("offered_qos_profiles".to_string(), OfferedQos::SENSOR.to_yaml()),
        (
            "topic_type_hash".to_string(),
            toddler_msgs::type_hash::rihs01(hash_of).unwrap(),
        ),
    ]);
    let ch = w.add_channel(sid, "/clock", "cdr", &md).unwrap();
    if empty_chunk {
        // A metadata record after the channel and before any message.
        w.write_metadata(&episode).unwrap();
    }
    for k in 0..100u64 {
        let t = T0 + k * DT;
        let header = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: k as u32,
            log_time: t,
            publish_time: t,
        };
        w.write_to_known_channel(
            &header,
            &to_cdr(&Clock {
                clock: Time::from_nanos(t),
            }),
        )
        .unwrap();
    }
    w.write_metadata(&mcap::records::Metadata {
        name: "episode_end".into(),
        metadata: meta(),
    })
    .unwrap();
    w.finish().unwrap();
}

fn reward(k: u64) -> StepReward {
    StepReward {
        header: Header::new(Time::from_nanos(T0 + k * DT), ""),
        step: k as u32,
        r: 0.1 * k as f64,
        ..Default::default()
    }
}

fn trailing_bytes(path: &Path) {
    let mut bag = EpisodeBag::create(path, &meta()).unwrap();
    for k in 0..50u64 {
        let mut cdr = to_cdr(&reward(k));
        if k == 20 {
            cdr.extend_from_slice(&[0; 8]); // the fault
        }
        bag.write("/reward", StepReward::TYPE_NAME, OfferedQos::SENSOR, T0 + k * DT, &cdr)
            .unwrap();
    }
    bag.finish(&meta()).unwrap();
}

fn stamp_mismatch(path: &Path) {
    let mut bag = EpisodeBag::create(path, &meta()).unwrap();
    for k in 0..50u64 {
        let t = T0 + k * DT;
        let stamp = if k == 30 { t + 1 } else { t }; // the fault
        let js = JointState {
            header: Header::new(Time::from_nanos(stamp), ""),
            name: vec!["HeadYaw".into()],
            position: vec![0.01 * k as f64],
            ..Default::default()
        };
        bag.write(
            "/joint_states",
            JointState::TYPE_NAME,
            OfferedQos::SENSOR,
            t,
            &to_cdr(&js),
        )
        .unwrap();
    }
    bag.finish(&meta()).unwrap();
}

/// (parent, child, xyz) of every joint (all rpy 0 in our URDF), skipping `skip`.
fn joints(urdf: &str, skip: &str) -> Vec<(String, String, [f64; 3])> {
    let mut out = Vec::new();
    for part in urdf.split("<joint ").skip(1) {
        let body = &part[..part.find("</joint>").unwrap()];
        let get = |tag: &str, attr: &str| -> Option<String> {
            let s = body.find(&format!("<{tag} "))?;
            let key = format!("{attr}=\"");
            let a = s + body[s..].find(&key)? + key.len();
            Some(body[a..a + body[a..].find('"')?].to_string())
        };
        let name = &body[body.find("name=\"").unwrap() + 6..];
        let name = &name[..name.find('"').unwrap()];
        if name == skip {
            continue;
        }
        let xyz: Vec<f64> = get("origin", "xyz")
            .unwrap_or("0 0 0".into())
            .split_whitespace()
            .map(|v| v.parse().unwrap())
            .collect();
        out.push((
            get("parent", "link").unwrap(),
            get("child", "link").unwrap(),
            [xyz[0], xyz[1], xyz[2]],
        ));
    }
    out
}

fn robot_bag(path: &Path, urdf: &str, skip_joint: &str) {
    let mut bag = EpisodeBag::create(path, &meta()).unwrap();
    bag.write(
        "/robot_description",
        StringMsg::TYPE_NAME,
        OfferedQos::LATCHED,
        T0,
        &to_cdr(&StringMsg { data: urdf.into() }),
    )
    .unwrap();
    for k in 0..20u64 {
        let t = T0 + k * DT;
        let stamp = Time::from_nanos(t);
        let mk = |p: &str, c: &str, xyz: [f64; 3]| TransformStamped {
            header: Header::new(stamp, p),
            child_frame_id: c.into(),
            transform: Transform {
                translation: Vector3 {
                    x: xyz[0],
                    y: xyz[1],
                    z: xyz[2],
                },
                rotation: Quaternion::identity(),
            },
        };
        let mut transforms = vec![mk("world", "base_link", [0.0, 0.0, 0.33])];
        transforms.extend(joints(urdf, skip_joint).iter().map(|(p, c, xyz)| mk(p, c, *xyz)));
        bag.write(
            "/tf",
            TFMessage::TYPE_NAME,
            OfferedQos::SENSOR,
            t,
            &to_cdr(&TFMessage { transforms }),
        )
        .unwrap();
    }
    bag.finish(&meta()).unwrap();
}

fn main() {
    let mut args = std::env::args().skip(1);
    let mut out: Option<PathBuf> = None;
    let mut urdf_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../sim/urdf/nao.urdf");
    while let Some(a) = args.next() {
        match a.as_str() {
            "--urdf" => urdf_path = args.next().expect("--urdf PATH").into(),
            _ => out = Some(a.into()),
        }
    }
    let out = out.expect("usage: negative_bags OUT_DIR [--urdf PATH]");
    std::fs::create_dir_all(&out).unwrap();
    let urdf = std::fs::read_to_string(&urdf_path).unwrap();
    clock_bag(&out.join("empty_first_chunk.mcap"), true, Clock::TYPE_NAME);
    clock_bag(&out.join("wrong_type_hash.mcap"), false, Header::TYPE_NAME);
    trailing_bytes(&out.join("trailing_bytes.mcap"));
    stamp_mismatch(&out.join("stamp_mismatch.mcap"));
    robot_bag(&out.join("missing_tf_joint.mcap"), &urdf, "LHand");
    let first_box = urdf.find("<box ").expect("a box in the URDF");
    let end = first_box + urdf[first_box..].find("/>").unwrap() + 2;
    let mesh = format!(
        "{}<mesh filename=\"package://nao/meshes/torso.dae\"/>{}",
        &urdf[..first_box],
        &urdf[end..]
    );
    robot_bag(&out.join("mesh_urdf.mcap"), &mesh, "");
    for f in [
        "empty_first_chunk",
        "wrong_type_hash",
        "trailing_bytes",
        "stamp_mismatch",
        "missing_tf_joint",
        "mesh_urdf",
    ] {
        println!("{}", out.join(format!("{f}.mcap")).display());
    }
}
