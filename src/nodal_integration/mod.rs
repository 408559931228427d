//! Stabilized nodal integration, shared by every kind of point: FE, RK and coupled.
//!
//! Every node is an integration point I with the volume V_I of its nodal domain (the union of
//! the octants at I of the adjacent hexahedra) and a stencil of reference-gradient weights
//! g_IJ, stored as spans of flat entry arrays ([`Stencils`]), so that
//!
//! F_I = Σ_J x_J ⊗ g_IJ,    f_J^int = Σ_I V_I P_I g_IJ   (P the first Piola–Kirchhoff stress).
//!
//! For FE points g_IJ is the FE gradient smoothed over the nodal domain,
//! g_IJ = (1/V_I) Σ_{k ∈ I} ∫_Ωₖ ∇N_J dV (`docs/method.md#nodal-integration`), which
//! reproduces linear fields exactly.
//!
//! # Stabilization: octant sub-domains (Puso, Chen, Zywicz & Elmer, IJNME 74 (2008) 416–446)
//!
//! Nodal averaging alone leaves spurious low-energy modes (the 3D relatives of the 1D odd–even
//! mode). Each octant k ∈ I has its own smoothed gradient g^k_J = (1/Vₖ) ∫_Ωₖ ∇N_J dV, hence its
//! own deformation gradient Fₖ and rate of deformation Dₖ. Each sub-cell carries a
//! stabilization stress τₖ driven by the difference between its rate and the point's:
//!
//! τₖ ← Q τₖ Qᵀ + α C : (Dₖ − D_I) Δt,   then |dev τₖ|_vM ≤ σ_flow(I) for plastic materials,
//!
//! Q the point's Hughes–Winget rotation, C the isotropic elastic tensor of the point's
//! material, Dₖ − D_I = sym(Ḟₖ Fₖ⁻¹ − Ḟ_I F_I⁻¹) with both at the end of the step: the
//! difference vanishes for every linear field and is exactly objective (a superposed spin
//! cancels), and taking F at the end rather than at mid-step, as the material does, saves an
//! inverse per sub-cell at the price of first-order time accuracy in this numerical term only.
//! Its forces follow from the power Σₖ Vₖ J τₖ : (Dₖ − D_I):
//!
//! f_J = Σₖ Vₖ J τₖ Fₖ⁻ᵀ g^k_J − Σ_I (Σ_{k∈I} Vₖ J τₖ F_I⁻ᵀ) g_IJ.
//!
//! In the small-strain elastic range this is exactly the stiffness α Vₖ (Bₖ − B_I)ᵀ C (Bₖ − B_I)
//! of the small-strain study (`docs/decisions.md#small-strain-study`; α = 1 equals integrating
//! over the eight octants); it vanishes for every linear field (the patch tests hold); it is
//! objective (a rigid rotation gives Dₖ = D_I = 0 and only rotates τₖ). The stabilization work
//! is reported in the energy balance.
//!
//! Why incremental and capped: a total-strain penalty at the elastic modulus locks a flowing
//! metal, while the incremental form bounded by the flow stress keeps the sub-cell stress
//! physical; α = 1 is the smallest factor that passes the spurious-mode test
//! (`docs/decisions.md#stabilization-form`).
//!
//! # RK points
//!
//! The same scheme with RK stencils ([`crate::rk::smoothed_stencils`]): the point stencil and
//! each octant's stencil are the RK gradients smoothed over the nodal domain and over the
//! octant by boundary integrals (SCNI, Chen et al. 2001, applied per octant), so each octant
//! of an RK point has its own RK deformation gradient and the sub-domain stabilization above
//! applies unchanged. The SCNI smoothing keeps the integration constraint (the Galerkin patch
//! test, which direct nodal RK derivatives fail) and the octants control the modes that nodal
//! smoothing alone cannot see. RK points use α = 1 as FE points do, and their own octants
//! rather than the FE ones, which would tie the particles to the FE mesh
//! (`docs/decisions.md#rk-stabilization`).
//!
//! # Coupled points
//!
//! A point in a transition zone (0 < R < 1) uses the stencils of the coupled functions
//! Φ_J = (1 − R) N_J + R φ_J, R(x) interpolated from the nodal R by the element's shape
//! functions, smoothed over the nodal domain and the octants by the same boundary integrals.
//! Φ reproduces linear fields for any R, and interior faces still cancel, so the patch test
//! and the Galerkin patch test hold across the zone (`coupled_*` tests). A point-by-point blend
//! of FE and RK stencils would drop the ∇R (φ_J − N_J) part of ∇Φ_J and fail the Galerkin
//! patch test (`docs/decisions.md#coupled-stencils`).
//!
//! Sub-cells are stored grouped by their owner point, so the sub-cells of point I are the
//! contiguous range `subcell_offsets[I]..subcell_offsets[I + 1]`.

