//! The stress update and the internal forces: at every point F and Ḟ from its stencil, the
//! material's Cauchy stress and the bulk viscosity, the sub-cell stabilization stresses, and
//! the gather of f_int over the transposed stencils (through Λ⁻ᵀ where points have R > 0).
//!
//! At a point, L = Ḟ F_{n+½}⁻¹ with F_{n+½} = F − ½ Δt Ḟ, D = sym L, W = skw L; the material
//! rotates its stress by the Hughes–Winget increment of W and updates it with D Δt; then
//! q = ρ L (C_Q L (tr D)² − C_L c tr D) for tr D < 0 (von Neumann–Richtmyer quadratic plus
//! Landshoff linear term), L = L₀ σ_min(F) the point's current length in its most compressed
//! direction (L₀ J^⅓ would stay near L₀ in an isochoric crush and let q act as a viscosity far
//! stiffer than the step allows). The point's force tensor is
//! J (V (σ − q 1) − Σₖ Vₖ τₖ) F⁻ᵀ, and each sub-cell k adds Vₖ J τₖ Fₖ⁻ᵀ through its own
//! stencil, τₖ the objective stabilization stress driven by α C : (Dₖ − D) Δt
//! ([`crate::nodal_integration`]), its von Mises stress and its pressure each capped at the flow
//! stress — the pressure only while the sub-cell keeps at least [`CRUSHED_SUBCELL`] of its
//! point's volume. A material evaluated at the sub-cells ([`Material::at_subcells`], a KCC
//! concrete with the crack band) updates each sub-cell's own stress σₖ and history over its
//! (Fₖ, Ḟₖ) instead; the point's σ is their volume mean and τₖ = σₖ − σ, with no
//! stabilization of its own (docs/method.md#crack-band).

use rayon::prelude::*;

use super::state::{PointWork, Works};
use super::time_step::smallest_stretch;
use super::{is_positive, Failure, Model, State};
use crate::mat3;
use crate::material::{self, Material};
use crate::nodal_integration::NodalIntegration;
use crate::symmetry::Symmetry;
use crate::{Mat3, Vec3};

/// A sub-cell whose det Fₖ falls below this fraction of its point's det F is crushed, not
/// flowing: its stabilization pressure is no longer capped at the flow stress. A point on two
/// symmetry planes whose one octant the nose of a projectile crushes measures expansion in its
/// plane-averaged F; the octant's pressure is the only resistance left, and capped it lets the
/// octant invert (`rod-punch`, docs/decisions.md#rigid-projectiles). Fractions 0.3–0.9 all let
/// that run complete and leave the Taylor bars unchanged; 0.1 does not.
pub const CRUSHED_SUBCELL: f64 = 0.5;

/// Updates stresses from the motion over the last step `dt` (none for dt = 0) and computes
/// the net forces at the current positions.
pub fn compute_forces(model: &Model, state: &mut State, dt: f64) -> Result<(), Failure> {
    update_points(model, state, dt);
    free_inverted_debris(model, state);
    check_inverted(state)?;
    external_forces(model, state);
    gather_forces(model, state)
}

/// What every point's update reads.
struct PointUpdate<'a> {
    model: &'a Model,
    ni: &'a NodalIntegration,
    /// Positions and velocities the stencils act on: nodal values, or RK coefficients.
    x: &'a [Vec3],
    v: &'a [Vec3],
    dt: f64,
    failed: Option<&'a [bool]>,
    /// The points' bases, once some point has been re-based ([`crate::rebase`]).
    bases: Option<&'a [Option<crate::rebase::Basis>]>,
    /// The coupling field R.
    coupling: &'a [f64],
}

/// A point's sub-cell arrays: their force tensors, their stresses, and their histories (empty
/// unless the material is evaluated at the sub-cells).
struct Subcells<'a> {
    tensor: &'a mut [Mat3],
    stress: &'a mut [Mat3],
    history: &'a mut [f64],
}

/// What a material evaluated at the sub-cells updates: their gradients (Fₖ, Ḟₖ), their
/// stresses' deviations τₖ from the point's, and their histories.
struct SubcellLaw<'a> {
    grads: &'a [(Mat3, Mat3)],
    stress: &'a mut [Mat3],
    history: &'a mut [f64],
}

