//! End-to-end tests of issue 5: the four real node binaries, started by
//! `launch-scripts/learn.sh`, talking over DDS (loopback), writing one MCAP
//! file per episode.
//!
//! Needs `cargo build --workspace --bins` beforehand (launch-scripts/test.sh
//! does it); the bag validators of `tests/bags/run.sh` install their own venv
//! and npm packages on first use.
//!
//! Every run has its own temp directory and a ROS_DOMAIN_ID in 197..=232
//! (200: the one test of two runs on one domain; a few tests share one,
//! never at the same time); the tests run one at a time (`serial()`), and every launch
//! script runs in its own process group, killed when the test ends, pass or
//! fail. The other tests pick theirs below these (the kit's in 10..=99, the
//! learner's in 100..=189, the interop test's in 190..=196), so that the
//! suites do not meet when run side by side.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use serde_json::Value;
use toddler_msgs::cdr::from_cdr;
use toddler_msgs::{EpisodeEvent, PolicyUpdate};
use toddler_tests::{
    Launch, alive, exact_arrays, file_names, output_within, process_age_secs, read_checkpoint, read_summary,
    require_binaries, root, serial, udp_drops, wait_for,
};

/// A run of a few short episodes takes a few seconds; this is only the
/// give-up limit for a hung run.
const RUN_LIMIT: Duration = Duration::from_secs(150);
/// The learner's default starting θ (`theta_init`).
const THETA_INIT: [f64; 9] = [0.0, 0.0, 0.0, 0.0, 3.0, 3.0, 0.0, 0.0, 0.0];
/// Topics with one message per control step.
const PER_STEP: [&str; 9] = [
    "/clock",
    "/joint_states",
    "/imu",
    "/foot_pressure",
    "/ground_truth",
    "/tf",
    "/joint_commands",
    "/cpg_state",
    "/reward",
];
/// nao_sim's `status_every` default.
const STATUS_EVERY: u64 = 100;

// ---------------------------------------------------------------- helpers

/// Runs `learn.sh ARGS --bags <tmp>` to its end, asserts exit 0 and returns
/// the run directory `<tmp>/<run id>`.
fn run_ok(tmp: &Path, args: &[&str], run_id: &str) -> PathBuf {
    let bags = tmp.join("bags");
    let mut all = vec!["--bags", bags.to_str().unwrap()];
    all.extend_from_slice(args);
    let mut run = Launch::start(&all, &tmp.join("launch.log"));
    let t0 = Instant::now();
    let code = run.finish(RUN_LIMIT);
    assert_eq!(code, 0, "learn.sh {all:?} exited {code}\n{}", run.log_text());
    eprintln!(
        "learn.sh {} finished in {:.1} s",
        args.join(" "),
        t0.elapsed().as_secs_f64()
    );
    bags.join(run_id)
}

/// Summary rows without `keys` (fields that differ between equal runs, such
/// as `wall_secs`); every row must have them.
fn without(rows: Vec<Value>, keys: &[&str]) -> Vec<Value> {
    rows.into_iter()
        .map(|mut r| {
            for k in keys {
                assert!(r.as_object_mut().unwrap().remove(*k).is_some(), "no {k} in {r}");
            }
            r
        })
        .collect()
}

struct Bag {
    path: PathBuf,
    bytes: Vec<u8>,
}

impl Bag {
    fn open(path: &Path) -> Bag {
        let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        Bag {
            path: path.to_path_buf(),
            bytes,
        }
    }

    /// Every message in file order: (topic, log time, payload).
    fn messages(&self) -> Vec<(String, u64, Vec<u8>)> {
        mcap::MessageStream::new(&self.bytes)
            .unwrap_or_else(|e| panic!("{}: {e}", self.path.display()))
            .map(|m| {
                let m = m.unwrap_or_else(|e| panic!("{}: {e}", self.path.display()));
                (m.channel.topic.clone(), m.log_time, m.data.into_owned())
            })
            .collect()
    }

    /// Per topic, the (log time, payload) sequence.
    fn by_topic(&self) -> BTreeMap<String, Vec<(u64, Vec<u8>)>> {
        let mut out: BTreeMap<String, Vec<(u64, Vec<u8>)>> = BTreeMap::new();
        for (topic, t, data) in self.messages() {
            out.entry(topic).or_default().push((t, data));
        }
        out
    }

    fn payloads(&self, topic: &str) -> Vec<Vec<u8>> {
        self.messages()
            .into_iter()
            .filter(|(t, ..)| t == topic)
            .map(|(.., d)| d)
            .collect()
    }

    /// The metadata records, by name.
    fn metadata(&self) -> BTreeMap<String, BTreeMap<String, String>> {
        let mut out = BTreeMap::new();
        for rec in mcap::read::LinearReader::new(&self.bytes).unwrap_or_else(|e| panic!("{}: {e}", self.path.display()))
        {
            if let mcap::records::Record::Metadata(m) = rec.unwrap_or_else(|e| panic!("{}: {e}", self.path.display())) {
                out.insert(m.name, m.metadata);
            }
        }
        out
    }

    fn end_meta(&self, key: &str) -> Option<String> {
        self.metadata().get("episode_end").and_then(|m| m.get(key).cloned())
    }

    fn summary(&self) -> mcap::Summary {
        mcap::Summary::read(&self.bytes)
            .unwrap_or_else(|e| panic!("{}: summary: {e}", self.path.display()))
            .unwrap_or_else(|| panic!("{}: no summary section", self.path.display()))
    }
}

/// Messages of `sim_status` in a bag of `steps` steps: nao_sim publishes one
/// after completing every step k that is a multiple of `status_every` (other
/// than the last, stamped t_k), and one at the episode's end (stamped with
/// the last step).
fn sim_status_count(steps: u64) -> u64 {
    (0..steps - 1).filter(|k| k % STATUS_EVERY == 0).count() as u64 + 1
}

fn expected_counts(steps: u64) -> BTreeMap<String, u64> {
    let mut m: BTreeMap<String, u64> = PER_STEP.iter().map(|t| (t.to_string(), steps)).collect();
    m.insert("/sim_status".into(), sim_status_count(steps));
    for (t, n) in [
        ("/episode", 2),
        ("/policy", 1),
        ("/episode_summary", 1),
        ("/robot_description", 1),
        ("/tf_static", 1),
    ] {
        m.insert(t.into(), n);
    }
    m
}

/// No chunk index starts before the bag's first message (an empty first
/// chunk makes Foxglove and Lichtblick play from 1970). Returns the chunk count.
fn assert_chunks_start_at_first_message(bag: &Bag) -> usize {
    let first = bag
        .messages()
        .iter()
        .map(|(_, t, _)| *t)
        .min()
        .unwrap_or_else(|| panic!("{}: no messages", bag.path.display()));
    let summary = bag.summary();
    assert!(
        !summary.chunk_indexes.is_empty(),
        "{}: no chunk indexes",
        bag.path.display()
    );
    for (i, c) in summary.chunk_indexes.iter().enumerate() {
        assert!(
            c.message_start_time >= first,
            "{}: chunk {i} starts at {} ns, before the first message ({first} ns)",
            bag.path.display(),
            c.message_start_time
        );
        assert!(
            c.message_end_time >= c.message_start_time,
            "{}: chunk {i} ends before it starts",
            bag.path.display()
        );
    }
    let earliest = summary
        .chunk_indexes
        .iter()
        .map(|c| c.message_start_time)
        .min()
        .unwrap();
    assert_eq!(
        earliest,
        first,
        "{}: no chunk starts at the first message",
        bag.path.display()
    );
    let stats = summary
        .stats
        .as_ref()
        .unwrap_or_else(|| panic!("{}: no statistics", bag.path.display()));
    assert_eq!(
        stats.message_start_time,
        first,
        "{}: statistics start",
        bag.path.display()
    );
    summary.chunk_indexes.len()
}

fn theta_of(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("theta is an array")
        .iter()
        .map(|x| x.as_f64().expect("theta entries are numbers"))
        .collect()
}

/// The `theta_start` of a bag's `episode` metadata (`{:?}` of a Vec<f64>),
/// parsed exactly.
fn theta_start(bag: &Bag) -> Vec<f64> {
    let start = &bag.metadata()["episode"]["theta_start"];
    start
        .strip_prefix('[')
        .and_then(|s| s.strip_suffix(']'))
        .unwrap_or_else(|| panic!("{}: theta_start {start:?}", bag.path.display()))
        .split(',')
        .map(|x| {
            x.trim()
                .parse()
                .unwrap_or_else(|e| panic!("{}: theta_start {start:?}: {e}", bag.path.display()))
        })
        .collect()
}

/// θ changes exactly on accepted episodes, `updates` counts the accepted ones,
/// and every finished bag holds the one `policy` message of its episode,
/// identical to the summary row (θ, accepted, reason, updates), with
/// θ_before + delta = θ_after; bag metadata names θ at start and the
/// decision. Returns (accepted, rejected-after-evaluation) counts.
fn assert_learning_consistent(run_dir: &Path, rows: &[Value]) -> (usize, usize) {
    let mut prev = THETA_INIT.to_vec();
    let (mut accepted_n, mut rejected_n) = (0usize, 0usize);
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row["episode"].as_u64(), Some(i as u64), "summary row {i}: {row}");
        let theta = theta_of(&row["theta"]);
        let accepted = row["accepted"].as_bool().unwrap();
        let decision = row["decision"].as_str().unwrap();
        assert_eq!(
            accepted,
            decision == "accepted",
            "episode {i}: accepted {accepted} but decision {decision}"
        );
        if accepted {
            accepted_n += 1;
            assert_ne!(theta, prev, "episode {i}: accepted but θ unchanged");
        } else {
            if decision == "ar_not_above_gar" {
                rejected_n += 1;
            }
            assert_eq!(theta, prev, "episode {i}: not accepted ({decision}) but θ changed");
        }
        assert_eq!(
            row["updates"].as_u64(),
            Some(accepted_n as u64),
            "episode {i}: updates column vs accepted rows so far"
        );

        let bag = Bag::open(&run_dir.join(row["bag"].as_str().unwrap()));
        let policies = bag.payloads("/policy");
        assert_eq!(policies.len(), 1, "{}: /policy messages", bag.path.display());
        let p: PolicyUpdate = from_cdr(&policies[0]).expect("decode /policy");
        assert_eq!(p.episode, i as u32, "{}: policy of another episode", bag.path.display());
        assert_eq!(p.theta, theta, "{}: /policy θ vs summary", bag.path.display());
        assert_eq!(p.accepted, accepted, "{}: /policy accepted", bag.path.display());
        assert_eq!(p.reason, decision, "{}: /policy reason", bag.path.display());
        assert_eq!(
            p.updates as usize,
            accepted_n,
            "{}: /policy updates",
            bag.path.display()
        );
        if accepted {
            assert!(
                p.delta.iter().any(|d| *d != 0.0),
                "{}: accepted with zero delta",
                bag.path.display()
            );
            for k in 0..9 {
                let want = prev[k] + p.delta[k];
                assert!(
                    (want - theta[k]).abs() <= 1e-12 * (1.0 + theta[k].abs()),
                    "{}: θ[{k}] {} ≠ θ_before + delta {want}",
                    bag.path.display(),
                    theta[k]
                );
            }
        } else {
            assert!(
                p.delta.iter().all(|d| *d == 0.0),
                "{}: not accepted but delta {:?}",
                bag.path.display(),
                p.delta
            );
        }
        let meta = bag.metadata();
        assert_eq!(theta_start(&bag), prev, "{}: theta_start metadata", bag.path.display());
        // `ar` is the learner's (the decision's, the summary's), `mean_reward`
        // the indicator's mean over the steps lasted.
        assert_eq!(
            meta["episode_end"]["ar"],
            p.ar.to_string(),
            "{}: ar",
            bag.path.display()
        );
        let summaries = bag.payloads("/episode_summary");
        let s: toddler_msgs::EpisodeSummary = from_cdr(&summaries[0]).expect("decode /episode_summary");
        // The summary, which the learner learns from, holds each step's
        // `reward` as sent, in order (that the learner's decisions match the
        // in-process loop's is the determinism test's).
        let per_step: Vec<f64> = bag
            .payloads("/reward")
            .iter()
            .map(|b| from_cdr::<toddler_msgs::StepReward>(b).expect("decode /reward").r)
            .collect();
        assert_eq!(s.rewards, per_step, "{}: the summary's rewards", bag.path.display());
        assert_eq!(
            meta["episode_end"]["mean_reward"],
            s.ar.to_string(),
            "{}: mean_reward",
            bag.path.display()
        );
        assert_eq!(
            meta["episode_end"]["accepted"],
            accepted.to_string(),
            "{}: episode_end accepted",
            bag.path.display()
        );
        assert_eq!(
            meta["episode_end"]["complete"],
            "true",
            "{}: episode_end complete",
            bag.path.display()
        );
        prev = theta;
    }
    (accepted_n, rejected_n)
}

/// Two bags hold the same topics, and on each but `skip` the same sequence
/// of (log time, payload bytes). Returns the number of messages compared.
fn assert_same_messages(a: &Bag, b: &Bag, skip: &[&str]) -> usize {
    let name = a.path.file_name().unwrap().to_string_lossy();
    let (mut ta, mut tb) = (a.by_topic(), b.by_topic());
    ta.retain(|t, _| !skip.contains(&t.as_str()));
    tb.retain(|t, _| !skip.contains(&t.as_str()));
    assert_eq!(
        ta.keys().collect::<Vec<_>>(),
        tb.keys().collect::<Vec<_>>(),
        "{name}: topics"
    );
    let mut compared = 0;
    for (topic, seq_a) in &ta {
        let seq_b = &tb[topic];
        assert_eq!(seq_a.len(), seq_b.len(), "{name} {topic}: message count");
        for (k, (x, y)) in seq_a.iter().zip(seq_b).enumerate() {
            assert_eq!(x.0, y.0, "{name} {topic} message {k}: log time");
            assert!(
                x.1 == y.1,
                "{name} {topic} message {k} (t = {} ns): payloads differ",
                x.0
            );
        }
        compared += seq_a.len();
    }
    compared
}

