//! The `.rrd` recording for the rerun viewer, made headlessly (no window, no network).
//!
//! The recorder only listens: it keeps what it needs of each sample in memory and writes it
//! at the end as columns (`send_columns`), which is what keeps recording cheap. World axes are
//! NED, declared as `ViewCoordinates::FRD` (x north/forward, y east/right, z down): no flips
//! in the data. Timeline `sim_time` [s]. 3-D entities at a scene rate (60 Hz by default),
//! time series at every sample (or every n-th).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use rerun::{RecordingStream, TimeColumn};
use serde::{Deserialize, Serialize};

use super::columns::{Column, COLUMNS};
use super::{Recorder, Sample};
use crate::model::Params;

/// Recording rates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RrdSettings {
    /// Rate of the 3-D scene [Hz].
    pub scene_hz: f64,
    /// Time series every this many samples (1 = every sample).
    pub scalar_every: u64,
    /// The scenario's ground (NED z [m]): the scene's grid lies there (else 0.5 m below where
    /// the load starts, as a visual reference only).
    pub ground_height: Option<f64>,
}

impl Default for RrdSettings {
    fn default() -> Self {
        Self {
            scene_hz: 60.0,
            scalar_every: 1,
            ground_height: None,
        }
    }
}

/// The timeline every entity is logged on.
pub const TIMELINE: &str = "sim_time";

/// An `.rrd` file being written: one recording, one or more runs under their own roots.
///
/// Dropped unfinished (a failed run), it removes its temporary file: only a kill leaves one,
/// which the next run writing the same destination removes.
pub struct RrdFile {
    /// `None` once finished (dropped before the rename).
    stream: Option<RecordingStream>,
    tmp: PathBuf,
    dest: PathBuf,
    roots: Vec<String>,
}

impl RrdFile {
    /// Opens `dest` (written as `.<name>.<pid>.partial` and renamed by [`RrdFile::finish`]),
    /// with a fixed recording id and no wall-clock log time, and sends the default blueprint
    /// for the given run roots.
    pub fn create(dest: &Path, recording_id: &str, roots: &[String]) -> Result<Self> {
        Self::create_at(dest, recording_id, roots, false)
    }

    /// [`RrdFile::create`]; with `at_end`, the viewer opens at the last time (following the
    /// data) instead of playing from the start: for looking at a chosen moment, by recording
    /// a run that ends there.
    pub fn create_at(
        dest: &Path,
        recording_id: &str,
        roots: &[String],
        at_end: bool,
    ) -> Result<Self> {
        let tmp = super::partial_path(dest)?;
        // Fail early, with the path, if the directory is not writable.
        std::fs::File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
        let stream = rerun::RecordingStreamBuilder::new("uosl")
            .recording_id(recording_id.to_string())
            .save(&tmp)
            .with_context(|| format!("cannot record to {}", tmp.display()))?;
        stream.set_log_time_enabled(false);
        blueprint(roots, at_end).send(
            &stream,
            rerun::blueprint::BlueprintActivation {
                make_active: true,
                make_default: true,
            },
        )?;
        Ok(Self {
            stream: Some(stream),
            tmp,
            dest: dest.to_path_buf(),
            roots: roots.to_vec(),
        })
    }

    /// The stream, for [`RrdRecorder::new`].
    pub fn stream(&self) -> &RecordingStream {
        self.stream
            .as_ref()
            .expect("an unfinished file has its stream")
    }

    /// Flushes everything and renames the file into place.
    pub fn finish(mut self) -> Result<PathBuf> {
        let stream = self.stream.take().expect("finished once");
        let flushed = stream
            .flush_blocking()
            .with_context(|| format!("cannot write {}", self.tmp.display()));
        drop(stream);
        let done = flushed.and_then(|_| super::rename_into_place(&self.tmp, &self.dest));
        if done.is_err() {
            let _ = std::fs::remove_file(&self.tmp);
        }
        done.map(|_| self.dest.clone())
    }
}

