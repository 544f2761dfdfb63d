//! `tracing` logs to stderr and to `/rosout`.
//!
//! One global subscriber per process: a stderr formatter (filter from
//! `--log-level`, else `RUST_LOG`, else `info` with RustDDS and ros2-client
//! held quieter), plus a layer that republishes our own events as
//! `rcl_interfaces/msg/Log` on `/rosout` once a node is attached.
//!
//! We publish through the node's rosout writer directly rather than
//! ros2-client's `rosout_raw`, because `rosout_raw` also emits a `tracing`
//! event for every record, which this layer would forward again. Events from
//! the DDS stack itself (`rustdds`, `ros2_client`, `mio`) are not forwarded:
//! publishing them could recurse into the stack that produced them.

use std::cell::Cell;
use std::sync::Mutex;

use ros2_client::{Log, Publisher};
use tracing::field::{Field, Visit};
use tracing::{Event, Level, Subscriber};
use tracing_subscriber::layer::{Context, SubscriberExt};
use tracing_subscriber::util::SubscriberInitExt;
use tracing_subscriber::{EnvFilter, Layer};

use crate::args::LogLevel;

struct Target {
    writer: Publisher<Log>,
    /// The logger name, as rclcpp forms it from the node's fully qualified
    /// name: `/a/b/demo` logs as `a.b.demo`.
    logger: String,
}

static ROSOUT: Mutex<Option<Target>> = Mutex::new(None);

thread_local! {
    static IN_ROSOUT: Cell<bool> = const { Cell::new(false) };
}

/// Without `--log-level` or `RUST_LOG`. RustDDS 0.15 warns about every
/// message it cannot route yet during discovery ("No locators for
/// RtpsReaderProxy", harmless: repaired once the peer is confirmed on the
/// same host) and errors on leaving multicast groups it never joined
/// (loopback-only participants join none), and ros2-client warns when
/// `ROS_DISTRO` is unset; all of that is noise for a toddler user. Its
/// `dds::pubsub` module logs an error when a reader's or writer's removal
/// notice does not reach the event loop within 20 ms (a 4-slot queue): that
/// happens when a node drops its endpoints at exit on a loaded machine (2 of
/// 6 runs here), and is harmless, as the participant's own removal follows.
const DEFAULT_FILTER: &str = "info,rustdds=error,rustdds::network::udp_listener=off,rustdds::dds::pubsub=off,\
                              ros2_client=warn,ros2_client::distributions=error";

/// Installs the process-wide subscriber (idempotent: a second call keeps the
/// first filter, which matters only for tests that create several nodes).
/// `levels` are the `--log-level` arguments, `node_logger` the node's logger
/// name (`run7.learner`); without levels `RUST_LOG` or the default applies.
/// `stderr: false` is `--disable-stdout-logs`.
pub fn init(levels: &[LogLevel], node_logger: &str, stderr: bool) {
    let filter = match filter_directives(levels, node_logger) {
        Some(d) => EnvFilter::new(d),
        None => EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(DEFAULT_FILTER)),
    };
    // Colour only on a terminal, and not where a launcher names the lines
    // (it prefixes and pipes the other nodes' logs, which have none).
    let ansi = std::io::IsTerminal::is_terminal(&std::io::stderr()) && line_prefix().is_empty();
    let stderr = stderr.then(|| {
        tracing_subscriber::fmt::layer()
            .with_writer(EventText::default)
            .with_target(false)
            .with_ansi(ansi)
    });
    let _ = tracing_subscriber::registry()
        .with(filter)
        .with(stderr)
        .with(RosoutLayer)
        .try_init();
}