/// A temp directory per run; kept (and named on stderr) with TODDLER_E2E_KEEP=1.
fn tmp(name: &str) -> tempfile::TempDir {
    let mut dir = tempfile::Builder::new()
        .prefix(&format!("toddler-e2e-{name}-"))
        .tempdir()
        .expect("temp dir");
    if std::env::var_os("TODDLER_E2E_KEEP").is_some_and(|v| v == "1") {
        dir.disable_cleanup(true);
        eprintln!("keeping {}", dir.path().display());
    }
    dir
}

/// Starts `learn.sh` for two 4 s episodes of run `run_id` in `<dir>/bags`
/// on `domain`, with `extra` options; its log is `<dir>/<run_id>.log`.
fn two_short_episodes(dir: &Path, domain: &str, run_id: &str, extra: &[&str]) -> Launch {
    let bags = dir.join("bags");
    let mut all = vec![
        "--bags",
        bags.to_str().unwrap(),
        "--episodes",
        "2",
        "--episode-secs",
        "4",
        "--domain",
        domain,
        "--run-id",
        run_id,
    ];
    all.extend_from_slice(extra);
    Launch::start(&all, &dir.join(format!("{run_id}.log")))
}

/// Waits until the running `run` has written 100 KB of the bag `part`
/// (panics with its log if it never does, or exits first).
fn wait_until_recording(run: &mut Launch, part: &Path) {
    let recording = wait_for(Duration::from_secs(90), || {
        file_size(part) > 100_000 || run.try_wait().is_some()
    });
    assert!(
        recording && run.try_wait().is_none(),
        "{} never recorded\n{}",
        part.display(),
        run.log_text()
    );
}

fn file_size(p: &Path) -> u64 {
    std::fs::metadata(p).map(|m| m.len()).unwrap_or(0)
}

fn params_file(dir: &Path, yaml: &str) -> PathBuf {
    let p = dir.join("params.yaml");
    std::fs::write(&p, yaml).unwrap();
    p
}

// ------------------------------------------------------------------ tests

/// (1) Three short episodes: three bags, every message decoded by the four
/// validators of tests/bags/run.sh with exact per-topic counts derived from
/// the run summary, URDF/TF check included. ROS_DOMAIN_ID 201.
#[test]
fn three_short_episodes_pass_all_bag_validators() {
    let _serial = serial();
    require_binaries();
    let dir = tmp("three");
    let run = run_ok(
        dir.path(),
        &["--episodes", "3", "--episode-secs", "2", "--domain", "201"],
        "seed1",
    );
    let rows = read_summary(&run);
    assert_eq!(rows.len(), 3, "summary rows");
    let names = file_names(&run);
    assert_eq!(
        names,
        [
            "episode_0000.mcap",
            "episode_0001.mcap",
            "episode_0002.mcap",
            "learner_checkpoint.json",
            "run.json",
            "summary.jsonl"
        ]
    );

    // The metadata names the commit the nodes were built from: this checkout's.
    let head = Command::new("git")
        .current_dir(root())
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .expect("git");
    assert!(head.status.success(), "git rev-parse HEAD in {}", root().display());
    let built_from = format!(
        "toddler {} (git {}",
        env!("CARGO_PKG_VERSION"),
        String::from_utf8_lossy(&head.stdout).trim()
    );
    // Bags grouped by their expected counts, one run.sh per group.
    let mut groups: BTreeMap<String, Vec<PathBuf>> = BTreeMap::new();
    for row in &rows {
        let steps = row["steps"].as_u64().unwrap();
        let bag = Bag::open(&run.join(row["bag"].as_str().unwrap()));
        let want = expected_counts(steps);
        // Our own count first (clear message on mismatch), then the validators'.
        let mut got: BTreeMap<String, u64> = BTreeMap::new();
        for (t, ..) in bag.messages() {
            *got.entry(t).or_default() += 1;
        }
        assert_eq!(got, want, "{}: per-topic counts ({steps} steps)", bag.path.display());
        let software = &bag.metadata()["episode"]["software"];
        assert!(
            software.starts_with(&built_from),
            "{}: software {software:?}, want {built_from}…",
            bag.path.display()
        );
        let expect = want
            .iter()
            .map(|(t, n)| format!("{t}={n}"))
            .collect::<Vec<_>>()
            .join(",");
        groups.entry(expect).or_default().push(bag.path.clone());
    }
    for (expect, bags) in &groups {
        // The first call also installs the validators' venv and npm packages.
        let out = output_within(
            Command::new("bash")
                .arg(root().join("tests/bags/run.sh"))
                .args(bags)
                .args(["--expect", expect]),
            Duration::from_secs(900),
        );
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        eprintln!("tests/bags/run.sh --expect {expect}\n{text}");
        assert!(out.status.success(), "tests/bags/run.sh failed on {bags:?}:\n{text}");
        assert!(text.contains("OK run.sh: all 4 validators passed"), "{text}");
        assert!(text.contains("OK check_urdf_tf"), "{text}");
    }
}

/// (2) Determinism: the same command twice (seed 3, into two directories,
/// ROS_DOMAIN_ID 202 and 203) gives, in every bag and on every topic, the
/// same sequence of (log time, payload bytes), the same metadata, bag files
/// identical byte for byte (the recorder writes in log-time order, not in the
/// order it happened to drain its readers), and the same run summary apart
/// from `wall_secs`.
#[test]
fn same_seed_gives_identical_bags_and_summary() {
    let _serial = serial();
    require_binaries();
    let (a, b) = (tmp("det-a"), tmp("det-b"));
    let args = |domain: &'static str| {
        [
            "--seed",
            "3",
            "--episodes",
            "3",
            "--episode-secs",
            "2",
            "--domain",
            domain,
        ]
    };
    let run_a = run_ok(a.path(), &args("202"), "seed3");
    let run_b = run_ok(b.path(), &args("203"), "seed3");

    let (rows_a, rows_b) = (read_summary(&run_a), read_summary(&run_b));
    for r in rows_a.iter().chain(&rows_b) {
        assert!(r["wall_secs"].as_f64().is_some_and(|w| w > 0.0), "wall_secs in {r}");
    }
    let (rows_a, rows_b) = (without(rows_a, &["wall_secs"]), without(rows_b, &["wall_secs"]));
    assert_eq!(rows_a.len(), 3);
    assert_eq!(rows_a, rows_b, "run summaries differ (apart from wall_secs)");
    assert_eq!(
        std::fs::read(run_a.join("run.json")).unwrap(),
        std::fs::read(run_b.join("run.json")).unwrap(),
        "the runs' settings"
    );

    let bags: Vec<String> = file_names(&run_a)
        .into_iter()
        .filter(|n| n.ends_with(".mcap"))
        .collect();
    assert_eq!(bags.len(), 3);
    assert_eq!(
        bags,
        file_names(&run_b)
            .into_iter()
            .filter(|n| n.ends_with(".mcap"))
            .collect::<Vec<_>>()
    );
    let mut compared = 0usize;
    for name in &bags {
        let (ba, bb) = (Bag::open(&run_a.join(name)), Bag::open(&run_b.join(name)));
        compared += assert_same_messages(&ba, &bb, &[]);
        assert_eq!(ba.metadata(), bb.metadata(), "{name}: metadata");
        assert_chunks_start_at_first_message(&ba);
        assert!(
            std::fs::read(run_a.join(name)).unwrap() == std::fs::read(run_b.join(name)).unwrap(),
            "{name}: the files differ, though their messages are the same"
        );
    }
    eprintln!(
        "determinism: {compared} messages in {} bags identical (log time and payload), the files byte for byte",
        bags.len()
    );
    assert!(compared > 3 * 1800);
}

/// (3) Ctrl-C during an episode (SIGINT to the launch script's process group,
/// as a terminal sends it), and then SIGHUP the same way (the terminal
/// closed, which used to kill every node unfinished): the script and all four nodes are gone within
/// 5 s; the open episode's bag is finished (from .mcap.part) as
/// `episode_0000.interrupted.mcap`, has a summary section and says
/// `complete: false`; the nodes' last log lines, written after the signal,
/// are in the log (the prefixers, in the same group, outlive them).
/// ROS_DOMAIN_ID 204.
#[test]
fn ctrl_c_during_an_episode_stops_everything_and_finishes_the_bag() {
    let _serial = serial();
    require_binaries();
    // SIGHUP as a closed terminal or a dropped ssh session sends it.
    for (sig, name) in [(libc::SIGINT, "SIGINT"), (libc::SIGHUP, "SIGHUP")] {
        let dir = tmp(&format!("ctrlc-{name}"));
        let bags = dir.path().join("bags");
        let mut run = Launch::start(
            &[
                "--bags",
                bags.to_str().unwrap(),
                "--episodes",
                "2",
                "--episode-secs",
                "120",
                "--domain",
                "204",
            ],
            &dir.path().join("launch.log"),
        );
        let run_dir = bags.join("seed1");
        let part = run_dir.join("episode_0000.mcap.part");
        // 1 MiB (uncompressed) zstd chunks of ~150-260 kB: 600 kB on disk is a
        // few hundred control steps.
        let ok = wait_for(Duration::from_secs(60), || {
            file_size(&part) > 600_000 || run.try_wait().is_some()
        });
        assert!(
            ok && run.try_wait().is_none(),
            "episode 0 never got going\n{}",
            run.log_text()
        );
        let nodes = run.node_pids();
        assert_eq!(
            nodes.len(),
            4,
            "node processes in the group: {nodes:?}\n{}",
            run.log_text()
        );
        let everyone = run.group_processes();

        run.signal_group(sig);
        let t0 = Instant::now();
        let gone = wait_for(Duration::from_secs(5), || {
            run.try_wait().is_some() && run.group_processes().is_empty()
        });
        let took = t0.elapsed();
        assert!(
            gone,
            "still running 5 s after {name}: {:?}\n{}",
            run.group_processes(),
            run.log_text()
        );
        for (name, pid) in &nodes {
            assert!(!alive(*pid), "{name} (pid {pid}) still alive");
        }
        let code = run.try_wait().unwrap().code();
        eprintln!(
            "{name}: {} processes ({} nodes) gone in {:.2} s; learn.sh exit {code:?}",
            everyone.len(),
            nodes.len(),
            took.as_secs_f64()
        );
        assert_eq!(code, Some(130), "learn.sh exit status after {name}\n{}", run.log_text());
        let log = run.log_text();
        for last in ["[supervisor] ", "[nao_sim] ", "[learner] ", "[stability_indicator] "] {
            assert!(
                log.lines().any(|l| l.starts_with(last) && l.contains("shutting down")),
                "no last line of {last}after {name}\n{log}"
            );
        }

        let bag = assert_interrupted_bag(&run_dir);
        let summary = bag.summary();
        let stats = summary.stats.as_ref().expect("statistics in the summary");
        let steps = bag.payloads("/clock").len();
        assert!(steps >= 300, "only {steps} steps recorded before the interrupt");
        assert_eq!(stats.message_count as usize, bag.messages().len());
        assert!(!summary.chunk_indexes.is_empty());
        assert!(
            read_summary(&run_dir).is_empty(),
            "an interrupted episode must not get a summary row"
        );
        eprintln!(
            "interrupted bag: {steps} steps, {} messages, {} chunks",
            stats.message_count,
            summary.chunk_indexes.len()
        );
    }
}

/// The bag of a run stopped by a signal during its first episode: no `.part`
/// file is left, nothing is at the name of a finished episode, and
/// `episode_0000.interrupted.mcap` is finished, its chunks start at its first
/// message, and its end metadata says incomplete, interrupted.
fn assert_interrupted_bag(run_dir: &Path) -> Bag {
    let names = file_names(run_dir);
    assert!(
        !names.iter().any(|n| n.ends_with(".part") || n == "episode_0000.mcap"),
        "{}: unfinished bag left, or under a finished episode's name: {names:?}",
        run_dir.display()
    );
    let bag = Bag::open(&run_dir.join("episode_0000.interrupted.mcap"));
    assert_chunks_start_at_first_message(&bag);
    assert_eq!(
        bag.end_meta("complete").as_deref(),
        Some("false"),
        "{}: episode_end metadata: {:?}",
        bag.path.display(),
        bag.metadata()
    );
    assert_eq!(
        bag.end_meta("aborted").as_deref(),
        Some("interrupted"),
        "{}",
        bag.path.display()
    );
    bag
}

