//! Stability where the methods part ways: the slab in four treatments ([`stability_sweep`])
//!
//! The built-in `slab-perforation` at several striking velocities, each run as a slab run
//! ([`super::slab_run`]: it ends perforated, stopped, at its time cap or on a numerical
//! failure) in four treatments by default ([`Treatment`]): FE as users know it without failure
//! and erosion (the crushed concrete stays in the mesh, and the step falls), FE with the
//! scene's failure and erosion (crushed material turns into stress-free debris), RK everywhere,
//! and coupled (crushed material becomes RK continuum that carries stress until it fails); a
//! fifth, coupled with re-basing, on request. Every run is capped by the collapse limit of the
//! time step ([`crate::solver::MIN_TIME_STEP_RATIO`], the same for every treatment) and by the
//! slab run's time cap; there is no wall-time cap. For each run the table holds whether it
//! completed or how it failed (cause and time), its wall time, the mass kept, the mass turned
//! into free debris, the energy balance, and the residual velocity beside the experiment's
//! ([`super::HANCHAK_SHOTS`]).

use std::path::Path;
use std::sync::atomic::AtomicBool;

use crate::chart::{self, ChartError, Panel, Series, Style};

use super::{slab_run, SlabRun, StudyError, HANCHAK_SHOTS};

/// The default striking velocities (m/s): five of the experiment's shots, from below its
/// ballistic limit to its fastest.
pub const STABILITY_VELOCITIES: [f64; 5] = [301.0, 381.0, 606.0, 749.0, 1058.0];

/// How the slab is modelled in a run of the stability study.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Treatment {
    /// Finite elements without failure or erosion (the scene's `[fracture]` removed).
    FePlain,
    /// Finite elements with the scene's failure and erosion.
    FeErosion,
    /// RK particles everywhere, with the scene's failure.
    Rk,
    /// FE converting to RK, with the scene's failure.
    Coupled,
    /// Coupled, the fully converted points re-based on the current configuration
    /// (`solver.rebase`).
    CoupledRebased,
}

impl Treatment {
    /// The four the study runs by default, in the table's order.
    pub const DEFAULT: [Treatment; 4] = [
        Treatment::FePlain,
        Treatment::FeErosion,
        Treatment::Rk,
        Treatment::Coupled,
    ];

    /// The name on the command line and in the table.
    pub fn name(self) -> &'static str {
        match self {
            Treatment::FePlain => "fe-plain",
            Treatment::FeErosion => "fe-erosion",
            Treatment::Rk => "rk",
            Treatment::Coupled => "coupled",
            Treatment::CoupledRebased => "coupled-rebased",
        }
    }

    /// In words, for the chart.
    pub fn description(self) -> &'static str {
        match self {
            Treatment::FePlain => "fe without fracture",
            Treatment::FeErosion => "fe with failure and erosion",
            Treatment::Rk => "rk",
            Treatment::Coupled => "coupled",
            Treatment::CoupledRebased => "coupled, re-based",
        }
    }

    /// The overrides that make the scene this treatment.
    pub fn overrides(self) -> Vec<String> {
        let method = |m: &str| format!("method=\"{m}\"");
        match self {
            Treatment::FePlain => vec![method("fe"), format!("{}fracture", crate::scenario::UNSET)],
            Treatment::FeErosion => vec![method("fe")],
            Treatment::Rk => vec![method("rk")],
            Treatment::Coupled => vec![method("coupled")],
            Treatment::CoupledRebased => vec![method("coupled"), "solver.rebase=true".into()],
        }
    }
}

/// One run of the stability study.
#[derive(Clone, Debug)]
pub struct StabilityRun {
    /// The treatment.
    pub treatment: Treatment,
    /// The slab run.
    pub run: SlabRun,
}

impl StabilityRun {
    /// Whether the run ended without a numerical failure (perforated, stopped, or at its time
    /// cap); a run interrupted before it decided did not complete.
    pub fn completed(&self) -> bool {
        self.run.failure.is_none() && (self.run.decided || !self.run.interrupted)
    }

    /// The measured residual velocity of the experiment's shot at this striking velocity (to
    /// 0.5 m/s), if one was fired at it.
    pub fn measured(&self) -> Option<f64> {
        HANCHAK_SHOTS
            .iter()
            .find(|s| (s.striking - self.run.striking).abs() <= 0.5)
            .map(|s| s.residual)
    }
}

