//! The .rrd recording (read back with rerun's own decoder), the PNG figures, and that
//! recording never changes the run.

mod common;
use common::{tmpdir, uosl};

use std::collections::BTreeMap;
use std::path::Path;

/// Rows per entity path of the recording store (static chunks counted under "static:").
fn rows_by_entity(rrd: &Path) -> BTreeMap<String, usize> {
    let file = std::io::BufReader::new(std::fs::File::open(rrd).unwrap());
    let mut rows = BTreeMap::new();
    for msg in re_log_encoding::DecoderApp::decode_lazy(file) {
        let msg = msg.expect("decodes");
        if let re_log_types::LogMsg::ArrowMsg(store, arrow) = msg {
            if !store.is_recording() {
                continue;
            }
            let chunk = re_chunk::Chunk::from_arrow_msg(&arrow).expect("a chunk");
            let key = if chunk.is_static() {
                format!("static:{}", chunk.entity_path())
            } else {
                chunk.entity_path().to_string()
            };
            *rows.entry(key).or_insert(0) += chunk.num_rows();
        }
    }
    rows
}

#[test]
fn compare_records_every_controller_under_its_own_root() {
    let out = tmpdir("cmp");
    let rrd = out.join("e1.rrd");
    let o = uosl(&[
        "compare",
        "assets/scenarios/attitude_step.toml",
        "--controllers",
        "proposed,geometric",
        "--set",
        "duration=2.0",
        "--rrd",
        rrd.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = rows_by_entity(&rrd);
    for root in ["/proposed", "/geometric"] {
        // 3-D scene at 60 Hz over 2 s: frames at t = 0, 1/60, ..., 2 s.
        for e in [
            "world/uav",
            "world/hook",
            "world/cable",
            "world/load",
            "world/tension",
            "world/uav/thrust",
        ] {
            assert_eq!(
                rows.get(&format!("{root}/{e}")),
                Some(&121),
                "{root}/{e}: {rows:?}"
            );
        }
        for e in [
            "world",
            "world/uav/frame",
            "world/uav/arms",
            "world/uav/rotors",
            "world/ground",
            "world/trail/uav",
            "world/trail/load",
        ] {
            assert!(
                rows.contains_key(&format!("static:{root}/{e}")),
                "static {root}/{e}"
            );
        }
        // Time series at every sample (0.01 s): 201, actual beside desired.
        for e in [
            "plots/attitude/phi",
            "plots/attitude/phi_d",
            "plots/swing/alpha",
            "plots/tension/true",
            "plots/rotors/f1",
            "plots/position/z_q",
            "plots/load_velocity/x",
        ] {
            assert_eq!(rows.get(&format!("{root}/{e}")), Some(&201), "{root}/{e}");
        }
    }
    // The proposed controller has a tension estimate, the geometric one none.
    assert_eq!(rows.get("/proposed/plots/tension/estimate"), Some(&201));
    assert!(!rows.contains_key("/geometric/plots/tension/estimate"));
    // The load-velocity reference arrow exists in closed loop.
    assert_eq!(
        rows.get("/proposed/world/desired_load_velocity"),
        Some(&121)
    );
    // Figures overlay both controllers, one panel per signal axis (190 px each, plus the
    // title), as PNG and SVG; the paper's layout of E1 (attitude tracking) has 3 panels.
    for (f, panels) in [
        ("load_velocity", 3),
        ("altitude", 1),
        ("swing", 2),
        ("attitude", 3),
        ("tension", 1),
        ("rotors", 4),
        ("paper_figure", 3),
    ] {
        let png = out.join("plots").join(format!("{f}.png"));
        let decoder =
            png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png).unwrap()));
        let reader = decoder.read_info().expect("a PNG");
        let info = reader.info();
        assert_eq!((info.width, info.height), (1100, 190 * panels + 50), "{f}");
        let svg = std::fs::read_to_string(out.join("plots").join(format!("{f}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("</svg>"), "{f}.svg");
    }
}

#[test]
fn rates_are_configurable_and_honoured() {
    let out = tmpdir("rates");
    let rrd = out.join("run.rrd");
    let o = uosl(&[
        "simulate",
        "assets/scenarios/hover_swing.toml",
        "--set",
        "duration=2.0",
        "--set",
        "record.scene_hz=10.0",
        "--set",
        "record.scalar_every=5",
        "--rrd",
        rrd.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = rows_by_entity(&rrd);
    assert_eq!(rows.get("/proposed/world/uav"), Some(&21));
    assert_eq!(rows.get("/proposed/plots/swing/alpha"), Some(&41));
    // `[record] rrd = true` writes DIR/run.rrd without --rrd.
    let out2 = tmpdir("rates2");
    let o = uosl(&[
        "simulate",
        "assets/scenarios/hover_swing.toml",
        "--set",
        "duration=0.5",
        "--set",
        "record.rrd=true",
        "--set",
        "record.plots=false",
        "--out",
        out2.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success());
    assert!(out2.join("run.rrd").exists() && !out2.join("plots").exists());
}

#[test]
fn recording_does_not_change_the_run() {
    let a = tmpdir("norec");
    let b = tmpdir("rec");
    let args = |dir: &Path, rrd: bool| {
        let mut v: Vec<String> = [
            "simulate",
            "assets/scenarios/flight_L012.toml",
            "--set",
            "duration=10.0",
            "--out",
            dir.to_str().unwrap(),
            "-q",
        ]
        .map(String::from)
        .to_vec();
        if rrd {
            v.extend([
                "--rrd".into(),
                dir.join("x.rrd").to_str().unwrap().to_string(),
            ]);
        }
        v
    };
    for (dir, rrd) in [(&a, false), (&b, true)] {
        let v = args(dir, rrd);
        let o = uosl(&v.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(o.status.success());
    }
    assert_eq!(
        std::fs::read(a.join("trajectory.csv")).unwrap(),
        std::fs::read(b.join("trajectory.csv")).unwrap()
    );
    assert_eq!(
        std::fs::read(a.join("metrics.json")).unwrap(),
        std::fs::read(b.join("metrics.json")).unwrap()
    );
}

#[test]
fn unwritable_recording_path_is_a_clear_error() {
    let out = tmpdir("bad");
    let o = uosl(&[
        "simulate",
        "assets/scenarios/hover_swing.toml",
        "--rrd",
        "/nonexistent-dir/x.rrd",
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("/nonexistent-dir/") && e.contains("cannot create"),
        "{e}"
    );
}

#[test]
fn pushes_are_visible_in_the_recording() {
    let out = tmpdir("push");
    let rrd = out.join("rb.rrd");
    let o = uosl(&[
        "simulate",
        "assets/scenarios/roll_bench.toml",
        "--set",
        "duration=12.0",
        "--set",
        "record.plots=false",
        "--rrd",
        rrd.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = rows_by_entity(&rrd);
    let root = "/backstepping_then_proposed";
    // The one-step push at 11.66 s adds a frame of its own, off the 60 Hz grid.
    assert_eq!(
        rows.get(&format!("{root}/world/disturbance/load_force")),
        rows.get(&format!("{root}/world/uav"))
    );
    assert_eq!(
        rows.get(&format!("{root}/world/uav")),
        Some(&(12 * 60 + 1 + 1))
    );
}
