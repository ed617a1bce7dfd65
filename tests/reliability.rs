//! Hostile inputs, second round: each test shows one class of defect fixed, run as a user (or a
//! careless cluster script) would: outputs that may replace only what uosl owns, sweep journals
//! and merges, bounded work, no NaN or made-up number in any output, file contents never
//! echoed, and physical inputs that do not depend on the step.

mod common;
use common::{tmpdir, uosl};

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", stderr(o));
}

fn refused(o: &Output, words: &str) {
    assert_eq!(o.status.code(), Some(1), "exit code; stderr: {}", stderr(o));
    assert!(
        stderr(o).contains(words),
        "expected `{words}` in: {}",
        stderr(o)
    );
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs uosl with a deadline: a hang is a failure, not a stuck test.
fn uosl_within(args: &[&str], limit: Duration) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_uosl"))
        .args(args)
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > limit {
            let _ = child.kill();
            panic!("uosl {args:?} did not finish within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

fn mkfifo(p: &Path) {
    let st = Command::new("mkfifo").arg(p).status().unwrap();
    assert!(st.success());
}

/// Files in `dir` whose names end in `.partial` (a temporary that outlived its process).
fn partials(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".partial"))
        .collect()
}

const SHORT: [&str; 4] = ["--set", "duration=0.05", "--set", "record.plots=false"];

fn simulate(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "simulate",
        "assets/scenarios/hover_swing.toml",
        "--plant",
        "analytic",
        "--out",
        s(out),
        "-q",
    ];
    args.extend(SHORT);
    args.extend(extra);
    uosl(&args)
}

/// `--rrd` and `--out` replace only regular files and directories uosl wrote: a symbolic link,
/// a FIFO, a device node or a directory is refused by name and left as it was; a `--rrd` that
/// would collide with a file the command writes is refused before any work; a failed run
/// leaves no temporary `.rrd` behind.
#[test]
fn outputs_replace_only_what_uosl_owns() {
    let dir = tmpdir("owns");
    let out = dir.join("o");
    // A symbolic link as the .rrd: refused, the link and its target untouched.
    let target = dir.join("target.txt");
    std::fs::write(&target, "keep").unwrap();
    let link = dir.join("link.rrd");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    refused(&simulate(&out, &["--rrd", s(&link)]), "symbolic link");
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "keep");
    assert!(!out.exists(), "nothing written before the refusal");
    // A FIFO.
    let fifo = dir.join("pipe.rrd");
    mkfifo(&fifo);
    refused(&simulate(&out, &["--rrd", s(&fifo)]), "FIFO");
    // A character device (as root, which CI is: the case that replaced a node under /dev).
    let dev = dir.join("null.rrd");
    let made = Command::new("mknod")
        .arg(&dev)
        .args(["c", "1", "3"])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if made {
        refused(&simulate(&out, &["--rrd", s(&dev)]), "character device");
        use std::os::unix::fs::FileTypeExt;
        assert!(std::fs::symlink_metadata(&dev)
            .unwrap()
            .file_type()
            .is_char_device());
    }
    // A directory.
    refused(&simulate(&out, &["--rrd", s(&dir)]), "a directory");
    // Colliding with the command's own files, or the output directory itself.
    for name in [
        "manifest.json",
        "trajectory.csv",
        "metrics.json",
        "plots/x.png",
    ] {
        refused(
            &simulate(&out, &["--rrd", s(&out.join(name))]),
            "collide with the files the command writes",
        );
    }
    refused(
        &simulate(&out, &["--rrd", s(&out)]),
        "the output directory itself",
    );
    // Another spelling of the same place collides too.
    let dotted = format!("{}/./x/../manifest.json", out.display());
    refused(
        &simulate(&out, &["--rrd", &dotted]),
        "collide with the files the command writes",
    );
    assert!(!out.exists());
    // A .rrd inside the output, in a subdirectory, is written with the rest and listed.
    ok(&simulate(&out, &["--rrd", s(&out.join("views/run.rrd"))]));
    let manifest = std::fs::read_to_string(out.join("manifest.json")).unwrap();
    assert!(manifest.contains("views/run.rrd"), "{manifest}");
    // --out at a symbolic link to a complete output: refused, the link kept.
    let out_link = dir.join("o_link");
    std::os::unix::fs::symlink(&out, &out_link).unwrap();
    refused(&simulate(&out_link, &[]), "symbolic link");
    assert!(out.join("manifest.json").is_file());
    // A run that fails cleanly leaves no temporary .rrd beside its target.
    let flip = dir.join("flip.toml");
    std::fs::write(
        &flip,
        format!(
            "name = \"flip\"\nvehicle = \"{}\"\nduration = 2.0\n[[inputs]]\nt_end = 2.0\ncollective_thrust = 13.6\nbody_torque = [0.0, 2.0, 0.0]\n",
            root().join("assets/vehicles/paper_quad.toml").display()
        ),
    )
    .unwrap();
    let rrd = dir.join("flip.rrd");
    let o = uosl(&[
        "simulate",
        s(&flip),
        "--plant",
        "analytic",
        "--rrd",
        s(&rrd),
        "--out",
        s(&dir.join("flip_out")),
        "-q",
    ]);
    refused(&o, "domain");
    assert!(!rrd.exists());
    assert_eq!(partials(&dir), Vec::<String>::new());
}