impl std::fmt::Display for StabilityRun {
    /// The run's line: treatment, then the slab run's line and any failure.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:<10} {}", self.treatment.name(), self.run)?;
        write!(
            f,
            ", smallest step {:.3} of the first, free debris {:.2} % of the mass",
            self.run.smallest_step,
            100.0 * self.run.free_mass
        )
    }
}

/// Whether a user's override would change what the study sets: the method, re-basing, or the
/// fracture criteria that tell the treatments apart.
fn sets_treatment(o: &str) -> bool {
    let key = o.trim_start_matches(crate::scenario::UNSET);
    let key = key.split('=').next().unwrap_or("").trim();
    key == "method" || key == "solver.rebase" || key == "fracture" || key.starts_with("fracture.")
}

/// The stability sweep: a slab run at each of `velocities` in each of `treatments`, velocity
/// by velocity, calling `on_run` as each ends. The user's `overrides` apply to every run and
/// may change neither the method nor the fracture criteria. Setting `stop` ends the run in
/// progress and the sweep, with the runs so far.
pub fn stability_sweep(
    velocities: &[f64],
    treatments: &[Treatment],
    threads: usize,
    overrides: &[String],
    stop: &AtomicBool,
    mut on_run: impl FnMut(&StabilityRun),
) -> Result<Vec<StabilityRun>, StudyError> {
    if let Some(o) = overrides.iter().find(|o| sets_treatment(o)) {
        return Err(StudyError::Override {
            key: o.trim_start_matches(crate::scenario::UNSET).to_string(),
            set: "method, solver.rebase, fracture (the treatments)".into(),
        });
    }
    let mut runs = Vec::new();
    for &velocity in velocities {
        for &treatment in treatments {
            if stop.load(std::sync::atomic::Ordering::Relaxed) {
                return Ok(runs);
            }
            let mut sets = treatment.overrides();
            sets.extend_from_slice(overrides);
            let run = StabilityRun {
                treatment,
                run: slab_run(velocity, threads, &sets, stop)?,
            };
            on_run(&run);
            runs.push(run);
        }
    }
    Ok(runs)
}

/// The stability table: one row per run.
pub fn stability_csv(runs: &[StabilityRun]) -> String {
    let mut out = String::from(
        "striking_m_s,treatment,completed,failure,failure_time_s,outcome,perforated,residual_m_s,measured_residual_m_s,wall_s,steps,smallest_step_ratio,mass_kept,free_debris_mass,energy_error,points,stabilization_share\n",
    );
    for r in runs {
        let s = &r.run;
        let (cause, time) = s.failure.map_or((String::new(), String::new()), |(c, t)| {
            (c.to_string(), format!("{t:.6e}"))
        });
        out += &format!(
            "{},{},{},{cause},{time},\"{}\",{},{:.2},{},{:.3},{},{:.4e},{:.12},{:.6},{:.3e},{},{}\n",
            s.striking,
            r.treatment.name(),
            r.completed(),
            s.outcome.replace('"', "'"),
            s.perforated,
            s.residual,
            r.measured().map_or(String::new(), |m| m.to_string()),
            s.seconds,
            s.steps,
            s.smallest_step,
            s.mass_kept,
            s.free_mass,
            s.energy_error,
            s.points,
            s.energies
                .stabilization_share(s.peak_internal)
                .map_or(String::new(), |share| format!("{share:.4}")),
        );
    }
    out
}

