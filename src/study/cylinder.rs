//! Unconfined compression of the concrete cylinder ([`cylinder_run`])
//!
//! The built-in `concrete-cylinder` (Figures 6–7 of Wu et al. 2013, `docs/method.md#references`)
//! at their b1 values: chart (a) gives each of four discretizations its own b1
//! ([`CYLINDER_CHART_A`], the coarsest mesh the smallest b1: a coarser mesh spreads the
//! localized crushing over a larger volume, so it needs a steeper softening to dissipate the
//! same energy), chart (b) runs the same four at b1 = 0.62, which shows how the softening
//! depends on the mesh; chart (c) runs the four with one parameter set, the generated b1 = 1.6
//! and the crack band (`docs/method.md#crack-band`), which scales the softening by each
//! point's size instead. Resolution n is n elements across the radius and 4 n along the height,
//! so the elements are about as tall as they are wide. The engineering stress is the platen's
//! reaction over the initial cross-section (the body's volume over its height), the strain the
//! platen's travel over the height.

use std::path::Path;

use crate::chart::{self, ChartError, Panel, Series};
use crate::run::{self, Outcome, RunError};
use crate::scenario;

use super::{load_with, StudyError};

/// Chart (a) of the cylinder study: (resolution, b1) per discretization.
pub const CYLINDER_CHART_A: [(usize, f64); 4] = [(3, 0.40), (4, 0.62), (6, 0.72), (8, 0.85)];
/// Chart (b) of the cylinder study: every discretization at this b1.
pub const CYLINDER_CHART_B: f64 = 0.62;
/// Chart (c) of the cylinder study: every discretization at this b1 (the generated one), with
/// the crack band.
pub const CYLINDER_CHART_C: f64 = 1.6;
/// The platen speed of the laboratory test Wu et al. (2013) model (m/s).
pub const CYLINDER_TEST_SPEED: f64 = 25.4e-3;

/// One run of the cylinder study.
#[derive(Clone, Debug)]
pub struct CylinderRun {
    /// Elements across the radius (the height has four times as many).
    pub resolution: usize,
    /// KCC's compressive damage exponent.
    pub b1: f64,
    /// Whether the softening is regularized by the crack band.
    pub crack_band: bool,
    /// The cylinder's height (m).
    pub height: f64,
    /// Points of the model.
    pub points: usize,
    /// Steps taken.
    pub steps: u64,
    /// Wall time of the model build and the step loop (s).
    pub seconds: f64,
    /// The platen's speed once ramped up (m/s).
    pub platen_speed: f64,
    /// The concrete's unconfined compressive strength f′c, as the scenario gives it (Pa).
    pub strength: f64,
    /// (engineering strain, engineering stress in Pa, compression positive) at every sample.
    pub curve: Vec<(f64, f64)>,
    /// Kinetic over internal energy at every sample.
    pub kinetic_ratio: Vec<f64>,
    /// The base's reaction over the platen's, at every sample: 1 in equilibrium.
    pub equilibrium: Vec<f64>,
    /// Largest energy balance error in the run.
    pub energy_error: f64,
    /// How the run ended.
    pub outcome: Outcome,
}

impl CylinderRun {
    /// The sample of the peak stress.
    pub fn peak(&self) -> usize {
        (0..self.curve.len())
            .max_by(|&a, &b| self.curve[a].1.total_cmp(&self.curve[b].1))
            .unwrap_or(0)
    }

    /// The work per unit cross-section the platen does from the peak to the curve's end (J/m²):
    /// height × ∫ σ dε.
    pub fn work_after_peak(&self) -> f64 {
        let k = self.peak();
        self.height
            * self.curve[k..]
                .windows(2)
                .map(|w| 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0))
                .sum::<f64>()
    }

    /// The stress at `strain` (Pa), interpolated; none past the end of the curve.
    pub fn stress_at(&self, strain: f64) -> Option<f64> {
        let k = self.curve.partition_point(|p| p.0 < strain);
        let (a, b) = (self.curve.get(k.checked_sub(1)?)?, self.curve.get(k)?);
        Some(a.1 + (b.1 - a.1) * (strain - a.0) / (b.0 - a.0).max(f64::MIN_POSITIVE))
    }
}

impl std::fmt::Display for CylinderRun {
    /// The run's line: resolution and b1, size, time, the peak (stress, its error against
    /// f′c, strain, how quasi-static and balanced the run was there), the stress at two
    /// strains past the peak, the energy error and the outcome.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let k = self.peak();
        let (strain, stress) = self.curve.get(k).copied().unwrap_or_default();
        let after = |e: f64| {
            self.stress_at(e)
                .map(|s| format!("{:.2}", s / 1e6))
                .unwrap_or_else(|| "-".into())
        };
        write!(
            f,
            "{} × {:<3} b1 = {:<4}{} {:>6} points {:>6} steps {:>7.1} s   peak {:.2} MPa ({:+.1} % of f′c) at strain {:.5}; kinetic/internal {:.1e}, base/platen {:.3} there; stress at strain 0.0025 / 0.0035: {} / {} MPa; work after the peak {:.2} kJ/m²; energy error {:.1e}   {}",
            self.resolution,
            4 * self.resolution,
            self.b1,
            if self.crack_band { ", crack band" } else { "" },
            self.points,
            self.steps,
            self.seconds,
            stress / 1e6,
            100.0 * (stress / self.strength - 1.0),
            strain,
            self.kinetic_ratio.get(k).copied().unwrap_or(f64::NAN),
            self.equilibrium.get(k).copied().unwrap_or(f64::NAN),
            after(0.0025),
            after(0.0035),
            self.work_after_peak() / 1e3,
            self.energy_error,
            run::outcome_text(&self.outcome)
        )
    }
}