/// What the sub-cells of a point need from its stress update over a step.
#[derive(Clone, Copy)]
struct SubcellStep {
    /// The Hughes–Winget rotation of the step.
    rotation: Mat3,
    /// D at the end of the step, from Ḟ F⁻¹.
    d_end: Mat3,
    /// det F_{n+½}.
    j_mid: f64,
    /// The von Mises cap of the stabilization stresses (the flow stress; 0 when failed).
    cap: Option<f64>,
    /// The cap of their pressure's magnitude (the flow stress; none when failed, where they
    /// keep only their compressive pressure).
    pressure_cap: Option<f64>,
    /// Whether the material was evaluated at the sub-cells, which then hold their stresses'
    /// deviations from the point's mean (no stabilization of their own).
    at_subcells: bool,
}

/// Every point's stress, bulk viscosity, stabilization stresses, work increments and force
/// tensors (in parallel; each point writes only its own entries).
fn update_points(model: &Model, state: &mut State, dt: f64) {
    let ni = state.approximation.integration(model);
    let (x, v) = match &state.approximation.coefficients {
        Some(c) => (&c.x[..], &c.v[..]),
        None => (&state.motion.x[..], &state.motion.v[..]),
    };
    let update = PointUpdate {
        model,
        ni,
        x,
        v,
        dt,
        failed: state.fracture.as_ref().map(|l| &l.failed[..]),
        bases: state
            .approximation
            .stencils
            .as_ref()
            .and_then(|s| s.bases.as_deref()),
        coupling: &state.conversion.coupling,
    };
    let points = &mut state.points;
    let mut subcell_slices = split_by_offsets(&mut points.subcell_tensor, &ni.subcell_offsets);
    let mut subcell_stress_slices =
        split_by_offsets(&mut points.subcell_stress, &ni.subcell_offsets);
    // Sub-cell histories where some material is evaluated at the sub-cells, empty otherwise.
    let stride = if points.subcell_history.is_empty() {
        0
    } else {
        model.history_stride
    };
    let history_offsets: Vec<usize> = ni.subcell_offsets.iter().map(|o| o * stride).collect();
    let mut subcell_history_slices =
        split_by_offsets(&mut points.subcell_history, &history_offsets);
    points
        .work
        .par_iter_mut()
        .zip(points.stress.par_iter_mut())
        .zip(points.history.par_chunks_mut(model.history_stride))
        .zip(subcell_slices.par_iter_mut())
        .zip(subcell_stress_slices.par_iter_mut())
        .zip(subcell_history_slices.par_iter_mut())
        .enumerate()
        .for_each(
            |(
                i,
                (((((work, sigma), history), subcell_tensor), subcell_stress), subcell_history),
            )| {
                let subcells = Subcells {
                    tensor: subcell_tensor,
                    stress: subcell_stress,
                    history: subcell_history,
                };
                update.point(i, work, sigma, history, subcells);
            },
        );
}

