//! Re-based RK points: stencils built on the current configuration, so that a fully converted
//! point (R = 1) follows the material instead of the reference mesh (`docs/method.md#rebasing`).
//!
//! A point whose deformation since its last basis passes a tolerance gets, at that step:
//!
//! - kernels centred on its neighbours' current positions, with the supports of the current
//!   nodal spacing ([`crate::rk::supports_at`]), its neighbours found afresh among them in a
//!   fixed order ([`crate::rk::Neighbours`]);
//! - a point stencil of direct RK derivatives at its current position, g_IJ = ∇φ_J(x_I),
//!   corrected so that the integration constraint holds ([`correct`]);
//! - sub-cells that are stress points: slot k of the point (one per adjacent element, as
//!   before) samples ∇φ_J at x_k = x_I + ½ (x̄_e − x_I), x̄_e the current centroid of the
//!   element; the sub-cell stabilization acts on the difference of the rates there and at the
//!   point, as it did on the octants' (the stress points of Dyka, Randles & Ingel, IJNME 40
//!   (1997) 2325–2341, with the sub-domain stabilization of Puso et al. 2008). The element
//!   only says in which direction the body lies from the point; no octant is integrated, so
//!   an element that tangles cannot invert a sub-cell;
//! - the volume it has now, v = J V (J the point's det F since its last basis).
//!
//! Or, with [`Integration::SmoothingDomains`], sub-cells that are boxes of the current
//! configuration, averaged by the divergence theorem, and the point row their mean (the
//! comparison that keeps stress points the default: `docs/decisions.md#rebase-integration`).
//!
//! The rows are built on nodal values and composed with Λ ([`Rebuilt::compose`]), so they act
//! on the same vector as every other point's, the RK coefficients, and Λ does not change. The
//! deformation gradient a row measures is then the one since the reset, F_r (the identity at
//! the reset, whatever the coefficients), and the point's F is F_r F_reset. Stresses, history
//! and the sub-cell stresses stay where they are.
//!
//! # The integration constraint
//!
//! Direct nodal derivatives fail the Galerkin patch test (Chen, Wu, Yoon & You, IJNME 50
//! (2001) 435–466). The variationally consistent correction of Chen, Hillman & Rüter (IJNME 95
//! (2013) 387–418) adds to the test-function gradients what makes Σ_I v_I g_IJ equal the
//! boundary term; here it is added to the stencil itself, in a form that keeps linear
//! consistency at every point:
//!
//! g_IJ = ∇φ_J(x_I) + w_IJ (ξ_J − ℓ_I[ξ](x_J)),
//!
//! w_IJ the kernel weight, ℓ_I[ξ] the linear function fitted to ξ by weighted least squares
//! over the point's neighbours. The correction is orthogonal to every linear field at every
//! point (the patch test still holds) and the ξ_J solve one sparse symmetric system,
//! Σ_I v_I w_IJ (ξ_J − ℓ_I[ξ](x_J)) = b_J − Σ_I v_I ∇φ_J(x_I), by conjugate gradients. The
//! target b_J needs no surface: a re-basing keeps the nodal forces of every uniform stress as
//! the previous stencils gave them (`crate::solver`'s re-basing phase computes it). Where the
//! previous stencils passed the Galerkin patch test (reference SCNI on a homogeneous
//! deformation), the new ones do. Where meeting the target exactly would make a point row
//! steeper than [`STEEPEST_ROW`] of its support length (a few re-based points at a crater's
//! wall), the constraint is relaxed to a least-squares balance ([`correct`]).

use std::collections::BTreeMap;

use rayon::prelude::*;

use crate::rk::{kernel, IllConditioned, Neighbours};
use crate::{Mat3, Vec3};

/// A stencil column: a node and the image of it it stands for (0: the node itself,
/// [`crate::symmetry`]).
pub type Column = (usize, u8);

/// Default tolerance on the logarithmic principal stretch since a point's last basis
/// (`solver.rebase_strain`): a basis carried through 0.55 still keeps a block's lowest modes
/// within 15 % of Gauss FE, through 1.2 it does not (`docs/decisions.md#rebasing`).
pub const DEFAULT_STRAIN: f64 = 0.4;

/// The share of the stabilization α that a re-based point's stress-point sub-cells carry: a
/// stress point samples the gradient where an octant averages it, and at the full α the lowest
/// modes of a free re-based 4 × 4 × 4-node block are up to 20 % stiffer than 2 × 2 × 2-Gauss
/// FE on the same nodes; shares from about 0.55 to 0.85 keep them within 15 %, with the
/// reference's shapes, after stretch 1.5 with shear 0.5 (`docs/decisions.md#rebasing`).
pub const STRESS_POINT_STABILIZATION: f64 = 0.65;

