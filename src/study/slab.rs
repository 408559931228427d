//! Slab perforation: residual against striking velocity ([`slab_run`])
//!
//! The built-in `slab-perforation` at each striking velocity, without a recording. A run
//! ends when the projectile's rear has cleared the slab's back face by a quarter of its
//! thickness (its speed then is the residual velocity: perforated), when the projectile has
//! all but stopped (below 5 % of its striking velocity, [`SLAB_STOPPED`]: stopped, residual
//! velocity 0), or undecided at a time cap. The ballistic limit is bracketed by the fastest
//! run that stops and the slowest that perforates ([`ballistic_bracket`]), and the study
//! narrows the bracket by bisection. Its default velocities are those of the experiment the
//! scene models ([`HANCHAK_SHOTS`]), and each run at a shot's velocity is set beside the
//! measured residual velocity ([`against_shots`]). For comparison it
//! also fits v_r = a √(v_s² − v_bl²) (Recht–Ipson) through the perforating runs
//! ([`recht_ipson`]); with a rate-dependent target, whose absorbed energy grows with the
//! striking velocity, that fit's v_bl need not fall inside the bracket.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::chart::{self, ChartError, Panel, Series};
use crate::run::{self, Outcome};
use crate::scenario;

use super::{load_with, StudyError};

/// A shot of the experiment the slab scene models.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shot {
    /// The shot's number in the paper.
    pub id: &'static str,
    /// Striking velocity (m/s).
    pub striking: f64,
    /// Residual velocity (m/s); 0: the projectile stopped in the slab.
    pub residual: f64,
}

/// The shots of Hanchak, Forrestal, Young & Ehrgott (Int. J. Impact Eng. 12, 1992), Table 2:
/// the 0.50 kg CRH-3 ogive through 178 mm of 48 MPa concrete, every shot that did not strike
/// the slab's reinforcement (shot 1-0058, 746 → 605 m/s, struck all three layers; the scene's
/// slab is plain concrete). The ballistic limit lies between 301 and 360 m/s.
pub const HANCHAK_SHOTS: [Shot; 7] = [
    Shot::new("1-0068", 301.0, 0.0),
    Shot::new("1-0069", 360.0, 67.0),
    Shot::new("1-0063", 381.0, 136.0),
    Shot::new("1-0056", 434.0, 214.0),
    Shot::new("1-0064", 606.0, 449.0),
    Shot::new("1-0054", 749.0, 615.0),
    Shot::new("1-0053", 1058.0, 947.0),
];

impl Shot {
    const fn new(id: &'static str, striking: f64, residual: f64) -> Shot {
        Shot {
            id,
            striking,
            residual,
        }
    }
}

/// The bracket of the ballistic limit the shots measured: the fastest shot that stopped below
/// the slowest that perforated (0 without one), and that slowest (none when none perforated).
pub fn shots_bracket(shots: &[Shot]) -> (f64, Option<f64>) {
    let upper = shots
        .iter()
        .filter(|s| s.residual > 0.0)
        .map(|s| s.striking)
        .min_by(f64::total_cmp);
    let lower = shots
        .iter()
        .filter(|s| s.residual == 0.0 && upper.is_none_or(|u| s.striking < u))
        .map(|s| s.striking)
        .fold(0.0, f64::max);
    (lower, upper)
}

/// A decided run at a shot's striking velocity (to 0.5 m/s) beside the shot.
#[derive(Clone, Copy, Debug)]
pub struct AgainstShot<'a> {
    /// The experiment's shot.
    pub shot: &'a Shot,
    /// kcview's run at its striking velocity.
    pub run: &'a SlabRun,
}

impl AgainstShot<'_> {
    /// The residual velocity's error relative to the measured one; none for a shot that
    /// stopped, which only an outcome can match.
    pub fn error(&self) -> Option<f64> {
        (self.shot.residual > 0.0).then(|| self.run.residual / self.shot.residual - 1.0)
    }

    /// Whether kcview's run has the shot's outcome (perforated or stopped).
    pub fn same_outcome(&self) -> bool {
        self.run.perforated == (self.shot.residual > 0.0)
    }
}

