//! One run of the experiment over DDS: the episode lifecycle of
//! docs/protocol.md, the recorder, the run summary and the progress bar.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use ros2_client::parameters::raw::{ParameterType, ParameterValue};
use ros2_client::qos::History;
use ros2_client::rcl_interfaces::{
    GetParametersRequest, GetParametersResponse, ListParametersRequest, ListParametersResponse,
};
use ros2_client::{Client, Publisher, Subscription};
use rustdds::RTPSEntity;
use toddler_bag::EpisodeBag;
use toddler_kit::waiter::Waiter;
use toddler_kit::{Kit, KitError, qos};
use toddler_msgs::cdr::{from_cdr, to_cdr};
use toddler_msgs::ros::Time;
use toddler_msgs::{EpisodeEvent, EpisodeSummary, GroundTruth, PolicyUpdate, ResetRequest, ResetResponse, StepReward};
use toddler_supervisor::SupervisorConfig;
use toddler_supervisor::recording::{self, Dedup, Kind, Reorder, TOPICS, TopicSpec, shows_ground_at, stamp_ns};
use toddler_supervisor::schedule::Position;
use toddler_supervisor::settings::RunSettings;
use toddler_supervisor::summary::{EpisodeRow, RunSummary};

use crate::raw::{RawReader, raw_reader};

/// A service request is repeated while the server does not answer: first
/// after this (a request sent before the client and the server have found
/// each other is lost), then at twice the previous interval, up to
/// [`REQUEST_RESEND`].
const FIRST_RESEND: Duration = Duration::from_millis(100);
const REQUEST_RESEND: Duration = Duration::from_secs(2);
/// How long the recorder waits for the last samples of an episode.
const RECORD_GRACE: Duration = Duration::from_secs(3);
/// Retries of one episode before the run gives up.
const MAX_ATTEMPTS: u32 = 5;
/// How long a run under way waits before an episode for another supervisor
/// on its domain to go (a second run started there stops within seconds).
const ALONE_WAIT: Duration = Duration::from_secs(30);
/// How often an episode under way looks for another supervisor (a copy of
/// discovery's writer list; the run stays in lockstep meanwhile).
const OTHER_LOOK: Duration = Duration::from_millis(50);
/// How long an episode must have stalled before a new participant writing a
/// lockstep topic is taken for a restarted node: steps take well under a
/// millisecond, and a second run's nodes appearing on the domain stall
/// nothing.
const RESTART_STALL: Duration = Duration::from_secs(1);
/// How often the per-step topics are drained while an episode runs. They
/// wake nothing: one wake-up per sample (about ten per step) cost the
/// lockstep more CPU than the recording itself, and only the episode's end
/// needs noticing, which this delays by at most one poll.
pub const WATCH_POLL: Duration = Duration::from_millis(5);
/// Reader-side history of the per-step topics: twice RustDDS's reliable
/// send window (`DEFAULT_WRITER_MAX_SAMPLES`, 8192), the most samples a
/// writer can get ahead of this reader. After the supervisor stalled, what
/// had queued up arrives at once, and the repair of what its socket dropped
/// releases everything received behind the gap, while new samples come in;
/// a history of one window (or 4096 before) let the reader's cache evict the
/// oldest of them before the recorder took them when it was stopped again
/// meanwhile (test 4d on a fast VM).
const PER_STEP_DEPTH: usize = 16384;
/// How many control steps behind the newest complete step the recorder
/// writes what it holds (see `Reorder`): a step's samples are all in once
/// every per-step topic has gone a step further; `sim_status`, which comes
/// every `status_every` steps, after the next step's samples, is waited for
/// on its own (`Dedup::complete_before`); the ten are a margin.
const HOLD_STEPS: f64 = 10.0;
/// Most payload the recorder holds: past it (a per-step topic that stopped
/// while the others went on), it writes what the fastest topic has passed,
/// and the stalled topic's samples go out late.
const HOLD_MAX_BYTES: usize = 64 << 20;

/// What becomes of a finished bag's file.
enum Close {
    /// A finished episode: it keeps the episode's name.
    Done,
    /// An aborted attempt: `episode_NNNN.attemptK.aborted.mcap`.
    Aborted { episode: u32, attempt: u32 },
    /// The run stopped during the episode: `episode_NNNN.interrupted.mcap`.
    Interrupted,
}

enum Outcome {
    Done(Box<EpisodeRow>),
    Aborted(String),
    Interrupted,
}

/// What an episode in progress has seen so far.
#[derive(Default)]
struct Seen {
    last_reward: Option<StepReward>,
    distance: f64,
    summary: Option<EpisodeSummary>,
    policy: Option<PolicyUpdate>,
}

impl Seen {
    /// Where the attempt has got to: the stamp of its last reward and the
    /// steps done (the episode's start and 0 before the first).
    fn reached(&self, start: Time) -> (Time, u32) {
        self.last_reward
            .as_ref()
            .map_or((start, 0), |r| (r.header.stamp, r.step + 1))
    }
}

/// The nodes whose parameters make the experiment too.
const PARAM_NODES: [&str; 3] = ["nao_sim", "learner", "stability_indicator"];

/// A topic each lockstep node writes every step: a new participant writing
/// it while the episode has stalled is that node restarted (learn.sh
/// respawns a node that died), and the attempt is lost.
const LOCKSTEP_WRITERS: [(&str, &str); 3] = [
    ("joint_states", "nao_sim"),
    ("joint_commands", "learner"),
    ("reward", "stability_indicator"),
];

/// A node's `list_parameters` and `get_parameters` services.
struct NodeParams {
    list: Client<ListParametersRequest, ListParametersResponse>,
    get: Client<GetParametersRequest, GetParametersResponse>,
}

impl NodeParams {
    fn new(kit: &mut Kit, waiter: &mut Waiter, node: &str) -> Result<Self, KitError> {
        let mut list = kit.client(&format!("{node}/list_parameters"), "rcl_interfaces/srv/ListParameters")?;
        waiter.register(&mut list)?;
        let mut get = kit.client(&format!("{node}/get_parameters"), "rcl_interfaces/srv/GetParameters")?;
        waiter.register(&mut get)?;
        Ok(NodeParams { list, get })
    }
}

type NodeValues = BTreeMap<String, BTreeMap<String, ParameterValue>>;

/// Field order is drop order: every reader and writer goes before the
/// node kit that owns the DDS participant.
pub struct Run {
    cfg: SupervisorConfig,
    waiter: Waiter,
    events: Publisher<EpisodeEvent>,
    /// Everyone's `episode` events: one from another writer during an
    /// episode means another run's supervisor took part in it.
    all_events: Subscription<EpisodeEvent>,
    another_took_part: bool,
    /// Another supervisor on the domain was logged, and is still there.
    other_noted: bool,
    /// When the episode under way last looked for another supervisor.
    other_looked: Instant,
    /// An endpoint of every participant discovery knew when the attempt
    /// under way began.
    known: Vec<rustdds::GUID>,
    reset: Client<ResetRequest, ResetResponse>,
    /// The parameter services of [`PARAM_NODES`], in that order: their
    /// parameters go into run.json, nao_sim's and the learner's
    /// `control_period` must be the supervisor's, and the learner's
    /// `theta_init` is θ at the start of a fresh run (the first bag's
    /// metadata).
    params: [NodeParams; 3],
    theta_init: Option<Vec<f64>>,
    /// nao_sim's `status_every` in simulated ns, less half a step: the
    /// recorder holds what the next `sim_status` may still precede
    /// (`Dedup::complete_before`).
    status_every_ns: Option<u64>,
    /// Raw readers: every recorded topic, or (without recording) the topics
    /// the lifecycle watches (`WATCHED`).
    readers: Vec<(TopicSpec, String, RawReader)>,
    latched: HashMap<&'static str, Vec<u8>>,
    dedup: Dedup,
    /// What the recorder has read and not yet written, in the bag's order.
    held: Reorder,
    /// Log time for recorded messages without a stamp (the episode's start).
    start_ns: u64,
    bag: Option<EpisodeBag>,
    /// The open bag still lacks `robot_description` and `tf_static`: they
    /// are written once nao_sim's `tf_static` shows this episode's ground
    /// (after the reset), and nothing is written before them.
    latched_due: bool,
    summary: RunSummary,
    rows: Vec<EpisodeRow>,
    progress: ProgressBar,
    kit: Kit,
}

