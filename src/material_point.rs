//! The material-point driver: one material point taken through a prescribed deformation
//! path (`kcview material`).
//!
//! A material-point file (TOML) holds one `[material]` table, the same as a scenario's
//! `[[material]]`, and a `[path]`:
//!
//! | `kind` | axial (x) | lateral (y, z) | shear |
//! |---|---|---|---|
//! | `uniaxial-stress` | strain rate | stress 0 | 0 |
//! | `uniaxial-strain` | strain rate | strain 0 | 0 |
//! | `triaxial` | hydrostatic to `confinement`, then strain rate | stress −`confinement` | 0 |
//! | `simple-shear` | strain 0 | strain 0 | γ̇ = `strain_rate` (L_xy = γ̇) |
//!
//! `direction` is `tension` or `compression` (triaxial paths compress). The axial strain runs
//! `final_strain` (the shear strain γ for simple shear) at `strain_rate` over `steps`
//! equal steps; on a triaxial path the recorded axial strain also holds the hydrostatic
//! ramp's. Strains are logarithmic (∫ D dt); stresses are Cauchy, positive in tension.
//!
//! A path with a lateral stress condition stops with [`DriverError::SnapBack`] where the
//! axial stress would jump by more than ten times E Δε in a step: a material that softens
//! faster than it can unload has no state near the last one that meets the condition, and
//! the solve would otherwise land on a distant one (a point burst open laterally). A
//! continuous branch, however steep, changes by a slope times Δε whatever the step; a jump
//! does not shrink with the step (`docs/decisions.md#driver-snap-back`).
//!
//! A lateral stress condition is met each step by Newton's method on the lateral rate of
//! deformation (the path is axisymmetric, so both lateral components are equal), to
//! 1e-9 of the stress scale. The hydrostatic phase of a triaxial path takes a fifth of the
//! steps (at least 50), at the same time step, with the pressure raised linearly.

use serde::{Deserialize, Serialize};

use crate::material::{self, Material};
use crate::scenario::{
    find_document, invalid, non_negative, positive, read_document, MaterialSection, ScenarioError,
};
use crate::Mat3;

/// The built-in material-point cases: (name, TOML text).
pub const BUILT_IN: &[(&str, &str)] = &[
    (
        "bcj-4340-tension",
        include_str!("../scenarios/bcj-4340-tension.toml"),
    ),
    (
        "bcj-4340-shear",
        include_str!("../scenarios/bcj-4340-shear.toml"),
    ),
    (
        "kcc-unconfined-compression",
        include_str!("../scenarios/kcc-unconfined-compression.toml"),
    ),
    (
        "kcc-unconfined-tension",
        include_str!("../scenarios/kcc-unconfined-tension.toml"),
    ),
    (
        "kcc-triaxial-50",
        include_str!("../scenarios/kcc-triaxial-50.toml"),
    ),
];

/// A material-point file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointFile {
    /// One line saying what the case shows.
    #[serde(default)]
    pub description: String,
    /// Temperature of the point at the start (K, default 293).
    #[serde(default = "default_temperature")]
    pub temperature: f64,
    /// The material.
    pub material: MaterialSection,
    /// The deformation path.
    pub path: PathSection,
}

fn default_temperature() -> f64 {
    293.0
}

/// The kinds of path.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PathKind {
    /// Axial strain rate, lateral stresses zero.
    UniaxialStress,
    /// Axial strain rate, lateral strains zero.
    UniaxialStrain,
    /// Hydrostatic compression to the confinement, then axial compression at that lateral
    /// stress.
    Triaxial,
    /// Simple shear, L_xy = γ̇.
    SimpleShear,
}

/// Tension or compression.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Direction {
    /// Axial extension.
    #[default]
    Tension,
    /// Axial shortening.
    Compression,
}

/// A deformation path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathSection {
    /// The kind of path.
    pub kind: PathKind,
    /// Tension or compression (default tension; triaxial paths compress).
    #[serde(default)]
    pub direction: Direction,
    /// Magnitude of the axial (or shear) strain rate (1/s).
    pub strain_rate: f64,
    /// Magnitude of the final axial (or shear) strain.
    pub final_strain: f64,
    /// The confining pressure of a triaxial path (Pa, default 0).
    #[serde(default)]
    pub confinement: f64,
    /// Number of steps of the axial (or shear) part (default 2000).
    #[serde(default = "default_steps")]
    pub steps: usize,
    /// The characteristic length the point stands for (m): a material with a crack band
    /// softens as a band of this width does (none: the law alone, without its crack band).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length: Option<f64>,
}

