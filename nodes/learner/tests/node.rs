//! The real `learner` binary over DDS, with a fake simulator + supervisor +
//! stability indicator in the test process (kit publishers and subscriptions,
//! loopback only).
//!
//! Isolation: each test runs on ROS_DOMAIN_ID 100..=189 (from the process id and
//! a per-test index) *and* in its own namespace `/learner_test_<pid>_<index>`,
//! so a clash of domain ids with another test still cannot mix their topics.
//! Every child process is killed when its guard drops, whether the test passes
//! or fails. Waits are bounded only to turn a hang into a failure (no timing is
//! asserted).

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use ros2_client::{Publisher, Subscription};
use toddler_kit::args::{NodeRule, RosArgs};
use toddler_kit::context::{ContextConfig, DiscoveryRange};
use toddler_kit::shutdown::Shutdown;
use toddler_kit::{Kit, qos};
use toddler_learner::JOINT_NAMES;
use toddler_learner::checkpoint;
use toddler_msgs::cdr::to_cdr;
use toddler_msgs::ros::{Header, Imu, JointState, Quaternion, Time};
use toddler_msgs::{CpgState, EpisodeEvent, EpisodeSummary, FootPressure, PolicyUpdate};

const LEARNER: &str = env!("CARGO_BIN_EXE_learner");
/// Bound on any single wait (discovery included); only a hang reaches it.
const PATIENCE: Duration = Duration::from_secs(60);
const RESEND: Duration = Duration::from_millis(250);
const MS10: u64 = 10_000_000;
/// The episode length the START announces (`max_steps`), longer than the 20
/// steps run: the default `ar_horizon` (planned) averages over it.
const PLANNED: u32 = 50;

/// In 100..=189: the kit's tests use 10..=99, the interop test 190..=196,
/// the end-to-end tests 197..=232.
fn domain(index: u32) -> u16 {
    (100 + (std::process::id().wrapping_mul(7).wrapping_add(index * 31)) % 90) as u16
}

fn namespace(index: u32) -> String {
    format!("/learner_test_{}_{index}", std::process::id())
}

/// The learner process, killed on drop; its stderr goes to a file.
struct Learner {
    child: Option<Child>,
    log: PathBuf,
}

impl Learner {
    fn spawn(run_dir: &Path, index: u32, extra: &[&str], log: &Path) -> Learner {
        let ns = format!("__ns:={}", namespace(index));
        let dir = format!("run_dir:={}", run_dir.display());
        let mut args = vec!["--ros-args", "-r", &ns, "-p", &dir, "-p", "seed:=5"];
        args.extend(extra.iter().copied());
        let child = Command::new(LEARNER)
            .args(&args)
            .env("ROS_DOMAIN_ID", domain(index).to_string())
            .env_remove("ROS_AUTOMATIC_DISCOVERY_RANGE")
            .env_remove("RUST_LOG")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(File::create(log).unwrap())
            .spawn()
            .unwrap_or_else(|e| panic!("spawn {LEARNER}: {e}"));
        Learner {
            child: Some(child),
            log: log.to_path_buf(),
        }
    }

