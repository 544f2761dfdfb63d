//! A shorter scheduler slice for a node (the `sched_slice_us` parameter).
//!
//! Linux 6.12 and later let a `SCHED_OTHER` task ask for its own EEVDF slice
//! (`sched_setattr` with `sched_runtime`), and a woken task with a shorter
//! slice than the one running preempts it at once (`PREEMPT_SHORT`). A node
//! that shares a CPU with a busy one (the indicator beside the supervisor's
//! recorder) then answers its sample without waiting out the other's slice,
//! and both keep their CPU shares: unlike a nice level, which would starve
//! the recorder under load (`docs/results/benchmarks.md`, "Tenth look").

use crate::KitError;
use crate::params::ParamDecl;

/// The parameter: the slice to request, µs; 0 keeps the kernel's.
pub const SCHED_SLICE: &str = "sched_slice_us";

/// The kernel's bounds on a requested slice, µs.
const MIN_US: i64 = 100;
const MAX_US: i64 = 100_000;

/// Why `us` is not a slice to request (0 is: it requests none).
pub fn check(us: i64) -> Result<(), String> {
    if us == 0 || (MIN_US..=MAX_US).contains(&us) {
        Ok(())
    } else {
        Err(format!("a slice is {MIN_US} to {MAX_US} us, or 0 to keep the kernel's"))
    }
}

/// The declaration of [`SCHED_SLICE`], default 0.
pub fn sched_slice_decl() -> ParamDecl {
    ParamDecl::integer(
        SCHED_SLICE,
        0,
        "Scheduler slice to request for the node's threads, us (Linux 6.12+, 100 to 100000); 0 keeps the kernel's",
    )
    .int_range(0, MAX_US)
}

/// `struct sched_attr` of `sched_setattr(2)`.
#[cfg(target_os = "linux")]
#[repr(C)]
#[derive(Default)]
struct SchedAttr {
    size: u32,
    sched_policy: u32,
    sched_flags: u64,
    sched_nice: i32,
    sched_priority: u32,
    sched_runtime: u64,
    sched_deadline: u64,
    sched_period: u64,
    sched_util_min: u32,
    sched_util_max: u32,
}

/// Requests a slice of `us` µs (within [`check`]'s bounds) for the calling
/// thread, which the threads it starts afterwards inherit, keeping its
/// policy (`SCHED_OTHER`) and nice level. An error says why the kernel did
/// not take it: an older kernel accepts the call and ignores the slice,
/// which the read-back catches.
pub fn request_slice(us: i64) -> Result<(), KitError> {
    check(us).map_err(|why| KitError::Param(format!("{SCHED_SLICE} {us}: {why}")))?;
    set_slice(us as u64 * 1000)
}