/// How a re-based point's point row and sub-cells are integrated
/// (`solver.rebase_integration`; the comparison is `docs/decisions.md#rebase-integration`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integration {
    /// Direct RK derivatives at the point, corrected for the integration constraint, and
    /// sub-cells that are stress points halfway to the current element centroids (a
    /// variationally consistent nodal integration with a cell-free stabilization).
    #[default]
    StressPoints,
    /// Smoothing domains of the current configuration: each slot's sub-cell is a box with a
    /// corner at the point, along the principal axes of the point's current support and
    /// towards its element's current centroid, with its share of the point's volume; its
    /// gradient is the divergence-theorem average over the box (one point per face), and the
    /// point row is the volume-weighted mean of its boxes', then corrected like the other.
    SmoothingDomains,
}

impl Integration {
    /// The share of the stabilization α its sub-cells carry.
    pub fn stabilization_share(self) -> f64 {
        match self {
            Integration::StressPoints => STRESS_POINT_STABILIZATION,
            Integration::SmoothingDomains => SMOOTHING_DOMAIN_STABILIZATION,
        }
    }

    /// What its sub-cells are called in a diagnostic.
    pub fn sub_cell(self) -> &'static str {
        match self {
            Integration::StressPoints => "stress point",
            Integration::SmoothingDomains => "smoothing domain",
        }
    }
}

/// The share of α that smoothing-domain sub-cells carry: a box averages the gradient over its
/// volume as an octant does, so the octants' full α. No share from 0.65 to 3 passes the
/// spurious-mode test (`docs/decisions.md#rebase-integration`).
pub const SMOOTHING_DOMAIN_STABILIZATION: f64 = 1.0;

/// Where slot k of a re-based point integrates (`None` in [`rebuild`]: a dead slot).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sample {
    /// A stress point: the gradients at this position.
    Point(Vec3),
    /// A smoothing box: its centre and its three edges (each a vector along the box; the box
    /// is centre ± ½ edge along each), its gradient ∮ φ n dA / |box| by one point per face.
    Box(Vec3, [Vec3; 3]),
}

impl Sample {
    /// The smoothing box of a slot of the point at `x` towards `centroid` with volume
    /// `volume`: edges along the principal axes `axes` (columns, orthonormal) in proportion to
    /// `semi_axes`, each pointing to the side of `x` where `centroid` lies, scaled so that the
    /// box holds `volume`.
    pub fn smoothing_box(
        x: Vec3,
        centroid: Vec3,
        volume: f64,
        (axes, semi_axes): (&Mat3, Vec3),
    ) -> Sample {
        let scale = (volume / semi_axes.product()).cbrt();
        let edges: [Vec3; 3] =
            std::array::from_fn(|a| scale * semi_axes[a] * axes.column(a).into_owned());
        let towards = axes.transpose() * (centroid - x);
        let edges: [Vec3; 3] = std::array::from_fn(|a| {
            if towards[a] < 0.0 {
                -edges[a]
            } else {
                edges[a]
            }
        });
        Sample::Box(x + 0.5 * (edges[0] + edges[1] + edges[2]), edges)
    }
}

/// The basis of a re-based point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Basis {
    /// The point's deformation gradient at its last reset, F_reset.
    pub def_grad: Mat3,
    /// Its inverse.
    pub inverse: Mat3,
    /// The point's kernel support at its last reset (the current spacing then).
    pub support: crate::rk::Support,
    /// 1 / ‖g‖ at its last reset, ‖g‖ = (Σ_J |g_IJ|²)^½ the largest over its point and
    /// sub-cell rows (m): the length its stiffness acts over, for the time step.
    pub gradient_length: f64,
    /// 2 (m_J / (ρ G_J))^½, the least over the columns J of its point and sub-cell rows, G_J
    /// the Gershgorin sum of the re-based rows on J (m): the length their assembled stiffness
    /// acts over, for the time step, as of the last re-basing of any point
    /// ([`crate::solver`]'s re-basing phase, `docs/decisions.md#rebase-step`).
    pub column_length: f64,
    /// Resets so far.
    pub resets: u32,
}

/// The largest logarithmic principal stretch of `f`, max(ln λ_max, −ln λ_min): the strain
/// measure that starts a reset.
pub fn log_stretch(f: &Mat3) -> f64 {
    let (low, high) = crate::material::symmetric_extremes(&(f.transpose() * f));
    if low.is_nan() || low <= 0.0 {
        return f64::INFINITY;
    }
    (0.5 * high.ln()).max(-0.5 * low.ln())
}

