//! [`State`]: everything a run changes, in named parts (the clock, the motion, the material
//! points, the energy ledger, the contact outputs, the conversion, the approximation and the
//! fracture state).

use super::energy::EnergyLedger;
use super::forces::compute_forces;
use super::stencils::LiveStencils;
use super::time_step::{stable_time_step, Limiter};
use super::{evolve, is_positive, Failure, Model};
use crate::bc::ProjectileMotion;
use crate::fracture::FractureState;
use crate::material::Material;
use crate::nodal_integration::NodalIntegration;
use crate::{Mat3, Vec3};

/// Everything a run changes.
#[derive(Clone, Debug)]
pub struct State {
    /// Step count, time and time step.
    pub clock: Clock,
    /// Nodal positions, velocities and forces.
    pub motion: Motion,
    /// Stress, material history and work at every integration point.
    pub points: MaterialPoints,
    /// The works done on the body that the points do not hold.
    pub energy: EnergyLedger,
    /// What walls, supports and rigid projectiles did over the last step.
    pub contact: ContactOutputs,
    /// The coupling field R and the conversions so far.
    pub conversion: ConversionState,
    /// The stencils and RK coefficients, once they differ from the model's FE ones.
    pub approximation: Approximation,
    /// Failed and eroded points, living elements and cut links, when the model has fracture
    /// criteria ([`crate::fracture`]).
    pub fracture: Option<FractureState>,
}

/// Step count, time and time step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clock {
    /// Steps taken.
    pub step: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Δt^{n+½}, the step about to be taken (s).
    pub dt: f64,
    /// Δt^{n−½}, the step last taken (s).
    pub dt_prev: f64,
    /// The first time step, the reference for collapse (s).
    pub dt_first: f64,
    /// The smallest step taken so far (s), and the time at which it was chosen (s).
    pub dt_smallest: (f64, f64),
    /// The element or RK point that set the current time step.
    pub limiter: Limiter,
}

/// Nodal positions, velocities and forces.
#[derive(Clone, Debug)]
pub struct Motion {
    /// Current positions x (m).
    pub x: Vec<Vec3>,
    /// Velocities v at the last half step (m/s).
    pub v: Vec<Vec3>,
    /// Net force f_ext − f_int at the current time (N).
    pub force: Vec<Vec3>,
    /// External forces at the current time (N).
    pub external: Vec<Vec3>,
}

/// Stress, material history and work at every integration point (= node) and its sub-cells.
#[derive(Clone, Debug)]
pub struct MaterialPoints {
    /// Cauchy stress σ at every point (Pa).
    pub stress: Vec<Mat3>,
    /// Material history, `history_stride` values per point.
    pub history: Vec<f64>,
    /// Per-point work of the last force evaluation.
    pub work: Vec<PointWork>,
    /// Stabilization stress τₖ of every sub-cell (Pa); where the material is evaluated at the
    /// sub-cells, the sub-cell's stress less its point's.
    pub subcell_stress: Vec<Mat3>,
    /// Material history of every sub-cell, `history_stride` values each, where some material
    /// is evaluated at the sub-cells ([`crate::material::Material::at_subcells`]; empty
    /// otherwise).
    pub subcell_history: Vec<f64>,
    /// Sub-cell tensors Vₖ J τₖ Fₖ⁻ᵀ that the sub-cell stencils gather into forces.
    pub(super) subcell_tensor: Vec<Mat3>,
}

/// What walls, supports and rigid projectiles did over the last step.
#[derive(Clone, Debug)]
pub struct ContactOutputs {
    /// Force each rigid wall exerted on the body over the last step (N).
    pub wall_forces: Vec<Vec3>,
    /// Force each kinematic condition exerted on its nodes over the last step, Σ m Δv / Δt
    /// over the components it prescribes (N): the reaction a support or a loading platen
    /// carries.
    pub reactions: Vec<Vec3>,
    /// Every rigid projectile's tip and speed along its axis at the last half step.
    pub projectiles: Vec<ProjectileMotion>,
}

/// The coupling field R and the conversions so far.
#[derive(Clone, Debug)]
pub struct ConversionState {
    /// The coupling field R (0 = FE, 1 = RK) at every point.
    pub coupling: Vec<f64>,
    /// Points whose trigger has fired.
    pub fired: Vec<bool>,
    /// Every conversion so far, in order.
    pub events: Vec<Conversion>,
    /// Every step that re-based points, in order ([`crate::rebase`]).
    pub rebasings: Vec<Rebasing>,
}

