//! Recorder: writes a simulation to a Rerun `.rrd` recording. This is the only Rerun code of
//! kcview.
//!
//! The solver thread sends owned [`Message`]s over a bounded crossbeam channel; the recorder
//! thread started by [`spawn`] logs them. [`read_rrd`] reads a recording back (tests, tools).
//!
//! # Layout
//!
//! Timelines: `step` (sequence) and `sim_time` (duration, simulated seconds). The `log_time`
//! timeline is disabled.
//!
//! | entity path | content |
//! |---|---|
//! | `world` | `ViewCoordinates::RIGHT_HAND_Z_UP` and an `AnnotationContext` (material class id → name, colour), static |
//! | `world/points` | `Points3D`: positions and colours per frame, radii and class ids static; a `Sim` archetype with one f32 component per field (`Sim:R`, `Sim:plastic_strain`, ...); one colour variant per extra colour field (`PlasticStrainColors:colors`, ...) |
//! | `world/fe_surface` | `Mesh3D`: triangle indices at the first frame and again whenever elements die (temporal: static ones would hide the updates); vertex positions (all points) and vertex colours per frame |
//! | `world/rigid/wall_{i}` | square outline (`LineStrips3D`) and a two-triangle `Mesh3D`, static |
//! | `world/fragments` | `Points3D` per frame: one point per fragment at its centroid, radius from its mass, in its fragment colour; pieces of more than one point labelled with id, mass and points |
//! | `events` | `TextLog`: conversion, failure and erosion events, each at its own simulated time |
//! | `metrics/<suffix>` | `Scalars` sent in columns; `SeriesLines` style (static) for `metrics/energy/*` |
//! | `metrics/fragments/count` | `Scalars`: the number of fragments, per frame |
//! | `metrics/fragments/mass_histogram` | `BarChart` per frame: fragments per decade of mass over the body's, m/M ≤ 1e-5, (1e-5, 1e-4], …, (0.1, 1] |
//! | `scenario` | the scenario TOML, static `TextDocument` (plain text) |
//! | `run/metadata` | run metadata as a markdown table, static `TextDocument`, re-logged on finish |
//!
//! # Colours
//!
//! The 0.36 viewer cannot map a scalar component to a colour map for points, so colours are
//! computed here with the turbo colour map ([`turbo`]). Each colour field has its own range,
//! `[running min, running max]` over all finite values of every frame received so far
//! (frame 0 included): the range only ever widens, so a colour means the same value for the
//! rest of the run once the extremes have been reached, and early frames are not washed out
//! by later extremes. Non-finite values are drawn grey. Fields in
//! [`Setup::categorical_fields`] (the fragment id) are drawn by category instead: each value
//! gets its own hue ([`category_color`]). The first field of
//! [`Setup::color_fields`] colours `world/points` and `world/fe_surface`; every other colour
//! field is logged as a colour variant on `world/points` (4 bytes per point and frame) and gets
//! its own 3D view in the blueprint (points only, the surface mesh would hide them).
//!
//! # Shutdown
//!
//! The recorder stops on [`Message::Finish`], when the channel is closed (all senders dropped,
//! e.g. solver failure or Ctrl-C) or on its first error. In every case it flushes and
//! disconnects the stream so that the file gets its footer (`rerun rrd verify` accepts it).
//! On an error the receiver is dropped, so the solver's next send fails.

use std::collections::{BTreeMap, BTreeSet};
use std::fs::File;
use std::io::BufReader;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam::channel::Receiver;
use rerun::blueprint::components::PanelState;
use rerun::blueprint::{
    BarChartView, Blueprint, BlueprintPanel, ContainerLike, Horizontal, SelectionPanel,
    Spatial3DView, Tabs, TextDocumentView, TextLogView, TimePanel, TimeSeriesView, Vertical,
    Visualizer, VisualizerComponentMapping,
};
use rerun::external::arrow::array::Float32Array;
use rerun::external::re_log_encoding::{DecodeError, DecoderApp};
use rerun::log::{Chunk, ChunkError, LogMsg};
use rerun::sink::{FileSink, GrpcSink, GrpcSinkConnectionState, SinkFlushError};
use rerun::{
    AnnotationContext, ArchetypeName, AsComponents, BarChart, ComponentIdentifier,
    DynamicArchetype, LineStrips3D, Mesh3D, Points3D, RecordingStream, RecordingStreamBuilder,
    RecordingStreamError, Rgba32, Scalars, SerializationError, SeriesLines, TextDocument, TextLog,
    TimeColumn, TimelineName, ViewCoordinates,
};

/// Root of everything drawn in 3D.
pub const WORLD_PATH: &str = "world";
/// Points (nodes) with their fields.
pub const POINTS_PATH: &str = "world/points";
/// FE boundary surface mesh.
pub const FE_SURFACE_PATH: &str = "world/fe_surface";
/// Fragment centroids.
pub const FRAGMENTS_PATH: &str = "world/fragments";
/// Conversion, failure and erosion events.
pub const EVENTS_PATH: &str = "events";
/// The number of fragments.
pub const FRAGMENT_COUNT_PATH: &str = "metrics/fragments/count";
/// Fragments per decade of mass.
pub const FRAGMENT_HISTOGRAM_PATH: &str = "metrics/fragments/mass_histogram";
/// Parent of the rigid walls `world/rigid/wall_{i}`.
pub const RIGID_PATH: &str = "world/rigid";
/// Parent of every scalar time series.
pub const METRICS_PATH: &str = "metrics";
/// Scenario TOML text document.
pub const SCENARIO_PATH: &str = "scenario";
/// Run metadata text document.
pub const RUN_METADATA_PATH: &str = "run/metadata";
/// Sequence timeline of solver steps.
pub const STEP_TIMELINE: &str = "step";
/// Duration timeline of simulated time.
pub const SIM_TIME_TIMELINE: &str = "sim_time";
/// Archetype name of the per-point fields (components `Sim:<field>`).
pub const SIM_ARCHETYPE: &str = "Sim";

/// How long [`Sink::FileAndLive`] waits for the viewer's gRPC connection.
const VIEWER_CONNECT_TIMEOUT: Duration = Duration::from_secs(2);
/// How long the final flush may wait for the sinks.
const FLUSH_TIMEOUT: Duration = Duration::from_secs(120);
/// Colour of non-finite field values.
const INVALID_COLOR: [u8; 3] = [128, 128, 128];
/// Colour of the rigid walls (outline and semi-opaque face).
const WALL_COLOR: [u8; 4] = [150, 150, 150, 110];
/// Qualitative colours for material classes and energy series, cycled by index.
const PALETTE: [[u8; 3]; 8] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [188, 189, 34],
];

/// A rigid planar wall, drawn as a square of side `2 * half_size` centred on `point`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wall {
    /// A point of the plane; centre of the drawn square.
    pub point: [f32; 3],
    /// Plane normal (need not be unit length, must not be zero).
    pub normal: [f32; 3],
    /// Half the side length of the drawn square.
    pub half_size: f32,
}

