//! toddler_tests: end-to-end tests that start the real binaries through
//! `launch-scripts/learn.sh` (see `tests/e2e.rs`). Helpers: where the
//! binaries are, a launch-script process that lives in its own process group
//! and is killed (group-wide) when dropped, process-group inspection through
//! `/proc`, and the run summary.

use std::collections::BTreeMap;
use std::fs::File;
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

use serde_json::Value;

/// The repository root (the workspace).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

/// The node names, as `learn.sh` starts them.
pub const NODES: [&str; 4] = ["nao_sim", "learner", "stability_indicator", "supervisor"];

/// The directory of the debug node binaries (`$TODDLER_BIN` if set). Panics
/// with instructions when one is missing: a test must not build them.
pub fn require_binaries() -> PathBuf {
    let dir = std::env::var_os("TODDLER_BIN")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target/debug"));
    let missing: Vec<&str> = NODES.iter().copied().filter(|n| !dir.join(n).is_file()).collect();
    assert!(
        missing.is_empty(),
        "node binaries missing in {}: {} — run `cargo build --workspace --bins` first (launch-scripts/test.sh does)",
        dir.display(),
        missing.join(", ")
    );
    dir
}

/// One test at a time: the runs share two cores with whatever else is
/// running, and every test but the argument check drives a full lockstep loop.
/// Machine-wide too (an `flock` on a file in the temp directory): the tests'
/// ROS domains are fixed, so two checkouts' suites at once would share them.
pub fn serial() -> Serial {
    static LOCK: Mutex<()> = Mutex::new(());
    let guard = LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(std::env::temp_dir().join("toddler-e2e.lock"))
        .expect("open the e2e lock file");
    // SAFETY: flock on a descriptor this function owns.
    let rc = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX) };
    assert_eq!(rc, 0, "flock: {}", std::io::Error::last_os_error());
    Serial {
        _file: file,
        _guard: guard,
    }
}

/// Held while a test runs; the machine-wide lock goes with the file.
pub struct Serial {
    _file: File,
    _guard: MutexGuard<'static, ()>,
}

/// A launch script (`launch-scripts/learn.sh` unless said otherwise) running in its own process group (so a signal
/// to the group reaches the script and every node, as Ctrl-C on a terminal
/// does). Dropping it sends SIGTERM to the group, then SIGKILL to whatever
/// is left after 3 s, so nothing outlives a failed assertion.
pub struct Launch {
    script: String,
    child: Child,
    pgid: i32,
    status: Option<ExitStatus>,
    pub log: PathBuf,
}

impl Launch {
    /// Starts `learn.sh ARGS` with stdout and stderr into `log`.
    pub fn start(args: &[&str], log: &Path) -> Launch {
        Launch::script("learn.sh", args, log)
    }

    /// Starts `launch-scripts/SCRIPT ARGS` with stdout and stderr into `log`.
    pub fn script(script: &str, args: &[&str], log: &Path) -> Launch {
        let bin = require_binaries();
        let out = File::create(log).unwrap_or_else(|e| panic!("{}: {e}", log.display()));
        let err = out.try_clone().expect("clone log file");
        use std::os::unix::process::CommandExt;
        let mut cmd = Command::new("bash");
        cmd.arg(root().join("launch-scripts").join(script))
            .args(args)
            .env("TODDLER_BIN", &bin)
            .env_remove("ROS_AUTOMATIC_DISCOVERY_RANGE")
            .stdin(Stdio::null())
            .stdout(out)
            .stderr(err)
            .process_group(0);
        // Out of the harness's process group, the run would outlive a test
        // binary that is killed (not unwound): the script gets SIGTERM then
        // and stops its nodes.
        // SIGHUP as a terminal would deliver it, also when the harness was
        // started with it ignored (`nohup`): bash cannot trap a signal
        // ignored at its start, and the nodes would inherit the ignoring.
        // SAFETY: prctl and signal are async-signal-safe.
        unsafe {
            cmd.pre_exec(|| {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
                libc::signal(libc::SIGHUP, libc::SIG_DFL);
                Ok(())
            });
        }
        let child = cmd
            .spawn()
            .unwrap_or_else(|e| panic!("start launch-scripts/{script}: {e}"));
        let pgid = child.id() as i32;
        Launch {
            script: script.to_string(),
            child,
            pgid,
            status: None,
            log: log.to_path_buf(),
        }
    }