/// A point's stencils on the current configuration, before the correction.
#[derive(Clone, Debug)]
pub struct Rebuilt {
    /// The point.
    pub point: usize,
    /// Its volume now (m³).
    pub volume: f64,
    /// The basis scale of its kernels (its support's reach).
    scale: Vec3,
    /// The point's entries: column, gradient weight, kernel weight, the column's position
    /// (the nodal one, then its coefficient once [`Rebuilt::compose`]d).
    entries: Vec<(Column, Vec3, f64, Vec3)>,
    /// Its sub-cells' rows (empty for a dead slot).
    pub cells: Vec<Vec<(Column, Vec3)>>,
    /// The nodes whose kernels cover the point.
    pub kernel_neighbours: usize,
}

impl Rebuilt {
    /// 1 / ‖g‖, the largest norm (Σ_J |g_J|²)^½ over the point's row and its sub-cells' rows
    /// ([`Basis::gradient_length`]).
    pub fn gradient_length(&self) -> f64 {
        let norm = |row: &mut dyn Iterator<Item = Vec3>| row.map(|g| g.norm_squared()).sum::<f64>();
        let largest = self
            .cells
            .iter()
            .map(|c| norm(&mut c.iter().map(|e| e.1)))
            .fold(norm(&mut self.entries.iter().map(|e| e.1)), f64::max);
        1.0 / largest.sqrt()
    }

    /// The point's stencil row.
    pub fn point_row(&self) -> impl Iterator<Item = (Column, Vec3)> + '_ {
        self.entries.iter().map(|&(c, g, _, _)| (c, g))
    }

    /// The rows, which act on nodal values, turned into rows on the RK coefficients d, the
    /// vector every stencil acts on: with u_J = Σ_K Λ_JK d_K (`lambda(J)`: row J of Λ, on nodes
    /// and on mirror images of nodes), a row g on nodal values is the row Σ_J g_J Λ_JK on the
    /// coefficients. An entry's kernel weight spreads the same way (|Λ_JK| w_J), and its
    /// position becomes its column's coefficient (`position`), so the correction's linear fit
    /// is over the fields the coefficients of a linear field make. A re-basing leaves Λ as it
    /// is: the other points' coefficients, and the deformation their rows measure, do not
    /// jump.
    pub fn compose<'m>(
        &mut self,
        lambda: impl Fn(usize) -> (&'m [(usize, f64)], &'m [(usize, u8, f64)]),
        position: impl Fn(Column) -> Vec3,
    ) {
        let spread = |(j, image): Column, add: &mut dyn FnMut(Column, f64)| {
            let (nodes, images) = lambda(j);
            for &(k, l) in nodes {
                add((k, image), l);
            }
            for &(k, mirror, l) in images {
                add((k, image ^ mirror), l);
            }
        };
        let mut point: BTreeMap<Column, (Vec3, f64)> = BTreeMap::new();
        for &(c, g, w, _) in &self.entries {
            spread(c, &mut |k, l| {
                let e = point.entry(k).or_insert((Vec3::zeros(), 0.0));
                e.0 += l * g;
                e.1 += l.abs() * w;
            });
        }
        self.entries = point
            .into_iter()
            .filter(|(_, (_, w))| *w > 0.0)
            .map(|(c, (g, w))| (c, g, w, position(c)))
            .collect();
        for cell in &mut self.cells {
            let mut row: BTreeMap<Column, Vec3> = BTreeMap::new();
            for &(c, g) in cell.iter() {
                spread(c, &mut |k, l| {
                    *row.entry(k).or_insert_with(Vec3::zeros) += l * g
                });
            }
            *cell = row
                .into_iter()
                .filter(|(_, g)| *g != Vec3::zeros())
                .collect();
        }
    }
}