/// Sent once before the first frame.
#[derive(Clone, Debug, Default)]
pub struct Setup {
    /// Rerun application id, e.g. `"kcview"`.
    pub app_id: String,
    /// Scenario name, used as the recording name.
    pub scenario_name: String,
    /// The scenario TOML, logged static as a `TextDocument` at `scenario`.
    pub scenario_text: String,
    /// Run metadata (version, method, threads, nodes, elements, ...), logged static as a
    /// markdown table at `run/metadata`.
    pub metadata: Vec<(String, String)>,
    /// FE boundary surface; indices are point (node) indices.
    pub surface_triangles: Vec<[u32; 3]>,
    /// Radius per point, static. Empty: viewer default radius.
    pub point_radii: Vec<f32>,
    /// Material class id per point, static. Empty: no class ids.
    pub material_ids: Vec<u16>,
    /// Material class id → name (`AnnotationContext` at `world`).
    pub material_names: Vec<String>,
    /// Rigid planar walls, drawn static under `world/rigid/wall_{i}`.
    pub walls: Vec<Wall>,
    /// Names of fields (in [`Frame::fields`]) offered as colourings; the first is the default.
    pub color_fields: Vec<String>,
    /// Colour fields drawn by category (one hue per value) rather than by the turbo map.
    pub categorical_fields: Vec<String>,
    /// Mass of the body (kg), the scale of the fragment-mass histogram.
    pub body_mass: f64,
    /// Names of the series under `metrics/energy/*` (blueprint and `SeriesLines` styling).
    pub energy_series: Vec<String>,
}

/// One output frame.
#[derive(Clone, Debug, Default)]
pub struct Frame {
    /// Solver step.
    pub step: u64,
    /// Simulated time in seconds.
    pub time: f64,
    /// Positions of all points (= nodes).
    pub positions: Vec<[f32; 3]>,
    /// Per-point fields, each as long as `positions`: `"R"`, `"plastic_strain"`,
    /// `"temperature"`, `"pressure"`, `"von_mises"`, `"speed"`, ...
    pub fields: Vec<(String, Vec<f32>)>,
    /// Scalar samples since the previous frame.
    pub history: History,
    /// The fragments (none: not tracked).
    pub fragments: Vec<FragmentMark>,
    /// Events since the previous frame: (simulated time, text).
    pub events: Vec<(f64, String)>,
    /// The FE surface, when it changed since the setup or the last frame that carried one.
    pub surface_triangles: Option<Vec<[u32; 3]>>,
    /// The outline of each rigid projectile where it is now, as line strips, drawn under
    /// `world/rigid/projectile_{k}`.
    pub projectiles: Vec<Vec<Vec<[f32; 3]>>>,
}

/// A fragment as drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FragmentMark {
    /// Its id (the fragment field's value at its points).
    pub id: u32,
    /// Centroid.
    pub centroid: [f32; 3],
    /// Mass (kg).
    pub mass: f64,
    /// Number of points.
    pub points: u32,
}

/// Scalar time series sampled every few steps, sent batched with each frame.
#[derive(Clone, Debug, Default)]
pub struct History {
    /// Step of each sample.
    pub steps: Vec<i64>,
    /// Simulated time of each sample, in seconds.
    pub times: Vec<f64>,
    /// Entity path suffix under `metrics/` (e.g. `"energy/kinetic"`, `"energy/balance_error"`,
    /// `"dt"`) and the values, each as long as `steps`.
    pub series: Vec<(String, Vec<f64>)>,
}

/// A message from the solver to the recorder thread.
#[derive(Clone, Debug)]
pub enum Message {
    /// An output frame (boxed: it is far larger than the other message).
    Frame(Box<Frame>),
    /// End of the run: final run metadata (wall time, status, ...), appended to the setup
    /// metadata and re-logged at `run/metadata`.
    Finish {
        /// Rows appended to the run metadata table.
        metadata: Vec<(String, String)>,
    },
}

/// Where the recording goes.
#[derive(Clone, Debug)]
pub enum Sink {
    /// Write an `.rrd` file.
    File(PathBuf),
    /// Write an `.rrd` file and also stream over gRPC to a viewer on this machine
    /// (`GrpcSink::default()`, i.e. `rerun+http://127.0.0.1:9876/proxy`).
    FileAndLive(PathBuf),
}

impl Sink {
    /// The `.rrd` file path.
    pub fn path(&self) -> &Path {
        match self {
            Self::File(path) | Self::FileAndLive(path) => path,
        }
    }
}

/// What the recorder wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RecordStats {
    /// Frames logged.
    pub frames: usize,
    /// Size of the finished `.rrd` file in bytes.
    pub bytes: u64,
    /// The `.rrd` file path.
    pub path: PathBuf,
}