/// Shared by the kill tests: starts a run with the supervisor's
/// `episode_timeout` at 8 s (it applies to every episode, so it stays well
/// above a stall of a loaded machine, and above the stop, kill and respawn,
/// so that the abort is the respawn's), catches an episode numbered `from` or
/// later mid-episode (`node` stopped while the bag is past the first chunk
/// and under half the size of an earlier, finished one, and the learner has
/// not decided it), waits until `node` has been up long enough for learn.sh
/// to respawn it, SIGKILLs it,
/// and waits for the run to complete. Which episode that is depends on the
/// machine's speed, so it is returned with the run directory and the launch
/// log; the run must have episodes enough after `from` at any speed.
fn run_and_kill(
    node: &str,
    dir: &Path,
    seed: &str,
    domain: &str,
    episodes: &str,
    secs: &str,
    from: u32,
) -> (PathBuf, String, u32) {
    let bags = dir.join("bags");
    let params = params_file(dir, "supervisor:\n  ros__parameters:\n    episode_timeout: 8.0\n");
    let mut run = Launch::start(
        &[
            "--bags",
            bags.to_str().unwrap(),
            "--seed",
            seed,
            "--episodes",
            episodes,
            "--episode-secs",
            secs,
            "--domain",
            domain,
            "--params-file",
            params.to_str().unwrap(),
        ],
        &dir.join("launch.log"),
    );
    let run_dir = bags.join(format!("seed{seed}"));
    let part = |e: u32| run_dir.join(format!("episode_{e:04}.mcap.part"));
    let last = episodes.parse::<u32>().unwrap() - 1;
    let node_pid = || run.node_pids().into_iter().find(|(n, _)| n == node).map(|(_, p)| p);
    let whole = || {
        (0..from)
            .map(|e| file_size(&run_dir.join(format!("episode_{e:04}.mcap"))))
            .max()
            .unwrap_or(0)
    };
    // The learner logs "episode K: <decision> AR ..." once K's last step is in.
    let decided = |e: u32| {
        run.log_text()
            .lines()
            .any(|l| l.starts_with("[learner]") && l.contains(&format!("episode {e}: ")) && l.contains(" AR "))
    };
    let mut skipped = None;
    let mut target = None;
    let ready = wait_for(Duration::from_secs(90), || {
        if run_dir.join(format!("episode_{last:04}.mcap")).exists() {
            return true; // too late: the run is over
        }
        // A bag past its first chunk and under half a finished one's size is
        // mid-episode, but the test may look too late: nao_sim is stopped,
        // and killed only if the episode is then still undecided, so the kill
        // never lands after the last step (that aborts nothing).
        let whole = whole();
        let Some(e) = (from..=last)
            .filter(|&e| Some(e) != skipped)
            .find(|&e| (100_000..whole / 2).contains(&file_size(&part(e))))
        else {
            return false;
        };
        let Some(pid) = node_pid() else { return false };
        unsafe {
            libc::kill(pid, libc::SIGSTOP);
        }
        std::thread::sleep(Duration::from_millis(300));
        if part(e).exists() && !decided(e) {
            target = Some((e, pid));
            return true;
        }
        unsafe {
            libc::kill(pid, libc::SIGCONT);
        }
        skipped = Some(e);
        false
    });
    let Some((episode, pid)) = target.filter(|_| ready) else {
        panic!("no episode from {from} on was caught mid-episode\n{}", run.log_text());
    };
    // learn.sh respawns a node only if it was up for 2 s (SECONDS, whole
    // seconds); the supervisor's episode_timeout (8 s) outlasts this wait.
    wait_for(Duration::from_secs(4), || {
        process_age_secs(pid).is_some_and(|a| a > 3.2)
    });
    unsafe {
        libc::kill(pid, libc::SIGKILL);
    }
    let killed_at = file_size(&part(episode));
    eprintln!("SIGKILL {node} (pid {pid}) during episode {episode} ({killed_at} bytes recorded)");
    let code = run.finish(RUN_LIMIT);
    let log = run.log_text();
    assert_eq!(code, 0, "the run did not complete after {node} was killed\n{log}");
    assert!(
        log.contains(&format!("[launch] {node} was killed by signal 9 after")) && log.contains("restarting it"),
        "no respawn in the log\n{log}"
    );
    assert!(!log.contains(" Killed "), "bash's own unprefixed notice\n{log}");
    (run_dir, log, episode)
}

/// The aborted attempt's bag: finished, summary present, `complete: false`,
/// aborted because the respawned `node` appeared, writing `topic` (not after
/// the `episode_timeout` of 8 s without progress), START then ABORT on
/// /episode, no decision in it.
fn assert_aborted_bag(path: &Path, episode: u32, node: &str, topic: &str) {
    let bag = Bag::open(path);
    let summary = bag.summary();
    assert!(
        summary.stats.is_some() && !summary.chunk_indexes.is_empty(),
        "{}: summary",
        path.display()
    );
    assert_eq!(
        bag.end_meta("complete").as_deref(),
        Some("false"),
        "{}: {:?}",
        path.display(),
        bag.metadata()
    );
    let why = bag.end_meta("aborted").unwrap_or_default();
    assert!(
        why.starts_with(&format!(
            "{node} restarted during the attempt (a new participant writes {topic}"
        )),
        "{}: aborted reason {why:?}",
        path.display()
    );
    assert_eq!(bag.metadata()["episode"]["attempt"], "0");
    let events: Vec<EpisodeEvent> = bag
        .payloads("/episode")
        .iter()
        .map(|d| from_cdr(d).expect("decode /episode"))
        .collect();
    let phases: Vec<u8> = events.iter().map(|e| e.phase).collect();
    assert_eq!(
        phases,
        [EpisodeEvent::PHASE_START, EpisodeEvent::PHASE_ABORT],
        "{}: /episode phases",
        path.display()
    );
    assert!(events.iter().all(|e| e.episode == episode));
    // The ABORT says how far the attempt got: every step it recorded.
    let rewards = bag.payloads("/reward").len() as u32;
    assert!(rewards > 0, "{}: the kill came mid-episode", path.display());
    assert_eq!(events[1].steps, rewards, "{}: ABORT's steps", path.display());
    assert!(
        bag.payloads("/policy").is_empty(),
        "{}: an aborted attempt has no learner decision",
        path.display()
    );
    assert!(
        bag.payloads("/episode_summary").is_empty(),
        "{}: an aborted attempt has no summary",
        path.display()
    );
    eprintln!(
        "{}: aborted after {} steps: {why}",
        path.display(),
        bag.payloads("/clock").len()
    );
}

/// The learner saw each episode once: its checkpoint counts exactly the
/// summary's episodes and updates.
fn assert_checkpoint_counts(run_dir: &Path, rows: &[Value]) {
    let (ck, text) = read_checkpoint(run_dir);
    let updates = rows.last().unwrap()["updates"].as_u64().unwrap();
    assert_eq!(
        ck["rule"]["episodes"].as_u64(),
        Some(rows.len() as u64),
        "checkpoint rule.episodes"
    );
    assert_eq!(
        ck["enac"]["episodes"].as_u64(),
        Some(rows.len() as u64),
        "checkpoint enac.episodes"
    );
    assert_eq!(ck["rule"]["updates"].as_u64(), Some(updates), "checkpoint rule.updates");
    // The state's θ and the annex's last PolicyUpdate θ.
    let thetas = exact_arrays(&text, "theta");
    assert!(!thetas.is_empty(), "no θ in the checkpoint");
    for t in &thetas {
        assert_eq!(
            *t,
            theta_of(&rows.last().unwrap()["theta"]),
            "checkpoint θ vs last summary row"
        );
    }
}

/// (4) Killing the simulator mid-episode (the first of episodes 1 to 7 of an
/// 8-episode run of 20 s episodes that is recording once nao_sim is old
/// enough to be respawned, K): learn.sh respawns it, the supervisor aborts the
/// attempt once the new nao_sim appears (`episode_000K.attempt0.aborted.mcap`,
/// complete: false, aborted reason) and re-runs episode K; the run completes with every episode once
/// and the learner counted 8 episodes. ROS_DOMAIN_ID 205.
#[test]
fn killing_the_simulator_aborts_the_episode_and_the_run_resumes() {
    let _serial = serial();
    require_binaries();
    let dir = tmp("kill");
    let (run_dir, _log, k) = run_and_kill("nao_sim", dir.path(), "1", "205", "8", "20", 1);
    let names = file_names(&run_dir);
    let aborted = format!("episode_{k:04}.attempt0.aborted.mcap");
    let mut expected: Vec<String> = (0..8).map(|e| format!("episode_{e:04}.mcap")).collect();
    expected.push(aborted.clone());
    expected.extend(["learner_checkpoint.json", "run.json", "summary.jsonl"].map(String::from));
    expected.sort();
    assert_eq!(names, expected);
    assert_aborted_bag(&run_dir.join(&aborted), k, "nao_sim", "joint_states");
    let rows = read_summary(&run_dir);
    let eps: Vec<u64> = rows.iter().map(|r| r["episode"].as_u64().unwrap()).collect();
    assert_eq!(eps, (0..8).collect::<Vec<u64>>(), "summary episodes");
    let retry = Bag::open(&run_dir.join(format!("episode_{k:04}.mcap")));
    assert_eq!(retry.metadata()["episode"]["attempt"], "1");
    assert_eq!(
        retry.payloads("/clock").len() as u64,
        rows[k as usize]["steps"].as_u64().unwrap()
    );
    assert_learning_consistent(&run_dir, &rows);
    assert_checkpoint_counts(&run_dir, &rows);
}

/// (4b) The same with updates at stake: seed 3, 40 episodes of 4 s, nao_sim
/// killed during episode 10 or a later one (episode 9 is the learner's first
/// possible update, and seed 3 accepts it), and then the same run with the
/// learner killed instead (respawned, it resumes from its checkpoint): no
/// update lost or applied twice — the `updates` column equals the number of
/// accepted rows, θ moved exactly on those, every bag's /policy agrees, and
/// the checkpoint counts 40 episodes and the same updates. And each run learns
/// exactly what the same run without a kill learns (the retry explores as the
/// aborted attempt did): every summary row equals the clean run's but for
/// wall time and bag name. ROS_DOMAIN_ID 206 (the learner killed: 198; the
/// clean run: 210).
#[test]
fn killing_the_simulator_or_the_learner_after_updates_loses_no_update() {
    let _serial = serial();
    require_binaries();
    let clean_dir = tmp("kill-late-clean");
    let args = [
        "--seed",
        "3",
        "--episodes",
        "40",
        "--episode-secs",
        "4",
        "--domain",
        "210",
    ];
    let clean = read_summary(&run_ok(clean_dir.path(), &args, "seed3"));
    for (node, topic, domain) in [("nao_sim", "joint_states", "206"), ("learner", "joint_commands", "198")] {
        let dir = tmp(&format!("kill-late-{node}"));
        let (run_dir, log, k) = run_and_kill(node, dir.path(), "3", domain, "40", "4", 10);
        let names = file_names(&run_dir);
        let aborted: Vec<&String> = names.iter().filter(|n| n.contains("aborted")).collect();
        // Every attempt's reason, for a run that aborted more than one.
        for a in &aborted {
            println!(
                "{a}: {}",
                Bag::open(&run_dir.join(a)).end_meta("aborted").unwrap_or_default()
            );
        }
        assert_eq!(
            aborted,
            [&format!("episode_{k:04}.attempt0.aborted.mcap")],
            "{node}\n{log}"
        );
        assert_aborted_bag(&run_dir.join(aborted[0]), k, node, topic);
        let rows = read_summary(&run_dir);
        let eps: Vec<u64> = rows.iter().map(|r| r["episode"].as_u64().unwrap()).collect();
        assert_eq!(eps, (0..40).collect::<Vec<u64>>(), "{node}: summary episodes");
        let (accepted, rejected) = assert_learning_consistent(&run_dir, &rows);
        assert_checkpoint_counts(&run_dir, &rows);
        let decisions: Vec<&str> = rows.iter().map(|r| r["decision"].as_str().unwrap()).collect();
        eprintln!("40 episodes, {node} killed in episode {k}: {accepted} accepted, {rejected} rejected; {decisions:?}");
        // Seed 3 accepts episode 9, before the kill.
        assert_eq!(rows[9]["decision"], "accepted", "episode 9 of seed 3");
        assert!(accepted >= 1);
        assert_eq!(clean.len(), rows.len());
        let differ = ["wall_secs", "bag"];
        for (killed, clean) in without(rows, &differ).iter().zip(&without(clean.clone(), &differ)) {
            assert_eq!(killed, clean, "{node} killed: run vs clean run");
        }
    }
}

/// (5) Learning end to end: 16 episodes of 1 s (min_episodes 10 via a params
/// file): θ changes exactly on the accepted episodes, per the run summary and
/// the /policy topic of every bag; at least one accepted and one rejected
/// evaluation. ROS_DOMAIN_ID 207.
#[test]
fn theta_changes_exactly_on_accepted_episodes() {
    let _serial = serial();
    require_binaries();
    let dir = tmp("learn");
    let params = params_file(dir.path(), "learner:\n  ros__parameters:\n    min_episodes: 10\n");
    let run = run_ok(
        dir.path(),
        &[
            "--episodes",
            "16",
            "--episode-secs",
            "1",
            "--domain",
            "207",
            "--params-file",
            params.to_str().unwrap(),
        ],
        "seed1",
    );
    let rows = read_summary(&run);
    assert_eq!(rows.len(), 16);
    for row in &rows[..9] {
        assert_eq!(row["decision"], "too_few_episodes", "{row}");
    }
    let (accepted, rejected) = assert_learning_consistent(&run, &rows);
    let decisions: Vec<&str> = rows.iter().map(|r| r["decision"].as_str().unwrap()).collect();
    eprintln!("16 episodes: {accepted} accepted, {rejected} rejected; decisions {decisions:?}");
    assert!(
        accepted >= 1 && rejected >= 1,
        "need at least one accepted and one rejected episode: {decisions:?}"
    );
    for name in file_names(&run).iter().filter(|n| n.ends_with(".mcap")) {
        assert_chunks_start_at_first_message(&Bag::open(&run.join(name)));
    }
}

/// Starting and at once stopping the idle-poll holder never runs the
/// calling script's EXIT trap: a holder signalled while still a copy of bash
/// ran it (bench.sh, which once did this to see whether it could, lost its
/// work directory in 1 run in ~100). Every round must have started a holder
/// where /dev/cpu_dma_latency is writable (root, as in CI); elsewhere there
/// is none, and the test says so on stderr: it then proves only that the
/// functions are harmless.
#[test]
fn stopping_the_idle_poll_holder_never_runs_the_callers_exit_trap() {
    let _serial = serial(); // 300 fork-exec-kill rounds: not beside a timed run
    let dir = tmp("idle-poll-trap");
    let script = format!(
        r#"source "{}/launch-scripts/lib/idle_poll.sh"
        w="{}/work"; mkdir "$w"; trap 'rm -rf "$w"' EXIT
        held=0
        for i in $(seq 300); do
          idle_poll_start && [ -n "$IDLE_POLL_PID" ] && held=$((held + 1))
          idle_poll_stop
          [ -d "$w" ] || {{ echo "gone after $i"; exit 1; }}
        done
        possible=no; idle_poll_possible && possible=yes
        trap - EXIT; echo "survived $held $possible""#,
        root().display(),
        dir.path().display()
    );
    let out = output_within(Command::new("bash").args(["-c", &script]), Duration::from_secs(120));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    match text.split_whitespace().collect::<Vec<_>>()[..] {
        ["survived", "300", "yes"] => {}
        ["survived", "0", "no"] => {
            eprintln!("/dev/cpu_dma_latency is not writable: no holder started, only harmlessness shown")
        }
        _ => panic!("every round holds where the device is writable, none elsewhere: {text}"),
    }
    assert!(dir.path().join("work").is_dir());
}