/// The stencils of the point at `x` with volume `volume` (its basis scale `scale`) on the
/// current configuration `neighbours`, integrated as its `samples` say (stress points or
/// smoothing boxes, [`Integration`]; `None`: a dead slot); `keep` says which nodes the point
/// is linked to, `reach` how far beyond its support a column may lie and still take part in
/// the correction ([`correct`]).
///
/// Stress points: the point's direct RK gradients, and at each sample the gradients there; a
/// sample whose moment matrix cannot be inverted gets the point's gradients (its slot
/// stabilizes nothing), and the point's own is an error. Smoothing domains: each box's
/// gradient by the divergence theorem, the point's row their volume-weighted mean; a box
/// whose face values cannot be had gets that mean, and an error only if no box can.
pub fn rebuild(
    neighbours: &Neighbours,
    point: usize,
    (x, volume, scale, reach): (Vec3, f64, Vec3, f64),
    samples: &[Option<Sample>],
    keep: impl Fn(usize) -> bool,
) -> Result<Rebuilt, IllConditioned> {
    let keep = |c: usize| keep(neighbours.source(c).0);
    let ((entries, cells), kernel_neighbours) = if samples
        .iter()
        .flatten()
        .all(|s| matches!(s, Sample::Point(_)))
    {
        stress_point_rows(neighbours, (x, scale), samples, keep)?
    } else {
        smoothing_domain_rows(neighbours, (x, scale, reach), samples, keep)?
    };
    Ok(Rebuilt {
        point,
        volume,
        scale,
        kernel_neighbours,
        entries,
        cells,
    })
}

/// A point's entries (column, gradient, kernel weight, position) and its sub-cells' rows.
type Rows = (Vec<(Column, Vec3, f64, Vec3)>, Vec<Vec<(Column, Vec3)>>);

/// [`rebuild`]'s rows with stress points: the direct gradients at the point and at each
/// sample (`keep` on candidates), and the count of the nodes whose kernels cover the point.
fn stress_point_rows(
    neighbours: &Neighbours,
    (x, scale): (Vec3, Vec3),
    samples: &[Option<Sample>],
    keep: impl Fn(usize) -> bool + Copy,
) -> Result<(Rows, usize), IllConditioned> {
    let (mut near, mut phi, mut grad) = (Vec::new(), Vec::new(), Vec::new());
    neighbours.shape_functions(x, scale, keep, &mut near, &mut phi, &mut grad)?;
    let entries: Vec<(Column, Vec3, f64, Vec3)> = near
        .iter()
        .zip(&grad)
        .map(|(&c, &g)| {
            let (position, support) = neighbours.candidate(c);
            (
                neighbours.source(c),
                g,
                kernel(x - position, support).0,
                position,
            )
        })
        .filter(|&(_, _, w, _)| w > 0.0)
        .collect();
    let own: Vec<(Column, Vec3)> = entries.iter().map(|&(c, g, _, _)| (c, g)).collect();
    let cells = samples
        .iter()
        .map(|sample| {
            let Some(Sample::Point(at)) = *sample else {
                return Vec::new();
            };
            match neighbours.shape_functions(at, scale, keep, &mut near, &mut phi, &mut grad) {
                Ok(()) => near
                    .iter()
                    .zip(&grad)
                    .filter(|(_, g)| **g != Vec3::zeros())
                    .map(|(&c, &g)| (neighbours.source(c), g))
                    .collect(),
                Err(_) => own.clone(),
            }
        })
        .collect();
    let count = entries.len();
    Ok(((entries, cells), count))
}