impl Run {
    pub fn new(mut kit: Kit, cfg: SupervisorConfig) -> Result<Self, KitError> {
        let run_dir = cfg.run_dir();
        std::fs::create_dir_all(&run_dir)
            .map_err(|e| KitError::Other(format!("cannot create run directory {}: {e}", run_dir.display())))?;
        let (summary, rows) = RunSummary::open(&run_dir).map_err(KitError::Other)?;
        let mut waiter = Waiter::new()?;
        let events = kit.publisher("episode", qos::event())?;
        let all_events = kit.subscription("episode", qos::event())?;
        let mut reset = kit.client("nao_sim/reset", "toddler_msgs/srv/Reset")?;
        waiter.register(&mut reset)?;
        let [a, b, c] = PARAM_NODES;
        let params = [
            NodeParams::new(&mut kit, &mut waiter, a)?,
            NodeParams::new(&mut kit, &mut waiter, b)?,
            NodeParams::new(&mut kit, &mut waiter, c)?,
        ];
        let mut readers = Vec::new();
        // The supervisor writes its own `episode` events into the bag itself.
        // Without recording there is no recorder: more readers would only
        // load the DDS fan-out. The watched topics are read once, raw, for
        // both the recorder and the lifecycle, so that what the supervisor
        // acts on is in the bag.
        let wanted = |t: &&TopicSpec| t.name != "episode" && (cfg.record || WATCHED.contains(&t.name));
        for spec in TOPICS.iter().filter(wanted) {
            let deep = History::KeepLast { depth: PER_STEP_DEPTH };
            let profile = match spec.kind {
                Kind::Latched => qos::latched(),
                Kind::Event => qos::event(),
                // The per-step samples may come a poll late: their writers
                // then send them a few steps at a time (RustDDS patch 9),
                // which saves the lockstep's vCPUs a datagram and a wake-up
                // of this process at nearly every step.
                Kind::PerStep if spec.name == "/clock" => qos::clock().history(deep).latency_budget(WATCH_POLL),
                Kind::PerStep => qos::sensor().history(deep).latency_budget(WATCH_POLL),
            };
            let mut reader = raw_reader(&mut kit, spec.name, spec.type_name, &profile)?;
            if spec.kind != Kind::PerStep {
                waiter.register(&mut reader)?;
            }
            readers.push((*spec, kit.names().resolve(spec.name)?, reader));
        }
        // Drawn from the first episode on (`show_progress`): a run stopped
        // before it leaves no empty bar.
        let progress = if cfg.progress {
            let pb =
                ProgressBar::with_draw_target(Some(cfg.schedule.max_episodes as u64), ProgressDrawTarget::hidden());
            // Within the terminal's width (the message is cut to what is
            // left; a narrow terminal gets no clock and no bar): a bar that
            // wraps would leave its first row behind when another node's log
            // line clears the bar's row (learn.sh).
            let narrow = console::Term::stderr()
                .size_checked()
                .is_some_and(|(_, cols)| cols < 60);
            let template = if narrow {
                "{pos}/{len} ETA {eta} {wide_msg}"
            } else {
                "{elapsed_precise} [{bar:20}] {pos}/{len} ETA {eta} {wide_msg}"
            };
            pb.set_style(
                ProgressStyle::with_template(template)
                    .expect("valid template")
                    .progress_chars("=> "),
            );
            pb
        } else {
            ProgressBar::hidden()
        };
        Ok(Run {
            kit,
            cfg,
            waiter,
            events,
            all_events,
            another_took_part: false,
            other_noted: false,
            other_looked: Instant::now(),
            known: Vec::new(),
            reset,
            params,
            theta_init: None,
            status_every_ns: None,
            readers,
            latched: HashMap::new(),
            dedup: Dedup::default(),
            held: Reorder::default(),
            start_ns: 0,
            bag: None,
            latched_due: false,
            summary,
            rows,
            progress,
        })
    }

    /// Runs the schedule to its end: `Ok(true)`; or until SIGINT/SIGTERM:
    /// `Ok(false)`.
    pub fn execute(mut self) -> Result<bool, KitError> {
        let result = self.schedule();
        if let Err(e) = &result {
            // The episode under way when the run fails keeps its recording,
            // finished, marked and named as interrupted.
            self.close_open_bag(&format!("error: {e}"));
        }
        self.end_progress(false);
        result
    }

