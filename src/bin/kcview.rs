//! The `kcview` command line.
//!
//! ```text
//! kcview scenario taylor-bar                    # writes taylor-bar.rrd
//! kcview scenario my.toml -o out.rrd --threads 2 --set solver.stabilization=0.5
//! kcview list
//! kcview material bcj-4340-tension               # writes bcj-4340-tension.csv and .png
//! kcview check my.toml
//! kcview bench taylor-bar --threads 1,2 --repeat 3
//! kcview study accuracy                          # writes taylor-accuracy.csv and .png
//! kcview study cylinder                          # writes concrete-cylinder.csv and .png
//! kcview study kalthoff                          # kalthoff-winkler.rrd and the crack angle
//! kcview study slab                              # writes slab-perforation.csv and .png
//! kcview study stability                         # writes slab-stability.csv and .png
//! kcview study fracture                          # writes w14-fracture.csv and .png
//! ```
//!
//! Exit codes: 0 when the run completed, 2 for bad input or output that cannot be written
//! ([`CliError`]), 3 for a numerical failure, 130 when interrupted (Ctrl-C).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use clap::{Parser, Subcommand};
use kcview::chart::ChartError;
use kcview::material_point;
use kcview::record::RecordError;
use kcview::run::{self, Outcome, RunError, RunOptions};
use kcview::scenario::{self, Method, ScenarioError};
use kcview::study::{self, StudyError};

#[derive(Parser)]
#[command(
    name = "kcview",
    version,
    about = "Explicit FE/RKPM dynamics for high-rate fracture, recorded to Rerun (.rrd)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Changes to a scenario from the command line, validated like the file.
#[derive(clap::Args)]
struct Overrides {
    /// Override any scenario field, e.g. `--set mesh.axial_divisions=40` or
    /// `--set material.0.density=8900`. Repeatable.
    #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
    set: Vec<String>,
    /// Remove a scenario field or section, e.g. `--unset fracture` (no failure, no erosion) or
    /// `--unset trigger` (no conversion). Repeatable; applied after the `--set`s.
    #[arg(long = "unset", value_name = "KEY.PATH")]
    unset: Vec<String>,
}

impl Overrides {
    /// The overrides in the form [`scenario::load`] takes.
    fn list(&self) -> Vec<String> {
        let unset = self.unset.iter().map(|k| format!("{}{k}", scenario::UNSET));
        self.set.iter().cloned().chain(unset).collect()
    }
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario (a built-in name or a TOML file) and write a Rerun recording.
    Scenario {
        /// Built-in scenario name (see `kcview list`) or path to a scenario file.
        name: String,
        /// Output recording (default: NAME.rrd in the current folder).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Solver threads (default: all cores). Results are identical for any count.
        #[arg(long)]
        threads: Option<usize>,
        /// Override the scenario's method.
        #[arg(long, value_enum)]
        method: Option<Method>,
        #[command(flatten)]
        overrides: Overrides,
        /// Also stream the run to a Rerun viewer already running on this machine (start one
        /// with `rerun`); the file is written as well.
        #[arg(long)]
        live: bool,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Also write every frame for ParaView into this folder: one `.vtu` per frame, a
        /// `.pvd` time series and, with fracture, the fragments of every frame as CSV.
        #[arg(long, value_name = "DIR")]
        vtu: Option<PathBuf>,
    },
    /// Run one material point through a prescribed path (a built-in case or a TOML file)
    /// and write a CSV of the response and a PNG chart beside it.
    Material {
        /// Built-in case name (see `kcview list`) or path to a material-point file.
        name: String,
        /// Output CSV (default: NAME.csv in the current folder); the chart is the same
        /// path with the extension .png.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Override any field, e.g. `--set path.strain_rate=570` or
        /// `--set material.c3=5e8`; validated like the file. Repeatable.
        #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
        overrides: Vec<String>,
    },
    /// List the built-in scenarios and material-point cases.
    List,
    /// Time the step loop (no recording): median µs per node-cycle over repeated runs.
    Bench {
        /// Built-in scenario name or path to a scenario file.
        #[arg(default_value = "taylor-bar")]
        name: String,
        /// Thread counts to measure.
        #[arg(long, value_delimiter = ',', default_value = "1,2")]
        threads: Vec<usize>,
        /// Runs per thread count.
        #[arg(long, default_value_t = 3)]
        repeat: usize,
        /// Methods to compare (default: the scenario's).
        #[arg(long, value_delimiter = ',')]
        methods: Vec<Method>,
        #[command(flatten)]
        overrides: Overrides,
    },
    /// Run a study: a series of runs written as a CSV table and a PNG chart beside it.
    Study {
        #[command(subcommand)]
        study: Study,
    },
    /// Validate a scenario file (or built-in name) without running it.
    Check {
        /// Built-in scenario name or path to a scenario file.
        name: String,
        #[command(flatten)]
        overrides: Overrides,
    },
}