#[cfg(target_os = "linux")]
fn getattr(pid: i32) -> std::io::Result<SchedAttr> {
    let mut a = SchedAttr::default();
    let size = std::mem::size_of::<SchedAttr>() as libc::c_long;
    // SAFETY: `a` is a `sched_attr` of `size` bytes for the kernel to fill.
    let r = unsafe {
        libc::syscall(
            libc::SYS_sched_getattr,
            pid as libc::c_long,
            &mut a as *mut SchedAttr,
            size,
            0 as libc::c_long,
        )
    };
    if r == 0 {
        Ok(a)
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// The scheduler slice of thread `tid` (0: the calling thread), ns: the
/// kernel's, or the one the thread asked for.
#[cfg(target_os = "linux")]
pub fn slice_ns(tid: i32) -> std::io::Result<u64> {
    getattr(tid).map(|a| a.sched_runtime)
}

#[cfg(target_os = "linux")]
fn set_slice(ns: u64) -> Result<(), KitError> {
    let os = |what: &str, e: std::io::Error| KitError::Other(format!("{SCHED_SLICE}: {what}: {e}"));
    let now = getattr(0).map_err(|e| os("sched_getattr", e))?;
    if now.sched_policy != libc::SCHED_OTHER as u32 {
        return Err(KitError::Other(format!(
            "{SCHED_SLICE}: the node runs under scheduling policy {}, not SCHED_OTHER; left as it is",
            now.sched_policy
        )));
    }
    let want = SchedAttr {
        size: std::mem::size_of::<SchedAttr>() as u32,
        sched_flags: now.sched_flags & libc::SCHED_FLAG_RESET_ON_FORK as u64,
        sched_nice: now.sched_nice,
        sched_runtime: ns,
        ..SchedAttr::default()
    };
    // SAFETY: `want` is a valid `sched_attr` of `want.size` bytes.
    let r = unsafe {
        libc::syscall(
            libc::SYS_sched_setattr,
            0 as libc::c_long,
            &want as *const SchedAttr,
            0 as libc::c_long,
        )
    };
    if r != 0 {
        return Err(os("sched_setattr", std::io::Error::last_os_error()));
    }
    let got = slice_ns(0).map_err(|e| os("sched_getattr", e))?;
    if got != ns {
        return Err(KitError::Other(format!(
            "{SCHED_SLICE}: the kernel kept a slice of {got} ns (a slice of one's own needs Linux 6.12 or later)"
        )));
    }
    Ok(())
}

#[cfg(not(target_os = "linux"))]
fn set_slice(_ns: u64) -> Result<(), KitError> {
    Err(KitError::Other(format!(
        "{SCHED_SLICE}: only Linux lets a task ask for a slice"
    )))
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;

    fn slice_ns() -> u64 {
        super::slice_ns(0).unwrap()
    }

    /// On its own thread, so no other test's thread gets the slice; the
    /// threads it starts afterwards inherit it.
    #[test]
    fn a_requested_slice_is_the_threads_and_its_childrens() {
        std::thread::spawn(|| {
            match request_slice(250) {
                Ok(()) => {}
                // A kernel before 6.12: said so, not hidden.
                Err(e) if e.to_string().contains("6.12") => return,
                Err(e) => panic!("{e}"),
            }
            assert_eq!(slice_ns(), 250_000);
            assert_eq!(std::thread::spawn(slice_ns).join().unwrap(), 250_000, "inherited");
        })
        .join()
        .unwrap();
        assert_ne!(slice_ns(), 250_000, "the test's own thread keeps its slice");
    }

    #[test]
    fn a_slice_outside_the_kernels_bounds_is_refused() {
        for us in [-1, 1, 99, 100_001] {
            let e = request_slice(us).unwrap_err().to_string();
            assert!(e.contains("100 to 100000 us"), "{us}: {e}");
        }
        assert!(check(0).is_ok() && check(100).is_ok() && check(100_000).is_ok());
    }

    /// A node that declares the parameter refuses a bad slice at start, with
    /// the parameter and where its value came from, before any DDS.
    #[test]
    fn a_node_refuses_a_bad_slice_before_it_joins_the_graph() {
        use crate::Kit;
        use crate::args::RosArgs;
        use crate::context::{ContextConfig, DiscoveryRange};
        let setup = |value: &str| {
            let args = RosArgs::parse(["--ros-args", "-p", &format!("sched_slice_us:={value}")]).unwrap();
            let config = ContextConfig {
                domain_id: 0,
                range: DiscoveryRange::Localhost,
            };
            Kit::setup("slice_test", vec![sched_slice_decl()], args, config).map(|s| s.params().integer(SCHED_SLICE))
        };
        assert_eq!(setup("250").unwrap(), 250);
        assert_eq!(setup("0").unwrap(), 0);
        for bad in ["50", "100001", "-1"] {
            let e = setup(bad).err().unwrap_or_else(|| panic!("{bad} accepted")).to_string();
            assert!(e.contains("sched_slice_us"), "{bad}: {e}");
        }
        let e = setup("50").err().unwrap().to_string();
        assert!(e.contains("100 to 100000 us") && e.contains("(from -p)"), "{e}");
    }
}