/// The `tracing` filter for `--log-level` arguments, as rcutils applies
/// them: the last unnamed level is the default; a named one sets that
/// logger and the loggers below it (`run7` reaches `run7.learner`), the most
/// specific winning. Every event of the node's own code is its logger's, so
/// that level is the filter's default. The DDS stack keeps its quieter
/// default levels (rclcpp's `--log-level info` does not make the DDS
/// vendor's logging verbose either) unless a level is stricter or names its
/// target (`rustdds:=debug`).
fn filter_directives(levels: &[LogLevel], node_logger: &str) -> Option<String> {
    if levels.is_empty() {
        return None;
    }
    const VERBOSITY: [&str; 6] = ["off", "error", "warn", "info", "debug", "trace"];
    let rank = |l: &str| VERBOSITY.iter().position(|v| *v == l).unwrap_or(3);
    // The last level given for a logger (or the default) is its level;
    // `unset` leaves it to its ancestors (the default's: info).
    let mut default = "info";
    let mut named: Vec<(&str, &str)> = Vec::new();
    for l in levels {
        let level = if l.level == "unset" { "info" } else { l.level.as_str() };
        match l.logger.as_deref() {
            None => default = level,
            Some(n) => {
                named.retain(|(m, _)| *m != n);
                if l.level != "unset" {
                    named.push((n, level));
                }
            }
        }
    }
    let reaches_node = |logger: &str| node_logger == logger || node_logger.starts_with(&format!("{logger}."));
    let node_level = named
        .iter()
        .filter(|(n, _)| reaches_node(n))
        // The most specific.
        .max_by_key(|(n, _)| n.len())
        .map_or(default, |(_, l)| l)
        .to_owned();
    let named: Vec<(&str, &str)> = named
        .into_iter()
        .filter(|(n, _)| !reaches_node(n) && n.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == ':'))
        .collect();
    let node_level = node_level.as_str();
    let mut directives = vec![node_level.to_owned()];
    for item in DEFAULT_FILTER.split(',').skip(1) {
        let (target, level) = item.split_once('=').unwrap_or((item, "info"));
        if named.iter().any(|(n, _)| *n == target) {
            continue;
        }
        let level = if rank(node_level) < rank(level) {
            node_level
        } else {
            level
        };
        directives.push(format!("{target}={level}"));
    }
    directives.extend(named.iter().map(|(n, l)| format!("{n}={l}")));
    Some(directives.join(","))
}

/// Takes each formatted stderr line from now on, instead of stderr itself.
type Sink = Box<dyn Fn(&[u8]) + Send + Sync>;

static STDERR_SINK: Mutex<Option<Sink>> = Mutex::new(None);

/// Routes the node's log lines through `sink` (`None`: back to stderr). A
/// node that draws on its terminal (the supervisor's progress bar) writes
/// them around its drawing, so that neither cuts into the other.
pub fn route_stderr(sink: Option<Sink>) {
    *STDERR_SINK.lock().unwrap_or_else(|e| e.into_inner()) = sink;
}

/// `TODDLER_LOG_PREFIX`, put before each stderr line: a launcher that gives
/// a node its terminal unprefixed (learn.sh the supervisor, for its
/// progress bar) names its lines as it names the other nodes' ones.
fn line_prefix() -> &'static str {
    static PREFIX: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    PREFIX.get_or_init(|| std::env::var("TODDLER_LOG_PREFIX").unwrap_or_default())
}

/// Writes `text` (whole lines) to stderr as log lines are written: after
/// the prefix, through the sink of [`route_stderr`] if there is one.
pub fn write_stderr(text: &[u8]) {
    let mut line = line_prefix().as_bytes().to_vec();
    line.extend_from_slice(text);
    match STDERR_SINK.lock().unwrap_or_else(|e| e.into_inner()).as_ref() {
        Some(sink) => sink(&line),
        None => {
            let _ = std::io::Write::write_all(&mut std::io::stderr(), &line);
        }
    }
}

/// One event's formatted text, written out whole when the formatter is done
/// with it.
#[derive(Default)]
struct EventText(Vec<u8>);