impl PointUpdate<'_> {
    /// The characteristic length of point i for a crack band (m): the reference length of its
    /// elements as an FE point, the spacing its kernel support spans as an RK point (the
    /// geometric mean of the support's semi-axes over c, from its last basis once re-based),
    /// blended by R between.
    fn band_length(&self, i: usize) -> f64 {
        let fe = self.model.point_length[i];
        let r = self.coupling.get(i).copied().unwrap_or(0.0);
        let Some(rk) = self.model.rk.as_ref().filter(|_| r > 0.0) else {
            return fe;
        };
        let support = self
            .bases
            .and_then(|b| b[i].as_ref())
            .map_or(&rk.support[i], |b| &b.support);
        let spacing = support.metric.determinant().powf(-1.0 / 6.0) / rk.normalized_support;
        (1.0 - r) * fe + r * spacing
    }

    /// Point i: F, the stress update, the stabilization and the force tensor; on an
    /// inverted deformation gradient, sets `work.inverted` and stops.
    fn point(
        &self,
        i: usize,
        work: &mut PointWork,
        sigma: &mut Mat3,
        history: &mut [f64],
        subcells: Subcells,
    ) {
        let Subcells {
            tensor: subcell_tensor,
            stress: subcell_stress,
            history: subcell_history,
        } = subcells;
        let volume = self.ni.volume[i];
        if volume == 0.0 {
            // A free point: no stencil, no stress, no force of its own.
            work.tensor = Mat3::zeros();
            work.inverted = None;
            subcell_tensor.fill(Mat3::zeros());
            return;
        }
        let material = self.model.material_of(i);
        let failed = self.failed.is_some_and(|f| f[i]);
        // The sub-cells' (Fₖ, Ḟₖ), once: the stabilization's, and a mean row's F.
        let cells = subcell_tensor.len();
        let (mut on_stack, mut on_heap) = ([(Mat3::zeros(), Mat3::zeros()); 8], Vec::new());
        let subcell_grads = scratch(&mut on_stack, &mut on_heap, cells);
        self.subcell_gradients(i, subcell_grads);
        let mean_row = self.ni.mean_rows[i];
        // A mean row's sub-cell shares Vₖ / V, once: for its F and for its tensor's way to the
        // nodes.
        let (mut on_stack, mut on_heap) = ([0.0; 8], Vec::new());
        let shares = scratch(
            &mut on_stack,
            &mut on_heap,
            if mean_row { cells } else { 0 },
        );
        let (mut f, mut f_dot) = if mean_row {
            self.mean_of_subcells(i, subcell_grads, shares)
        } else {
            self.ni.points.gradients(i, self.x, self.v)
        };
        if let Some(images) = &self.ni.point_images {
            let symmetry = &self.model.symmetry;
            images.add_gradients(i, (self.x, self.v), symmetry, (&mut f, &mut f_dot));
        }
        let planes = self.model.symmetry.planes_of(i);
        if planes != 0 {
            // The whole body's point integrates its mirrored half too (crate::symmetry).
            Symmetry::average(planes, &mut f);
            Symmetry::average(planes, &mut f_dot);
        }
        let det = f.determinant();
        // A re-based point's stencil measures F since its reset: its F is F_r F_reset.
        let total = match self.bases.and_then(|b| b[i].as_ref()) {
            Some(basis) => f * basis.def_grad,
            None => f,
        };
        work.def_grad = total;
        work.inverted = None;
        let (true, Some(f_inv)) = (is_positive(det), mat3::inverse(&f)) else {
            work.inverted = Some(("point", det));
            return;
        };
        let mut increments = Works::default();
        let rebased = self.bases.is_some_and(|b| b[i].is_some());
        // A re-based point's sub-cells are its own integration's: the law stays at the point.
        let at_subcells = (!subcell_history.is_empty() && material.at_subcells() && !rebased)
            .then_some(SubcellLaw {
                grads: subcell_grads,
                stress: subcell_stress,
                history: subcell_history,
            });
        // Without a step (t = 0, or forces re-evaluated after a conversion) the stress, the
        // bulk viscosity and the work increments stay as they are.
        let (q, step) = if self.dt > 0.0 {
            let Some(updated) = self.material_stress(
                i,
                material,
                failed,
                (f, f_dot, f_inv, total),
                work,
                sigma,
                history,
                at_subcells,
                &mut increments,
            ) else {
                return;
            };
            updated
        } else {
            (work.q, None)
        };
        work.q = q;
        let Some(mut subcell_sum) = self.stabilize(
            i,
            material,
            failed,
            det,
            step,
            subcell_grads,
            (subcell_tensor, subcell_stress),
            &mut increments.stabilization,
            work,
        ) else {
            return;
        };
        if planes != 0 {
            Symmetry::average(planes, &mut subcell_sum);
        }
        if self.dt > 0.0 {
            work.total.internal += increments.internal;
            work.total.stabilization += increments.stabilization;
            work.total.viscous += increments.viscous;
            work.last = increments;
        }
        let sigma_total = *sigma - Mat3::identity() * q;
        work.tensor = mat3::mul_transposed(&(det * (volume * sigma_total - subcell_sum)), &f_inv);
        if mean_row {
            // g_IJ = Σₖ (Vₖ / V) g^k_J: the point's tensor goes through its sub-cells'
            // stencils, and the gather skips its own row.
            for (tensor, &share) in subcell_tensor.iter_mut().zip(shares.iter()) {
                if share != 0.0 {
                    *tensor += share * work.tensor;
                }
            }
        }
    }

    /// The sub-cells' deformation gradients and their rates at point i, with their mirror
    /// images; zero for a dead element's octant.
    fn subcell_gradients(&self, i: usize, grads: &mut [(Mat3, Mat3)]) {
        let ni = self.ni;
        let range = ni.subcell_offsets[i]..ni.subcell_offsets[i + 1];
        for (slot, k) in range.enumerate() {
            if ni.subcell_volume[k] == 0.0 {
                grads[slot] = (Mat3::zeros(), Mat3::zeros());
                continue;
            }
            let (mut fk, mut fk_dot) = ni.subcells.gradients(k, self.x, self.v);
            if let Some(images) = &ni.subcell_images {
                let symmetry = &self.model.symmetry;
                images.add_gradients(k, (self.x, self.v), symmetry, (&mut fk, &mut fk_dot));
            }
            grads[slot] = (fk, fk_dot);
        }
    }

    /// F and Ḟ of a point whose row is the mean of its sub-cells' rows
    /// ([`NodalIntegration::mean_rows`]): Σₖ (Vₖ / V) (Fₖ, Ḟₖ). Sets `shares` to the Vₖ / V.
    fn mean_of_subcells(
        &self,
        i: usize,
        grads: &[(Mat3, Mat3)],
        shares: &mut [f64],
    ) -> (Mat3, Mat3) {
        let ni = self.ni;
        let volume = ni.volume[i];
        let range = ni.subcell_offsets[i]..ni.subcell_offsets[i + 1];
        let (mut f, mut f_dot) = (Mat3::zeros(), Mat3::zeros());
        for ((k, (fk, fk_dot)), share) in range.zip(grads).zip(shares.iter_mut()) {
            *share = ni.subcell_volume[k] / volume;
            let share = *share;
            if share != 0.0 {
                f += share * fk;
                f_dot += share * fk_dot;
            }
        }
        (f, f_dot)
    }

    /// The material's stress update over the step at point i (at its sub-cells with
    /// `at_subcells`: their gradients, stresses and histories) and its bulk viscosity: returns
    /// q and what the sub-cells need, or None (with `work.inverted` set) when F_{n+½} is not
    /// invertible. Adds the stress and viscous work to `increments`.
    #[allow(clippy::too_many_arguments)]
    fn material_stress(
        &self,
        i: usize,
        material: &Material,
        failed: bool,
        (f, f_dot, f_inv, total): (Mat3, Mat3, Mat3, Mat3),
        work: &mut PointWork,
        sigma: &mut Mat3,
        history: &mut [f64],
        at_subcells: Option<SubcellLaw>,
        increments: &mut Works,
    ) -> Option<(f64, Option<SubcellStep>)> {
        let (dt, volume) = (self.dt, self.ni.volume[i]);
        let controls = &self.model.controls;
        let (c_l, c_q) = (controls.bulk_linear, controls.bulk_quadratic);
        let mut q = 0.0;
        let f_mid = f - 0.5 * dt * f_dot;
        let j_mid = f_mid.determinant();
        let (true, Some(f_mid_inv)) = (is_positive(j_mid), mat3::inverse(&f_mid)) else {
            work.inverted = Some(("mid-step", j_mid));
            return None;
        };
        let l = mat3::mul(&f_dot, &f_mid_inv);
        let d = 0.5 * (l + l.transpose());
        let w = 0.5 * (l - l.transpose());
        let rotation = material::hughes_winget(&w, dt);
        let history = &mut history[..material.variables().len()];
        let evaluated_at_subcells = at_subcells.is_some();
        let l_end = mat3::mul(&f_dot, &f_inv);
        let d_end = 0.5 * (l_end + l_end.transpose());
        if let Some(cells) = at_subcells {
            let before = rotation * *sigma * rotation.transpose();
            let step = (rotation, d_end, j_mid);
            // The sub-cells' stresses are the material's: all their work is stress work.
            match self.subcell_material(i, material, failed, (sigma, history), cells, step) {
                Ok(deviations) => {
                    increments.internal =
                        volume * j_mid * 0.5 * (before + *sigma).dot(&d) * dt + deviations;
                }
                Err(det) => {
                    work.inverted = Some(("octant", det));
                    return None;
                }
            }
        } else {
            material.rotate(sigma, history, &rotation);
            let before = *sigma;
            let length = material.needs_length().then(|| self.band_length(i));
            material.constitutive_with_length(sigma, history, &(d * dt), dt, length);
            if failed {
                *sigma = crate::fracture::failed_stress(sigma);
            }
            increments.internal = volume * j_mid * 0.5 * (before + *sigma).dot(&d) * dt;
        }
        let trace_d = d.trace();
        work.trace_d = trace_d;
        if trace_d < 0.0 {
            let rho = material.density() / total.determinant();
            let c = (material.wave_modulus(history) / rho).sqrt();
            let length = self.model.point_length[i] * smallest_stretch(&total);
            q = rho * length * (c_q * length * trace_d * trace_d - c_l * c * trace_d);
        }
        // The force at tⁿ carried the previous q, the force at tⁿ⁺¹ carries this one.
        increments.viscous = -volume * j_mid * 0.5 * (work.q + q) * trace_d * dt;
        let flow_stress = material.flow_stress(&history[..material.variables().len()]);
        let (cap, pressure_cap) = if failed {
            (Some(0.0), None)
        } else {
            (flow_stress, flow_stress)
        };
        Some((
            q,
            Some(SubcellStep {
                rotation,
                d_end,
                j_mid,
                cap,
                pressure_cap,
                at_subcells: evaluated_at_subcells,
            }),
        ))
    }

    /// The material's update at each living sub-cell of point i, over its own motion
    /// (Fₖ, Ḟₖ) from `cells.grads`, from its stress σₖ = τₖ + σ (τₖ in `cells.stress`, σ the
    /// point's stress at the start of the step) and its history (in `cells.history`): the
    /// point's stress and history become the sub-cells' volume means, and τₖ the deviations
    /// from that mean. `step` is the point's (Hughes–Winget rotation, D at the end, det F at
    /// the mid-step). Returns the work of the τₖ over the step (the point's mean stress does
    /// the rest), or the det Fₖ of a sub-cell whose Fₖ (at the mid-step or the end) is not
    /// invertible.
    fn subcell_material(
        &self,
        i: usize,
        material: &Material,
        failed: bool,
        (sigma, history): (&mut Mat3, &mut [f64]),
        cells: SubcellLaw,
        (rotation, d_end, j_mid): (Mat3, Mat3, f64),
    ) -> Result<f64, f64> {
        let SubcellLaw {
            grads,
            stress,
            history: subcell_history,
        } = cells;
        let (ni, dt) = (self.ni, self.dt);
        let stride = self.model.history_stride;
        let variables = history.len();
        let length = Some(self.band_length(i));
        let start = *sigma;
        let range = ni.subcell_offsets[i]..ni.subcell_offsets[i + 1];
        if range.clone().all(|k| ni.subcell_volume[k] == 0.0) {
            return Ok(0.0);
        }
        // Every sub-cell's motion over the step first (nothing changes if one inverted): its
        // D and Hughes–Winget rotation at the mid-step, its strain relative to the point's as
        // the stabilization measures it, and its τₖ at the start rotated with the point.
        let (mut on_stack, mut on_heap) = ([[Mat3::zeros(); 4]; 8], Vec::new());
        let motion = scratch(&mut on_stack, &mut on_heap, stress.len());
        for (slot, k) in range.clone().enumerate() {
            if ni.subcell_volume[k] == 0.0 {
                continue;
            }
            let (fk, fk_dot) = grads[slot];
            let fk_mid = fk - 0.5 * dt * fk_dot;
            let jk = fk_mid.determinant();
            let (true, Some(fk_mid_inv)) = (is_positive(jk), fk_mid.try_inverse()) else {
                return Err(jk);
            };
            let Some(fk_inv) = fk.try_inverse() else {
                return Err(fk.determinant());
            };
            let lk = fk_dot * fk_mid_inv;
            let lk_end = fk_dot * fk_inv;
            motion[slot] = [
                0.5 * (lk + lk.transpose()),
                material::hughes_winget(&(0.5 * (lk - lk.transpose())), dt),
                (0.5 * (lk_end + lk_end.transpose()) - d_end) * dt,
                rotation * stress[slot] * rotation.transpose(),
            ];
        }
        let (mut volume, mut mean) = (0.0, Mat3::zeros());
        history.fill(0.0);
        for (slot, k) in range.clone().enumerate() {
            let vk = ni.subcell_volume[k];
            if vk == 0.0 {
                continue;
            }
            let [dk, spin, ..] = motion[slot];
            let hk = &mut subcell_history[slot * stride..slot * stride + variables];
            let mut sk = stress[slot] + start;
            material.rotate(&mut sk, hk, &spin);
            material.constitutive_with_length(&mut sk, hk, &(dk * dt), dt, length);
            if failed {
                sk = crate::fracture::failed_stress(&sk);
            }
            stress[slot] = sk;
            volume += vk;
            mean += vk * sk;
            for (h, &value) in history.iter_mut().zip(hk.iter()) {
                *h += vk * value;
            }
        }
        *sigma = mean / volume;
        // The whole body's point holds its mirrored sub-cells too, whose stresses are M σₖ M.
        Symmetry::average(self.model.symmetry.planes_of(i), sigma);
        history.iter_mut().for_each(|h| *h /= volume);
        if let Some(slot) = material.stiffest_of_subcells() {
            history[slot] = range
                .clone()
                .enumerate()
                .filter(|&(_, k)| ni.subcell_volume[k] != 0.0)
                .map(|(s, _)| subcell_history[s * stride + slot])
                .fold(f64::INFINITY, f64::min);
        }
        let mut work = 0.0;
        for (slot, k) in range.enumerate() {
            let vk = ni.subcell_volume[k];
            if vk != 0.0 {
                stress[slot] -= *sigma;
                let [.., strain, old] = motion[slot];
                work += vk * j_mid * 0.5 * (old + stress[slot]).dot(&strain);
            }
        }
        Ok(work)
    }

    /// The sub-cell stabilization of point i: updates each living sub-cell's stress τₖ over
    /// the step (with `step`), adds its work to `work_increment`, and sets its force tensor
    /// Vₖ J τₖ Fₖ⁻ᵀ. Returns Σₖ Vₖ τₖ, or None (with `work.inverted` set) when a sub-cell's
    /// deformation gradient is not invertible.
    #[allow(clippy::too_many_arguments)]
    fn stabilize(
        &self,
        i: usize,
        material: &Material,
        failed: bool,
        det: f64,
        step: Option<SubcellStep>,
        subcell_grads: &[(Mat3, Mat3)],
        (subcell_tensor, subcell_stress): (&mut [Mat3], &mut [Mat3]),
        work_increment: &mut f64,
        work: &mut PointWork,
    ) -> Option<Mat3> {
        let ni = self.ni;
        let (lambda, mu) = material.elastic().lame();
        // A re-based point's sub-cells are those of its integration: stress points see more
        // of a mode than an octant's average does (`crate::rebase::Integration`).
        let rebased = self.bases.is_some_and(|b| b[i].is_some());
        let (alpha, sub_cell) = if let Some(rk) = self.model.rk.as_ref().filter(|_| rebased) {
            let integration = rk.rebase_integration;
            let share = integration.stabilization_share();
            (
                share * self.model.controls.stabilization,
                integration.sub_cell(),
            )
        } else {
            (self.model.controls.stabilization, "octant")
        };
        let range = ni.subcell_offsets[i]..ni.subcell_offsets[i + 1];
        let mut subcell_sum = Mat3::zeros();
        for (slot, k) in range.enumerate() {
            let vk = ni.subcell_volume[k];
            if vk == 0.0 {
                // The octant of a dead element.
                subcell_tensor[slot] = Mat3::zeros();
                subcell_stress[slot] = Mat3::zeros();
                continue;
            }
            let (fk, fk_dot) = subcell_grads[slot];
            let det_k = fk.determinant();
            let (true, Some(fk_inv)) = (is_positive(det_k), mat3::inverse(&fk)) else {
                work.inverted = Some((sub_cell, det_k));
                return None;
            };
            let tau = &mut subcell_stress[slot];
            if let Some(step) = step.filter(|s| !s.at_subcells) {
                let dt = self.dt;
                let lk = mat3::mul(&fk_dot, &fk_inv);
                let strain = (0.5 * (lk + lk.transpose()) - step.d_end) * dt;
                let old = mat3::mul_transposed(&mat3::mul(&step.rotation, tau), &step.rotation);
                *tau = old
                    + alpha * (2.0 * mu * strain + Mat3::identity() * (lambda * strain.trace()));
                if let Some(cap) = step.cap {
                    let dev = material::deviator(tau);
                    let vm_squared = 1.5 * dev.dot(&dev);
                    // The root only near or past the cap: sqrt is correctly rounded and
                    // monotonic, so below cap² (1 − 1e-12) the root is below the cap too.
                    if vm_squared > cap * cap * (1.0 - 1e-12) {
                        let vm = vm_squared.sqrt();
                        if vm > cap {
                            *tau -= dev * (1.0 - cap / vm);
                        }
                    }
                }
                if let Some(cap) = step.pressure_cap.filter(|_| det_k >= CRUSHED_SUBCELL * det) {
                    // The volumetric part too: at the elastic bulk modulus it would lock a
                    // flowing metal, whose octants cannot all keep their volume. A sub-cell
                    // crushed far below its point's volume is not flowing: it keeps its
                    // pressure, the only resistance to a crush the point's F does not see.
                    let p = tau.trace() / 3.0;
                    if p.abs() > cap {
                        *tau -= Mat3::identity() * (p - cap.copysign(p));
                    }
                }
                if failed {
                    *tau = crate::fracture::failed_stress(tau);
                }
                *work_increment += vk * step.j_mid * 0.5 * (old + *tau).dot(&strain);
            }
            subcell_tensor[slot] = mat3::mul_transposed(&((vk * det) * *tau), &fk_inv);
            subcell_sum += vk * *tau;
        }
        Some(subcell_sum)
    }
}