/// [`rebuild`]'s rows with smoothing domains: each box's divergence-theorem gradient, the
/// point row their volume-weighted mean (entries weighted by the kernel enlarged `reach`
/// times, so columns only the faces reach take part in the correction), and the count of the
/// nodes whose kernels cover the point.
fn smoothing_domain_rows(
    neighbours: &Neighbours,
    (x, scale, reach): (Vec3, Vec3, f64),
    samples: &[Option<Sample>],
    keep: impl Fn(usize) -> bool + Copy,
) -> Result<(Rows, usize), IllConditioned> {
    let (mut near, mut phi) = (Vec::new(), Vec::new());
    // Column → (gradient, a candidate that stands for it), per box, then their mean.
    let mut boxes: Vec<Option<BTreeMap<Column, (Vec3, usize)>>> = Vec::new();
    let mut weights = Vec::new();
    let mut failure = None;
    for sample in samples {
        let Some(Sample::Box(centre, edges)) = *sample else {
            boxes.push(None);
            weights.push(0.0);
            continue;
        };
        let mut row: BTreeMap<Column, (Vec3, usize)> = BTreeMap::new();
        let mut faces = || -> Result<(), IllConditioned> {
            for edge in edges {
                let along = edge / edge.norm_squared();
                for side in [1.0, -1.0] {
                    let at = centre + 0.5 * side * edge;
                    neighbours.shape_values(at, scale, keep, &mut near, &mut phi)?;
                    for (&c, &value) in near.iter().zip(&phi) {
                        let e = row
                            .entry(neighbours.source(c))
                            .or_insert((Vec3::zeros(), c));
                        e.0 += side * value * along;
                    }
                }
            }
            Ok(())
        };
        match faces() {
            Ok(()) => {
                boxes.push(Some(row));
                weights.push(edges[0].dot(&edges[1].cross(&edges[2])).abs());
            }
            Err(e) => {
                failure = Some(e);
                boxes.push(None);
                weights.push(0.0);
            }
        }
    }
    let total: f64 = weights.iter().sum();
    if total <= 0.0 {
        return Err(failure.unwrap_or(IllConditioned {
            point: x,
            neighbours: 0,
            condition: f64::INFINITY,
        }));
    }
    let mut mean: BTreeMap<Column, (Vec3, usize)> = BTreeMap::new();
    for (row, w) in boxes.iter().zip(&weights) {
        for (&c, &(g, candidate)) in row.iter().flatten() {
            mean.entry(c).or_insert((Vec3::zeros(), candidate)).0 += (w / total) * g;
        }
    }
    let entries: Vec<(Column, Vec3, f64, Vec3)> = mean
        .iter()
        .map(|(&c, &(g, candidate))| {
            let (position, support) = neighbours.candidate(candidate);
            let w = crate::rk::cubic_spline(support.z(x - position) / reach).0;
            (c, g, w, position)
        })
        .filter(|&(_, g, w, _)| w > 0.0 || g != Vec3::zeros())
        .collect();
    let kernel_neighbours = mean
        .values()
        .filter(|&&(_, candidate)| {
            let (position, support) = neighbours.candidate(candidate);
            kernel(x - position, support).0 > 0.0
        })
        .count();
    let own: Vec<(Column, Vec3)> = entries.iter().map(|&(c, g, _, _)| (c, g)).collect();
    let cells = samples
        .iter()
        .zip(&boxes)
        .map(|(sample, row)| match (sample, row) {
            (None, _) => Vec::new(),
            (Some(_), None) => own.clone(),
            (Some(_), Some(row)) => row
                .iter()
                .filter(|(_, (g, _))| *g != Vec3::zeros())
                .map(|(&c, &(g, _))| (c, g))
                .collect(),
        })
        .collect();
    Ok(((entries, cells), kernel_neighbours))
}

/// What the correction of one point needs: its columns (indices into the solve's unknowns),
/// weights, scaled basis vectors and the inverse of its weighted moment matrix.
struct Fit {
    columns: Vec<usize>,
    weights: Vec<f64>,
    basis: Vec<nalgebra::Vector4<f64>>,
    inverse: nalgebra::Matrix4<f64>,
    volume: f64,
}

impl Fit {
    /// The residual of ξ after the weighted linear fit, w_c (ξ_c − ℓ(x_c)), per entry.
    fn residual(&self, xi: &[Vec3]) -> Vec<Vec3> {
        let mut moments = nalgebra::Matrix4x3::<f64>::zeros();
        for ((&c, &w), h) in self.columns.iter().zip(&self.weights).zip(&self.basis) {
            moments += w * h * xi[c].transpose();
        }
        let a = self.inverse * moments;
        self.columns
            .iter()
            .zip(&self.weights)
            .zip(&self.basis)
            .map(|((&c, &w), h)| w * (xi[c] - a.transpose() * h))
            .collect()
    }
}

/// How the correction's solve went.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Correction {
    /// Conjugate-gradient iterations.
    pub iterations: usize,
    /// The integration constraint's largest residual after the solve, relative to the
    /// largest target entry.
    pub residual: f64,
    /// The relaxation μ the solve took (0: the constraint held as far as it can be reached;
    /// infinite: no correction), see [`correct`].
    pub relaxation: f64,
}

/// The steepest point row a correction may make: its length 1/‖g‖ (the time-step length of
/// a re-based point, [`Basis::gradient_length`]) no shorter than this share of the point's
/// support length h (the thinnest semi-axis over c), unless the direct row is steeper
/// already. On the slab's own mesh, 0.05 leaves the state at 0.2 ms where the exact
/// correction has it (whose run then collapses), and 0.2 does not
/// (`docs/decisions.md#rebase-relaxation`).
pub const STEEPEST_ROW: f64 = 0.05;

/// The relaxations μ [`correct`] tries in turn, half a decade apart, where the exact solve
/// makes a row steeper than [`STEEPEST_ROW`]; past the last, the rows stay uncorrected.
const RELAXATIONS: [f64; 9] = [1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2, 1e-1, 3e-1, 1.0];