impl std::io::Write for EventText {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.extend_from_slice(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Drop for EventText {
    fn drop(&mut self) {
        write_stderr(&self.0);
    }
}

/// Starts forwarding to this node's `/rosout` writer, as `logger`
/// (`run7.learner`).
pub(crate) fn attach(writer: Publisher<Log>, logger: &str) {
    *ROSOUT.lock().unwrap_or_else(|e| e.into_inner()) = Some(Target {
        writer,
        logger: logger.to_owned(),
    });
}

/// Stops forwarding and releases the writer, so the participant can be
/// dropped (peers then see the node leave).
pub(crate) fn detach() {
    *ROSOUT.lock().unwrap_or_else(|e| e.into_inner()) = None;
}

struct RosoutLayer;

impl<S: Subscriber> Layer<S> for RosoutLayer {
    fn on_event(&self, event: &Event<'_>, _ctx: Context<'_, S>) {
        let meta = event.metadata();
        let target = meta.target();
        if ["rustdds", "ros2_client", "mio", "log"]
            .iter()
            .any(|p| target.starts_with(p))
        {
            return;
        }
        if IN_ROSOUT.with(|f| f.replace(true)) {
            return;
        }
        if let Ok(guard) = ROSOUT.try_lock()
            && let Some(t) = guard.as_ref()
        {
            let mut msg = MessageText(String::new());
            event.record(&mut msg);
            // System time, as rcutils stamps every record, sim time or not.
            let stamp = crate::clock::wall_now();
            let _ = t.writer.publish(Log {
                stamp: ros2_client::builtin_interfaces::Time::new(stamp.sec, stamp.nanosec),
                level: level_byte(*meta.level()),
                name: t.logger.clone(),
                msg: msg.0,
                file: meta.file().unwrap_or_default().to_owned(),
                function: target.to_owned(),
                line: meta.line().unwrap_or_default(),
            });
        }
        IN_ROSOUT.with(|f| f.set(false));
    }
}

fn level_byte(l: Level) -> u8 {
    match l {
        Level::ERROR => Log::ERROR,
        Level::WARN => Log::WARN,
        Level::INFO => Log::INFO,
        _ => Log::DEBUG,
    }
}

/// Collects `message` plus any other fields as `key=value`.
struct MessageText(String);

impl Visit for MessageText {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if !self.0.is_empty() {
            self.0.push(' ');
        }
        if field.name() == "message" {
            self.0.push_str(&format!("{value:?}"));
        } else {
            self.0.push_str(&format!("{}={value:?}", field.name()));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn filter(args: &[&str], node_logger: &str) -> String {
        let mut argv = vec!["--ros-args"];
        for a in args {
            argv.extend(["--log-level", a]);
        }
        let levels = crate::args::RosArgs::parse(argv).unwrap().log_levels;
        filter_directives(&levels, node_logger).unwrap_or_default()
    }

    #[test]
    fn log_levels_follow_rcutils() {
        assert_eq!(filter(&[], "learner"), "", "no --log-level: RUST_LOG or the default");
        // A level for one logger leaves the default for everything else.
        assert!(filter(&["other_node:=warn"], "learner").starts_with("info,"));
        // Repeated flags add up; the node's own logger wins over the default.
        let f = filter(&["WARN", "learner:=debug"], "learner");
        assert!(f.starts_with("debug,"), "{f}");
        let f = filter(&["learner:=debug", "WARN"], "learner");
        assert!(f.starts_with("debug,"), "{f}");
        assert!(filter(&["WARN"], "learner").starts_with("warn,"));
        // Logger names are ROS's: the namespace's level reaches the node, the
        // most specific wins.
        assert!(filter(&["run7:=error"], "run7.learner").starts_with("error,"));
        let f = filter(&["run7.learner:=debug", "run7:=error"], "run7.learner");
        assert!(f.starts_with("debug,"), "{f}");
        assert!(filter(&["learner:=error"], "run7.learner").starts_with("info,"));
        // `info` keeps the DDS stack at its quiet default; a stricter level
        // or a named target changes it.
        let f = filter(&["info"], "learner");
        assert!(f.contains("rustdds=error") && f.contains("ros2_client=warn"), "{f}");
        let f = filter(&["error"], "learner");
        assert!(f.contains("ros2_client=error"), "{f}");
        let f = filter(&["rustdds:=debug"], "learner");
        assert!(f.contains("rustdds=debug") && !f.contains("rustdds=error"), "{f}");
        assert!(EnvFilter::try_new(filter(&["WARN", "rustdds:=debug", "a.b:=info", "my-node:=debug"], "x")).is_ok());
        // `unset` gives the node back its ancestors' level.
        assert!(filter(&["warn", "run7.learner:=debug", "run7.learner:=unset"], "run7.learner").starts_with("warn,"));
    }
}