fn default_steps() -> usize {
    2000
}

/// A material-point case ready to run.
#[derive(Clone, Debug)]
pub struct Case {
    /// The parsed file.
    pub file: PointFile,
    /// The material it builds.
    pub material: Material,
    /// Its name.
    pub name: String,
    /// Where it came from, for messages.
    pub source: String,
}

/// Loads a built-in case by name or a file, with `--set` overrides, and checks it.
pub fn load(name_or_file: &str, overrides: &[String]) -> Result<Case, ScenarioError> {
    let (text, source, name) = find_document(name_or_file, BUILT_IN, "built-in material case")?;
    parse(&text, &source, &name, overrides)
}

/// Parses and checks material-point text; `source` names it in messages.
pub fn parse(
    text: &str,
    source: &str,
    name: &str,
    overrides: &[String],
) -> Result<Case, ScenarioError> {
    let (file, _, source) = read_document::<PointFile>(text, source, overrides)?;
    let material = file.material.check(&source, "material.")?;
    let invalid = |field: &str, reason: String| invalid(&source, field, &reason);
    let positive = |field: &str, v: f64| positive(&source, field, v);
    positive("temperature", file.temperature)?;
    let p = &file.path;
    positive("path.strain_rate", p.strain_rate)?;
    positive("path.final_strain", p.final_strain)?;
    if let Some(length) = p.length {
        positive("path.length", length)?;
    }
    if p.steps == 0 {
        return Err(invalid("path.steps", "must be at least 1".into()));
    }
    if p.steps > 10_000_000 {
        return Err(invalid(
            "path.steps",
            format!("{} is more than the 10,000,000 a point run takes", p.steps),
        ));
    }
    match p.kind {
        PathKind::Triaxial => {
            non_negative(&source, "path.confinement", p.confinement)?;
            if p.direction != Direction::Compression {
                return Err(invalid(
                    "path.direction",
                    "a triaxial path compresses: give direction = \"compression\"".into(),
                ));
            }
        }
        _ if p.confinement != 0.0 => {
            return Err(invalid(
                "path.confinement",
                "only a triaxial path takes a confinement".into(),
            ))
        }
        _ => {}
    }
    Ok(Case {
        file,
        material,
        name: name.to_string(),
        source,
    })
}

/// One row of a point run.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Time (s).
    pub time: f64,
    /// Axial (xx) logarithmic strain.
    pub axial_strain: f64,
    /// Axial (xx) Cauchy stress (Pa).
    pub axial_stress: f64,
    /// Lateral (yy) logarithmic strain.
    pub lateral_strain: f64,
    /// Lateral (yy) stress (Pa).
    pub lateral_stress: f64,
    /// Shear strain γ = 2 ∫ D_xy dt.
    pub shear_strain: f64,
    /// Shear (xy) stress (Pa).
    pub shear_stress: f64,
    /// Pressure −tr σ / 3 (Pa).
    pub pressure: f64,
    /// Von Mises stress (Pa).
    pub von_mises: f64,
    /// The material's history variables, in [`Material::variables`] order.
    pub history: Vec<f64>,
}

/// Why a point run stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DriverError {
    /// The lateral stress condition could not be met.
    #[error(
        "step {step} (t = {time:.6e} s): the lateral stress condition could not be met (residual {residual:.3e} Pa)"
    )]
    Lateral {
        /// The step.
        step: usize,
        /// Its time.
        time: f64,
        /// The lateral stress left over.
        residual: f64,
    },
    /// The axial stress jumped by more than ten times what elastic loading gives over the
    /// step: the material softens faster than its lateral unloading can follow, and no state
    /// near the last one meets the lateral stress condition (a snap-back of the material
    /// point).
    #[error(
        "step {step} (t = {time:.6e} s): the point lost equilibrium: the axial stress would jump from {from:.4e} Pa to {to:.4e} Pa in one step (no lateral strain rate near the last one meets the lateral stress condition: the softening outruns elastic unloading)"
    )]
    SnapBack {
        /// The step.
        step: usize,
        /// Its time.
        time: f64,
        /// The axial stress before (Pa).
        from: f64,
        /// The axial stress the solve landed on (Pa).
        to: f64,
    },
    /// A stress or history value stopped being finite.
    #[error("step {step} (t = {time:.6e} s): the stress is not finite")]
    NotFinite {
        /// The step.
        step: usize,
        /// Its time.
        time: f64,
    },
}