/// A run stopped and continued during an episode (what Ctrl-Z and `fg` do
/// to its process group, or a debugger to a node) carries on: after SIGCONT
/// every node's `epoll_wait` returns EINTR, even without a signal handler
/// (signal(7)), and RustDDS ended its event loops on it (third_party patch
/// 4). SIGSTOP then SIGCONT to the whole group in episode 0; the run must
/// finish both episodes. ROS_DOMAIN_ID 226.
#[test]
fn a_run_stopped_and_continued_mid_episode_carries_on() {
    let _serial = serial();
    require_binaries();
    let dir = tmp("stop-cont");
    let bags = dir.path().join("bags");
    let part = bags.join("seed1").join("episode_0000.mcap.part");
    let args = [
        "--bags",
        bags.to_str().unwrap(),
        "--episodes",
        "2",
        "--episode-secs",
        "30",
        "--no-respawn",
        "--domain",
        "226",
    ];
    let mut run = Launch::start(&args, &dir.path().join("stopped.log"));
    wait_until_recording(&mut run, &part);
    run.signal_group(libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(500));
    run.signal_group(libc::SIGCONT);
    let code = run.finish(RUN_LIMIT);
    let log = run.log_text();
    assert_eq!(code, 0, "learn.sh exited {code}\n{log}");
    assert!(!log.contains("poll failed"), "an event loop ended\n{log}");
    let rows = read_summary(&bags.join("seed1"));
    assert_eq!(rows.len(), 2, "{log}");
}

/// A supervisor killed (SIGKILL) during an episode stops the run (learn.sh
/// exits 1, saying so) and leaves its unfinished
/// `episode_0000.mcap.part`; the same command run again keeps it, byte for
/// byte, as `episode_0000.interrupted.mcap.part` and records the episode
/// anew. ROS_DOMAIN_ID 225.
#[test]
fn a_killed_supervisors_unfinished_bag_is_kept_by_the_resumed_run() {
    let _serial = serial();
    require_binaries();
    let dir = tmp("part");
    let bags = dir.path().join("bags");
    let run_dir = bags.join("seed1");
    let part = run_dir.join("episode_0000.mcap.part");
    let args = [
        "--bags",
        bags.to_str().unwrap(),
        "--episodes",
        "1",
        "--episode-secs",
        "60",
        "--no-respawn",
        "--domain",
        "225",
    ];
    let mut run = Launch::start(&args, &dir.path().join("killed.log"));
    wait_until_recording(&mut run, &part);
    let (_, pid) = run
        .node_pids()
        .into_iter()
        .find(|(n, _)| n == "supervisor")
        .expect("supervisor running");
    // SAFETY: kill(2) on the supervisor's pid, a child of the test's run.
    unsafe {
        libc::kill(pid, libc::SIGKILL);
    }
    let code = run.finish(RUN_LIMIT);
    let log = run.log_text();
    assert!(
        code == 1 && log.contains("supervisor was killed by signal 9; the run stops"),
        "the supervisor was killed: learn.sh exit {code}\n{log}"
    );
    let left = std::fs::read(&part).expect("the unfinished recording is left");
    let mut again = Launch::start(&args, &dir.path().join("resumed.log"));
    assert_eq!(again.finish(RUN_LIMIT), 0, "{}", again.log_text());
    assert_eq!(
        file_names(&run_dir),
        [
            "episode_0000.interrupted.mcap.part",
            "episode_0000.mcap",
            "learner_checkpoint.json",
            "run.json",
            "summary.jsonl"
        ]
    );
    assert_eq!(
        std::fs::read(run_dir.join("episode_0000.interrupted.mcap.part")).unwrap(),
        left
    );
    assert!(
        again.log_text().contains("keeping the interrupted recording"),
        "{}",
        again.log_text()
    );
}

/// (5a) Stopping a run and running the same command again resumes it: seed 1,
/// 20 episodes of 1 s, the learner's first update possible after episode 9.
/// The first command completes 11 episodes (`--episodes 11`), the second
/// (`--episodes 20`) is stopped by SIGINT during episode 11 or a later one (9
/// episodes of margin for a test thread that is not scheduled for a while),
/// the third
/// finishes the run. The run then has every episode once, its rows equal an
/// uninterrupted 20-episode run's but for wall time, every bag holds the same
/// messages as that run's, the checkpoint counts 20 episodes, and the
/// recording of the stopped episode is kept as `episode_NNNN.interrupted.mcap`
/// (complete: false). ROS_DOMAIN_ID 219 (the uninterrupted run: 220).
#[test]
fn a_stopped_run_resumes_and_ends_as_an_uninterrupted_run_does() {
    let _serial = serial();
    require_binaries();
    let dir = tmp("resume");
    let params = params_file(dir.path(), "learner:\n  ros__parameters:\n    min_episodes: 10\n");
    let args = |episodes: &'static str, domain: &'static str| {
        vec![
            "--episodes",
            episodes,
            "--episode-secs",
            "1",
            "--domain",
            domain,
            "--params-file",
            params.to_str().unwrap(),
        ]
    };
    let clean_dir = tmp("resume-clean");
    let clean = run_ok(clean_dir.path(), &args("20", "220"), "seed1");

    let run = run_ok(dir.path(), &args("11", "219"), "seed1");
    assert_eq!(read_summary(&run).len(), 11);
    let bags = dir.path().join("bags");
    let mut all = vec!["--bags", bags.to_str().unwrap()];
    all.extend(args("20", "219"));
    let mut second = Launch::start(&all, &dir.path().join("launch2.log"));
    let in_episode = wait_for(RUN_LIMIT, || {
        second.try_wait().is_some() || file_names(&run).iter().any(|n| n.ends_with(".mcap.part"))
    });
    assert!(
        in_episode && second.try_wait().is_none(),
        "the resumed run never started an episode\n{}",
        second.log_text()
    );
    second.signal_group(libc::SIGINT);
    assert_eq!(second.finish(Duration::from_secs(10)), 130, "{}", second.log_text());
    let stopped_at = read_summary(&run).len();
    assert!((11..20).contains(&stopped_at), "stopped after {stopped_at} rows");
    let kept = format!("episode_{stopped_at:04}.interrupted.mcap");
    let names = file_names(&run);
    assert!(
        names.contains(&kept) && !names.contains(&format!("episode_{stopped_at:04}.mcap")),
        "the stopped episode's recording is named as interrupted as soon as the run stops: {names:?}"
    );
    let log = second.log_text();
    assert!(log.contains("resuming run seed1 after 11 episodes"), "{log}");

    let run = run_ok(dir.path(), &args("20", "219"), "seed1");
    let rows = read_summary(&run);
    let eps: Vec<u64> = rows.iter().map(|r| r["episode"].as_u64().unwrap()).collect();
    assert_eq!(eps, (0..20).collect::<Vec<u64>>(), "summary episodes");
    assert_eq!(
        without(rows.clone(), &["wall_secs"]),
        without(read_summary(&clean), &["wall_secs"]),
        "the resumed run's summary differs from the uninterrupted run's"
    );
    let (accepted, _) = assert_learning_consistent(&run, &rows);
    assert!(accepted >= 1, "no update in 20 episodes: nothing resumed mid-learning");
    assert_checkpoint_counts(&run, &rows);
    for row in &rows {
        let name = row["bag"].as_str().unwrap();
        // sim_status counts since nao_sim started, and the stopped run's
        // nao_sim is a new process.
        assert_same_messages(
            &Bag::open(&run.join(name)),
            &Bag::open(&clean.join(name)),
            &["/sim_status"],
        );
    }
    assert!(
        file_names(&run).contains(&kept),
        "the stopped episode's recording is gone: {:?}",
        file_names(&run)
    );
    let bag = Bag::open(&run.join(&kept));
    assert_eq!(bag.end_meta("complete").as_deref(), Some("false"));
    assert_eq!(bag.end_meta("aborted").as_deref(), Some("interrupted"));
    eprintln!("stopped after {stopped_at} episodes; resumed; {accepted} updates; {kept} kept");
}

/// (4d) The supervisor stopped (SIGSTOP) mid-episode (one of 240 s) until
/// the kernel has dropped 2000 datagrams on its full sockets (8000 before
/// RustDDS patch 9 sent the recorder's per-step samples several steps to a
/// datagram; 5234 in the 20 s the test then waited), then continued, then
/// stopped for 0.15 s up to 40 times while the episode lasts (at least 10):
/// the writers repair
/// what its recorder lost, and the bag holds every step of every per-step
/// topic in log-time order, says complete, and has the messages of the
/// same run left alone (before the recorder waited for the `sim_status`
/// that is due, a late-repaired one was written after later samples). Without RustDDS patch 5 (repair at
/// 8 KiB per 10 ms, slower than `tf` is published, so the reader withheld
/// everything behind the gap, then gave up on it) this test failed 3 of 3
/// times (120 s episodes then), 8552–8846 of 12000 `tf` samples and 9208–9436 `joint_states`
/// recorded; with the patch but the recorder's history at 4096, the samples
/// released at once after a repair could overflow that history (release
/// runs). ROS_DOMAIN_ID 231 (the run left alone: 232).
#[test]
fn a_supervisor_stopped_until_its_sockets_drop_still_records_every_sample() {
    let _serial = serial();
    require_binaries();
    let args = |domain: &'static str| vec!["--episodes", "1", "--episode-secs", "240", "--domain", domain];
    let clean_dir = tmp("stop-supervisor-clean");
    let clean = run_ok(clean_dir.path(), &args("232"), "seed1");

    let dir = tmp("stop-supervisor");
    let bags = dir.path().join("bags");
    // A slow machine may take longer than the default 10 s to drop enough.
    let params = params_file(
        dir.path(),
        "supervisor:\n  ros__parameters:\n    episode_timeout: 30.0\n",
    );
    let mut all = vec![
        "--bags",
        bags.to_str().unwrap(),
        "--params-file",
        params.to_str().unwrap(),
    ];
    all.extend(args("231"));
    let mut run = Launch::start(&all, &dir.path().join("launch.log"));
    let run_dir = bags.join("seed1");
    let part = run_dir.join("episode_0000.mcap.part");
    wait_until_recording(&mut run, &part);
    let supervisor = run
        .node_pids()
        .into_iter()
        .find(|(n, _)| n == "supervisor")
        .map(|(_, p)| p)
        .expect("supervisor running");
    const DROPS: u64 = 2000;
    let before = udp_drops(supervisor);
    unsafe {
        libc::kill(supervisor, libc::SIGSTOP);
    }
    // Well inside the supervisor's episode_timeout; nao_sim goes on until
    // its writers' reliable windows are full.
    wait_for(Duration::from_secs(20), || udp_drops(supervisor) >= before + DROPS);
    // Counted now: the sockets' counters go with the process.
    let dropped = udp_drops(supervisor) - before;
    unsafe {
        libc::kill(supervisor, libc::SIGCONT);
    }
    // Then many short stops, each long enough to overflow its sockets: the
    // writers' repairs then come in any order, and the sparse `sim_status`
    // (every 100 steps) was written after later samples of the others.
    std::thread::sleep(Duration::from_millis(500));
    // While the episode lasts: a fast machine ends it first.
    let mut short_stops = 0;
    while short_stops < 40 && part.exists() {
        unsafe {
            libc::kill(supervisor, libc::SIGSTOP);
        }
        std::thread::sleep(Duration::from_millis(150));
        unsafe {
            libc::kill(supervisor, libc::SIGCONT);
        }
        std::thread::sleep(Duration::from_millis(30));
        short_stops += 1;
    }
    assert_eq!(run.finish(RUN_LIMIT), 0, "{}", run.log_text());
    let log = run.log_text();
    assert!(
        short_stops >= 10,
        "the episode ended after {short_stops} short stops of the supervisor\n{log}"
    );
    assert!(
        dropped >= DROPS,
        "the stop made the kernel drop only {dropped} datagrams for the supervisor: nothing to repair\n{log}"
    );
    // An aborted attempt would make the bag a retry's (its /episode says
    // attempt 1), not a copy of the run left alone.
    let names = file_names(&run_dir);
    assert!(!names.iter().any(|n| n.contains("aborted")), "{names:?}\n{log}");
    let bag = Bag::open(&run_dir.join("episode_0000.mcap"));
    assert_eq!(bag.end_meta("complete").as_deref(), Some("true"), "{log}");
    let out_of_order: Vec<(String, u64)> = bag
        .messages()
        .windows(2)
        .filter(|w| w[1].1 < w[0].1)
        .map(|w| (w[1].0.clone(), w[1].1))
        .collect();
    assert!(
        out_of_order.is_empty() && !log.contains("out of log-time order"),
        "written after later samples: {out_of_order:?}\n{log}"
    );
    let compared = assert_same_messages(&bag, &Bag::open(&clean.join("episode_0000.mcap")), &[]);
    eprintln!(
        "{dropped} datagrams dropped while stopped, then {short_stops} short stops; {compared} messages equal to \
         the run left alone"
    );
}

