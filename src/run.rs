//! Running a scenario: the step loop with its output schedule ([`drive`]), and the whole run
//! with a worker thread, the recorder thread (and with `--vtu` the export thread), a progress
//! bar, Ctrl-C and a summary ([`run_scenario`]).
//!
//! Back-pressure: frames travel over bounded channels of [`FRAME_QUEUE`] frames; when the
//! recorder or the export falls behind, the solver waits. No frame is dropped.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::export::Exporter;
use crate::frame::{self, Frames};
use crate::record::{self, Frame, Message, Sink};
use crate::scenario::{BuildError, Loaded};
use crate::solver::{self, BalanceMonitor, Energies, Failure, Model, State};
use crate::Vec3;

/// Frames the solver may be ahead of the recorder.
pub const FRAME_QUEUE: usize = 4;

/// When to sample histories and write frames.
#[derive(Clone, Copy, Debug)]
pub struct Schedule {
    /// End time (s).
    pub end_time: f64,
    /// Simulated time between frames (s).
    pub frame_interval: f64,
    /// Steps between history samples.
    pub history_every: u64,
}

impl Schedule {
    /// The schedule a scenario asks for.
    pub fn of(loaded: &Loaded) -> Schedule {
        Schedule {
            end_time: loaded.scenario.end_time,
            frame_interval: loaded.frame_interval(),
            history_every: loaded.scenario.output.history_every,
        }
    }
}

