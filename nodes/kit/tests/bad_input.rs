//! Bad command-line input stops a node with one line naming the problem and
//! a non-zero exit, before it joins DDS.

mod common;

use std::io::Write;
use std::time::Duration;

use common::{Proc, domain, stderr, stdout};

const DEMO: &str = env!("CARGO_BIN_EXE_kit_demo");

/// Runs kit_demo and returns (exit code, the single stderr line).
fn fails(args: &[&str]) -> (i32, String) {
    let out = Proc::spawn(DEMO, args, &domain(90)).finish(Duration::from_secs(20));
    let err = stderr(&out);
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "expected exactly one line on stderr, got: {err}");
    assert!(stdout(&out).is_empty(), "nothing should have started: {}", stdout(&out));
    (out.status.code().unwrap_or(-1), lines[0].to_owned())
}

fn yaml(text: &str) -> tempfile::NamedTempFile {
    let mut f = tempfile::Builder::new().suffix(".yaml").tempfile().unwrap();
    f.write_all(text.as_bytes()).unwrap();
    f
}

#[test]
fn malformed_params_file_names_file_and_line() {
    let f = yaml("kit_demo:\n  ros__parameters:\n    seed: [1, 2\n    rate: 0.1\n");
    let path = f.path().to_str().unwrap();
    let (code, line) = fails(&["--ros-args", "--params-file", path]);
    assert_eq!(code, 2);
    assert!(line.contains(path) && line.contains("line "), "{line}");
}