/// (4e) A second run started on the ROS domain of a run under way (two
/// terminals, or two `runs.sh` with the same `--domain-base`) stops before
/// its first episode, naming the domain, with no row; before, both runs
/// reported success, each with the other's samples mixed into its own. The
/// first run, under way (episodes of 1 s, until stopped), waits before its
/// next episode until the second has stopped and goes on; it is then
/// stopped with Ctrl-C. Before, whichever supervisor looked first stopped,
/// at times the first run while the second ran to its end. ROS_DOMAIN_ID
/// 200, both.
#[test]
fn a_second_run_on_the_same_domain_stops_instead_of_mixing_samples() {
    let _serial = serial();
    require_binaries();
    let dir = tmp("same-domain");
    let (a_bags, b_bags) = (dir.path().join("a"), dir.path().join("b"));
    let common = ["--episode-secs", "1", "--domain", "200"];
    // The first run lasts until stopped, so the second meets it on any machine.
    let mut a = Launch::start(
        &[
            &common[..],
            &["--episodes", "100000", "--bags", a_bags.to_str().unwrap()],
        ]
        .concat(),
        &dir.path().join("a.log"),
    );
    // Under way: its first episode done (a 1 s one is too short to show in
    // its bag before it is finished).
    let first = a_bags.join("seed1").join("episode_0000.mcap");
    let under_way = wait_for(Duration::from_secs(90), || first.exists() || a.try_wait().is_some());
    assert!(
        under_way && a.try_wait().is_none(),
        "the first run never finished an episode\n{}",
        a.log_text()
    );
    let mut b = Launch::start(
        &[
            &common[..],
            &["--episodes", "3", "--bags", b_bags.to_str().unwrap(), "--seed", "2"],
        ]
        .concat(),
        &dir.path().join("b.log"),
    );
    let b_rc = b.finish(RUN_LIMIT);
    let b_log = b.log_text();
    a.signal_group(libc::SIGINT);
    let a_rc = a.finish(RUN_LIMIT);
    let a_log = a.log_text();
    let said = "another run is on ROS_DOMAIN_ID 200";
    assert_ne!(b_rc, 0, "{b_log}");
    assert!(b_log.contains(said), "{b_log}");
    assert!(read_summary(&b_bags.join("seed2")).is_empty(), "{b_log}");
    assert_eq!(a_rc, 130, "the first run stopped otherwise\n{a_log}");
    assert!(
        !a_log.contains(said),
        "the first run took the second's stop for its own\n{a_log}"
    );
    assert!(
        a_log.contains("another supervisor is on ROS_DOMAIN_ID 200"),
        "the first run never waited for the second\n{a_log}"
    );
    let rows = read_summary(&a_bags.join("seed1"));
    assert!(
        rows.len() >= 2,
        "the first run did not go on after the second: {} rows",
        rows.len()
    );
}

/// (4c) The learner stopped (SIGSTOP) mid-episode for longer than the
/// supervisor's `episode_timeout` (2 s here), then continued: the episode is
/// aborted and retried, every finished episode's bag holds every step of
/// every per-step topic and says complete, and the run's rows and bag
/// messages equal those of the same run left alone. A retry keeps its
/// episode's stamps, and late samples of the aborted attempt used to cut
/// the retry's recording (every step up to their stamp dropped as a copy,
/// the bag still marked complete) or its answers (the learner's synchronizer
/// took them for the newest step). Whether such late samples come depends on
/// the order in which the continued learner's threads take its backlog, so
/// this run does not always produce them (it passed without the fix here);
/// the unit tests `a_late_sample_of_an_aborted_attempt_does_not_block_the_retry`
/// (learner) and `dedup_keeps_the_first_copy_of_each_stamp` (supervisor)
/// feed them directly. ROS_DOMAIN_ID 229 (the run left alone: 230).
#[test]
fn a_learner_stopped_and_continued_mid_episode_costs_one_retry_and_no_sample() {
    let _serial = serial();
    require_binaries();
    let dir = tmp("stop-learner");
    let params = params_file(
        dir.path(),
        "supervisor:\n  ros__parameters:\n    episode_timeout: 2.0\n",
    );
    let args = |domain: &'static str| {
        vec![
            "--episodes",
            "3",
            "--episode-secs",
            "20",
            "--domain",
            domain,
            "--params-file",
            params.to_str().unwrap(),
        ]
    };
    let clean_dir = tmp("stop-learner-clean");
    let clean = run_ok(clean_dir.path(), &args("230"), "seed1");

    let bags = dir.path().join("bags");
    let mut all = vec!["--bags", bags.to_str().unwrap()];
    all.extend(args("229"));
    let mut run = Launch::start(&all, &dir.path().join("launch.log"));
    let run_dir = bags.join("seed1");
    wait_until_recording(&mut run, &run_dir.join("episode_0001.mcap.part"));
    let learner = run
        .node_pids()
        .into_iter()
        .find(|(n, _)| n == "learner")
        .map(|(_, p)| p)
        .expect("learner running");
    unsafe {
        libc::kill(learner, libc::SIGSTOP);
    }
    // Until the supervisor's 2 s timeout has aborted the attempt (a starved
    // supervisor may take longer); continued soon after the retry starts.
    wait_for(Duration::from_secs(15), || {
        run.log_text().contains("episode 1 attempt 0 aborted")
    });
    unsafe {
        libc::kill(learner, libc::SIGCONT);
    }
    assert_eq!(run.finish(RUN_LIMIT), 0, "{}", run.log_text());
    let log = run.log_text();
    assert!(
        log.contains("episode 1 attempt 0 aborted"),
        "the stop aborted nothing\n{log}"
    );

    let rows = read_summary(&run_dir);
    assert_eq!(
        without(rows.clone(), &["wall_secs"]),
        without(read_summary(&clean), &["wall_secs"]),
        "the rows differ from the run left alone"
    );
    for row in &rows {
        let name = row["bag"].as_str().unwrap();
        let bag = Bag::open(&run_dir.join(name));
        assert_eq!(bag.end_meta("complete").as_deref(), Some("true"), "{name}\n{log}");
        let steps = row["steps"].as_u64().unwrap();
        let counts: BTreeMap<String, u64> = bag.by_topic().into_iter().map(|(t, m)| (t, m.len() as u64)).collect();
        for t in PER_STEP {
            assert_eq!(counts.get(t), Some(&steps), "{name}: {t}");
        }
        // sim_status counts since nao_sim started, and nao_sim lived through
        // the aborted attempts here; the episode events and the summary name
        // the attempt (the summary's figures are in the rows compared above).
        assert_same_messages(
            &bag,
            &Bag::open(&clean.join(name)),
            &["/sim_status", "/episode", "/episode_summary"],
        );
    }
    assert!(
        file_names(&run_dir)
            .iter()
            .any(|n| n.starts_with("episode_0001.attempt0.aborted")),
        "{:?}",
        file_names(&run_dir)
    );
}

/// (5b) Experiment 2's schedule over DDS: a slope run that starts from a
/// given θ and makes the slope steeper step by step (0.02, 0.04, 0.06 rad, one
/// 1 s episode each). The run summary, every bag's metadata, its `episode`
/// START event and every `ground_truth` sample carry the episode's slope;
/// the summary's distance is the last ground-truth distance along that
/// slope; the learner started from the given θ (its `policy` says so, and
/// no update can happen this early); every bag opens with
/// `robot_description` and its one `tf_static`, which holds world → ground
/// at its slope (where Foxglove's grid lies). ROS_DOMAIN_ID 211.
#[test]
fn a_slope_run_starts_from_the_given_theta_and_steepens() {
    let _serial = serial();
    require_binaries();
    let dir = tmp("slopes");
    let theta = [0.1, 0.0, 0.0, 0.0, 2.5, 3.0, 0.0, 0.0, 0.0];
    let theta_arg = theta.map(|x| x.to_string()).join(",");
    let run = run_ok(
        dir.path(),
        &[
            "--slopes",
            "0.02:0.06:0.02",
            "--episodes-per-slope",
            "1",
            "--episodes",
            "3",
            "--episode-secs",
            "1",
            "--theta",
            &theta_arg,
            "--domain",
            "211",
        ],
        "seed1",
    );
    let rows = read_summary(&run);
    let slopes: Vec<f64> = rows.iter().map(|r| r["slope"].as_f64().unwrap()).collect();
    assert_eq!(slopes, [0.02, 0.04, 0.06], "one episode per slope, steeper each time");
    for (row, slope) in rows.iter().zip(slopes) {
        assert_eq!(theta_of(&row["theta"]), theta, "θ stays the given one: {row}");
        let bag = Bag::open(&run.join(row["bag"].as_str().unwrap()));
        assert_eq!(bag.metadata()["episode"]["slope"], slope.to_string());
        assert_eq!(theta_start(&bag), theta, "{}: theta_start", bag.path.display());
        let by_topic = bag.by_topic();
        let start: EpisodeEvent = from_cdr(&by_topic["/episode"][0].1).unwrap();
        assert_eq!((start.phase, start.slope), (EpisodeEvent::PHASE_START, slope));
        let first: Vec<String> = bag.messages().into_iter().take(2).map(|(t, ..)| t).collect();
        assert_eq!(
            first,
            ["/robot_description", "/tf_static"],
            "{}: opens with the latched samples",
            bag.path.display()
        );
        let statics = &by_topic["/tf_static"];
        assert_eq!(statics.len(), 1, "one tf_static");
        let tf: toddler_msgs::ros::TFMessage = from_cdr(&statics[0].1).unwrap();
        let ground = tf
            .transforms
            .iter()
            .find(|t| (t.header.frame_id.as_str(), t.child_frame_id.as_str()) == ("world", "ground"))
            .expect("world → ground on tf_static");
        // A rotation about y by −slope: +x uphill.
        let q = &ground.transform.rotation;
        let tilt = -2.0 * q.y.atan2(q.w);
        assert!(
            (tilt - slope).abs() < 1e-9 && q.x == 0.0 && q.z == 0.0,
            "{}: ground at {tilt} rad ({q:?}), the episode's slope {slope}",
            bag.path.display()
        );
        let truth: Vec<toddler_msgs::GroundTruth> = by_topic["/ground_truth"]
            .iter()
            .map(|(_, b)| from_cdr(b).unwrap())
            .collect();
        assert!(truth.iter().all(|t| t.slope == slope), "ground_truth.slope = {slope}");
        let last = truth.last().unwrap();
        assert_eq!(
            row["distance"].as_f64().unwrap(),
            last.distance,
            "summary distance = last ground truth"
        );
        let policy: PolicyUpdate = from_cdr(&by_topic["/policy"][0].1).unwrap();
        assert_eq!(
            policy.theta.to_vec(),
            theta.to_vec(),
            "the learner ran from the given θ"
        );
    }
}

