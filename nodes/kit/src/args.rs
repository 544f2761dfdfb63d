//! The ROS 2 command-line arguments a toddler node accepts, as rcl reads them.
//!
//! ```text
//! node [own args] --ros-args [-r|--remap [node:]from:=to]... [-p|--param [node:]name:=value]...
//!                            [--params-file file.yaml]... [--log-level [logger:=]level]...
//!                            [--enable|disable-rosout-logs] [--enable|disable-stdout-logs]
//!                            [--enable|disable-external-lib-logs] [-e|--enclave e] [--]
//! ```
//!
//! `-r __ns:=/x` and `-r __node:=y` set the namespace and node name; any other
//! `-r from:=to` remaps a topic or service name (`rostopic://` or
//! `rosservice://` before `from` limits it to one kind; both sides resolved
//! against the node's namespace, as rcl does). A rule prefixed with a node
//! name (`learner:imu:=/x/imu`) applies to that node only; rcl uses the first
//! rule that matches. A `-p` value is parsed as a YAML scalar or list,
//! exactly as `ros2 run` parses it (`-p seed:=7` is an integer, `-p rate:=7.0`
//! a double, `-p name:=abc` a string), and kept in command-line order with the
//! params files (rcl reads both into one store). Values are only checked
//! against the node's declared parameters later, in [`crate::params`].
//! Arguments outside `--ros-args … --` are returned untouched for the node.

use std::path::PathBuf;

use serde_yaml::Value;

use crate::KitError;

/// A `-r` rule for the namespace or the node name, with its node prefix.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeRule {
    /// `learner` in `-r learner:__ns:=/x`: the node (by the name its code
    /// gives it) the rule is for; `None` for every node.
    pub node: Option<String>,
    pub value: String,
}

/// What a remap rule renames.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RemapKind {
    /// Topics and services (no scheme).
    Any,
    /// `rostopic://from`
    Topic,
    /// `rosservice://from`
    Service,
}

/// One `-r [node:][scheme://]from:=to`.
#[derive(Debug, Clone, PartialEq)]
pub struct Remap {
    /// The node (by its name after `__node`) the rule is for.
    pub node: Option<String>,
    pub kind: RemapKind,
    pub from: String,
    pub to: String,
}

/// A `-p` or a `--params-file`, in command-line order.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamSource {
    /// `-p [node:]name:=value`: `node` is a section key, as a params file's.
    Param {
        node: Option<String>,
        name: String,
        value: Value,
    },
    File(PathBuf),
}

fn unschemed(name: &str) -> &str {
    ["rostopic://", "rosservice://"]
        .iter()
        .find_map(|scheme| name.strip_prefix(scheme))
        .unwrap_or(name)
}

/// One `--log-level`: the default level (`info`), or a logger's
/// (`learner:=debug`).
#[derive(Debug, Clone, PartialEq)]
pub struct LogLevel {
    pub logger: Option<String>,
    /// A `tracing` level: `trace`, `debug`, `info`, `warn`, `error`, `off`.
    pub level: String,
}

/// Everything found between `--ros-args` and `--` (or the end).
#[derive(Debug, Default, Clone, PartialEq)]
pub struct RosArgs {
    /// `-r [node:]__ns:=…`, in command-line order.
    pub namespace_rules: Vec<NodeRule>,
    /// `-r [node:]__node:=…`, in command-line order.
    pub node_name_rules: Vec<NodeRule>,
    /// Other `-r` rules, in command-line order.
    pub remaps: Vec<Remap>,
    /// `-p` and `--params-file`, in command-line order.
    pub params: Vec<ParamSource>,
    /// `--log-level`, in command-line order.
    pub log_levels: Vec<LogLevel>,
    /// `--disable-rosout-logs` (the last of it and `--enable-rosout-logs`).
    pub disable_rosout_logs: bool,
    /// `--disable-stdout-logs` (the last of it and `--enable-stdout-logs`).
    pub disable_stdout_logs: bool,
    /// `-e`/`--enclave`: used by rcl only with ROS 2 security, which the
    /// nodes refuse ([`crate::context`]).
    pub enclave: Option<String>,
    /// Arguments that were not ROS arguments, program name excluded.
    pub user_args: Vec<String>,
    /// Values the node sets over any argument, and why ([`RosArgs::force`]).
    pub forced: Vec<(String, Value, String)>,
}

impl RosArgs {
    /// Parses `std::env::args()` (skipping the program name).
    pub fn from_env() -> Result<Self, KitError> {
        Self::parse(std::env::args().skip(1))
    }