impl std::fmt::Display for AgainstShot<'_> {
    /// The shot's line: measured and computed residual velocity, and the error.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (shot, run) = (self.shot, self.run);
        let outcome = |perforated: bool, residual: f64| {
            if perforated {
                format!("{residual:.0} m/s")
            } else {
                "stops".to_string()
            }
        };
        write!(
            f,
            "shot {} at {:.0} m/s: measured {}, kcview {}",
            shot.id,
            shot.striking,
            outcome(shot.residual > 0.0, shot.residual),
            outcome(run.perforated, run.residual)
        )?;
        match self.error() {
            Some(e) if run.perforated => write!(f, " ({:+.0} %)", 100.0 * e),
            _ if self.same_outcome() => write!(f, " (the same outcome)"),
            _ => write!(f, " (NOT the measured outcome)"),
        }
    }
}

/// The decided runs at the striking velocities of `shots`, each beside its shot, in the
/// shots' order.
pub fn against_shots<'a>(runs: &'a [SlabRun], shots: &'a [Shot]) -> Vec<AgainstShot<'a>> {
    shots
        .iter()
        .filter_map(|shot| {
            runs.iter()
                .find(|r| r.decided && (r.striking - shot.striking).abs() <= 0.5)
                .map(|run| AgainstShot { shot, run })
        })
        .collect()
}

/// One striking velocity of the slab-perforation sweep.
#[derive(Clone, Debug)]
pub struct SlabRun {
    /// Striking velocity (m/s).
    pub striking: f64,
    /// Residual velocity (m/s): the projectile's speed once its rear has cleared the back face
    /// by a quarter of the thickness; 0 when it did not get through.
    pub residual: f64,
    /// Whether it got through.
    pub perforated: bool,
    /// Whether the run decided it: it perforated, or the projectile stopped in the slab. A run
    /// that still moved at the time cap, failed numerically or was interrupted decides
    /// nothing, and the ballistic limit leaves it out.
    pub decided: bool,
    /// How the run ended, in words.
    pub outcome: String,
    /// Its speed when the run ended (m/s).
    pub final_speed: f64,
    /// How far its tip went along its axis (m).
    pub travel: f64,
    /// Points.
    pub points: usize,
    /// Steps taken.
    pub steps: u64,
    /// Wall time (s).
    pub seconds: f64,
    /// Largest energy balance error seen (relative).
    pub energy_error: f64,
    /// Free debris points at the end.
    pub debris: usize,
    /// A numerical failure's cause and simulated time (s); none when the run did not fail.
    pub failure: Option<(&'static str, f64)>,
    /// Whether the run was stopped from outside (Ctrl-C) before its end.
    pub interrupted: bool,
    /// The smallest time step taken over the first.
    pub smallest_step: f64,
    /// The mass of all the fragments over the body's: 1 when no mass is lost.
    pub mass_kept: f64,
    /// The mass of the free debris (points without stress) over the body's.
    pub free_mass: f64,
    /// The energies when the run ended (J): where the projectile's kinetic energy went.
    pub energies: crate::solver::Energies,
    /// The largest internal energy of the run (J).
    pub peak_internal: f64,
}

impl std::fmt::Display for SlabRun {
    /// The run's line: striking velocity, outcome, travel, size, time, debris and energy
    /// error.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let outcome = if self.perforated {
            format!("perforates, residual {:.0} m/s", self.residual)
        } else if self.decided {
            format!(
                "stops in the slab (speed {:.0} m/s at the end)",
                self.final_speed
            )
        } else {
            format!(
                "undecided: {} (speed {:.0} m/s at the end)",
                self.outcome, self.final_speed
            )
        };
        write!(
            f,
            "{:>6.0} m/s → {outcome}; tip travel {:.1} mm, {} points, {} steps, {:.1} s, {} debris points, energy error {:.1e}",
            self.striking,
            self.travel * 1e3,
            self.points,
            self.steps,
            self.seconds,
            self.debris,
            self.energy_error
        )?;
        if let Some(share) = self.energies.stabilization_share(self.peak_internal) {
            write!(
                f,
                ", stabilization work {:.0} % of the peak internal energy",
                100.0 * share
            )?;
        }
        Ok(())
    }
}

