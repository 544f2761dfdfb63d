//! Helpers shared by the kit's integration tests: a private ROS domain per
//! test, and child processes that are killed when the test ends, pass or fail.

#![allow(dead_code)] // each test binary uses a different subset

use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A ROS_DOMAIN_ID unlikely to clash with parallel tests or other engineers:
/// derived from the test process id and a per-test index, in 10..=99 (the
/// learner's tests use 100..=189, the interop test 190..=196, the end-to-end
/// tests 197..=232, so that suites run side by side do not meet).
pub fn domain(test_index: u32) -> String {
    (10 + (std::process::id().wrapping_mul(13).wrapping_add(test_index * 37)) % 90).to_string()
}

/// A node of the test's own (no parameters, loopback only) on `domain`, to
/// talk to the node under test.
pub fn client_kit(name: &str, domain: &str) -> toddler_kit::Kit {
    let cfg = toddler_kit::context::ContextConfig {
        domain_id: domain.parse().expect("domain id"),
        range: toddler_kit::context::DiscoveryRange::Localhost,
    };
    toddler_kit::Kit::new(
        name,
        vec![],
        toddler_kit::args::RosArgs::parse(Vec::<String>::new()).expect("no arguments"),
        cfg,
        toddler_kit::shutdown::Shutdown::manual(),
    )
    .expect("test node")
}

/// A child process killed on drop.
pub struct Proc(pub Option<Child>);

impl Proc {
    pub fn spawn(bin: &str, args: &[&str], domain: &str) -> Proc {
        let mut cmd = Command::new(bin);
        // SIGHUP as a terminal delivers it, also when the test itself was
        // started with it ignored (`nohup`), which a child would inherit.
        // SAFETY: signal is async-signal-safe.
        unsafe {
            std::os::unix::process::CommandExt::pre_exec(&mut cmd, || {
                libc::signal(libc::SIGHUP, libc::SIG_DFL);
                Ok(())
            });
        }
        let child = cmd
            .args(args)
            .env("ROS_DOMAIN_ID", domain)
            .env_remove("ROS_AUTOMATIC_DISCOVERY_RANGE")
            // A developer's RUST_LOG=debug could fill the pipes, which are
            // read only once the child has exited.
            .env_remove("RUST_LOG")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("spawn {bin}: {e}"));
        Proc(Some(child))
    }

    /// Waits up to `limit` for exit; kills the child if it is still running.
    pub fn finish(mut self, limit: Duration) -> Output {
        let mut child = self.0.take().expect("running");
        let start = Instant::now();
        while start.elapsed() < limit {
            if child.try_wait().expect("try_wait").is_some() {
                return child.wait_with_output().expect("output");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = child.kill();
        let out = child.wait_with_output().expect("output");
        panic!(
            "process did not finish within {limit:?}; stdout: {}",
            String::from_utf8_lossy(&out.stdout)
        );
    }

    /// Reads the child's stdout until a line containing `needle` (returned),
    /// for up to `limit`. The rest of stdout is drained and dropped, so the
    /// child never blocks on a full pipe; `finish` then reports no stdout.
    pub fn wait_for_line(&mut self, needle: &str, limit: Duration) -> String {
        let out = self.0.as_mut().and_then(|c| c.stdout.take()).expect("stdout piped");
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in std::io::BufRead::lines(std::io::BufReader::new(out)).map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        let deadline = Instant::now() + limit;
        loop {
            match rx.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
                Ok(line) if line.contains(needle) => return line,
                Ok(_) => {}
                Err(_) => panic!("no stdout line containing {needle:?} within {limit:?}"),
            }
        }
    }

    /// SIGTERM (what Ctrl-C in a launch script amounts to), then the output.
    pub fn terminate(self) -> Output {
        if let Some(c) = &self.0 {
            let _ = Command::new("kill").args(["-TERM", &c.id().to_string()]).status();
        }
        self.finish(Duration::from_secs(10))
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}
