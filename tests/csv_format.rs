//! `trajectory.csv` numbers: the shortest text that reads back to the same `f64`, never longer
//! than Rust's positional form; and a recorded run's file parses to exactly the values the run
//! computed, bit for bit, with only the columns that apply to it.

mod common;

use proptest::prelude::*;
use uosl::assemble::{self, RunOptions};
use uosl::plant::PlantKind;
use uosl::record::csv::push_number;
use uosl::record::Trajectory;

fn compact(x: f64) -> String {
    let mut s = String::new();
    push_number(&mut s, x);
    s
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(20_000))]
    /// Any finite f64 (every bit pattern): exact round trip, never longer than `{}`.
    #[test]
    fn every_finite_number_round_trips(bits in any::<u64>()) {
        let x = f64::from_bits(bits);
        prop_assume!(x.is_finite());
        let s = compact(x);
        let back: f64 = s.parse().unwrap();
        prop_assert_eq!(back.to_bits(), x.to_bits(), "{} -> {}", x, s);
        let positional = format!("{}", x);
        prop_assert!(s.len() <= positional.len());
    }
}

#[test]
fn tiny_and_whole_numbers_are_short() {
    assert_eq!(compact(1.5180716284844575e-26), "1.5180716284844575e-26");
    assert_eq!(compact(3.0), "3");
    assert_eq!(compact(-0.0), "-0");
    assert_eq!(compact(0.001), "0.001");
    assert_eq!(compact(1e21), "1e21");
    assert_eq!(compact(123456.0), "123456");
}

/// A closed-loop run written by the CLI parses to the in-memory run's values bit for bit (every
/// column of every row), and an open-loop run's file leaves out the controller columns and
/// lists its columns in metrics.json.
#[test]
fn the_file_holds_the_runs_exact_values() {
    let dir = common::tmpdir("csv-exact");
    let out = common::uosl(&[
        "simulate",
        "assets/scenarios/hover_swing.toml",
        "--plant",
        "analytic",
        "--set",
        "record.plots=false",
        "--out",
        dir.join("c").to_str().unwrap(),
        "-q",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let sc = common::scenario("hover_swing");
    let o = RunOptions {
        plant: PlantKind::Analytic,
        ..RunOptions::of(&sc)
    };
    let mut run = assemble::run(&sc, &o).unwrap();
    let mut t = Trajectory::default();
    run.run(&mut t, &mut |_, _| {}).unwrap();
    let columns = uosl::record::columns::for_run(assemble::run_kind(&sc, PlantKind::Analytic));
    let mut reader = csv::Reader::from_path(dir.join("c/trajectory.csv")).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(header[0], "t");
    assert_eq!(header.len(), columns.len() + 1);
    let mut rows = 0;
    for (rec, s) in reader.records().zip(&t.samples) {
        let rec = rec.unwrap();
        assert_eq!(rec[0].parse::<f64>().unwrap().to_bits(), s.time.to_bits());
        for (i, c) in columns.iter().enumerate() {
            assert_eq!(header[i + 1], c.csv);
            match (c.value)(s) {
                Some(v) => assert_eq!(
                    rec[i + 1].parse::<f64>().unwrap().to_bits(),
                    v.to_bits(),
                    "{} at t = {}",
                    c.csv,
                    s.time
                ),
                None => assert_eq!(&rec[i + 1], ""),
            }
        }
        rows += 1;
    }
    assert_eq!(rows, t.samples.len());
    // Open loop: no controller internals, no reference columns; metrics.json lists them.
    let out = common::uosl(&[
        "simulate",
        "assets/scenarios/open_loop_pulses.toml",
        "--plant",
        "analytic",
        "--set",
        "record.plots=false",
        "--out",
        dir.join("o").to_str().unwrap(),
        "-q",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(dir.join("o/trajectory.csv")).unwrap();
    let head = text.lines().next().unwrap();
    for absent in ["phi_d", "xp_x_dot_d", "tension_est", "saturated"] {
        assert!(!head.split(',').any(|h| h == absent), "{absent} in {head}");
    }
    assert!(!text.contains(",,"), "no empty fields in open loop");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("o/metrics.json")).unwrap())
            .unwrap();
    let listed: Vec<&str> = m["columns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(listed, head.split(',').collect::<Vec<_>>());
}
