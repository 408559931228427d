//! The explicit central-difference solver: [`Model`] (what a run does not change), [`State`]
//! (what it does), and [`step`], which advances the state by one time step.
//!
//! # One step (Belytschko, Liu & Moran, Nonlinear Finite Elements for Continua and
//! Structures, Box 6.1)
//!
//! With x^n, v^{n−½} and the net nodal force f^n = f_ext^n − f_int^n known, [`step`] runs:
//!
//! 1. velocities: v^{n+½} = v^{n−½} + Δt^n M⁻¹ f^n, Δt^n = ½ (Δt^{n−½} + Δt^{n+½});
//! 2. conditions and contact ([`crate::bc`]): kinematic conditions (fixed, prescribed velocity
//!    at t^{n+½}, symmetry) overwrite their components; rigid walls remove the normal velocity
//!    that would carry a node through them; rigid projectiles move the nodes that would end the
//!    step inside them onto their surface and are slowed down by the nodes' impulses; the work
//!    of the loads over the step;
//! 3. positions: x^{n+1} = x^n + Δt^{n+½} v^{n+½};
//! 4. evolution (`evolve.rs`): conversion triggers and failure criteria met by the last stress
//!    update fire, and the stencils they touch are rebuilt; RK coefficients follow the nodal
//!    motion;
//! 5. forces ([`forces`]): at every point F and Ḟ from the stencils, the material's stress,
//!    the bulk viscosity, the sub-cell stabilization, and the gather of f_int^{n+1};
//! 6. the next time step ([`time_step`]).
//!
//! The energy balance is in [`energy`]; the formulation in full, with its references, is in
//! `docs/method.md`.
//!
//! # Determinism
//!
//! Per-point work runs in parallel but writes only its own entries; forces are gathered over
//! transposed stencils in a fixed order; sums use fixed chunks added in order. Results are
//! bit-identical for any number of threads.

pub mod energy;
mod evolve;
mod failure;
pub mod forces;
mod model;
mod rebase;
mod state;
mod stencils;
mod step;
pub mod time_step;

pub use energy::{fixed_sum, BalanceMonitor, Energies, EnergyLedger, STABILIZATION_RULE_OF_THUMB};
pub use failure::Failure;
pub use forces::compute_forces;
pub use model::{Controls, Model, RkSpace, MIN_TIME_STEP_RATIO};
pub use state::{
    Approximation, Clock, Coefficients, ContactOutputs, Conversion, ConversionState,
    MaterialPoints, Motion, PointWork, Rebasing, SolveIterations, State, Works,
};
pub use stencils::{LiveStencils, RkMap};
pub use step::step;
pub use time_step::{stable_time_step, Limiter, RK_TIME_STEP_FACTOR};

/// x > 0, false for NaN: the test a volume or a det F must pass.
fn is_positive(x: f64) -> bool {
    x > 0.0
}