/// A scratch slice of `len` entries: the first `len` of `stack` when they fit, otherwise `heap`
/// filled with `len` copies of `stack[0]` (a point with more than eight sub-cells). Callers
/// pass a stack array of one value.
fn scratch<'a, T: Copy>(stack: &'a mut [T; 8], heap: &'a mut Vec<T>, len: usize) -> &'a mut [T] {
    if len <= stack.len() {
        &mut stack[..len]
    } else {
        heap.resize(len, stack[0]);
        &mut heap[..]
    }
}

/// A point with R > 0 that has failed and whose deformation inverted can no longer be
/// represented: it becomes free debris (`crate::fracture`), its mass and momentum kept, with
/// no stress and no force from this evaluation on; the next evolution cuts its links. An FE
/// point, or one that has not failed, stays inverted: a numerical failure.
fn free_inverted_debris(model: &Model, state: &mut State) {
    let Some(fracture) = &mut state.fracture else {
        return;
    };
    let coupling = &state.conversion.coupling;
    let points = &mut state.points;
    let ni = state.approximation.integration(model);
    for i in 0..model.points() {
        if points.work[i].inverted.is_none()
            || !fracture.failed[i]
            || fracture.eroded[i]
            || coupling[i] == 0.0
        {
            continue;
        }
        fracture.eroded[i] = true;
        fracture.pending.push(i);
        fracture.events.push(crate::fracture::Break {
            time: state.clock.time,
            point: i,
            kind: crate::fracture::BreakKind::Inverted,
        });
        let work = &mut points.work[i];
        work.inverted = None;
        work.tensor = Mat3::zeros();
        points.stress[i] = Mat3::zeros();
        for k in ni.subcell_offsets[i]..ni.subcell_offsets[i + 1] {
            points.subcell_tensor[k] = Mat3::zeros();
            points.subcell_stress[k] = Mat3::zeros();
        }
    }
}

