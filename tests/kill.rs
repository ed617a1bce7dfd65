//! `kill -9` at arbitrary points of `simulate`, `compare` and `sweep` never leaves an output
//! directory that looks finished (every directory that exists has its manifest, and the
//! manifest's files are all there, at their sizes), and a sweep killed again and again and
//! resumed with `--resume` ends byte-identical to an uninterrupted one.

mod common;
use common::tmpdir;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn start(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_uosl"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("starts")
}

/// Kills `child` with SIGKILL after `after`, unless it finished first; true when it was killed.
fn kill_after(mut child: Child, after: Duration) -> bool {
    let t0 = Instant::now();
    while t0.elapsed() < after {
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let killed = child.try_wait().unwrap().is_none();
    let _ = child.kill();
    let _ = child.wait();
    killed
}

/// Either absent, or complete: a manifest whose every file exists at its size.
fn absent_or_complete(dir: &Path) {
    if !dir.exists() {
        return;
    }
    let manifest = dir.join("manifest.json");
    assert!(
        manifest.is_file(),
        "{} exists without a manifest: it looks finished but is not",
        dir.display()
    );
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&manifest).unwrap()).unwrap();
    for f in m["files"].as_array().unwrap() {
        let (name, bytes) = (f[0].as_str().unwrap(), f[1].as_u64().unwrap());
        let len = std::fs::metadata(dir.join(name)).map(|m| m.len());
        assert_eq!(len.ok(), Some(bytes), "{}: {name}", dir.display());
    }
}

/// A reproducible sequence of delays in [0, max).
fn delays(n: usize, max_ms: u64, seed: u64) -> Vec<Duration> {
    let mut x = seed;
    (0..n)
        .map(|_| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            Duration::from_millis((x >> 33) % max_ms)
        })
        .collect()
}

fn sweep_file(dir: &Path) -> PathBuf {
    let scenario = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios/gust_step.toml");
    let p = dir.join("sweep.toml");
    std::fs::write(
        &p,
        format!(
            "name = \"kill\"\nscenario = \"{}\"\nruns = 10\nseed = 5\ncontrollers = [\"proposed\", \"pid\"]\nset = {{ duration = 3.0 }}\n[[vary]]\nfield = \"wind.turbulence_w20\"\nuniform = [0.0, 8.0]\n",
            scenario.display()
        ),
    )
    .unwrap();
    p
}

#[test]
fn killed_runs_never_leave_a_finished_looking_directory() {
    let dir = tmpdir("kill");
    let sweep = sweep_file(&dir);
    let sweep = sweep.to_str().unwrap();
    let mut killed = 0;
    let mut cases = 0;
    type Args = fn(&str, &str) -> Vec<String>;
    let commands: [(&str, Args, u64); 3] = [
        (
            "simulate",
            |out, _| {
                [
                    "simulate",
                    "assets/scenarios/flight_L012.toml",
                    "--plant",
                    "analytic",
                ]
                .iter()
                .map(|s| s.to_string())
                .chain(["--out".into(), out.into(), "-q".into()])
                .collect()
            },
            1500,
        ),
        (
            "compare",
            |out, _| {
                [
                    "compare",
                    "assets/scenarios/gust_step.toml",
                    "--plant",
                    "analytic",
                    "--controllers",
                    "proposed,geometric,pid",
                ]
                .iter()
                .map(|s| s.to_string())
                .chain(["--out".into(), out.into(), "-q".into()])
                .collect()
            },
            1500,
        ),
        (
            "sweep",
            |out, sweep| {
                ["sweep", sweep, "--threads", "2", "--out", out, "-q"]
                    .iter()
                    .map(|s| s.to_string())
                    .collect()
            },
            2000,
        ),
    ];
    for (ci, (name, args, max_ms)) in commands.iter().enumerate() {
        // Kills land within the time this command takes uninterrupted on this machine (at
        // most `max_ms`), so that most land mid-run however fast the machine is.
        let whole = dir.join(format!("{name}-whole"));
        let a = args(whole.to_str().unwrap(), sweep);
        let t0 = Instant::now();
        let status = Command::new(env!("CARGO_BIN_EXE_uosl"))
            .args(&a)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .unwrap();
        assert!(status.success(), "{name} runs uninterrupted");
        let span_ms = (t0.elapsed().as_millis() as u64).clamp(20, *max_ms);
        for (i, d) in delays(8, span_ms, ci as u64 + 1).into_iter().enumerate() {
            let out = dir.join(format!("{name}-{i}"));
            let a = args(out.to_str().unwrap(), sweep);
            let a: Vec<&str> = a.iter().map(String::as_str).collect();
            killed += kill_after(start(&a), d) as usize;
            cases += 1;
            absent_or_complete(&out);
        }
    }
    assert!(cases >= 20);
    // Most kills must land mid-run, or the test shows nothing.
    assert!(
        killed >= cases / 2,
        "only {killed} of {cases} runs were killed mid-way"
    );
}

#[test]
fn a_killed_sweep_resumes_to_the_same_bytes() {
    let dir = tmpdir("resume");
    let sweep = sweep_file(&dir);
    let sweep = sweep.to_str().unwrap();
    let whole = dir.join("whole");
    let t0 = Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_uosl"))
        .args(["sweep", sweep, "--out", whole.to_str().unwrap(), "-q"])
        .output()
        .unwrap();
    let span = t0.elapsed();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = dir.join("interrupted");
    let o = out.to_str().unwrap();
    let mut kills = 0;
    // Each kill lands 15-35 % of the uninterrupted sweep's time into a run, whatever this
    // machine's speed: every run gets some jobs done, and at least two kills land before the
    // remaining work gets shorter than a delay.
    let span_ms = (span.as_millis() as u64).max(20);
    for (i, d) in delays(40, span_ms / 5, 99).into_iter().enumerate() {
        let mut args = vec!["sweep", sweep, "--out", o, "-q"];
        if i > 0 {
            args.push("--resume");
        }
        if !kill_after(start(&args), d + Duration::from_millis(span_ms * 3 / 20)) {
            break;
        }
        kills += 1;
        absent_or_complete(&out);
    }
    assert!(kills >= 2, "the sweep was killed only {kills} times");
    if !out.join("manifest.json").exists() {
        let s = Command::new(env!("CARGO_BIN_EXE_uosl"))
            .args(["sweep", sweep, "--out", o, "-q", "--resume"])
            .status()
            .unwrap();
        assert!(s.success());
    }
    for f in ["results.csv", "summary.md"] {
        assert_eq!(
            std::fs::read_to_string(whole.join(f)).unwrap(),
            std::fs::read_to_string(out.join(f)).unwrap(),
            "{f} after {kills} kills and resumes"
        );
    }
    // The journal is gone once the output is complete.
    assert!(!dir.join(".interrupted.sweep-journal").exists());
}