/// A step that gave points a new basis on the current configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct Rebasing {
    /// Simulated time (s).
    pub time: f64,
    /// The points re-based.
    pub points: usize,
    /// Iterations of the integration-constraint correction.
    pub iterations: usize,
    /// Its largest residual, relative to the largest target.
    pub residual: f64,
    /// The relaxation of the constraint it took (0: none; infinite: no correction,
    /// [`crate::rebase::correct`]).
    pub relaxation: f64,
    /// The wall time it took (s): what a reset costs, reported, never used.
    pub seconds: f64,
}

/// A trigger that fired: the conversion of a point.
#[derive(Clone, Debug, PartialEq)]
pub struct Conversion {
    /// Simulated time (s).
    pub time: f64,
    /// The point.
    pub point: usize,
    /// The trigger's variable.
    pub variable: String,
    /// Its value at the point.
    pub value: f64,
}

/// The stencils and RK coefficients of a state whose coupling field or links differ from the
/// model's FE ones (none while they do not).
#[derive(Clone, Debug, Default)]
pub struct Approximation {
    /// Stencils (and the map Λ) of the current coupling field and links.
    pub stencils: Option<LiveStencils>,
    /// RK coefficients of the motion, once some point has R > 0.
    pub coefficients: Option<Coefficients>,
}

impl Approximation {
    /// The point volumes and stencils in use: the live ones, or the model's FE ones.
    pub fn integration<'a>(&'a self, model: &'a Model) -> &'a NodalIntegration {
        self.stencils
            .as_ref()
            .map_or(&model.integration, |s| &s.integration)
    }

    /// The map between RK coefficients and nodal values, once some point has R > 0.
    pub fn rk_map(&self) -> Option<&super::stencils::RkMap> {
        self.stencils.as_ref().and_then(|s| s.rk.as_ref())
    }
}

/// Work accumulated by a point, or its increments over one step (J).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Works {
    /// Stress work of the material.
    pub internal: f64,
    /// Work of the sub-cell stabilization stresses.
    pub stabilization: f64,
    /// Work of the bulk viscosity.
    pub viscous: f64,
}

/// Per-point quantities of the last force evaluation.
#[derive(Clone, Copy, Debug)]
pub struct PointWork {
    /// Deformation gradient F.
    pub def_grad: Mat3,
    /// V P − Σₖ Vₖ J τₖ F⁻ᵀ: the tensor the point's stencil gathers into forces.
    pub tensor: Mat3,
    /// tr D (1/s).
    pub trace_d: f64,
    /// Bulk-viscosity pressure q (Pa).
    pub q: f64,
    /// The work accumulated so far.
    pub total: Works,
    /// The last step's increments of `total`.
    pub last: Works,
    /// Set when a deformation gradient of the point is not invertible: which one, and its
    /// determinant.
    pub inverted: Option<(&'static str, f64)>,
}

impl Default for PointWork {
    fn default() -> Self {
        PointWork {
            def_grad: Mat3::identity(),
            tensor: Mat3::zeros(),
            trace_d: 0.0,
            q: 0.0,
            total: Works::default(),
            last: Works::default(),
            inverted: None,
        }
    }
}

/// Iterations of the two nodal-value solves of a step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SolveIterations {
    /// The velocity solve dᵥ = Λ⁻¹ v.
    pub velocity: usize,
    /// The force solve f_u = Λ⁻ᵀ f_d.
    pub force: usize,
}

/// RK coefficients of the motion (x = Λ dₓ, v = Λ dᵥ) and the last nodal internal force, the
/// starting points of the next solves.
#[derive(Clone, Debug)]
pub struct Coefficients {
    /// Position coefficients dₓ (m).
    pub x: Vec<Vec3>,
    /// Velocity coefficients dᵥ (m/s).
    pub v: Vec<Vec3>,
    /// Nodal internal force Λ⁻ᵀ f_d (N).
    pub(super) nodal_internal: Vec<Vec3>,
    /// Iterations of the last velocity and force solves.
    pub iterations: SolveIterations,
    /// Iterations of every solve so far.
    pub total_iterations: u64,
}

impl Coefficients {
    /// Coefficients of the reference configuration at rest (to be synchronized).
    pub(super) fn new(model: &Model) -> Coefficients {
        let n = model.points();
        Coefficients {
            x: model.mesh.nodes.clone(),
            v: vec![Vec3::zeros(); n],
            nodal_internal: vec![Vec3::zeros(); n],
            iterations: SolveIterations::default(),
            total_iterations: 0,
        }
    }
}

