//! The scenario file's schema: serde types with their defaults. Every table refuses unknown
//! fields; what the schema alone cannot check, [`super::validate`] does.

use serde::{Deserialize, Serialize};

use crate::blast::Burst;
use crate::mesh::Axis;
use crate::solver::Controls;
use crate::Vec3;

use super::materials::MaterialSection;

/// A scenario file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name of the scenario (default: the file stem).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// One line saying what the scenario shows.
    #[serde(default)]
    pub description: String,
    /// The method: "fe", "rk" or "coupled" (default "fe").
    #[serde(default)]
    pub method: Method,
    /// End time (s).
    pub end_time: f64,
    /// Initial temperature of the body (K, default 293).
    #[serde(default = "default_temperature")]
    pub initial_temperature: f64,
    /// Output cadence.
    #[serde(default)]
    pub output: Output,
    /// Solver controls.
    #[serde(default)]
    pub solver: SolverSection,
    /// The mesh.
    pub mesh: MeshSection,
    /// The materials.
    pub material: Vec<MaterialSection>,
    /// Conditions and loads.
    #[serde(default)]
    pub condition: Vec<ConditionSection>,
    /// Triggers of the FE → RK conversion (method "coupled").
    #[serde(default)]
    pub trigger: Vec<TriggerSection>,
    /// The conversion zone a trigger opens.
    #[serde(default)]
    pub coupling: CouplingSection,
    /// Failure, erosion and fragmentation (none: points never fail).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fracture: Option<FractureSection>,
}

/// When points fail, erode and break apart ([`crate::fracture`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FractureSection {
    /// A point fails (no deviatoric stress, no tension) where this variable reaches its
    /// threshold.
    #[serde(default)]
    pub failure: Option<TriggerSection>,
    /// A point not fully converted to RK erodes (free debris, its mass kept) at this
    /// effective plastic strain.
    #[serde(default)]
    pub erosion_plastic_strain: Option<f64>,
    /// A link breaks when it grows past this multiple of its reference length (more than 1).
    #[serde(default)]
    pub link_stretch: Option<f64>,
    /// Crack tracking: a point fails only on the path of the crack around it (default: none,
    /// a point fails wherever its condition holds).
    #[serde(default)]
    pub tracking: Option<TrackingSection>,
    /// Free debris collides with the body and with other debris (default false: it passes
    /// through them).
    #[serde(default)]
    pub debris_contact: bool,
}

/// Crack tracking ([`crate::fracture`]), in node spacings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackingSection {
    /// The crack around a point: the failed points within this many spacings (default 3).
    pub radius: f64,
    /// On the crack's path: within this many spacings of its plane (default 0.5).
    pub half_width: f64,
}

impl Default for TrackingSection {
    fn default() -> Self {
        TrackingSection {
            radius: 3.0,
            half_width: 0.5,
        }
    }
}

/// A trigger: conversion starts at a point where `variable` reaches `threshold`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TriggerSection {
    /// A state variable of the body's material (e.g. "plastic_strain").
    pub variable: String,
    /// The value at which the trigger fires.
    pub threshold: f64,
}

/// The conversion zone: R = 1 within d1 of a triggering point, falling to 0 at d2.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CouplingSection {
    /// d1 (m, default 0: the triggering point's support radius, which is also the least).
    pub d1: f64,
    /// d2 / d1 (default 1.2, more than 1).
    pub d2_ratio: f64,
}

impl Default for CouplingSection {
    fn default() -> Self {
        let z = crate::coupling::Zone::default();
        CouplingSection {
            d1: z.d1,
            d2_ratio: z.ratio,
        }
    }
}

pub(super) fn default_temperature() -> f64 {
    293.0
}

/// The discretization method.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Finite elements everywhere (R ≡ 0).
    #[default]
    Fe,
    /// Reproducing-kernel particles everywhere (R ≡ 1).
    Rk,
    /// FE converting to RK where the material fails.
    Coupled,
}

impl Method {
    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Fe => "fe",
            Method::Rk => "rk",
            Method::Coupled => "coupled",
        }
    }
}