/// The chart: (a) the map of where each treatment completes or fails, against the striking
/// velocity; (b) the residual velocity of the runs that decided it, beside the experiment's
/// shots; (c) the wall time of every run.
pub fn stability_chart(
    path: &Path,
    runs: &[StabilityRun],
    treatments: &[Treatment],
) -> Result<(), ChartError> {
    let row = |t: Treatment| {
        treatments
            .iter()
            .position(|&u| u == t)
            .map_or(0.0, |k| k as f64 + 1.0)
    };
    let class = |label: &str, color: (u8, u8, u8), keep: &dyn Fn(&StabilityRun) -> bool| Series {
        label: label.into(),
        points: runs
            .iter()
            .filter(|r| keep(r))
            .map(|r| (r.run.striking, row(r.treatment)))
            .collect(),
        style: Style::Scatter,
        color: Some(color),
    };
    let map = Panel {
        title: "(a) where each method completes".into(),
        x_label: "striking velocity (m/s)".into(),
        y_label: String::new(),
        series: vec![
            class("perforates", (40, 160, 60), &|r| {
                r.run.decided && r.run.perforated
            }),
            class("stops in the slab", (30, 90, 200), &|r| {
                r.run.decided && !r.run.perforated
            }),
            class(
                "undecided at its cap or interrupted",
                (150, 150, 150),
                &|r| r.run.failure.is_none() && !r.run.decided,
            ),
            class("numerical failure", (210, 40, 40), &|r| {
                r.run.failure.is_some()
            }),
        ],
        y_names: treatments
            .iter()
            .map(|t| t.description().to_string())
            .collect(),
        ..Panel::default()
    };
    let per_treatment = |value: &dyn Fn(&StabilityRun) -> Option<f64>| -> Vec<Series> {
        treatments
            .iter()
            .map(|&t| Series {
                label: t.description().into(),
                points: runs
                    .iter()
                    .filter(|r| r.treatment == t)
                    .filter_map(|r| value(r).map(|v| (r.run.striking, v)))
                    .collect(),
                style: Style::Markers,
                color: None,
            })
            .collect()
    };
    let mut residual = per_treatment(&|r| r.run.decided.then_some(r.run.residual));
    residual.push(Series {
        label: "Hanchak et al. (1992), Table 2".into(),
        points: HANCHAK_SHOTS
            .iter()
            .map(|s| (s.striking, s.residual))
            .collect(),
        style: Style::Scatter,
        color: Some((0, 0, 0)),
    });
    let residual = Panel {
        title: "(b) residual velocity".into(),
        x_label: "striking velocity (m/s)".into(),
        y_label: "residual velocity (m/s)".into(),
        series: residual,
        ..Panel::default()
    };
    let wall = Panel {
        title: "(c) wall time of each run".into(),
        x_label: "striking velocity (m/s)".into(),
        y_label: "wall time (s)".into(),
        series: per_treatment(&|r| Some(r.run.seconds)),
        ..Panel::default()
    };
    chart::draw(path, &[map, residual, wall], 1800, 600)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The treatments differ only in the method and the fracture criteria, and a user's
    /// override of either is refused rather than silently changing what a row means.
    #[test]
    fn treatments_set_the_method_and_the_fracture_criteria_only() {
        let fe_plain = Treatment::FePlain.overrides();
        assert_eq!(fe_plain, ["method=\"fe\"", "!fracture"]);
        assert_eq!(Treatment::Coupled.overrides(), ["method=\"coupled\""]);
        assert!(sets_treatment("method=\"rk\""));
        assert!(sets_treatment("fracture.erosion_plastic_strain=1"));
        assert!(sets_treatment("!fracture"));
        assert!(!sets_treatment("mesh.divisions=[12,12,15]"));
        assert!(!sets_treatment("fracture_like=1"));
        assert!(sets_treatment("solver.rebase=false"));
        assert_eq!(
            Treatment::CoupledRebased.overrides(),
            ["method=\"coupled\"", "solver.rebase=true"]
        );
        let stop = AtomicBool::new(false);
        let refused = stability_sweep(
            &[750.0],
            &Treatment::DEFAULT,
            1,
            &["method=\"rk\"".to_string()],
            &stop,
            |_| {},
        );
        assert!(matches!(refused, Err(StudyError::Override { .. })));
    }

    /// A run interrupted (Ctrl-C) before it decided is not written as completed: its row says
    /// `completed = false` with no failure, and its outcome says why.
    #[test]
    fn an_interrupted_run_is_not_completed() {
        let stop = AtomicBool::new(true);
        let sets = ["mesh.divisions=[4,4,5]".to_string()];
        let run = StabilityRun {
            treatment: Treatment::FeErosion,
            run: slab_run(301.0, 1, &sets, &stop).unwrap(),
        };
        assert!(run.run.interrupted && !run.run.decided, "{}", run.run);
        assert_eq!(run.run.outcome, "interrupted");
        assert!(!run.completed());
    }
}