    /// Parses an argument list (program name already removed).
    pub fn parse<I, S>(args: I) -> Result<Self, KitError>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let mut out = RosArgs::default();
        let mut it = args.into_iter().map(Into::into);
        let mut in_ros = false;
        while let Some(arg) = it.next() {
            if !in_ros {
                if arg == "--ros-args" {
                    in_ros = true;
                } else {
                    out.user_args.push(arg);
                }
                continue;
            }
            let mut value_of = |flag: &str| {
                it.next()
                    .ok_or_else(|| KitError::Args(format!("--ros-args: {flag} needs a value")))
            };
            match arg.as_str() {
                "--" => in_ros = false,
                "--ros-args" => {}
                "-r" | "--remap" => {
                    let v = value_of(&arg)?;
                    let (from, to) = split_assign(&arg, &v)?;
                    let (node, from) = node_prefix(&arg, &v, from)?;
                    // rcl's remap prefix is a node name: one token.
                    if node.as_deref().is_some_and(|n| n.contains('/')) {
                        return Err(KitError::Args(format!(
                            "--ros-args {arg} {v:?}: the node prefix of a remap is a node name, without '/'"
                        )));
                    }
                    let rule = |value: &str| NodeRule {
                        node: node.clone(),
                        value: value.to_owned(),
                    };
                    match from {
                        "__ns" => out.namespace_rules.push(rule(to)),
                        "__node" | "__name" => out.node_name_rules.push(rule(to)),
                        _ => {
                            let (kind, from) = if let Some(f) = from.strip_prefix("rostopic://") {
                                (RemapKind::Topic, f)
                            } else if let Some(f) = from.strip_prefix("rosservice://") {
                                (RemapKind::Service, f)
                            } else {
                                (RemapKind::Any, from)
                            };
                            out.remaps.push(Remap {
                                node,
                                kind,
                                from: from.to_owned(),
                                to: to.to_owned(),
                            })
                        }
                    }
                }
                "-p" | "--param" => {
                    let v = value_of(&arg)?;
                    let (name, raw) = split_assign(&arg, &v)?;
                    let (node, name) = node_prefix(&arg, &v, name)?;
                    let value = parse_value(raw).map_err(|e| {
                        KitError::Args(if is_integer_literal(raw) {
                            // YAML reads it as an integer; serde_yaml holds none this large.
                            format!(
                                "--ros-args -p {v}: the integer is out of range (a parameter holds {} to {})",
                                i64::MIN,
                                i64::MAX
                            )
                        } else {
                            format!("--ros-args -p {v}: value is not valid YAML: {e}")
                        })
                    })?;
                    out.params.push(ParamSource::Param {
                        node,
                        name: name.to_owned(),
                        value,
                    });
                }
                "--params-file" => out.params.push(ParamSource::File(PathBuf::from(value_of(&arg)?))),
                "--log-level" => {
                    let v = value_of(&arg)?;
                    out.log_levels.push(log_level(&v)?);
                }
                "--enable-rosout-logs" => out.disable_rosout_logs = false,
                "--disable-rosout-logs" => out.disable_rosout_logs = true,
                "--enable-stdout-logs" => out.disable_stdout_logs = false,
                "--disable-stdout-logs" => out.disable_stdout_logs = true,
                // rcl's external logging library (spdlog, a log file per
                // process); the nodes have none, so there is nothing to turn
                // on or off.
                "--enable-external-lib-logs" | "--disable-external-lib-logs" => {}
                "--log-config-file" => {
                    let v = value_of(&arg)?;
                    return Err(KitError::Args(format!(
                        "--ros-args --log-config-file {v}: configures rcl's external logging library, which \
                         toddler nodes do not have (they log to stderr and /rosout); set levels with \
                         --log-level [logger:=]level"
                    )));
                }
                "-e" | "--enclave" => out.enclave = Some(value_of(&arg)?),
                other => {
                    return Err(KitError::Args(format!(
                        "--ros-args: unknown argument {other:?} (supported: -r [node:]from:=to, \
                         -p [node:]name:=value, --params-file file, --log-level [logger:=]level, \
                         --enable-/--disable-rosout-logs, --enable-/--disable-stdout-logs, \
                         --enable-/--disable-external-lib-logs, -e enclave, --)"
                    )));
                }
            }
        }
        Ok(out)
    }

    /// The namespace `-r` gives the node whose code names it `default_name`:
    /// the first rule for it or for every node, as in rcl.
    pub fn namespace(&self, default_name: &str) -> Option<&str> {
        first_rule(&self.namespace_rules, default_name)
    }

    /// The node name `-r __node:=` gives it, the same way.
    pub fn node_name(&self, default_name: &str) -> Option<&str> {
        first_rule(&self.node_name_rules, default_name)
    }

    /// The remap rules for the node named `node` (after `__node`).
    pub fn remaps_for(&self, node: &str) -> Vec<Remap> {
        self.remaps
            .iter()
            .filter(|r| r.node.as_deref().is_none_or(|n| n == node))
            .cloned()
            .collect()
    }

    /// Sets parameter `name` to `value` whatever the arguments say (nao_sim,
    /// the clock source, never takes its time from `/clock`); an argument
    /// that set another value is named in a warning, with `why`.
    pub fn force(&mut self, name: &str, value: Value, why: &str) {
        self.forced.push((name.to_owned(), value, why.to_owned()));
    }

    /// The `--params-file` paths, in command-line order.
    pub fn params_files(&self) -> Vec<PathBuf> {
        self.params
            .iter()
            .filter_map(|s| match s {
                ParamSource::File(f) => Some(f.clone()),
                ParamSource::Param { .. } => None,
            })
            .collect()
    }
}

