//! Sweeps: deterministic for any thread count and any sharding, and merge joins shards.

mod common;
use common::{tmpdir, uosl};

use std::path::{Path, PathBuf};
use std::process::Output;

fn sweep_file(dir: &Path, body: &str) -> PathBuf {
    let scenario = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios/gust_step.toml");
    let p = dir.join("sweep.toml");
    std::fs::write(
        &p,
        format!(
            "name = \"t\"\nscenario = \"{}\"\n{body}",
            scenario.display()
        ),
    )
    .unwrap();
    p
}

const RANDOM: &str = r#"
runs = 5
seed = 11
controllers = ["proposed", "backstepping"]
set = { duration = 2.0 }
[[vary]]
field = "vehicle_overrides.suspension_point"
norm = [0.0, 0.2]
direction = [-0.923, 0.0, -0.385]
[[vary]]
field = "wind.turbulence_w20"
uniform = [0.0, 10.0]
"#;

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn same_bytes_for_any_thread_count_and_sharding() {
    let dir = tmpdir("det");
    let f = sweep_file(&dir, RANDOM);
    let f = f.to_str().unwrap();
    let out = |n: &str| dir.join(n).to_str().unwrap().to_string();
    ok(&uosl(&[
        "sweep",
        f,
        "--threads",
        "1",
        "--out",
        &out("t1"),
        "-q",
    ]));
    ok(&uosl(&[
        "sweep",
        f,
        "--threads",
        "2",
        "--out",
        &out("t2"),
        "-q",
    ]));
    ok(&uosl(&[
        "sweep",
        f,
        "--threads",
        "2",
        "--shard",
        "0/2",
        "--out",
        &out("s0"),
        "-q",
    ]));
    ok(&uosl(&[
        "sweep",
        f,
        "--threads",
        "1",
        "--shard",
        "1/2",
        "--out",
        &out("s1"),
        "-q",
    ]));
    ok(&uosl(&[
        "sweep-merge",
        &out("s0"),
        &out("s1"),
        "--out",
        &out("merged"),
        "--name",
        "t",
        "-q",
    ]));
    let read = |d: &str| std::fs::read(dir.join(d).join("results.csv")).unwrap();
    let t1 = read("t1");
    assert_eq!(t1, read("t2"), "1 vs 2 threads");
    assert_eq!(t1, read("merged"), "shards merged vs whole");
    // 5 runs × 2 controllers + header; shards are disjoint (runs 0,2,4 and 1,3).
    assert_eq!(String::from_utf8_lossy(&t1).lines().count(), 11);
    assert_eq!(String::from_utf8_lossy(&read("s0")).lines().count(), 7);
    assert_eq!(String::from_utf8_lossy(&read("s1")).lines().count(), 5);
    let summary = std::fs::read_to_string(dir.join("t1/summary.md")).unwrap();
    assert!(
        summary.contains("success rate")
            && summary.contains("proposed")
            && summary.contains("backstepping")
    );
    assert!(dir.join("t1/summary.png").exists());
    // Merging a shard twice is refused.
    let o = uosl(&[
        "sweep-merge",
        &out("s0"),
        &out("s0"),
        "--out",
        &out("bad"),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("both are shard 0/2"));
}

#[test]
fn grid_covers_the_product_and_bad_files_are_named() {
    let dir = tmpdir("grid");
    let f = sweep_file(&dir, "mode = \"grid\"\nset = { duration = 1.0 }\n[[vary]]\nfield = \"vehicle_overrides.load_mass\"\nvalues = [0.05, 0.1]\n[[vary]]\nfield = \"vehicle_overrides.cable_length\"\nvalues = [0.5, 1.0, 1.5]\n");
    let out = dir.join("o");
    ok(&uosl(&[
        "sweep",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]));
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 6);
    assert!(csv.lines().all(|l| !l.contains(",false,")), "{csv}");
    // A bad field in a draw fails that run with the scenario's own error, not the sweep.
    let f = sweep_file(&dir, "runs = 1\nset = { duration = 1.0 }\n[[vary]]\nfield = \"vehicle_overrides.load_mass\"\nuniform = [-2.0, -1.0]\n");
    ok(&uosl(&[
        "sweep",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]));
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert!(
        csv.contains(",false,") && csv.contains("vehicle_overrides.load_mass"),
        "{csv}"
    );
    // A malformed sweep file is a named error.
    let f = sweep_file(&dir, "runs = 1\n[[vary]]\nfield = \"duration\"\n");
    let o = uosl(&["sweep", f.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("vary[0]"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = uosl(&["sweep", f.to_str().unwrap(), "--shard", "3/2", "-q"]);
    assert_eq!(o.status.code(), Some(2)); // clap rejects the value
}

/// Every sweep seed gives valid run seeds (seed 1 made every run's seed overflow i64 in TOML and
/// fail, with exit 0); absurd sizes and empty value lists are named errors before any work;
/// shards of different sweeps are refused by sweep-merge; and failure reasons stay on one line.
#[test]
fn hostile_sweeps_are_named_errors_or_correct_runs() {
    let dir = tmpdir("hostile");
    let out = |n: &str| dir.join(n).to_str().unwrap().to_string();
    let f = sweep_file(
        &dir,
        "runs = 3\nseed = 1\nset = { duration = 1.0 }\n[[vary]]\nfield = \"wind.turbulence_w20\"\nuniform = [0.0, 5.0]\n",
    );
    ok(&uosl(&[
        "sweep",
        f.to_str().unwrap(),
        "--out",
        &out("seed1"),
        "-q",
    ]));
    let csv = std::fs::read_to_string(dir.join("seed1/results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4, "{csv}");
    assert!(csv.lines().skip(1).all(|l| l.contains(",true,")), "{csv}");
    for (body, needle) in [
        ("runs = 9223372036854775807\n", "max_jobs"),
        ("runs = 1000000000\n", "max_jobs"),
        (
            "mode = \"grid\"\n[[vary]]\nfield = \"seed\"\nvalues = []\n",
            "vary[0].values",
        ),
        (
            "runs = 2\n[[vary]]\nfield = \"seed\"\nvalues = []\n",
            "vary[0].values",
        ),
    ] {
        let f = sweep_file(&dir, body);
        let o = uosl(&["sweep", f.to_str().unwrap(), "--out", &out("bad"), "-q"]);
        assert_eq!(o.status.code(), Some(1), "{body}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(
            e.contains(needle) && e.contains("sweep.toml"),
            "{body}: {e}"
        );
        assert!(!dir.join("bad").exists());
    }
    // A run whose error has several lines keeps one CSV line.
    let f = sweep_file(
        &dir,
        "runs = 1\nset = { duration = 1.0, seed = \"many\" }\n",
    );
    ok(&uosl(&[
        "sweep",
        f.to_str().unwrap(),
        "--out",
        &out("fail"),
        "-q",
    ]));
    let csv = std::fs::read_to_string(dir.join("fail/results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 2, "{csv}");
    assert!(csv.contains(",false,"), "{csv}");
    // Shards of two different sweeps (other varied fields) do not merge.
    let g = sweep_file(
        &dir,
        "runs = 2\nset = { duration = 1.0 }\n[[vary]]\nfield = \"vehicle_overrides.load_mass\"\nuniform = [0.05, 0.08]\n",
    );
    ok(&uosl(&[
        "sweep",
        g.to_str().unwrap(),
        "--out",
        &out("other"),
        "-q",
    ]));
    let o = uosl(&[
        "sweep-merge",
        &out("seed1"),
        &out("other"),
        "--out",
        &out("mixed"),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("differ") && e.contains("results.csv"), "{e}");
    assert!(!dir.join("mixed").exists());
}