use crate::fe;
use crate::mesh::Mesh;
use crate::Vec3;

mod stencils;

use stencils::Patterns;

pub use stencils::{ImageStencils, StencilRows, Stencils, Transposed, SHARED_WEIGHT_TOLERANCE};

/// The nodal integration of a mesh: point volumes, point stencils and sub-cell stencils.
#[derive(Clone, Debug)]
pub struct NodalIntegration {
    /// V_I, reference volume of each point's nodal domain (m³).
    pub volume: Vec<f64>,
    /// g_IJ of the points whose row is not the mean of their sub-cells' rows
    /// ([`Self::mean_rows`]); a mean row is not stored (empty here) and
    /// [`Self::point_row`] gives it.
    pub points: Stencils,
    /// g^k_J, one row per sub-cell, grouped by owner point.
    pub subcells: Stencils,
    /// Vₖ, reference volume of each sub-cell (m³).
    pub subcell_volume: Vec<f64>,
    /// Point I owns sub-cells `subcell_offsets[I]..subcell_offsets[I + 1]`.
    pub subcell_offsets: Vec<usize>,
    /// The point stencils' entries on mirror images of nodes, in a symmetric model with RK
    /// points; none otherwise.
    pub point_images: Option<ImageStencils>,
    /// The sub-cell stencils' entries on mirror images, likewise.
    pub subcell_images: Option<ImageStencils>,
    /// Whether point I's row is the volume-weighted mean of its living sub-cells' rows,
    /// g_IJ = Σₖ (Vₖ / V_I) g^k_J (to round-off; without mirror-image entries): true of every
    /// point integrated over its octants, FE, RK or coupled, since the octants partition its
    /// domain; false for re-based points (stress points) and free ones. Such a point's F is
    /// Σₖ (Vₖ / V_I) Fₖ, and its force tensor goes to the nodes through its sub-cells'
    /// stencils ([`crate::solver`]), so its own row is neither applied nor gathered, nor
    /// stored.
    pub mean_rows: Vec<bool>,
    /// The transposed index of the point rows that are not such means: the ones the force
    /// gather visits.
    pub point_gather: Transposed,
}

/// Two elements are congruent by translation when every node's offset from the element's
/// first node agrees to this fraction of the element's size: far above the round-off of
/// coordinates that a mesh generator places on a uniform grid, far below any difference of
/// shape that matters to the discretization.
const CONGRUENCE_TOLERANCE: f64 = 1e-12;

