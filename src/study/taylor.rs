//! Speed against accuracy: the Taylor bar ([`taylor_run`])
//!
//! The built-in `taylor-bar` (the Kamoulakos copper rod at 227 m/s, to 80 µs) in each method
//! at several resolutions: resolution n is n elements across the radius and 10 n along the
//! axis of the quarter rod. For each run: the wall time (model build and step loop, no
//! recording), the final length and the footprint (mushroom) radius, and their errors
//! against the published 21.4 mm (21.26–21.66) and 7.0 mm (6.9–7.2), the nominal values the
//! verification tests use. The footprint is given twice ([`footprint`]): as the largest
//! distance of a point from the axis, which is what codes report, and as the mean over the
//! rim of the impact face, since the O-grid's footprint is not round (it reaches furthest on
//! the symmetry planes). A coupled run converts where the effective
//! plastic strain reaches [`COUPLED_TRIGGER`].

use std::path::Path;

use crate::chart::{self, ChartError, Panel, Series};
use crate::run::{self, outcome_text, Outcome};
use crate::scenario::Method;

use super::{load_with, StudyError};

/// The published final length of the Taylor rod (m).
pub const PUBLISHED_LENGTH: f64 = 21.4e-3;
/// The published footprint radius of the Taylor rod (m).
pub const PUBLISHED_RADIUS: f64 = 7.0e-3;
/// The effective plastic strain at which a coupled Taylor run converts to RK.
pub const COUPLED_TRIGGER: f64 = 0.5;
/// OpenRadioss's answer to the same rod, the reference accuracy of the time to solution: its
/// final length and footprint radius (m) with 6,480 one-point bricks (Isolid 24), 15.8 s on
/// two threads, run on a machine of the kind kcview is measured on (2026-12).
pub const OPENRADIOSS_TAYLOR: (f64, f64) = (21.37e-3, 6.62e-3);

/// The time to solution of each method in `runs` (in the order they first appear): its
/// completed run with the fewest points whose final-length and footprint errors are both no
/// larger than [`OPENRADIOSS_TAYLOR`]'s (−0.14 % and −5.4 %), or none when no run of the
/// sweep is that accurate.
pub fn time_to_solution(runs: &[TaylorRun]) -> Vec<(Method, Option<&TaylorRun>)> {
    let (length, radius) = OPENRADIOSS_TAYLOR;
    let length_bound = (length / PUBLISHED_LENGTH - 1.0).abs();
    let radius_bound = (radius / PUBLISHED_RADIUS - 1.0).abs();
    methods_of(runs)
        .into_iter()
        .map(|m| {
            let best = runs
                .iter()
                .filter(|r| {
                    r.method == m
                        && r.outcome == Outcome::Completed
                        && r.length_error().abs() <= length_bound
                        && r.radius_error().abs() <= radius_bound
                })
                .min_by_key(|r| r.points);
            (m, best)
        })
        .collect()
}

/// One Taylor-bar run of the speed–accuracy study.
#[derive(Clone, Debug)]
pub struct TaylorRun {
    /// The method.
    pub method: Method,
    /// Elements across the radius (the axis has ten times as many).
    pub resolution: usize,
    /// Points of the model.
    pub points: usize,
    /// Steps taken.
    pub steps: u64,
    /// Wall time of the model build and the step loop (s).
    pub seconds: f64,
    /// Final length: the highest point of the rod (m).
    pub length: f64,
    /// Footprint radius: the largest distance of a point from the axis (m).
    pub radius: f64,
    /// The mean distance from the axis of the impact face's rim nodes (m; [`footprint`]).
    pub rim_radius: f64,
    /// Largest energy balance error in the run.
    pub energy_error: f64,
    /// Fraction of the points that are RK particles (R = 1) at the end.
    pub rk_fraction: f64,
    /// How the run ended.
    pub outcome: Outcome,
}

impl TaylorRun {
    /// Relative error of the final length against [`PUBLISHED_LENGTH`].
    pub fn length_error(&self) -> f64 {
        self.length / PUBLISHED_LENGTH - 1.0
    }

    /// Relative error of the footprint radius against [`PUBLISHED_RADIUS`].
    pub fn radius_error(&self) -> f64 {
        self.radius / PUBLISHED_RADIUS - 1.0
    }
}