/// (5c) An until-converged slope schedule over DDS moves on when the learner
/// stops on a slope: with the learner's episode cap at 2 episodes (per task),
/// the supervisor moves on when the cap stops learning on a slope (it used to
/// stay there), and the new slope is a new task for the learner (it used to
/// stay frozen, so every later slope got one episode). ROS_DOMAIN_ID 217.
#[test]
fn an_until_converged_slope_run_moves_on_when_the_learner_stops_on_each_slope() {
    let _serial = serial();
    require_binaries();
    let dir = tmp("until");
    let params = params_file(dir.path(), "learner:\n  ros__parameters:\n    max_episodes: 2\n");
    let run = run_ok(
        dir.path(),
        &[
            "--slopes",
            "0.02,0.04",
            "--episodes-per-slope",
            "0",
            "--episodes",
            "10",
            "--episode-secs",
            "0.5",
            "--no-record",
            "--domain",
            "217",
            "--params-file",
            params.to_str().unwrap(),
        ],
        "seed1",
    );
    let rows = read_summary(&run);
    let got: Vec<(f64, bool, &str)> = rows
        .iter()
        .map(|r| {
            (
                r["slope"].as_f64().unwrap(),
                r["episode_cap_reached"].as_bool().unwrap(),
                r["decision"].as_str().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        got,
        [
            (0.02, false, "too_few_episodes"),
            (0.02, true, "too_few_episodes"),
            (0.04, false, "too_few_episodes"),
            (0.04, true, "too_few_episodes"),
        ],
        "two learning episodes per slope, then the next slope; the run ends after the last"
    );
}

/// (5d) The four DDS nodes learn what their logic learns in one process:
/// `episodes_inprocess` (the same node code driven directly) gives the DDS
/// run's summary, every field but wall time and bag, on a two-slope run of
/// 12 one-second episodes that makes updates. ROS_DOMAIN_ID 218.
#[test]
fn the_in_process_loop_learns_what_the_dds_run_learns() {
    let _serial = serial();
    let bin = require_binaries();
    let dir = tmp("inprocess");
    let schedule = [
        "--slopes",
        "0.01,0.03",
        "--episodes-per-slope",
        "6",
        "--episodes",
        "12",
        "--episode-secs",
        "1",
    ];
    let mut args = schedule.to_vec();
    args.extend(["--no-record", "--domain", "218"]);
    let dds = read_summary(&run_ok(dir.path(), &args, "seed1"));
    let inprocess_dir = dir.path().join("inprocess");
    std::fs::create_dir(&inprocess_dir).unwrap();
    let out = output_within(
        Command::new(bin.join("episodes_inprocess"))
            .args(schedule)
            .arg("--summary")
            .arg(inprocess_dir.join("summary.jsonl")),
        RUN_LIMIT,
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let inprocess = read_summary(&inprocess_dir);
    assert!(
        dds.iter().any(|r| r["accepted"] == true),
        "the run must update θ at least once to compare learning"
    );
    assert_eq!(
        without(dds, &["wall_secs", "bag"]),
        without(inprocess, &["wall_secs", "bag"])
    );
}

/// (6) No chunk index of any bag starts before the bag's first message (the
/// run of test 1: seed 1, 3 episodes of 2 s). ROS_DOMAIN_ID 208.
#[test]
fn no_chunk_starts_before_the_first_message() {
    let _serial = serial();
    require_binaries();
    let dir = tmp("chunks");
    let run = run_ok(
        dir.path(),
        &["--episodes", "3", "--episode-secs", "2", "--domain", "208"],
        "seed1",
    );
    let mut n = 0;
    for name in file_names(&run).iter().filter(|n| n.ends_with(".mcap")) {
        let bag = Bag::open(&run.join(name));
        let chunks = assert_chunks_start_at_first_message(&bag);
        eprintln!("{name}: {chunks} chunks, first at the first message (t = 0)");
        n += 1;
    }
    assert_eq!(n, 3);
}

/// learn.sh starts every node with glibc's deeper malloc cache
/// (`--malloc-tcache`, `launch-scripts/lib/malloc.sh`), as each node's
/// environment shows; a `GLIBC_TUNABLES` of the caller's that sets the cache
/// itself is left as it is, and 0 sets nothing. ROS_DOMAIN_ID 197.
#[test]
fn the_nodes_run_with_the_malloc_cache_learn_sh_sets() {
    let _serial = serial();
    require_binaries();
    let dir = tmp("tcache");
    let mut run = two_short_episodes(dir.path(), "197", "tcache", &["--malloc-tcache", "64"]);
    let mut environ: BTreeMap<String, Vec<u8>> = BTreeMap::new();
    let all = wait_for(Duration::from_secs(60), || {
        for (node, pid) in run.node_pids() {
            if let Ok(env) = std::fs::read(format!("/proc/{pid}/environ")) {
                environ.insert(node, env);
            }
        }
        environ.len() == 4
    });
    let code = run.finish(RUN_LIMIT);
    assert!(
        all,
        "saw only {:?}\n{}",
        environ.keys().collect::<Vec<_>>(),
        run.log_text()
    );
    assert_eq!(code, 0, "{}", run.log_text());
    for (node, env) in &environ {
        let vars: Vec<&[u8]> = env.split(|&b| b == 0).collect();
        assert!(
            vars.contains(&&b"GLIBC_TUNABLES=glibc.malloc.tcache_count=64"[..]),
            "{node}: {:?}",
            vars.iter()
                .filter(|v| v.starts_with(b"GLIBC"))
                .map(|v| String::from_utf8_lossy(v))
                .collect::<Vec<_>>()
        );
    }

    let lib = root().join("launch-scripts/lib/malloc.sh");
    let out = Command::new("bash")
        .arg("-c")
        .arg(
            r#"source "$0"
export GLIBC_TUNABLES=glibc.malloc.check=0:glibc.malloc.tcache_count=9; malloc_tcache 120; echo "$GLIBC_TUNABLES"
export GLIBC_TUNABLES=glibc.malloc.check=0; malloc_tcache 120; echo "$GLIBC_TUNABLES"
unset GLIBC_TUNABLES; malloc_tcache 0; echo "${GLIBC_TUNABLES-unset}""#,
        )
        .arg(&lib)
        .output()
        .unwrap();
    assert_eq!(
        String::from_utf8_lossy(&out.stdout),
        "glibc.malloc.check=0:glibc.malloc.tcache_count=9\n\
         glibc.malloc.check=0:glibc.malloc.tcache_count=120\n\
         unset\n"
    );
}

/// (7) Invalid launch arguments are refused before anything starts: exit 2,
/// one line on stderr, nothing else printed, no process left, no run or bags
/// directory created. ROS_DOMAIN_ID 209 (never used: nothing starts).
#[test]
fn invalid_launch_arguments_are_refused_before_anything_starts() {
    let _serial = serial();
    require_binaries();
    let dir = tmp("args");
    // A seed from a params file would run under a directory named after
    // another (learn.sh's --seed, default 1).
    let seeded = params_file(dir.path(), "learner:\n  ros__parameters:\n    seed: 5\n");
    let seeded = seeded.to_str().unwrap();
    // A value each node refuses (a type, a range, a model file that is not
    // there: the last only the simulator's configuration finds), checked by
    // the node binaries themselves before any of them starts.
    // (in flow style too), with the file's line of its key.
    let refused: Vec<(String, usize)> = [
        ("learner:\n  ros__parameters:\n    step_alpha: abc\n", 3),
        ("stability_indicator:\n  ros__parameters:\n    gamma: 2.0\n", 3),
        ("supervisor:\n  ros__parameters:\n    episode_timeout: -1.0\n", 3),
        (
            "nao_sim:\n  ros__parameters:\n    urdf_file: /nonexistent/nao.urdf\n",
            3,
        ),
        ("learner:\n  ros__parameters: {seed: 1, step_decay: -0.5}\n", 2),
    ]
    .iter()
    .enumerate()
    .map(|(i, (yaml, line))| {
        let p = dir.path().join(format!("refused{i}.yaml"));
        std::fs::write(&p, yaml).unwrap();
        (p.to_str().unwrap().to_string(), *line)
    })
    .collect();
    let own_key = dir.path().join("own_key.yaml");
    std::fs::write(&own_key, "\"**/learner\":\n  ros__parameters:\n    step_alpha: 0.1\n").unwrap();
    let own_key = own_key.to_str().unwrap().to_string();
    let cases: &[&[&str]] = &[
        &["--params-file", seeded],
        &["--params-file", &refused[0].0],
        &["--params-file", &refused[1].0],
        &["--params-file", &refused[2].0],
        &["--params-file", &refused[3].0],
        &["--params-file", &refused[4].0],
        // --check-only checks a params file with the node binaries too.
        &["--params-file", &refused[1].0, "--check-only"],
        // The section key learn.sh keeps for its own options.
        &["--params-file", &own_key],
        &["--theta", "1,2,3,4,5,6,7,8,9,"],
        &["--seed", "x"],
        &["--seed", "-1"],
        &["--theta", "1,2"],
        &["--theta", "1,2,3,4,5,6,7,8,x"],
        &["--episodes", "0"],
        &["--episode-secs", "0"],
        &["--episode-secs", "abc"],
        &["--slope", "0.7"],
        &["--slopes", "0.1:"],
        &["--slopes", "0:0.1:0"],
        &["--slopes", "0.01:0.08"],
        &["--slopes", "0,0.9"],
        &["--domain", "233"],
        &["--run-id", "../escape"],
        &["--params-file", "/nonexistent/params.yaml"],
        &["--frobnicate"],
        &["--seed"],
        // The nodes' own limits: the supervisor's episode_secs [0.01, 3600],
        // episodes [1, 1e6], the int64 seed.
        &["--episode-secs", "0.001"],
        &["--episodes", "1000001"],
        &["--seed", "9223372036854775808"],
        &["--namespace", "run7"],
        &["--namespace", "/run7/"],
        // What YAML would read as another type, or a node would refuse after
        // all four started: a leading zero, the learner's θ range [-100, 100],
        // a schedule of more than 10000 slopes, a domain id that overflows.
        &["--episode-secs", "030"],
        &["--theta", "101,0,0,0,3,3,0,0,0"],
        &["--theta", "0,0,0,0,3,3,0,0,2e12"],
        &["--theta", "1e999,0,0,0,3,3,0,0,0"],
        &["--slopes", "0:0.5:1e-300"],
        &["--slopes", "0,NaN"],
        &["--domain", "18446744073709551616"],
        &["--domain", "0300"],
        // One slope setting: the last of the two used to win silently.
        &["--slope", "0.02", "--slopes", "0.01,0.03"],
        &["--slopes", "0.01,0.03", "--slope", "0.02"],
        // glibc's tcache holds at most 65535 blocks per size class.
        &["--malloc-tcache", "65536"],
        &["--malloc-tcache", "-1"],
    ];
    for (i, case) in cases.iter().enumerate() {
        let bags = dir.path().join(format!("bags{i}"));
        let mut args = vec!["--bags", bags.to_str().unwrap(), "--domain", "209"];
        args.extend_from_slice(case);
        let mut run = Launch::start(&args, &dir.path().join(format!("launch{i}.log")));
        let code = run.finish(Duration::from_secs(20));
        let log = run.log_text();
        assert_eq!(code, 2, "{case:?}: exit code\n{log}");
        let lines: Vec<&str> = log.lines().collect();
        assert_eq!(lines.len(), 1, "{case:?}: want one line, got {lines:?}");
        assert!(lines[0].starts_with("learn.sh: "), "{case:?}: {lines:?}");
        if let Some((file, line)) = refused.iter().find(|(f, _)| case.contains(&f.as_str())) {
            // The node's own message, naming the file and line.
            assert!(
                lines[0].contains("refuses its parameters") && lines[0].contains(&format!("{file} line {line})")),
                "{case:?}: {lines:?}"
            );
        }
        assert!(!bags.exists(), "{case:?}: {} was created", bags.display());
        assert!(
            run.group_processes().is_empty(),
            "{case:?}: processes left: {:?}",
            run.group_processes()
        );
        eprintln!("{case:?} -> exit 2: {}", lines[0]);
    }
    // A discovery range the nodes would refuse, one by one, once started.
    // And ROS 2 security, which RustDDS here does not have.
    for (var, value) in [
        ("ROS_AUTOMATIC_DISCOVERY_RANGE", "off"),
        ("ROS_AUTOMATIC_DISCOVERY_RANGE", "WIDE"),
        ("ROS_SECURITY_ENABLE", "true"),
    ] {
        let bags = dir.path().join(format!("bags_{var}_{value}"));
        let out = output_within(
            Command::new("bash")
                .arg(root().join("launch-scripts/learn.sh"))
                .args(["--bags", bags.to_str().unwrap(), "--domain", "209"])
                .env("TODDLER_BIN", require_binaries())
                .env(var, value)
                .stdin(std::process::Stdio::null()),
            Duration::from_secs(20),
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{var}={value}: {err}");
        assert!(
            err.lines().count() == 1 && err.starts_with(&format!("learn.sh: {var}")),
            "{var}={value}: {err}"
        );
        assert!(
            out.stdout.is_empty() && !bags.exists(),
            "{var}={value}: something started"
        );
    }
    // runs.sh checks its own options the same way: two runs with one id would
    // share a directory, and every slope run's slope must be valid.
    for (i, case) in [
        &["--seeds", "1,2,1"][..],
        &["--slope-runs", "0.02,0.02"],
        // learn.sh's options are checked before the bags directory is made.
        &["--episodes", "0"],
        &["--bags"],
        &["--slope-runs", ".05,+0.05"],
        &["--slope-runs", "0.02,0.9"],
        &["--seeds", "1,99999999999999999999"],
        &["-j", "18446744073709551616"],
        &["--domain-base", "18446744073709551615"],
        // A slope run follows its slope: with a schedule as well, both runs
        // ran the schedule under names of slopes they never had.
        &["--slope-runs", "0.02,0.05", "--slopes", "0.01,0.03"],
        &["--slopes", "0.01,0.03", "--slope-runs", "0.02,0.05"],
        &["--domain", "5"],
    ]
    .iter()
    .enumerate()
    {
        let bags = dir.path().join(format!("runs{i}"));
        let mut args = vec!["--bags", bags.to_str().unwrap()];
        args.extend_from_slice(case);
        let mut run = Launch::script("runs.sh", &args, &dir.path().join(format!("runs{i}.log")));
        let code = run.finish(Duration::from_secs(20));
        let log = run.log_text();
        assert_eq!(code, 2, "runs.sh {case:?}: exit code\n{log}");
        assert!(
            log.starts_with("runs.sh: ") && log.lines().count() == 1,
            "{case:?}: {log}"
        );
        assert!(!bags.exists(), "runs.sh {case:?}: {} was created", bags.display());
        eprintln!("runs.sh {case:?} -> exit 2: {}", log.trim());
    }
    // A valid command line passes the same checks (--check-only stops there),
    // and a params file's seed is fine with --seed (which overrides it),
    // --run-id (which names the run), or when it is the seed the directory
    // is named after.
    let seed1 = dir.path().join("seed1.yaml");
    std::fs::write(&seed1, "/**:\n  ros__parameters:\n    seed: 1 # as learn.sh's\n").unwrap();
    let seed1 = seed1.to_str().unwrap();
    for (file, extra) in [
        (seeded, &["--seed", "5"][..]),
        (seeded, &["--run-id", "five"]),
        (seed1, &[]),
    ] {
        let mut args = vec!["--params-file", file, "--check-only"];
        args.extend_from_slice(extra);
        let mut run = Launch::start(&args, &dir.path().join("seeded.log"));
        assert_eq!(
            run.finish(Duration::from_secs(20)),
            0,
            "{file} {extra:?}: {}",
            run.log_text()
        );
    }
    let bags = dir.path().join("valid");
    let mut run = Launch::start(
        &[
            "--bags",
            bags.to_str().unwrap(),
            "--slopes",
            "0.01:0.08:0.01",
            "--theta",
            "1,2,3,4,5,6,7,8,-78678.5", // a learned run's critic weight θ9
            "--episodes",
            "08",
            "--domain",
            "0200",
            "--check-only",
        ],
        &dir.path().join("valid.log"),
    );
    assert_eq!(run.finish(Duration::from_secs(20)), 0, "{}", run.log_text());
    assert!(!bags.exists());
}

/// (7b) What a run's parameters come from, in rcl's order: learn.sh's
/// defaults, overridden by a `--params-file`, overridden by learn.sh's own
/// options. A wildcard section (`/**`) sets a parameter on the nodes that
/// declare it and no other (`control_period` on the three that step). The bags directory may contain a space, " #"
/// and ": " (which YAML would cut or split), the run id may look like a
/// YAML boolean. ROS_DOMAIN_ID 221.
#[test]
fn a_params_file_overrides_the_defaults_and_options_override_the_file() {
    let _serial = serial();
    require_binaries();
    let dir = tmp("params");
    let params = params_file(
        dir.path(),
        "/**:\n  ros__parameters:\n    episodes: 2\n    control_period: 0.02\n    theta_init: [0, 0, 0, 0, 3, 3, 0, 0, 0.25]\n\
         supervisor:\n  ros__parameters:\n    episode_secs: 2.0\n",
    );
    let bags = dir.path().join("my bags #1: it's");
    let mut run = Launch::start(
        &[
            "--bags",
            bags.to_str().unwrap(),
            "--run-id",
            "true",
            "--params-file",
            params.to_str().unwrap(),
            "--episode-secs",
            "0.5",
            "--domain",
            "221",
        ],
        &dir.path().join("launch.log"),
    );
    assert_eq!(run.finish(RUN_LIMIT), 0, "{}", run.log_text());
    assert_eq!(
        file_names(&bags.join("true")),
        [
            "episode_0000.mcap",
            "episode_0001.mcap",
            "learner_checkpoint.json",
            "run.json",
            "summary.jsonl"
        ],
        "the run, bags and checkpoint in <bags>/<run id>"
    );
    let rows = read_summary(&bags.join("true"));
    assert_eq!(rows.len(), 2, "episodes: the file's 2, not learn.sh's default 100");
    for r in &rows {
        assert_eq!(
            r["steps"], 25,
            "episode_secs: the option's 0.5 s, not the file's 2 s, in steps of the wildcard's \
             control_period 0.02 s (nao_sim, learner and supervisor all declare it): {r}"
        );
    }
    assert_eq!(
        theta_of(&rows[0]["theta"]),
        [0.0, 0.0, 0.0, 0.0, 3.0, 3.0, 0.0, 0.0, 0.25],
        "theta_init from the wildcard section (no update yet)"
    );
}

/// (7b') A `control_period` set on one node only (nao_sim's section of the
/// params file) used to leave every sample unanswered and every attempt
/// aborted, without end; now the supervisor compares the nodes' periods with
/// its own before the first episode and the run stops, naming the node and
/// both values, with no bag written; so does a misspelt name in a wildcard
/// section, which every node would ignore, a seed the run is not named
/// after (a value a node refuses stops learn.sh before any node starts:
/// test 7).
/// ROS_DOMAIN_ID 227.
#[test]
fn a_control_period_set_on_one_node_only_stops_the_run_before_its_first_episode() {
    let _serial = serial();
    require_binaries();
    let dir = tmp("period");
    // learn.sh with `yaml` as its params file into bags `name`: it fails,
    // recording nothing; returns its exit code and log.
    let refused = |name: &str, yaml: &str, extra: &[&str]| -> (i32, String) {
        let params = params_file(dir.path(), yaml);
        let bags = dir.path().join(name);
        let mut args = vec![
            "--bags",
            bags.to_str().unwrap(),
            "--params-file",
            params.to_str().unwrap(),
            "--episode-secs",
            "1",
            "--domain",
            "227",
        ];
        args.extend_from_slice(extra);
        let mut run = Launch::start(&args, &dir.path().join(format!("{name}.log")));
        let rc = run.finish(RUN_LIMIT);
        let log = run.log_text();
        assert_ne!(rc, 0, "the run must fail\n{log}");
        let recorded: Vec<String> = file_names(&bags.join("seed1"))
            .into_iter()
            .filter(|f| f.ends_with(".mcap"))
            .collect();
        assert!(recorded.is_empty(), "no episode recorded: {recorded:?}");
        (rc, log)
    };
    let (_, log) = refused(
        "bags",
        "nao_sim:\n  ros__parameters:\n    control_period: 0.02\n",
        &["--episodes", "2"],
    );
    assert!(
        log.contains("parameter 'control_period': nao_sim steps every 0.02 s, the supervisor every 0.01 s"),
        "the error names the node and both periods\n{log}"
    );
    assert!(
        !log.contains("aborted"),
        "no episode was started, so none aborted\n{log}"
    );

    // A name in a wildcard section that no node declares (each node would
    // ignore it) stops the run the same way, naming it and its line.
    let (_, log) = refused(
        "bags_typo",
        "/**:\n  ros__parameters:\n    episodes: 2\n    step_alhpa: 0.02\n",
        &[],
    );
    let typo = dir.path().join("params.yaml");
    assert!(
        log.contains(&format!(
            "'step_alhpa' (from --params-file {} line 4, section '/**') is a parameter of none of the nodes it \
             reaches (/supervisor, /learner, /nao_sim, /stability_indicator), did you mean 'step_alpha'?",
            typo.display()
        )),
        "{log}"
    );

    // A seed other than --seed's, in a YAML style learn.sh's own check does
    // not read (flow style): the supervisor names the run after it, the
    // learner keeps --seed's directory, and the supervisor refuses the split.
    let (_, log) = refused("bags_seed", "/**:\n  ros__parameters: {seed: 5, episodes: 2}\n", &[]);
    assert!(
        log.contains("the supervisor writes run seed5 to")
            && log.contains("the supervisor's seed is 5, the learner's 5"),
        "{log}"
    );
    // The learner's alone: one directory, two seeds.
    let (_, log) = refused(
        "bags_seed_learner",
        "learner:\n  ros__parameters: {seed: 5}\n",
        &["--episodes", "2"],
    );
    assert!(
        log.contains("run seed1 is named after the supervisor's seed 1, but the learner's seed is 5"),
        "{log}"
    );
}

/// (7b'') A run started again with another episode length and slope than it
/// began with (`run.json`) is refused before its next episode, naming both
/// settings with their old and new values; so is one with the same options
/// but a params file that changes a learner and a nao_sim parameter, named
/// `node.parameter`; so is one whose learner decided its first episode but
/// whose summary has no row yet; the run is left as it was, and the same settings with
/// a larger `--episodes` still extend it, and a smaller one runs nothing,
/// saying so. ROS_DOMAIN_ID 228.
#[test]
fn a_run_started_again_with_other_settings_is_refused_and_left_as_it_was() {
    let _serial = serial();
    require_binaries();
    let dir = tmp("settings");
    let base = ["--episode-secs", "1", "--domain", "228"];
    let run_dir = run_ok(dir.path(), &[&base[..], &["--episodes", "1"]].concat(), "seed1");
    let snapshot = || -> Vec<(String, Vec<u8>)> {
        file_names(&run_dir)
            .into_iter()
            .map(|n| {
                let bytes = std::fs::read(run_dir.join(&n)).unwrap();
                (n, bytes)
            })
            .collect()
    };
    let before = snapshot();
    let bags = dir.path().join("bags");
    let mut other = Launch::start(
        &[
            "--bags",
            bags.to_str().unwrap(),
            "--episodes",
            "2",
            "--episode-secs",
            "2",
            "--slope",
            "0.05",
            "--domain",
            "228",
        ],
        &dir.path().join("other.log"),
    );
    let rc = other.finish(RUN_LIMIT);
    let log = other.log_text();
    assert_ne!(rc, 0, "{log}");
    assert!(
        log.contains("was started with other settings (episode_secs 1.0 → 2.0, slopes [0.0] → [0.05])"),
        "{log}"
    );
    assert!(before == snapshot(), "the refused start changed the run directory");

    let params = params_file(
        dir.path(),
        "learner:\n  ros__parameters:\n    step_alpha: 0.02\nnao_sim:\n  ros__parameters:\n    kp: 12.5\n",
    );
    let mut other = Launch::start(
        &[
            &base[..],
            &[
                "--bags",
                bags.to_str().unwrap(),
                "--episodes",
                "2",
                "--params-file",
                params.to_str().unwrap(),
            ],
        ]
        .concat(),
        &dir.path().join("other_params.log"),
    );
    let rc = other.finish(RUN_LIMIT);
    let log = other.log_text();
    assert_ne!(rc, 0, "{log}");
    assert!(
        log.contains("was started with other settings (") && log.contains("learner.step_alpha 0.01 → 0.02"),
        "{log}"
    );
    assert!(log.contains("nao_sim.kp ") && log.contains(" → 12.5"), "{log}");
    assert!(before == snapshot(), "the refused start changed the run directory");

    // A stop between the learner's first decision and its summary row
    // leaves a checkpoint and no row: the run is under way all the same.
    let summary = run_dir.join("summary.jsonl");
    let rows = std::fs::read(&summary).unwrap();
    std::fs::write(&summary, b"").unwrap();
    let mut other = Launch::start(
        &[
            "--bags",
            bags.to_str().unwrap(),
            "--episodes",
            "1",
            "--episode-secs",
            "2",
            "--domain",
            "228",
        ],
        &dir.path().join("no_row.log"),
    );
    let rc = other.finish(RUN_LIMIT);
    let log = other.log_text();
    assert_ne!(rc, 0, "{log}");
    assert!(
        log.contains("was started with other settings (episode_secs 1.0 → 2.0)"),
        "{log}"
    );
    std::fs::write(&summary, rows).unwrap();
    assert!(before == snapshot(), "the refused start changed the run directory");

    let run_dir = run_ok(dir.path(), &[&base[..], &["--episodes", "2"]].concat(), "seed1");
    assert_eq!(read_summary(&run_dir).len(), 2, "the same settings extend the run");
    // A smaller cap runs nothing, and says why.
    let files = file_names(&run_dir);
    let mut smaller = Launch::start(
        &[&base[..], &["--bags", bags.to_str().unwrap(), "--episodes", "1"]].concat(),
        &dir.path().join("smaller.log"),
    );
    let rc = smaller.finish(RUN_LIMIT);
    let log = smaller.log_text();
    assert_eq!(rc, 0, "{log}");
    assert!(
        log.contains("run seed1 already has 2 episodes, more than the episode cap 1"),
        "{log}"
    );
    assert_eq!(read_summary(&run_dir).len(), 2, "{log}");
    assert_eq!(file_names(&run_dir), files, "{log}");
}

/// The lines a terminal shows for `out` (what learn.sh printed to a pty):
/// carriage return, line feed, cursor up and down (`ESC[nA`, `ESC[nB`) and
/// line erase (`ESC[K` to the end, `ESC[2K` all) and wrapping at `width`
/// columns as a VT100 does them (indicatif pads a line it prints above the
/// bar to the width and counts on the wrap); colours and other control
/// sequences are dropped.
fn terminal_lines(out: &str, width: usize) -> Vec<String> {
    let mut rows: Vec<Vec<char>> = vec![Vec::new()];
    let (mut row, mut col) = (0usize, 0usize);
    let mut chars = out.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\r' => col = 0,
            '\n' => {
                row += 1;
                if rows.len() <= row {
                    rows.push(Vec::new());
                }
            }
            '\x1b' if chars.peek() == Some(&'[') => {
                chars.next();
                let mut arg = String::new();
                let cmd = loop {
                    match chars.next() {
                        Some(c) if c.is_ascii_digit() || c == ';' || c == '?' => arg.push(c),
                        other => break other,
                    }
                };
                let n = arg.parse::<usize>().unwrap_or(1);
                match (cmd, arg.as_str()) {
                    (Some('A'), _) => row = row.saturating_sub(n),
                    (Some('B'), _) => {
                        row += n;
                        while rows.len() <= row {
                            rows.push(Vec::new());
                        }
                    }
                    (Some('K'), "" | "0") => rows[row].truncate(col),
                    (Some('K'), "2") => rows[row].clear(),
                    _ => {}
                }
            }
            c if c.is_control() => {}
            c => {
                if col >= width {
                    row += 1;
                    col = 0;
                    if rows.len() <= row {
                        rows.push(Vec::new());
                    }
                }
                let line = &mut rows[row];
                if line.len() < col {
                    line.resize(col, ' ');
                }
                if col < line.len() {
                    line[col] = c;
                } else {
                    line.push(c);
                }
                col += 1;
            }
        }
    }
    rows.into_iter().map(|r| r.into_iter().collect()).collect()
}

/// On a terminal (`script` gives learn.sh an 80-column pty), what a user
/// sees: every log line of the nodes and of learn.sh starts its own line,
/// with no piece of the supervisor's progress bar before it, and one bar
/// is left at the end, not a stale copy of it above each line written while
/// it was drawn.
/// ROS_DOMAIN_ID 199 (every other id in 197..=232 is taken).
#[test]
fn on_a_terminal_log_lines_and_the_progress_bar_keep_to_their_own_lines() {
    let _serial = serial();
    let bin = require_binaries();
    // 80 columns, and 40, where the bar's narrow form must fit.
    for width in [80, 40] {
        let dir = tmp("tty");
        let cmd = format!(
            "stty cols {width} rows 24; bash {} --episodes 3 --episode-secs 1 --domain 199 --no-idle-poll --bags {}",
            root().join("launch-scripts/learn.sh").display(),
            dir.path().join("bags").display()
        );
        let out = output_within(
            Command::new("script")
                .args(["--quiet", "--return", "--command", &cmd, "/dev/null"])
                .env("TODDLER_BIN", &bin)
                .env("TERM", "xterm")
                .env_remove("ROS_AUTOMATIC_DISCOVERY_RANGE")
                .stdin(std::process::Stdio::null()),
            RUN_LIMIT,
        );
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "learn.sh under script: {:?}\n{text}", out.status);
        let lines = terminal_lines(&text, width);
        let shown = lines.join("\n");
        for tag in [
            "[nao_sim] ",
            "[learner] ",
            "[stability_indicator] ",
            "[supervisor] ",
            "[launch] ",
        ] {
            let with_tag: Vec<&String> = lines.iter().filter(|l| l.contains(tag)).collect();
            assert!(
                !with_tag.is_empty(),
                "{width} columns: no {tag}line on the terminal:\n{shown}"
            );
            for l in with_tag {
                assert!(
                    l.starts_with(tag),
                    "{width} columns: a {tag}line does not start its own line: {l:?}\n{shown}"
                );
            }
        }
        // The supervisor's own lines are named, as the others are (its
        // "node … up" line comes before its bar exists; at 80 columns it
        // fits one row).
        assert!(
            width < 80
                || lines
                    .iter()
                    .any(|l| l.starts_with("[supervisor] ") && l.contains("node /supervisor up")),
            "{width} columns:\n{shown}"
        );
        let episode_rows = lines.iter().filter(|l| l.contains("slope +0.000 steps")).count();
        assert_eq!(
            episode_rows, 3,
            "{width} columns: episode lines on the terminal:\n{shown}"
        );
        // One bar is left on the terminal, as it ended (a line glued to it
        // fails the tag check above): no stale copy of it, or of its first
        // row, between the lines written while it was drawn.
        let bars: Vec<&String> = lines.iter().filter(|l| l.contains(" ETA ")).collect();
        assert_eq!(
            bars.len(),
            1,
            "{width} columns: progress bars on the terminal:\n{shown}"
        );
        assert!(bars[0].contains("3/3 ETA"), "{width} columns: {:?}\n{shown}", bars[0]);
        assert_eq!(read_summary(&dir.path().join("bags/seed1")).len(), 3);
    }
}

/// (7c) `--namespace /run7` moves every node and topic of the run (as
/// `-r __ns:=` does) but `/clock`, which is global in ROS: the bag records
/// every topic under the namespace at the expected count, `/clock` included,
/// is complete, and passes the bag validators (`--namespace /run7`).
/// ROS_DOMAIN_ID 222.
#[test]
fn a_namespaced_run_records_its_topics_and_the_global_clock() {
    let _serial = serial();
    require_binaries();
    let dir = tmp("ns");
    let run = run_ok(
        dir.path(),
        &[
            "--episodes",
            "1",
            "--episode-secs",
            "1",
            "--namespace",
            "/run7",
            "--domain",
            "222",
        ],
        "seed1",
    );
    let rows = read_summary(&run);
    assert_eq!(rows.len(), 1);
    let bag = Bag::open(&run.join("episode_0000.mcap"));
    let mut got: BTreeMap<String, u64> = BTreeMap::new();
    for (t, ..) in bag.messages() {
        *got.entry(t).or_default() += 1;
    }
    let want: BTreeMap<String, u64> = expected_counts(rows[0]["steps"].as_u64().unwrap())
        .into_iter()
        .map(|(t, n)| (if t == "/clock" { t } else { format!("/run7{t}") }, n))
        .collect();
    assert_eq!(got, want, "per-topic counts of a namespaced run");
    assert_eq!(bag.end_meta("complete").as_deref(), Some("true"));
    // The viewers' decoders read it, and its robot model is whole under the
    // namespace.
    let expect = want
        .iter()
        .map(|(t, n)| format!("{t}={n}"))
        .collect::<Vec<_>>()
        .join(",");
    let out = output_within(
        Command::new("bash")
            .arg(root().join("tests/bags/run.sh"))
            .arg(&bag.path)
            .args(["--expect", &expect, "--namespace", "/run7"]),
        Duration::from_secs(900),
    );
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.status.success() && text.contains("OK check_urdf_tf"),
        "tests/bags/run.sh --namespace /run7:\n{text}"
    );
}

