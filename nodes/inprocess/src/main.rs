//! The lockstep loop of docs/protocol.md in one process, without DDS: the
//! node logic the four DDS nodes run, driven directly, passing the same
//! messages in memory.
//!
//! - simulator: `toddler_nao_sim::Stepper` (what `nao_sim` runs), configured
//!   from the node's parameter declarations with their defaults
//!   (`toddler_nao_sim::params`; the resend timeout is never reached);
//! - learner: the `learner` node's own `LearnerNode` (`toddler_learner::node`),
//!   configured from the node's parameter declarations with their defaults;
//! - stability indicator: `toddler_stability::node::IndicatorNode`, default config;
//! - supervisor: its schedule (`toddler_supervisor::Schedule`), its START /
//!   END events, reset requests and summary rows (`SupervisorConfig::event`,
//!   `reset_request`, `end_event`, `EpisodeRow::finished`) in the protocol's
//!   order, distance from the last `ground_truth`.
//!
//! ```text
//! episodes_inprocess [--episodes 100] [--episode-secs 30] [--seed 1] [--slope 0]
//!                    [--slopes a:b:step|LIST] [--episodes-per-slope 0]
//!                    [--summary FILE] [--record DIR] [--profile]
//! ```
//! stdout: one row per episode (`episode AR GAR accepted distance fell steps
//! wall_secs`), then totals. `--summary` writes JSON lines with the DDS run
//! summary's fields (θ included) for comparing with a DDS run. `--record`
//! also writes one MCAP file per episode (messages CDR-encoded in process: the
//! recorder's cost without DDS). `--profile` adds the wall time per control
//! step split by component.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use toddler_bag::EpisodeBag;
use toddler_kit::args::RosArgs;
use toddler_kit::params::Params;
use toddler_msgs::cdr::to_cdr;
use toddler_msgs::{EpisodeEvent, StepReward};
use toddler_nao_sim::StepMessages;
use toddler_nao_sim::stepper::Progress;
use toddler_stability::IndicatorConfig;
use toddler_stability::node::{IndicatorNode, Part};
use toddler_supervisor::SupervisorConfig;
use toddler_supervisor::recording::{self, TOPICS, TopicSpec};
use toddler_supervisor::schedule::{Position, Schedule};
use toddler_supervisor::summary::EpisodeRow;

use toddler_learner::node::{LearnerNode, Sensor};
use toddler_learner::params;

/// Nothing aborts in one process, so every episode runs once.
const ATTEMPT: u32 = 0;

const USAGE: &str = "usage: episodes_inprocess [--episodes N] [--episode-secs S] [--seed N] [--slope RAD] \
[--slopes a:b:step|LIST] [--episodes-per-slope N] [--summary FILE] [--record DIR] [--run-dir DIR] [--profile] [--learner-param name:=value ...]";

struct Args {
    episodes: u32,
    episode_secs: f64,
    seed: u64,
    /// The supervisor's slope schedule (`--slope X` is `--slopes X`).
    slopes: Vec<f64>,
    /// Episodes per slope; 0 = until the learner stops learning there.
    episodes_per_slope: u32,
    /// Write one JSON line per episode (the DDS run summary's fields).
    summary: Option<PathBuf>,
    /// Also record one MCAP file per episode into this directory.
    record: Option<PathBuf>,
    /// Learner run directory (checkpoints); default: a fresh temporary one.
    run_dir: Option<PathBuf>,
    /// Print the wall time per control step split by component.
    profile: bool,
    /// Learner parameters (`name:=value`, as `-p` takes them).
    learner_params: Vec<String>,
}