fn sweep_file(dir: &Path, name: &str, scenario: &Path, runs: usize) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(
        &p,
        format!(
            "name = \"rel\"\nscenario = \"{}\"\nruns = {runs}\nseed = 3\ncontrollers = [\"proposed\", \"pid\"]\nset = {{ duration = 0.3 }}\n[[vary]]\nfield = \"wind.turbulence_w20\"\nuniform = [0.0, 5.0]\n",
            scenario.display()
        ),
    )
    .unwrap();
    p
}

fn results_rows(out: &Path) -> Vec<String> {
    std::fs::read_to_string(out.join("results.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(String::from)
        .collect()
}

/// A journal whose file is a FIFO is refused (not read for ever); repeated journal lines and
/// rows of jobs the sweep does not have never reach results.csv; a changed input file makes
/// the journal another sweep's; another spelling of the sweep's path is the same sweep.
#[test]
fn sweep_journals_hold_only_this_sweep_s_jobs() {
    let dir = tmpdir("journal");
    let scenario = dir.join("gust.toml");
    let base = std::fs::read_to_string(root().join("assets/scenarios/gust_step.toml")).unwrap();
    let base = base.replace(
        "vehicle = \"../vehicles/paper_quad.toml\"",
        &format!(
            "vehicle = \"{}\"",
            root().join("assets/vehicles/paper_quad.toml").display()
        ),
    );
    std::fs::write(&scenario, &base).unwrap();
    let f = sweep_file(&dir, "sweep.toml", &scenario, 3);
    let out = dir.join("out");
    // The whole sweep, uninterrupted: the reference bytes.
    let whole = dir.join("whole");
    ok(&uosl(&["sweep", s(&f), "--out", s(&whole), "-q"]));
    let reference = std::fs::read(whole.join("results.csv")).unwrap();
    assert_eq!(results_rows(&whole).len(), 6);
    // A journal as an interrupted run leaves it: the identity, and the rows so far, then a
    // duplicated line and a row of a run this sweep does not have.
    let journal = dir.join(".out.sweep-journal");
    let run_journal = |resume: bool| {
        let mut a = vec!["sweep", s(&f), "--out", s(&out), "-q"];
        if resume {
            a.push("--resume");
        }
        uosl_within(&a, Duration::from_secs(120))
    };
    ok(&run_journal(false));
    // Make a journal by hand from the complete output's rows: rebuild it as a kill leaves it.
    std::fs::create_dir_all(&journal).unwrap();
    let id = uosl::sweep::identity(&uosl::config::Sweep::load(&f).unwrap(), None).unwrap();
    std::fs::write(journal.join("sweep.id"), &id).unwrap();
    let (_, rows) = uosl::sweep::parse_results(&out.join("results.csv")).unwrap();
    let mut lines = String::new();
    for r in &rows[..3] {
        lines.push_str(&serde_json::to_string(r).unwrap());
        lines.push('\n');
    }
    lines.push_str(&serde_json::to_string(&rows[0]).unwrap());
    lines.push('\n');
    let mut alien = rows[1].clone();
    alien.run = 999;
    lines.push_str(&serde_json::to_string(&alien).unwrap());
    lines.push('\n');
    let mut reseeded = rows[2].clone();
    reseeded.seed ^= 1;
    lines.push_str(&serde_json::to_string(&reseeded).unwrap());
    lines.push('\n');
    std::fs::write(journal.join("rows.jsonl"), lines).unwrap();
    ok(&run_journal(true));
    assert_eq!(std::fs::read(out.join("results.csv")).unwrap(), reference);
    assert!(
        !journal.exists(),
        "the journal is removed once the output is complete"
    );
    // The same sweep, its path spelled another way: the same identity.
    let dotted = dir.join(".").join("sweep.toml");
    let a = uosl::sweep::identity(&uosl::config::Sweep::load(&f).unwrap(), None).unwrap();
    let b = uosl::sweep::identity(&uosl::config::Sweep::load(&dotted).unwrap(), None).unwrap();
    assert_eq!(a, b);
    // A journal of the sweep before its base scenario changed: another sweep.
    std::fs::create_dir_all(&journal).unwrap();
    std::fs::write(journal.join("sweep.id"), &id).unwrap();
    std::fs::write(journal.join("rows.jsonl"), "").unwrap();
    std::fs::write(&scenario, base.replace("seed = ", "seed = 1")).unwrap();
    refused(&run_journal(true), "have changed since");
    std::fs::write(&scenario, &base).unwrap();
    // A journal file that is a FIFO: refused at once.
    std::fs::remove_file(journal.join("rows.jsonl")).unwrap();
    mkfifo(&journal.join("rows.jsonl"));
    refused(&run_journal(true), "FIFO");
    std::fs::remove_file(journal.join("rows.jsonl")).unwrap();
    std::fs::remove_file(journal.join("sweep.id")).unwrap();
    mkfifo(&journal.join("sweep.id"));
    refused(&run_journal(true), "FIFO");
    std::fs::remove_dir_all(&journal).unwrap();
}

/// Two processes on one output: the second is refused, naming the first, and the first
/// completes.
#[test]
fn a_second_process_on_one_output_is_refused() {
    let dir = tmpdir("lock");
    let scenario = root().join("assets/scenarios/gust_step.toml");
    let f = sweep_file(&dir, "sweep.toml", &scenario, 40);
    let out = dir.join("out");
    let first = Command::new(env!("CARGO_BIN_EXE_uosl"))
        .args(["sweep", s(&f), "--out", s(&out), "-q", "--threads", "1"])
        .current_dir(root())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let lock = dir.join(".out.lock");
    let t0 = Instant::now();
    while !lock.exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the first sweep took its lock"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let second = uosl_within(
        &["sweep", s(&f), "--out", s(&out), "-q", "--resume"],
        Duration::from_secs(60),
    );
    let pid = first.id();
    let o = first.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    refused(
        &second,
        &format!("uosl process {pid} is writing this output now"),
    );
    assert_eq!(results_rows(&out).len(), 80);
    assert!(!lock.exists());
}

/// `sweep-merge` joins every shard of one sweep or nothing: another sweep's shard, a missing
/// shard and a non-finite number are named errors.
#[test]
fn merges_need_every_shard_of_one_sweep_and_finite_numbers() {
    let dir = tmpdir("merge");
    let scenario = root().join("assets/scenarios/gust_step.toml");
    let f = sweep_file(&dir, "a.toml", &scenario, 4);
    let g = sweep_file(&dir, "b.toml", &scenario, 5);
    for (file, tag) in [(&f, "a"), (&g, "b")] {
        for k in 0..2 {
            ok(&uosl(&[
                "sweep",
                s(file),
                "--shard",
                &format!("{k}/2"),
                "--out",
                s(&dir.join(format!("{tag}{k}"))),
                "-q",
            ]));
        }
    }
    let d = |n: &str| dir.join(n).to_str().unwrap().to_string();
    ok(&uosl(&[
        "sweep-merge",
        &d("a0"),
        &d("a1"),
        "--out",
        &d("m"),
        "-q",
    ]));
    assert_eq!(results_rows(&dir.join("m")).len(), 8);
    refused(
        &uosl(&["sweep-merge", &d("a0"), &d("b1"), "--out", &d("m2"), "-q"]),
        "another sweep",
    );
    refused(
        &uosl(&["sweep-merge", &d("a0"), "--out", &d("m3"), "-q"]),
        "missing: 1/2",
    );
    refused(
        &uosl(&["sweep-merge", &d("a0"), &d("a0"), "--out", &d("m4"), "-q"]),
        "both are shard 0/2",
    );
    // Non-finite numbers in a shard: refused with the file and line.
    for bad in ["NaN", "inf", "1e309"] {
        let text = std::fs::read_to_string(dir.join("a1/results.csv")).unwrap();
        let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        let col = header
            .iter()
            .position(|h| *h == "swing_rms_beta_deg")
            .unwrap();
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        let mut fields: Vec<String> = lines[1].split(',').map(String::from).collect();
        fields[col] = bad.into();
        lines[1] = fields.join(",");
        let shard = dir.join(format!("bad-{bad}"));
        copy_dir(&dir.join("a1"), &shard);
        std::fs::write(shard.join("results.csv"), lines.join("\n") + "\n").unwrap();
        let o = uosl(&["sweep-merge", &d("a0"), s(&shard), "--out", &d("m5"), "-q"]);
        refused(&o, "results.csv: line 2: swing_rms_beta_deg");
        assert!(stderr(&o).contains("not a finite number"), "{}", stderr(&o));
    }
    // Huge but finite metrics: the merge draws summary.png and finishes.
    let text = std::fs::read_to_string(dir.join("a1/results.csv")).unwrap();
    let huge = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                return l.to_string();
            }
            let mut f: Vec<String> = l.split(',').map(String::from).collect();
            let n = f.len();
            f[n - 1] = if i % 2 == 0 { "1.7e308" } else { "-1.7e308" }.into();
            f[3] = if i % 2 == 0 { "1.79e308" } else { "-1.79e308" }.into();
            f.join(",")
        })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n";
    let shard = dir.join("huge");
    copy_dir(&dir.join("a1"), &shard);
    std::fs::write(shard.join("results.csv"), huge).unwrap();
    ok(&uosl_within(
        &["sweep-merge", &d("a0"), s(&shard), "--out", &d("m6"), "-q"],
        Duration::from_secs(60),
    ));
    assert!(dir.join("m6/summary.png").is_file());
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_file() {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

/// A sweep whose every run fails says "no successful run" and prints no statistic of nothing.
#[test]
fn a_sweep_with_no_successful_run_says_so() {
    let dir = tmpdir("nosuccess");
    let p = dir.join("sweep.toml");
    std::fs::write(
        &p,
        format!(
            "name = \"fails\"\nscenario = \"{}\"\nmode = \"grid\"\ncontrollers = [\"pid\"]\n[[vary]]\nfield = \"duration\"\nvalues = [-1.0, -2.0]\n",
            root().join("assets/scenarios/gust_step.toml").display()
        ),
    )
    .unwrap();
    let out = dir.join("out");
    ok(&uosl(&["sweep", s(&p), "--out", s(&out), "-q"]));
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(
        md.contains("| pid | 2 | 0.0 % | no successful run |"),
        "{md}"
    );
    for bad in ["NaN", "inf", "-0.000"] {
        assert!(!md.contains(bad), "{bad} in {md}");
    }
}

/// An error about a file's content quotes at most a short escaped excerpt: pointed at a file
/// of secrets (a password hash, an environment), it never prints a whole line.
#[test]
fn errors_quote_no_more_than_an_excerpt_of_a_file() {
    let dir = tmpdir("leak");
    let secret =
        "root:$6$saltsalt$0123456789abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOP:19000:0:99999:7:::";
    let shadow = dir.join("shadow");
    std::fs::write(&shadow, format!("{secret}\ndaemon:*:19000:0:99999:7:::\n")).unwrap();
    let environ = dir.join("environ");
    std::fs::write(
        &environ,
        "HOME=/root\0AWS_SECRET_ACCESS_KEY=wJalrXUtnFEMIK7MDENGbPxRfiCYEXAMPLEKEYabcdef\0",
    )
    .unwrap();
    let mut checked = 0;
    for file in [&shadow, &environ] {
        // As a scenario, and as the recorded wind and force files of a scenario.
        let scenario = dir.join("s.toml");
        let base = std::fs::read_to_string(root().join("assets/scenarios/recorded_gust.toml"))
            .unwrap()
            .replace("../", &format!("{}/assets/", root().display()));
        let wind = base.replace(
            &format!("{}/assets/disturbances/gust_wind.csv", root().display()),
            s(file),
        );
        assert_ne!(wind, base, "the wind file's line was found");
        std::fs::write(&scenario, &wind).unwrap();
        for o in [
            uosl(&["simulate", s(file), "-q"]),
            uosl(&["simulate", s(&scenario), "-q"]),
        ] {
            refused(&o, s(file));
            let e = stderr(&o);
            for leak in [
                &secret[..41],
                "0123456789abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOP",
                "wJalrXUtnFEMIK7MDENGbPxRfiCYEXAMPLEKEYabcdef",
            ] {
                assert!(!e.contains(leak), "the error quotes `{leak}`: {e}");
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 4);
}

/// A run's physical inputs do not depend on its step: a push of duration 0 lasts one step of
/// the scenario's own step whatever step a run takes, so `validate` reports the analytic
/// plant within 1e-6 m of its dt/16 reference on every bundled scenario with a push (that
/// both plants run), and a slack interval still open at the end is shown as open, not NaN.
#[test]
fn validate_sees_the_same_pushes_at_every_step() {
    let mut validated = 0;
    for e in std::fs::read_dir(root().join("assets/scenarios")).unwrap() {
        let p = e.unwrap().path();
        let text = std::fs::read_to_string(&p).unwrap();
        if !text.contains("[[pushes]]") {
            continue;
        }
        let sc = uosl::config::Scenario::load(&p).unwrap();
        if !sc.is_deterministic()
            || uosl::assemble::plant(&sc, uosl::plant::PlantKind::Analytic).is_err()
        {
            continue;
        }
        let dir = tmpdir(&format!("pushdt-{}", sc.name));
        let o = uosl(&["validate", s(&p), "--out", s(&dir.join("v")), "-q"]);
        ok(&o);
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("v/validation.json")).unwrap())
                .unwrap();
        let err = v["analytic_vs_reference"]["load_position_m"]["max"]
            .as_f64()
            .unwrap_or_else(|| panic!("{}: {v:#}", sc.name));
        assert!(err < 1e-6, "{}: analytic vs reference {err:e} m", sc.name);
        validated += 1;
    }
    assert!(validated >= 2, "slack_toss and slack_toss_closed");
    // Still slack at the end.
    let dir = tmpdir("open-slack");
    let o = uosl(&[
        "validate",
        "assets/scenarios/slack_toss.toml",
        "--set",
        "duration=1.3",
        "--out",
        s(&dir.join("v")),
        "-q",
    ]);
    ok(&o);
    let md = std::fs::read_to_string(dir.join("v/validation.md")).unwrap();
    assert!(md.contains("open until the end (1.3000)"), "{md}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("v/validation.json")).unwrap())
            .unwrap();
    let slack = json["slack"].to_string();
    assert!(
        !md.contains("NaN") && !slack.contains("NaN") && !slack.contains("null"),
        "{slack}"
    );
    assert_eq!(
        json["slack"]["analytic_slack_s"][0]["open"], true,
        "{slack}"
    );
}

/// The rope goes slack when it stops pulling, not when the load leaves a distance band: on a
/// swing whose tension fades to zero by itself (no push at the parting), rapier's rope reports
/// the slack time of the hybrid analytic model (0.738 s; an exact hard-rope reference gives
/// 0.7388 s) within 5 ms, where the band said 0.684 s. 5 ms: the 1 ms sampling and the rope's
/// first-order error at the scenario's step (its jerks spread over two or three steps).
#[test]
fn the_rope_goes_slack_when_it_stops_pulling() {
    let dir = tmpdir("fade");
    let slack = |plant: &str| {
        let out = dir.join(plant);
        ok(&uosl(&[
            "simulate",
            "assets/scenarios/slack_toss.toml",
            "--set",
            "pushes.0.impulse=[0.33,0,0]",
            "--set",
            "record.plots=false",
            "--plant",
            plant,
            "--out",
            s(&out),
            "-q",
        ]));
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap())
                .unwrap();
        m["slack_time_s"].as_f64().unwrap()
    };
    let (analytic, rapier) = (slack("analytic"), slack("rapier"));
    assert!(
        (analytic - 0.7388).abs() < 2e-3,
        "the hybrid model against the hard-rope reference: {analytic}"
    );
    assert!(
        (rapier - analytic).abs() < 5e-3,
        "rapier {rapier} s against analytic {analytic} s"
    );
}

/// A sweep that names controllers over an open-loop scenario is refused by name (the scenario
/// would ignore them and give every controller the same rows).
#[test]
fn a_sweep_of_controllers_needs_a_closed_loop_scenario() {
    let dir = tmpdir("openloop");
    let f = sweep_file(
        &dir,
        "sweep.toml",
        &root().join("assets/scenarios/hover_trim.toml"),
        2,
    );
    refused(
        &uosl(&["sweep", s(&f), "--out", s(&dir.join("o")), "-q"]),
        "field `controllers`: the sweep names controllers, but its scenario",
    );
    assert!(!dir.join("o").exists());
}