/// What [`drive`] reports to its caller as the run goes.
pub enum Event<'a> {
    /// A history sample: the state, its energies and the balance so far.
    Sample(&'a State, &'a Energies, &'a BalanceMonitor),
    /// An output frame is due (at t = 0, every frame interval, and at the end).
    Frame(&'a State),
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Reached the end time.
    Completed,
    /// Stopped early: by the user (Ctrl-C), or by a study that has its answer.
    Interrupted,
    /// Stopped by a numerical failure.
    Failed(Failure),
}

/// Steps `state` to the schedule's end time, reporting samples and frames to `on_event`.
/// Checks `stop` every step. The last step is shortened to land on the end time.
pub fn drive(
    model: &Model,
    state: &mut State,
    schedule: &Schedule,
    stop: &AtomicBool,
    progress: Option<&Progress>,
    mut on_event: impl FnMut(Event<'_>),
) -> Outcome {
    let mut balance = BalanceMonitor::default();
    let mut sample = |state: &State, on_event: &mut dyn FnMut(Event<'_>)| {
        let e = state.energies(model);
        balance.record(&e);
        on_event(Event::Sample(state, &e, &balance));
    };
    sample(state, &mut on_event);
    on_event(Event::Frame(state));
    // Frame k is due at k · interval, with a slack of 1e-9 interval for round-off.
    let interval = schedule.frame_interval;
    let mut next_frame: f64 = 1.0;
    let outcome = loop {
        if state.clock.time >= schedule.end_time * (1.0 - 1e-12) {
            break Outcome::Completed;
        }
        if stop.load(Ordering::Relaxed) {
            break Outcome::Interrupted;
        }
        state.clock.dt = state.clock.dt.min(schedule.end_time - state.clock.time);
        if let Err(f) = solver::step(model, state) {
            break Outcome::Failed(f);
        }
        if let Some(p) = progress {
            p.step.store(state.clock.step, Ordering::Relaxed);
            p.time.store(state.clock.time.to_bits(), Ordering::Relaxed);
        }
        if state.clock.step.is_multiple_of(schedule.history_every) {
            sample(state, &mut on_event);
        }
        let due = state.clock.time / interval + 1e-9;
        if due >= next_frame && state.clock.time < schedule.end_time * (1.0 - 1e-12) {
            on_event(Event::Frame(state));
            next_frame = due.floor() + 1.0;
        }
    };
    if !state.clock.step.is_multiple_of(schedule.history_every) {
        sample(state, &mut on_event);
    }
    on_event(Event::Frame(state));
    outcome
}

/// Progress shared by the worker with the main thread.
#[derive(Debug, Default)]
pub struct Progress {
    /// Steps taken.
    pub step: AtomicU64,
    /// Simulated time, as f64 bits.
    pub time: AtomicU64,
}

/// Options of a run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Worker threads for the solver.
    pub threads: usize,
    /// The `.rrd` to write.
    pub output: PathBuf,
    /// Also stream to a viewer on this machine.
    pub live: bool,
    /// Show a progress bar.
    pub progress: bool,
    /// Also export every frame for ParaView into this folder ([`crate::export`]).
    pub vtu: Option<PathBuf>,
}

/// What a run did.
#[derive(Clone, Debug)]
pub struct RunSummary {
    /// How it ended.
    pub outcome: Outcome,
    /// Steps taken.
    pub steps: u64,
    /// Simulated time reached (s).
    pub time: f64,
    /// The first time step (s), the smallest (s) and the time it was chosen at (s).
    pub time_steps: (f64, f64, f64),
    /// Points (= nodes).
    pub points: usize,
    /// Wall-clock time of the step loop (s).
    pub wall_seconds: f64,
    /// Final energies.
    pub energies: Energies,
    /// Largest energy balance error seen in the samples.
    pub max_balance_error: f64,
    /// Largest internal energy seen in the samples (J).
    pub peak_internal: f64,
    /// Bounding box of the deformed body at the end (m).
    pub extent: (Vec3, Vec3),
    /// Largest value at the end of each scalar history variable the materials have, and the point
    /// holding it.
    pub peaks: Vec<(String, f64, usize)>,
    /// Frames written.
    pub frames: usize,
    /// Size of the recording (bytes).
    pub bytes: u64,
    /// Where it is.
    pub path: PathBuf,
    /// RK points: the mean iterations per step of the two nodal-value solves.
    pub rk_iterations: Option<f64>,
    /// Coupled runs: triggers fired, and the fractions of points with R = 1 and with R > 0
    /// at the end.
    pub conversions: Option<(usize, f64, f64)>,
    /// Runs with re-basing: how often and at what cost.
    pub rebasing: Option<RebasingSummary>,
    /// Runs with fracture criteria: what broke, and the fragment table.
    pub fracture: Option<FractureSummary>,
    /// Every rigid projectile's tip position (m) and speed along its axis (m/s) at the end.
    pub projectiles: Vec<crate::bc::ProjectileMotion>,
    /// With `--vtu`: the `.pvd` collection and the frames exported.
    pub export: Option<(PathBuf, usize)>,
}

/// The re-basings of a run.
#[derive(Clone, Copy, Debug)]
pub struct RebasingSummary {
    /// The steps that re-based points.
    pub steps: usize,
    /// The point resets in all.
    pub resets: usize,
    /// The wall time they took (s).
    pub seconds: f64,
    /// The steps whose integration-constraint correction was relaxed to keep the rows within
    /// [`crate::rebase::STEEPEST_ROW`].
    pub relaxed: usize,
}

/// What broke in a run with fracture criteria.
#[derive(Clone, Debug)]
pub struct FractureSummary {
    /// Points failed or free.
    pub failed: usize,
    /// Points that are free debris (eroded, or left without a living element).
    pub eroded: usize,
    /// Elements dead.
    pub dead_elements: usize,
    /// Links cut by stretching or by the visibility criterion.
    pub cut_links: usize,
    /// The first point to fail or erode: time (s), point, its reference position (m).
    pub first: Option<(f64, usize, Vec3)>,
    /// The fragments at the end.
    pub fragments: Vec<crate::fracture::Fragment>,
    /// Mass of all fragments over the body's mass.
    pub mass_ratio: f64,
    /// The fragment table (CSV) beside the recording.
    pub table: PathBuf,
}

impl RunSummary {
    /// Node-cycles per second of the step loop.
    pub fn node_cycles_per_second(&self) -> f64 {
        self.steps as f64 * self.points as f64 / self.wall_seconds.max(1e-9)
    }
}

/// Why a run could not start or finish writing.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scenario does not build.
    #[error(transparent)]
    Build(#[from] BuildError),
    /// The recording could not be written.
    #[error(transparent)]
    Record(#[from] record::RecordError),
    /// The recorder thread stopped abnormally.
    #[error("the recorder thread stopped abnormally; the recording may lack its footer (repair it with `rerun rrd optimize`)")]
    RecorderPanicked,
    /// The fragment table could not be written.
    #[error("cannot write the fragment table {}: {source}", path.display())]
    Table {
        /// The CSV file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The ParaView export could not be written.
    #[error(transparent)]
    Export(#[from] crate::export::ExportError),
    /// The export thread stopped abnormally.
    #[error("the ParaView export thread stopped abnormally; the files written so far stay")]
    ExporterPanicked,
    /// The thread pool could not be made.
    #[error("cannot start {threads} solver threads: {reason}")]
    Threads {
        /// Requested threads.
        threads: usize,
        /// Why not.
        reason: String,
    },
}

/// Runs a loaded scenario to its end (or Ctrl-C, or a failure), recording every frame: the
/// recorder thread, the solver in a worker thread, the progress bar on this one, then the
/// fragment table and the summary.
pub fn run_scenario(
    loaded: &Loaded,
    options: &RunOptions,
    stop: Arc<AtomicBool>,
) -> Result<RunSummary, RunError> {
    let pool = thread_pool(options.threads)?;
    let (model, state) = pool.install(|| loaded.build())?;
    let setup = frame::setup(loaded, &model, state.clock.dt, options.threads);
    let (tx, rx) = crossbeam::channel::bounded::<Message>(FRAME_QUEUE);
    let exporter = match &options.vtu {
        Some(dir) => Some(start_exporter(dir, loaded, &model)?),
        None => None,
    };
    let recorder = start_recorder(options, setup, rx)?;
    let schedule = Schedule::of(loaded);
    let progress = Arc::new(Progress::default());
    let (export_tx, exporter) = exporter.unzip();
    let worker = {
        let (progress, stop, tx) = (progress.clone(), stop.clone(), tx.clone());
        std::thread::spawn(move || {
            let sinks = FrameSinks {
                recorder: tx,
                export: export_tx,
            };
            let run =
                pool.install(|| record_steps(&model, state, &schedule, &stop, &progress, &sinks));
            (model, run)
        })
    };
    watch(&worker, &progress, schedule.end_time, options.progress);
    let (model, run) = worker.join().expect("the solver thread does not panic");
    let finish = vec![
        ("status".to_string(), outcome_text(&run.outcome)),
        ("steps".to_string(), run.state.clock.step.to_string()),
        (
            "simulated time (s)".to_string(),
            format!("{:.6e}", run.state.clock.time),
        ),
        (
            "wall time (s)".to_string(),
            format!("{:.3}", run.wall_seconds),
        ),
        (
            "energy balance error (max)".to_string(),
            format!("{:.3e}", run.max_balance_error),
        ),
    ];
    // The worker has ended, so this is the last message.
    let _ = tx.send(Message::Finish { metadata: finish });
    drop(tx);
    let stats = recorder.join().map_err(|_| RunError::RecorderPanicked)??;
    let fracture = match &run.state.fracture {
        Some(_) => Some(fracture_summary(&model, &run.state, options)?),
        None => None,
    };
    let export = match exporter {
        Some(handle) => {
            let exported = handle.join().map_err(|_| RunError::ExporterPanicked)??;
            Some((exported.collection(), exported.frames()))
        }
        None => None,
    };
    let mut summary = summary(&model, run, stats, fracture);
    summary.export = export;
    Ok(summary)
}

/// The export thread of a run: it writes every frame it receives until the channel closes,
/// and hands the exporter back (or its first error, after which it stops receiving, so that
/// the solver's next send fails and the run stops). The folder is made here, before any step.
fn start_exporter(
    dir: &std::path::Path,
    loaded: &Loaded,
    model: &Model,
) -> Result<ExportThread, RunError> {
    let mut exporter = Exporter::create(
        dir,
        &loaded.name,
        &model.mesh,
        &model.point_material,
        model.fracture.is_some(),
    )?;
    let (tx, rx) = crossbeam::channel::bounded::<Box<Frame>>(FRAME_QUEUE);
    let handle = std::thread::Builder::new()
        .name("kcview-export".to_owned())
        .spawn(move || {
            for frame in rx {
                exporter.write(&frame)?;
            }
            Ok(exporter)
        })
        .map_err(|source| crate::export::ExportError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    Ok((tx, handle))
}

/// The export thread's frame channel and its handle.
type ExportThread = (
    crossbeam::channel::Sender<Box<Frame>>,
    std::thread::JoinHandle<Result<Exporter, crate::export::ExportError>>,
);

/// Where the frames of a recorded run go: the recorder, and the ParaView export if asked for.
struct FrameSinks {
    recorder: crossbeam::channel::Sender<Message>,
    export: Option<crossbeam::channel::Sender<Box<Frame>>>,
}

/// The recorder thread of a run: file only, or file and live viewer (the file only, with a
/// warning, when no viewer listens).
fn start_recorder(
    options: &RunOptions,
    setup: record::Setup,
    rx: crossbeam::channel::Receiver<Message>,
) -> Result<std::thread::JoinHandle<Result<record::RecordStats, record::RecordError>>, RunError> {
    let file = Sink::File(options.output.clone());
    if !options.live {
        return Ok(record::spawn(file, setup, rx)?);
    }
    let live = Sink::FileAndLive(options.output.clone());
    match record::spawn(live, setup.clone(), rx.clone()) {
        Err(record::RecordError::NoViewer { .. }) => {
            eprintln!(
                "warning: --live: no Rerun viewer is listening on this machine (start one with `rerun`); writing the file only"
            );
            Ok(record::spawn(file, setup, rx)?)
        }
        other => Ok(other?),
    }
}

/// What the worker thread hands back.
struct WorkerRun {
    state: State,
    outcome: Outcome,
    max_balance_error: f64,
    peak_internal: f64,
    wall_seconds: f64,
}

/// The step loop of a recorded run: samples and frames go to the recorder over `tx`; a closed
/// channel (the recorder stopped on an error, reported when it is joined) stops the run, since
/// computing on would write nothing.
fn record_steps(
    model: &Model,
    mut state: State,
    schedule: &Schedule,
    stop: &AtomicBool,
    progress: &Progress,
    sinks: &FrameSinks,
) -> WorkerRun {
    let start = Instant::now();
    let (mut max_balance_error, mut peak_internal) = (0.0, 0.0);
    let mut frames = Frames::new(model);
    let outcome = drive(
        model,
        &mut state,
        schedule,
        stop,
        Some(progress),
        |event| match event {
            Event::Sample(s, e, balance) => {
                max_balance_error = balance.max_error();
                peak_internal = balance.peak_internal();
                frames.sample(s, e, balance.last_error());
            }
            Event::Frame(s) => {
                let frame = Box::new(frames.frame(s));
                let exported = sinks
                    .export
                    .as_ref()
                    .is_none_or(|export| export.send(frame.clone()).is_ok());
                if !exported || sinks.recorder.send(Message::Frame(frame)).is_err() {
                    stop.store(true, Ordering::Relaxed);
                }
            }
        },
    );
    WorkerRun {
        state,
        outcome,
        max_balance_error,
        peak_internal,
        wall_seconds: start.elapsed().as_secs_f64(),
    }
}

/// Shows the worker's progress (with `bar`) until it has finished.
fn watch<T>(worker: &std::thread::JoinHandle<T>, progress: &Progress, end_time: f64, bar: bool) {
    let bar = bar.then(progress_bar);
    let started = Instant::now();
    while !worker.is_finished() {
        std::thread::sleep(Duration::from_millis(100));
        if let Some(bar) = &bar {
            let step = progress.step.load(Ordering::Relaxed);
            let time = f64::from_bits(progress.time.load(Ordering::Relaxed));
            let rate = step as f64 / started.elapsed().as_secs_f64().max(1e-9);
            bar.set_position((time / end_time * PROGRESS_TICKS as f64) as u64);
            bar.set_message(format!(
                "t = {time:.4e} of {end_time:.4e} s | step {step} | {rate:.0} steps/s"
            ));
        }
    }
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
}

/// What broke in a run with fracture criteria; writes the fragment table beside the recording.
fn fracture_summary(
    model: &Model,
    state: &State,
    options: &RunOptions,
) -> Result<FractureSummary, RunError> {
    let links = state
        .fracture
        .as_ref()
        .expect("a run with fracture criteria");
    let fragments = state.fragments(model);
    let table = options.output.with_extension("fragments.csv");
    std::fs::write(&table, crate::fracture::csv(&fragments)).map_err(|source| RunError::Table {
        path: table.clone(),
        source,
    })?;
    let body: f64 = model.mass.iter().sum();
    let count = |flags: &[bool]| flags.iter().filter(|&&f| f).count();
    Ok(FractureSummary {
        failed: (0..links.failed.len())
            .filter(|&i| links.failed[i] || links.eroded[i])
            .count(),
        eroded: count(&links.eroded),
        dead_elements: links.alive.len() - count(&links.alive),
        cut_links: links.cut_count(),
        first: links
            .events
            .first()
            .map(|b| (b.time, b.point, model.mesh.nodes[b.point])),
        mass_ratio: fragments.list.iter().map(|f| f.mass).sum::<f64>() / body,
        fragments: fragments.list,
        table,
    })
}

/// The summary of a finished run.
fn summary(
    model: &Model,
    run: WorkerRun,
    stats: record::RecordStats,
    fracture: Option<FractureSummary>,
) -> RunSummary {
    let state = &run.state;
    let steps = state.clock.step;
    RunSummary {
        fracture,
        projectiles: state.contact.projectiles.clone(),
        steps,
        time: state.clock.time,
        time_steps: (
            state.clock.dt_first,
            state.clock.dt_smallest.0,
            state.clock.dt_smallest.1,
        ),
        points: model.points(),
        wall_seconds: run.wall_seconds,
        energies: state.energies(model),
        max_balance_error: run.max_balance_error,
        peak_internal: run.peak_internal,
        extent: crate::mesh::bounding_box(&state.motion.x),
        peaks: peaks(model, state),
        frames: stats.frames,
        bytes: stats.bytes,
        path: stats.path,
        rk_iterations: state
            .approximation
            .coefficients
            .as_ref()
            .map(|c| c.total_iterations as f64 / steps.max(1) as f64),
        conversions: model
            .rk
            .as_ref()
            .filter(|rk| !rk.triggers.is_empty())
            .map(|_| {
                let n = state.conversion.coupling.len().max(1) as f64;
                let count = |p: fn(f64) -> bool| {
                    state.conversion.coupling.iter().filter(|&&r| p(r)).count() as f64 / n
                };
                (
                    state.conversion.events.len(),
                    count(|r| r == 1.0),
                    count(|r| r > 0.0),
                )
            }),
        export: None,
        rebasing: model
            .rk
            .as_ref()
            .filter(|rk| rk.rebase_strain.is_some())
            .map(|_| {
                let r = &state.conversion.rebasings;
                RebasingSummary {
                    steps: r.len(),
                    resets: r.iter().map(|r| r.points).sum(),
                    seconds: r.iter().map(|r| r.seconds).sum(),
                    relaxed: r.iter().filter(|r| r.relaxation > 0.0).count(),
                }
            }),
        outcome: run.outcome,
    }
}

fn peaks(model: &Model, state: &State) -> Vec<(String, f64, usize)> {
    let mut names: Vec<&str> = Vec::new();
    for m in &model.materials {
        for v in m.scalar_variables() {
            if !names.contains(v) {
                names.push(v);
            }
        }
    }
    names
        .into_iter()
        .filter_map(|name| {
            (0..model.points())
                .filter_map(|i| state.variable(model, i, name).map(|v| (v, i)))
                .max_by(|a, b| a.0.total_cmp(&b.0))
                .map(|(v, i)| (name.to_string(), v, i))
        })
        .collect()
}

/// A pool of `threads` solver threads.
fn thread_pool(threads: usize) -> Result<rayon::ThreadPool, RunError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| RunError::Threads {
            threads,
            reason: e.to_string(),
        })
}

/// A run made without a recording ([`run_unrecorded`]).
pub struct Unrecorded {
    /// The model.
    pub model: Model,
    /// The state at the end.
    pub state: State,
    /// How it ended.
    pub outcome: Outcome,
    /// Largest energy balance error seen in the samples.
    pub max_balance_error: f64,
    /// Largest internal energy seen in the samples (J).
    pub peak_internal: f64,
    /// Wall-clock time of the model build and the step loop (s).
    pub wall_seconds: f64,
}

/// Builds and runs `loaded` on `threads` solver threads without a recording, calling
/// `on_sample` with the model, the state and its energies at every history sample, as a study
/// does. When `on_sample` returns false the run stops there, with the outcome
/// [`Outcome::Interrupted`].
pub fn run_unrecorded(
    loaded: &Loaded,
    threads: usize,
    mut on_sample: impl FnMut(&Model, &State, &Energies) -> bool + Send,
) -> Result<Unrecorded, RunError> {
    let pool = thread_pool(threads)?;
    let schedule = Schedule {
        frame_interval: loaded.scenario.end_time,
        ..Schedule::of(loaded)
    };
    let start = Instant::now();
    let (model, mut state) = pool.install(|| loaded.build())?;
    let (mut max_balance_error, mut peak_internal) = (0.0, 0.0);
    let stop = AtomicBool::new(false);
    let outcome = pool.install(|| {
        drive(&model, &mut state, &schedule, &stop, None, |event| {
            if let Event::Sample(s, e, balance) = event {
                max_balance_error = balance.max_error();
                peak_internal = balance.peak_internal();
                if !on_sample(&model, s, e) {
                    stop.store(true, Ordering::Relaxed);
                }
            }
        })
    });
    Ok(Unrecorded {
        wall_seconds: start.elapsed().as_secs_f64(),
        model,
        state,
        outcome,
        max_balance_error,
        peak_internal,
    })
}

/// Text for an outcome.
pub fn outcome_text(outcome: &Outcome) -> String {
    match outcome {
        Outcome::Completed => "completed".into(),
        Outcome::Interrupted => "interrupted (Ctrl-C)".into(),
        Outcome::Failed(f) => format!("numerical failure: {f}"),
    }
}

/// Resolution of the progress bar.
const PROGRESS_TICKS: u64 = 10_000;

fn progress_bar() -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(PROGRESS_TICKS);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:30.cyan/blue} {percent:>3}% | {msg} | ETA {eta}",
        )
        .expect("the template is valid"),
    );
    bar
}