/// Corrects the point stencils of `rebuilt` so that Σ_I v_I g_IJ = b_J for every column
/// (`target`: b, missing columns 0), keeping linear consistency (see the module docs). The
/// part of the constraint no correction can reach (a linear field over a cluster of points,
/// present only where the old stencils were not linearly consistent in the current
/// positions) is left as it is.
///
/// Where meeting the constraint would make a point row steeper than [`STEEPEST_ROW`] of its
/// support length (`lengths`, one per point of `rebuilt`), as on a small cluster of re-based
/// points at a crater's wall, where the previous rows' forces fall on columns that few
/// re-based points reach, the constraint is relaxed: the solve takes the smallest μ of
/// [`RELAXATIONS`] for which (A + μ D) ξ = r gives rows within the bound (D the operator's
/// diagonal). That is the least-squares balance of the constraint's residual against the
/// correction's size, min ‖Aξ − r‖² + μ ξᵀDξ in the operator's metric (Tikhonov). Where the
/// exact correction is within the bound, as in every patch test, the constraint holds as
/// before. Deterministic for any number of threads.
pub fn correct(
    rebuilt: &mut [Rebuilt],
    target: &BTreeMap<Column, Vec3>,
    neighbours: &Neighbours,
    (reach, position): (f64, &(dyn Fn(Column) -> Vec3 + Sync)),
    keep: impl Fn(usize, usize) -> bool + Sync,
    lengths: &[f64],
) -> Correction {
    reach_target(rebuilt, target, neighbours, (reach, position), keep);
    let mut index: BTreeMap<Column, usize> = BTreeMap::new();
    for r in rebuilt.iter() {
        for &(c, _, _, _) in &r.entries {
            let next = index.len();
            index.entry(c).or_insert(next);
        }
    }
    let n = index.len();
    if n == 0 {
        return Correction::default();
    }
    let mut positions = vec![Vec3::zeros(); n];
    for r in rebuilt.iter() {
        for &(c, _, _, y) in &r.entries {
            positions[index[&c]] = y;
        }
    }
    let fits: Vec<Option<Fit>> = rebuilt
        .par_iter()
        .map(|r| {
            let x = r
                .entries
                .iter()
                .find(|e| e.0 == (r.point, 0))
                .map(|e| e.3)?;
            let basis: Vec<nalgebra::Vector4<f64>> = r
                .entries
                .iter()
                .map(|&(_, _, _, y)| {
                    let d = y - x;
                    nalgebra::Vector4::new(1.0, d.x / r.scale.x, d.y / r.scale.y, d.z / r.scale.z)
                })
                .collect();
            let mut m = nalgebra::Matrix4::zeros();
            for (e, h) in r.entries.iter().zip(&basis) {
                m += e.2 * h * h.transpose();
            }
            Some(Fit {
                columns: r.entries.iter().map(|e| index[&e.0]).collect(),
                weights: r.entries.iter().map(|e| e.2).collect(),
                basis,
                inverse: m.try_inverse()?,
                volume: r.volume,
            })
        })
        .collect();
    let apply = |xi: &[Vec3]| -> Vec<Vec3> {
        let parts: Vec<Vec<Vec3>> = fits
            .par_iter()
            .map(|fit| fit.as_ref().map_or_else(Vec::new, |f| f.residual(xi)))
            .collect();
        let mut out = vec![Vec3::zeros(); n];
        for (fit, part) in fits.iter().zip(&parts) {
            if let Some(f) = fit {
                for (&c, p) in f.columns.iter().zip(part) {
                    out[c] += f.volume * p;
                }
            }
        }
        out
    };
    // The right-hand side b − Σ_I v_I ∇φ(x_I).
    let mut rhs = vec![Vec3::zeros(); n];
    for (c, &k) in &index {
        rhs[k] = target.get(c).copied().unwrap_or_else(Vec3::zeros);
    }
    for r in rebuilt.iter() {
        for &(c, g, _, _) in &r.entries {
            rhs[index[&c]] -= r.volume * g;
        }
    }
    let scale = target
        .values()
        .chain(rhs.iter())
        .map(|b| b.amax())
        .fold(0.0, f64::max);
    let full = rhs.clone();
    remove_linear_part(&fits, &positions, &mut rhs);
    let mut diagonal = vec![0.0; n];
    for f in fits.iter().flatten() {
        for ((&c, &w), h) in f.columns.iter().zip(&f.weights).zip(&f.basis) {
            diagonal[c] += f.volume * w * (1.0 - w * h.dot(&(f.inverse * h)));
        }
    }
    let squared_norm = |r: &Rebuilt| r.entries.iter().map(|e| e.1.norm_squared()).sum::<f64>();
    let rows_before: Vec<f64> = rebuilt.iter().map(squared_norm).collect();
    // The corrected point rows' squared norms for the multipliers ξ.
    let rows_after = |xi: &[Vec3]| -> Vec<f64> {
        rebuilt
            .par_iter()
            .zip(&fits)
            .map(|(r, fit)| match fit {
                None => squared_norm(r),
                Some(f) => r
                    .entries
                    .iter()
                    .zip(f.residual(xi))
                    .map(|(e, d)| (e.1 + d).norm_squared())
                    .sum(),
            })
            .collect()
    };
    // Within bounds: no corrected row steeper than the bound, or than its direct row.
    let within = |after: &[f64]| {
        after
            .iter()
            .zip(&rows_before)
            .zip(lengths)
            .all(|((&a, &b), &h)| a <= b.max(1.0 / (STEEPEST_ROW * h).powi(2)))
    };
    let mut relaxation = 0.0;
    let (mut xi, mut iterations) = conjugate_gradients(apply, &rhs, &diagonal, scale);
    let mut ladder = RELAXATIONS.iter();
    while !within(&rows_after(&xi)) {
        let Some(&mu) = ladder.next() else {
            relaxation = f64::INFINITY;
            xi = vec![Vec3::zeros(); n];
            break;
        };
        relaxation = mu;
        let shifted = |x: &[Vec3]| -> Vec<Vec3> {
            let mut out = apply(x);
            for ((o, x), d) in out.iter_mut().zip(x).zip(&diagonal) {
                *o += mu * d * x;
            }
            out
        };
        let shifted_diagonal: Vec<f64> = diagonal.iter().map(|d| d * (1.0 + mu)).collect();
        let (next, more) = conjugate_gradients(shifted, &rhs, &shifted_diagonal, scale);
        xi = next;
        iterations += more;
    }
    let residual = {
        let k = apply(&xi);
        let worst = k
            .iter()
            .zip(&full)
            .map(|(a, b)| (a - b).amax())
            .fold(0.0, f64::max);
        if scale > 0.0 {
            worst / scale
        } else {
            0.0
        }
    };
    for (r, fit) in rebuilt.iter_mut().zip(&fits) {
        if let Some(f) = fit {
            for (e, d) in r.entries.iter_mut().zip(f.residual(&xi)) {
                e.1 += d;
            }
        }
    }
    Correction {
        iterations,
        residual,
        relaxation,
    }
}

