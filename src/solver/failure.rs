//! Numerical failures: what ends a run before its end time (not the failure of material,
//! which [`crate::fracture`] models and which a run carries on through).

use super::Limiter;
use crate::transform::NotConverged;

/// A numerical failure that ends a run.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Failure {
    /// An element's volume is no longer positive.
    #[error("element {element} inverted at t = {time:.6e} s (volume {volume:.3e} m³)")]
    InvertedElement {
        /// Element index.
        element: usize,
        /// Simulated time (s).
        time: f64,
        /// Its current volume (m³).
        volume: f64,
    },
    /// The deformation gradient at a point is no longer invertible.
    #[error("point {node} inverted at t = {time:.6e} s ({part}: det F = {det:.3e})")]
    InvertedPoint {
        /// Node index.
        node: usize,
        /// Simulated time (s).
        time: f64,
        /// Which deformation gradient: the point's, at mid-step, or one of its octants'.
        part: &'static str,
        /// Its determinant.
        det: f64,
    },
    /// RK shape functions could not be built for a converting point.
    #[error("at t = {time:.6e} s: {error}")]
    RkSupport {
        /// Simulated time (s).
        time: f64,
        /// The moment matrix that failed.
        error: crate::rk::IllConditioned,
    },
    /// The map between RK coefficients and nodal values could not be inverted.
    #[error("at t = {time:.6e} s: {error}")]
    Transform {
        /// Simulated time (s).
        time: f64,
        /// The solve that failed.
        error: NotConverged,
    },
    /// A non-finite value appeared.
    #[error("non-finite {what} at node {node} at t = {time:.6e} s")]
    NonFinite {
        /// Node index.
        node: usize,
        /// Simulated time (s).
        time: f64,
        /// Which quantity.
        what: &'static str,
    },
    /// The initial state has no usable stable time step.
    #[error("no usable stable time step ({dt:e} s at {limiter}): check the densities and elastic moduli")]
    NoTimeStep {
        /// The element or point that sets the step.
        limiter: Limiter,
        /// The step (s).
        dt: f64,
    },
    /// The stable time step fell below the collapse limit.
    #[error(
        "time step collapsed to {dt:.3e} s (limit {limit:.3e} s) at {limiter}, t = {time:.6e} s"
    )]
    TimeStepCollapse {
        /// The element or point that sets the step.
        limiter: Limiter,
        /// Simulated time (s).
        time: f64,
        /// The step (s).
        dt: f64,
        /// The collapse limit (s).
        limit: f64,
    },
}

impl Failure {
    /// The cause in a few words, for tables: "inverted element", "time-step collapse", ….
    pub fn cause(&self) -> &'static str {
        match self {
            Failure::InvertedElement { .. } => "inverted element",
            Failure::InvertedPoint { .. } => "inverted point",
            Failure::RkSupport { .. } => "RK support",
            Failure::Transform { .. } => "RK nodal-value solve",
            Failure::NonFinite { .. } => "non-finite value",
            Failure::NoTimeStep { .. } => "no time step",
            Failure::TimeStepCollapse { .. } => "time-step collapse",
        }
    }

    /// The simulated time of the failure (s); 0 for a model that could not start.
    pub fn time(&self) -> f64 {
        match self {
            Failure::InvertedElement { time, .. }
            | Failure::InvertedPoint { time, .. }
            | Failure::RkSupport { time, .. }
            | Failure::Transform { time, .. }
            | Failure::NonFinite { time, .. }
            | Failure::TimeStepCollapse { time, .. } => *time,
            Failure::NoTimeStep { .. } => 0.0,
        }
    }
}