/// (8) `runs.sh -j 2`: two seeds at once, each a full learn.sh run on its
/// own ROS domain (212, 213) and, with two or more CPUs allowed, pinned to a
/// CPU of its own (every node of a run shares it). Seed 1's run is the same
/// run as learn.sh alone gives (seed 1 once more on domain 214), and the two
/// seeds' runs differ.
#[test]
fn runs_sh_runs_seeds_in_parallel_on_their_own_domains_and_cpus() {
    let _serial = serial();
    require_binaries();
    let dir = tmp("runs");
    let bags = dir.path().join("bags");
    let args = ["--episodes", "2", "--episode-secs", "4"];
    let mut all = vec![
        "-j",
        "2",
        "--seeds",
        "1,2",
        "--domain-base",
        "212",
        "--bags",
        bags.to_str().unwrap(),
    ];
    all.extend_from_slice(&args);
    let mut runs = Launch::script("runs.sh", &all, &dir.path().join("runs.log"));
    // Both runs' nao_sim, as seen while they run: pid -> CPUs allowed.
    let seen: BTreeMap<i32, String> = runs
        .nodes_until_exit(RUN_LIMIT)
        .into_iter()
        .filter(|(_, n)| n.name == "nao_sim")
        .map(|(pid, n)| (pid, n.cpus))
        .collect();
    let code = runs.finish(Duration::from_secs(1));
    let log = runs.log_text();
    assert_eq!(code, 0, "runs.sh exited {code}\n{log}");
    assert!(log.contains("[runs] 2 runs, 0 failed"), "{log}");

    let allowed = toddler_tests::cpus_allowed(std::process::id() as i32).unwrap();
    let two_cpus = allowed.contains(['-', ',']);
    for (seed, domain) in [(1, 212), (2, 213)] {
        let line = log
            .lines()
            .find(|l| l.starts_with(&format!("[runs] seed{seed} on ROS_DOMAIN_ID={domain}")))
            .unwrap_or_else(|| panic!("no start line for seed {seed} on domain {domain}:\n{log}"));
        assert_eq!(line.contains(", CPU "), two_cpus, "{line} (CPUs allowed: {allowed})");
        let run_log = std::fs::read_to_string(bags.join(format!("seed{seed}.log"))).unwrap();
        assert!(
            run_log.contains(&format!("ROS_DOMAIN_ID={domain}")),
            "seed {seed}:\n{run_log}"
        );
    }
    assert_eq!(seen.len(), 2, "want both runs' nao_sim seen running: {seen:?}");
    if two_cpus {
        let cpus: Vec<&String> = seen.values().collect();
        assert!(
            cpus.iter().all(|c| c.parse::<u32>().is_ok()) && cpus[0] != cpus[1],
            "want each run pinned to a CPU of its own: {seen:?}"
        );
    }

    let strip = |rows| without(rows, &["wall_secs"]);
    let seed1 = strip(read_summary(&bags.join("seed1")));
    let seed2 = strip(read_summary(&bags.join("seed2")));
    assert_eq!(seed1.len(), 2);
    assert_eq!(seed2.len(), 2);
    assert_ne!(seed1, seed2, "seeds 1 and 2 gave the same run");
    let mut alone_args = vec!["--seed", "1", "--run-id", "seed1-alone", "--domain", "214"];
    alone_args.extend_from_slice(&args);
    let alone = strip(read_summary(&run_ok(dir.path(), &alone_args, "seed1-alone")));
    assert_eq!(seed1, alone, "seed 1 under runs.sh differs from seed 1 alone");
}