/// Adds to the points of `rebuilt` the target's columns that no point's kernels reach (the
/// previous stencils were smoothed over nodal domains, whose faces see kernels up to half an
/// element beyond the point, and coupled ones the corners of its elements): a column J whose
/// support, enlarged `reach` times, covers the point joins its entries with no gradient and
/// the weight φ(z / reach), so the correction can put the target's force on it.
fn reach_target(
    rebuilt: &mut [Rebuilt],
    target: &BTreeMap<Column, Vec3>,
    neighbours: &Neighbours,
    (reach, position): (f64, &(dyn Fn(Column) -> Vec3 + Sync)),
    keep: impl Fn(usize, usize) -> bool + Sync,
) {
    let largest = target.values().map(|b| b.amax()).fold(0.0, f64::max);
    let mut reached = std::collections::BTreeSet::new();
    for r in rebuilt.iter() {
        reached.extend(r.entries.iter().map(|e| e.0));
    }
    let unreached: std::collections::BTreeSet<Column> = target
        .iter()
        .filter(|(c, b)| !reached.contains(*c) && b.amax() > 1e-14 * largest)
        .map(|(c, _)| *c)
        .collect();
    if unreached.is_empty() {
        return;
    }
    rebuilt.par_iter_mut().for_each(|r| {
        let x = neighbours.candidate(r.point).0;
        let half = r.scale * (reach - 1.0) * 2.0;
        let mut candidates = Vec::new();
        neighbours.near_box(
            x - half,
            x + half,
            |c| keep(r.point, neighbours.source(c).0),
            &mut candidates,
        );
        for c in candidates {
            let column = neighbours.source(c);
            if !unreached.contains(&column) {
                continue;
            }
            let (at, support) = neighbours.candidate(c);
            let w = crate::rk::cubic_spline(support.z(x - at) / reach).0;
            if w > 0.0 {
                r.entries.push((column, Vec3::zeros(), w, position(column)));
            }
        }
    });
}