    fn stderr(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// Waits for the process to exit on its own (bounded by PATIENCE).
    fn wait(&mut self) -> ExitStatus {
        let child = self.child.as_mut().expect("running");
        let since = Instant::now();
        loop {
            if let Some(status) = child.try_wait().unwrap() {
                self.child = None;
                return status;
            }
            assert!(
                since.elapsed() < PATIENCE,
                "learner did not exit; stderr:\n{}",
                self.stderr()
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// SIGTERM, as a launch script's Ctrl-C handler sends it, then the exit status.
    fn terminate(&mut self) -> ExitStatus {
        let pid = self.child.as_ref().expect("running").id();
        Command::new("kill").args(["-TERM", &pid.to_string()]).status().unwrap();
        self.wait()
    }
}

impl Drop for Learner {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// The learner's peers: simulator, stability indicator and supervisor.
struct Peers {
    joints: Publisher<JointState>,
    imu: Publisher<Imu>,
    feet: Publisher<FootPressure>,
    summaries: Publisher<EpisodeSummary>,
    events: Publisher<EpisodeEvent>,
    commands: Subscription<JointState>,
    cpg: Subscription<CpgState>,
    policy: Subscription<PolicyUpdate>,
    // Last: fields drop in order, and the node must outlive its readers and writers.
    _kit: Kit,
}

impl Peers {
    fn new(index: u32) -> Peers {
        let args = RosArgs {
            namespace_rules: vec![NodeRule {
                node: None,
                value: namespace(index),
            }],
            ..Default::default()
        };
        let config = ContextConfig {
            domain_id: domain(index),
            range: DiscoveryRange::Localhost,
        };
        let mut kit = Kit::new("fake_peers", vec![], args, config, Shutdown::manual()).unwrap();
        Peers {
            joints: kit.publisher("joint_states", qos::sensor()).unwrap(),
            imu: kit.publisher("imu", qos::sensor()).unwrap(),
            feet: kit.publisher("foot_pressure", qos::sensor()).unwrap(),
            summaries: kit.publisher("episode_summary", qos::event()).unwrap(),
            events: kit.publisher("episode", qos::event()).unwrap(),
            commands: kit.subscription("joint_commands", qos::command()).unwrap(),
            cpg: kit.subscription("cpg_state", qos::sensor()).unwrap(),
            policy: kit.subscription("policy", qos::event()).unwrap(),
            _kit: kit,
        }
    }

    fn event(&self, phase: u8, episode: u32, steps: u32) {
        let stamp = Time::from_nanos(steps.saturating_sub(1) as u64 * MS10);
        let ev = EpisodeEvent {
            header: Header::new(stamp, ""),
            run_id: "test".into(),
            episode,
            phase,
            max_steps: PLANNED,
            steps,
            end_reason: if phase == EpisodeEvent::PHASE_END {
                "time_limit".into()
            } else {
                String::new()
            },
            ..Default::default()
        };
        self.events.publish(ev).unwrap();
    }

    /// Sample k: stand posture with a small sway, a slight forward lean, both feet down.
    fn sample(&self, k: u64) {
        let stamp = Time::from_nanos(k * MS10);
        let sway = 0.02 * (k as f64 * 0.3).sin();
        let stand = [0.0, 0.0, -0.45, 0.70, -0.35, 0.0];
        let position = (0..12)
            .map(|i| stand[i % 6] + if i % 6 == 2 { sway } else { 0.0 })
            .collect();
        let name = JOINT_NAMES.iter().map(|n| n.to_string()).collect();
        self.joints
            .publish(JointState {
                header: Header::new(stamp, ""),
                name,
                position,
                ..Default::default()
            })
            .unwrap();
        let (s, c) = (0.01f64).sin_cos();
        let orientation = Quaternion {
            x: 0.0,
            y: s,
            z: 0.0,
            w: c,
        };
        self.imu
            .publish(Imu {
                header: Header::new(stamp, "torso"),
                orientation,
                ..Default::default()
            })
            .unwrap();
        let feet = FootPressure {
            header: Header::new(stamp, ""),
            left_contact: true,
            right_contact: true,
            ..Default::default()
        };
        self.feet.publish(feet).unwrap();
    }

    /// The indicator's summary of an episode of `steps` steps: r = 0.4 + 0.01 k.
    fn summary(&self, episode: u32, steps: u32) {
        let s = EpisodeSummary {
            header: Header::new(Time::from_nanos(steps.saturating_sub(1) as u64 * MS10), ""),
            episode,
            steps,
            rewards: (0..steps).map(|k| 0.4 + 0.01 * k as f64).collect(),
            ..Default::default()
        };
        self.summaries.publish(s).unwrap();
    }

    /// Lockstep: (re-)sends sample k until a command *and* a CPG state stamped k
    /// have come back; returns the first command's positions and how many
    /// commands for k arrived.
    fn step(&self, k: u64, learner: &Learner, at_least: usize) -> (Vec<f64>, usize) {
        let stamp = Time::from_nanos(k * MS10);
        let (mut commands, mut cpg) = (Vec::new(), false);
        let since = Instant::now();
        let mut sent: Option<Instant> = None;
        while commands.len() < at_least || !cpg {
            if sent.is_none_or(|t| t.elapsed() > RESEND) {
                self.sample(k);
                sent = Some(Instant::now());
            }
            while let Some((c, _)) = self.commands.take().unwrap() {
                if c.header.stamp == stamp {
                    assert_eq!(c.name, JOINT_NAMES.map(String::from).to_vec());
                    commands.push(c.position);
                }
            }
            while let Some((s, _)) = self.cpg.take().unwrap() {
                if s.header.stamp == stamp {
                    assert_eq!((s.episode, s.step), (0, k as u32));
                    cpg = true;
                }
            }
            assert!(
                since.elapsed() < PATIENCE,
                "no answer to sample {k}; learner stderr:\n{}",
                learner.stderr()
            );
            std::thread::sleep(Duration::from_millis(2));
        }
        for c in &commands[1..] {
            assert_eq!(c, &commands[0], "a re-sent sample gets the cached command");
        }
        (commands[0].clone(), commands.len())
    }

    /// Waits for a `policy` of `episode`; `nudge` runs every second meanwhile.
    fn policy(&self, episode: u32, learner: &Learner, nudge: impl Fn()) -> PolicyUpdate {
        let since = Instant::now();
        let mut nudged = Instant::now();
        loop {
            while let Some((p, _)) = self.policy.take().unwrap() {
                if p.episode == episode {
                    return p;
                }
            }
            assert!(
                since.elapsed() < PATIENCE,
                "no policy for episode {episode}; learner stderr:\n{}",
                learner.stderr()
            );
            if nudged.elapsed() > Duration::from_secs(1) {
                nudge();
                nudged = Instant::now();
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

#[test]
fn one_episode_over_dds_then_restart_republishes_the_decision() {
    const STEPS: u32 = 20;
    let dir = tempfile::tempdir().unwrap();
    let run_dir = dir.path().join("run");
    let peers = Peers::new(0);
    // START first: it is transient local, the learner gets it whenever it joins.
    peers.event(EpisodeEvent::PHASE_START, 0, 0);
    let mut learner = Learner::spawn(&run_dir, 0, &[], &dir.path().join("learner1.log"));
    for k in 0..STEPS as u64 {
        let (first, _) = peers.step(k, &learner, 1);
        if k == 5 {
            // A re-send of a sample already answered: the cached command again.
            let (again, n) = peers.step(k, &learner, 2);
            assert_eq!((again, n >= 2), (first, true));
        }
    }
    peers.event(EpisodeEvent::PHASE_END, 0, STEPS);
    // A repeated summary must not count twice: AR averages over the planned
    // 50 steps (ar_horizon planned), so a doubled return would show in it.
    peers.summary(0, STEPS);
    peers.summary(0, STEPS);
    let p = peers.policy(0, &learner, || peers.summary(0, STEPS));
    assert_eq!(
        p.header.stamp,
        Time::from_nanos((STEPS as u64 - 1) * MS10),
        "stamp of the last sample"
    );
    assert_eq!(p.reason, "too_few_episodes");
    assert_eq!((p.theta.len(), p.w.len(), p.delta.len()), (9, 9, 9));
    assert_eq!(p.theta, vec![0.0, 0.0, 0.0, 0.0, 3.0, 3.0, 0.0, 0.0, 0.0]);
    let mean = (0..STEPS).map(|k| 0.4 + 0.01 * k as f64).sum::<f64>() / PLANNED as f64;
    assert!((p.ar - mean).abs() < 1e-12, "AR {} vs {mean}", p.ar);

    let status = learner.terminate();
    assert!(
        status.success(),
        "SIGTERM → exit 0, got {status:?}; stderr:\n{}",
        learner.stderr()
    );
    assert!(checkpoint::path(&run_dir).exists(), "checkpoint written");

    // Restarted on the same run directory: the same decision, bit for bit (gar is NaN).
    let mut learner = Learner::spawn(&run_dir, 0, &[], &dir.path().join("learner2.log"));
    let again = peers.policy(0, &learner, || {});
    assert_eq!(to_cdr(&again), to_cdr(&p));
    assert!(
        learner.stderr().contains("resumed after episode 0"),
        "{}",
        learner.stderr()
    );
    let status = learner.terminate();
    assert!(status.success(), "{status:?}; stderr:\n{}", learner.stderr());
}

#[test]
fn corrupt_checkpoint_stops_the_binary_with_one_line_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let run_dir = dir.path().join("run");
    std::fs::create_dir_all(&run_dir).unwrap();
    let path = checkpoint::path(&run_dir);
    std::fs::write(&path, b"hello\nworld").unwrap();
    let mut learner = Learner::spawn(&run_dir, 1, &[], &dir.path().join("learner.log"));
    let status = learner.wait();
    let err = learner.stderr();
    assert_eq!(status.code(), Some(1), "{err}");
    let errors: Vec<&str> = err.lines().filter(|l| l.contains("error")).collect();
    assert_eq!(errors.len(), 1, "{err}");
    assert!(errors[0].starts_with("learner: error: corrupt checkpoint"), "{err}");
    assert!(errors[0].contains(&path.display().to_string()), "{err}");
    assert_eq!(std::fs::read(&path).unwrap(), b"hello\nworld", "never overwritten");
}

#[test]
fn bad_parameter_stops_the_binary_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    for (i, (arg, name)) in [("preset:=walking", "'preset'"), ("theta_init:=[1, 2]", "'theta_init'")]
        .iter()
        .enumerate()
    {
        let log = dir.path().join(format!("learner{i}.log"));
        let mut learner = Learner::spawn(&dir.path().join("run"), 2, &["-p", arg], &log);
        let status = learner.wait();
        let err = learner.stderr();
        assert_eq!(status.code(), Some(2), "{err}");
        let errors: Vec<&str> = err.lines().filter(|l| l.contains("error")).collect();
        assert_eq!(errors.len(), 1, "{err}");
        assert!(
            errors[0].starts_with("learner: error: parameter") && errors[0].contains(name),
            "{err}"
        );
    }
}