/// The state of the point.
#[derive(Clone, Debug)]
struct Point {
    step: usize,
    sigma: Mat3,
    history: Vec<f64>,
    strain: Mat3,
    time: f64,
}

impl Point {
    fn row(&self) -> Row {
        Row {
            time: self.time,
            axial_strain: self.strain[(0, 0)],
            axial_stress: self.sigma[(0, 0)],
            lateral_strain: self.strain[(1, 1)],
            lateral_stress: self.sigma[(1, 1)],
            shear_strain: 2.0 * self.strain[(0, 1)],
            shear_stress: self.sigma[(0, 1)],
            pressure: material::pressure(&self.sigma) + 0.0,
            von_mises: material::von_mises(&self.sigma),
            history: self.history.clone(),
        }
    }
}

/// Runs a case: the first row is the initial state, then one row per step.
/// On a failure the rows so far come back with the error.
pub fn run(case: &Case) -> (Vec<Row>, Option<DriverError>) {
    let m = &case.material;
    let p = &case.file.path;
    let mut history = vec![0.0; m.variables().len()];
    m.initial_history(&mut history, case.file.temperature);
    let mut point = Point {
        step: 0,
        sigma: Mat3::zeros(),
        history,
        strain: Mat3::zeros(),
        time: 0.0,
    };
    let sign = match p.direction {
        Direction::Tension => 1.0,
        Direction::Compression => -1.0,
    };
    let dt = p.final_strain / (p.strain_rate * p.steps as f64);
    let rate = sign * p.strain_rate;
    let (lambda, mu) = m.elastic().lame();
    let bulk = lambda + 2.0 / 3.0 * mu;
    let mut rows = vec![point.row()];
    let mut advance = |point: &mut Point, d: Mat3, w: Mat3| -> Result<(), DriverError> {
        point.step += 1;
        m.update_with_length(&mut point.sigma, &mut point.history, &d, &w, dt, p.length);
        point.strain += d * dt;
        point.time += dt;
        if !(point.sigma.iter().all(|x| x.is_finite())
            && point.history.iter().all(|x| x.is_finite()))
        {
            return Err(DriverError::NotFinite {
                step: point.step,
                time: point.time,
            });
        }
        rows.push(point.row());
        Ok(())
    };
    let result = (|| {
        match p.kind {
            PathKind::UniaxialStrain => {
                for _ in 0..p.steps {
                    advance(&mut point, diagonal(rate, 0.0), Mat3::zeros())?;
                }
            }
            PathKind::SimpleShear => {
                let mut l = Mat3::zeros();
                l[(0, 1)] = p.strain_rate;
                let d = 0.5 * (l + l.transpose());
                let w = 0.5 * (l - l.transpose());
                for _ in 0..p.steps {
                    advance(&mut point, d, w)?;
                }
            }
            PathKind::UniaxialStress | PathKind::Triaxial => {
                let confinement = p.confinement;
                let mut lateral = -0.5 * rate;
                if p.kind == PathKind::Triaxial && confinement > 0.0 {
                    let ramp = (p.steps / 5).max(50);
                    let mut iso = -confinement / (3.0 * bulk * ramp as f64 * dt);
                    for k in 1..=ramp {
                        let target = -confinement * k as f64 / ramp as f64;
                        iso = solve(m, &point, (dt, p.length), iso, target, bulk, |x| {
                            diagonal(x, x)
                        })
                        .map_err(|residual| DriverError::Lateral {
                            step: point.step + 1,
                            time: point.time,
                            residual,
                        })?;
                        advance(&mut point, diagonal(iso, iso), Mat3::zeros())?;
                    }
                }
                let young = m.elastic().youngs_modulus;
                for _ in 0..p.steps {
                    lateral = solve(
                        m,
                        &point,
                        (dt, p.length),
                        lateral,
                        -confinement,
                        bulk,
                        |x| diagonal(rate, x),
                    )
                    .map_err(|residual| DriverError::Lateral {
                        step: point.step + 1,
                        time: point.time,
                        residual,
                    })?;
                    let (mut sigma, mut history) = (point.sigma, point.history.clone());
                    let d = diagonal(rate, lateral);
                    m.update_with_length(
                        &mut sigma,
                        &mut history,
                        &d,
                        &Mat3::zeros(),
                        dt,
                        p.length,
                    );
                    let (from, to) = (point.sigma[(0, 0)], sigma[(0, 0)]);
                    if (to - from).abs() > 10.0 * young * (rate * dt).abs() {
                        return Err(DriverError::SnapBack {
                            step: point.step + 1,
                            time: point.time + dt,
                            from,
                            to,
                        });
                    }
                    advance(&mut point, d, Mat3::zeros())?;
                }
            }
        }
        Ok(())
    })();
    (rows, result.err())
}