impl std::fmt::Display for TaylorRun {
    /// The run's line: method, resolution, size, time, the two errors, the energy error and
    /// the outcome.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:<7} {:>2} × {:<3} {:>7} points {:>7} steps {:>9.1} s   length {:.3} mm ({:+.2} %)   radius {:.3} mm ({:+.2} %), rim mean {:.3} mm   energy error {:.1e}   {}",
            self.method.name(),
            self.resolution,
            10 * self.resolution,
            self.points,
            self.steps,
            self.seconds,
            self.length * 1e3,
            100.0 * self.length_error(),
            self.radius * 1e3,
            100.0 * self.radius_error(),
            self.rim_radius * 1e3,
            self.energy_error,
            outcome_text(&self.outcome)
        )
    }
}

/// Runs the built-in Taylor bar in `method` at `resolution` on `threads` threads, with
/// `overrides` applied after the study's own (`end_time=…` shortens every run, say).
pub fn taylor_run(
    method: Method,
    resolution: usize,
    threads: usize,
    overrides: &[String],
) -> Result<TaylorRun, StudyError> {
    if resolution < 2 {
        return Err(StudyError::Resolution(resolution));
    }
    let mut all = vec![
        format!("method=\"{}\"", method.name()),
        format!("mesh.radial_divisions={resolution}"),
        format!("mesh.axial_divisions={}", 10 * resolution),
    ];
    if method == Method::Coupled {
        all.push(format!(
            "trigger=[{{variable=\"plastic_strain\", threshold={COUPLED_TRIGGER}}}]"
        ));
    }
    let loaded = load_with(&mut all, overrides, "taylor-bar")?;
    let done = run::run_unrecorded(&loaded, threads, |_, _, _| true)?;
    let x = &done.state.motion.x;
    let n = x.len().max(1) as f64;
    let (radius, rim_radius) = footprint(&done.model, &done.state);
    Ok(TaylorRun {
        method,
        resolution,
        points: done.model.points(),
        steps: done.state.clock.step,
        seconds: done.wall_seconds,
        length: x.iter().map(|p| p.z).fold(f64::MIN, f64::max),
        radius,
        rim_radius,
        energy_error: done.max_balance_error,
        rk_fraction: done
            .state
            .conversion
            .coupling
            .iter()
            .filter(|&&r| r == 1.0)
            .count() as f64
            / n,
        outcome: done.outcome,
    })
}

/// The footprint of a rod along z struck at z = 0: the largest distance of a point from the
/// axis, and the mean over the rim of the impact face (the nodes at z = 0 on the largest
/// reference radius), each rim node weighted by the share of it the model holds (½ on a
/// symmetry plane, whose other half is the mirrored part's), so that a quarter model and the
/// whole rod give the same mean (m).
pub fn footprint(model: &crate::solver::Model, state: &crate::solver::State) -> (f64, f64) {
    let (nodes, x) = (&model.mesh.nodes, &state.motion.x);
    let radius = |p: &crate::Vec3| p.x.hypot(p.y);
    let largest = x.iter().map(radius).fold(0.0, f64::max);
    let outer = nodes.iter().map(radius).fold(0.0, f64::max);
    let tolerance = 1e-9 * outer;
    let (mut sum, mut weight) = (0.0, 0.0);
    for (i, reference) in nodes.iter().enumerate() {
        if reference.z.abs() <= tolerance && (radius(reference) - outer).abs() <= tolerance {
            let share = 0.5f64.powi(model.symmetry.planes_of(i).count_ones() as i32);
            sum += share * radius(&x[i]);
            weight += share;
        }
    }
    (largest, if weight > 0.0 { sum / weight } else { 0.0 })
}

/// The methods of `runs`, in the order they first appear.
fn methods_of(runs: &[TaylorRun]) -> Vec<Method> {
    let mut methods: Vec<Method> = Vec::new();
    for r in runs {
        if !methods.contains(&r.method) {
            methods.push(r.method);
        }
    }
    methods
}

