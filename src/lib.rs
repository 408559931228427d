//! kcview: explicit dynamics for high-rate fracture with the evolutionary coupled FEM/RKPM
//! method of KC-FEMFRE (Wu, Magallanes, Choi & Crawford, ASCE J. Eng. Mech. 139(4), 2013),
//! recorded to Rerun.
//!
//! A [`scenario`] file becomes a [`solver::Model`] and a [`solver::State`]; [`solver::step`]
//! advances the state one central-difference step; the [`run`] module drives the steps in a
//! worker thread and hands frames ([`frame`]) to the recorder ([`record`], the only module that
//! talks to Rerun). The discretization lives in [`nodal_integration`], [`fe`], [`rk`],
//! [`transform`] and [`coupling`]; the materials in [`material`]; conditions and loads in
//! [`bc`] and [`blast`]; failure and fragments in [`fracture`]. The formulation with its papers
//! is in `docs/method.md`, the measured choices in `docs/decisions.md`.

#![warn(missing_docs)]
// Index loops over tensor components and stencil entries read like the formulas they
// implement; iterator chains there would hide the indices.
#![allow(clippy::needless_range_loop)]

pub mod bc;
pub mod blast;
pub mod chart;
pub mod coupling;
pub mod debris;
pub mod export;
pub mod fe;
pub mod fracture;
pub mod frame;
pub mod gmsh;
pub mod keyword;
pub mod mat3;
pub mod material;
pub mod material_point;
pub mod mesh;
pub mod nodal_integration;
pub mod rebase;
pub mod record;
pub mod rk;
pub mod run;
pub mod scenario;
pub mod solver;
pub mod study;
pub mod symmetry;
pub mod transform;

/// A 3-vector of f64.
pub type Vec3 = nalgebra::Vector3<f64>;
/// A 3×3 matrix of f64.
pub type Mat3 = nalgebra::Matrix3<f64>;