fn first_rule<'a>(rules: &'a [NodeRule], default_name: &str) -> Option<&'a str> {
    rules
        .iter()
        .find(|r| r.node.as_deref().is_none_or(|n| n == default_name))
        .map(|r| r.value.as_str())
}

fn split_assign<'a>(flag: &str, v: &'a str) -> Result<(&'a str, &'a str), KitError> {
    match v.split_once(":=") {
        Some((a, b)) if !a.is_empty() => Ok((a, b)),
        _ => Err(KitError::Args(format!("--ros-args {flag} {v:?}: expected name:=value"))),
    }
}

/// Splits rcl's optional node prefix off a rule's left side: `learner:imu`
/// is `imu` for the node `learner`; the `:` of `rostopic://` is no prefix.
fn node_prefix<'a>(flag: &str, v: &str, lhs: &'a str) -> Result<(Option<String>, &'a str), KitError> {
    match lhs.split_once(':') {
        Some((_, rest)) if rest.starts_with("//") => Ok((None, lhs)),
        Some((node, rest)) if !node.is_empty() && !rest.is_empty() && !unschemed(rest).contains(':') => {
            Ok((Some(node.to_owned()), rest))
        }
        Some(_) => Err(KitError::Args(format!(
            "--ros-args {flag} {v:?}: expected [node:]name:=value"
        ))),
        None => Ok((None, lhs)),
    }
}

/// One `--log-level`: a level (rcl's `debug`, `info`, `warn`, `error`,
/// `fatal`, `unset`, any case, or `trace`, `off`) or `logger:=level`; `fatal` is
/// `error` (tracing has no fatal). Anything else is refused.
fn log_level(value: &str) -> Result<LogLevel, KitError> {
    // `unset`: the logger takes its ancestors' level (rcutils).
    const LEVELS: [&str; 8] = ["trace", "debug", "info", "warn", "error", "fatal", "off", "unset"];
    let level = |l: &str| {
        let l = l.to_ascii_lowercase();
        LEVELS
            .contains(&l.as_str())
            .then(|| if l == "fatal" { "error".to_string() } else { l })
    };
    let parsed = match value.split_once(":=") {
        // A ROS logger name (`run7.learner`) or a Rust target (`rustdds::rtps`).
        Some((logger, l)) if !logger.is_empty() => level(l).map(|level| LogLevel {
            logger: Some(logger.to_owned()),
            level,
        }),
        Some(_) => None,
        None => level(value).map(|level| LogLevel { logger: None, level }),
    };
    parsed.ok_or_else(|| {
        KitError::Args(format!(
            "--ros-args --log-level {value:?}: not a level (debug, info, warn, error, fatal, unset, trace, off) \
             or logger:=level"
        ))
    })
}

/// A plain decimal integer (YAML 1.2 core schema), of any size.
fn is_integer_literal(raw: &str) -> bool {
    let digits = raw.strip_prefix(['-', '+']).unwrap_or(raw);
    !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit())
}