impl State {
    /// The state at t = 0: reference positions, the given initial velocities, zero stress.
    /// Computes the forces at t = 0 and the first time step.
    pub fn new(model: &Model, velocity: Vec<Vec3>) -> Result<State, Failure> {
        let n = model.points();
        let mut history = vec![0.0; n * model.history_stride];
        for (i, h) in history.chunks_mut(model.history_stride).enumerate() {
            let m = model.material_of(i);
            m.initial_history(&mut h[..m.variables().len()], model.initial_temperature);
        }
        let subcells = model.integration.subcell_volume.len();
        let subcell_history = if model.materials.iter().any(Material::at_subcells) {
            let stride = model.history_stride;
            let offsets = &model.integration.subcell_offsets;
            let mut h = Vec::with_capacity(subcells * stride);
            for (i, point) in history.chunks(stride).enumerate() {
                for _ in offsets[i]..offsets[i + 1] {
                    h.extend_from_slice(point);
                }
            }
            h
        } else {
            Vec::new()
        };
        let mut state = State {
            clock: Clock {
                step: 0,
                time: 0.0,
                dt: 0.0,
                dt_prev: 0.0,
                dt_first: 0.0,
                dt_smallest: (f64::INFINITY, 0.0),
                limiter: Limiter::Element(0),
            },
            motion: Motion {
                x: model.mesh.nodes.clone(),
                v: velocity,
                force: vec![Vec3::zeros(); n],
                external: vec![Vec3::zeros(); n],
            },
            points: MaterialPoints {
                stress: vec![Mat3::zeros(); n],
                history,
                work: vec![PointWork::default(); n],
                subcell_stress: vec![Mat3::zeros(); subcells],
                subcell_history,
                subcell_tensor: vec![Mat3::zeros(); subcells],
            },
            energy: EnergyLedger::default(),
            contact: ContactOutputs {
                wall_forces: vec![Vec3::zeros(); model.conditions.walls.len()],
                reactions: vec![Vec3::zeros(); model.conditions.kinematic.len()],
                projectiles: model
                    .conditions
                    .projectiles
                    .iter()
                    .map(|p| ProjectileMotion {
                        tip: p.tip,
                        speed: p.speed,
                    })
                    .collect(),
            },
            conversion: ConversionState {
                coupling: model
                    .rk
                    .as_ref()
                    .map_or_else(|| vec![0.0; n], |rk| rk.coupling.clone()),
                fired: vec![false; n],
                events: Vec::new(),
                rebasings: Vec::new(),
            },
            approximation: Approximation::default(),
            fracture: model
                .fracture
                .as_ref()
                .map(|_| FractureState::new(n, model.mesh.hexes.len())),
        };
        let coupling = &state.conversion.coupling;
        if coupling.iter().any(|&r| r > 0.0) {
            let changed: Vec<usize> = (0..n).filter(|&i| coupling[i] > 0.0).collect();
            let adjacent = model.mesh.node_elements();
            let points = evolve::element_neighbourhood(&model.mesh, &adjacent, &changed);
            let mut stencils = LiveStencils::new(model);
            stencils
                .update(model, coupling, None, &points, &changed, &adjacent, None)
                .map_err(|error| Failure::RkSupport { time: 0.0, error })?;
            // Congruent neighbourhoods give RK octant rows of the same weights: one copy each.
            stencils
                .integration
                .subcells
                .share_equal_weights(crate::nodal_integration::SHARED_WEIGHT_TOLERANCE);
            state.approximation = Approximation {
                stencils: Some(stencils),
                coefficients: Some(Coefficients::new(model)),
            };
        }
        for condition in &model.conditions.kinematic {
            condition.apply(0.0, &mut state.motion.v, &model.mass, None);
        }
        state.sync_coefficients(model)?;
        compute_forces(model, &mut state, 0.0)?;
        if let Some(c) = &mut state.approximation.coefficients {
            // The mean iterations per step count the steps' solves only.
            c.total_iterations = 0;
        }
        let (dt, limiter) = stable_time_step(model, &state)?;
        if !(dt.is_finite() && is_positive(dt)) {
            return Err(Failure::NoTimeStep { limiter, dt });
        }
        state.clock.dt = dt;
        state.clock.dt_first = dt;
        state.clock.dt_smallest = (dt, 0.0);
        state.clock.limiter = limiter;
        state.energy.initial = state.energies(model).total();
        Ok(state)
    }