/// The study's table: one row per run; `time_to_solution` marks the run that is its method's
/// time to solution ([`time_to_solution`]).
pub fn taylor_csv(runs: &[TaylorRun]) -> String {
    let chosen: Vec<&TaylorRun> = time_to_solution(runs)
        .into_iter()
        .filter_map(|(_, r)| r)
        .collect();
    let mut out = String::from(
        "method,radial_divisions,axial_divisions,points,steps,wall_seconds,final_length_mm,length_error_percent,footprint_radius_mm,radius_error_percent,rim_mean_radius_mm,rim_radius_error_percent,energy_balance_error,rk_fraction,status,time_to_solution\n",
    );
    for r in runs {
        out += &format!(
            "{},{},{},{},{},{:.3},{:.4},{:.3},{:.4},{:.3},{:.4},{:.3},{:.3e},{:.4},\"{}\",{}\n",
            r.method.name(),
            r.resolution,
            10 * r.resolution,
            r.points,
            r.steps,
            r.seconds,
            r.length * 1e3,
            100.0 * r.length_error(),
            r.radius * 1e3,
            100.0 * r.radius_error(),
            r.rim_radius * 1e3,
            100.0 * (r.rim_radius / PUBLISHED_RADIUS - 1.0),
            r.energy_error,
            r.rk_fraction,
            outcome_text(&r.outcome).replace('"', "'"),
            chosen.iter().any(|c| std::ptr::eq(*c, r)),
        );
    }
    out
}

/// The study's chart: the size of each error against wall time, one curve per method, the
/// points in order of resolution.
pub fn taylor_chart(path: &Path, runs: &[TaylorRun]) -> Result<(), ChartError> {
    let methods = methods_of(runs);
    let panel = |title: &str, error: fn(&TaylorRun) -> f64| Panel {
        title: title.into(),
        x_label: "wall time (s)".into(),
        y_label: "|error| against the published value (%)".into(),
        series: methods
            .iter()
            .map(|&m| Series {
                label: m.name().into(),
                style: chart::Style::Markers,
                color: None,
                points: {
                    let mut done: Vec<&TaylorRun> = runs
                        .iter()
                        .filter(|r| r.method == m && r.outcome == Outcome::Completed)
                        .collect();
                    done.sort_by_key(|r| r.resolution);
                    done.iter()
                        .map(|r| (r.seconds, 100.0 * error(r).abs()))
                        .collect()
                },
            })
            .collect(),
        log_x: true,
        ..Panel::default()
    };
    chart::draw(
        path,
        &[
            panel("Taylor bar: final length", TaylorRun::length_error),
            panel("Taylor bar: footprint radius", TaylorRun::radius_error),
        ],
        1400,
        560,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(method: Method, resolution: usize, length_mm: f64, radius_mm: f64) -> TaylorRun {
        TaylorRun {
            method,
            resolution,
            points: resolution * resolution * 100,
            steps: 0,
            seconds: resolution as f64,
            length: length_mm * 1e-3,
            radius: radius_mm * 1e-3,
            rim_radius: radius_mm * 1e-3,
            energy_error: 0.0,
            rk_fraction: 0.0,
            outcome: Outcome::Completed,
        }
    }

    /// The time to solution is the smallest run within both of OpenRadioss's errors
    /// (−0.14 % in length, −5.43 % in footprint radius), on either side of the published
    /// values; a method none of whose runs is that accurate has none.
    #[test]
    fn the_time_to_solution_is_the_smallest_run_as_accurate_as_openradioss() {
        let runs = [
            run(Method::Fe, 4, 21.44, 6.70),
            run(Method::Fe, 6, 21.37, 6.63),
            run(Method::Fe, 8, 21.41, 6.99),
            run(Method::Rk, 4, 21.40, 6.60),
            run(Method::Rk, 6, 21.50, 7.00),
        ];
        let chosen = time_to_solution(&runs);
        assert_eq!(chosen.len(), 2);
        assert_eq!(chosen[0].0, Method::Fe);
        assert_eq!(chosen[0].1.map(|r| r.resolution), Some(6));
        assert_eq!(chosen[1].0, Method::Rk);
        assert!(chosen[1].1.is_none());
        let csv = taylor_csv(&runs);
        let marked: Vec<&str> = csv
            .lines()
            .skip(1)
            .map(|l| l.rsplit(',').next().unwrap())
            .collect();
        assert_eq!(marked, ["false", "true", "false", "false", "false"]);
    }
}
