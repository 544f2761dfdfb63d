//! Names the commit the supervisor is built from, for each bag's
//! `software` metadata: `toddler 0.1.0` alone would not tell two builds
//! apart.

use std::path::Path;
use std::process::Command;

/// What the node binaries are built from: a change elsewhere (a README)
/// makes no other build.
const SOURCES: [&str; 6] = ["nodes", "msgs", "sim", "third_party", "Cargo.toml", "Cargo.lock"];

fn git(root: &Path, args: &[&str]) -> Option<String> {
    let out = Command::new("git").current_dir(root).args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    let manifest = std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR");
    let root = Path::new(&manifest).join("../..");
    println!("cargo:rerun-if-changed=build.rs");
    let version = match git(&root, &["rev-parse", "--short=12", "HEAD"]) {
        Some(commit) => {
            // A new commit, a checkout, or an edit of any source the nodes
            // are built from: `git diff` compares those with HEAD.
            let branch = git(&root, &["symbolic-ref", "-q", "HEAD"]);
            for path in ["HEAD", "index", "packed-refs"].into_iter().chain(branch.as_deref()) {
                // A path that does not exist would make every build rerun this.
                if let Some(p) = git(&root, &["rev-parse", "--git-path", path]).map(|p| root.join(p))
                    && p.exists()
                {
                    println!("cargo:rerun-if-changed={}", p.display());
                }
            }
            for path in SOURCES {
                println!("cargo:rerun-if-changed={}", root.join(path).display());
            }
            let diff = ["diff", "--quiet", "HEAD", "--"].into_iter().chain(SOURCES);
            let dirty = git(&root, &diff.collect::<Vec<_>>()).is_none();
            format!(
                "git {commit}{}",
                if dirty { ", with changes not committed" } else { "" }
            )
        }
        None => "not built from a git checkout".to_string(),
    };
    println!("cargo:rustc-env=TODDLER_SOURCE={version}");
}
