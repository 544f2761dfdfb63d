//! Embeds every `.msg`/`.srv` file of this package (and the standard ROS 2
//! definitions under `ros/`) into the crate, so the ros2msg schema text written
//! into MCAP files comes from the very files colcon builds: never typed twice.

use std::{env, fs, path::Path};

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut entries = Vec::new();
    collect(&root.join("msg"), "toddler_msgs", "msg", &mut entries);
    collect(&root.join("srv"), "toddler_msgs", "srv", &mut entries);
    let ros = root.join("ros");
    let mut pkgs: Vec<_> = fs::read_dir(&ros).unwrap().map(|e| e.unwrap().path()).collect();
    pkgs.sort();
    for pkg in pkgs {
        let name = pkg.file_name().unwrap().to_str().unwrap().to_string();
        collect(&pkg.join("msg"), &name, "msg", &mut entries);
    }
    let mut out = String::from(
        "/// (package, kind, name, text) of every embedded interface file.\npub static FILES: &[(&str, &str, &str, &str)] = &[\n",
    );
    for (pkg, kind, name, path) in &entries {
        out.push_str(&format!(
            "    (\"{pkg}\", \"{kind}\", \"{name}\", include_str!({path:?})),\n"
        ));
    }
    out.push_str("];\n");
    fs::write(Path::new(&env::var("OUT_DIR").unwrap()).join("definitions.rs"), out).unwrap();
    println!("cargo:rerun-if-changed=msg");
    println!("cargo:rerun-if-changed=srv");
    println!("cargo:rerun-if-changed=ros");
}

fn collect(dir: &Path, pkg: &str, kind: &str, out: &mut Vec<(String, String, String, String)>) {
    let Ok(rd) = fs::read_dir(dir) else { return };
    let mut files: Vec<_> = rd.map(|e| e.unwrap().path()).collect();
    files.sort();
    for f in files {
        let ext = f.extension().and_then(|e| e.to_str()).unwrap_or("");
        if ext == "msg" || ext == "srv" {
            let name = f.file_stem().unwrap().to_str().unwrap().to_string();
            out.push((pkg.into(), kind.into(), name, f.to_str().unwrap().to_string()));
            println!("cargo:rerun-if-changed={}", f.display());
        }
    }
}