fn diagonal(axial: f64, lateral: f64) -> Mat3 {
    Mat3::from_diagonal(&crate::Vec3::new(axial, lateral, lateral))
}

/// The lateral rate x at which the lateral stress after a step (of `dt`, at a point of
/// characteristic length `length`) from `point` with rate of deformation `d(x)` equals
/// `target`: Newton's method with a finite-difference slope, safeguarded by bisection once a
/// bracket is known. `Err` carries the residual left.
fn solve(
    m: &Material,
    point: &Point,
    (dt, length): (f64, Option<f64>),
    guess: f64,
    target: f64,
    bulk: f64,
    d: impl Fn(f64) -> Mat3,
) -> Result<f64, f64> {
    let after = |x: f64| {
        let mut sigma = point.sigma;
        let mut history = point.history.clone();
        m.update_with_length(&mut sigma, &mut history, &d(x), &Mat3::zeros(), dt, length);
        sigma
    };
    let lateral = |x: f64| after(x)[(1, 1)] - target;
    // The stress scale of the step: its start, its target and its first trial.
    let scale = point
        .sigma
        .norm()
        .max(target.abs())
        .max(after(guess).norm())
        .max(1.0);
    let tolerance = 1e-9 * scale;
    // A rate that moves the lateral stress by the scale in one elastic step.
    let span = scale / (bulk * dt);
    let mut x = guess;
    let mut r = lateral(x);
    // The last (rate, residual) seen on each side of the target.
    let mut below: Option<(f64, f64)> = None;
    let mut above: Option<(f64, f64)> = None;
    for _ in 0..200 {
        if r.abs() <= tolerance {
            return Ok(x);
        }
        if r < 0.0 {
            below = Some((x, r));
        } else {
            above = Some((x, r));
        }
        let h = 1e-7 * span.max(x.abs());
        let slope = (lateral(x + h) - r) / h;
        let newton = if slope > 0.0 { x - r / slope } else { f64::NAN };
        x = match (below, above) {
            (Some((lo, _)), Some((hi, _))) => {
                let (a, b) = if lo < hi { (lo, hi) } else { (hi, lo) };
                if newton > a && newton < b {
                    newton
                } else {
                    0.5 * (a + b)
                }
            }
            // No bracket yet: a Newton step, or a step of a span towards the target.
            _ if newton.is_finite() => newton,
            _ => x - r.signum() * span,
        };
        r = lateral(x);
    }
    if r.abs() <= tolerance {
        Ok(x)
    } else {
        Err(r)
    }
}

/// The CSV header: the fixed columns, then the material's variables.
pub fn csv_header(m: &Material) -> String {
    let mut columns = vec![
        "time",
        "axial_strain",
        "axial_stress",
        "lateral_strain",
        "lateral_stress",
        "shear_strain",
        "shear_stress",
        "pressure",
        "von_mises",
    ];
    columns.extend(m.variables());
    columns.join(",")
}