impl Args {
    fn parse() -> Result<Args, String> {
        let mut a = Args {
            episodes: 100,
            episode_secs: 30.0,
            seed: 1,
            slopes: vec![0.0],
            episodes_per_slope: 0,
            summary: None,
            record: None,
            run_dir: None,
            profile: false,
            learner_params: vec![],
        };
        let mut it = std::env::args().skip(1);
        while let Some(opt) = it.next() {
            if opt == "--profile" {
                a.profile = true;
                continue;
            }
            if opt == "-h" || opt == "--help" {
                return Err(USAGE.to_string());
            }
            let val = it.next().ok_or_else(|| format!("{opt} needs a value\n{USAGE}"))?;
            let bad = |e: &dyn std::fmt::Display| format!("{opt} {val}: {e}");
            match opt.as_str() {
                "--episodes" => a.episodes = val.parse().map_err(|e| bad(&e))?,
                "--episode-secs" => a.episode_secs = val.parse().map_err(|e| bad(&e))?,
                "--seed" => a.seed = val.parse().map_err(|e| bad(&e))?,
                "--slope" | "--slopes" => a.slopes = Schedule::parse_slopes(&val)?,
                "--episodes-per-slope" => a.episodes_per_slope = val.parse().map_err(|e| bad(&e))?,
                "--summary" => a.summary = Some(val.into()),
                "--record" => a.record = Some(val.into()),
                "--run-dir" => a.run_dir = Some(val.into()),
                "--learner-param" => a.learner_params.push(val),
                _ => return Err(format!("unknown option {opt}\n{USAGE}")),
            }
        }
        if a.episodes == 0 || a.episode_secs.is_nan() || a.episode_secs <= 0.0 {
            return Err(format!("need episodes > 0, episode-secs > 0\n{USAGE}"));
        }
        Ok(a)
    }
}

/// Wall time per component over a run.
#[derive(Default, Clone, Copy)]
struct Split {
    sim: Duration,
    learner: Duration,
    indicator: Duration,
    record: Duration,
    steps: u64,
}

struct Recorder {
    bag: EpisodeBag,
}

impl Recorder {
    fn spec(name: &str) -> &'static TopicSpec {
        TOPICS.iter().find(|t| t.name == name).expect("known topic")
    }

    fn write<M: serde::Serialize>(&mut self, name: &str, stamp_ns: u64, m: &M) {
        let spec = Self::spec(name);
        let topic = if name.starts_with('/') {
            name.to_string()
        } else {
            format!("/{name}")
        };
        self.bag
            .write(&topic, spec.type_name, spec.qos, stamp_ns, &to_cdr(m))
            .expect("bag write");
    }

    fn step(&mut self, m: &StepMessages) {
        let t = m.clock.clock.as_nanos();
        self.write("/clock", t, &m.clock);
        self.write("joint_states", t, &m.joint_states);
        self.write("imu", t, &m.imu);
        self.write("foot_pressure", t, &m.foot_pressure);
        self.write("ground_truth", t, &m.ground_truth);
        self.write("tf", t, &m.tf);
    }
}

/// A closed stdout (`episodes_inprocess | head`) ends the run quietly, with
/// the shell's status for a broken pipe, as command-line tools do.
fn stdout_closed(e: std::io::Error) {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        std::process::exit(141);
    }
    panic!("stdout: {e}");
}

fn learner_node(seed: u64, run_dir: PathBuf, extra: &[String]) -> LearnerNode {
    // The node's own parameter declarations and mapping: defaults, plus any
    // --learner-param overrides.
    let mut argv = vec![
        "inprocess".to_string(),
        "--ros-args".into(),
        "-p".into(),
        format!("seed:={seed}"),
    ];
    for p in extra {
        argv.extend(["-p".to_string(), p.clone()]);
    }
    let args = RosArgs::parse(argv).expect("args");
    let p = Params::resolve(params::decls(), "/learner", &args).expect("learner parameters");
    let mut cfg = params::node_config(&p).expect("learner config");
    cfg.run_dir = run_dir;
    let (node, republish) = LearnerNode::start(cfg).expect("learner start");
    assert!(republish.is_none(), "the learner run directory must be fresh");
    node
}