    /// Draws the progress bar on stderr from now on, if it is a terminal and
    /// the bar is wanted.
    fn show_progress(&self) {
        if !self.cfg.progress || !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
            return;
        }
        self.progress.set_draw_target(ProgressDrawTarget::stderr());
        // Redrawn also between episodes: elapsed time, and the bar after
        // another node's log line cleared it (learn.sh).
        self.progress.enable_steady_tick(Duration::from_millis(250));
        // Our own log lines go around the bar.
        let bar = self.progress.clone();
        toddler_kit::logging::route_stderr(Some(Box::new(move |line| {
            let write = || {
                let _ = std::io::stderr().write_all(line);
            };
            if bar.is_finished() { write() } else { bar.suspend(write) }
        })));
    }

    /// Ends the bar once (drawn full when `finished`, else as it stands) and
    /// moves the terminal's cursor below it: a drawn bar leaves the cursor at
    /// its end, where the next line would be glued on.
    fn end_progress(&self, finished: bool) {
        if self.progress.is_finished() {
            return;
        }
        if finished {
            self.progress.finish();
        } else {
            self.progress.abandon();
        }
        if !self.progress.is_hidden() {
            // Not eprintln!, which panics on a terminal that hung up.
            let _ = std::io::stderr().write_all(b"\n");
        }
    }

    fn schedule(&mut self) -> Result<bool, KitError> {
        tracing::info!("{}", self.cfg.describe());
        let mut pos = Position::default();
        for row in &self.rows {
            self.cfg.schedule.advance(&mut pos, row.learning_done());
        }
        let Some(values) = self.node_parameters()? else {
            return Ok(false);
        };
        // The answers may be another run's nodes' (same domain): say that,
        // not what their parameters differ in.
        self.check_alone()?;
        self.summary.repair().map_err(KitError::Other)?;
        self.check_control_periods(&values)?;
        self.check_run_dir(&values)?;
        self.check_params_files(&values)?;
        let nodes = values
            .iter()
            .map(|(node, params)| (node.clone(), params.iter().map(|(k, v)| (k.clone(), json(v))).collect()))
            .collect();
        // check_run_dir made the learner's checkpoint directory the run's.
        let run_dir = self.cfg.run_dir();
        let started = !self.rows.is_empty() || run_dir.join(toddler_kit::LEARNER_CHECKPOINT_FILE).exists();
        RunSettings::check_or_write(&run_dir, &RunSettings::of(&self.cfg, nodes), started).map_err(KitError::Other)?;
        match values["nao_sim"].get("status_every") {
            Some(v) if v.ptype == ParameterType::INTEGER && v.int_value > 0 => {
                // Half a step short: stamps are whole ns, rounded from
                // start + steps × period, so the sum of two rounded spans can
                // pass the status's own stamp; no sample lies between steps.
                let ns = |secs: f64| (secs * 1e9).round() as u64;
                let period = self.cfg.control_period;
                self.status_every_ns = Some(ns(v.int_value as f64 * period) - ns(period / 2.0));
            }
            other => tracing::warn!(
                "nao_sim/get_parameters: no status_every in the answer ({other:?}); a sim_status \
                 repaired late may be written out of log-time order"
            ),
        }
        // θ at start goes into the first bag's metadata.
        match values["learner"].get("theta_init") {
            Some(v) if v.double_array.len() == 9 => self.theta_init = Some(v.double_array.clone()),
            other => tracing::warn!("learner/get_parameters: no theta_init in the answer ({other:?})"),
        }
        if !self.rows.is_empty() {
            tracing::info!("resuming run {} after {} episodes", self.cfg.run_id, self.rows.len());
        }
        let over_cap = self.rows.len() > self.cfg.schedule.max_episodes as usize;
        if over_cap {
            tracing::warn!(
                "run {} already has {} episodes, more than the episode cap {} (learn.sh --episodes): \
                 nothing to run; a cap does not shorten a run, it can only extend one",
                self.cfg.run_id,
                self.rows.len(),
                self.cfg.schedule.max_episodes
            );
        }
        self.progress.set_position(pos.done as u64);
        let mut under_way = false;
        while let Some(slope) = self.cfg.schedule.next_slope(&pos) {
            let episode = pos.done;
            // A run that has not begun yields to one on the domain; a run
            // under way waits for a newcomer to do so.
            if !under_way {
                self.check_alone()?;
                // From here on every other writer's event is another run's,
                // whenever it comes (between episodes too: the learner acts
                // on any START).
                self.another_run_took_part()?;
                self.another_took_part = false;
                under_way = true;
                self.show_progress();
            } else if !self.wait_alone(episode)? {
                tracing::info!("interrupted before episode {episode}");
                return Ok(false);
            }
            let mut attempt = 0;
            let row = loop {
                match self.episode(episode, attempt, slope)? {
                    Outcome::Done(row) => break row,
                    Outcome::Interrupted => {
                        tracing::info!("interrupted during episode {episode}");
                        return Ok(false);
                    }
                    Outcome::Aborted(why) => {
                        tracing::warn!("episode {episode} attempt {attempt} aborted: {why}");
                        attempt += 1;
                        if attempt >= MAX_ATTEMPTS {
                            return Err(KitError::Other(format!(
                                "episode {episode} aborted {attempt} times; last: {why}"
                            )));
                        }
                    }
                }
            };
            self.summary.append(&row).map_err(KitError::Other)?;
            self.cfg.schedule.advance(&mut pos, row.learning_done());
            let line = format!(
                "episode {:>4} slope {:+.3} steps {:>5} {:<16} dist {:+.3} m AR {:.4} GAR {} {} updates {}",
                row.episode,
                row.slope,
                row.steps,
                row.end_reason,
                row.distance,
                row.ar,
                fmt_gar(row.gar),
                if row.accepted { "accepted" } else { "kept    " },
                row.updates
            );
            if self.progress.is_hidden() {
                tracing::info!("{line}");
            } else {
                self.progress.println(&line);
            }
            self.progress.set_message(format!(
                "AR {:.3} GAR {} updates {}",
                row.ar,
                fmt_gar(row.gar),
                row.updates
            ));
            self.progress.inc(1);
            self.rows.push(*row);
        }
        self.end_progress(true);
        let unvisited = self.cfg.schedule.unvisited_at_cap(&pos);
        if !unvisited.is_empty() {
            tracing::warn!(
                "the episode cap ({}, learn.sh --episodes) ended the run before its slope schedule: \
                 {} slope(s) not run, {:?} (a larger --episodes resumes the run there)",
                self.cfg.schedule.max_episodes,
                unvisited.len(),
                unvisited
            );
        }
        // A resume with a larger --episodes extends only a run its cap ended.
        let ended_by = if over_cap {
            "nothing run: it had more episodes than the cap".to_string()
        } else {
            EpisodeRow::run_ended_by(self.rows.last(), pos.done >= self.cfg.schedule.max_episodes)
        };
        tracing::info!(
            "run {} complete: {} episodes ({ended_by}) in {}",
            self.cfg.run_id,
            self.rows.len(),
            self.cfg.run_dir().display()
        );
        Ok(true)
    }

    /// A second run on this ROS domain and namespace would answer this
    /// run's resets and take its samples and answers as its own: both runs
    /// went on, each reporting success with the other's data. Another
    /// participant writing `episode` (a second supervisor), as discovery
    /// knows it, stops a run before its first episode. A run under way waits
    /// for such a newcomer to stop (`wait_alone`), and stops only if its
    /// supervisor sent an `episode` event (`another_run_took_part`), at once
    /// during an episode, which it aborts first, or at the next episode if
    /// the event came between two. (Not two `joint_states` writers: a killed
    /// nao_sim's stay in discovery until their lease ends, beside the
    /// respawned one's.)
    fn check_alone(&self) -> Result<(), KitError> {
        match self.other_supervisors()? {
            0 => Ok(()),
            n => Err(self.another_run(&format!("{n} other supervisor(s) publish its episode events"))),
        }
    }

    /// Supervisors of other participants that discovery knows.
    fn other_supervisors(&self) -> Result<usize, KitError> {
        let dp = self.kit.context().domain_participant();
        let ours = dp.guid().prefix;
        let dds_name = format!("rt{}", self.kit.names().resolve("episode")?);
        let others: BTreeSet<_> = dp
            .discovered_writers()
            .iter()
            .filter(|w| w.publication_topic_data.topic_name == dds_name)
            .map(|w| w.writer_proxy.remote_writer_guid.prefix)
            .filter(|p| *p != ours)
            .collect();
        Ok(others.len())
    }

    /// An endpoint of each participant that discovery knows.
    fn endpoints(&self) -> Vec<rustdds::GUID> {
        let dp = self.kit.context().domain_participant();
        let writers = dp
            .discovered_writers()
            .into_iter()
            .map(|w| w.writer_proxy.remote_writer_guid);
        let readers = dp
            .discovered_readers()
            .into_iter()
            .map(|r| r.reader_proxy.remote_reader_guid);
        let mut one_each: Vec<rustdds::GUID> = Vec::new();
        for guid in writers.chain(readers) {
            if !one_each.iter().any(|k| k.prefix == guid.prefix) {
                one_each.push(guid);
            }
        }
        one_each
    }

    /// A lockstep node that a new participant stands for since the attempt
    /// began ([`LOCKSTEP_WRITERS`]), and the topic it writes.
    fn restarted_node(&self) -> Result<Option<(&'static str, &'static str)>, KitError> {
        let mut dds_names = Vec::with_capacity(LOCKSTEP_WRITERS.len());
        for (topic, node) in LOCKSTEP_WRITERS {
            dds_names.push((format!("rt{}", self.kit.names().resolve(topic)?), topic, node));
        }
        let writers = self.kit.context().domain_participant().discovered_writers();
        let new = writers.iter().find_map(|w| {
            let prefix = w.writer_proxy.remote_writer_guid.prefix;
            let (_, topic, node) = dds_names
                .iter()
                .find(|(name, ..)| *name == w.publication_topic_data.topic_name)?;
            (!self.known.iter().any(|k| k.prefix == prefix)).then_some((*node, *topic))
        });
        Ok(new)
    }

    fn another_run(&self, what: &str) -> KitError {
        KitError::Other(format!(
            "another run is on ROS_DOMAIN_ID {} (namespace {:?}): {what}, and the runs would take each other's \
             samples for their own; give each run its own domain (learn.sh --domain, runs.sh --domain-base)",
            self.kit.domain_id(),
            self.kit.names().namespace(),
        ))
    }

    /// Before a later episode: until no other supervisor is on the domain (a
    /// second run started there stops before its first episode), for at most
    /// `ALONE_WAIT`. False when interrupted.
    fn wait_alone(&mut self, episode: u32) -> Result<bool, KitError> {
        let since = Instant::now();
        while self.note_other_supervisor(&format!("episode {episode} waits until it has stopped"))? {
            if since.elapsed() > ALONE_WAIT {
                return Err(self.another_run("its supervisor stayed"));
            }
            if self.kit.shutdown().requested() {
                return Ok(false);
            }
            // Taken while its writer is there: a reader may drop the samples
            // of a writer that has gone.
            if self.another_run_took_part()? {
                return Err(self.another_run(&format!(
                    "its supervisor sent an episode event before episode {episode}"
                )));
            }
            self.kit.serve_parameters()?;
            std::thread::sleep(Duration::from_millis(20));
        }
        Ok(true)
    }

    /// Whether another supervisor is on the domain; the first time it is
    /// seen (again), says so and what the run does: `then`.
    fn note_other_supervisor(&mut self, then: &str) -> Result<bool, KitError> {
        let present = self.other_supervisors()? > 0;
        if present && !self.other_noted {
            tracing::warn!(
                "another supervisor is on ROS_DOMAIN_ID {} (a second run started there?): {then}",
                self.kit.domain_id()
            );
        }
        self.other_noted = present;
        Ok(present)
    }

    /// Whether an `episode` event of another writer has come since the run
    /// was found alone on its domain, before its first episode.
    fn another_run_took_part(&mut self) -> Result<bool, KitError> {
        let ours = self.events.gid();
        while let Some((_, info)) = self.all_events.take().map_err(|e| KitError::Dds(e.to_string()))? {
            self.another_took_part |= info.publisher_gid() != ours;
        }
        Ok(self.another_took_part)
    }

    /// Every parameter of each of [`PARAM_NODES`], by node and name, from
    /// their parameter services. `None`: interrupted while asking.
    fn node_parameters(&mut self) -> Result<Option<NodeValues>, KitError> {
        type List = fn(&mut Run) -> &mut Client<ListParametersRequest, ListParametersResponse>;
        type Get = fn(&mut Run) -> &mut Client<GetParametersRequest, GetParametersResponse>;
        let clients: [(List, Get); 3] = [
            (|r| &mut r.params[0].list, |r| &mut r.params[0].get),
            (|r| &mut r.params[1].list, |r| &mut r.params[1].get),
            (|r| &mut r.params[2].list, |r| &mut r.params[2].get),
        ];
        let mut out = NodeValues::new();
        for (node, (list, get)) in PARAM_NODES.into_iter().zip(clients) {
            let all = ListParametersRequest {
                prefixes: vec![],
                depth: 0,
            };
            let service = format!("{node}/list_parameters");
            let Some(listed) = self.call(list, &all, &service, &mut Seen::default())? else {
                return Ok(None);
            };
            let names = listed.result.names;
            let req = GetParametersRequest { names: names.clone() };
            let service = format!("{node}/get_parameters");
            let Some(got) = self.call(get, &req, &service, &mut Seen::default())? else {
                return Ok(None);
            };
            if got.values.len() != names.len() {
                return Err(KitError::Other(format!(
                    "{service}: {} values for {} parameters",
                    got.values.len(),
                    names.len()
                )));
            }
            out.insert(node.to_string(), names.into_iter().zip(got.values).collect());
        }
        Ok(Some(out))
    }

    /// A params-file section that reaches none of the run's four nodes, or a
    /// name in a wildcard section that none of them declares, stops the run
    /// before its first episode: every node ignores it (as in rclcpp), so a
    /// misspelt one would silently change nothing. `values`: the other
    /// nodes' parameters.
    fn check_params_files(&self, values: &NodeValues) -> Result<(), KitError> {
        let mut nodes = vec![(
            self.kit.names().fully_qualified_node_name(),
            self.kit.params().decls().iter().map(|d| d.name.clone()).collect(),
        )];
        for (node, params) in values {
            nodes.push((self.kit.names().resolve(node)?, params.keys().cloned().collect()));
        }
        let unclaimed = toddler_kit::params::unused_in_params_files(self.kit.params_files(), &nodes)?;
        if unclaimed.is_empty() {
            return Ok(());
        }
        Err(KitError::Param(format!(
            "{} (as it is, it would change nothing)",
            unclaimed.join("; ")
        )))
    }

    /// The learner must keep its checkpoint in the run's directory, and a
    /// run named after its seed (no run id) must have one seed. Without a run
    /// id each names the run after its own seed, and `learn.sh` gives the
    /// learner the directory of `--seed`: a seed from a params file (in any
    /// YAML style) would otherwise split the run in two, its bags under one
    /// name, its learning under another, or run the learner on another seed.
    fn check_run_dir(&self, values: &NodeValues) -> Result<(), KitError> {
        let learner = &values["learner"];
        let (Some(dir), Some(seed)) = (learner.get("run_dir"), learner.get("seed")) else {
            return Ok(());
        };
        let theirs = match dir.string_value.as_str() {
            "" => toddler_kit::default_run_dir(seed.int_value as u64),
            d => PathBuf::from(d),
        };
        let ours = self.cfg.run_dir();
        // Named after a seed, a run has one (learn.sh gives the learner the
        // run's directory, so a seed of the learner's alone shows only here).
        let named_after_seed = self.kit.params().string("run_id").is_empty();
        if theirs == ours && !(named_after_seed && seed.int_value != self.cfg.seed as i64) {
            return Ok(());
        }
        if theirs == ours {
            return Err(KitError::Param(format!(
                "run {} is named after the supervisor's seed {}, but the learner's seed is {}: a run has one seed \
                 (a seed from a params file? give it as learn.sh --seed, or name the run with --run-id)",
                self.cfg.run_id, self.cfg.seed, seed.int_value
            )));
        }
        Err(KitError::Param(format!(
            "the learner keeps its checkpoint in {}, the supervisor writes run {} to {}: they must be one \
             directory (the supervisor's seed is {}, the learner's {}; a seed from a params file? give it as \
             learn.sh --seed, or name the run with --run-id)",
            theirs.display(),
            self.cfg.run_id,
            ours.display(),
            self.cfg.seed,
            seed.int_value
        )))
    }

    /// nao_sim and the learner must step on the supervisor's
    /// `control_period`: on another one every sample looks like another
    /// episode's step, nothing is answered and each attempt is aborted. So a
    /// mismatch stops the run before its first episode, saying where.
    fn check_control_periods(&self, values: &NodeValues) -> Result<(), KitError> {
        let ours = self.cfg.control_period;
        for node in ["nao_sim", "learner"] {
            match values[node].get("control_period") {
                Some(v) if v.ptype == ParameterType::DOUBLE && (v.double_value - ours).abs() <= 1e-12 => {}
                Some(v) if v.ptype == ParameterType::DOUBLE => {
                    return Err(KitError::Other(format!(
                        "parameter 'control_period': {node} steps every {} s, the supervisor every {ours} s; \
                         every node must use the same (set it in a `/**:` section of the params file)",
                        v.double_value
                    )));
                }
                other => {
                    return Err(KitError::Other(format!(
                        "{node}/get_parameters: no control_period in the answer ({other:?})"
                    )));
                }
            }
        }
        Ok(())
    }

    fn episode(&mut self, episode: u32, attempt: u32, slope: f64) -> Result<Outcome, KitError> {
        let wall_start = Instant::now();
        if self.cfg.record && !self.wait_latched()? {
            return Ok(Outcome::Interrupted);
        }
        let max_steps = self.cfg.max_steps();
        let seed = self.cfg.episode_seed(episode);
        let start_time = self.cfg.episode_start(episode);
        self.start_ns = start_time.as_nanos();
        self.dedup.clear(self.start_ns);
        if self.cfg.record {
            self.open_bag(episode, attempt, slope, seed, max_steps)?;
        }
        let start = self
            .cfg
            .event(episode, attempt, slope, EpisodeEvent::PHASE_START, start_time, 0, "");
        self.publish_event(start)?;

        let request = self.cfg.reset_request(episode, attempt, slope);
        let mut seen = Seen::default();
        match self.call(|r| &mut r.reset, &request, "nao_sim/reset", &mut seen)? {
            Some(resp) if resp.success => {}
            Some(resp) => return Err(KitError::Other(format!("nao_sim refused the reset: {}", resp.message))),
            None => return Ok(self.interrupted()),
        }
        // After the reset: a node respawned between two attempts has
        // answered it or is known by now.
        self.known = self.endpoints();
        if self.latched_due {
            let since = Instant::now();
            loop {
                self.drain(&mut seen)?;
                if self.latched.get("tf_static").is_some_and(|b| shows_ground_at(b, slope)) {
                    self.write_latched()?;
                    break;
                }
                if self.kit.shutdown().requested() {
                    return Ok(self.interrupted());
                }
                if since.elapsed().as_secs_f64() > self.cfg.episode_timeout {
                    let why = format!(
                        "nao_sim's tf_static did not show the ground at slope {slope} within {:.1} s of the reset",
                        self.cfg.episode_timeout
                    );
                    let (stamp, steps) = seen.reached(start_time);
                    return self.abort(episode, attempt, slope, stamp, steps, why);
                }
                self.waiter.wait(WATCH_POLL)?;
            }
        }

        // Watch the episode until its last reward.
        let mut progress_at = Instant::now();
        let last = loop {
            let before = seen.last_reward.as_ref().map(|r| r.step);
            self.drain(&mut seen)?;
            if let Some(r) = &seen.last_reward {
                if before != Some(r.step) {
                    progress_at = Instant::now();
                }
                if r.fell || r.step + 1 >= max_steps {
                    break r.clone();
                }
            }
            if self.kit.shutdown().requested() {
                return Ok(self.interrupted());
            }
            // A newcomer seen during an episode is named at once (it may be
            // gone by the episode's end: a second run stops when it finds
            // this one); the wait for it comes before the next episode.
            if self.other_looked.elapsed() > OTHER_LOOK {
                self.other_looked = Instant::now();
                let other = self.note_other_supervisor(&format!(
                    "episode {episode} goes on; the next waits until it has stopped"
                ))?;
                // The node it stands for died during the attempt, which waits
                // for the dead one: no need to wait out episode_timeout. (Not
                // with another run's nodes on the domain: they would be new.)
                if !other
                    && progress_at.elapsed() > RESTART_STALL
                    && let Some((node, topic)) = self.restarted_node()?
                {
                    let why = format!(
                        "{node} restarted during the attempt (a new participant writes {topic}; learn.sh respawns a node that died)"
                    );
                    let (stamp, steps) = seen.reached(start_time);
                    return self.abort(episode, attempt, slope, stamp, steps, why);
                }
            }
            // At once: the learner may have dropped this episode for the
            // other run's START, and would leave it without answers.
            if self.another_run_took_part()? {
                let (stamp, steps) = seen.reached(start_time);
                return Err(self.stop_for_another_run(episode, attempt, slope, stamp, steps)?);
            }
            if progress_at.elapsed().as_secs_f64() > self.cfg.episode_timeout {
                let at = seen
                    .last_reward
                    .as_ref()
                    .map_or("before its first step".to_string(), |r| {
                        format!("after step {}", r.step)
                    });
                let why = format!(
                    "no progress for {:.1} s {at} (a node died; another client reset the simulator, see nao_sim's log; or a reader stopped acknowledging, such as a suspended `ros2 topic echo`, and holds a writer?)",
                    self.cfg.episode_timeout
                );
                let (stamp, steps) = seen.reached(start_time);
                return self.abort(episode, attempt, slope, stamp, steps, why);
            }
            self.waiter.wait(WATCH_POLL)?;
        };

        // An episode another run took part in is no result of this one: it is
        // aborted before its END, so the learner discards it rather than
        // learning from samples the other run may have answered; the error
        // keeps its bag as interrupted, to be run again on resume.
        if self.another_run_took_part()? {
            return Err(self.stop_for_another_run(episode, attempt, slope, last.header.stamp, last.step + 1)?);
        }
        let end = self.cfg.end_event(episode, attempt, slope, &last);
        let steps = end.steps;
        self.publish_event(end.clone())?;

        // The learner's decision and the indicator's summary for this episode.
        let wait_from = Instant::now();
        loop {
            // Checked right after draining: a wait after both are in would
            // cost every episode that wait.
            self.drain_for(episode, attempt, &mut seen)?;
            if seen.policy.is_some() && seen.summary.is_some() {
                break;
            }
            if self.kit.shutdown().requested() {
                return Ok(self.interrupted());
            }
            if wait_from.elapsed().as_secs_f64() > self.cfg.episode_timeout {
                // The learner decides only once it holds the summary.
                let missing = match (seen.policy.is_none(), seen.summary.is_none()) {
                    (true, true) => "the episode summary (the indicator's) and so the learner's policy update",
                    (true, false) => "the learner's policy update",
                    _ => "the episode summary",
                };
                let why = format!("no answer with {missing} within {:.1} s", self.cfg.episode_timeout);
                return self.abort(episode, attempt, slope, last.header.stamp, steps, why);
            }
            self.waiter.wait(Duration::from_millis(100))?;
        }
        let complete = self.await_last_samples(last.header.stamp.as_nanos(), steps, &mut seen)?;
        // The same for an event that came after the END (the learner has
        // decided on the episode then; its row is not written).
        if self.another_run_took_part()? {
            return Err(self.another_run(&format!("its supervisor took part in episode {episode}")));
        }
        let policy = seen.policy.take().expect("waited for it");
        let summary = seen.summary.take().expect("waited for it");
        let bag = if self.cfg.record {
            recording::bag_name(episode)
        } else {
            String::new()
        };
        let wall = wall_start.elapsed().as_secs_f64();
        let row = EpisodeRow::finished(&end, last.fell, seen.distance, &policy, &summary, wall, bag);
        if self.bag.is_some() {
            let meta = BTreeMap::from([
                ("complete".to_string(), complete.to_string()),
                ("steps".to_string(), steps.to_string()),
                ("end_reason".to_string(), end.end_reason.clone()),
                // The learner's AR (what its decision and the run summary use)
                // and the indicator's mean reward over the steps lasted: they
                // differ after a fall when the learner's AR spans the planned
                // length (learner parameter ar_horizon).
                ("ar".to_string(), policy.ar.to_string()),
                ("mean_reward".to_string(), summary.ar.to_string()),
                ("distance".to_string(), seen.distance.to_string()),
                ("accepted".to_string(), policy.accepted.to_string()),
                ("theta_end".to_string(), format!("{:?}", policy.theta)),
            ]);
            self.finish_bag(&meta, Close::Done)?;
        }
        Ok(Outcome::Done(Box::new(row)))
    }

    /// Waits until the simulator's latched URDF and static transforms are
    /// here (they open every bag). False when interrupted.
    fn wait_latched(&mut self) -> Result<bool, KitError> {
        let since = Instant::now();
        let mut warned = false;
        let mut seen = Seen::default();
        while !(self.latched.contains_key("robot_description") && self.latched.contains_key("tf_static")) {
            if self.kit.shutdown().requested() {
                return Ok(false);
            }
            if !warned && since.elapsed() > Duration::from_secs(5) {
                tracing::info!("waiting for nao_sim (robot_description, tf_static)");
                warned = true;
            }
            self.waiter.wait(Duration::from_millis(100))?;
            self.drain(&mut seen)?;
        }
        Ok(true)
    }

    fn open_bag(&mut self, episode: u32, attempt: u32, slope: f64, seed: u64, max_steps: u32) -> Result<(), KitError> {
        let theta_start = match (self.rows.last(), &self.theta_init) {
            (Some(r), _) => format!("{:?}", r.theta),
            (None, Some(theta)) => format!("{theta:?}"),
            (None, None) => "unknown (the learner did not report theta_init)".to_string(),
        };
        let meta = BTreeMap::from([
            ("run_id".to_string(), self.cfg.run_id.clone()),
            ("episode".to_string(), episode.to_string()),
            ("attempt".to_string(), attempt.to_string()),
            ("run_seed".to_string(), self.cfg.seed.to_string()),
            ("seed".to_string(), seed.to_string()),
            ("slope".to_string(), slope.to_string()),
            ("friction".to_string(), self.cfg.friction.to_string()),
            ("max_steps".to_string(), max_steps.to_string()),
            ("control_period".to_string(), self.cfg.control_period.to_string()),
            ("theta_start".to_string(), theta_start),
            (
                "software".to_string(),
                concat!("toddler ", env!("CARGO_PKG_VERSION"), " (", env!("TODDLER_SOURCE"), ")").to_string(),
            ),
            ("ros_distro".to_string(), toddler_kit::ROS_DISTRO.to_string()),
        ]);
        let path = self.cfg.run_dir().join(recording::bag_name(episode));
        Self::keep_interrupted(&path)?;
        self.bag = Some(EpisodeBag::create(&path, &meta).map_err(|e| KitError::Other(e.to_string()))?);
        self.latched_due = true;
        Ok(())
    }

    /// Writes the latched samples held now into the open bag, first of all
    /// its messages (log time: the episode's start), unless they are in.
    fn write_latched(&mut self) -> Result<(), KitError> {
        let Some(bag) = self.bag.as_mut().filter(|_| self.latched_due) else {
            return Ok(());
        };
        self.latched_due = false;
        for spec in TOPICS.iter().filter(|t| t.kind == Kind::Latched) {
            let (_, topic, _) = self
                .readers
                .iter()
                .find(|(s, ..)| s.name == spec.name)
                .expect("latched topics have readers");
            let bytes = &self.latched[spec.name];
            bag.write(topic, spec.type_name, spec.qos, self.start_ns, bytes)
                .map_err(|e| KitError::Other(e.to_string()))?;
        }
        Ok(())
    }

    /// Writes the held samples logged before `before` (all of them: `None`).
    fn write_held(&mut self, before: Option<u64>) -> Result<(), KitError> {
        if self.latched_due {
            return Ok(());
        }
        let Some(bag) = &mut self.bag else { return Ok(()) };
        let out = match before {
            Some(t) => self.held.release_before(t),
            None => self.held.release_all(),
        };
        for h in out {
            bag.write(&h.topic, h.spec.type_name, h.spec.qos, h.log_time, &h.bytes)
                .map_err(|e| KitError::Other(e.to_string()))?;
        }
        Ok(())
    }

    /// Finishes the open bag with `end` as its end metadata, the samples it
    /// still holds written first, and names it as `close` says. A failed
    /// write of those samples still leaves the file finished (readable,
    /// `complete: false`, the error in `write_error`) and named; the write's
    /// error is then the result.
    fn finish_bag(&mut self, end: &BTreeMap<String, String>, close: Close) -> Result<(), KitError> {
        // An attempt that ends before the reset's answer: its bag still
        // opens on its own, with the ground of the slope before.
        let held = self.write_latched().and_then(|()| self.write_held(None));
        let Some(bag) = self.bag.take() else { return held };
        let late = self.held.take_late();
        if late > 0 {
            tracing::warn!("{late} samples came after later ones were recorded: written out of log-time order");
        }
        let mut end = end.clone();
        if let Err(e) = &held {
            end.insert("complete".into(), "false".into());
            end.insert("write_error".into(), e.to_string());
        }
        let path = bag.finish(&end).map_err(|e| KitError::Other(e.to_string()))?;
        match close {
            Close::Done => {}
            Close::Aborted { episode, attempt } => {
                let aborted = path.with_file_name(format!("episode_{episode:04}.attempt{attempt}.aborted.mcap"));
                std::fs::rename(&path, &aborted).map_err(|e| KitError::Other(format!("{}: {e}", aborted.display())))?;
            }
            Close::Interrupted => Self::keep_interrupted(&path)?,
        }
        held
    }

    /// Publishes an episode event and records it (log time = its stamp).
    fn publish_event(&mut self, ev: EpisodeEvent) -> Result<(), KitError> {
        if self.bag.is_some() {
            let spec = *TOPICS.iter().find(|t| t.name == "episode").expect("episode topic");
            let topic = self.kit.names().resolve("episode")?;
            let (t, bytes) = (ev.header.stamp.as_nanos(), to_cdr(&ev));
            if ev.phase == EpisodeEvent::PHASE_START {
                self.held.push_first(spec, topic, t, bytes);
            } else {
                self.held.push(spec, topic, t, bytes);
            }
        }
        self.events
            .publish(ev)
            .map_err(|e| KitError::Dds(format!("publish episode: {e}")))
    }

    /// Calls a service (`which` picks the client), repeating the request while
    /// the server is away (it may be restarting). `None` when interrupted.
    fn call<Q: ros2_client::Message + Clone + 'static, P: ros2_client::Message + 'static>(
        &mut self,
        which: fn(&mut Run) -> &mut Client<Q, P>,
        req: &Q,
        name: &str,
        seen: &mut Seen,
    ) -> Result<Option<P>, KitError> {
        let since = Instant::now();
        let mut sent_at: Option<Instant> = None;
        let mut interval = FIRST_RESEND;
        // Only an answer to one of this call's requests is this call's: a
        // re-sent request of an earlier call may be answered twice.
        let mut ids = Vec::new();
        loop {
            if sent_at.is_none_or(|t| t.elapsed() > interval) {
                if sent_at.is_some() {
                    interval = (interval * 2).min(REQUEST_RESEND);
                    if since.elapsed() >= REQUEST_RESEND {
                        tracing::info!(
                            "{name} not answered yet ({:.0} s); asking again",
                            since.elapsed().as_secs_f64()
                        );
                    }
                }
                ids.push(
                    which(self)
                        .send_request(req.clone())
                        .map_err(|e| KitError::Dds(format!("{name} request: {e:?}")))?,
                );
                sent_at = Some(Instant::now());
            }
            while let Some((id, resp)) = which(self)
                .receive_response()
                .map_err(|e| KitError::Dds(format!("{name} response: {e}")))?
            {
                if ids.contains(&id) {
                    return Ok(Some(resp));
                }
                tracing::debug!("{name}: an answer to an earlier request ignored");
            }
            if self.kit.shutdown().requested() {
                return Ok(None);
            }
            self.waiter.wait(Duration::from_millis(50))?;
            self.drain(seen)?;
        }
    }

    /// Takes everything that has arrived (`episode`, `attempt`: the run
    /// under way; a summary of another attempt, or a policy of another
    /// episode, e.g. a restarted learner's re-published last decision, is
    /// not this one's).
    fn drain_for(&mut self, episode: u32, attempt: u32, seen: &mut Seen) -> Result<(), KitError> {
        self.drain(seen)?;
        if seen
            .summary
            .as_ref()
            .is_some_and(|s| (s.episode, s.attempt) != (episode, attempt))
        {
            seen.summary = None;
        }
        if seen.policy.as_ref().is_some_and(|p| p.episode != episode) {
            seen.policy = None;
        }
        Ok(())
    }

    /// Takes everything that has arrived: recorder samples and the typed
    /// topics the lifecycle watches.
    fn drain(&mut self, seen: &mut Seen) -> Result<(), KitError> {
        self.kit.serve_parameters()?;
        // What was complete before this drain read anything: a sample logged
        // earlier, on any topic, is in a reader by now.
        let lag = (HOLD_STEPS * self.cfg.control_period * 1e9) as u64;
        let complete = self.dedup.complete_before(lag, self.status_every_ns);
        let dds = |e: &dyn std::fmt::Display| KitError::Dds(e.to_string());
        for i in 0..self.readers.len() {
            // Clear the reader's wake-up first, once (a syscall each time):
            // a sample that lands after it wakes the waiter again.
            self.readers[i].2.drain_read_notifications();
            loop {
                let (spec, topic, reader) = &self.readers[i];
                let Some(change) = reader.try_take_one().map_err(|e| dds(&e))? else {
                    break;
                };
                let (spec, topic) = (*spec, topic.clone());
                let mut bytes = change.sample;
                // Drop the DDS transport's alignment padding after the
                // message (the payload itself is kept as received).
                match toddler_msgs::cdr_message_len(spec.type_name, &bytes) {
                    Ok(n) => bytes.truncate(n),
                    Err(e) => {
                        toddler_kit::waiter::undecodable(&topic, &format!("not a {}: {e}", spec.type_name));
                        continue;
                    }
                }
                // One rule for the lifecycle and the recorder: a sample that is
                // not this episode's (stamped before its start: a late copy of
                // the one before, or the newest sample a durable topic gives a
                // reader that joins late, as the supervisor of a resumed run),
                // or a copy of a per-step one (`Dedup`: re-sends, and a late
                // sample of an aborted attempt, whose retry keeps its stamps),
                // is neither watched nor recorded.
                let stamp = stamp_ns(spec.type_name, &bytes);
                if spec.kind != Kind::Latched
                    && (stamp.is_some_and(|t| t < self.start_ns)
                        || (spec.kind == Kind::PerStep && !stamp.is_some_and(|t| self.dedup.is_new(spec.name, t)))
                        || (spec.kind == Kind::Event && !self.dedup.is_new_event(spec.name, &bytes)))
                {
                    continue;
                }
                watch(&spec, &bytes, seen);
                if self.cfg.record {
                    self.record(&spec, topic, stamp, bytes);
                }
            }
        }
        if self.held.held_bytes() > HOLD_MAX_BYTES && !self.latched_due {
            let fastest = self.dedup.any_reached().map_or(u64::MAX, |t| t.saturating_sub(lag));
            tracing::warn!(
                "recorder: {} MB held waiting for a per-step topic that fell behind; writing what the others have passed",
                self.held.held_bytes() >> 20
            );
            return self.write_held(Some(fastest));
        }
        match complete {
            Some(t) => self.write_held(Some(t)),
            None => Ok(()),
        }
    }

    /// Keeps the newest latched sample, or holds one for the open bag.
    fn record(&mut self, spec: &TopicSpec, topic: String, stamp: Option<u64>, bytes: Vec<u8>) {
        if spec.kind == Kind::Latched {
            self.latched.insert(spec.name, bytes);
        } else if self.bag.is_some() {
            self.held.push(*spec, topic, stamp.unwrap_or(self.start_ns), bytes);
        }
    }

    /// Waits (briefly) until every per-step topic has delivered the last
    /// step's sample (without a bag, `ground_truth` alone: the distance);
    /// false if some never came. `sim_status` included: nao_sim
    /// publishes one at the episode's end stamped with the last step, after
    /// it holds both answers, which can be after the learner's decision.
    /// A topic with a sample at every step must also have all `steps` of
    /// them: a bag that lost some in between is not complete either.
    fn await_last_samples(&mut self, last_ns: u64, steps: u32, seen: &mut Seen) -> Result<bool, KitError> {
        let recording = self.bag.is_some();
        let since = Instant::now();
        loop {
            // Without a bag only the distance needs the last step's sample,
            // which can come after the END: nao_sim holds the supervisor's
            // per-step samples for its latency budget (RustDDS patch 9), and
            // a run without recording took the step before's distance.
            let missing: Vec<&str> = TOPICS
                .iter()
                .filter(|t| t.kind == Kind::PerStep && (recording || t.name == "ground_truth"))
                .filter(|t| self.dedup.newest(t.name) != Some(last_ns))
                .map(|t| t.name)
                .collect();
            let short: Vec<String> = TOPICS
                .iter()
                .filter(|t| recording && t.every_step() && self.dedup.kept(t.name) != u64::from(steps))
                .map(|t| format!("{} ({} of {steps})", t.name, self.dedup.kept(t.name)))
                .collect();
            if missing.is_empty() && short.is_empty() {
                return Ok(true);
            }
            if since.elapsed() > RECORD_GRACE {
                if !recording {
                    tracing::warn!("no final ground_truth sample: the episode's distance is an earlier step's");
                } else if !missing.is_empty() {
                    tracing::warn!("episode bag incomplete: no final sample on {}", missing.join(", "));
                }
                if !short.is_empty() {
                    tracing::warn!("episode bag incomplete: samples missing on {}", short.join(", "));
                }
                return Ok(false);
            }
            self.waiter.wait(Duration::from_millis(20))?;
            self.drain(seen)?;
        }
    }

    /// The recording of an episode the run stopped during is kept under
    /// `episode_NNNN.interrupted.mcap` (`.interrupted.2.mcap`, ... if stopped
    /// there more than once), never overwritten by the episode's later run:
    /// a bag finished on SIGINT/SIGTERM or an error is moved there at once;
    /// an unfinished `episode_NNNN.mcap.part` of a supervisor that was killed
    /// (or a bag at the episode's name left by an older version) is moved
    /// when the episode starts again (`episode_NNNN.interrupted.mcap.part`:
    /// its chunks can still be recovered, e.g. with `mcap recover`).
    fn keep_interrupted(path: &Path) -> Result<(), KitError> {
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("episode");
        for (found, ext) in [
            (path.to_path_buf(), "mcap"),
            (path.with_extension("mcap.part"), "mcap.part"),
        ] {
            if !found.exists() {
                continue;
            }
            let kept = (1..)
                .map(|k| match k {
                    1 => path.with_file_name(format!("{stem}.interrupted.{ext}")),
                    k => path.with_file_name(format!("{stem}.interrupted.{k}.{ext}")),
                })
                .find(|p| !p.exists())
                .expect("a free name");
            tracing::info!(
                "keeping the interrupted recording {} as {}",
                found.display(),
                kept.display()
            );
            std::fs::rename(&found, &kept).map_err(|e| KitError::Other(format!("{}: {e}", kept.display())))?;
        }
        Ok(())
    }

    /// Aborts the attempt for `why`: an abort event stamped `stamp` after
    /// `steps` steps, and its bag finished under the attempt's name.
    fn abort(
        &mut self,
        episode: u32,
        attempt: u32,
        slope: f64,
        stamp: Time,
        steps: u32,
        why: String,
    ) -> Result<Outcome, KitError> {
        // A stall another run caused is that run's doing, not a dead node's.
        if self.another_run_took_part()? {
            return Err(self.stop_for_another_run(episode, attempt, slope, stamp, steps)?);
        }
        self.publish_abort(episode, attempt, slope, stamp, steps, &why)?;
        self.close_aborted(episode, attempt, &why)?;
        Ok(Outcome::Aborted(why))
    }

    /// The ABORT event of an attempt, stamped `stamp` after `steps` steps:
    /// the learner and the indicator drop the attempt.
    fn publish_abort(
        &mut self,
        episode: u32,
        attempt: u32,
        slope: f64,
        stamp: Time,
        steps: u32,
        why: &str,
    ) -> Result<(), KitError> {
        let abort = self
            .cfg
            .event(episode, attempt, slope, EpisodeEvent::PHASE_ABORT, stamp, steps, why);
        self.publish_event(abort)
    }

    /// Aborts the attempt another run took part in, so the learner discards
    /// it, and returns the error that stops the run; the attempt's bag stays
    /// open, and the error keeps it as interrupted, to be run again on resume.
    fn stop_for_another_run(
        &mut self,
        episode: u32,
        attempt: u32,
        slope: f64,
        stamp: Time,
        steps: u32,
    ) -> Result<KitError, KitError> {
        let why = format!("another run took part in episode {episode}");
        self.publish_abort(episode, attempt, slope, stamp, steps, &why)?;
        Ok(self.another_run(&format!("its supervisor took part in episode {episode}")))
    }

    /// An aborted attempt's bag is kept, marked incomplete, under its own name.
    fn close_aborted(&mut self, episode: u32, attempt: u32, why: &str) -> Result<(), KitError> {
        self.finish_bag(&incomplete(why), Close::Aborted { episode, attempt })
    }

    /// SIGINT/SIGTERM during an episode: its bag is finished (readable,
    /// marked incomplete) before the node exits.
    fn interrupted(&mut self) -> Outcome {
        self.close_open_bag("interrupted");
        Outcome::Interrupted
    }

    /// Finishes the open bag, if any, marked incomplete for `why`, and
    /// moves it off the episode's name (see [`keep_interrupted`]): in a run
    /// directory `episode_NNNN.mcap` is always a finished episode.
    ///
    /// [`keep_interrupted`]: Self::keep_interrupted
    fn close_open_bag(&mut self, why: &str) {
        if let Err(e) = self.finish_bag(&incomplete(why), Close::Interrupted) {
            tracing::error!("while finishing the open bag: {e}");
        }
    }
}