/// Runs the built-in `slab-perforation` with the projectile striking at `velocity` (its
/// direction kept), with the user's `overrides` (which may not change the velocity or the end
/// time). The run ends when the projectile's rear has cleared the back face by a quarter of
/// the thickness (perforated), when it is slower than [`SLAB_STOPPED`] of its striking
/// velocity (stopped: not perforated), at 6 (T + L) / v (T the slab's thickness along the
/// shot line, L the projectile's length; undecided), or when `stop` is set (undecided).
pub fn slab_run(
    velocity: f64,
    threads: usize,
    overrides: &[String],
    stop: &AtomicBool,
) -> Result<SlabRun, StudyError> {
    let first = scenario::load(SLAB_SCENE, overrides)?;
    let (k, projectile) = first
        .scenario
        .condition
        .iter()
        .enumerate()
        .find_map(|(k, c)| match c {
            scenario::ConditionSection::RigidProjectile {
                velocity,
                length,
                tip,
                ..
            } => Some((
                k,
                (
                    crate::Vec3::from(*velocity),
                    *length,
                    crate::Vec3::from(*tip),
                ),
            )),
            _ => None,
        })
        .ok_or(StudyError::Projectile)?;
    let (v0, length, start) = projectile;
    let axis = v0.normalize();
    let mesh = first.mesh();
    let along = |x: &crate::Vec3| x.dot(&axis);
    let front = mesh.nodes.iter().map(along).fold(f64::INFINITY, f64::min);
    let back = mesh
        .nodes
        .iter()
        .map(along)
        .fold(f64::NEG_INFINITY, f64::max);
    let thickness = back - front;
    let v = axis * velocity;
    let mut own = vec![
        format!("condition.{k}.velocity=[{}, {}, {}]", v.x, v.y, v.z),
        format!("end_time={}", 6.0 * (thickness + length) / velocity),
    ];
    let loaded = load_with(&mut own, overrides, SLAB_SCENE)?;
    let mut exit: Option<f64> = None;
    let done = run::run_unrecorded(&loaded, threads, |_, state, _| {
        let crate::bc::ProjectileMotion { tip, speed } = state.contact.projectiles[0];
        if along(&tip) - length > back + 0.25 * thickness {
            exit = Some(speed);
        }
        exit.is_none() && speed > SLAB_STOPPED * velocity && !stop.load(Ordering::Relaxed)
    })?;
    let crate::bc::ProjectileMotion {
        tip,
        speed: final_speed,
    } = done.state.contact.projectiles[0];
    let stopped = final_speed <= SLAB_STOPPED * velocity;
    let perforated = exit.is_some_and(|s| s > 0.0);
    let outcome = match &done.outcome {
        Outcome::Failed(f) => format!("numerical failure: {f}"),
        _ if perforated => "perforated".to_string(),
        _ if stopped => "stopped in the slab".to_string(),
        Outcome::Interrupted => "interrupted".to_string(),
        Outcome::Completed => "still moving at the time cap".to_string(),
    };
    let decided = !matches!(done.outcome, Outcome::Failed(_)) && (perforated || stopped);
    let (model, state) = (&done.model, &done.state);
    let body: f64 = model.mass.iter().sum();
    let free = state.fracture.as_ref().map_or(0.0, |l| {
        (0..l.eroded.len())
            .filter(|&i| l.eroded[i])
            .map(|i| model.mass[i])
            .sum::<f64>()
    });
    let fragments = state.fragments(model);
    Ok(SlabRun {
        striking: velocity,
        residual: exit.unwrap_or(0.0).max(0.0),
        perforated,
        decided,
        outcome,
        final_speed,
        travel: along(&tip) - along(&start),
        points: done.model.points(),
        steps: done.state.clock.step,
        seconds: done.wall_seconds,
        energy_error: done.max_balance_error,
        debris: done
            .state
            .fracture
            .as_ref()
            .map_or(0, |l| l.eroded.iter().filter(|&&e| e).count()),
        failure: match &done.outcome {
            Outcome::Failed(f) => Some((f.cause(), f.time())),
            _ => None,
        },
        interrupted: matches!(done.outcome, Outcome::Interrupted),
        smallest_step: state.clock.dt_smallest.0 / state.clock.dt_first,
        mass_kept: fragments.list.iter().map(|f| f.mass).sum::<f64>() / body,
        free_mass: free / body,
        energies: state.energies(model),
        peak_internal: done.peak_internal,
    })
}