/// Errors of the recorder and of [`read_rrd`]; each names the `.rrd` file.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The recording stream (file or gRPC sink) could not be created.
    #[error("cannot create Rerun recording {}: {source}", path.display())]
    Create {
        /// The `.rrd` file.
        path: PathBuf,
        /// Rerun's error.
        source: Box<RecordingStreamError>,
    },
    /// Logging to an entity failed.
    #[error("cannot log {entity} to {}: {source}", path.display())]
    Log {
        /// The `.rrd` file.
        path: PathBuf,
        /// Entity path.
        entity: String,
        /// Rerun's error.
        source: Box<RecordingStreamError>,
    },
    /// Data could not be serialized to Arrow.
    #[error("cannot serialize {entity} for {}: {source}", path.display())]
    Serialize {
        /// The `.rrd` file.
        path: PathBuf,
        /// Entity path.
        entity: String,
        /// Rerun's error.
        source: Box<SerializationError>,
    },
    /// The final flush of the file sink failed.
    #[error("cannot flush Rerun recording {}: {source}", path.display())]
    Flush {
        /// The `.rrd` file.
        path: PathBuf,
        /// Rerun's error.
        source: SinkFlushError,
    },
    /// File system error (including failure to start the recorder thread).
    #[error("I/O error on {}: {source}", path.display())]
    Io {
        /// The `.rrd` file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not a readable `.rrd` stream.
    #[error("cannot decode Rerun recording {}: {source}", path.display())]
    Decode {
        /// The `.rrd` file.
        path: PathBuf,
        /// Rerun's error.
        source: Box<DecodeError>,
    },
    /// A chunk of the file could not be decoded.
    #[error("invalid chunk in Rerun recording {}: {source}", path.display())]
    Chunk {
        /// The `.rrd` file.
        path: PathBuf,
        /// Rerun's error.
        source: Box<ChunkError>,
    },
    /// [`Sink::FileAndLive`]: no viewer accepted a connection at `url`.
    #[error(
        "no Rerun viewer reachable at {url} to stream {} live (start `rerun` first)",
        path.display()
    )]
    NoViewer {
        /// The `.rrd` file.
        path: PathBuf,
        /// The viewer's gRPC address.
        url: String,
    },
    /// The setup or a frame is inconsistent (lengths, indices, names).
    #[error("invalid data for Rerun recording {}: {message}", path.display())]
    InvalidData {
        /// The `.rrd` file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// Spawns the recorder thread.
///
/// The stream (with its blueprint) is created and `setup` is logged statically on the calling
/// thread, so that a bad path or setup fails here. The thread then logs every [`Frame`] it
/// receives until [`Message::Finish`] or until the channel is closed (sender dropped: e.g.
/// solver failed or Ctrl-C); in both cases, and on an error, it flushes and disconnects so the
/// file gets its footer and `rerun rrd verify` accepts it. The thread returns the stats, or the
/// first error.
///
/// With [`Sink::FileAndLive`] a viewer must be listening when `spawn` is called
/// ([`RecordError::NoViewer`] otherwise, within 2 s); a viewer that goes
/// away later is not an error: the file is written all the same.
pub fn spawn(
    sink: Sink,
    setup: Setup,
    rx: Receiver<Message>,
) -> Result<JoinHandle<Result<RecordStats, RecordError>>, RecordError> {
    let path = sink.path().to_path_buf();
    let recorder = Recorder::start(&sink, setup)?;
    std::thread::Builder::new()
        .name("kcview-recorder".to_owned())
        .spawn(move || recorder.run(&rx))
        .map_err(|source| RecordError::Io { path, source })
}

/// Connects to the viewer of [`Sink::FileAndLive`], waiting at most [`VIEWER_CONNECT_TIMEOUT`].
///
/// Rerun's gRPC sink retries connecting forever and, once its 100-message queue is full,
/// blocks every log call (and its own drop) until a viewer appears; with no viewer the
/// recording would hang. So the sink is only used once it is connected. A viewer that goes
/// away later makes the sink fail fast, which does not disturb the file.
fn connect_viewer(path: &Path) -> Result<GrpcSink, RecordError> {
    let no_viewer = || RecordError::NoViewer {
        path: path.to_path_buf(),
        url: rerun::DEFAULT_CONNECT_URL.to_owned(),
    };
    // Fast path: a refused TCP connection means no viewer, and dropping a never-connected
    // gRPC sink takes seconds.
    let addr = std::net::SocketAddr::from(([127, 0, 0, 1], rerun::DEFAULT_SERVER_PORT));
    std::net::TcpStream::connect_timeout(&addr, VIEWER_CONNECT_TIMEOUT).map_err(|_| no_viewer())?;
    let viewer = GrpcSink::default();
    let start = Instant::now();
    loop {
        match viewer.status() {
            GrpcSinkConnectionState::Connected => return Ok(viewer),
            GrpcSinkConnectionState::Connecting { .. }
                if start.elapsed() < VIEWER_CONNECT_TIMEOUT =>
            {
                std::thread::sleep(Duration::from_millis(20));
            }
            GrpcSinkConnectionState::Connecting { .. }
            | GrpcSinkConnectionState::Disconnected(_) => return Err(no_viewer()),
        }
    }
}

/// Recorder state, owned by the recorder thread.
struct Recorder {
    rec: RecordingStream,
    path: PathBuf,
    live: bool,
    scenario_name: String,
    metadata: Vec<(String, String)>,
    point_count: Option<usize>,
    max_point_index: Option<u32>,
    /// The surface's triangles, logged with the first frame.
    first_triangles: Option<Vec<[u32; 3]>>,
    static_len_checks: Vec<(&'static str, usize)>,
    colorings: Vec<Coloring>,
    frames: usize,
    body_mass: f64,
}

/// One colour field: its running range and, except for the default, its variant archetype.
struct Coloring {
    field: String,
    range: ColorRange,
    variant: Option<ArchetypeName>,
    categorical: bool,
}

impl Recorder {
    /// Creates the stream and logs everything static.
    fn start(sink: &Sink, setup: Setup) -> Result<Self, RecordError> {
        let path = sink.path().to_path_buf();
        let invalid = |message: String| RecordError::InvalidData {
            path: path.clone(),
            message,
        };
        let app_id = rerun::ApplicationId::try_new(setup.app_id.clone())
            .map_err(|e| invalid(format!("app_id {:?}: {e}", setup.app_id)))?;
        let mut colorings = Vec::with_capacity(setup.color_fields.len());
        let mut used_names = BTreeSet::new();
        for (i, field) in setup.color_fields.iter().enumerate() {
            if field.is_empty() {
                return Err(invalid(format!("colour field {i} has an empty name")));
            }
            let variant = if i == 0 {
                None
            } else {
                let mut name = variant_archetype_name(field);
                if !used_names.insert(name.clone()) {
                    name = format!("{name}{i}");
                    used_names.insert(name.clone());
                }
                Some(ArchetypeName::try_new(&name).map_err(|e| invalid(e.to_string()))?)
            };
            colorings.push(Coloring {
                field: field.clone(),
                range: ColorRange::default(),
                variant,
                categorical: setup.categorical_fields.contains(field),
            });
        }
        let blueprint = build_blueprint(&colorings);

        let builder = RecordingStreamBuilder::new(app_id)
            .recording_name(setup.scenario_name.clone())
            .with_blueprint(blueprint);
        let live = matches!(sink, Sink::FileAndLive(_));
        let viewer = if live {
            Some(connect_viewer(&path)?)
        } else {
            None
        };
        let file_sink = FileSink::new(&path).map_err(|e| RecordError::Create {
            path: path.clone(),
            source: Box::new(e.into()),
        })?;
        let rec = match viewer {
            Some(viewer) => builder.set_sinks((file_sink, viewer)),
            None => builder.set_sinks((file_sink,)),
        }
        .map_err(|source| RecordError::Create {
            path: path.clone(),
            source: Box::new(source),
        })?;
        rec.set_log_time_enabled(false);

        let mut recorder = Self {
            rec,
            path,
            live,
            scenario_name: setup.scenario_name.clone(),
            metadata: setup.metadata.clone(),
            point_count: None,
            max_point_index: setup.surface_triangles.iter().flatten().copied().max(),
            first_triangles: (!setup.surface_triangles.is_empty())
                .then(|| setup.surface_triangles.clone()),
            static_len_checks: vec![
                ("point_radii", setup.point_radii.len()),
                ("material_ids", setup.material_ids.len()),
            ],
            colorings,
            frames: 0,
            body_mass: setup.body_mass,
        };
        recorder.log_setup(setup)?;
        Ok(recorder)
    }

    /// Receives and logs messages, then finalizes the file.
    fn run(mut self, rx: &Receiver<Message>) -> Result<RecordStats, RecordError> {
        let result = loop {
            match rx.recv() {
                Ok(Message::Frame(frame)) => {
                    if let Err(err) = self.log_frame(*frame) {
                        break Err(err);
                    }
                }
                Ok(Message::Finish { metadata }) => {
                    self.metadata.extend(metadata);
                    break self.log_metadata();
                }
                Err(crossbeam::channel::RecvError) => {
                    self.metadata.push((
                        "recorder".to_owned(),
                        "stopped: channel closed before Finish".to_owned(),
                    ));
                    break self.log_metadata();
                }
            }
        };
        let finished = self.finish();
        result.and(finished)
    }

    /// Flushes, disconnects (writes the footer) and measures the file.
    fn finish(self) -> Result<RecordStats, RecordError> {
        let Self {
            rec,
            path,
            live,
            frames,
            ..
        } = self;
        let flushed = rec.flush_with_timeout(FLUSH_TIMEOUT);
        rec.disconnect();
        drop(rec);
        if let Err(source) = flushed {
            if !live {
                return Err(RecordError::Flush { path, source });
            }
        }
        let bytes = std::fs::metadata(&path)
            .map_err(|source| RecordError::Io {
                path: path.clone(),
                source,
            })?
            .len();
        Ok(RecordStats {
            frames,
            bytes,
            path,
        })
    }

    /// Maps a logging error on `entity` to [`RecordError::Log`].
    fn log_err(&self, entity: &str) -> impl FnOnce(RecordingStreamError) -> RecordError + '_ {
        let entity = entity.to_owned();
        move |source| RecordError::Log {
            path: self.path.clone(),
            entity,
            source: Box::new(source),
        }
    }

    /// A [`RecordError::InvalidData`] for this recording.
    fn invalid(&self, message: String) -> RecordError {
        RecordError::InvalidData {
            path: self.path.clone(),
            message,
        }
    }

    /// Logs `data` at `entity` as static (timeless) data.
    fn log_static(&self, entity: &str, data: &dyn AsComponents) -> Result<(), RecordError> {
        self.rec
            .log_static(entity, data)
            .map_err(self.log_err(entity))
    }

    /// Logs everything that does not change during the run.
    fn log_setup(&mut self, setup: Setup) -> Result<(), RecordError> {
        self.log_static(WORLD_PATH, &ViewCoordinates::RIGHT_HAND_Z_UP())?;
        if setup.material_names.len() > usize::from(u16::MAX) + 1 {
            return Err(self.invalid("more than 65536 materials".to_owned()));
        }
        let classes: Vec<(u16, &str, Rgba32)> = setup
            .material_names
            .iter()
            .enumerate()
            .map(|(id, name)| {
                let [r, g, b] = PALETTE[id % PALETTE.len()];
                let id = u16::try_from(id).unwrap_or(u16::MAX);
                (id, name.as_str(), Rgba32::from_rgb(r, g, b))
            })
            .collect();
        self.log_static(WORLD_PATH, &AnnotationContext::new(classes))?;

        let mut points = Points3D::update_fields();
        if !setup.point_radii.is_empty() {
            points = points.with_radii(setup.point_radii);
        }
        if !setup.material_ids.is_empty() {
            points = points.with_class_ids(setup.material_ids);
        }
        self.log_static(POINTS_PATH, &points)?;

        for (i, wall) in setup.walls.iter().enumerate() {
            let Some(corners) = wall_corners(wall) else {
                return Err(self.invalid(format!("wall {i} has a zero or non-finite normal")));
            };
            let [r, g, b, a] = WALL_COLOR;
            let mut outline = corners.to_vec();
            outline.push(corners[0]);
            let strips = LineStrips3D::new([outline]).with_colors([Rgba32::from_rgb(r, g, b)]);
            let face = Mesh3D::new(corners)
                .with_triangle_indices([[0, 1, 2], [0, 2, 3]])
                .with_albedo_factor(Rgba32::from_unmultiplied_rgba(r, g, b, a));
            self.log_static(
                &format!("{RIGID_PATH}/wall_{i}"),
                &[&strips as &dyn AsComponents, &face],
            )?;
        }

        for (i, name) in setup.energy_series.iter().enumerate() {
            let [r, g, b] = PALETTE[i % PALETTE.len()];
            self.log_static(
                &format!("{METRICS_PATH}/energy/{name}"),
                &SeriesLines::new()
                    .with_names([name.as_str()])
                    .with_colors([Rgba32::from_rgb(r, g, b)])
                    .with_widths([2.0]),
            )?;
        }

        self.log_static(
            SCENARIO_PATH,
            &TextDocument::new(setup.scenario_text).with_media_type(rerun::MediaType::plain_text()),
        )?;
        self.log_metadata()
    }

    /// (Re-)logs the run metadata table.
    fn log_metadata(&self) -> Result<(), RecordError> {
        let markdown = metadata_markdown(&self.scenario_name, &self.metadata);
        self.log_static(RUN_METADATA_PATH, &TextDocument::from_markdown(markdown))
    }

    /// Checks a frame against the setup and against itself.
    fn validate(&mut self, frame: &Frame) -> Result<(), RecordError> {
        let n = frame.positions.len();
        match self.point_count {
            None => {
                for (what, len) in &self.static_len_checks {
                    if *len != 0 && *len != n {
                        return Err(self.invalid(format!(
                            "setup has {len} {what} but frame at step {} has {n} points",
                            frame.step
                        )));
                    }
                }
                if let Some(max) = self.max_point_index {
                    if usize::try_from(max).unwrap_or(usize::MAX) >= n {
                        return Err(self.invalid(format!(
                            "surface triangle index {max} out of range for {n} points"
                        )));
                    }
                }
                self.point_count = Some(n);
            }
            Some(expected) if expected != n => {
                return Err(self.invalid(format!(
                    "frame at step {} has {n} points, earlier frames had {expected}",
                    frame.step
                )));
            }
            Some(_) => {}
        }
        for (name, values) in &frame.fields {
            if name.is_empty() {
                return Err(self.invalid(format!("empty field name at step {}", frame.step)));
            }
            if values.len() != n {
                return Err(self.invalid(format!(
                    "field {name} has {} values for {n} points at step {}",
                    values.len(),
                    frame.step
                )));
            }
        }
        for coloring in &self.colorings {
            if !frame.fields.iter().any(|(name, _)| *name == coloring.field) {
                return Err(self.invalid(format!(
                    "colour field {} missing from frame at step {}",
                    coloring.field, frame.step
                )));
            }
        }
        let history = &frame.history;
        let samples = history.steps.len();
        if history.times.len() != samples {
            return Err(self.invalid(format!(
                "history has {samples} steps but {} times at step {}",
                history.times.len(),
                frame.step
            )));
        }
        for (name, values) in &history.series {
            if name.is_empty() {
                return Err(self.invalid(format!("empty series name at step {}", frame.step)));
            }
            if values.len() != samples {
                return Err(self.invalid(format!(
                    "series {name} has {} values for {samples} samples at step {}",
                    values.len(),
                    frame.step
                )));
            }
        }
        Ok(())
    }

    /// Logs one frame: points with fields and colours, surface mesh, history columns.
    fn log_frame(&mut self, frame: Frame) -> Result<(), RecordError> {
        self.validate(&frame)?;
        let point_count = frame.positions.len();
        let step = i64::try_from(frame.step)
            .map_err(|_| self.invalid(format!("step {} does not fit in i64", frame.step)))?;
        self.rec.set_time_sequence(STEP_TIMELINE, step);
        self.rec.set_duration_secs(SIM_TIME_TIMELINE, frame.time);

        let mut colors: Vec<Vec<Rgba32>> = Vec::with_capacity(self.colorings.len());
        for coloring in &mut self.colorings {
            let values = frame
                .fields
                .iter()
                .find(|(name, _)| *name == coloring.field)
                .map(|(_, values)| values.as_slice())
                .unwrap_or_default();
            if coloring.categorical {
                colors.push(
                    values
                        .iter()
                        .map(|&v| {
                            let [r, g, b] = category_color(v);
                            Rgba32::from_rgb(r, g, b)
                        })
                        .collect(),
                );
            } else {
                coloring.range.extend(values);
                colors.push(coloring.range.colors(values));
            }
        }

        let mut points = Points3D::update_fields().with_positions(frame.positions.iter().copied());
        if let Some(default_colors) = colors.first() {
            points = points.with_colors(default_colors.iter().copied());
        }
        let mut sim = DynamicArchetype::new(SIM_ARCHETYPE);
        for (name, values) in frame.fields {
            let component = ComponentIdentifier::try_new(&name)
                .map_err(|e| self.invalid(format!("field {name:?}: {e}")))?;
            sim = sim.with_component_from_data(component, Arc::new(Float32Array::from(values)));
        }
        let variants: Vec<DynamicArchetype> = self
            .colorings
            .iter()
            .zip(&colors)
            .filter_map(|(coloring, colors)| {
                coloring.variant.map(|archetype| {
                    DynamicArchetype::new(archetype).with_component::<rerun::components::Color>(
                        "colors",
                        colors.iter().copied(),
                    )
                })
            })
            .collect();
        let mut parts: Vec<&dyn AsComponents> = vec![&points, &sim];
        parts.extend(variants.iter().map(|v| v as &dyn AsComponents));
        self.rec
            .log(POINTS_PATH, &parts)
            .map_err(self.log_err(POINTS_PATH))?;

        if self.max_point_index.is_some() {
            let mut mesh = Mesh3D::update_fields().with_vertex_positions(frame.positions);
            if let Some(default_colors) = colors.first() {
                mesh = mesh.with_vertex_colors(default_colors.iter().copied());
            }
            self.rec
                .log(FE_SURFACE_PATH, &mesh)
                .map_err(self.log_err(FE_SURFACE_PATH))?;
        }

        for (k, strips) in frame.projectiles.iter().enumerate() {
            let [r, g, b, _] = WALL_COLOR;
            let path = format!("{RIGID_PATH}/projectile_{k}");
            self.rec
                .log(
                    path.as_str(),
                    &LineStrips3D::new(strips.iter().cloned())
                        .with_colors([Rgba32::from_rgb(r, g, b)]),
                )
                .map_err(self.log_err(&path))?;
        }

        let first = self.first_triangles.take();
        if let Some(triangles) = frame.surface_triangles.or(first) {
            if let Some(&bad) = triangles
                .iter()
                .flatten()
                .find(|&&i| i as usize >= point_count)
            {
                return Err(self.invalid(format!(
                    "surface triangle index {bad} out of range for {point_count} points at step {}",
                    frame.step
                )));
            }
            self.rec
                .log(
                    FE_SURFACE_PATH,
                    &Mesh3D::update_fields().with_triangle_indices(triangles),
                )
                .map_err(self.log_err(FE_SURFACE_PATH))?;
        }

        if !frame.fragments.is_empty() {
            self.log_fragments(&frame.fragments)?;
        }
        self.log_history(frame.history)?;
        self.log_events(frame.events, step, frame.time)?;
        self.frames += 1;
        Ok(())
    }

    /// Logs the fragments: centroids, the count and the mass histogram.
    fn log_fragments(&self, fragments: &[FragmentMark]) -> Result<(), RecordError> {
        let density_scale = self.body_mass.max(f64::MIN_POSITIVE);
        let colors = fragments.iter().map(|f| {
            let [r, g, b] = category_color(f.id as f32);
            Rgba32::from_rgb(r, g, b)
        });
        let centroids = Points3D::new(fragments.iter().map(|f| f.centroid))
            .with_colors(colors)
            .with_labels(fragments.iter().map(|f| {
                // Single-point debris unlabelled: there may be thousands.
                if f.points > 1 {
                    format!("fragment {}: {:.3e} kg, {} points", f.id, f.mass, f.points)
                } else {
                    String::new()
                }
            }))
            .with_radii(fragments.iter().map(|f| {
                // Grows with the cube root of the mass fraction, so volume reads as mass.
                rerun::components::Radius::new_ui_points(
                    (2.0 + 10.0 * (f.mass / density_scale).cbrt()) as f32,
                )
            }));
        self.rec
            .log(FRAGMENTS_PATH, &centroids)
            .map_err(self.log_err(FRAGMENTS_PATH))?;
        self.rec
            .log(
                FRAGMENT_COUNT_PATH,
                &Scalars::single(fragments.len() as f64),
            )
            .map_err(self.log_err(FRAGMENT_COUNT_PATH))?;
        let histogram = mass_histogram(fragments.iter().map(|f| f.mass), self.body_mass);
        self.rec
            .log(
                FRAGMENT_HISTOGRAM_PATH,
                &BarChart::new(histogram.as_slice()),
            )
            .map_err(self.log_err(FRAGMENT_HISTOGRAM_PATH))
    }

    /// Logs each event at its own simulated time (and the frame's step), then restores the
    /// frame's time.
    fn log_events(
        &self,
        events: Vec<(f64, String)>,
        step: i64,
        time: f64,
    ) -> Result<(), RecordError> {
        if events.is_empty() {
            return Ok(());
        }
        for (at, text) in events {
            self.rec.set_duration_secs(SIM_TIME_TIMELINE, at);
            self.rec
                .log(EVENTS_PATH, &TextLog::new(text))
                .map_err(self.log_err(EVENTS_PATH))?;
        }
        self.rec.set_time_sequence(STEP_TIMELINE, step);
        self.rec.set_duration_secs(SIM_TIME_TIMELINE, time);
        Ok(())
    }

    /// Sends every history series as columns on `step` and `sim_time`.
    fn log_history(&self, history: History) -> Result<(), RecordError> {
        if history.steps.is_empty() {
            return Ok(());
        }
        for (name, values) in history.series {
            let entity = format!("{METRICS_PATH}/{name}");
            let columns = Scalars::new(values)
                .columns_of_unit_batches()
                .map_err(|source| RecordError::Serialize {
                    path: self.path.clone(),
                    entity: entity.clone(),
                    source: Box::new(source),
                })?;
            self.rec
                .send_columns(
                    entity.as_str(),
                    [
                        TimeColumn::new_sequence(STEP_TIMELINE, history.steps.iter().copied()),
                        TimeColumn::new_duration_secs(
                            SIM_TIME_TIMELINE,
                            history.times.iter().copied(),
                        ),
                    ],
                    columns,
                )
                .map_err(self.log_err(&entity))?;
        }
        Ok(())
    }
}

/// Running colour range of one field: `[min, max]` of all finite values seen so far.
#[derive(Clone, Copy, Debug, PartialEq)]
struct ColorRange {
    min: f32,
    max: f32,
}

impl Default for ColorRange {
    fn default() -> Self {
        Self {
            min: f32::INFINITY,
            max: f32::NEG_INFINITY,
        }
    }
}

impl ColorRange {
    /// Widens the range to include every finite value.
    fn extend(&mut self, values: &[f32]) {
        for &v in values.iter().filter(|v| v.is_finite()) {
            self.min = self.min.min(v);
            self.max = self.max.max(v);
        }
    }

    /// Position of `v` in the range, in `[0, 1]`; `None` for a non-finite value. A range of
    /// zero width maps everything to 0.
    fn normalize(&self, v: f32) -> Option<f32> {
        if !v.is_finite() {
            return None;
        }
        let width = self.max - self.min;
        Some(if width > 0.0 {
            ((v - self.min) / width).clamp(0.0, 1.0)
        } else {
            0.0
        })
    }

    /// Turbo colours of `values` in this range.
    fn colors(&self, values: &[f32]) -> Vec<Rgba32> {
        values
            .iter()
            .map(|&v| {
                let [r, g, b] = self.normalize(v).map_or(INVALID_COLOR, turbo);
                Rgba32::from_rgb(r, g, b)
            })
            .collect()
    }
}

/// The turbo colour map (Google, 2019) sampled at 33 evenly spaced points (every 8th entry of
/// the 256-entry table), as sRGB bytes: dark blue → blue → cyan → green → yellow → red → dark red.
const TURBO: [[u8; 3]; 33] = [
    [48, 18, 59],
    [57, 42, 115],
    [64, 64, 162],
    [68, 86, 199],
    [70, 107, 227],
    [70, 128, 246],
    [66, 148, 255],
    [55, 168, 250],
    [40, 188, 235],
    [28, 205, 216],
    [24, 221, 194],
    [31, 233, 175],
    [50, 242, 152],
    [78, 249, 125],
    [109, 254, 98],
    [139, 255, 75],
    [164, 252, 60],
    [183, 247, 53],
    [203, 237, 52],
    [221, 224, 55],
    [236, 209, 58],
    [247, 193, 58],
    [253, 174, 53],
    [254, 153, 44],
    [251, 129, 34],
    [245, 105, 24],
    [236, 83, 15],
    [225, 65, 9],
    [210, 49, 5],
    [193, 35, 2],
    [172, 23, 1],
    [149, 13, 1],
    [122, 4, 3],
];

/// The number of fragments per decade of mass over the body's mass `total`: bins
/// m/M ≤ 1e-5, (1e-5, 1e-4], (1e-4, 1e-3], (1e-3, 1e-2], (1e-2, 0.1], (0.1, 1].
pub fn mass_histogram(masses: impl Iterator<Item = f64>, total: f64) -> [u32; 6] {
    const EDGES: [f64; 5] = [1e-5, 1e-4, 1e-3, 1e-2, 0.1];
    let mut bins = [0u32; 6];
    for m in masses {
        let fraction = m / total;
        bins[EDGES.iter().filter(|&&edge| fraction > edge).count()] += 1;
    }
    bins
}

/// A colour for a category value (a fragment id): a hue drawn from a hash of the value
/// (SplitMix64), so that ids that are close or in arithmetic progression (the smallest point
/// indices of the pieces of a regular mesh) still get unrelated hues; grey for a non-finite
/// value.
pub fn category_color(value: f32) -> [u8; 3] {
    if !value.is_finite() {
        return INVALID_COLOR;
    }
    let mut z = u64::from(value.to_bits()).wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    let hue = (z >> 11) as f64 / (1u64 << 53) as f64 * 6.0;
    let (saturation, brightness) = (0.75, 0.9);
    let sector = hue.floor();
    let f = hue - sector;
    let p = brightness * (1.0 - saturation);
    let q = brightness * (1.0 - saturation * f);
    let t = brightness * (1.0 - saturation * (1.0 - f));
    let (r, g, b) = match sector as u32 {
        0 => (brightness, t, p),
        1 => (q, brightness, p),
        2 => (p, brightness, t),
        3 => (p, q, brightness),
        4 => (t, p, brightness),
        _ => (brightness, p, q),
    };
    [r, g, b].map(|c| (c * 255.0).round() as u8)
}

/// The turbo colour map at `t` in `[0, 1]` (clamped; NaN counts as 0), as sRGB bytes.
///
/// Linear interpolation in a 33-entry table; within 3/255 of the full 256-entry table.
pub fn turbo(t: f32) -> [u8; 3] {
    let x = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let last = TURBO.len() - 1;
    let pos = x * last as f32;
    // `pos` is in [0, last], so the cast neither wraps nor saturates.
    let i = (pos.floor() as usize).min(last - 1);
    let frac = pos - i as f32;
    let (lo, hi) = (TURBO[i], TURBO[i + 1]);
    [0, 1, 2].map(|c| {
        let v = f32::from(lo[c]) + frac * (f32::from(hi[c]) - f32::from(lo[c]));
        // Between two bytes, so in [0, 255].
        v.round() as u8
    })
}

/// Archetype name of the colour variant of a field: `plastic_strain` → `PlasticStrainColors`.
fn variant_archetype_name(field: &str) -> String {
    let mut name = String::with_capacity(field.len() + 6);
    let mut upper = true;
    for c in field.chars() {
        if c.is_ascii_alphanumeric() {
            if upper {
                name.push(c.to_ascii_uppercase());
            } else {
                name.push(c);
            }
            upper = false;
        } else {
            upper = true;
        }
    }
    if name.is_empty() || name.starts_with(|c: char| c.is_ascii_digit()) {
        name.insert_str(0, "Field");
    }
    name.push_str("Colors");
    name
}

/// The four corners of a wall's square, counter-clockwise around its normal; `None` if the
/// normal is zero or not finite.
fn wall_corners(wall: &Wall) -> Option<[[f32; 3]; 4]> {
    let n = wall.normal;
    let len = dot(n, n).sqrt();
    if !(len.is_finite() && len > 0.0) {
        return None;
    }
    let n = n.map(|c| c / len);
    // Helper axis: the coordinate axis least aligned with the normal.
    let helper = if n[0].abs() <= n[1].abs() && n[0].abs() <= n[2].abs() {
        [1.0, 0.0, 0.0]
    } else if n[1].abs() <= n[2].abs() {
        [0.0, 1.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    let u = normalized(cross(helper, n));
    let v = cross(n, u);
    let h = wall.half_size;
    let p = wall.point;
    let corner = |a: f32, b: f32| [0, 1, 2].map(|k| p[k] + h * (a * u[k] + b * v[k]));
    Some([
        corner(-1.0, -1.0),
        corner(1.0, -1.0),
        corner(1.0, 1.0),
        corner(-1.0, 1.0),
    ])
}

/// Dot product.
fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Cross product.
fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `a` scaled to unit length (`a` must not be zero).
fn normalized(a: [f32; 3]) -> [f32; 3] {
    let len = dot(a, a).sqrt();
    a.map(|c| c / len)
}

/// The run metadata as a markdown table.
fn metadata_markdown(scenario_name: &str, metadata: &[(String, String)]) -> String {
    let cell = |s: &str| s.replace('|', "\\|").replace('\n', " ");
    let mut md = format!("## {}\n\n| key | value |\n|---|---|\n", cell(scenario_name));
    for (key, value) in metadata {
        md.push_str(&format!("| {} | {} |\n", cell(key), cell(value)));
    }
    md
}

/// The viewer layout: 3D view(s) on the left, energy and `dt` plots and text on the right.
fn build_blueprint(colorings: &[Coloring]) -> Blueprint {
    let world = format!("/{WORLD_PATH}");
    let default_name = colorings
        .first()
        .map_or_else(|| "3D".to_owned(), |c| format!("3D: {}", c.field));
    let mut views: Vec<ContainerLike> = vec![Spatial3DView::new(default_name)
        .with_origin(world.as_str())
        .with_contents(["$origin/**"])
        .into()];
    for coloring in colorings {
        let Some(archetype) = coloring.variant else {
            continue;
        };
        let mapping = VisualizerComponentMapping::new_source_component(
            Points3D::descriptor_colors().component.as_str(),
            format!("{}:colors", archetype.as_str()),
        );
        views.push(
            Spatial3DView::new(format!("3D: {}", coloring.field))
                .with_origin(world.as_str())
                .with_contents(["$origin/**", &format!("- /{FE_SURFACE_PATH}")])
                .with_override(
                    format!("/{POINTS_PATH}").as_str(),
                    Visualizer::new("Points3D").with_mappings([mapping.into()]),
                )
                .into(),
        );
    }
    let energy =
        TimeSeriesView::new("Energy").with_origin(format!("/{METRICS_PATH}/energy").as_str());
    let dt = TimeSeriesView::new("dt").with_origin(format!("/{METRICS_PATH}/dt").as_str());
    let other_metrics = TimeSeriesView::new("Other metrics")
        .with_origin(format!("/{METRICS_PATH}").as_str())
        .with_contents(["$origin/**", "- $origin/energy/**", "- $origin/dt"]);
    let texts = Tabs::new([
        TextDocumentView::new("Run metadata")
            .with_origin(format!("/{RUN_METADATA_PATH}").as_str())
            .into(),
        TextLogView::new("Events")
            .with_origin(format!("/{EVENTS_PATH}").as_str())
            .into(),
        other_metrics.into(),
        BarChartView::new("Fragment masses")
            .with_origin(format!("/{FRAGMENT_HISTOGRAM_PATH}").as_str())
            .into(),
        TextDocumentView::new("Scenario")
            .with_origin(format!("/{SCENARIO_PATH}").as_str())
            .into(),
    ]);
    let right =
        Vertical::new([energy.into(), dt.into(), texts.into()]).with_row_shares([2.0, 1.0, 1.2]);
    let root =
        Horizontal::new([Tabs::new(views).into(), right.into()]).with_column_shares([3.0, 2.0]);
    Blueprint::new(root)
        .with_auto_views(false)
        .with_blueprint_panel(BlueprintPanel::from_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::from_state(PanelState::Collapsed))
        .with_time_panel(
            TimePanel::new()
                .with_timeline(SIM_TIME_TIMELINE)
                .with_state(PanelState::Collapsed),
        )
}

/// What [`read_rrd`] found in a recording.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReadBack {
    /// Every entity path seen in recording chunks (e.g. `"/world/points"`).
    pub entity_paths: BTreeSet<String>,
    /// `world/points` rows, sorted by step.
    pub frames: Vec<ReadFrame>,
    /// Entity path → `(step, value)` sorted by step, for every `Scalars` entity.
    pub scalars: BTreeMap<String, Vec<(i64, f64)>>,
    /// Entity path → `(step, text)` in logging order, for every `TextLog` entity.
    pub texts: BTreeMap<String, Vec<(i64, String)>>,
}

/// One `world/points` row read back.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReadFrame {
    /// Step of the row.
    pub step: i64,
    /// Point positions.
    pub positions: Vec<[f32; 3]>,
    /// Fields, from the `Sim:*` components.
    pub fields: BTreeMap<String, Vec<f32>>,
}

/// Reads a recording written by [`spawn`]: entity paths, `world/points` frames and every
/// `Scalars` series on the `step` timeline. Blueprint data is skipped; a file without footer is
/// read all the same.
pub fn read_rrd(path: &Path) -> Result<ReadBack, RecordError> {
    let file = File::open(path).map_err(|source| RecordError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let decode_err = |source| RecordError::Decode {
        path: path.to_path_buf(),
        source: Box::new(source),
    };
    let messages = DecoderApp::decode_eager(BufReader::new(file)).map_err(decode_err)?;
    let step = TimelineName::from(STEP_TIMELINE);
    let positions_component = Points3D::descriptor_positions().component;
    let scalars_component = Scalars::descriptor_scalars().component;
    let text_component = TextLog::descriptor_text().component;
    let points_path = format!("/{POINTS_PATH}");
    let mut read = ReadBack::default();
    let mut frames: BTreeMap<i64, ReadFrame> = BTreeMap::new();
    let mut scalars: BTreeMap<String, Vec<(i64, f64)>> = BTreeMap::new();
    for message in messages {
        let LogMsg::ArrowMsg(store_id, arrow) = message.map_err(decode_err)? else {
            continue;
        };
        if !store_id.is_recording() {
            continue;
        }
        let chunk = Chunk::from_arrow_msg(&arrow).map_err(|source| RecordError::Chunk {
            path: path.to_path_buf(),
            source: Box::new(source),
        })?;
        let entity = chunk.entity_path().to_string();
        read.entity_paths.insert(entity.clone());
        if chunk.is_static() {
            continue;
        }
        if entity == points_path {
            for ((time, _), slice) in chunk
                .iter_component_indices(step, positions_component)
                .zip(chunk.iter_slices::<[f32; 3]>(positions_component))
            {
                frame_entry(&mut frames, time.as_i64()).positions = slice.to_vec();
            }
            let sim_components: Vec<(ComponentIdentifier, String)> = chunk
                .component_descriptors()
                .filter(|d| d.archetype.is_some_and(|a| a.as_str() == SIM_ARCHETYPE))
                .filter_map(|d| {
                    let field = d.component.as_str().strip_prefix("Sim:")?;
                    Some((d.component, field.to_owned()))
                })
                .collect();
            for (component, field) in sim_components {
                for ((time, _), slice) in chunk
                    .iter_component_indices(step, component)
                    .zip(chunk.iter_slices::<f32>(component))
                {
                    frame_entry(&mut frames, time.as_i64())
                        .fields
                        .insert(field.clone(), slice.to_vec());
                }
            }
        }
        for ((time, _), slice) in chunk
            .iter_component_indices(step, text_component)
            .zip(chunk.iter_slices::<String>(text_component))
        {
            read.texts
                .entry(entity.clone())
                .or_default()
                .extend(slice.iter().map(|t| (time.as_i64(), t.to_string())));
        }
        let series = scalars.entry(entity.clone()).or_default();
        for ((time, _), slice) in chunk
            .iter_component_indices(step, scalars_component)
            .zip(chunk.iter_slices::<f64>(scalars_component))
        {
            series.extend(slice.iter().map(|&v| (time.as_i64(), v)));
        }
        if series.is_empty() {
            scalars.remove(&entity);
        }
    }
    for series in scalars.values_mut() {
        series.sort_by_key(|&(step, _)| step);
    }
    read.frames = frames.into_values().collect();
    read.scalars = scalars;
    Ok(read)
}

/// The frame read back at `step`, created empty if new.
fn frame_entry(frames: &mut BTreeMap<i64, ReadFrame>, step: i64) -> &mut ReadFrame {
    frames.entry(step).or_insert_with(|| ReadFrame {
        step,
        ..ReadFrame::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const N: usize = 100;

    fn temp_rrd(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join("kcview_recorder_tests");
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(format!("{name}_{}.rrd", std::process::id()))
    }

    fn setup() -> Setup {
        Setup {
            app_id: "kcview".to_owned(),
            scenario_name: "unit test".to_owned(),
            scenario_text: "[scenario]\nname = \"unit test\"\n".to_owned(),
            metadata: vec![
                ("version".to_owned(), "0.1.0".to_owned()),
                ("nodes".to_owned(), N.to_string()),
            ],
            surface_triangles: vec![[0, 1, 2], [2, 3, 0], [97, 98, 99]],
            point_radii: vec![0.01; N],
            material_ids: (0..N).map(|i| u16::from(i >= N / 2)).collect(),
            material_names: vec!["steel".to_owned(), "aluminium".to_owned()],
            walls: vec![Wall {
                point: [0.0, 0.0, -0.1],
                normal: [0.0, 0.0, 1.0],
                half_size: 1.0,
            }],
            color_fields: vec![
                "R".to_owned(),
                "plastic_strain".to_owned(),
                "fragment".to_owned(),
            ],
            categorical_fields: vec!["fragment".to_owned()],
            body_mass: 2.0,
            energy_series: vec!["kinetic".to_owned(), "internal".to_owned()],
        }
    }

    fn frame(k: usize) -> Frame {
        let t = k as f32;
        let positions = (0..N)
            .map(|i| {
                let i = i as f32;
                [0.1 * i + t, (0.37 * i).sin() * t, 1.0 / (1.0 + i + t)]
            })
            .collect();
        let r = (0..N).map(|i| (i as f32 * 0.123 + t).cos()).collect();
        let ep = (0..N).map(|i| 1e-7 * (i * (k + 1)) as f32).collect();
        let steps: Vec<i64> = (0..5).map(|j| (k * 5 + j) as i64).collect();
        let times: Vec<f64> = steps.iter().map(|&s| s as f64 * 1e-7).collect();
        let kinetic = steps.iter().map(|&s| 1.0 / (1.0 + s as f64)).collect();
        let internal = steps.iter().map(|&s| (s as f64).sqrt()).collect();
        let dt = steps.iter().map(|_| 1e-7).collect();
        Frame {
            step: (k * 5 + 4) as u64,
            time: (k * 5 + 4) as f64 * 1e-7,
            positions,
            fields: vec![
                ("R".to_owned(), r),
                ("plastic_strain".to_owned(), ep),
                (
                    "fragment".to_owned(),
                    (0..N).map(|i| (i * k / N) as f32).collect(),
                ),
            ],
            history: History {
                steps,
                times,
                series: vec![
                    ("energy/kinetic".to_owned(), kinetic),
                    ("energy/internal".to_owned(), internal),
                    ("dt".to_owned(), dt),
                ],
            },
            fragments: (0..=k)
                .map(|id| FragmentMark {
                    id: id as u32,
                    centroid: [id as f32, 0.0, 0.0],
                    mass: 2.0 / (k + 1) as f64,
                    points: 1,
                })
                .collect(),
            events: vec![(k as f64 * 5e-7, format!("event {k}"))],
            surface_triangles: (k == 1).then(|| vec![[0, 1, 2]]),
            projectiles: vec![vec![vec![[0.0, 0.0, t], [0.0, 0.0, t + 1.0]]]],
        }
    }

    fn check_readback(path: &Path, frames: &[Frame]) {
        let read = read_rrd(path).unwrap();
        for entity in [
            "/world",
            "/world/points",
            "/world/fe_surface",
            "/world/rigid/wall_0",
            "/metrics/energy/kinetic",
            "/metrics/energy/internal",
            "/metrics/dt",
            "/world/fragments",
            "/metrics/fragments/count",
            "/metrics/fragments/mass_histogram",
            "/events",
            "/scenario",
            "/run/metadata",
        ] {
            assert!(
                read.entity_paths.contains(entity),
                "{entity} missing from {:?}",
                read.entity_paths
            );
        }
        assert_eq!(read.frames.len(), frames.len());
        for (got, sent) in read.frames.iter().zip(frames) {
            assert_eq!(got.step, sent.step as i64);
            assert_eq!(got.positions, sent.positions);
            let sent_fields: BTreeMap<String, Vec<f32>> = sent.fields.iter().cloned().collect();
            assert_eq!(got.fields, sent_fields);
        }
        let kinetic = &read.scalars["/metrics/energy/kinetic"];
        let sent_kinetic: Vec<(i64, f64)> = frames
            .iter()
            .flat_map(|f| {
                let values = &f.history.series[0].1;
                f.history.steps.iter().copied().zip(values.iter().copied())
            })
            .collect();
        assert_eq!(kinetic, &sent_kinetic);
        assert_eq!(read.scalars["/metrics/dt"].len(), 5 * frames.len());
        let counts: Vec<(i64, f64)> = frames
            .iter()
            .map(|f| (f.step as i64, f.fragments.len() as f64))
            .collect();
        assert_eq!(read.scalars["/metrics/fragments/count"], counts);
        let events: Vec<(i64, String)> = frames
            .iter()
            .flat_map(|f| f.events.iter().map(|(_, t)| (f.step as i64, t.clone())))
            .collect();
        assert_eq!(read.texts["/events"], events);
    }

    #[test]
    fn mass_histogram_bins_by_decade() {
        let masses = [1.0, 0.5, 0.1, 0.05, 1e-3, 2e-6, 0.0];
        assert_eq!(mass_histogram(masses.into_iter(), 1.0), [2, 0, 1, 0, 2, 2]);
    }

    fn record(name: &str, finish: bool) {
        let path = temp_rrd(name);
        let (tx, rx) = crossbeam::channel::bounded(4);
        let handle = spawn(Sink::File(path.clone()), setup(), rx).unwrap();
        let frames: Vec<Frame> = (0..3).map(frame).collect();
        for f in &frames {
            tx.send(Message::Frame(Box::new(f.clone()))).unwrap();
        }
        if finish {
            tx.send(Message::Finish {
                metadata: vec![("status".to_owned(), "ok".to_owned())],
            })
            .unwrap();
        }
        drop(tx);
        let stats = handle.join().unwrap().unwrap();
        assert_eq!(stats.frames, 3);
        assert_eq!(stats.path, path);
        assert_eq!(stats.bytes, std::fs::metadata(&path).unwrap().len());
        check_readback(&path, &frames);
        if std::env::var_os("KCVIEW_KEEP_RRD").is_none() {
            std::fs::remove_file(&path).unwrap();
        }
    }

    #[test]
    fn records_three_frames_with_finish() {
        record("finish", true);
    }

    #[test]
    fn records_three_frames_when_sender_dropped() {
        record("dropped", false);
    }

    #[test]
    fn bad_frame_ends_recording_with_error_and_valid_file() {
        let path = temp_rrd("bad_frame");
        let (tx, rx) = crossbeam::channel::bounded(4);
        let handle = spawn(Sink::File(path.clone()), setup(), rx).unwrap();
        tx.send(Message::Frame(Box::new(frame(0)))).unwrap();
        let mut bad = frame(1);
        bad.fields[1].1.pop();
        tx.send(Message::Frame(Box::new(bad))).unwrap();
        let err = handle.join().unwrap().unwrap_err();
        assert!(matches!(err, RecordError::InvalidData { .. }), "{err}");
        assert!(err.to_string().contains(&path.display().to_string()));
        assert!(tx.send(Message::Frame(Box::new(frame(2)))).is_err());
        assert_eq!(read_rrd(&path).unwrap().frames.len(), 1);
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn missing_file_is_an_io_error_with_path() {
        let path = Path::new("/nonexistent/kcview/x.rrd");
        let err = read_rrd(path).unwrap_err();
        assert!(matches!(err, RecordError::Io { .. }));
        assert!(err.to_string().contains("/nonexistent/kcview/x.rrd"));
    }

    #[test]
    fn unwritable_path_fails_in_spawn() {
        let (_tx, rx) = crossbeam::channel::bounded(1);
        let sink = Sink::File(PathBuf::from("/nonexistent/kcview/x.rrd"));
        let err = spawn(sink, setup(), rx).unwrap_err();
        assert!(
            err.to_string().contains("/nonexistent/kcview/x.rrd"),
            "{err}"
        );
    }

    #[test]
    fn live_without_viewer_fails_fast_without_file() {
        let addr = std::net::SocketAddr::from(([127, 0, 0, 1], rerun::DEFAULT_SERVER_PORT));
        if std::net::TcpStream::connect_timeout(&addr, Duration::from_millis(200)).is_ok() {
            eprintln!("a viewer is listening on {addr}: skipped");
            return;
        }
        let path = temp_rrd("live_no_viewer");
        let (_tx, rx) = crossbeam::channel::bounded(1);
        let start = Instant::now();
        let err = spawn(Sink::FileAndLive(path.clone()), setup(), rx).unwrap_err();
        assert!(matches!(err, RecordError::NoViewer { .. }), "{err}");
        assert!(start.elapsed() < VIEWER_CONNECT_TIMEOUT);
        assert!(!path.exists());
    }

    #[test]
    fn color_range_runs_and_normalizes() {
        let mut range = ColorRange::default();
        range.extend(&[2.0, f32::NAN, 4.0]);
        assert_eq!(range.normalize(3.0), Some(0.5));
        assert_eq!(range.normalize(f32::INFINITY), None);
        range.extend(&[0.0]);
        assert_eq!(range.normalize(0.0), Some(0.0));
        assert_eq!(range.normalize(5.0), Some(1.0));
        let flat = ColorRange { min: 1.0, max: 1.0 };
        assert_eq!(flat.normalize(1.0), Some(0.0));
    }

    #[test]
    fn turbo_endpoints() {
        let lo = turbo(0.0);
        let mid = turbo(0.5);
        let hi = turbo(1.0);
        assert_eq!(lo, [48, 18, 59]);
        assert_eq!(turbo(1.0 / 32.0), [57, 42, 115]);
        assert!(mid[1] > 200, "{mid:?} is not greenish");
        assert_eq!(hi, [122, 4, 3]);
        assert_eq!(turbo(-3.0), lo);
        assert_eq!(turbo(f32::NAN), lo);
    }

    #[test]
    fn variant_names() {
        assert_eq!(
            variant_archetype_name("plastic_strain"),
            "PlasticStrainColors"
        );
        assert_eq!(variant_archetype_name("R"), "RColors");
        assert_eq!(variant_archetype_name("von mises [Pa]"), "VonMisesPaColors");
        assert_eq!(variant_archetype_name("__"), "FieldColors");
    }

    #[test]
    fn wall_corners_lie_in_plane() {
        let wall = Wall {
            point: [1.0, 2.0, 3.0],
            normal: [0.0, 2.0, 0.0],
            half_size: 0.5,
        };
        let corners = wall_corners(&wall).unwrap();
        for c in corners {
            assert!((c[1] - 2.0).abs() < 1e-6);
            let d = [c[0] - 1.0, c[2] - 3.0];
            assert!((d[0].abs() - 0.5).abs() < 1e-6 && (d[1].abs() - 0.5).abs() < 1e-6);
        }
        assert!(wall_corners(&Wall {
            normal: [0.0; 3],
            ..wall
        })
        .is_none());
    }

    #[test]
    fn metadata_table_escapes_pipes() {
        let md = metadata_markdown("s", &[("a|b".to_owned(), "x\ny".to_owned())]);
        assert!(md.contains("| a\\|b | x y |"), "{md}");
    }
}