#[test]
fn unknown_parameter_is_named() {
    let (code, line) = fails(&["--ros-args", "-p", "sede:=3"]);
    assert_eq!(code, 2);
    assert!(
        line.contains("unknown parameter 'sede'") && line.contains("seed"),
        "{line}"
    );
    // In the node's own section (a wildcard section's unknown names belong to
    // other nodes: params::tests).
    let f = yaml("kit_demo:\n  ros__parameters:\n    colour: red\n");
    let (code, line) = fails(&["--ros-args", "--params-file", f.path().to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(
        line.contains("unknown parameter 'colour'") && line.contains(f.path().to_str().unwrap()),
        "{line}"
    );
}

#[test]
fn wrong_type_names_parameter_value_and_type() {
    let (code, line) = fails(&["--ros-args", "-p", "seed:=abc"]);
    assert_eq!(code, 2);
    assert!(
        line.contains("'seed'") && line.contains("\"abc\"") && line.contains("expected integer"),
        "{line}"
    );
    let f = yaml("kit_demo:\n  ros__parameters:\n    rate: fast\n");
    let (code, line) = fails(&["--ros-args", "--params-file", f.path().to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(
        line.contains("'rate'") && line.contains("\"fast\"") && line.contains("expected double"),
        "{line}"
    );
}

#[test]
fn out_of_range_names_the_allowed_range() {
    let (code, line) = fails(&["--ros-args", "-p", "rate:=1.5"]);
    assert_eq!(code, 2);
    assert!(
        line.contains("'rate'") && line.contains("1.5") && line.contains("[0.0, 1.0]"),
        "{line}"
    );
}

#[test]
fn bad_node_name_and_log_level_are_named() {
    // One line and exit 2, as for a bad parameter.
    let (code, line) = fails(&["--ros-args", "-r", "__node:=9lives"]);
    assert_eq!(code, 2);
    assert!(line.contains("invalid node name") && line.contains("9lives"), "{line}");
    let (code, line) = fails(&["--ros-args", "--log-level", "loud"]);
    assert_eq!(code, 2);
    assert!(line.contains("--log-level") && line.contains("\"loud\""), "{line}");
}

#[test]
fn bad_environment_is_named() {
    let out = std::process::Command::new(DEMO)
        .env("ROS_DOMAIN_ID", "999")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(
        err.contains("ROS_DOMAIN_ID") && err.contains("999") && err.lines().count() == 1,
        "{err}"
    );
}

#[test]
fn good_input_starts_and_sigterm_stops_cleanly() {
    let f = yaml("/**:\n  ros__parameters:\n    seed: 5\n    label: from_file\n");
    let args = [
        "--ros-args",
        "-r",
        "__ns:=/run7",
        "-r",
        "__node:=demo",
        "--params-file",
        f.path().to_str().unwrap(),
        "-p",
        "rate:=1",
        "-p",
        "linger_ms:=600000",
    ];
    let mut p = Proc::spawn(DEMO, &args, &domain(91));
    // The line comes after the kit has installed its signal handlers.
    let line = p.wait_for_line("kit_demo ok", Duration::from_secs(60));
    let out = p.terminate();
    assert!(
        out.status.success(),
        "SIGTERM must end the node cleanly: {:?} {}",
        out.status,
        stderr(&out)
    );
    assert_eq!(
        line,
        "kit_demo ok: node=/run7/demo seed=5 rate=1 label=from_file use_sim_time=false"
    );
}

/// SIGHUP (a closed terminal) stops a node as SIGTERM does, so it finishes
/// what it was doing; a node started with SIGHUP ignored (`nohup`) keeps it
/// ignored.
#[test]
fn sighup_stops_cleanly_unless_ignored_at_start() {
    let args = ["--ros-args", "-p", "linger_ms:=600000"];
    let hup = |p: &Proc| {
        let pid = p.0.as_ref().unwrap().id().to_string();
        assert!(
            std::process::Command::new("kill")
                .args(["-HUP", &pid])
                .status()
                .unwrap()
                .success()
        );
    };
    let mut p = Proc::spawn(DEMO, &args, &domain(93));
    p.wait_for_line("kit_demo ok", Duration::from_secs(60));
    hup(&p);
    let out = p.finish(Duration::from_secs(10));
    assert!(
        out.status.success(),
        "SIGHUP must end the node cleanly: {:?} {}",
        out.status,
        stderr(&out)
    );

    // As nohup starts it: the shell's `trap ''` is inherited through exec.
    let mut shell_args = vec!["-c", "trap '' HUP; exec \"$0\" \"$@\"", DEMO];
    shell_args.extend(args);
    let mut p = Proc::spawn("sh", &shell_args, &domain(93));
    p.wait_for_line("kit_demo ok", Duration::from_secs(60));
    hup(&p);
    std::thread::sleep(Duration::from_millis(500));
    assert!(
        p.0.as_mut().unwrap().try_wait().unwrap().is_none(),
        "a node started with SIGHUP ignored stopped on it"
    );
    assert!(p.terminate().status.success());
}

/// `--log-level` as rcl reads it: a level for another logger leaves the
/// node's at INFO, the node's own logger name (`run7.demo`, or an ancestor)
/// sets its level, `info` keeps the DDS stack quiet, and the rcl output
/// switches are accepted and do what they say.
#[test]
fn log_levels_and_output_switches_follow_rcl() {
    let run = |extra: &[&str]| {
        let mut args = vec!["--ros-args", "-r", "__ns:=/run7", "-r", "__node:=demo"];
        args.extend_from_slice(extra);
        let out = Proc::spawn(DEMO, &args, &domain(92)).finish(Duration::from_secs(20));
        assert!(out.status.success(), "{extra:?}: {}", stderr(&out));
        assert!(stdout(&out).contains("kit_demo ok"), "{extra:?}");
        stderr(&out)
    };
    let up = "node /run7/demo up";
    for extra in [
        &["--log-level", "rcl:=warn"][..],
        &["--log-level", "warn", "--log-level", "run7.demo:=info"],
        &["--log-level", "run7.demo:=info", "--log-level", "warn"],
        &["--log-level", "INFO"],
        &["--enable-rosout-logs", "--enable-external-lib-logs", "-e", "/run7"],
    ] {
        let err = run(extra);
        assert!(err.contains(up), "{extra:?}: the node's INFO line is shown\n{err}");
        // Up, publishing, done, shutting down.
        assert_eq!(
            err.lines().count(),
            4,
            "{extra:?}: the node's four lines, no DDS noise\n{err}"
        );
    }
    for extra in [
        &["--log-level", "run7.demo:=warn"][..],
        &["--log-level", "run7:=error"],
        &["--log-level", "WARN"],
        &["--disable-stdout-logs"],
    ] {
        let err = run(extra);
        assert!(err.is_empty(), "{extra:?}: nothing at INFO\n{err}");
    }
}
