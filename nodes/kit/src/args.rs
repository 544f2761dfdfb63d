//! The ROS 2 command-line subset a toddler node accepts.
//!
//! ```text
//! node [own args] --ros-args [-r|--remap from:=to]... [-p|--param name:=value]...
//!                            [--params-file file.yaml]... [--log-level level] [--]
//! ```
//!
//! `-r __ns:=/x` and `-r __node:=y` set the namespace and node name; any other
//! `-r from:=to` remaps a topic or service name (both sides resolved against
//! the node's namespace, as rcl does). A `-p` value is parsed as a YAML scalar
//! or list, exactly as `ros2 run` parses it (`-p seed:=7` is an integer,
//! `-p rate:=7.0` a double, `-p name:=abc` a string). Values are only checked
//! against the node's declared parameters later, in [`crate::params`].
//! Arguments outside `--ros-args … --` are returned untouched for the node.

use std::path::PathBuf;

use serde_yaml::Value;

use crate::KitError;

/// Everything found between `--ros-args` and `--` (or the end).
#[derive(Debug, Default, Clone, PartialEq)]
pub struct RosArgs {
    /// `-r __ns:=…`
    pub namespace: Option<String>,
    /// `-r __node:=…`
    pub node_name: Option<String>,
    /// Other `-r from:=to`, in command-line order.
    pub remaps: Vec<(String, String)>,
    /// `-p name:=value`, in command-line order, values parsed as YAML.
    pub params: Vec<(String, Value)>,
    /// `--params-file`, in command-line order.
    pub params_files: Vec<PathBuf>,
    /// `--log-level`, a `tracing` filter directive (`debug`, `info`, ...).
    pub log_level: Option<String>,
    /// Arguments that were not ROS arguments, program name excluded.
    pub user_args: Vec<String>,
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
                    match from {
                        "__ns" => out.namespace = Some(to.to_owned()),
                        "__node" | "__name" => out.node_name = Some(to.to_owned()),
                        _ => out.remaps.push((from.to_owned(), to.to_owned())),
                    }
                }
                "-p" | "--param" => {
                    let v = value_of(&arg)?;
                    let (name, raw) = split_assign(&arg, &v)?;
                    let value = parse_value(raw).map_err(|e| {
                        KitError::Args(format!("--ros-args -p {name}:={raw}: value is not valid YAML: {e}"))
                    })?;
                    out.params.push((name.to_owned(), value));
                }
                "--params-file" => out.params_files.push(PathBuf::from(value_of(&arg)?)),
                "--log-level" | "--log-levels" => out.log_level = Some(log_filter(&value_of(&arg)?)?),
                other => {
                    return Err(KitError::Args(format!(
                        "--ros-args: unknown argument {other:?} (supported: -r from:=to, -p name:=value, \
                         --params-file file, --log-level level, --)"
                    )));
                }
            }
        }
        Ok(out)
    }
}

fn split_assign<'a>(flag: &str, v: &'a str) -> Result<(&'a str, &'a str), KitError> {
    match v.split_once(":=") {
        Some((a, b)) if !a.is_empty() => Ok((a, b)),
        _ => Err(KitError::Args(format!("--ros-args {flag} {v:?}: expected name:=value"))),
    }
}

/// `--log-level` as a `tracing` filter. Each comma-separated item is a level
/// (rcl's `debug`, `info`, `warn`, `error`, `fatal`, or `trace`, `off`) or a
/// logger's level, as rcl writes it (`name:=level`) or as `RUST_LOG` does
/// (`name=level`); `fatal` is `error` (tracing has no fatal). Anything else
/// is refused: tracing would read a misspelt level as a logger name.
fn log_filter(value: &str) -> Result<String, KitError> {
    const LEVELS: [&str; 7] = ["trace", "debug", "info", "warn", "error", "fatal", "off"];
    let level = |l: &str| {
        let l = l.trim().to_ascii_lowercase();
        LEVELS
            .contains(&l.as_str())
            .then(|| if l == "fatal" { "error".to_string() } else { l })
    };
    value
        .split(',')
        .map(|item| {
            let parsed = match item.split_once(":=").or_else(|| item.split_once('=')) {
                Some((name, l)) if !name.trim().is_empty() => level(l).map(|l| format!("{}={l}", name.trim())),
                Some(_) => None,
                None => level(item),
            };
            parsed.ok_or_else(|| {
                KitError::Args(format!(
                    "--ros-args --log-level {value:?}: {item:?} is not a level (debug, info, warn, error, fatal, \
                     trace, off) or logger:=level"
                ))
            })
        })
        .collect::<Result<Vec<_>, _>>()
        .map(|items| items.join(","))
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

    #[test]
    fn parses_the_ros_subset_and_keeps_user_args() {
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
            "-p",
            "rate:=0.5",
            "-p",
            "name:=abc",
            "-p",
            "list:=[1.0, 2.0]",
            "--params-file",
            "a.yaml",
            "--log-level",
            "debug",
            "--",
            "tail",
        ])
        .unwrap();
        assert_eq!(a.namespace.as_deref(), Some("/run7"));
        assert_eq!(a.node_name.as_deref(), Some("sim2"));
        assert_eq!(a.remaps, vec![("imu".to_owned(), "/other/imu".to_owned())]);
        assert_eq!(a.params[0], ("seed".to_owned(), Value::from(7)));
        assert_eq!(a.params[1], ("rate".to_owned(), Value::from(0.5)));
        assert_eq!(a.params[2], ("name".to_owned(), Value::from("abc")));
        assert!(a.params[3].1.is_sequence());
        assert_eq!(a.params_files, vec![PathBuf::from("a.yaml")]);
        assert_eq!(a.log_level.as_deref(), Some("debug"));
        assert_eq!(a.user_args, vec!["--mine", "tail"]);
        let level = |l: &str| {
            RosArgs::parse(["--ros-args", "--log-level", l])
                .unwrap()
                .log_level
                .unwrap()
        };
        assert_eq!(level("WARN"), "warn");
        assert_eq!(
            level("info,learner:=FATAL,rustdds=debug"),
            "info,learner=error,rustdds=debug"
        );
    }

    #[test]
    fn rejects_malformed_arguments() {
        for bad in [
            vec!["--ros-args", "-p", "seed"],
            vec!["--ros-args", "-p"],
            vec!["--ros-args", "-r", ":=x"],
            vec!["--ros-args", "--bogus"],
            vec!["--ros-args", "--log-level", "bogus"],
            vec!["--ros-args", "--log-level", "debug=zz="],
            vec!["--ros-args", "--log-level", "info,learner:=loud"],
            vec!["--ros-args", "--log-level", ":=debug"],
        ] {
            assert!(RosArgs::parse(bad.clone()).is_err(), "{bad:?}");
        }
    }
}