/// The octants of every distinct element shape of `mesh` and the shape of each element:
/// elements congruent by translation ([`CONGRUENCE_TOLERANCE`]; the nodes in the same order)
/// take the octants of the first of them, so a structured mesh evaluates one element per
/// shape. The first element of a shape is the one with the lowest index, so the result does
/// not depend on the thread count.
fn congruent_octants(mesh: &Mesh) -> Result<(Vec<fe::Octants>, Vec<usize>), DegenerateElement> {
    let mut patterns = Patterns::default();
    // The first element of each shape and its node offsets.
    let mut first_of_shape: Vec<(usize, [Vec3; 7])> = Vec::new();
    let mut shape_of = Vec::with_capacity(mesh.hexes.len());
    for (e, hex) in mesh.hexes.iter().enumerate() {
        let origin = mesh.nodes[hex[0]];
        let offsets: [Vec3; 7] = std::array::from_fn(|b| mesh.nodes[hex[b + 1]] - origin);
        let found = patterns.find(&offsets, CONGRUENCE_TOLERANCE, |s: usize| {
            &first_of_shape[s].1[..]
        });
        shape_of.push(found.unwrap_or_else(|key| {
            first_of_shape.push((e, offsets));
            patterns.add(key, first_of_shape.len() - 1);
            first_of_shape.len() - 1
        }));
    }
    let shapes = first_of_shape
        .iter()
        .map(|&(e, _)| {
            fe::octants(&mesh.hexes[e].map(|i| mesh.nodes[i])).map_err(|bad| DegenerateElement {
                element: e,
                min_det: bad.min_det,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((shapes, shape_of))
}

/// An element whose reference Jacobian is not positive everywhere.
#[derive(Clone, Copy, Debug, thiserror::Error)]
#[error("element {element} is inverted or degenerate in the reference mesh (smallest det J = {min_det:.3e})")]
pub struct DegenerateElement {
    /// The element index.
    pub element: usize,
    /// Its smallest Jacobian determinant.
    pub min_det: f64,
}

impl NodalIntegration {
    /// Builds FE nodal stencils and octant sub-cells for `mesh` (reference configuration).
    ///
    /// Elements congruent by translation share one evaluation of their octants
    /// (`congruent_octants`), and when at most half of the elements have a shape of their
    /// own, their sub-cell rows share its weights (rows of one shape's octant have the same
    /// weights to the bit: [`Stencils::share_equal_weights`] with no tolerance).
    pub fn fe(mesh: &Mesh) -> Result<NodalIntegration, DegenerateElement> {
        let (shapes, shape_of) = congruent_octants(mesh)?;
        let octants: Vec<&fe::Octants> = shape_of.iter().map(|&s| &shapes[s]).collect();
        let n = mesh.nodes.len();
        let adjacent = mesh.node_elements();
        let mut volume = vec![0.0; n];
        let mut point_rows = Vec::with_capacity(n);
        let mut subcell_rows = Vec::with_capacity(8 * mesh.hexes.len());
        let mut subcell_volume = Vec::with_capacity(8 * mesh.hexes.len());
        let mut subcell_offsets = Vec::with_capacity(n + 1);
        subcell_offsets.push(0);
        for (i, adj) in adjacent.iter().enumerate() {
            let mut row: Vec<(usize, Vec3)> = Vec::with_capacity(27);
            for &(e, a) in adj {
                let oct = octants[e];
                let vk = oct.volume[a];
                volume[i] += vk;
                let hex = &mesh.hexes[e];
                let mut sub = Vec::with_capacity(8);
                for b in 0..8 {
                    let g = oct.gradient_integral[a][b];
                    sub.push((hex[b], g / vk));
                    match row.iter_mut().find(|(j, _)| *j == hex[b]) {
                        Some(entry) => entry.1 += g,
                        None => row.push((hex[b], g)),
                    }
                }
                subcell_rows.push(sub);
                subcell_volume.push(vk);
            }
            row.sort_by_key(|(j, _)| *j);
            for entry in &mut row {
                entry.1 /= volume[i];
            }
            point_rows.push(row);
            subcell_offsets.push(subcell_rows.len());
        }
        let mut ni = NodalIntegration {
            volume,
            points: Stencils::from_rows(&vec![Vec::new(); n], n).without_index(),
            subcells: {
                let mut subcells = Stencils::from_rows(&subcell_rows, n);
                if 2 * shapes.len() <= mesh.hexes.len() {
                    subcells.share_equal_weights(0.0);
                }
                subcells
            },
            subcell_volume,
            subcell_offsets,
            point_images: None,
            subcell_images: None,
            mean_rows: Vec::new(),
            point_gather: Transposed::default(),
        };
        ni.set_point_rows(point_rows.iter().enumerate().map(|(i, r)| (i, &r[..])));
        Ok(ni)
    }

    /// Stores the point rows `replaced` (`(point, row)`, in increasing point order), once the
    /// points' sub-cell rows, their images and the volumes are in place: a row that is the
    /// mean of its point's sub-cells' rows is not stored, only marked in [`Self::mean_rows`].
    /// Then indexes the stored rows for the gather.
    pub fn set_point_rows<'r>(
        &mut self,
        replaced: impl IntoIterator<Item = (usize, &'r [(usize, Vec3)])>,
    ) {
        let n = self.volume.len();
        self.mean_rows.resize(n, false);
        let replaced: Vec<(usize, &[(usize, Vec3)])> = replaced.into_iter().collect();
        let means: Vec<bool> = replaced
            .iter()
            .map(|&(i, row)| self.is_mean_row(i, row))
            .collect();
        for (&(i, _), &mean) in replaced.iter().zip(&means) {
            self.mean_rows[i] = mean;
        }
        let stored = replaced
            .iter()
            .zip(&means)
            .map(|(&(i, row), &mean)| (i, if mean { &[][..] } else { row }));
        self.points.replace_rows(stored, n);
        self.point_gather = self.points.transposed_where(n, |_| true);
    }

    /// Empties every stencil, keeping its rows (each without entries), the volumes and the
    /// sub-cells' layout: what a model needs of its integration once the state holds stencils
    /// of its own for every point and never falls back on these ([`crate::solver::Model`]).
    pub fn release_stencils(&mut self) {
        let n = self.volume.len();
        let empty = |stencils: &Stencils| {
            let rows = Stencils::from_rows(&vec![Vec::new(); stencils.rows()], n);
            if stencils.by_node.is_some() {
                rows
            } else {
                rows.without_index()
            }
        };
        self.points = empty(&self.points);
        self.subcells = empty(&self.subcells);
        for images in [&mut self.point_images, &mut self.subcell_images]
            .into_iter()
            .flatten()
        {
            let rows = vec![Vec::new(); images.stencils.rows()];
            *images = ImageStencils::from_rows(&rows, n);
        }
        self.point_gather = self.points.transposed_where(n, |_| true);
    }

    /// Point i's row g_IJ, by node: the stored one, or for a mean row Σₖ (Vₖ / V_I) g^k_J over
    /// its living sub-cells.
    pub fn point_row(&self, i: usize) -> Vec<(usize, Vec3)> {
        if self.mean_rows[i] {
            let mut row = self.mean_of_subcells(i);
            row.sort_by_key(|e| e.0);
            row
        } else {
            self.points.row(i).collect()
        }
    }

    /// The nodes of point i's row: the stored row's in its order, or for a mean row those of
    /// its living sub-cells, sorted.
    pub fn point_nodes(&self, i: usize) -> Vec<usize> {
        let mut nodes: Vec<usize> = self.point_entries(i).collect();
        if self.mean_rows[i] {
            nodes.sort_unstable();
            nodes.dedup();
        }
        nodes
    }

    /// Every (point, node) with the node `marked` in the point's row ([`Self::point_nodes`]),
    /// by point and then by node: a scan of every point.
    pub fn point_rows_using_any(&self, marked: &[bool]) -> Vec<(usize, usize)> {
        use rayon::prelude::*;
        (0..self.volume.len())
            .into_par_iter()
            .flat_map_iter(|i| {
                let mut hits: Vec<usize> = self.point_entries(i).filter(|&j| marked[j]).collect();
                if self.mean_rows[i] {
                    hits.sort_unstable();
                    hits.dedup();
                }
                hits.into_iter().map(move |j| (i, j))
            })
            .collect()
    }

    /// The node of every entry of point i's stored row, then, for a mean row (stored empty),
    /// of every entry of its living sub-cells' rows (repeats included).
    fn point_entries(&self, i: usize) -> impl Iterator<Item = usize> + '_ {
        let stored = self.points.row_nodes(i);
        let cells = if self.mean_rows[i] {
            self.subcell_offsets[i]..self.subcell_offsets[i + 1]
        } else {
            0..0
        };
        let s = &self.subcells;
        stored
            .iter()
            .chain(
                cells
                    .filter(|&k| self.subcell_volume[k] != 0.0)
                    .flat_map(move |k| s.row_nodes(k)),
            )
            .map(|&j| j as usize)
    }

    /// Σₖ (Vₖ / V_I) g^k_J over point i's living sub-cells, in the order the nodes first
    /// appear.
    fn mean_of_subcells(&self, i: usize) -> Vec<(usize, Vec3)> {
        let volume = self.volume[i];
        let mut mean: Vec<(usize, Vec3)> = Vec::with_capacity(27);
        for k in self.subcell_offsets[i]..self.subcell_offsets[i + 1] {
            let w = self.subcell_volume[k] / volume;
            if w == 0.0 {
                continue;
            }
            for (j, g) in self.subcells.row(k) {
                match mean.iter_mut().find(|(m, _)| *m == j) {
                    Some(entry) => entry.1 += w * g,
                    None => mean.push((j, w * g)),
                }
            }
        }
        mean
    }

    /// Whether `row`, point i's, is the volume-weighted mean of its living sub-cells' rows.
    fn is_mean_row(&self, i: usize, row: &[(usize, Vec3)]) -> bool {
        let no_images = |images: &Option<ImageStencils>, row: usize| {
            images
                .as_ref()
                .is_none_or(|s| s.stencils.range(row).is_empty())
        };
        let cells = self.subcell_offsets[i]..self.subcell_offsets[i + 1];
        if self.volume[i] == 0.0
            || !no_images(&self.point_images, i)
            || cells.clone().any(|k| !no_images(&self.subcell_images, k))
        {
            return false;
        }
        let mean = self.mean_of_subcells(i);
        let scale = row.iter().map(|(_, g)| g.norm()).fold(0.0, f64::max);
        let matches = |j: usize, g: Vec3| {
            let own = row
                .iter()
                .find(|(r, _)| *r == j)
                .map_or(Vec3::zeros(), |e| e.1);
            (own - g).norm() <= 1e-12 * scale
        };
        scale > 0.0
            && mean.iter().all(|&(j, g)| matches(j, g))
            && row
                .iter()
                .all(|&(j, _)| mean.iter().any(|(m, _)| *m == j) || matches(j, Vec3::zeros()))
    }

    /// Stores every point's row and gathers through all of them, none a mean: the operator the
    /// octant gather stands for, spelled out (for checking that the two agree).
    pub fn store_point_rows(&mut self) {
        let n = self.volume.len();
        let rows: Vec<Vec<(usize, Vec3)>> = (0..n).map(|i| self.point_row(i)).collect();
        self.points = Stencils::from_rows(&rows, n).without_index();
        self.mean_rows = vec![false; n];
        self.point_gather = self.points.transposed_where(n, |_| true);
    }
}

impl NodalIntegration {
    /// Memory held by the arrays (bytes).
    pub fn bytes(&self) -> usize {
        use std::mem::size_of_val;
        self.points.bytes()
            + self.subcells.bytes()
            + size_of_val(&self.volume[..])
            + size_of_val(&self.subcell_volume[..])
            + size_of_val(&self.subcell_offsets[..])
            + self.point_images.as_ref().map_or(0, ImageStencils::bytes)
            + self.subcell_images.as_ref().map_or(0, ImageStencils::bytes)
            + size_of_val(&self.mean_rows[..])
            + self.point_gather.bytes()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn volumes_sum_to_body_volume_and_stencils_reproduce_linear_fields() {
        let mesh = Mesh::cylinder(1.0, 2.0, 4, 3, true);
        let ni = NodalIntegration::fe(&mesh).unwrap();
        let total: f64 = ni.volume.iter().sum();
        assert!((total - std::f64::consts::FRAC_PI_4 * 2.0).abs() < 1e-12);
        let a = crate::Mat3::new(1.0, 0.2, -0.3, 0.4, 0.9, 0.1, -0.2, 0.3, 1.1);
        let x: Vec<Vec3> = mesh.nodes.iter().map(|p| a * p).collect();
        for i in 0..mesh.nodes.len() {
            let f: crate::Mat3 = ni
                .point_row(i)
                .iter()
                .map(|&(j, g)| x[j] * g.transpose())
                .sum();
            assert!((f - a).norm() < 1e-12);
        }
        for k in 0..ni.subcells.rows() {
            assert!((ni.subcells.gradient(k, &x) - a).norm() < 1e-12);
        }
        // Every FE point's row is the mean of its octants' rows, so the gather visits none and
        // none is stored.
        assert!(ni.mean_rows.iter().all(|&m| m));
        assert!(ni.point_gather.entries.is_empty());
        assert!(ni.points.nodes.is_empty());
    }
}