    pub fn pgid(&self) -> i32 {
        self.pgid
    }

    /// The script's exit status once it has exited.
    pub fn try_wait(&mut self) -> Option<ExitStatus> {
        if self.status.is_none() {
            self.status = self.child.try_wait().expect("try_wait");
        }
        self.status
    }

    /// Waits up to `limit` for the script to exit.
    pub fn wait_timeout(&mut self, limit: Duration) -> Option<ExitStatus> {
        let since = Instant::now();
        loop {
            if let Some(s) = self.try_wait() {
                return Some(s);
            }
            if since.elapsed() > limit {
                return None;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Watches the script's nodes until it exits or `limit` passes: each
    /// node process seen, by pid, as last seen. Call
    /// [`finish`](Self::finish) next.
    pub fn nodes_until_exit(&mut self, limit: Duration) -> BTreeMap<i32, NodeSeen> {
        let mut seen = BTreeMap::new();
        let since = Instant::now();
        while self.try_wait().is_none() && since.elapsed() < limit {
            for (name, pid) in self.node_pids() {
                if let Some(cpus) = cpus_allowed(pid) {
                    // A read that fails as the node exits keeps what was seen.
                    let slice_ns = toddler_kit::sched::slice_ns(pid)
                        .ok()
                        .or_else(|| seen.get(&pid).and_then(|n: &NodeSeen| n.slice_ns));
                    seen.insert(pid, NodeSeen { name, cpus, slice_ns });
                }
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        seen
    }

    /// Waits for the script to exit (panics with its log after `limit`) and
    /// returns its exit code.
    pub fn finish(&mut self, limit: Duration) -> i32 {
        match self.wait_timeout(limit) {
            Some(s) => s
                .code()
                .unwrap_or_else(|| panic!("{} killed by a signal: {s:?}\n{}", self.script, self.log_text())),
            None => panic!("{} still running after {limit:?}\n{}", self.script, self.log_text()),
        }
    }

    /// Sends `sig` to the script alone (as `kill PID` or a service manager does).
    pub fn signal_script(&self, sig: i32) {
        // SAFETY: kill(2) on the script's own pid.
        unsafe {
            libc::kill(self.pgid, sig);
        }
    }

    /// Sends `sig` to the whole process group.
    pub fn signal_group(&self, sig: i32) {
        // SAFETY: kill(2) with a negative pid signals a process group.
        unsafe {
            libc::kill(-self.pgid, sig);
        }
    }

    /// Live (non-zombie) processes of the group: (pid, comm).
    pub fn group_processes(&self) -> Vec<(i32, String)> {
        group_processes(self.pgid)
    }

    /// The node processes of the group: (name, pid), for each node running.
    pub fn node_pids(&self) -> Vec<(String, i32)> {
        let procs = self.group_processes();
        NODES
            .iter()
            .flat_map(|n| {
                // comm is truncated to 15 bytes ("stability_indic").
                let short: String = n.chars().take(15).collect();
                procs
                    .iter()
                    .filter(move |(_, c)| *c == short)
                    .map(move |(p, _)| (n.to_string(), *p))
            })
            .collect()
    }

    pub fn log_text(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }
}

impl Drop for Launch {
    fn drop(&mut self) {
        if self.try_wait().is_none() || !self.group_processes().is_empty() {
            self.signal_group(libc::SIGTERM);
            let since = Instant::now();
            while since.elapsed() < Duration::from_secs(3) {
                let _ = self.try_wait();
                if self.status.is_some() && self.group_processes().is_empty() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            self.signal_group(libc::SIGKILL);
            let _ = self.child.wait();
        }
    }
}

/// Parses `/proc/<pid>/stat`: (comm, state, pgrp, starttime in clock ticks).
pub fn proc_stat(pid: i32) -> Option<(String, char, i32, u64)> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let open = text.find('(')?;
    let close = text.rfind(')')?;
    let comm = text[open + 1..close].to_string();
    let rest: Vec<&str> = text[close + 1..].split_whitespace().collect();
    // rest[0] = state (field 3), rest[2] = pgrp (field 5), rest[19] = starttime (field 22).
    let state = rest.first()?.chars().next()?;
    let pgrp = rest.get(2)?.parse().ok()?;
    let start = rest.get(19)?.parse().ok()?;
    Some((comm, state, pgrp, start))
}

/// Datagrams the kernel dropped on `pid`'s UDP sockets because their receive
/// buffer was full: the `drops` column of `/proc/net/udp` and `udp6` for the
/// socket inodes among the process's open files.
pub fn udp_drops(pid: i32) -> u64 {
    let inodes: Vec<String> = std::fs::read_dir(format!("/proc/{pid}/fd"))
        .map(|dir| {
            dir.flatten()
                .filter_map(|fd| std::fs::read_link(fd.path()).ok())
                .filter_map(|l| {
                    let l = l.to_string_lossy().into_owned();
                    Some(l.strip_prefix("socket:[")?.strip_suffix(']')?.to_string())
                })
                .collect()
        })
        .unwrap_or_default();
    ["/proc/net/udp", "/proc/net/udp6"]
        .iter()
        .filter_map(|f| std::fs::read_to_string(f).ok())
        .flat_map(|text| {
            text.lines()
                .skip(1)
                .map(|l| l.split_whitespace().map(str::to_string).collect::<Vec<_>>())
                .collect::<Vec<_>>()
        })
        .filter(|cols| cols.get(9).is_some_and(|inode| inodes.contains(inode)))
        .filter_map(|cols| cols.get(12)?.parse::<u64>().ok())
        .sum()
}

/// True while `pid` exists and is not a zombie.
pub fn alive(pid: i32) -> bool {
    proc_stat(pid).is_some_and(|(_, state, ..)| state != 'Z' && state != 'X')
}

/// A node process as seen while it runs.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeSeen {
    pub name: String,
    /// The CPUs it may run on ([`cpus_allowed`]).
    pub cpus: String,
    /// Its main thread's scheduler slice, ns (`sched_getattr`).
    pub slice_ns: Option<u64>,
}

/// True when the running kernel is Linux `major.minor` or later.
pub fn kernel_at_least(major: u32, minor: u32) -> bool {
    let release = std::fs::read_to_string("/proc/sys/kernel/osrelease").unwrap_or_default();
    let mut parts = release.trim().split(['.', '-']).map(|p| p.parse::<u32>().unwrap_or(0));
    let (a, b) = (parts.next().unwrap_or(0), parts.next().unwrap_or(0));
    (a, b) >= (major, minor)
}

/// The CPUs `pid` may run on, as `/proc/<pid>/status` lists them ("0-1", "1").
pub fn cpus_allowed(pid: i32) -> Option<String> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    text.lines()
        .find_map(|l| l.strip_prefix("Cpus_allowed_list:"))
        .map(|v| v.trim().to_string())
}

/// Seconds since `pid` started (from `/proc`).
pub fn process_age_secs(pid: i32) -> Option<f64> {
    let (.., start) = proc_stat(pid)?;
    let ticks = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64;
    let uptime: f64 = std::fs::read_to_string("/proc/uptime")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()?;
    Some(uptime - start as f64 / ticks)
}

/// Live (non-zombie) processes whose process group is `pgid`.
pub fn group_processes(pgid: i32) -> Vec<(i32, String)> {
    let Ok(dir) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for entry in dir.flatten() {
        let Some(pid) = entry.file_name().to_str().and_then(|s| s.parse::<i32>().ok()) else {
            continue;
        };
        if let Some((comm, state, pgrp, _)) = proc_stat(pid)
            && pgrp == pgid
            && state != 'Z'
            && state != 'X'
        {
            out.push((pid, comm));
        }
    }
    out.sort();
    out
}

/// Runs `cmd` in a process group of its own to its end and returns its
/// output; a run that takes longer than `limit` (a hung validator, say) has
/// its whole group killed and fails the test with what it printed so far.
pub fn output_within(cmd: &mut Command, limit: Duration) -> std::process::Output {
    use std::io::Read;
    use std::os::unix::process::CommandExt;
    let mut child = cmd
        .process_group(0)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("spawn {cmd:?}: {e}"));
    let drain = |r: Option<Box<dyn Read + Send>>| {
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            if let Some(mut r) = r {
                let _ = r.read_to_end(&mut buf);
            }
            buf
        })
    };
    let out = drain(child.stdout.take().map(|s| Box::new(s) as Box<dyn Read + Send>));
    let err = drain(child.stderr.take().map(|s| Box::new(s) as Box<dyn Read + Send>));
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("try_wait") {
            break status;
        }
        if start.elapsed() > limit {
            // SAFETY: kill(2) with a negative pid signals the child's own group.
            unsafe {
                libc::kill(-(child.id() as i32), libc::SIGKILL);
            }
            let _ = child.wait();
            let text = String::from_utf8_lossy(&out.join().unwrap_or_default()).into_owned();
            panic!("{cmd:?} did not finish within {limit:?}; it printed:\n{text}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    std::process::Output {
        status,
        stdout: out.join().unwrap_or_default(),
        stderr: err.join().unwrap_or_default(),
    }
}

/// Polls `cond` every 5 ms until it holds (true) or `limit` passes (false).
pub fn wait_for(limit: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let since = Instant::now();
    while since.elapsed() < limit {
        if cond() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    cond()
}

/// The rows of `<run_dir>/summary.jsonl`. `theta` is re-read from the text
/// with `str::parse::<f64>` (exact): serde_json without its
/// `float_roundtrip` feature may parse a float 1 ulp off, and θ is compared
/// bit for bit with the bags' `/policy` messages.
pub fn read_summary(run_dir: &Path) -> Vec<Value> {
    let path = run_dir.join("summary.jsonl");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let mut row: Value =
                serde_json::from_str(l).unwrap_or_else(|e| panic!("{}: bad row {l:?}: {e}", path.display()));
            if let [theta] = &exact_arrays(l, "theta")[..] {
                row["theta"] = Value::from(theta.clone());
            }
            row
        })
        .collect()
}