/// rcl parses `-p` values as YAML; an empty value is the empty string.
fn parse_value(raw: &str) -> Result<Value, serde_yaml::Error> {
    if raw.is_empty() {
        return Ok(Value::String(String::new()));
    }
    serde_yaml::from_str(raw)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn param(node: Option<&str>, name: &str, value: Value) -> ParamSource {
        ParamSource::Param {
            node: node.map(str::to_owned),
            name: name.to_owned(),
            value,
        }
    }

    /// Beyond what serde_yaml holds (i128 territory) an integer is out of
    /// range, not invalid YAML; what is not YAML still says so.
    #[test]
    fn an_integer_too_large_for_the_yaml_reader_is_out_of_range() {
        let err = |arg: &str| RosArgs::parse(["--ros-args", "-p", arg]).unwrap_err().to_string();
        for big in ["-9223372036854775809", "18446744073709551616"] {
            let e = err(&format!("seed:={big}"));
            assert!(
                e.contains(&format!("seed:={big}: the integer is out of range")) && !e.contains("YAML"),
                "{e}"
            );
        }
        assert!(err("seed:=[1, 2").contains("not valid YAML"));
    }

    #[test]
    fn parses_the_ros_arguments_and_keeps_user_args() {
        let a = RosArgs::parse([
            "--mine",
            "--ros-args",
            "-r",
            "__ns:=/run7",
            "-r",
            "__node:=sim2",
            "-r",
            "imu:=/other/imu",
            "-p",
            "seed:=7",
            "--params-file",
            "a.yaml",
            "-p",
            "rate:=0.5",
            "-p",
            "name:=abc",
            "-p",
            "list:=[1.0, 2.0]",
            "--log-level",
            "debug",
            "--disable-rosout-logs",
            "--disable-external-lib-logs",
            "--enclave",
            "/e",
            "--",
            "tail",
        ])
        .unwrap();
        assert_eq!(a.namespace("sim"), Some("/run7"));
        assert_eq!(a.node_name("sim"), Some("sim2"));
        assert_eq!(a.remaps_for("sim2")[0].from, "imu");
        assert_eq!(a.remaps_for("sim2")[0].to, "/other/imu");
        assert_eq!(a.params[0], param(None, "seed", Value::from(7)));
        assert_eq!(a.params[1], ParamSource::File(PathBuf::from("a.yaml")));
        assert_eq!(a.params[2], param(None, "rate", Value::from(0.5)));
        assert_eq!(a.params[3], param(None, "name", Value::from("abc")));
        assert!(matches!(&a.params[4], ParamSource::Param { value, .. } if value.is_sequence()));
        assert_eq!(a.params_files(), vec![PathBuf::from("a.yaml")]);
        assert_eq!(
            a.log_levels,
            vec![LogLevel {
                logger: None,
                level: "debug".into()
            }]
        );
        assert!(a.disable_rosout_logs && !a.disable_stdout_logs);
        assert_eq!(a.enclave.as_deref(), Some("/e"));
        assert_eq!(a.user_args, vec!["--mine", "tail"]);
        let level = |l: &str| {
            let l = RosArgs::parse(["--ros-args", "--log-level", l]).unwrap().log_levels;
            (l[0].logger.clone(), l[0].level.clone())
        };
        assert_eq!(level("WARN"), (None, "warn".into()));
        assert_eq!(
            level("run7.learner:=FATAL"),
            (Some("run7.learner".into()), "error".into())
        );
    }

    #[test]
    fn node_prefixes_select_the_node_and_the_first_rule_wins() {
        let a = RosArgs::parse([
            "--ros-args",
            "-r",
            "learner:__ns:=/a",
            "-r",
            "__ns:=/b",
            "-r",
            "__ns:=/c",
            "-r",
            "nao_sim:__node:=sim",
            "-r",
            "learner:imu:=/x/imu",
            "-r",
            "rostopic://tf:=/t",
            "-r",
            "learner:rosservice://~/reset:=/r",
            "-p",
            "learner:seed:=3",
        ])
        .unwrap();
        assert_eq!(a.namespace("learner"), Some("/a"));
        assert_eq!(a.namespace("nao_sim"), Some("/b"));
        assert_eq!(a.node_name("nao_sim"), Some("sim"));
        assert_eq!(a.node_name("learner"), None);
        let remaps = a.remaps_for("learner");
        assert_eq!(remaps.len(), 3);
        assert_eq!((remaps[1].kind, remaps[1].from.as_str()), (RemapKind::Topic, "tf"));
        assert_eq!(
            (remaps[2].kind, remaps[2].from.as_str()),
            (RemapKind::Service, "~/reset")
        );
        assert_eq!(a.remaps_for("nao_sim").len(), 1);
        assert_eq!(a.params[0], param(Some("learner"), "seed", Value::from(3)));
    }

    #[test]
    fn rejects_malformed_arguments() {
        for bad in [
            vec!["--ros-args", "-p", "seed"],
            vec!["--ros-args", "-p"],
            vec!["--ros-args", "-r", ":=x"],
            vec!["--ros-args", "-r", ":imu:=x"],
            vec!["--ros-args", "-p", "learner::=1"],
            vec!["--ros-args", "--bogus"],
            vec!["--ros-args", "--log-level", "bogus"],
            vec!["--ros-args", "-p", "a:b:c:=1"],
            vec!["--ros-args", "-r", "/x/y:chatter:=/z"],
            vec!["--ros-args", "--log-level", "learner:=loud"],
            vec!["--ros-args", "--log-level", ":=debug"],
            vec!["--ros-args", "--log-config-file", "x.config"],
        ] {
            assert!(RosArgs::parse(bad.clone()).is_err(), "{bad:?}");
        }
        let e = RosArgs::parse(["--ros-args", "--log-config-file", "x.config"])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("external logging library") && e.contains("--log-level"),
            "{e}"
        );
    }
}
