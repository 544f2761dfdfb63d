//! Checkpoints: kill-and-resume is bit for bit; a corrupt or mismatched checkpoint is
//! a clear error, never a silent restart.

mod common;

use std::fs;
use std::path::Path;

use common::{ToyRobot, run};
use toddler_learner::checkpoint::{FILE_NAME, path};
use toddler_learner::{CheckpointError, Learner, LearnerConfig};

const N: u32 = 24;
const STEPS: usize = 40;
const SEED: u64 = 9;

fn cfg() -> LearnerConfig {
    LearnerConfig::default()
}

#[test]
fn kill_and_resume_equals_running_straight() {
    let mut robot = ToyRobot::new(1.0);
    let mut straight = Learner::new(cfg(), SEED).unwrap();
    let all = run(&mut straight, &mut robot, 0, N, STEPS);
    assert!(
        all.iter().filter(|d| d.accepted).count() >= 2,
        "updates happen in the test run"
    );

    let dir = tempfile::tempdir().unwrap();
    let mut first = Learner::new(cfg(), SEED).unwrap();
    let mut decisions = vec![];
    for i in 0..N / 2 {
        decisions.extend(run(&mut first, &mut robot, i, 1, STEPS));
        first.save(dir.path()).unwrap();
    }
    // Killed in the middle of the next episode: that episode is lost.
    first.begin_episode(N / 2);
    for _ in 0..STEPS / 2 {
        let (cmd, _) = first.on_sensors(&robot.sensors());
        first.on_reward(robot.step(&cmd));
    }
    drop(first);

    let mut resumed = Learner::resume(dir.path(), &cfg()).unwrap().expect("a checkpoint");
    assert_eq!(resumed.seed(), SEED);
    decisions.extend(run(&mut resumed, &mut robot, N / 2, N / 2, STEPS));

    assert_eq!(decisions, all);
    assert_eq!(resumed.theta().map(f64::to_bits), straight.theta().map(f64::to_bits));
    assert_eq!(resumed.statistics(), straight.statistics());
    // The whole state, RNG included: the two checkpoints are the same bytes.
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    straight.save(a.path()).unwrap();
    resumed.save(b.path()).unwrap();
    assert_eq!(fs::read(path(a.path())).unwrap(), fs::read(path(b.path())).unwrap());
}

#[test]
fn an_aborted_attempt_leaves_no_trace() {
    let mut robot = ToyRobot::new(1.0);
    let mut straight = Learner::new(cfg(), SEED).unwrap();
    let all = run(&mut straight, &mut robot, 0, N, STEPS);

    let mut retried = Learner::new(cfg(), SEED).unwrap();
    let mut decisions = run(&mut retried, &mut robot, 0, N / 2, STEPS);
    // Episode N/2 is aborted half-way (the simulator died) and run again.
    retried.begin_episode(N / 2);
    robot.reset();
    for _ in 0..STEPS / 2 {
        let (cmd, _) = retried.on_sensors(&robot.sensors());
        retried.on_reward(robot.step(&cmd));
    }
    retried.abort_episode();
    decisions.extend(run(&mut retried, &mut robot, N / 2, N / 2, STEPS));

    assert_eq!(decisions, all, "the same decisions, episode by episode");
    assert_eq!(retried.theta().map(f64::to_bits), straight.theta().map(f64::to_bits));
    assert_eq!(retried.statistics(), straight.statistics());
}

#[test]
fn no_checkpoint_means_a_fresh_start() {
    let dir = tempfile::tempdir().unwrap();
    assert!(Learner::resume(dir.path(), &cfg()).unwrap().is_none());
}

fn saved() -> (tempfile::TempDir, Vec<u8>) {
    let dir = tempfile::tempdir().unwrap();
    let mut l = Learner::new(cfg(), SEED).unwrap();
    run(&mut l, &mut ToyRobot::new(1.0), 0, 3, STEPS);
    l.save(dir.path()).unwrap();
    let bytes = fs::read(path(dir.path())).unwrap();
    assert!(
        !dir.path().join(format!("{FILE_NAME}.tmp")).exists(),
        "temporary file renamed away"
    );
    (dir, bytes)
}

fn resume_error(dir: &Path, cfg: &LearnerConfig) -> String {
    let e = Learner::resume(dir, cfg).err().expect("an error, not a fresh start");
    let msg = e.to_string();
    assert!(
        msg.contains(&path(dir).display().to_string()),
        "message names the file: {msg}"
    );
    msg
}

#[test]
fn truncated_checkpoint_is_an_error() {
    let (dir, bytes) = saved();
    fs::write(path(dir.path()), &bytes[..bytes.len() / 2]).unwrap();
    let msg = resume_error(dir.path(), &cfg());
    assert!(msg.contains("checksum mismatch"), "{msg}");
    fs::write(path(dir.path()), b"").unwrap();
    assert!(resume_error(dir.path(), &cfg()).contains("no header line"));
}

#[test]
fn modified_checkpoint_is_an_error() {
    let (dir, mut bytes) = saved();
    let i = bytes.len() - 10;
    bytes[i] = if bytes[i] == b'1' { b'2' } else { b'1' };
    fs::write(path(dir.path()), &bytes).unwrap();
    let msg = resume_error(dir.path(), &cfg());
    assert!(
        msg.contains("corrupt checkpoint") && msg.contains("checksum mismatch"),
        "{msg}"
    );
}

#[test]
fn garbage_is_not_a_checkpoint() {
    let (dir, _) = saved();
    fs::write(path(dir.path()), b"hello\nworld").unwrap();
    assert!(resume_error(dir.path(), &cfg()).contains("not a checkpoint header"));
}

#[test]
fn other_version_is_an_error() {
    let (dir, bytes) = saved();
    let text = String::from_utf8(bytes)
        .unwrap()
        .replacen("\"version\":1", "\"version\":99", 1);
    fs::write(path(dir.path()), text).unwrap();
    let msg = resume_error(dir.path(), &cfg());
    assert!(msg.contains("version 99"), "{msg}");
    assert!(matches!(
        Learner::resume(dir.path(), &cfg()),
        Err(CheckpointError::Version { found: 99, .. })
    ));
}

#[test]
fn different_configuration_is_an_error() {
    let (dir, _) = saved();
    let mut other = cfg();
    other.cpg.output_strength = 0.4;
    let msg = resume_error(dir.path(), &other);
    assert!(msg.contains("cpg.output_strength: checkpoint 0.3, given 0.4"), "{msg}");
}

#[test]
fn unreadable_checkpoint_is_an_error() {
    let (dir, _) = saved();
    fs::remove_file(path(dir.path())).unwrap();
    fs::create_dir(path(dir.path())).unwrap();
    let msg = resume_error(dir.path(), &cfg());
    assert!(msg.contains("cannot read checkpoint"), "{msg}");
}
