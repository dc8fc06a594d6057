//! Embeds every TOML file under `assets/` (so a new object, scene or task is a new file, and
//! binaries carry them), and the MuJoCo library's folder as RUNPATH (`scripts/env.sh` sets it).
use std::fmt::Write as _;
use std::path::Path;

fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    if let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    println!("cargo::rerun-if-changed={}", root.display());
    let mut out = String::from(
        "/// Every built-in asset: (path under `assets/`, text).\npub const BUILTIN: &[(&str, &str)] = &[\n",
    );
    let mut files = Vec::new();
    for kind in ["scenes", "objects", "tasks"] {
        let dir = root.join(kind);
        println!("cargo::rerun-if-changed={}", dir.display());
        let Ok(rd) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in rd.flatten() {
            let p = e.path();
            if p.extension().is_some_and(|x| x == "toml") {
                files.push((format!("{kind}/{}", e.file_name().to_string_lossy()), p));
            }
        }
    }
    files.sort();
    for (rel, p) in files {
        let _ = writeln!(
            out,
            "    ({rel:?}, include_str!({:?})),",
            p.display().to_string()
        );
    }
    out.push_str("];\n");
    let dest =
        Path::new(&std::env::var("OUT_DIR").unwrap_or_else(|_| ".".into())).join("builtin.rs");
    if let Err(e) = std::fs::write(&dest, out) {
        println!("cargo::warning=cannot write {}: {e}", dest.display());
    }
}