impl std::fmt::Display for RunSummary {
    /// The end-of-run summary a user reads.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = self;
        let e = &s.energies;
        writeln!(f, "\n{}", outcome_text(&s.outcome))?;
        writeln!(f,
            "  steps {}   simulated {:.4e} s   wall {:.2} s   {:.3e} node-cycles/s ({:.3} µs per node-cycle)",
            s.steps,
            s.time,
            s.wall_seconds,
            s.node_cycles_per_second(),
            1e6 / s.node_cycles_per_second().max(1e-30)
        )?;
        let (first, smallest, at) = s.time_steps;
        writeln!(
            f,
            "  time step: first {first:.3e} s, smallest {smallest:.3e} s ({:.3} of the first) at t = {at:.4e} s",
            smallest / first
        )?;
        writeln!(f,
            "  energy (J): kinetic {:.4}  internal {:.4}  stabilization {:.4}  viscous {:.4}  contact {:.4}  external work {:.4}",
            e.kinetic, e.internal, e.stabilization, e.viscous, e.contact, e.external_work
        )?;
        writeln!(
            f,
            "  energy balance error: {:.3e} at most (defect {:.3e} J at the end)",
            s.max_balance_error,
            e.defect()
        )?;
        if let Some(share) = e.stabilization_share(s.peak_internal) {
            write!(
                f,
                "  stabilization work: {:.1} % of the peak internal energy",
                100.0 * share
            )?;
            if share > crate::solver::STABILIZATION_RULE_OF_THUMB {
                write!(
                    f,
                    " (above the {:.0} % rule of thumb for hourglass energy: much of the work goes through the stabilization, not the material law)",
                    100.0 * crate::solver::STABILIZATION_RULE_OF_THUMB
                )?;
            }
            writeln!(f)?;
        }
        let (lo, hi) = s.extent;
        writeln!(
            f,
            "  deformed extent (mm): x [{:.3}, {:.3}]  y [{:.3}, {:.3}]  z [{:.3}, {:.3}]",
            lo.x * 1e3,
            hi.x * 1e3,
            lo.y * 1e3,
            hi.y * 1e3,
            lo.z * 1e3,
            hi.z * 1e3
        )?;
        if let Some((fired, full, partial)) = s.conversions {
            writeln!(f,
                "  FE → RK conversion: {fired} triggers fired; {:.1} % of the points RK (R = 1), {:.1} % with R > 0",
                100.0 * full,
                100.0 * partial
            )?;
        }
        if let Some(r) = s.rebasing {
            write!(
                f,
                "  re-basing: {} steps, {} point resets",
                r.steps, r.resets
            )?;
            if r.resets > 0 {
                write!(
                    f,
                    ", {:.1} µs per point rebuilt, {:.1} % of the wall time",
                    1e6 * r.seconds / r.resets as f64,
                    100.0 * r.seconds / s.wall_seconds.max(f64::MIN_POSITIVE)
                )?;
            }
            if r.relaxed > 0 {
                write!(f, "; {} with the constraint relaxed", r.relaxed)?;
            }
            writeln!(f)?;
        }
        if let Some(fracture) = &s.fracture {
            let largest = fracture
                .fragments
                .iter()
                .map(|g| g.points)
                .max()
                .unwrap_or(0);
            writeln!(f,
                "  fracture: {} points failed or free, {} free debris, {} elements dead, {} links cut",
                fracture.failed, fracture.eroded, fracture.dead_elements, fracture.cut_links
            )?;
            if let Some((time, point, x)) = fracture.first {
                writeln!(f,
                    "  first to fail: point {point} at {time:.4e} s, at ({:.1}, {:.1}, {:.1}) mm in the reference configuration",
                    x.x * 1e3,
                    x.y * 1e3,
                    x.z * 1e3
                )?;
            }
            writeln!(f,
                "  fragments: {} (largest {} points; single-point debris {}); their mass is {:.12} of the body's\n  fragment table: {}",
                fracture.fragments.len(),
                largest,
                fracture.fragments.iter().filter(|g| g.points == 1).count(),
                fracture.mass_ratio,
                fracture.table.display()
            )?;
        }
        for (k, crate::bc::ProjectileMotion { tip, speed }) in s.projectiles.iter().enumerate() {
            writeln!(f,
                "  projectile {k}: speed {speed:.1} m/s along its axis, tip at ({:.1}, {:.1}, {:.1}) mm",
                tip.x * 1e3,
                tip.y * 1e3,
                tip.z * 1e3
            )?;
        }
        if let Some(iterations) = s.rk_iterations {
            writeln!(
                f,
                "  RK nodal-value solves: {iterations:.1} iterations per step"
            )?;
        }
        for (name, value, point) in &s.peaks {
            writeln!(f, "  largest {name} at the end: {value:.4} (point {point})")?;
        }
        if let Some((collection, frames)) = &s.export {
            writeln!(
                f,
                "  ParaView: {} ({frames} frames; open it with `paraview {}`)",
                collection.display(),
                collection.display()
            )?;
        }
        writeln!(
            f,
            "  recording: {} ({} frames, {:.1} MiB)\n  view it:   rerun {}",
            s.path.display(),
            s.frames,
            s.bytes as f64 / (1024.0 * 1024.0),
            s.path.display()
        )?;
        Ok(())
    }
}