#[derive(Subcommand)]
enum Study {
    /// Speed against accuracy: the Taylor bar in each method at several resolutions; wall
    /// time and the errors in final length and footprint radius against the published values.
    Accuracy {
        /// Resolutions: n elements across the radius and 10 n along the axis.
        #[arg(long, value_delimiter = ',', default_value = "4,6,8,10")]
        resolutions: Vec<usize>,
        /// Methods to compare.
        #[arg(long, value_delimiter = ',', default_value = "fe,rk,coupled")]
        methods: Vec<Method>,
        /// Solver threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Output CSV; the chart is the same path with the extension .png.
        #[arg(short, long, default_value = "taylor-accuracy.csv")]
        output: PathBuf,
        #[command(flatten)]
        overrides: Overrides,
    },
    /// Kalthoff–Winkler: run the scene to a recording (default kalthoff-winkler.rrd), read the
    /// crack's initial angle to the notch axis back from it, and draw the crack beside it
    /// (.png).
    Kalthoff {
        /// Output recording.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Solver threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        #[command(flatten)]
        overrides: Overrides,
    },
    /// Slab perforation: residual against striking velocity of the rigid ogive through the
    /// concrete slab, and the ballistic limit bracketed and narrowed by bisection.
    Slab {
        /// Striking velocities (m/s; default the experiment's, 301, 360, 381, 434, 606, 749, 1058).
        #[arg(long, value_delimiter = ',')]
        velocities: Vec<f64>,
        /// Runs of bisection that narrow the bracket of the ballistic limit after the sweep.
        #[arg(long, default_value_t = 3)]
        limit_runs: usize,
        /// Solver threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Output CSV; the chart is the same path with the extension .png.
        #[arg(short, long, default_value = "slab-perforation.csv")]
        output: PathBuf,
        #[command(flatten)]
        overrides: Overrides,
    },
    /// Where each method completes or fails: the slab perforation at several striking
    /// velocities in four treatments (fe without fracture, fe with failure and erosion, rk,
    /// coupled); outcome, failure cause and time, wall time, mass kept, energy balance and
    /// residual velocity of every run.
    Stability {
        /// Striking velocities (m/s; default five of the experiment's shots, 301, 381, 606,
        /// 749, 1058).
        #[arg(long, value_delimiter = ',')]
        velocities: Vec<f64>,
        /// Treatments to compare (also `coupled-rebased`: coupled with `solver.rebase`).
        #[arg(
            long,
            value_enum,
            value_delimiter = ',',
            default_value = "fe-plain,fe-erosion,rk,coupled"
        )]
        treatments: Vec<study::Treatment>,
        /// Solver threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Output CSV; the chart is the same path with the extension .png.
        #[arg(short, long, default_value = "slab-stability.csv")]
        output: PathBuf,
        #[command(flatten)]
        overrides: Overrides,
    },
    /// Coupled against RK on a scene with fracture: the W14 column under blast in each
    /// method, recorded (NAME-METHOD.rrd beside the CSV); wall time, fragments, debris mass,
    /// and a picture of each final state (.png).
    Fracture {
        /// Methods to compare.
        #[arg(long, value_delimiter = ',', default_value = "coupled,rk")]
        methods: Vec<Method>,
        /// Solver threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Output CSV; the picture is the same path with the extension .png.
        #[arg(short, long, default_value = "w14-fracture.csv")]
        output: PathBuf,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        #[command(flatten)]
        overrides: Overrides,
    },
    /// The concrete-cylinder charts of Wu et al. (2013): engineering stress–strain of four
    /// discretizations, (a) each with its own b1, (b) all with b1 = 0.62, (c) all with b1 = 1.6
    /// and the crack band.
    Cylinder {
        /// Solver threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Output CSV; the chart is the same path with the extension .png.
        #[arg(short, long, default_value = "concrete-cylinder.csv")]
        output: PathBuf,
        #[command(flatten)]
        overrides: Overrides,
    },
}