/// Output cadence.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Simulated time between frames (s; default: end_time / 100).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interval: Option<f64>,
    /// Steps between samples of the energy and time-step histories (default 10).
    #[serde(default = "default_history_every")]
    pub history_every: u64,
    /// The per-point field that colours the points (default "plastic_strain"); one of
    /// the [`crate::frame::Field`] names.
    #[serde(default = "default_color")]
    pub color: String,
}

fn default_history_every() -> u64 {
    10
}
fn default_color() -> String {
    "plastic_strain".into()
}

impl Default for Output {
    fn default() -> Self {
        Output {
            interval: None,
            history_every: default_history_every(),
            color: default_color(),
        }
    }
}

/// Solver controls; see [`Controls`] for what each does.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSection {
    /// Safety factor on the stable time step (default 0.9).
    pub time_step_safety: f64,
    /// Linear bulk-viscosity coefficient (default 0.06).
    pub bulk_viscosity_linear: f64,
    /// Quadratic bulk-viscosity coefficient (default 1.5).
    pub bulk_viscosity_quadratic: f64,
    /// Stabilization factor α of the nodal integration (default 1.0).
    pub stabilization: f64,
    /// A stable step below this fraction of the first step ends the run as a time-step
    /// collapse (default [`crate::solver::MIN_TIME_STEP_RATIO`]).
    pub min_time_step_ratio: f64,
    /// Normalized RK support c: a kernel reaches c times the local nodal spacing along each
    /// axis (default [`crate::rk::DEFAULT_SUPPORT`]); used by RK points.
    pub rk_support: f64,
    /// Whether fully converted points are re-based on the current configuration when their
    /// deformation since the last basis passes `rebase_strain` (default false until the scene
    /// comparisons are measured; [`crate::rebase`]).
    pub rebase: bool,
    /// The logarithmic principal stretch since the last basis that re-bases a fully
    /// converted point (default [`crate::rebase::DEFAULT_STRAIN`]).
    pub rebase_strain: f64,
    /// How re-based points are integrated: `"stress_points"` (default) or
    /// `"smoothing_domains"` ([`crate::rebase::Integration`]).
    pub rebase_integration: crate::rebase::Integration,
}

impl Default for SolverSection {
    fn default() -> Self {
        let c = Controls::default();
        SolverSection {
            time_step_safety: c.time_step_safety,
            bulk_viscosity_linear: c.bulk_linear,
            bulk_viscosity_quadratic: c.bulk_quadratic,
            stabilization: c.stabilization,
            min_time_step_ratio: c.min_time_step_ratio,
            rk_support: crate::rk::DEFAULT_SUPPORT,
            rebase: false,
            rebase_strain: crate::rebase::DEFAULT_STRAIN,
            rebase_integration: crate::rebase::Integration::default(),
        }
    }
}