/// One benchmark measurement: the step loop of a scenario, without recording.
#[derive(Clone, Debug)]
pub struct BenchResult {
    /// Solver threads.
    pub threads: usize,
    /// µs per node-cycle of each repetition.
    pub samples: Vec<f64>,
    /// Steps of one run.
    pub steps: u64,
    /// Points of the model.
    pub points: usize,
    /// Seconds to build the model and the initial state (stencils, RK map) of each repetition.
    pub build_seconds: Vec<f64>,
    /// Memory of the model's and the state's arrays per node at the end of the run, after its
    /// conversions and resets (bytes).
    pub bytes_per_node: f64,
}

impl BenchResult {
    /// The median of the samples (µs per node-cycle).
    pub fn median(&self) -> f64 {
        median(&self.samples)
    }

    /// The median build time (s).
    pub fn median_build(&self) -> f64 {
        median(&self.build_seconds)
    }
}

/// The median of a non-empty sample.
fn median(samples: &[f64]) -> f64 {
    let mut s = samples.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// Times the step loop of `loaded` `repeat` times on each thread count (model building and
/// output excluded), and the model building on its own.
pub fn bench(
    loaded: &Loaded,
    threads: &[usize],
    repeat: usize,
) -> Result<Vec<BenchResult>, RunError> {
    let schedule = Schedule {
        frame_interval: loaded.scenario.end_time,
        ..Schedule::of(loaded)
    };
    let stop = AtomicBool::new(false);
    let mut results = Vec::new();
    for &t in threads {
        let pool = thread_pool(t)?;
        let mut result = BenchResult {
            threads: t,
            samples: Vec::new(),
            steps: 0,
            points: 0,
            build_seconds: Vec::new(),
            bytes_per_node: 0.0,
        };
        for _ in 0..repeat {
            let start = Instant::now();
            let (model, mut state) = pool.install(|| loaded.build())?;
            result.build_seconds.push(start.elapsed().as_secs_f64());
            let start = Instant::now();
            pool.install(|| drive(&model, &mut state, &schedule, &stop, None, |_| {}));
            let seconds = start.elapsed().as_secs_f64();
            result.bytes_per_node = (model.bytes() + state.bytes()) as f64 / model.points() as f64;
            result.steps = state.clock.step;
            result.points = model.points();
            result
                .samples
                .push(seconds * 1e6 / (state.clock.step as f64 * model.points() as f64));
        }
        results.push(result);
    }
    Ok(results)
}