/// The slab sweep: a run at each of `velocities`, then `limit_runs` runs of bisection in the
/// bracket of the ballistic limit ([`ballistic_bracket`]; none once no run perforates),
/// calling `on_run` as each ends; the runs sorted by striking velocity. Setting `stop` ends
/// the run in progress (undecided) and the sweep, with the runs so far.
pub fn slab_sweep(
    velocities: &[f64],
    limit_runs: usize,
    threads: usize,
    overrides: &[String],
    stop: &AtomicBool,
    mut on_run: impl FnMut(&SlabRun),
) -> Result<Vec<SlabRun>, StudyError> {
    let mut runs: Vec<SlabRun> = Vec::new();
    let mut bisection = 0;
    while !stop.load(Ordering::Relaxed) {
        let v = match velocities.get(runs.len()) {
            Some(&v) => v,
            None => match ballistic_bracket(&runs) {
                (lower, Some(upper)) if bisection < limit_runs => {
                    bisection += 1;
                    0.5 * (lower + upper)
                }
                _ => break,
            },
        };
        let run = slab_run(v, threads, overrides, stop)?;
        on_run(&run);
        runs.push(run);
    }
    runs.sort_by(|a, b| a.striking.total_cmp(&b.striking));
    Ok(runs)
}

/// A slab run ends once the projectile is slower than this fraction of its striking velocity:
/// it has stopped in the slab, or creeps through the crushed channel with a residual velocity
/// this small. Near the ballistic limit the residual velocity rises steeply, so calling such a
/// run stopped moves the limit little: under v_r = a √(v_s² − v_bl²) a residual of 5 % of the
/// striking velocity is reached within 0.13 % (a = 1) of v_bl.
pub const SLAB_STOPPED: f64 = 0.05;

/// The scene of the slab-perforation sweep.
pub const SLAB_SCENE: &str = "slab-perforation";

/// The bracket of the ballistic limit from the decided runs at any velocities: the fastest
/// run that stops below the slowest that perforates (0 without one), and that slowest (none
/// when no run perforates).
pub fn ballistic_bracket(runs: &[SlabRun]) -> (f64, Option<f64>) {
    let upper = runs
        .iter()
        .filter(|r| r.decided && r.perforated)
        .map(|r| r.striking)
        .min_by(f64::total_cmp);
    let lower = runs
        .iter()
        .filter(|r| r.decided && !r.perforated && upper.is_none_or(|u| r.striking < u))
        .map(|r| r.striking)
        .fold(0.0, f64::max);
    (lower, upper)
}

/// Whether the decided outcomes are ordered: no run perforates at a velocity below one that
/// stops.
pub fn outcomes_ordered(runs: &[SlabRun]) -> bool {
    let decided = || runs.iter().filter(|r| r.decided);
    decided().all(|a| !a.perforated || decided().all(|b| b.perforated || b.striking < a.striking))
}

/// The first pair of consecutive runs (by striking velocity) where the faster one perforates
/// with a residual velocity no higher than the slower one's: none when the residual velocity
/// rises strictly with the striking velocity.
pub fn residual_drop(runs: &[SlabRun]) -> Option<(&SlabRun, &SlabRun)> {
    runs.windows(2)
        .find(|w| w[1].perforated && w[1].residual <= w[0].residual)
        .map(|w| (&w[0], &w[1]))
}

/// What the slab study concludes from its runs: the bracket of the ballistic limit, the
/// Recht–Ipson fit, whether the outcomes are ordered and whether the residual velocity rises.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlabReport {
    /// The bracket of the ballistic limit ([`ballistic_bracket`]).
    pub bracket: (f64, Option<f64>),
    /// The Recht–Ipson fit (a, v_bl) through the perforating runs ([`recht_ipson`]).
    pub fit: Option<(f64, f64)>,
    /// Whether the outcomes are ordered ([`outcomes_ordered`]).
    pub ordered: bool,
    /// Whether the residual velocity rises strictly with the striking velocity
    /// ([`residual_drop`]).
    pub rising: bool,
}