/// One CSV line of a row.
pub fn csv_line(row: &Row) -> String {
    let mut values = vec![
        row.time,
        row.axial_strain,
        row.axial_stress,
        row.lateral_strain,
        row.lateral_stress,
        row.shear_strain,
        row.shear_stress,
        row.pressure,
        row.von_mises,
    ];
    values.extend(&row.history);
    values
        .iter()
        // + 0.0 writes −0 as 0.
        .map(|v| format!("{:.9e}", v + 0.0))
        .collect::<Vec<_>>()
        .join(",")
}

/// The (strain, stress) pair a path is read by: shear for simple shear, axial otherwise.
pub fn response(kind: PathKind, row: &Row) -> (f64, f64) {
    match kind {
        PathKind::SimpleShear => (row.shear_strain, row.shear_stress),
        _ => (row.axial_strain, row.axial_stress),
    }
}

/// The peak of a run: the row of largest |stress| of [`response`].
pub fn peak(kind: PathKind, rows: &[Row]) -> Option<&Row> {
    rows.iter().max_by(|a, b| {
        let (sa, sb) = (response(kind, a).1.abs(), response(kind, b).1.abs());
        sa.total_cmp(&sb)
    })
}

/// Writes the rows as CSV.
pub fn write_csv(path: &std::path::Path, case: &Case, rows: &[Row]) -> std::io::Result<()> {
    use std::io::Write;
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(out, "{}", csv_header(&case.material))?;
    for row in rows {
        writeln!(out, "{}", csv_line(row))?;
    }
    out.flush()
}

/// Draws the response (stress against strain) and, beside it, the variable that tracks
/// failure (damage, else the effective plastic strain) against the same strain.
pub fn write_chart(
    path: &std::path::Path,
    case: &Case,
    rows: &[Row],
) -> Result<(), crate::chart::ChartError> {
    use crate::chart::{Panel, Series};
    let kind = case.file.path.kind;
    let (strain, stress) = match kind {
        PathKind::SimpleShear => ("shear strain γ", "shear stress σ_xy (MPa)"),
        _ => ("axial strain", "axial stress σ_xx (MPa)"),
    };
    let mut panels = vec![Panel {
        title: case.name.clone(),
        x_label: strain.into(),
        y_label: stress.into(),
        series: vec![Series {
            label: String::new(),
            points: rows
                .iter()
                .map(|r| {
                    let (e, s) = response(kind, r);
                    (e, s / 1e6)
                })
                .collect(),
            ..Series::default()
        }],
        ..Panel::default()
    }];
    let variable = ["damage", "plastic_strain"]
        .into_iter()
        .find_map(|v| case.material.variable(v).map(|k| (v, k)));
    if let Some((name, k)) = variable {
        panels.push(Panel {
            title: name.replace('_', " "),
            x_label: strain.into(),
            y_label: name.into(),
            series: vec![Series {
                label: String::new(),
                points: rows
                    .iter()
                    .map(|r| (response(kind, r).0, r.history[k]))
                    .collect(),
                ..Series::default()
            }],
            ..Panel::default()
        });
    }
    crate::chart::draw(path, &panels, 1400, 560)
}

/// A few lines on a run: the peak, the end state and every variable at the end.
pub fn summary(case: &Case, rows: &[Row], error: Option<&DriverError>) -> String {
    let kind = case.file.path.kind;
    let mut text = String::new();
    if let Some(p) = peak(kind, rows) {
        let (e, s) = response(kind, p);
        text += &format!(
            "  peak stress {:.4} MPa at strain {:.5} (t = {:.4e} s)\n",
            s / 1e6,
            e,
            p.time
        );
    }
    if let Some(last) = rows.last() {
        let (e, s) = response(kind, last);
        text += &format!(
            "  end: strain {:.5}, stress {:.4} MPa, pressure {:.4} MPa, von Mises {:.4} MPa\n",
            e,
            s / 1e6,
            last.pressure / 1e6,
            last.von_mises / 1e6
        );
        let vars: Vec<String> = case
            .material
            .variables()
            .iter()
            .zip(&last.history)
            .map(|(n, v)| format!("{n} {v:.5e}"))
            .collect();
        if !vars.is_empty() {
            text += &format!("  variables at the end: {}\n", vars.join(", "));
        }
    }
    if let Some(e) = error {
        text += &format!("  stopped: {e}\n");
    }
    text
}
