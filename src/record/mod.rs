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
//! | `world/points` | `Points3D`: positions and colours per frame, radii and class ids static; a `Sim` archetype with one f32 component per field (`Sim:R`, `Sim:plastic_strain`, ...); one colour variant per extra colour field (`PlasticStrainColors:colors`, ...); the fields constant by construction ([`Setup::static_fields`]) and their variants once, static |
//! | `world/fe_surface` | `Mesh3D`: triangle indices at the first frame and again whenever elements die (temporal: static ones would hide the updates); vertex positions (all points) and vertex colours per frame |
//! | `world/rigid/wall_{i}` | square outline (`LineStrips3D`) and a two-triangle `Mesh3D`, static |
//! | `world/debris` | `Points3D` per frame, with fracture: every fragment but the heaviest (the body) at its centroid, sized by its mass (screen points, 2.5 + 25 (m/M)^⅓), coloured by its speed (turbo over the running range from 0 m/s); pieces of more than one point labelled with id, mass, points and speed. Free points are one-point fragments |
//! | `events` | `TextLog`: conversion, re-basing, failure and erosion events, each at its own simulated time |
//! | `metrics/<suffix>` | `Scalars` sent in columns; `SeriesLines` style (static) for `metrics/energy/*` |
//! | `metrics/fragments/count` | `Scalars`: the number of fragments, per frame |
//! | `metrics/debris/{count,mass,kinetic_energy}` | `Scalars` per frame: the debris' number, mass (kg) and kinetic energy (J) |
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

use std::path::{Path, PathBuf};
use std::thread::JoinHandle;

use crossbeam::channel::Receiver;
use rerun::external::re_log_encoding::DecodeError;
use rerun::log::ChunkError;
use rerun::sink::SinkFlushError;
use rerun::{RecordingStreamError, SerializationError};

mod blueprint;
mod colors;
mod readback;
mod recorder;
#[cfg(test)]
mod tests;

pub use colors::{category_color, turbo};
pub use readback::{read_rrd, ReadBack, ReadFrame};
pub use recorder::mass_histogram;
use recorder::Recorder;

/// Root of everything drawn in 3D.
pub const WORLD_PATH: &str = "world";
/// Points (nodes) with their fields.
pub const POINTS_PATH: &str = "world/points";
/// FE boundary surface mesh.
pub const FE_SURFACE_PATH: &str = "world/fe_surface";
/// The debris: every fragment but the heaviest (the body), at its centroid.
pub const DEBRIS_PATH: &str = "world/debris";
/// The debris series: `count`, `mass` (kg) and `kinetic_energy` (J).
pub const DEBRIS_SERIES_PATH: &str = "metrics/debris";
/// Conversion, re-basing, failure and erosion events.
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
    /// The body's bounding box (lower, upper corner): the 3D views start looking at it. An
    /// empty box leaves the viewer's own eye.
    pub bounds: [[f32; 3]; 2],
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
    /// Fields constant over the run by construction: logged once, static, with their colour
    /// variants (static data would hide any later update, so only these).
    pub static_fields: Vec<String>,
    /// Mass of the body (kg), the scale of the fragment-mass histogram.
    pub body_mass: f64,
    /// The run forms fragments (`[fracture]`): the blueprint gets the debris views.
    pub fracture: bool,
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
    pub fragments: Vec<crate::fracture::Fragment>,
    /// Events since the previous frame: (simulated time, text).
    pub events: Vec<(f64, String)>,
    /// The FE surface, when it changed since the setup or the last frame that carried one.
    pub surface_triangles: Option<Vec<[u32; 3]>>,
    /// The outline of each rigid projectile where it is now, as line strips, drawn under
    /// `world/rigid/projectile_{k}`.
    pub projectiles: Vec<Vec<Vec<[f32; 3]>>>,
    /// Whether each element is alive, when that changed since the last frame that carried it
    /// (none before any element died). Not recorded: the exports ([`crate::export`]) draw the
    /// living elements from it.
    pub elements_alive: Option<Vec<bool>>,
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