/// How much faster than the laboratory test the study's platen moves, and why.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlatenSpeed(pub f64);

impl std::fmt::Display for PlatenSpeed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the platen moves at {} m/s, {:.1} times the test's 25.4 mm/s, to stay quasi-static within a short run: kinetic over internal energy at each peak below",
            self.0,
            self.0 / CYLINDER_TEST_SPEED
        )
    }
}

/// Runs the built-in concrete cylinder at `resolution` with `b1` (and the crack band, with
/// `crack_band`), on `threads` threads, with `overrides` applied after the study's own.
pub fn cylinder_run(
    resolution: usize,
    (b1, crack_band): (f64, bool),
    threads: usize,
    overrides: &[String],
) -> Result<CylinderRun, StudyError> {
    if resolution < 2 {
        return Err(StudyError::Resolution(resolution));
    }
    let mut all = vec![
        format!("mesh.radial_divisions={resolution}"),
        format!("mesh.axial_divisions={}", 4 * resolution),
        format!("material.0.b1={b1}"),
        format!("material.0.crack_band={crack_band}"),
    ];
    let loaded = load_with(&mut all, overrides, "concrete-cylinder")?;
    let strength = loaded
        .scenario
        .material
        .iter()
        .find_map(|m| match m {
            scenario::MaterialSection::Kcc(k) => Some(k.compressive_strength),
            _ => None,
        })
        .ok_or(StudyError::Supports)?;
    let (model, _) = loaded.build().map_err(RunError::from)?;
    let mut curve = Vec::new();
    let mut kinetic_ratio = Vec::new();
    let mut equilibrium = Vec::new();
    let (platen, base) = cylinder_supports(&model).ok_or(StudyError::Supports)?;
    let (lo, hi) = crate::mesh::bounding_box(&model.mesh.nodes);
    let height = hi.z - lo.z;
    let area = model.integration.volume.iter().sum::<f64>() / height;
    let node = model.conditions.kinematic[platen].nodes[0];
    let platen_speed = model.conditions.kinematic[platen].velocity.z.abs();
    drop(model);
    let done = run::run_unrecorded(&loaded, threads, |model, state, energies| {
        let travel = model.mesh.nodes[node].z - state.motion.x[node].z;
        let load = -state.contact.reactions[platen].z;
        curve.push((travel / height, load / area));
        kinetic_ratio.push(energies.kinetic / energies.internal.max(f64::MIN_POSITIVE));
        equilibrium.push(state.contact.reactions[base].z / load.abs().max(f64::MIN_POSITIVE));
        true
    })?;
    Ok(CylinderRun {
        resolution,
        b1,
        crack_band,
        height,
        platen_speed,
        strength,
        points: done.model.points(),
        steps: done.state.clock.step,
        seconds: done.wall_seconds,
        curve,
        kinetic_ratio,
        equilibrium,
        energy_error: done.max_balance_error,
        outcome: done.outcome,
    })
}

/// The platen (the condition prescribing a z velocity that is not zero) and the base (a
/// condition fixing all three components), as indices into the kinematic conditions.
fn cylinder_supports(model: &crate::solver::Model) -> Option<(usize, usize)> {
    let k = &model.conditions.kinematic;
    let platen = k
        .iter()
        .position(|c| c.components[2] && c.velocity.z != 0.0)?;
    let base = k
        .iter()
        .position(|c| c.components == [true; 3] && c.velocity == crate::Vec3::zeros())?;
    Some((platen, base))
}

/// The cylinder study's table: every sample of every run, with the chart it belongs to.
pub fn cylinder_csv(runs: &[(char, &CylinderRun)]) -> String {
    let mut out = String::from(
        "chart,radial_divisions,axial_divisions,b1,crack_band,strain,stress_mpa,kinetic_over_internal,base_over_platen\n",
    );
    for (chart, r) in runs {
        for (k, (e, s)) in r.curve.iter().enumerate() {
            out += &format!(
                "{chart},{},{},{},{},{e:.6e},{:.5},{:.4e},{:.5}\n",
                r.resolution,
                4 * r.resolution,
                r.b1,
                r.crack_band,
                s / 1e6,
                r.kinetic_ratio[k],
                r.equilibrium[k],
            );
        }
    }
    out
}

/// The cylinder study's charts side by side: (a) the discretizations at their own b1, (b)
/// all at [`CYLINDER_CHART_B`], (c) all at [`CYLINDER_CHART_C`] with the crack band.
pub fn cylinder_chart(
    path: &Path,
    a: &[&CylinderRun],
    b: &[&CylinderRun],
    c: &[&CylinderRun],
) -> Result<(), ChartError> {
    let series = |runs: &[&CylinderRun]| {
        runs.iter()
            .map(|r| Series {
                label: format!("{} × {}, b1 = {}", r.resolution, 4 * r.resolution, r.b1),
                points: r.curve.iter().map(|&(e, s)| (e, s / 1e6)).collect(),
                ..Series::default()
            })
            .collect()
    };
    let panel = |title: &str, runs: &[&CylinderRun]| Panel {
        title: title.into(),
        x_label: "engineering strain".into(),
        y_label: "engineering stress (MPa)".into(),
        series: series(runs),
        ..Panel::default()
    };
    chart::draw(
        path,
        &[
            panel("(a) b1 per discretization", a),
            panel(&format!("(b) b1 = {CYLINDER_CHART_B} for all"), b),
            panel(
                &format!("(c) b1 = {CYLINDER_CHART_C} for all, crack band"),
                c,
            ),
        ],
        2100,
        560,
    )
}