/// The mesh generator and its parameters (lengths in m).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum MeshSection {
    /// A box from `origin` to `origin + size`.
    Block {
        /// Lower corner (default [0, 0, 0]).
        #[serde(default)]
        origin: [f64; 3],
        /// Edge lengths.
        size: [f64; 3],
        /// Elements along x, y, z.
        divisions: [usize; 3],
        /// Along each axis, the size of the last element over the first's, the sizes in
        /// geometric progression from the origin's side (default [1, 1, 1]: uniform). A ratio
        /// above 1 refines towards the origin: towards a symmetry plane, say.
        #[serde(default = "uniform_grading")]
        grading: [f64; 3],
        /// Boxes whose elements are cut away (an element goes when its centroid lies inside):
        /// notches, slots, holes.
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        cutouts: Vec<Cutout>,
        /// Name of the body's material.
        material: String,
    },
    /// A solid cylinder along +z from z = 0, O-grid layout (see [`crate::mesh::Mesh::cylinder`]).
    Cylinder {
        /// Radius.
        radius: f64,
        /// Length.
        length: f64,
        /// Elements across the radius.
        radial_divisions: usize,
        /// Elements along the axis.
        axial_divisions: usize,
        /// Only the quarter x ≥ 0, y ≥ 0 (default false).
        #[serde(default)]
        quarter: bool,
        /// Name of the body's material.
        material: String,
    },
    /// A wide-flange (I) section along +z from z = 0, flanges across x at y = 0 and y =
    /// `depth`, centred on x = 0 (see [`crate::mesh::Mesh::wide_flange`]).
    WideFlange {
        /// Depth d, outside to outside of the flanges.
        depth: f64,
        /// Flange width b_f.
        flange_width: f64,
        /// Flange thickness t_f.
        flange_thickness: f64,
        /// Web thickness t_w.
        web_thickness: f64,
        /// Length.
        length: f64,
        /// Elements across each part.
        divisions: FlangeDivisions,
        /// Only x ≥ 0: a symmetry plane through the web (default false).
        #[serde(default)]
        half: bool,
        /// Only y ≤ depth / 2: a symmetry plane across the web at mid-depth, one flange kept
        /// (default false).
        #[serde(default)]
        half_depth: bool,
        /// Only z ≤ length / 2: a symmetry plane at mid-length (default false).
        #[serde(default)]
        half_length: bool,
        /// Name of the body's material.
        material: String,
    },
    /// A mesh read from a file: an LS-DYNA keyword deck ([`crate::keyword`]) or a Gmsh mesh
    /// ([`crate::gmsh`]).
    File {
        /// The file, relative to the scenario file's folder (to the current folder for a
        /// built-in scenario).
        path: String,
        /// Its format (default: from the extension, `.k`, `.key` or `.dyn` for `keyword`, `.msh`
        /// for `gmsh`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        format: Option<MeshFormat>,
        /// Every coordinate times this (default 1; 1e-3 for a deck in millimetres).
        #[serde(default = "unit_scale")]
        scale: f64,
        /// Name of the body's material, every part's (or give `parts`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        material: Option<String>,
        /// Part id → material name, for every part of the file (or give `material`). kcview
        /// keeps one material per node: parts of different materials must not share a node.
        #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
        parts: std::collections::BTreeMap<String, String>,
    },
}

/// The formats of mesh files.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MeshFormat {
    /// An LS-DYNA keyword deck.
    Keyword,
    /// A Gmsh mesh, format 4.1 (ASCII or binary).
    Gmsh,
}

impl MeshFormat {
    /// The format a file's extension names.
    pub fn of_path(path: &str) -> Option<MeshFormat> {
        let ext = std::path::Path::new(path)
            .extension()?
            .to_string_lossy()
            .to_ascii_lowercase();
        match ext.as_str() {
            "k" | "key" | "dyn" => Some(MeshFormat::Keyword),
            "msh" => Some(MeshFormat::Gmsh),
            _ => None,
        }
    }
}

fn unit_scale() -> f64 {
    1.0
}

/// The elements across each part of a wide-flange section.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlangeDivisions {
    /// Across a flange's thickness.
    pub flange_thickness: usize,
    /// Across each outstand (the flange beyond the web).
    pub outstand: usize,
    /// Across the web's thickness (the full web, even for a half section).
    pub web_thickness: usize,
    /// Along the web's clear depth between the flanges.
    pub web_depth: usize,
    /// Along the length.
    pub length: usize,
}

/// A box cut out of a block mesh (m).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cutout {
    /// Lower corner.
    pub min: [f64; 3],
    /// Upper corner.
    pub max: [f64; 3],
}

impl Cutout {
    /// Whether `x` lies strictly inside.
    pub(super) fn contains(&self, x: Vec3) -> bool {
        (0..3).all(|a| self.min[a] < x[a] && x[a] < self.max[a])
    }
}

/// A set of nodes (or of boundary faces whose nodes all belong to it), by one geometric
/// predicate on the reference coordinates: `{ all = true }`, `{ plane = "z", at = 0.0 }`
/// (within `tolerance`, default 1e-6 of the body's size) or `{ min = [..], max = [..] }`; or,
/// for nodes of a mesh file, one of its node sets, `{ set = 3 }` or `{ set = "TOP" }`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Selection {
    /// Every node.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub all: Option<bool>,
    /// The axis normal to the plane.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plane: Option<Axis>,
    /// The plane's coordinate along `plane` (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub at: Option<f64>,
    /// Lower corner of a box.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min: Option<[f64; 3]>,
    /// Upper corner of a box.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max: Option<[f64; 3]>,
    /// Distance within which a node is on the plane or in the box (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
    /// A node set of a mesh file (`*SET_NODE_LIST`), by id or by title.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub set: Option<SetName>,
}