/// Removes from `rhs` its part along the linear fields of each cluster of columns joined by
/// the fits (the null space of the correction's operator): what no correction can reach.
fn remove_linear_part(fits: &[Option<Fit>], positions: &[Vec3], rhs: &mut [Vec3]) {
    let n = rhs.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut c: usize) -> usize {
        while parent[c] != c {
            parent[c] = parent[parent[c]];
            c = parent[c];
        }
        c
    }
    for f in fits.iter().flatten() {
        let first = root(&mut parent, f.columns[0]);
        for &c in &f.columns[1..] {
            let r = root(&mut parent, c);
            if r != first {
                parent[r.max(first)] = r.min(first);
            }
        }
    }
    let mut clusters: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
    for c in 0..n {
        let r = root(&mut parent, c);
        clusters.entry(r).or_default().push(c);
    }
    for columns in clusters.values() {
        let centre = columns.iter().map(|&c| positions[c]).sum::<Vec3>() / columns.len() as f64;
        let extent = columns
            .iter()
            .map(|&c| (positions[c] - centre).amax())
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE);
        // Modified Gram–Schmidt on 1, x, y, z over the cluster.
        let mut basis: Vec<Vec<f64>> = Vec::with_capacity(4);
        for k in 0..4 {
            let mut v: Vec<f64> = columns
                .iter()
                .map(|&c| {
                    if k == 0 {
                        1.0
                    } else {
                        (positions[c][k - 1] - centre[k - 1]) / extent
                    }
                })
                .collect();
            for b in &basis {
                let dot: f64 = v.iter().zip(b).map(|(a, b)| a * b).sum();
                v.iter_mut().zip(b).for_each(|(a, b)| *a -= dot * b);
            }
            let norm = v.iter().map(|a| a * a).sum::<f64>().sqrt();
            if norm > 1e-8 * (columns.len() as f64).sqrt() {
                v.iter_mut().for_each(|a| *a /= norm);
                basis.push(v);
            }
        }
        for b in &basis {
            let dot: Vec3 = columns.iter().zip(b).map(|(&c, &w)| rhs[c] * w).sum();
            for (&c, &w) in columns.iter().zip(b) {
                rhs[c] -= dot * w;
            }
        }
    }
}

/// Jacobi-preconditioned conjugate gradients for the symmetric positive semi-definite
/// operator `apply`, the three components at once with their own scalars, from zero, to
/// ‖r‖∞ ≤ 1e-13 `scale`. Where the right-hand side keeps a part the operator cannot reach
/// (a null space wider than the linear fields that were removed, as where few re-based points
/// share few columns), the residual stops falling and the iterates would grow without bound:
/// the solve returns the iterate of least residual once 25 iterations have not lowered it,
/// or after 2,000. Returns the solution and the iterations.
fn conjugate_gradients(
    apply: impl Fn(&[Vec3]) -> Vec<Vec3>,
    rhs: &[Vec3],
    diagonal: &[f64],
    scale: f64,
) -> (Vec<Vec3>, usize) {
    const LIMIT: usize = 2000;
    const PATIENCE: usize = 25;
    let n = rhs.len();
    let tolerance = 1e-13 * scale;
    let inverse: Vec<f64> = diagonal
        .iter()
        .map(|&d| if d > 0.0 { 1.0 / d } else { 0.0 })
        .collect();
    let dot = |a: &[Vec3], b: &[Vec3]| -> Vec3 {
        a.iter()
            .zip(b)
            .fold(Vec3::zeros(), |s, (a, b)| s + a.component_mul(b))
    };
    let precondition =
        |r: &[Vec3]| -> Vec<Vec3> { r.iter().zip(&inverse).map(|(r, d)| r * *d).collect() };
    let largest = |r: &[Vec3]| r.iter().map(|v| v.amax()).fold(0.0, f64::max);
    let mut x = vec![Vec3::zeros(); n];
    let mut r = rhs.to_vec();
    let mut best = (largest(&r), x.clone(), 0);
    let mut z = precondition(&r);
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    for iteration in 0..LIMIT {
        let norm = largest(&r);
        if norm < best.0 {
            best = (norm, x.clone(), iteration);
        }
        if norm <= tolerance || iteration - best.2 > PATIENCE {
            return (best.1, iteration);
        }
        let q = apply(&p);
        let pq = dot(&p, &q);
        let alpha = Vec3::from_fn(|c, _| if pq[c] > 0.0 { rz[c] / pq[c] } else { 0.0 });
        for k in 0..n {
            x[k] += p[k].component_mul(&alpha);
            r[k] -= q[k].component_mul(&alpha);
        }
        z = precondition(&r);
        let rz_next = dot(&r, &z);
        let beta = Vec3::from_fn(|c, _| if rz[c] > 0.0 { rz_next[c] / rz[c] } else { 0.0 });
        for k in 0..n {
            p[k] = z[k] + p[k].component_mul(&beta);
        }
        rz = rz_next;
    }
    if largest(&r) < best.0 {
        best.1 = x;
    }
    (best.1, LIMIT)
}