/// The first point (in index order) whose deformation gradient is not invertible, as a
/// failure.
fn check_inverted(state: &State) -> Result<(), Failure> {
    let work = &state.points.work;
    let Some(node) = work.par_iter().position_first(|w| w.inverted.is_some()) else {
        return Ok(());
    };
    let (part, det) = work[node].inverted.expect("found by position_first");
    let time = state.clock.time;
    Err(if det.is_finite() {
        Failure::InvertedPoint {
            node,
            time,
            part,
            det,
        }
    } else {
        Failure::NonFinite {
            node,
            time,
            what: "deformation gradient",
        }
    })
}

/// The pressure loads at the current positions and time (none without pressure loads).
fn external_forces(model: &Model, state: &mut State) {
    if model.conditions.pressures.is_empty() {
        return;
    }
    let motion = &mut state.motion;
    motion.external.iter_mut().for_each(|f| *f = Vec3::zeros());
    let free = state.fracture.as_ref().map(|l| l.eroded.as_slice());
    for p in &model.conditions.pressures {
        p.add_forces(&motion.x, state.clock.time, free, &mut motion.external);
    }
}

/// f = f_ext − f_int, f_int gathered over the transposed point and sub-cell stencils (and,
/// where points have R > 0, taken to the nodes through Λ⁻ᵀ).
fn gather_forces(model: &Model, state: &mut State) -> Result<(), Failure> {
    let time = state.clock.time;
    let ni = state
        .approximation
        .stencils
        .as_ref()
        .map_or(&model.integration, |s| &s.integration);
    let work = &state.points.work;
    let subcell_tensor = &state.points.subcell_tensor;
    let internal = |j: usize| {
        let mut f = ni
            .points
            .gather_indexed(&ni.point_gather, j, |row| work[row].tensor)
            + ni.subcells.gather(j, |row| subcell_tensor[row]);
        if let Some(points) = &ni.point_images {
            f += points.gather(j, |row| work[row].tensor);
        }
        if let Some(subcells) = &ni.subcell_images {
            f += subcells.gather(j, |row| subcell_tensor[row]);
        }
        f
    };
    let motion = &mut state.motion;
    let external = &motion.external;
    match (
        state
            .approximation
            .stencils
            .as_ref()
            .and_then(|s| s.rk.as_ref()),
        &mut state.approximation.coefficients,
    ) {
        (Some(rk), Some(c)) => {
            let coefficient_force: Vec<Vec3> = (0..motion.force.len())
                .into_par_iter()
                .map(internal)
                .collect();
            c.iterations.force = rk
                .map
                .solve_transposed(&coefficient_force, &mut c.nodal_internal)
                .map_err(|error| Failure::Transform { time, error })?;
            c.total_iterations += c.iterations.force as u64;
            let nodal = &c.nodal_internal;
            motion
                .force
                .par_iter_mut()
                .enumerate()
                .for_each(|(j, f)| *f = external[j] - nodal[j]);
        }
        _ => motion
            .force
            .par_iter_mut()
            .enumerate()
            .for_each(|(j, f)| *f = external[j] - internal(j)),
    }
    if let Some(node) = motion
        .force
        .par_iter()
        .position_first(|f| !f.iter().all(|c| c.is_finite()))
    {
        return Err(Failure::NonFinite {
            node,
            time,
            what: "force",
        });
    }
    Ok(())
}

/// Splits `data` into the consecutive slices `offsets[i]..offsets[i + 1]`.
fn split_by_offsets<'a, T>(mut data: &'a mut [T], offsets: &[usize]) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(offsets.len().saturating_sub(1));
    for w in offsets.windows(2) {
        let (head, tail) = data.split_at_mut(w[1] - w[0]);
        out.push(head);
        data = tail;
    }
    out
}