/// A set of a mesh file: its id or its title.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum SetName {
    /// The set's id.
    Id(i64),
    /// The set's title.
    Title(String),
}

impl std::fmt::Display for SetName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SetName::Id(id) => write!(f, "{id}"),
            SetName::Title(t) => write!(f, "'{t}'"),
        }
    }
}

/// Velocity components, each optional (m/s).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Components {
    /// x component.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x: Option<f64>,
    /// y component.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y: Option<f64>,
    /// z component.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub z: Option<f64>,
}

/// A condition or load.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ConditionSection {
    /// Zero velocity in the given components (default all).
    Fixed {
        /// The nodes.
        nodes: Selection,
        /// Fixed components (default ["x", "y", "z"]).
        #[serde(default = "all_axes")]
        components: Vec<Axis>,
    },
    /// Prescribed velocity components, times a load curve.
    Velocity {
        /// The nodes.
        nodes: Selection,
        /// The prescribed components (m/s).
        velocity: Components,
        /// Load curve [[t, factor], ...] (default: constant 1).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        curve: Option<Vec<[f64; 2]>>,
    },
    /// A symmetry plane normal to `axis` at `at`: the normal velocity is zero there.
    Symmetry {
        /// Normal of the plane.
        axis: Axis,
        /// Position of the plane (m, default 0).
        #[serde(default)]
        at: f64,
    },
    /// Initial velocity.
    InitialVelocity {
        /// The nodes (default all).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        nodes: Option<Selection>,
        /// Velocity (m/s).
        velocity: [f64; 3],
    },
    /// A fixed, frictionless rigid plane.
    RigidWall {
        /// A point of the plane (m).
        point: [f64; 3],
        /// Normal pointing towards the body.
        normal: [f64; 3],
    },
    /// A rigid projectile of revolution moving along its axis, with kinematic contact.
    RigidProjectile {
        /// "flat" or "ogive".
        nose: NoseKind,
        /// Caliber-radius-head of an ogive nose (≥ 0.5; 0.5 is a hemisphere).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        crh: Option<f64>,
        /// Shank radius (m).
        radius: f64,
        /// Length from the tip to the rear face (m).
        length: f64,
        /// Mass of the modelled part (kg): a quarter model carries a quarter of the mass.
        mass: f64,
        /// Position of the tip at t = 0 (m).
        tip: [f64; 3],
        /// Initial velocity (m/s); its direction is the axis.
        velocity: [f64; 3],
    },
    /// Pressure on boundary faces (positive pushes into the body), times a load curve.
    Pressure {
        /// Faces whose nodes all lie in this selection.
        faces: Selection,
        /// Pressure (Pa).
        pressure: f64,
        /// Load curve [[t, factor], ...] (default: constant 1).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        curve: Option<Vec<[f64; 2]>>,
    },
    /// Air blast from a TNT charge ([`crate::blast`]): each boundary face takes its own
    /// triangular pulse from the Kingery–Bulmash fits, by its distance and angle to the charge.
    /// Faces on a symmetry plane of the scenario are inside the full body and take none.
    Blast {
        /// TNT-equivalent mass of the whole charge (kg), also in a symmetric model (the load
        /// is a pressure, so a symmetry plane needs no share of it).
        charge: f64,
        /// Centre of the charge (m).
        position: [f64; 3],
        /// "free-air" (default) or "surface" (on the ground: a hemispherical burst).
        #[serde(default)]
        burst: Burst,
        /// Time of detonation (s, default 0).
        #[serde(default)]
        detonation: f64,
        /// Faces whose nodes all lie in this selection (default: every boundary face).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        faces: Option<Selection>,
    },
}

/// The nose of a rigid projectile.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NoseKind {
    /// A flat face.
    Flat,
    /// A tangent ogive (give `crh`).
    Ogive,
}

fn uniform_grading() -> [f64; 3] {
    [1.0; 3]
}

fn all_axes() -> Vec<Axis> {
    vec![Axis::X, Axis::Y, Axis::Z]
}