impl Drop for RrdFile {
    fn drop(&mut self) {
        if let Some(stream) = self.stream.take() {
            // Not finished: close the stream (its sink holds the file), then remove the file.
            drop(stream);
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// The default layout: the 3-D view beside grouped time-series panels, one set per run. Each
/// run's 3-D view has its origin at `world/follow`, a frame that moves with the UAV without
/// turning, so the camera follows the vehicle from a few metres; a comparison adds one view of
/// every run together, following the first.
fn blueprint(roots: &[String], at_end: bool) -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{
        Blueprint, ContainerLike, Horizontal, Spatial3DView, Tabs, TimePanel, TimeSeriesView,
        Vertical,
    };
    let panels = [
        ("load velocity [m/s]", "plots/load_velocity"),
        ("altitude & position [m]", "plots/position"),
        ("swing [rad]", "plots/swing"),
        ("attitude [rad]", "plots/attitude"),
        ("tension [N]", "plots/tension"),
        ("rotor thrusts [N]", "plots/rotors"),
    ];
    let mut scene: Vec<ContainerLike> = Vec::new();
    if roots.len() > 1 {
        scene.push(
            Spatial3DView::new("all runs: 3-D")
                .with_origin(format!("{}/world/follow", roots[0]))
                .with_contents(roots.iter().map(|r| format!("{r}/world/**")))
                .into(),
        );
    }
    scene.extend(roots.iter().map(|r| {
        Spatial3DView::new(format!("{r}: 3-D"))
            .with_origin(format!("{r}/world/follow"))
            .with_contents([format!("{r}/world/**")])
            .into()
    }));
    let plots: Vec<ContainerLike> = panels
        .iter()
        .map(|(title, path)| {
            let contents: Vec<String> = roots.iter().map(|r| format!("{r}/{path}/**")).collect();
            TimeSeriesView::new(*title).with_contents(contents).into()
        })
        .collect();
    let b = Blueprint::new(Horizontal::new([
        Tabs::new(scene).into(),
        Vertical::new(plots).into(),
    ]));
    if at_end {
        b.with_time_panel(
            TimePanel::new().with_play_state(rerun::blueprint::components::PlayState::Following),
        )
    } else {
        b
    }
}

/// What the scene needs of one frame (f32: rerun's precision).
struct Frame {
    t: f64,
    uav: [f32; 3],
    quat: [f32; 4],
    hook: [f32; 3],
    load: [f32; 3],
    thrusts: [f32; 4],
    tension: [f32; 3],
    velocity_d: Option<[f32; 3]>,
    load_desired: Option<[f32; 3]>,
    slack: bool,
    /// The cable's nodes from the hook to its end on the load, for a cable with segments or a
    /// rigid load (docs/model_form.md 6); empty: the straight line hook → load.
    cable: Vec<[f32; 3]>,
    /// The rigid load's attitude (x, y, z, w); `None` for a point load.
    load_quat: Option<[f32; 4]>,
    /// The last [`TRAIL_S`] of the UAV's and the load's paths, thinned to [`TRAIL_DT`].
    trail_uav: Vec<[f32; 3]>,
    trail_load: Vec<[f32; 3]>,
    load_force: [f32; 3],
    uav_force: [f32; 3],
    wind: [f32; 3],
    wake: [f32; 3],
    /// The wake column as rings across the rotor axis: centre, radius (the local half-width)
    /// and the axis, at a few depths (empty without downwash).
    wake_rings: Vec<([f32; 3], f32, [f32; 3])>,
}

fn f32s(v: &nalgebra::Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// Builds and sends the columns of one run, on its own thread (see [`RrdRecorder`]).
struct Writer {
    stream: RecordingStream,
    root: String,
    params: Params,
    scalars: Vec<(Vec<f64>, Vec<f64>)>,
    frames: Vec<Frame>,
    recent: std::collections::VecDeque<(f64, [f32; 3], [f32; 3])>,
    trail_desired: Vec<[f32; 3]>,
    columns: Vec<&'static Column>,
    /// Colour of this run (its place among the file's runs).
    color: rerun::Color,
    /// Altitude of the local ground grid (NED z) [m], set at the first frame.
    grid_z: Option<f32>,
    /// The surfaces, for a run with contact: then the ground, the obstacles, the load's shape
    /// and the landing gear are drawn.
    terrain: Option<crate::contact::Terrain>,
    /// The horizontal extent of the UAV's and the load's path `[x_min, y_min, x_max, y_max]`
    /// [m], for the size of the drawn ground.
    extent: Option<[f32; 4]>,
}

/// What the recorder hands its writer thread, in batches (one wake-up per batch).
enum Msg {
    /// Samples' time series values (`None`: undefined), each with its time [s].
    Scalars(Vec<(f64, Vec<Option<f64>>)>),
    /// Scene frames.
    Frames(Vec<Frame>),
    /// The surfaces of a run with contact.
    Contact(crate::contact::Terrain),
}

/// How far the drawn ground reaches beyond the path and the obstacles [m].
const GROUND_MARGIN: f32 = 1.5;

/// Rows per message to the writer thread.
const BATCH: usize = 256;

/// Records one run under `root` into an [`RrdFile`]'s stream. The simulation thread only
/// copies what it needs; building the columns and sending them happens on a writer thread, so
/// recording costs the run little wall time on a machine with a second core.
pub struct RrdRecorder {
    tx: Option<std::sync::mpsc::Sender<Msg>>,
    worker: Option<std::thread::JoinHandle<Result<()>>>,
    suspension_point: nalgebra::Vector3<f64>,
    rotor_offsets: [nalgebra::Vector3<f64>; 4],
    settings: RrdSettings,
    next_scene: f64,
    grid_count: u64,
    pending_scalars: Vec<(f64, Vec<Option<f64>>)>,
    pending_frames: Vec<Frame>,
    columns: Vec<&'static Column>,
    /// The rotor wake's mean field, to draw its column (the recorder only reads it).
    wake: Option<crate::environment::Downwash>,
    /// Depths of the wake's rings [m].
    wake_depths: Vec<f64>,
}

/// Samples (and frames) buffered before a block is sent.
const BLOCK: usize = 1500;

/// Length of the short trail [s] and the spacing of its points [s].
const TRAIL_S: f64 = 3.0;
const TRAIL_DT: f64 = 0.1;
/// Spacing and half width of the local ground grid [m].
const GRID_STEP: f32 = 0.5;
const GRID_HALF: f32 = 3.0;

/// A blue-to-red colour for a fraction in [0, 1] (clamped).
fn ramp(x: f32) -> rerun::Color {
    let x = if x.is_finite() {
        x.clamp(0.0, 1.0)
    } else {
        1.0
    };
    let lerp = |a: f32, b: f32| (a + (b - a) * x) as u8;
    rerun::Color::from_rgb(lerp(40.0, 220.0), lerp(110.0, 50.0), lerp(220.0, 40.0))
}

/// Newtons to metres for the force arrows.
const ARROW_M_PER_N: f32 = 0.05;

impl RrdRecorder {
    /// A recorder for one run, with the standard [`COLUMNS`].
    pub fn new(file: &RrdFile, root: &str, params: &Params, settings: RrdSettings) -> Self {
        Self::with_columns(file, root, params, settings, COLUMNS.iter().collect())
    }

    /// A recorder for one run whose time series are `columns` (those with an `.rrd` path: the
    /// segments' positions are drawn in the scene instead).
    pub fn with_columns(
        file: &RrdFile,
        root: &str,
        params: &Params,
        settings: RrdSettings,
        columns: Vec<&'static Column>,
    ) -> Self {
        let columns: Vec<&'static Column> =
            columns.into_iter().filter(|c| !c.rrd.is_empty()).collect();
        let mut writer = Writer {
            stream: file.stream().clone(),
            root: root.to_string(),
            params: params.clone(),
            scalars: columns.iter().map(|_| (Vec::new(), Vec::new())).collect(),
            frames: Vec::new(),
            recent: std::collections::VecDeque::new(),
            trail_desired: Vec::new(),
            columns: columns.clone(),
            color: {
                let i = file.roots.iter().position(|r| r == root).unwrap_or(0);
                let c = super::plots::PALETTE[i % super::plots::PALETTE.len()];
                rerun::Color::from_rgb(c.0, c.1, c.2)
            },
            grid_z: settings.ground_height.map(|z| z as f32),
            terrain: None,
            extent: None,
        };
        let (tx, rx) = std::sync::mpsc::channel::<Msg>();
        let worker = std::thread::spawn(move || -> Result<()> {
            for msg in rx {
                match msg {
                    Msg::Scalars(rows) => {
                        for (t, values) in rows {
                            writer.push_scalars(t, &values)?;
                        }
                    }
                    Msg::Frames(frames) => {
                        for f in frames {
                            writer.push_frame(f)?;
                        }
                    }
                    Msg::Contact(t) => writer.terrain = Some(t),
                }
            }
            writer.finish()
        });
        Self {
            tx: Some(tx),
            worker: Some(worker),
            suspension_point: params.suspension_point,
            rotor_offsets: params.mixer().rotor_positions(),
            settings,
            next_scene: 0.0,
            grid_count: 0,
            pending_scalars: Vec::with_capacity(BATCH),
            pending_frames: Vec::with_capacity(BATCH),
            columns,
            wake: None,
            wake_depths: Vec::new(),
        }
    }

    /// Also draws what can touch, for a run with contact (`terrain`: its surfaces, `None` for a
    /// run without): the ground as a translucent plane, the obstacles as boxes, the load as its
    /// collision shape and the UAV's landing gear.
    pub fn with_contact(self, terrain: Option<crate::contact::Terrain>) -> Self {
        if let Some(t) = terrain {
            // The writer is waiting for messages: this one cannot fail before the run.
            let _ = self.send(Msg::Contact(t));
        }
        self
    }

    /// Also draws the rotor wake's column of `wake` (translucent rings at its half-width, every
    /// 0.15 m down to one and a half cable lengths below the rotors): `None` draws nothing.
    pub fn with_wake(
        mut self,
        wake: Option<crate::environment::Downwash>,
        params: &Params,
    ) -> Self {
        let reach = 1.5 * params.cable_length;
        self.wake_depths = (1..)
            .map(|i| 0.15 * i as f64)
            .take_while(|z| *z <= reach)
            .collect();
        self.wake = wake;
        self
    }

    /// The wake's rings of sample `s` (see [`Frame::wake_rings`]).
    fn wake_rings(&self, s: &Sample, r: &nalgebra::Matrix3<f64>) -> Vec<([f32; 3], f32, [f32; 3])> {
        let Some(jet) = self.wake.as_ref().and_then(|w| w.jet()) else {
            return Vec::new();
        };
        let uav = s.state.uav_position();
        let rotors = self.rotor_offsets.map(|p| uav + r * p);
        let drift = s.air.wind - s.state.uav_velocity();
        let axis = r.column(2).into_owned();
        let ground = self.wake.as_ref().and_then(|w| w.ground());
        let Some(g) = crate::environment::RotorGeometry::new(r, &rotors, &s.rotor_thrusts, &drift)
        else {
            return Vec::new();
        };
        self.wake_depths
            .iter()
            .filter_map(|&z| jet.column(z, &g))
            .filter(|c| ground.is_none_or(|g| g.clearance(c.centre.z) > 0.0))
            .map(|c| (f32s(&c.centre), c.half_width as f32, f32s(&axis)))
            .collect()
    }

    fn send_pending(&mut self) -> Result<()> {
        if !self.pending_scalars.is_empty() {
            let rows = std::mem::replace(&mut self.pending_scalars, Vec::with_capacity(BATCH));
            self.send(Msg::Scalars(rows))?;
        }
        if !self.pending_frames.is_empty() {
            let frames = std::mem::replace(&mut self.pending_frames, Vec::with_capacity(BATCH));
            self.send(Msg::Frames(frames))?;
        }
        Ok(())
    }

    /// Waits for the writer to send everything (the static geometry and trails last).
    pub fn finish(mut self) -> Result<()> {
        self.send_pending()?;
        drop(self.tx.take());
        match self.worker.take().map(|w| w.join()) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(anyhow::anyhow!("the .rrd writer thread panicked")),
            None => Ok(()),
        }
    }

    fn send(&self, m: Msg) -> Result<()> {
        self.tx
            .as_ref()
            .and_then(|tx| tx.send(m).ok())
            .ok_or_else(|| anyhow::anyhow!("the .rrd writer stopped early"))
    }
}

impl Writer {
    fn push_scalars(&mut self, t: f64, values: &[Option<f64>]) -> Result<()> {
        for (v, (ts, vs)) in values.iter().zip(self.scalars.iter_mut()) {
            if let Some(x) = v {
                ts.push(t);
                vs.push(*x);
            }
        }
        if self.scalars.first().is_some_and(|(t, _)| t.len() >= BLOCK) {
            self.flush_scalars()?;
        }
        Ok(())
    }

    fn push_frame(&mut self, f: Frame) -> Result<()> {
        let mut f = f;
        // The short trail: points at least TRAIL_DT apart over the last TRAIL_S.
        if self
            .recent
            .back()
            .is_none_or(|(t, _, _)| f.t - t >= TRAIL_DT - 1e-9)
        {
            self.recent.push_back((f.t, f.uav, f.load));
        }
        while self
            .recent
            .front()
            .is_some_and(|(t, _, _)| f.t - t > TRAIL_S)
        {
            self.recent.pop_front();
        }
        f.trail_uav = self.recent.iter().map(|x| x.1).chain([f.uav]).collect();
        f.trail_load = self.recent.iter().map(|x| x.2).chain([f.load]).collect();
        self.grid_z.get_or_insert(f.load[2] + 0.5);
        for p in [f.uav, f.load] {
            let e = self.extent.get_or_insert([p[0], p[1], p[0], p[1]]);
            *e = [
                e[0].min(p[0]),
                e[1].min(p[1]),
                e[2].max(p[0]),
                e[3].max(p[1]),
            ];
        }
        if let Some(p) = f.load_desired {
            self.trail_desired.push(p);
        }
        self.frames.push(f);
        if self.frames.len() >= BLOCK {
            self.flush_frames()?;
        }
        Ok(())
    }

    fn path(&self, p: &str) -> String {
        format!("{}/{p}", self.root)
    }

    /// Sends everything still buffered, the static geometry and the trails.
    fn finish(mut self) -> Result<()> {
        self.flush_scalars()?;
        self.flush_frames()?;
        let rec = &self.stream;
        rec.log_static(self.path("world").as_str(), &rerun::ViewCoordinates::FRD())?;
        self.log_static_geometry()?;
        self.log_contact_geometry()?;
        for col in &self.columns {
            rec.log_static(
                self.path(col.rrd),
                &rerun::SeriesLines::new().with_names([col.csv]),
            )?;
        }
        // Styles of the moving parts, for every time.
        rec.log_static(self.path("world/follow"), &rerun::ViewCoordinates::FRD())?;
        rec.log_static(
            self.path("world/hook"),
            &rerun::Points3D::update_fields()
                .with_radii([0.025])
                .with_colors([rerun::Color::from_rgb(240, 228, 66)]),
        )?;
        rec.log_static(
            self.path("world/load"),
            &rerun::Ellipsoids3D::update_fields().with_colors([self.color]),
        )?;
        rec.log_static(
            self.path("world/trail/uav"),
            &rerun::LineStrips3D::update_fields().with_colors([self.color]),
        )?;
        rec.log_static(
            self.path("world/trail/load"),
            &rerun::LineStrips3D::update_fields()
                .with_colors([rerun::Color::from_rgb(150, 150, 150)]),
        )?;
        rec.log_static(
            self.path("world/ground"),
            &rerun::LineStrips3D::update_fields()
                .with_colors([rerun::Color::from_rgb(110, 110, 110)]),
        )?;
        if !self.trail_desired.is_empty() {
            // The marker of where the load should be: its size and colour, for every time.
            rec.log_static(
                self.path("world/desired_load_position"),
                &rerun::Points3D::update_fields()
                    .with_radii([0.04])
                    .with_colors([rerun::Color::from_rgb(230, 159, 0)]),
            )?;
            // The desired load path of a position reference, in its own colour.
            rec.log_static(
                self.path("world/trail/load_desired"),
                &rerun::LineStrips3D::new([self.trail_desired.clone()])
                    .with_colors([rerun::Color::from_rgb(230, 159, 0)]),
            )?;
        }
        Ok(())
    }

    /// Sends the buffered time series as columns and clears them. Sending in blocks during the
    /// run lets rerun's writer thread encode while the simulation goes on.
    fn flush_scalars(&mut self) -> Result<()> {
        for (col, (t, v)) in self.columns.iter().zip(self.scalars.iter_mut()) {
            if t.is_empty() {
                continue;
            }
            let times = TimeColumn::new_duration_secs(TIMELINE, t.iter().copied());
            self.stream.send_columns(
                format!("{}/{}", self.root, col.rrd),
                [times],
                rerun::Scalars::new(v.iter().copied()).columns_of_unit_batches()?,
            )?;
            t.clear();
            v.clear();
        }
        Ok(())
    }

    /// Sends the buffered scene frames as columns and clears them.
    fn flush_frames(&mut self) -> Result<()> {
        if self.frames.is_empty() {
            return Ok(());
        }
        let f = std::mem::take(&mut self.frames);
        let rec = &self.stream;
        let times = || TimeColumn::new_duration_secs(TIMELINE, f.iter().map(|x| x.t));
        let n = f.len();
        rec.send_columns(
            self.path("world/uav"),
            [times()],
            rerun::Transform3D::update_fields()
                .with_many_translation(f.iter().map(|x| x.uav))
                .with_many_quaternion(f.iter().map(|x| rerun::Quaternion::from_xyzw(x.quat)))
                .columns_of_unit_batches()?,
        )?;
        // The frame the camera follows: the UAV's position, not its attitude.
        rec.send_columns(
            self.path("world/follow"),
            [times()],
            rerun::Transform3D::update_fields()
                .with_many_translation(f.iter().map(|x| x.uav))
                .columns_of_unit_batches()?,
        )?;
        rec.send_columns(
            self.path("world/hook"),
            [times()],
            rerun::Points3D::new(f.iter().map(|x| x.hook)).columns_of_unit_batches()?,
        )?;
        // The cable coloured by its pull against the hover value m_p g (blue slack-ish to red
        // at three times it), grey when slack.
        let hover = (self.params.load_mass * self.params.gravity) as f32;
        rec.send_columns(
            self.path("world/cable"),
            [times()],
            rerun::LineStrips3D::new(f.iter().map(|x| {
                if x.cable.is_empty() {
                    vec![x.hook, x.load]
                } else {
                    x.cable.clone()
                }
            }))
            .with_colors(f.iter().map(|x| {
                if x.slack {
                    rerun::Color::from_rgb(160, 160, 160)
                } else {
                    let t = x.tension.iter().map(|c| c * c).sum::<f32>().sqrt();
                    ramp(t / (3.0 * hover))
                }
            }))
            .with_radii(std::iter::repeat_n(0.006f32, n))
            .columns_of_unit_batches()?,
        )?;
        // The cable's segments (their masses), where it has them.
        if f.iter().any(|x| x.cable.len() > 2) {
            let beads = |x: &Frame| x.cable[1..x.cable.len().saturating_sub(1).max(1)].to_vec();
            rec.send_columns(
                self.path("world/cable/segments"),
                [times()],
                rerun::Points3D::new(f.iter().flat_map(beads))
                    .columns(f.iter().map(|x| beads(x).len()))?,
            )?;
        }
        // The rotor discs coloured by their thrust fraction of the rotor limit.
        let f_max = self.params.max_rotor_thrust as f32;
        rec.send_columns(
            self.path("world/uav/rotors"),
            [times()],
            rerun::Ellipsoids3D::update_fields()
                .with_colors(f.iter().flat_map(|x| x.thrusts.map(|ti| ramp(ti / f_max))))
                .columns(std::iter::repeat_n(4, n))?,
        )?;
        rec.send_columns(
            self.path("world/trail/uav"),
            [times()],
            rerun::LineStrips3D::new(f.iter().map(|x| x.trail_uav.clone()))
                .columns_of_unit_batches()?,
        )?;
        rec.send_columns(
            self.path("world/trail/load"),
            [times()],
            rerun::LineStrips3D::new(f.iter().map(|x| x.trail_load.clone()))
                .columns_of_unit_batches()?,
        )?;
        // A local ground grid under the vehicle, its lines fixed in the world (so it shows the
        // motion) and re-centred as the vehicle moves; 6 m across, 0.5 m apart, 0.5 m below
        // where the load started.
        let z = self.grid_z.unwrap_or(0.0);
        let grid = |c: [f32; 3]| {
            let (step, half) = (GRID_STEP, GRID_HALF);
            let (cx, cy) = ((c[0] / step).round() * step, (c[1] / step).round() * step);
            let k = (half / step) as i32;
            (-k..=k)
                .flat_map(move |i| {
                    let o = i as f32 * step;
                    [
                        vec![[cx + o, cy - half, z], [cx + o, cy + half, z]],
                        vec![[cx - half, cy + o, z], [cx + half, cy + o, z]],
                    ]
                })
                .collect::<Vec<_>>()
        };
        let strips: Vec<Vec<Vec<[f32; 3]>>> = f.iter().map(|x| grid(x.uav)).collect();
        rec.send_columns(
            self.path("world/ground"),
            [times()],
            rerun::LineStrips3D::new(strips.iter().flatten().cloned())
                .columns(strips.iter().map(|s| s.len()))?,
        )?;
        self.send_load(&f, &times)?;
        rec.send_columns(
            self.path("world/tension"),
            [times()],
            rerun::Arrows3D::from_vectors(f.iter().map(|x| x.tension.map(|c| c * ARROW_M_PER_N)))
                .with_origins(f.iter().map(|x| x.load))
                .columns_of_unit_batches()?,
        )?;
        // Rotor thrust arrows in the body frame: 4 per frame.
        let rotors = self.rotor_positions();
        rec.send_columns(
            self.path("world/uav/thrust"),
            [times()],
            rerun::Arrows3D::from_vectors(
                f.iter()
                    .flat_map(|x| x.thrusts.map(|ti| [0.0, 0.0, -ti * ARROW_M_PER_N])),
            )
            .with_origins(f.iter().flat_map(|_| rotors.iter().copied()))
            .columns(std::iter::repeat_n(4, n))?,
        )?;
        let with_d: Vec<&Frame> = f.iter().filter(|x| x.velocity_d.is_some()).collect();
        if !with_d.is_empty() {
            rec.send_columns(
                self.path("world/desired_load_velocity"),
                [TimeColumn::new_duration_secs(
                    TIMELINE,
                    with_d.iter().map(|x| x.t),
                )],
                rerun::Arrows3D::from_vectors(
                    with_d.iter().map(|x| x.velocity_d.unwrap_or_default()),
                )
                .with_origins(with_d.iter().map(|x| x.load))
                .columns_of_unit_batches()?,
            )?;
        }
        let with_p: Vec<&Frame> = f.iter().filter(|x| x.load_desired.is_some()).collect();
        if !with_p.is_empty() {
            // Where the load should be now (position references).
            rec.send_columns(
                self.path("world/desired_load_position"),
                [TimeColumn::new_duration_secs(
                    TIMELINE,
                    with_p.iter().map(|x| x.t),
                )],
                rerun::Points3D::new(with_p.iter().map(|x| x.load_desired.unwrap_or_default()))
                    .columns_of_unit_batches()?,
            )?;
        }
        // The rotor wake's column: translucent rings at its half-width across the rotor axis.
        if f.iter().any(|x| !x.wake_rings.is_empty()) {
            let ring = |(c, radius, axis): &([f32; 3], f32, [f32; 3])| {
                let a = nalgebra::Vector3::from(*axis);
                let u = a
                    .cross(&nalgebra::Vector3::x())
                    .try_normalize(1e-6)
                    .unwrap_or_else(|| a.cross(&nalgebra::Vector3::y()).normalize());
                let v = a.cross(&u);
                (0..=24)
                    .map(|k| {
                        let th = std::f32::consts::TAU * k as f32 / 24.0;
                        let p =
                            nalgebra::Vector3::from(*c) + (u * th.cos() + v * th.sin()) * *radius;
                        [p.x, p.y, p.z]
                    })
                    .collect::<Vec<_>>()
            };
            let rings: Vec<Vec<Vec<[f32; 3]>>> = f
                .iter()
                .map(|x| x.wake_rings.iter().map(ring).collect())
                .collect();
            rec.send_columns(
                self.path("world/wake"),
                [times()],
                rerun::LineStrips3D::new(rings.iter().flatten().cloned())
                    .with_colors(
                        rings
                            .iter()
                            .flatten()
                            .map(|_| rerun::Color::from_unmultiplied_rgba(110, 170, 255, 110)),
                    )
                    .with_radii(rings.iter().flatten().map(|_| 0.004f32))
                    .columns(rings.iter().map(|s| s.len()))?,
            )?;
        }
        // Wind at the UAV and rotor wake at the load, as velocity arrows [m/s → 0.1 m]; the
        // disturbance forces (pushes, drag, downwash) at the body they act on.
        type Pick = fn(&Frame) -> [f32; 3];
        let arrows: [(&str, Pick, Pick, f32); 4] = [
            ("wind", |x| x.wind, |x| x.uav, 0.1),
            ("wake", |x| x.wake, |x| x.load, 0.1),
            ("load_force", |x| x.load_force, |x| x.load, ARROW_M_PER_N),
            ("uav_force", |x| x.uav_force, |x| x.uav, ARROW_M_PER_N),
        ];
        for (name, vector, origin, scale) in arrows {
            if f.iter().all(|x| vector(x) == [0.0; 3]) {
                continue;
            }
            rec.send_columns(
                format!("{}/world/disturbance/{name}", self.root),
                [times()],
                rerun::Arrows3D::from_vectors(f.iter().map(|x| vector(x).map(|c| c * scale)))
                    .with_origins(f.iter().map(origin))
                    .columns_of_unit_batches()?,
            )?;
        }
        Ok(())
    }

    /// The load in each frame: a 6 cm ball, or with contact its collision shape (upright: the
    /// load translates only, docs/contact.md 1).
    fn send_load(&self, f: &[Frame], times: &dyn Fn() -> TimeColumn) -> Result<()> {
        use crate::contact::LoadShape;
        let rec = &self.stream;
        let n = f.len();
        let path = self.path("world/load");
        let centres = || f.iter().map(|x| x.load);
        let shaped = self.terrain.is_some() || self.params.form.rigid_load.is_some();
        // A rigid load's attitude (docs/model_form.md 6); else upright.
        let quats = || {
            f.iter()
                .map(|x| rerun::Quaternion::from_xyzw(x.load_quat.unwrap_or([0.0, 0.0, 0.0, 1.0])))
        };
        let rigid = self.params.form.rigid_load.is_some();
        macro_rules! oriented {
            ($a:expr) => {{
                let a = $a;
                if rigid {
                    a.with_quaternions(quats())
                } else {
                    a
                }
            }};
        }
        match shaped.then_some(self.params.shapes.load) {
            shape @ (None | Some(LoadShape::Sphere { .. })) => {
                let r = match shape {
                    Some(LoadShape::Sphere { radius }) => radius as f32,
                    _ => 0.06,
                };
                rec.send_columns(
                    path,
                    [times()],
                    oriented!(rerun::Ellipsoids3D::from_centers_and_radii(
                        centres(),
                        std::iter::repeat_n(r, n),
                    ))
                    .columns_of_unit_batches()?,
                )?;
            }
            Some(LoadShape::Box { size }) => {
                let h = [
                    0.5 * size[0] as f32,
                    0.5 * size[1] as f32,
                    0.5 * size[2] as f32,
                ];
                rec.send_columns(
                    path,
                    [times()],
                    oriented!(rerun::Boxes3D::from_centers_and_half_sizes(
                        centres(),
                        std::iter::repeat_n(h, n),
                    ))
                    .columns_of_unit_batches()?,
                )?;
            }
            Some(LoadShape::Cylinder { radius, height }) => {
                rec.send_columns(
                    path,
                    [times()],
                    oriented!(rerun::Cylinders3D::from_lengths_and_radii(
                        std::iter::repeat_n(height as f32, n),
                        std::iter::repeat_n(radius as f32, n),
                    )
                    .with_centers(centres()))
                    .columns_of_unit_batches()?,
                )?;
            }
        }
        Ok(())
    }

    /// The ground (a translucent plane with the scene's grid on it), the obstacles and the
    /// landing gear of a run with contact, static.
    fn log_contact_geometry(&self) -> Result<()> {
        let Some(t) = &self.terrain else {
            return Ok(());
        };
        let rec = &self.stream;
        let earth = rerun::Color::from_unmultiplied_rgba(120, 110, 90, 90);
        if let Some((height, _)) = t.ground {
            // Under the path and the obstacles, GROUND_MARGIN beyond them.
            let mut e = self.extent.unwrap_or([0.0; 4]);
            for o in &t.obstacles {
                let (c, h) = (o.center, o.half_extents());
                e[0] = e[0].min((c[0] - h.x) as f32);
                e[1] = e[1].min((c[1] - h.y) as f32);
                e[2] = e[2].max((c[0] + h.x) as f32);
                e[3] = e[3].max((c[1] + h.y) as f32);
            }
            let m = GROUND_MARGIN;
            rec.log_static(
                self.path("world/surfaces/ground"),
                &rerun::Boxes3D::from_centers_and_half_sizes(
                    [[
                        0.5 * (e[0] + e[2]),
                        0.5 * (e[1] + e[3]),
                        height as f32 + 0.005,
                    ]],
                    [[0.5 * (e[2] - e[0]) + m, 0.5 * (e[3] - e[1]) + m, 0.005]],
                )
                .with_colors([earth])
                .with_fill_mode(rerun::FillMode::Solid),
            )?;
        }
        if !t.obstacles.is_empty() {
            rec.log_static(
                self.path("world/surfaces/obstacles"),
                &rerun::Boxes3D::from_centers_and_half_sizes(
                    t.obstacles.iter().map(|o| o.center.map(|c| c as f32)),
                    t.obstacles.iter().map(|o| f32s(&o.half_extents())),
                )
                .with_colors([rerun::Color::from_rgb(150, 140, 120)])
                .with_fill_mode(rerun::FillMode::Solid),
            )?;
        }
        let mut feet = (Vec::new(), Vec::new());
        let mut skids = (Vec::new(), Vec::new(), Vec::new());
        for part in self.params.shapes.gear.parts() {
            match part {
                crate::contact::GearPart::Foot(c, r) => {
                    feet.0.push(f32s(&c));
                    feet.1.push(r as f32);
                }
                crate::contact::GearPart::Skid(c, half, r) => {
                    // A capsule runs along +z from its translation: turned a quarter about y,
                    // along +x, from the skid's rear end.
                    skids.0.push(f32s(&(c - nalgebra::Vector3::x() * half)));
                    skids.1.push(2.0 * half as f32);
                    skids.2.push(r as f32);
                }
            }
        }
        let grey = rerun::Color::from_rgb(60, 60, 60);
        if !feet.0.is_empty() {
            rec.log_static(
                self.path("world/uav/gear"),
                &rerun::Ellipsoids3D::from_centers_and_radii(feet.0, feet.1)
                    .with_colors([grey])
                    .with_fill_mode(rerun::FillMode::Solid),
            )?;
        }
        if !skids.0.is_empty() {
            let n = skids.0.len();
            rec.log_static(
                self.path("world/uav/gear"),
                &rerun::Capsules3D::from_lengths_and_radii(skids.1, skids.2)
                    .with_translations(skids.0)
                    .with_rotation_axis_angles(std::iter::repeat_n(
                        rerun::RotationAxisAngle::new(
                            [0.0, 1.0, 0.0],
                            rerun::Angle::from_degrees(90.0),
                        ),
                        n,
                    ))
                    .with_colors([grey]),
            )?;
        }
        // The gear's legs: from the frame down to each foot or skid.
        let legs: Vec<[[f32; 3]; 2]> = self
            .params
            .shapes
            .gear
            .parts()
            .iter()
            .map(|p| match *p {
                crate::contact::GearPart::Foot(c, _) | crate::contact::GearPart::Skid(c, _, _) => {
                    [[c.x as f32, c.y as f32, 0.0], f32s(&c)]
                }
            })
            .collect();
        rec.log_static(
            self.path("world/uav/legs"),
            &rerun::LineStrips3D::new(legs)
                .with_colors([grey])
                .with_radii([0.004]),
        )?;
        Ok(())
    }

    /// The rotor positions in the body frame [m], for the viewer.
    fn rotor_positions(&self) -> Vec<[f32; 3]> {
        self.params
            .mixer()
            .rotor_positions()
            .iter()
            .map(f32s)
            .collect()
    }

    /// Airframe (in the UAV's frame, in the run's colour), static.
    fn log_static_geometry(&self) -> Result<()> {
        let rec = &self.stream;
        let rotors = self.rotor_positions();
        rec.log_static(
            self.path("world/uav/frame"),
            &rerun::Boxes3D::from_half_sizes([[0.08, 0.08, 0.03]])
                .with_colors([self.color])
                .with_fill_mode(rerun::FillMode::Solid),
        )?;
        rec.log_static(
            self.path("world/uav/arms"),
            &rerun::LineStrips3D::new(rotors.iter().map(|r| [[0.0, 0.0, 0.0], *r]))
                .with_colors([self.color])
                .with_radii([0.008]),
        )?;
        let rr = (self.params.arm_length * 0.55) as f32;
        rec.log_static(
            self.path("world/uav/rotors"),
            &rerun::Ellipsoids3D::from_centers_and_half_sizes(
                rotors.iter().copied(),
                std::iter::repeat_n([rr, rr, 0.004], 4),
            ),
        )?;
        Ok(())
    }
}

impl Recorder for RrdRecorder {
    fn record(&mut self, s: &Sample) -> Result<()> {
        if s.on_grid {
            if self
                .grid_count
                .is_multiple_of(self.settings.scalar_every.max(1))
            {
                self.pending_scalars
                    .push((s.time, self.columns.iter().map(|c| (c.value)(s)).collect()));
            }
            self.grid_count += 1;
        }
        if self.wants(s.step, s.time) || s.pushing {
            let r = crate::model::kinematics::body_to_inertial(&s.state.attitude());
            let q = nalgebra::UnitQuaternion::from_matrix(&r);
            let hook = s.state.uav_position() + r * self.suspension_point;
            self.pending_frames.push(Frame {
                t: s.time,
                uav: f32s(&s.state.uav_position()),
                quat: [q.i as f32, q.j as f32, q.k as f32, q.w as f32],
                hook: f32s(&hook),
                load: f32s(&s.load_position),
                thrusts: s.rotor_thrusts.map(|x| x as f32),
                tension: f32s(&s.cable_force),
                velocity_d: s.reference.map(|r| f32s(&r.load_velocity)),
                load_desired: s.reference.and_then(|r| r.load_position).map(|p| f32s(&p)),
                slack: s.cable.is_some_and(|c| !c.taut),
                cable: match s.form {
                    Some(f) => std::iter::once(f32s(&hook))
                        .chain(
                            (0..f.segments)
                                .filter_map(|i| f.segment(i))
                                .map(|x| f32s(&x)),
                        )
                        .chain(std::iter::once(f.cable_end.map(|c| c as f32)))
                        .collect(),
                    None => Vec::new(),
                },
                load_quat: s.form.and_then(|f| f.load_attitude).map(|e| {
                    let r = crate::model::kinematics::body_to_inertial(&e);
                    let q = nalgebra::UnitQuaternion::from_matrix(&r);
                    [q.i as f32, q.j as f32, q.k as f32, q.w as f32]
                }),
                trail_uav: Vec::new(),
                trail_load: Vec::new(),
                load_force: f32s(&s.external.load_force),
                uav_force: f32s(&s.external.uav_force),
                wind: f32s(&s.air.wind),
                wake: f32s(&s.air.wake),
                wake_rings: self.wake_rings(s, &r),
            });
            // Frames on the fixed grid k / scene_hz (at the first sample at or after each), so
            // the rate does not drift with the step size.
            let k = (s.time * self.settings.scene_hz + 1e-9).floor() + 1.0;
            self.next_scene = k / self.settings.scene_hz - 1e-9;
        }
        if self.pending_scalars.len() >= BATCH || self.pending_frames.len() >= BATCH {
            self.send_pending()?;
        }
        Ok(())
    }

    fn wants(&self, _step: u64, time: f64) -> bool {
        time >= self.next_scene
    }
}