impl SlabReport {
    /// The report on runs sorted by striking velocity.
    pub fn of(runs: &[SlabRun]) -> SlabReport {
        let all: Vec<&SlabRun> = runs.iter().collect();
        SlabReport {
            bracket: ballistic_bracket(runs),
            fit: recht_ipson(&all),
            ordered: outcomes_ordered(runs),
            rising: residual_drop(runs).is_none(),
        }
    }
}

impl std::fmt::Display for SlabReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (lower, upper) = self.bracket;
        match upper {
            Some(upper) => writeln!(
                f,
                "ballistic limit between {lower:.0} m/s ({}) and {upper:.0} m/s (the slowest run that perforates)",
                if lower == 0.0 {
                    "no run below it stops"
                } else {
                    "the fastest run that stops"
                }
            )?,
            None => writeln!(f, "no run perforates: the ballistic limit is above {lower:.0} m/s")?,
        }
        if let Some((a, vbl)) = self.fit {
            writeln!(
                f,
                "Recht–Ipson fit through the perforating runs (for comparison): a = {a:.3}, v_bl = {vbl:.0} m/s"
            )?;
        }
        writeln!(
            f,
            "{}",
            if self.ordered {
                "every run above the bracket perforates and none below it does"
            } else {
                "the outcomes are NOT ordered: a run perforates below one that does not"
            }
        )?;
        write!(
            f,
            "the residual velocity of the perforating runs {} with the striking velocity",
            if self.rising {
                "rises"
            } else {
                "does NOT rise monotonically"
            }
        )
    }
}

/// The Recht–Ipson fit v_r = a √(v_s² − v_bl²) by least squares in (v_s², v_r²) through the
/// perforating runs: (a, v_bl), none with fewer than two perforating runs or no positive fit.
pub fn recht_ipson(runs: &[&SlabRun]) -> Option<(f64, f64)> {
    let points: Vec<(f64, f64)> = runs
        .iter()
        .filter(|r| r.decided && r.perforated)
        .map(|r| (r.striking.powi(2), r.residual.powi(2)))
        .collect();
    if points.len() < 2 {
        return None;
    }
    let n = points.len() as f64;
    let (sx, sy) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1));
    let (mx, my) = (sx / n, sy / n);
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    if sxx == 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    (slope > 0.0 && intercept <= 0.0).then(|| (slope.sqrt(), (-intercept / slope).sqrt()))
}

/// The slab sweep's table: one row per striking velocity, with the experiment's shot and its
/// measured residual velocity where a shot of [`HANCHAK_SHOTS`] was fired at it.
pub fn slab_csv(runs: &[SlabRun]) -> String {
    let mut out = String::from(
        "striking_m_s,residual_m_s,perforated,decided,final_speed_m_s,travel_m,points,steps,wall_s,energy_error,debris_points,outcome,shot,measured_residual_m_s,internal_energy_j,stabilization_energy_j,contact_energy_j,peak_internal_energy_j\n",
    );
    let compared = against_shots(runs, &HANCHAK_SHOTS);
    for r in runs {
        let shot = compared
            .iter()
            .find(|c| std::ptr::eq(c.run, r))
            .map_or(",".to_string(), |c| {
                format!("{},{}", c.shot.id, c.shot.residual)
            });
        out += &format!(
            "{},{:.2},{},{},{:.2},{:.5},{},{},{:.3},{:.3e},{},\"{}\",{shot},{:.3},{:.3},{:.3},{:.3}\n",
            r.striking,
            r.residual,
            r.perforated,
            r.decided,
            r.final_speed,
            r.travel,
            r.points,
            r.steps,
            r.seconds,
            r.energy_error,
            r.debris,
            r.outcome.replace('"', "'"),
            r.energies.internal,
            r.energies.stabilization,
            r.energies.contact,
            r.peak_internal
        );
    }
    out
}