    /// Memory held by the state's arrays (bytes).
    pub fn bytes(&self) -> usize {
        use std::mem::size_of_val;
        let (motion, points) = (&self.motion, &self.points);
        size_of_val(&motion.x[..])
            + size_of_val(&motion.v[..])
            + size_of_val(&points.stress[..])
            + size_of_val(&points.history[..])
            + size_of_val(&self.conversion.coupling[..])
            + size_of_val(&points.work[..])
            + size_of_val(&motion.force[..])
            + size_of_val(&motion.external[..])
            + size_of_val(&points.subcell_stress[..])
            + size_of_val(&points.subcell_history[..])
            + size_of_val(&points.subcell_tensor[..])
            + self
                .approximation
                .stencils
                .as_ref()
                .map_or(0, LiveStencils::bytes)
            + self.approximation.coefficients.as_ref().map_or(0, |c| {
                size_of_val(&c.x[..]) + size_of_val(&c.v[..]) + size_of_val(&c.nodal_internal[..])
            })
    }

    /// Solves for the RK coefficients of the current nodal positions and velocities (nothing
    /// to do for FE points): dₓ = X + Λ⁻¹(x − X), dᵥ = Λ⁻¹ v.
    pub fn sync_coefficients(&mut self, model: &Model) -> Result<(), Failure> {
        let approximation = &mut self.approximation;
        let (Some(rk), Some(c)) = (
            approximation.stencils.as_ref().and_then(|s| s.rk.as_ref()),
            &mut approximation.coefficients,
        ) else {
            return Ok(());
        };
        let time = self.clock.time;
        let failed = |error| Failure::Transform { time, error };
        let displacement: Vec<Vec3> = self
            .motion
            .x
            .iter()
            .zip(&model.mesh.nodes)
            .map(|(x, r)| x - r)
            .collect();
        let mut d: Vec<Vec3> =
            c.x.iter()
                .zip(&model.mesh.nodes)
                .map(|(d, r)| d - r)
                .collect();
        rk.map.solve(&displacement, &mut d).map_err(failed)?;
        for ((cx, r), d) in c.x.iter_mut().zip(&model.mesh.nodes).zip(&d) {
            *cx = r + d;
        }
        c.iterations.velocity = rk.map.solve(&self.motion.v, &mut c.v).map_err(failed)?;
        Ok(())
    }

    /// Re-bases the fully converted points `points` (sorted) on the current configuration
    /// now, as a step does when their deformation passes the tolerance
    /// ([`crate::rebase`]), and solves for the RK coefficients afresh.
    pub fn rebase(&mut self, model: &Model, points: &[usize]) -> Result<(), Failure> {
        let adjacent = model.mesh.node_elements();
        super::rebase::rebase(model, self, points, &adjacent)?;
        self.sync_coefficients(model)
    }

    /// The history values of point i.
    pub fn history_of(&self, model: &Model, i: usize) -> &[f64] {
        let s = model.history_stride;
        &self.points.history[i * s..(i + 1) * s]
    }

    /// The fragments of the body now ([`crate::fracture`]).
    pub fn fragments(&self, model: &Model) -> crate::fracture::Fragments {
        let ni = self.approximation.integration(model);
        let point_links =
            (0..model.points()).flat_map(|i| ni.point_nodes(i).into_iter().map(move |j| (i, j)));
        // A link to a mirror image joins the point to the image's node: the model holds each
        // piece once, with its mirror images.
        let image_links = ni.point_images.iter().flat_map(|images| {
            let rows = &images.stencils;
            (0..rows.rows())
                .flat_map(move |i| rows.row_nodes(i).iter().map(move |&j| (i, j as usize)))
        });
        let stencil_links = point_links.chain(image_links);
        let map_links = self.approximation.rk_map().into_iter().flat_map(|rk| {
            (0..rk.rows()).flat_map(move |k| {
                rk.row(k)
                    .iter()
                    .map(move |&(j, _)| (k, j))
                    .chain(rk.row_images(k).iter().map(move |&(j, _, _)| (k, j)))
            })
        });
        crate::fracture::fragments(
            model.points(),
            stencil_links.chain(map_links),
            &model.mass,
            &self.motion.x,
            &self.motion.v,
        )
    }

    /// A named state variable at point i, if its material has it.
    pub fn variable(&self, model: &Model, i: usize, name: &str) -> Option<f64> {
        model
            .material_of(i)
            .variable(name)
            .map(|k| self.history_of(model, i)[k])
    }
}