/// (8b) Placement of a lone run: with two or more CPUs allowed, learn.sh puts
/// nao_sim and the learner on the first CPU, and on Linux 6.12 or later
/// stability_indicator, with a 100 us scheduler slice, and the supervisor on
/// the second (on an older kernel the indicator on the first)
/// (ROS_DOMAIN_ID 223); with `--no-pin` every node keeps the CPUs learn.sh
/// had and the kernel's slice (224). Both runs give the same summary.
#[test]
fn learn_sh_places_nao_sim_and_the_learner_on_one_cpu_and_the_indicator_and_supervisor_on_another() {
    let _serial = serial();
    require_binaries();
    let dir = tmp("placement");
    let bags = dir.path().join("bags");
    let allowed = toddler_tests::cpus_allowed(std::process::id() as i32).unwrap();
    // The CPUs learn.sh may place nodes on: the affinity `taskset -pc` reports
    // (online CPUs only), "0-3,6" -> 0 1 2 3 6; none without taskset.
    let affinity = Command::new("taskset")
        .args(["-pc", &std::process::id().to_string()])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    let list = affinity
        .as_deref()
        .and_then(|a| a.rsplit_once(": "))
        .map_or("", |(_, l)| l);
    let cpus: Vec<String> = list
        .split(',')
        .filter(|r| !r.is_empty())
        .flat_map(|r| match r.split_once('-') {
            Some((a, b)) => (a.parse::<u32>().unwrap()..=b.parse().unwrap())
                .map(|c| c.to_string())
                .collect(),
            None => vec![r.to_string()],
        })
        .collect();
    let placed = |extra: &[&str], domain: &str, run_id: &str| {
        let mut run = two_short_episodes(dir.path(), domain, run_id, extra);
        // Each node's CPUs and slice, as seen while it runs.
        let seen: BTreeMap<String, (String, Option<u64>)> = run
            .nodes_until_exit(RUN_LIMIT)
            .into_values()
            .map(|n| (n.name, (n.cpus, n.slice_ns)))
            .collect();
        let code = run.finish(Duration::from_secs(1));
        assert_eq!(code, 0, "learn.sh {extra:?} exited {code}\n{}", run.log_text());
        assert_eq!(seen.len(), 4, "want all four nodes seen running: {seen:?}");
        (
            seen,
            run.log_text(),
            without(read_summary(&bags.join(run_id)), &["wall_secs"]),
        )
    };

    const SLICE_NS: u64 = 100_000;
    let slices = toddler_tests::kernel_at_least(6, 12);
    let (seen, log, pinned_rows) = placed(&[], "223", "pinned");
    if cpus.len() > 1 {
        let indicator_cpu = if slices { &cpus[1] } else { &cpus[0] };
        for (n, cpu) in [
            ("nao_sim", &cpus[0]),
            ("learner", &cpus[0]),
            ("stability_indicator", indicator_cpu),
            ("supervisor", &cpus[1]),
        ] {
            assert_eq!(seen[n].0, *cpu, "{n} on CPU {cpu}: {seen:?}");
            let want_slice = slices && n == "stability_indicator";
            assert_eq!(seen[n].1 == Some(SLICE_NS), want_slice, "{n}'s slice: {seen:?}");
        }
        let said = if slices {
            format!(
                "stability_indicator and supervisor on CPU {} (stability_indicator with a 100 us scheduler slice)",
                cpus[1]
            )
        } else {
            format!("supervisor on CPU {}", cpus[1])
        };
        assert!(log.contains(&said), "want {said:?} in\n{log}");
    } else {
        assert!(
            seen.values().all(|(c, _)| *c == allowed),
            "one CPU: nothing to place: {seen:?}"
        );
    }
    let (seen, log, free_rows) = placed(&["--no-pin"], "224", "free");
    assert!(
        seen.values().all(|(c, s)| *c == allowed && *s != Some(SLICE_NS)),
        "--no-pin: {seen:?} (allowed {allowed})"
    );
    assert!(!log.contains(" on CPU ") && !log.contains("scheduler slice"), "{log}");
    assert_eq!(pinned_rows, free_rows, "placement changed the run");
}

/// learn.sh holds a 0 us CPU latency request on `/dev/cpu_dma_latency`
/// (idle CPUs poll) while its run lasts, from a helper in its own process
/// group that is gone when it exits; with `--no-idle-poll` nothing holds it.
/// Where the device is not writable (not root) the run says so and holds
/// nothing. ROS_DOMAIN_ID 213 (the two runs one after the other).
#[test]
fn learn_sh_holds_idle_poll_while_its_run_lasts_and_no_idle_poll_holds_none() {
    let _serial = serial();
    require_binaries();
    let dir = tmp("idle-poll");
    const DEVICE: &str = "/dev/cpu_dma_latency";
    let writable = std::fs::OpenOptions::new().write(true).open(DEVICE).is_ok();
    // The group's processes with the device open.
    let holders = |run: &Launch| -> Vec<(i32, String)> {
        run.group_processes()
            .into_iter()
            .filter(|(pid, _)| {
                std::fs::read_dir(format!("/proc/{pid}/fd")).is_ok_and(|fds| {
                    fds.flatten()
                        .any(|fd| std::fs::read_link(fd.path()).is_ok_and(|l| l == Path::new(DEVICE)))
                })
            })
            .collect()
    };
    // The latency the kernel holds CPUs to: the least of all requests.
    let effective = || {
        let b = std::fs::read(DEVICE).expect("read the CPU latency target");
        i32::from_ne_bytes(b[..4].try_into().unwrap())
    };
    // Runs learn.sh, watching it from its nodes' start to its exit: the
    // holders seen (with the latency target each time) and the log.
    let watched = |extra: &[&str], run_id: &str| {
        let mut run = two_short_episodes(dir.path(), "213", run_id, extra);
        let mut seen = Vec::new();
        let since = Instant::now();
        while run.try_wait().is_none() && since.elapsed() < RUN_LIMIT {
            let nodes = run.node_pids();
            if nodes.len() == 4 {
                let h = holders(&run);
                let target = (writable && !h.is_empty()).then(effective);
                // Kept only if the same nodes still run: at the run's end the
                // holder goes a few ms after the last node.
                if run.node_pids() == nodes {
                    seen.push((h, target));
                }
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let code = run.finish(Duration::from_secs(1));
        assert_eq!(code, 0, "learn.sh {extra:?} exited {code}\n{}", run.log_text());
        assert!(
            !seen.is_empty(),
            "the nodes were never seen running\n{}",
            run.log_text()
        );
        let after = holders(&run);
        assert!(after.is_empty(), "still holding {DEVICE} after the run: {after:?}");
        (seen, run.log_text())
    };

    let (seen, log) = watched(&[], "poll");
    if writable {
        for (h, target) in &seen {
            assert_eq!(h.len(), 1, "one holder while the nodes run: {seen:?}");
            assert_eq!(h[0].1, "tail", "the holder is the helper, not a node: {h:?}");
            assert_eq!(*target, Some(0), "CPUs held to 0 us while the run lasts");
        }
        assert!(log.contains("idle CPUs poll"), "{log}");
    } else {
        assert!(seen.iter().all(|(h, _)| h.is_empty()), "{seen:?}");
        assert!(log.contains(&format!("{DEVICE} is not writable")), "{log}");
    }

    let (seen, log) = watched(&["--no-idle-poll"], "halt");
    assert!(
        seen.iter().all(|(h, _)| h.is_empty()),
        "--no-idle-poll holds nothing: {seen:?}"
    );
    assert!(!log.contains("idle CPUs"), "{log}");
}

/// (9) SIGTERM to `runs.sh` alone, while two runs are each mid-episode
/// (ROS_DOMAIN_ID 215, 216): runs.sh stops both learn.sh runs, every process
/// is gone within 5 s, runs.sh exits 130, and both open bags are finished
/// and marked interrupted.
#[test]
fn sigterm_to_runs_sh_stops_every_run_and_finishes_their_bags() {
    let _serial = serial();
    require_binaries();
    let dir = tmp("runs-term");
    let bags = dir.path().join("bags");
    let mut runs = Launch::script(
        "runs.sh",
        &[
            "-j",
            "2",
            "--seeds",
            "1,2",
            "--domain-base",
            "215",
            "--bags",
            bags.to_str().unwrap(),
            "--episodes",
            "2",
            "--episode-secs",
            "120",
        ],
        &dir.path().join("runs.log"),
    );
    let parts = ["seed1", "seed2"].map(|r| bags.join(r).join("episode_0000.mcap.part"));
    let ok = wait_for(Duration::from_secs(60), || {
        parts.iter().all(|p| file_size(p) > 600_000) || runs.try_wait().is_some()
    });
    assert!(
        ok && runs.try_wait().is_none(),
        "the runs never got going\n{}",
        runs.log_text()
    );
    let nodes = runs.node_pids();
    assert_eq!(nodes.len(), 8, "node processes of both runs: {nodes:?}");

    runs.signal_script(libc::SIGTERM);
    let gone = wait_for(Duration::from_secs(5), || {
        runs.try_wait().is_some() && runs.group_processes().is_empty()
    });
    assert!(
        gone,
        "still running 5 s after SIGTERM: {:?}\n{}",
        runs.group_processes(),
        runs.log_text()
    );
    assert_eq!(runs.try_wait().unwrap().code(), Some(130), "{}", runs.log_text());
    for run in ["seed1", "seed2"] {
        let bag = assert_interrupted_bag(&bags.join(run));
        assert!(bag.summary().stats.is_some(), "{run}: no statistics in the summary");
    }
}