/// The end metadata of a bag that is not a finished episode.
fn incomplete(why: &str) -> BTreeMap<String, String> {
    BTreeMap::from([
        ("complete".to_string(), "false".to_string()),
        ("aborted".to_string(), why.to_string()),
    ])
}

/// GAR as the learner logs it: `-` before it exists (NaN).
fn fmt_gar(gar: f64) -> String {
    if gar.is_nan() { "-".into() } else { format!("{gar:.4}") }
}

/// The topics the lifecycle follows: the newest reward (the end of the
/// episode), the newest ground truth (the distance walked), and the
/// episode's summary and policy decision.
const WATCHED: [&str; 4] = ["reward", "ground_truth", "episode_summary", "policy"];

fn watch(spec: &TopicSpec, bytes: &[u8], seen: &mut Seen) {
    let decoded = match spec.name {
        // Per-step samples come here once each, in step order (`drain`).
        "reward" => from_cdr::<StepReward>(bytes).map(|r| seen.last_reward = Some(r)),
        "ground_truth" => from_cdr::<GroundTruth>(bytes).map(|t| seen.distance = t.distance),
        // Keep the newest attempt's; a late copy of an older one must not
        // displace it.
        "episode_summary" => from_cdr::<EpisodeSummary>(bytes).map(|s| {
            if seen
                .summary
                .as_ref()
                .is_none_or(|old| (s.episode, s.attempt) >= (old.episode, old.attempt))
            {
                seen.summary = Some(s);
            }
        }),
        "policy" => from_cdr::<PolicyUpdate>(bytes).map(|p| {
            if seen.policy.as_ref().is_none_or(|old| p.episode >= old.episode) {
                seen.policy = Some(p);
            }
        }),
        _ => Ok(()),
    };
    if let Err(e) = decoded {
        toddler_kit::waiter::undecodable(spec.name, &e);
    }
}

/// A parameter's value as run.json keeps it.
fn json(v: &ParameterValue) -> serde_json::Value {
    use serde_json::Value;
    match v.ptype {
        ParameterType::BOOL => Value::from(v.boolean_value),
        ParameterType::INTEGER => Value::from(v.int_value),
        ParameterType::DOUBLE => Value::from(v.double_value),
        ParameterType::STRING => Value::from(v.string_value.clone()),
        ParameterType::BYTE_ARRAY => Value::from(v.byte_array.clone()),
        ParameterType::BOOL_ARRAY => Value::from(v.bool_array.clone()),
        ParameterType::INTEGER_ARRAY => Value::from(v.int_array.clone()),
        ParameterType::DOUBLE_ARRAY => Value::from(v.double_array.clone()),
        ParameterType::STRING_ARRAY => Value::from(v.string_array.clone()),
        _ => Value::Null,
    }
}
