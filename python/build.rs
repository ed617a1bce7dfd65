//! Bundles the repository's `assets/` (scenarios, vehicles, sweeps, recorded disturbances) into
//! the extension, so an installed package can run the bundled scenarios
//! (`uosl.bundled_scenario`) without the repository beside it.

use std::fmt::Write;
use std::path::Path;

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets");
    let mut files = Vec::new();
    for dir in ["scenarios", "vehicles", "sweeps", "disturbances"] {
        let d = root.join(dir);
        println!("cargo:rerun-if-changed={}", d.display());
        let mut entries: Vec<_> = std::fs::read_dir(&d)
            .unwrap_or_else(|e| panic!("{}: {e}", d.display()))
            .map(|e| e.expect("directory entry").path())
            .filter(|p| matches!(p.extension().and_then(|x| x.to_str()), Some("toml" | "csv")))
            .collect();
        entries.sort();
        for p in entries {
            let name = format!("{dir}/{}", p.file_name().unwrap().to_str().unwrap());
            files.push((name, p.canonicalize().expect("bundled file")));
        }
    }
    let mut out = String::from("/// Bundled asset files: (path under assets/, contents).\n");
    out.push_str("pub const BUNDLED: &[(&str, &str)] = &[\n");
    for (name, path) in &files {
        writeln!(
            out,
            "    ({name:?}, include_str!({:?})),",
            path.display().to_string()
        )
        .unwrap();
    }
    out.push_str("];\n");
    let dest = Path::new(&std::env::var("OUT_DIR").unwrap()).join("bundled.rs");
    std::fs::write(dest, out).expect("writes bundled.rs");
}