fn main() -> ExitCode {
    match run_command(Cli::parse().command) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

/// Why a command could not do its work: bad input, or output that cannot be written (exit 2).
#[derive(Debug, thiserror::Error)]
enum CliError {
    /// A command-line argument out of range.
    #[error("{0}")]
    Argument(String),
    /// A scenario or material-point file that does not load.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A run that could not start or finish writing.
    #[error(transparent)]
    Run(#[from] RunError),
    /// A study that could not be made.
    #[error(transparent)]
    Study(#[from] StudyError),
    /// A recording that could not be read back.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// A chart that could not be drawn.
    #[error(transparent)]
    Chart(#[from] ChartError),
    /// A file that could not be written.
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// An argument error.
fn argument(message: impl Into<String>) -> CliError {
    CliError::Argument(message.into())
}

/// Runs a command; the exit code of how its run ended.
fn run_command(command: Command) -> Result<ExitCode, CliError> {
    match command {
        Command::List => {
            list();
            Ok(ExitCode::SUCCESS)
        }
        Command::Material {
            name,
            output,
            overrides,
        } => material(&name, output, &overrides),
        Command::Bench {
            name,
            threads,
            repeat,
            methods,
            overrides,
        } => bench(&name, &threads, repeat, &methods, &overrides.list()),
        Command::Study { study } => match study {
            Study::Accuracy {
                resolutions,
                methods,
                threads,
                output,
                overrides,
            } => accuracy(&resolutions, &methods, threads, &output, &overrides.list()),
            Study::Cylinder {
                threads,
                output,
                overrides,
            } => cylinder(threads, &output, &overrides.list()),
            Study::Kalthoff {
                output,
                threads,
                quiet,
                overrides,
            } => kalthoff(output, threads, quiet, &overrides.list()),
            Study::Slab {
                velocities,
                limit_runs,
                threads,
                output,
                overrides,
            } => slab(&velocities, limit_runs, threads, &output, &overrides.list()),
            Study::Stability {
                velocities,
                treatments,
                threads,
                output,
                overrides,
            } => stability(
                &velocities,
                &treatments,
                threads,
                &output,
                &overrides.list(),
            ),
            Study::Fracture {
                methods,
                threads,
                output,
                quiet,
                overrides,
            } => fracture(&methods, threads, &output, quiet, &overrides.list()),
        },
        Command::Check { name, overrides } => check(&name, &overrides.list()),
        Command::Scenario {
            name,
            output,
            threads,
            method,
            overrides,
            live,
            quiet,
            vtu,
        } => {
            let mut overrides = overrides.list();
            if let Some(m) = method {
                overrides.push(format!("method=\"{}\"", m.name()));
            }
            let loaded = scenario::load(&name, &overrides)?;
            warn(&loaded);
            let summary = record_run(&loaded, output, threads, live, quiet, vtu)?;
            Ok(exit_code(&summary.outcome))
        }
    }
}

/// Prints what loading the scenario noticed and went past, on stderr.
fn warn(loaded: &scenario::Loaded) {
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
}

/// `kcview list`: the built-in scenarios and material-point cases with their descriptions.
fn list() {
    let width = scenario::BUILT_IN
        .iter()
        .chain(material_point::BUILT_IN)
        .map(|(name, _)| name.len())
        .max()
        .unwrap_or(0);
    for (name, text) in scenario::BUILT_IN {
        let description = scenario::parse(text, name, name, &[])
            .map(|l| l.scenario.description)
            .unwrap_or_else(|e| format!("(invalid: {e})"));
        println!("{name:<width$} {description}");
    }
    println!("\nmaterial-point cases (kcview material NAME):");
    for (name, text) in material_point::BUILT_IN {
        let description = material_point::parse(text, name, name, &[])
            .map(|c| c.file.description)
            .unwrap_or_else(|e| format!("(invalid: {e})"));
        println!("{name:<width$} {description}");
    }
}

/// `kcview check`: loads and builds the scenario, and says what it holds.
fn check(name: &str, overrides: &[String]) -> Result<ExitCode, CliError> {
    let loaded = scenario::load(name, overrides)?;
    warn(&loaded);
    let (model, state) = loaded.build().map_err(RunError::from)?;
    println!(
        "{}: valid ({} points, {} elements, {} materials, first time step {:.3e} s, end time {:.3e} s)",
        loaded.source,
        model.points(),
        model.mesh.hexes.len(),
        model.materials.len(),
        state.clock.dt,
        loaded.scenario.end_time
    );
    Ok(ExitCode::SUCCESS)
}

/// `kcview bench`: the step loop of each method timed on each thread count.
fn bench(
    name: &str,
    threads: &[usize],
    repeat: usize,
    methods: &[Method],
    overrides: &[String],
) -> Result<ExitCode, CliError> {
    if threads.contains(&0) || repeat == 0 {
        return Err(argument("--threads and --repeat must be at least 1"));
    }
    let methods: Vec<Option<Method>> = if methods.is_empty() {
        vec![None]
    } else {
        methods.iter().copied().map(Some).collect()
    };
    let mut first: Option<Vec<run::BenchResult>> = None;
    for method in methods {
        let mut overrides = overrides.to_vec();
        if let Some(m) = method {
            overrides.push(format!("method=\"{}\"", m.name()));
        }
        let loaded = scenario::load(name, &overrides)?;
        let results = run::bench(&loaded, threads, repeat)?;
        println!(
            "{} ({}), method {}: step loop only, no recording",
            loaded.name,
            loaded.source,
            loaded.scenario.method.name()
        );
        for (k, r) in results.iter().enumerate() {
            let samples: Vec<String> = r.samples.iter().map(|s| format!("{s:.3}")).collect();
            let ratio = first
                .as_ref()
                .map(|f| format!("; {:.2}× the first method", r.median() / f[k].median()))
                .unwrap_or_default();
            println!(
                "  {} thread{}: median {:.3} µs per node-cycle ({} points × {} steps; runs: {}){ratio}",
                r.threads,
                if r.threads == 1 { " " } else { "s" },
                r.median(),
                r.points,
                r.steps,
                samples.join(", ")
            );
            println!(
                "    model build (stencils, RK map, initial state) {:.3} s median; {:.0} bytes per node in the model's and state's arrays at the end",
                r.median_build(),
                r.bytes_per_node
            );
        }
        first.get_or_insert(results);
    }
    Ok(ExitCode::SUCCESS)
}

/// Runs `loaded` to a recording (default NAME.rrd) with Ctrl-C handling and a progress bar,
/// and prints the summary.
fn record_run(
    loaded: &scenario::Loaded,
    output: Option<PathBuf>,
    threads: Option<usize>,
    live: bool,
    quiet: bool,
    vtu: Option<PathBuf>,
) -> Result<run::RunSummary, CliError> {
    let threads = solver_threads(threads)?;
    let output = output.unwrap_or_else(|| PathBuf::from(format!("{}.rrd", loaded.name)));
    let stop = ctrl_c_flag();
    let options = RunOptions {
        threads,
        output,
        live,
        progress: !quiet,
        vtu,
    };
    println!(
        "kcview: {} ({}), method {}, {}",
        loaded.name,
        loaded.source,
        loaded.scenario.method.name(),
        threads_text(threads)
    );
    let summary = run::run_scenario(loaded, &options, stop)?;
    print!("{summary}");
    Ok(summary)
}

/// The exit code of a run that ended this way.
fn exit_code(outcome: &Outcome) -> ExitCode {
    match outcome {
        Outcome::Completed => ExitCode::SUCCESS,
        Outcome::Interrupted => ExitCode::from(130),
        Outcome::Failed(_) => ExitCode::from(3),
    }
}

/// The flag Ctrl-C sets, with its handler installed on the first call: the run in progress
/// stops after its step and closes its recording, and a study's later runs stop at once. A
/// second Ctrl-C exits.
fn ctrl_c_flag() -> Arc<AtomicBool> {
    static STOP: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
    STOP.get_or_init(|| {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let handler = ctrlc::set_handler(move || {
            if flag.swap(true, Ordering::Relaxed) {
                eprintln!("\nsecond Ctrl-C: exiting without finishing the recording");
                std::process::exit(130);
            }
            eprintln!("\nCtrl-C: stopping after this step and closing the recording…");
        });
        if let Err(e) = handler {
            eprintln!("warning: Ctrl-C will not stop the run cleanly: {e}");
        }
        stop
    })
    .clone()
}

/// `kcview study kalthoff`: the recorded Kalthoff–Winkler run, then the crack's initial angle
/// read back from the recording and its picture.
fn kalthoff(
    output: Option<PathBuf>,
    threads: Option<usize>,
    quiet: bool,
    overrides: &[String],
) -> Result<ExitCode, CliError> {
    let loaded = scenario::load("kalthoff-winkler", overrides)?;
    let tip = study::notch_tip(&loaded).ok_or_else(|| {
        argument(
            "kalthoff-winkler: the mesh has no cutout, so there is no notch tip to measure from",
        )
    })?;
    let summary = record_run(&loaded, output, threads, false, quiet, None)?;
    let read = kcview::record::read_rrd(&summary.path)?;
    let report = study::CrackReport {
        angle: study::crack_angle(&read, tip),
        tip,
    };
    println!("  {report}");
    let png = summary.path.with_extension("png");
    study::crack_chart(&read, tip, &png)?;
    println!("  crack picture: {}", png.display());
    Ok(exit_code(&summary.outcome))
}

/// The `--velocities` of a slab study, sorted and without repeats, or `default` when none are
/// given; a velocity that is not above 0 m/s is refused.
fn striking_velocities(given: &[f64], default: &[f64]) -> Result<Vec<f64>, CliError> {
    if given.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        return Err(argument(
            "--velocities: give striking velocities above 0 m/s",
        ));
    }
    let mut velocities = if given.is_empty() {
        default.to_vec()
    } else {
        given.to_vec()
    };
    velocities.sort_by(f64::total_cmp);
    velocities.dedup();
    Ok(velocities)
}

/// `kcview study slab`: the sweep over striking velocities, its table and chart, and the
/// ballistic limit.
fn slab(
    velocities: &[f64],
    limit_runs: usize,
    threads: Option<usize>,
    csv: &Path,
    overrides: &[String],
) -> Result<ExitCode, CliError> {
    let (png, threads) = chart_and_threads(csv, threads)?;
    let shots: Vec<f64> = study::HANCHAK_SHOTS.iter().map(|s| s.striking).collect();
    let velocities = striking_velocities(velocities, &shots)?;
    println!(
        "kcview study slab: {}, {} striking velocities on {}",
        study::SLAB_SCENE,
        velocities.len(),
        threads_text(threads)
    );
    let bar = runs_bar(velocities.len() + limit_runs);
    let stop = ctrl_c_flag();
    let swept = study::slab_sweep(&velocities, limit_runs, threads, overrides, &stop, |run| {
        bar.suspend(|| println!("  {run}"));
        bar.inc(1);
    });
    let runs = swept.inspect_err(|_| bar.abandon())?;
    bar.finish_and_clear();
    let report = study::SlabReport::of(&runs);
    for line in report.to_string().lines() {
        println!("  {line}");
    }
    if let (lower, Some(upper)) = study::shots_bracket(&study::HANCHAK_SHOTS) {
        println!(
            "  against Hanchak et al. (1992), Table 2 (ballistic limit {lower:.0}–{upper:.0} m/s):"
        );
    }
    for compared in study::against_shots(&runs, &study::HANCHAK_SHOTS) {
        println!("    {compared}");
    }
    study::write(csv, &study::slab_csv(&runs))?;
    study::slab_chart(&png, &runs, report.fit, report.bracket)?;
    println!("  table: {}\n  chart: {}", csv.display(), png.display());
    Ok(ExitCode::SUCCESS)
}

/// `kcview study stability`: the slab in each treatment at each striking velocity, its table
/// and its chart.
fn stability(
    velocities: &[f64],
    treatments: &[study::Treatment],
    threads: Option<usize>,
    csv: &Path,
    overrides: &[String],
) -> Result<ExitCode, CliError> {
    let (png, threads) = chart_and_threads(csv, threads)?;
    let velocities = striking_velocities(velocities, &study::STABILITY_VELOCITIES)?;
    let mut treatments = treatments.to_vec();
    treatments.dedup();
    println!(
        "kcview study stability: {}, {} striking velocities × {} treatments on {} (each run capped by the time-step collapse limit and the slab run's time cap)",
        study::SLAB_SCENE,
        velocities.len(),
        treatments.len(),
        threads_text(threads)
    );
    let bar = runs_bar(velocities.len() * treatments.len());
    let stop = ctrl_c_flag();
    let swept =
        study::stability_sweep(&velocities, &treatments, threads, overrides, &stop, |run| {
            bar.suspend(|| println!("  {run}"));
            bar.inc(1);
        });
    let runs = swept.inspect_err(|_| bar.abandon())?;
    bar.finish_and_clear();
    study::write(csv, &study::stability_csv(&runs))?;
    study::stability_chart(&png, &runs, &treatments)?;
    println!("  table: {}\n  chart: {}", csv.display(), png.display());
    Ok(ExitCode::SUCCESS)
}

/// `kcview study fracture`: the fracture scene recorded in each method, its table and the
/// picture of the final states.
fn fracture(
    methods: &[Method],
    threads: Option<usize>,
    csv: &Path,
    quiet: bool,
    overrides: &[String],
) -> Result<ExitCode, CliError> {
    let png = chart_beside(csv)?;
    if methods.is_empty() {
        return Err(argument("--methods: give at least one"));
    }
    let loads = methods
        .iter()
        .map(|&method| Ok((method, study::fracture_load(method, overrides)?)))
        .collect::<Result<Vec<_>, CliError>>()?;
    let mut runs = Vec::new();
    let mut reads = Vec::new();
    let mut last = ExitCode::SUCCESS;
    for (method, loaded) in &loads {
        let rrd = csv.with_file_name(format!("{}-{}.rrd", loaded.name, method.name()));
        let summary = record_run(loaded, Some(rrd), threads, false, quiet, None)?;
        let run = study::FractureRun::of(*method, &summary).ok_or_else(|| {
            argument(format!(
                "{}: the scene has no fracture criteria (an override removed them?)",
                loaded.source
            ))
        })?;
        println!("  {run}");
        let read = kcview::record::read_rrd(&summary.path)?;
        reads.push((format!("{} ({})", loaded.name, method.name()), read));
        runs.push(run);
        match summary.outcome {
            Outcome::Completed => {}
            Outcome::Interrupted => {
                last = exit_code(&summary.outcome);
                break;
            }
            Outcome::Failed(_) => last = exit_code(&summary.outcome),
        }
    }
    study::write(csv, &study::fracture_csv(&runs))?;
    let panels: Vec<(String, &kcview::record::ReadBack)> =
        reads.iter().map(|(t, r)| (t.clone(), r)).collect();
    study::fragments_chart(&png, &panels)?;
    println!("  table: {}\n  picture: {}", csv.display(), png.display());
    Ok(last)
}

/// `kcview material`: run the case, write the CSV and the chart, print a summary.
fn material(
    name: &str,
    output: Option<PathBuf>,
    overrides: &[String],
) -> Result<ExitCode, CliError> {
    let case = material_point::load(name, overrides)?;
    let csv = output.unwrap_or_else(|| PathBuf::from(format!("{}.csv", case.name)));
    let png = chart_beside(&csv)?;
    println!(
        "kcview material: {} ({}), {} steps",
        case.name, case.source, case.file.path.steps
    );
    let (rows, error) = material_point::run(&case);
    material_point::write_csv(&csv, &case, &rows).map_err(|source| CliError::Write {
        path: csv.clone(),
        source,
    })?;
    material_point::write_chart(&png, &case, &rows)?;
    print!("{}", material_point::summary(&case, &rows, error.as_ref()));
    println!(
        "  wrote {} ({} rows) and {}",
        csv.display(),
        rows.len(),
        png.display()
    );
    Ok(if error.is_some() {
        ExitCode::from(3)
    } else {
        ExitCode::SUCCESS
    })
}

/// `kcview study accuracy`: the Taylor bar per method and resolution, a line per run as it
/// ends, then the table and the chart.
fn accuracy(
    resolutions: &[usize],
    methods: &[Method],
    threads: Option<usize>,
    csv: &Path,
    overrides: &[String],
) -> Result<ExitCode, CliError> {
    let (png, threads) = chart_and_threads(csv, threads)?;
    if resolutions.is_empty() || methods.is_empty() {
        return Err(argument(
            "--resolutions and --methods: give at least one each",
        ));
    }
    if let Some(n) = resolutions.iter().find(|&&n| n < 2) {
        return Err(argument(format!(
            "--resolutions {n}: a study needs at least 2 elements across the radius"
        )));
    }
    let total = resolutions.len() * methods.len();
    println!(
        "kcview study accuracy: the Taylor bar, {total} runs on {} (published: length {} mm, footprint radius {} mm)",
        threads_text(threads),
        study::PUBLISHED_LENGTH * 1e3,
        study::PUBLISHED_RADIUS * 1e3
    );
    let bar = runs_bar(total);
    let mut runs = Vec::new();
    for &method in methods {
        for &n in resolutions {
            bar.set_message(format!("{} {n} × {}", method.name(), 10 * n));
            let run =
                study::taylor_run(method, n, threads, overrides).inspect_err(|_| bar.abandon())?;
            bar.suspend(|| println!("  {run}"));
            bar.inc(1);
            runs.push(run);
        }
    }
    bar.finish_and_clear();
    let (length, radius) = study::OPENRADIOSS_TAYLOR;
    println!(
        "  time to solution, at OpenRadioss's accuracy (length {:.2} mm, {:+.2} %; footprint {:.2} mm, {:+.2} %; 15.8 s on 2 threads):",
        length * 1e3,
        100.0 * (length / study::PUBLISHED_LENGTH - 1.0),
        radius * 1e3,
        100.0 * (radius / study::PUBLISHED_RADIUS - 1.0)
    );
    for (method, run) in study::time_to_solution(&runs) {
        match run {
            Some(r) => println!(
                "    {:<7} {:.1} s at {} × {} ({} points)",
                method.name(),
                r.seconds,
                r.resolution,
                10 * r.resolution,
                r.points
            ),
            None => println!(
                "    {:<7} not reached by any resolution of the sweep",
                method.name()
            ),
        }
    }
    study::write(csv, &study::taylor_csv(&runs))?;
    study::taylor_chart(&png, &runs)?;
    println!("  wrote {} and {}", csv.display(), png.display());
    Ok(ExitCode::SUCCESS)
}

/// `kcview study cylinder`: the runs of charts (a), (b) and (c), a line per run as it ends, then
/// the table and the charts.
fn cylinder(
    threads: Option<usize>,
    csv: &Path,
    overrides: &[String],
) -> Result<ExitCode, CliError> {
    use kcview::study::CylinderRun;
    let (png, threads) = chart_and_threads(csv, threads)?;
    let mut cases: Vec<(usize, f64, bool)> = study::CYLINDER_CHART_A
        .iter()
        .map(|&(n, b1)| (n, b1, false))
        .collect();
    for (n, _) in study::CYLINDER_CHART_A {
        if !cases.contains(&(n, study::CYLINDER_CHART_B, false)) {
            cases.push((n, study::CYLINDER_CHART_B, false));
        }
    }
    for (n, _) in study::CYLINDER_CHART_A {
        cases.push((n, study::CYLINDER_CHART_C, true));
    }
    println!(
        "kcview study cylinder: concrete-cylinder, {} runs on {}",
        cases.len(),
        threads_text(threads)
    );
    let bar = runs_bar(cases.len());
    let mut runs: Vec<CylinderRun> = Vec::new();
    for &(n, b1, band) in &cases {
        let label = if band { ", crack band" } else { "" };
        bar.set_message(format!("{n} × {}, b1 = {b1}{label}", 4 * n));
        let run = study::cylinder_run(n, (b1, band), threads, overrides)
            .inspect_err(|_| bar.abandon())?;
        if runs.is_empty() {
            bar.suspend(|| println!("  {}", study::PlatenSpeed(run.platen_speed)));
        }
        bar.suspend(|| println!("  {run}"));
        bar.inc(1);
        runs.push(run);
    }
    bar.finish_and_clear();
    let find = |n: usize, b1: f64, band: bool| {
        runs.iter()
            .find(|r| r.resolution == n && r.b1 == b1 && r.crack_band == band)
            .expect("every case ran")
    };
    let chart = |b1: Option<f64>, band: bool| -> Vec<&CylinderRun> {
        study::CYLINDER_CHART_A
            .iter()
            .map(|&(n, own)| find(n, b1.unwrap_or(own), band))
            .collect()
    };
    let (a, b, c) = (
        chart(None, false),
        chart(Some(study::CYLINDER_CHART_B), false),
        chart(Some(study::CYLINDER_CHART_C), true),
    );
    println!(
        "  chart (c): peaks at strain {} (the chart ends at {:.4}); work per unit cross-section from the peak to the end {} kJ/m²",
        c.iter()
            .map(|r| format!("{:.5}", r.curve[r.peak()].0))
            .collect::<Vec<_>>()
            .join(", "),
        c.iter()
            .filter_map(|r| r.curve.last().map(|p| p.0))
            .fold(0.0, f64::max),
        c.iter()
            .map(|r| format!("{:.2}", r.work_after_peak() / 1e3))
            .collect::<Vec<_>>()
            .join(", "),
    );
    let table: Vec<(char, &CylinderRun)> = a
        .iter()
        .map(|&r| ('a', r))
        .chain(b.iter().map(|&r| ('b', r)))
        .chain(c.iter().map(|&r| ('c', r)))
        .collect();
    study::write(csv, &study::cylinder_csv(&table))?;
    study::cylinder_chart(&png, &a, &b, &c)?;
    println!("  wrote {} and {}", csv.display(), png.display());
    Ok(ExitCode::SUCCESS)
}

/// "1 thread", "2 threads".
fn threads_text(threads: usize) -> String {
    format!("{threads} thread{}", if threads == 1 { "" } else { "s" })
}

/// A progress bar over the `total` runs of a study.
fn runs_bar(total: usize) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(total as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:30.cyan/blue} {pos}/{len} runs | {msg} | {elapsed}",
        )
        .expect("the template is valid"),
    );
    bar
}

/// A study's chart path beside its CSV and its solver threads, or the error of a bad one.
fn chart_and_threads(csv: &Path, threads: Option<usize>) -> Result<(PathBuf, usize), CliError> {
    Ok((chart_beside(csv)?, solver_threads(threads)?))
}

/// The solver threads asked for, or all cores; an error for zero.
fn solver_threads(threads: Option<usize>) -> Result<usize, CliError> {
    let threads = threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    if threads == 0 {
        return Err(argument("--threads: must be at least 1"));
    }
    Ok(threads)
}

/// The chart's path beside a CSV, or the error for a CSV path that is itself a PNG or lies in
/// a folder that does not exist (found before any run, not after).
fn chart_beside(csv: &Path) -> Result<PathBuf, CliError> {
    if csv
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"))
    {
        return Err(argument(format!(
            "-o {}: the chart is written beside the CSV as NAME.png; give the CSV's path",
            csv.display()
        )));
    }
    if let Some(dir) = csv.parent().filter(|d| !d.as_os_str().is_empty()) {
        if !dir.is_dir() {
            return Err(argument(format!(
                "-o {}: the folder {} does not exist",
                csv.display(),
                dir.display()
            )));
        }
    }
    Ok(csv.with_extension("png"))
}