/// Residual against striking velocity: the decided runs, the experiment's shots ([`HANCHAK_SHOTS`]),
/// the Recht–Ipson fit `fit` (a, v_bl) and the bracket (lower, upper) of the ballistic limit.
pub fn slab_chart(
    path: &Path,
    runs: &[SlabRun],
    fit: Option<(f64, f64)>,
    bracket: (f64, Option<f64>),
) -> Result<(), ChartError> {
    let mut series = vec![
        Series {
            label: "kcview".into(),
            points: runs
                .iter()
                .filter(|r| r.decided)
                .map(|r| (r.striking, r.residual))
                .collect(),
            style: chart::Style::Markers,
            color: None,
        },
        Series {
            label: "Hanchak et al. (1992), Table 2".into(),
            points: HANCHAK_SHOTS
                .iter()
                .map(|s| (s.striking, s.residual))
                .collect(),
            style: chart::Style::Markers,
            color: Some((30, 90, 200)),
        },
    ];
    if let Some((a, vbl)) = fit {
        let top = runs.iter().map(|r| r.striking).fold(vbl, f64::max);
        series.push(Series {
            label: format!("Recht–Ipson fit: a = {a:.3}, v_bl = {vbl:.0} m/s"),
            points: (0..=60)
                .map(|i| {
                    let vs = vbl + (top - vbl) * i as f64 / 60.0;
                    (vs, a * (vs * vs - vbl * vbl).max(0.0).sqrt())
                })
                .collect(),
            style: chart::Style::Line,
            color: Some((120, 120, 120)),
        });
    }
    if let (lower, Some(upper)) = bracket {
        let top = runs.iter().map(|r| r.residual).fold(0.0, f64::max);
        series.push(Series {
            label: format!("ballistic limit: {lower:.0}–{upper:.0} m/s"),
            points: vec![
                (lower, 0.0),
                (lower, 0.15 * top),
                (upper, 0.15 * top),
                (upper, 0.0),
            ],
            style: chart::Style::Line,
            color: Some((230, 140, 20)),
        });
    }
    let panel = Panel {
        title: "Slab perforation: 0.5 kg CRH-3 ogive, 178 mm of 48 MPa concrete".into(),
        x_label: "striking velocity (m/s)".into(),
        y_label: "residual velocity (m/s)".into(),
        series,
        ..Panel::default()
    };
    chart::draw(path, &[panel], 900, 640)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(striking: f64, residual: f64, decided: bool) -> SlabRun {
        SlabRun {
            striking,
            residual,
            perforated: residual > 0.0,
            decided,
            outcome: String::new(),
            final_speed: residual,
            travel: 0.0,
            points: 0,
            steps: 0,
            seconds: 0.0,
            energy_error: 0.0,
            debris: 0,
            failure: None,
            interrupted: false,
            smallest_step: 1.0,
            mass_kept: 1.0,
            free_mass: 0.0,
            energies: crate::solver::Energies::default(),
            peak_internal: 0.0,
        }
    }

    /// Each decided run at a shot's striking velocity is set beside that shot: its residual
    /// velocity's error against the measured one, or, for a shot that stopped, whether the
    /// outcome matches; runs at other velocities and undecided runs are left out.
    #[test]
    fn runs_are_set_beside_the_shots_at_their_velocities() {
        let runs = [
            run(301.0, 153.0, true),
            run(360.0, 0.0, false),
            run(381.2, 102.0, true),
            run(500.0, 300.0, true),
            run(1058.0, 947.0, true),
        ];
        let compared = against_shots(&runs, &HANCHAK_SHOTS);
        assert_eq!(shots_bracket(&HANCHAK_SHOTS), (301.0, Some(360.0)));
        let ids: Vec<&str> = compared.iter().map(|c| c.shot.id).collect();
        assert_eq!(ids, ["1-0068", "1-0063", "1-0053"]);
        assert!(!compared[0].same_outcome() && compared[0].error().is_none());
        assert!((compared[1].error().unwrap() - (102.0 / 136.0 - 1.0)).abs() < 1e-12);
        assert_eq!(compared[2].error(), Some(0.0));
        assert_eq!(
            compared[0].to_string(),
            "shot 1-0068 at 301 m/s: measured stops, kcview 153 m/s (NOT the measured outcome)"
        );
        assert_eq!(
            compared[1].to_string(),
            "shot 1-0063 at 381 m/s: measured 136 m/s, kcview 102 m/s (-25 %)"
        );
    }
}