/// Every `"key": [numbers]` array in a JSON text, parsed exactly.
pub fn exact_arrays(text: &str, key: &str) -> Vec<Vec<f64>> {
    let pat = format!("\"{key}\"");
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(at) = text[from..].find(&pat) {
        let rest = text[from + at + pat.len()..].trim_start();
        from += at + pat.len();
        let Some(rest) = rest.strip_prefix(':').map(str::trim_start) else {
            continue;
        };
        let Some(rest) = rest.strip_prefix('[') else { continue };
        let Some(end) = rest.find(']') else { continue };
        let nums: Result<Vec<f64>, _> = rest[..end]
            .split(',')
            .filter(|x| !x.trim().is_empty())
            .map(|x| x.trim().parse::<f64>())
            .collect();
        if let Ok(v) = nums {
            out.push(v);
        }
    }
    out
}

/// The learner's checkpoint: its state (the JSON after the header line) and
/// that JSON's text.
pub fn read_checkpoint(run_dir: &Path) -> (Value, String) {
    let path = run_dir.join("learner_checkpoint.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let body = text
        .split_once('\n')
        .map(|(_, b)| b)
        .unwrap_or_else(|| panic!("{}: no header line", path.display()));
    (
        serde_json::from_str(body).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
        body.to_string(),
    )
}

/// Sorted file names in `dir`.
pub fn file_names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[cfg(test)]
mod output_within_tests {
    use super::*;

    #[test]
    fn a_finished_command_gives_its_output() {
        let out = output_within(
            Command::new("sh").args(["-c", "echo out; echo err >&2"]),
            Duration::from_secs(30),
        );
        assert!(out.status.success());
        assert_eq!((out.stdout, out.stderr), (b"out\n".to_vec(), b"err\n".to_vec()));
    }

    #[test]
    fn an_overdue_command_fails_and_its_group_is_killed() {
        let marker = format!("toddler-overdue-{}", std::process::id());
        // The marked sleep is a grandchild that holds none of the pipes: only
        // a kill of the whole group stops it.
        let script = format!("(exec -a {marker} sleep 30 >/dev/null 2>&1) & wait");
        let r = std::panic::catch_unwind(|| {
            output_within(Command::new("bash").args(["-c", &script]), Duration::from_millis(300))
        });
        assert!(r.is_err(), "an overdue command must fail the test");
        std::thread::sleep(Duration::from_millis(200));
        let left = Command::new("pgrep").args(["-f", &marker]).output().unwrap();
        assert!(
            left.stdout.is_empty(),
            "left running: {}",
            String::from_utf8_lossy(&left.stdout)
        );
    }
}