fn main() {
    let a = match Args::parse() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("episodes_inprocess: {e}");
            std::process::exit(2);
        }
    };
    toddler_kit::logging::init(
        &[toddler_kit::args::LogLevel {
            logger: None,
            level: "warn".into(),
        }],
        "episodes_inprocess",
        true,
    );
    let tmp = tempfile::tempdir().expect("temp dir");
    let run_dir = a.run_dir.clone().unwrap_or_else(|| tmp.path().to_path_buf());
    // The nodes' own parameter declarations with their defaults, and this
    // command line's run on top.
    let defaults = |decls, node| Params::resolve(decls, node, &RosArgs::parse(["inprocess"]).expect("args"));
    let mut sup =
        SupervisorConfig::from_params(&defaults(SupervisorConfig::decls(), "/supervisor").expect("supervisor"))
            .expect("supervisor config");
    sup.run_id = "inprocess".into();
    sup.seed = a.seed;
    sup.schedule.slopes = a.slopes.clone();
    sup.schedule.episodes_per_slope = a.episodes_per_slope;
    sup.schedule.max_episodes = a.episodes;
    sup.episode_secs = a.episode_secs;
    sup.record = a.record.is_some();
    sup.progress = false;
    let sim_params = defaults(toddler_nao_sim::params::decls(), "/nao_sim").expect("nao_sim parameters");
    let mut stepper = toddler_nao_sim::params::stepper(&sim_params).expect("stepper");
    let mut learner = learner_node(a.seed, run_dir, &a.learner_params);
    let mut indicator = IndicatorNode::new(IndicatorConfig::default());
    let mut summary_file = a
        .summary
        .as_ref()
        .map(|p| std::fs::File::create(p).expect("summary file"));

    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "{:>7} {:>9} {:>9} {:>8} {:>9} {:>5} {:>6} {:>9}",
        "episode", "AR", "GAR", "accepted", "distance", "fell", "steps", "wall_secs"
    )
    .unwrap_or_else(stdout_closed);
    let mut pos = Position::default();
    let mut total = Split::default();
    let (mut wall_total, mut sim_total, mut accepted_n, mut fell_n) = (0.0, 0.0, 0, 0);
    let run_start = Instant::now();
    while let Some(slope) = sup.schedule.next_slope(&pos) {
        let episode = pos.done;
        let wall_start = Instant::now();
        let mut split = Split::default();
        let seed = sup.episode_seed(episode);
        let mut rec = a.record.as_ref().map(|dir| {
            let meta = BTreeMap::from([
                ("episode".to_string(), episode.to_string()),
                ("seed".to_string(), seed.to_string()),
            ]);
            let bag = EpisodeBag::create(&dir.join(recording::bag_name(episode)), &meta).expect("bag");
            Recorder { bag }
        });

        // Supervisor: announce, then reset the simulator.
        let start_time = sup.episode_start(episode);
        let start = sup.event(episode, ATTEMPT, slope, EpisodeEvent::PHASE_START, start_time, 0, "");
        assert!(indicator.on_event(&start).is_none());
        assert!(learner.on_event(&start).expect("learner").is_none());
        let req = sup.reset_request(episode, ATTEMPT, slope);
        let t0 = Instant::now();
        let (resp, fresh) = stepper.reset(&req);
        assert!(resp.success && fresh, "{}", resp.message);
        // As the supervisor's bags: the latched samples with this slope's
        // ground, then the start event.
        if let Some(r) = &mut rec {
            let t = start_time.as_nanos();
            r.write("robot_description", t, &stepper.robot_description());
            r.write("tf_static", t, &stepper.tf_static());
            r.write("episode", t, &start);
        }
        let mut pending: Option<StepMessages> = None;
        let mut sent = |m: &StepMessages| -> Result<(), ()> {
            pending = Some(m.clone());
            Ok(())
        };
        stepper.start(Instant::now(), &mut sent).unwrap();
        split.sim += t0.elapsed();

        let (last, distance): (StepReward, f64) = loop {
            let msgs = pending.take().expect("a sample was sent");
            let distance = msgs.ground_truth.distance;
            let t0 = Instant::now();
            if let Some(r) = &mut rec {
                r.step(&msgs);
            }
            let t1 = Instant::now();
            let StepMessages {
                joint_states,
                imu,
                foot_pressure,
                ground_truth,
                ..
            } = msgs;
            // Indicator: imu + ground_truth → reward.
            let _ = indicator.on_part(Part::Truth(ground_truth));
            let reward = indicator.on_part(Part::Imu(imu.clone())).expect("indicator answers");
            let t2 = Instant::now();
            // Learner: joint_states + imu + foot_pressure → joint_commands + cpg_state.
            let _ = learner.on_sensor(Sensor::Joints(joint_states));
            let _ = learner.on_sensor(Sensor::Imu(imu));
            let (cmd, cpg) = learner.on_sensor(Sensor::Feet(foot_pressure)).expect("learner answers");
            let t3 = Instant::now();
            if let Some(r) = &mut rec {
                let t = reward.header.stamp.as_nanos();
                r.write("joint_commands", t, &cmd);
                r.write("cpg_state", t, &cpg);
                r.write("reward", t, &reward);
            }
            let t4 = Instant::now();
            // Simulator: both answers → next sample (or the end).
            let mut sent = |m: &StepMessages| -> Result<(), ()> {
                pending = Some(m.clone());
                Ok(())
            };
            let p1 = stepper.on_reward(reward.clone(), Instant::now(), &mut sent).unwrap();
            let p2 = stepper.on_command(cmd, Instant::now(), &mut sent).unwrap();
            let t5 = Instant::now();
            split.record += (t1 - t0) + (t4 - t3);
            split.indicator += t2 - t1;
            split.learner += t3 - t2;
            split.sim += t5 - t4;
            split.steps += 1;
            assert_eq!(p1, Progress::Waiting);
            let (status, ended) = match p2 {
                Progress::Ended(s) => (Some(s), true),
                Progress::Stepped(s) => (s, false),
                Progress::Waiting => panic!("both answers were given"),
            };
            if let (Some(r), Some(status)) = (&mut rec, &status) {
                r.write("sim_status", status.header.stamp.as_nanos(), status);
            }
            if ended {
                break (reward, distance);
            }
        };
        let end = sup.end_event(episode, ATTEMPT, slope, &last);
        let steps = end.steps;
        let summary = indicator.on_event(&end).expect("episode summary");
        let t0 = Instant::now();
        assert!(learner.on_event(&end).expect("learner").is_none());
        let policy = learner
            .on_summary(&summary)
            .expect("learner")
            .expect("decision once the summary is in");
        split.learner += t0.elapsed();
        let wall = wall_start.elapsed().as_secs_f64();
        if let Some(mut r) = rec.take() {
            r.write("episode", end.header.stamp.as_nanos(), &end);
            r.write("episode_summary", summary.header.stamp.as_nanos(), &summary);
            r.write("policy", policy.header.stamp.as_nanos(), &policy);
            r.bag
                .finish(&BTreeMap::from([("complete".to_string(), "true".to_string())]))
                .expect("bag finish");
        }
        let row = EpisodeRow::finished(&end, last.fell, distance, &policy, &summary, wall, String::new());
        writeln!(
            out,
            "{:>7} {:>9.4} {:>9.4} {:>8} {:>+9.4} {:>5} {:>6} {:>9.3}",
            row.episode, row.ar, row.gar, row.accepted, row.distance, row.fell, row.steps, row.wall_secs
        )
        .unwrap_or_else(stdout_closed);
        if let Some(f) = &mut summary_file {
            writeln!(f, "{}", serde_json::to_string(&row).unwrap()).unwrap();
        }
        if a.profile {
            let us = |d: Duration| d.as_secs_f64() * 1e6 / split.steps as f64;
            eprintln!(
                "episode {episode}: per step sim {:.1} us, learner {:.1} us, indicator {:.1} us, record {:.1} us, total {:.1} us",
                us(split.sim),
                us(split.learner),
                us(split.indicator),
                us(split.record),
                wall * 1e6 / split.steps as f64
            );
        }
        total.sim += split.sim;
        total.learner += split.learner;
        total.indicator += split.indicator;
        total.record += split.record;
        total.steps += split.steps;
        wall_total += wall;
        sim_total += steps as f64 * sup.control_period;
        accepted_n += row.accepted as u32;
        fell_n += row.fell as u32;
        sup.schedule.advance(&mut pos, row.learning_done());
    }
    let n = pos.done;
    writeln!(
        out,
        "total: {n} episodes, {} steps, {accepted_n} accepted, {fell_n} fell, {:.1} s simulated in {:.2} s wall ({:.2} s with setup), RTF {:.1}",
        total.steps,
        sim_total,
        wall_total,
        run_start.elapsed().as_secs_f64(),
        sim_total / wall_total
    ).unwrap_or_else(stdout_closed);
    let us = |d: Duration| d.as_secs_f64() * 1e6 / total.steps.max(1) as f64;
    writeln!(
        out,
        "total per step: {:.1} us wall (sim {:.1}, learner {:.1}, indicator {:.1}, record {:.1})",
        wall_total * 1e6 / total.steps.max(1) as f64,
        us(total.sim),
        us(total.learner),
        us(total.indicator),
        us(total.record)
    )
    .unwrap_or_else(stdout_closed);
    writeln!(out, "{}", stepper.step_wall()).unwrap_or_else(stdout_closed);
}
