//! [`Model`]: everything a run does not change — the reference mesh and its nodal integration,
//! masses, materials, conditions, solver controls, and what RK points and fracture add.

use crate::bc::Conditions;
use crate::fe;
use crate::material::Material;
use crate::mesh::{Face, Mesh};
use crate::nodal_integration::NodalIntegration;
use crate::symmetry::Symmetry;

/// Solver controls.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Controls {
    /// Safety factor s on the critical time step (default 0.9, LS-DYNA's TSSFAC; the measured
    /// limit is 1.0–1.1, `docs/decisions.md`).
    pub time_step_safety: f64,
    /// Linear bulk-viscosity coefficient C_L (default 0.06).
    pub bulk_linear: f64,
    /// Quadratic bulk-viscosity coefficient C_Q (default 1.5).
    pub bulk_quadratic: f64,
    /// Stabilization factor α of the octant sub-domain stabilization (default 1.0).
    pub stabilization: f64,
    /// End time of the run (s).
    pub end_time: f64,
    /// A stable step below this fraction of the first step ends the run as a time-step
    /// collapse (default [`MIN_TIME_STEP_RATIO`]).
    pub min_time_step_ratio: f64,
}

/// The default collapse limit: a run ends when its stable step falls below 1/100 of its first
/// step, the same limit for every method (LS-DYNA's DTMIN of `*CONTROL_TERMINATION` is this
/// ratio). A step is h/c: a hundredfold fall needs an element or support crushed a hundredfold
/// at unchanged wave speed, well past the compaction of concrete or the stiffening of a metal
/// under shock, which move c by a factor of two or three; and a run held at the limit costs a
/// hundred times its planned steps, which bounds a crawling run. The choice and the outcomes
/// at twice and half the limit: `docs/decisions.md#time-step-collapse`.
pub const MIN_TIME_STEP_RATIO: f64 = 1e-2;

impl Default for Controls {
    fn default() -> Self {
        Controls {
            time_step_safety: 0.9,
            bulk_linear: 0.06,
            bulk_quadratic: 1.5,
            stabilization: 1.0,
            end_time: 0.0,
            min_time_step_ratio: MIN_TIME_STEP_RATIO,
        }
    }
}

/// Everything a run does not change.
#[derive(Clone, Debug)]
pub struct Model {
    /// The reference mesh.
    pub mesh: Mesh,
    /// Point volumes, stencils and sub-cells.
    pub integration: NodalIntegration,
    /// Lumped nodal mass m_I = ρ₀ V_I (kg).
    pub mass: Vec<f64>,
    /// The materials; points refer to them by index.
    pub materials: Vec<Material>,
    /// Material index of every point.
    pub point_material: Vec<u16>,
    /// Conditions and loads.
    pub conditions: Conditions,
    /// Solver controls.
    pub controls: Controls,
    /// History values per point (the largest of the materials', at least 1).
    pub history_stride: usize,
    /// Reference volume of every element (m³).
    pub element_volume: Vec<f64>,
    /// (λ + 2μ)/ρ₀ of every element: the largest over its nodes' materials (m²/s²).
    pub element_wave_modulus: Vec<f64>,
    /// Whether a material's wave modulus changes with its state (then the time step reads it
    /// from the points' histories, [`Material::wave_modulus`]).
    pub wave_modulus_varies: bool,
    /// Reference characteristic length of every point: mean of its elements' V/A_max (m).
    pub point_length: Vec<f64>,
    /// Boundary faces of the FE mesh (for the recording).
    pub surface: Vec<Face>,
    /// The velocity components kinematic conditions prescribe at every node, when the model
    /// has rigid projectiles or debris contact (contact leaves these components alone); else
    /// empty.
    pub constrained: Vec<crate::bc::Components>,
    /// The model's symmetry planes and the planes each point lies on ([`crate::symmetry`]).
    pub symmetry: Symmetry,
    /// Initial temperature (K).
    pub initial_temperature: f64,
    /// The RK particles' setup, when points are or may become RK (methods `rk`, `coupled`).
    pub rk: Option<RkSpace>,
    /// When points fail, erode and break apart (none: they never do).
    pub fracture: Option<crate::fracture::Criteria>,
}

/// What RK points add to a model: supports, the initial coupling field, the triggers.
#[derive(Clone, Debug)]
pub struct RkSpace {
    /// The normalized support c (a = c·h).
    pub normalized_support: f64,
    /// Kernel support of every node.
    pub support: Vec<crate::rk::Support>,
    /// The coupling field R at t = 0.
    pub coupling: Vec<f64>,
    /// Triggers of the FE → RK conversion (none: R stays as it starts).
    pub triggers: Vec<crate::coupling::Trigger>,
    /// The zone a trigger converts.
    pub zone: crate::coupling::Zone,
    /// The logarithmic stretch since its last basis past which a fully converted point is
    /// re-based on the current configuration (None: never; [`crate::rebase`]).
    pub rebase_strain: Option<f64>,
    /// How re-based points are integrated.
    pub rebase_integration: crate::rebase::Integration,
}

/// The velocity components the kinematic conditions prescribe at each of `nodes` nodes.
fn prescribed_components(conditions: &Conditions, nodes: usize) -> Vec<crate::bc::Components> {
    let mut constrained = vec![[false; 3]; nodes];
    for cond in &conditions.kinematic {
        for &i in &cond.nodes {
            for c in 0..3 {
                constrained[i][c] |= cond.components[c];
            }
        }
    }
    constrained
}

impl Model {
    /// This model with the fracture criteria (none: no fracture).
    pub fn with_fracture(self, fracture: Option<crate::fracture::Criteria>) -> Model {
        let constrained = match &fracture {
            Some(f) if f.debris_contact && self.constrained.is_empty() => {
                prescribed_components(&self.conditions, self.mesh.nodes.len())
            }
            _ => self.constrained,
        };
        Model {
            fracture,
            constrained,
            ..self
        }
    }

    /// Number of points (= nodes).
    pub fn points(&self) -> usize {
        self.mesh.nodes.len()
    }

    /// The material of point i.
    pub fn material_of(&self, i: usize) -> &Material {
        &self.materials[self.point_material[i] as usize]
    }

    /// Builds the derived arrays of a model.
    pub fn new(
        mesh: Mesh,
        materials: Vec<Material>,
        point_material: Vec<u16>,
        conditions: Conditions,
        controls: Controls,
        initial_temperature: f64,
    ) -> Result<Model, crate::nodal_integration::DegenerateElement> {
        let integration = NodalIntegration::fe(&mesh)?;
        let mass = (0..mesh.nodes.len())
            .map(|i| materials[point_material[i] as usize].density() * integration.volume[i])
            .collect();
        let history_stride = materials
            .iter()
            .map(|m| m.variables().len())
            .max()
            .unwrap_or(0)
            .max(1);
        let mut element_volume = Vec::with_capacity(mesh.hexes.len());
        let mut element_length = Vec::with_capacity(mesh.hexes.len());
        let mut element_wave_modulus = Vec::with_capacity(mesh.hexes.len());
        for hex in &mesh.hexes {
            let (v, l) = fe::characteristic_length(&hex.map(|i| mesh.nodes[i]));
            element_volume.push(v);
            element_length.push(l);
            let modulus = hex
                .iter()
                .map(|&i| {
                    let m = &materials[point_material[i] as usize];
                    m.dilatational_modulus() / m.density()
                })
                .fold(0.0, f64::max);
            element_wave_modulus.push(modulus);
        }
        let wave_modulus_varies = materials.iter().any(Material::wave_modulus_varies);
        let point_length = mesh
            .node_elements()
            .iter()
            .map(|adj| adj.iter().map(|&(e, _)| element_length[e]).sum::<f64>() / adj.len() as f64)
            .collect();
        let surface = mesh.boundary_faces();
        let constrained = if conditions.projectiles.is_empty() {
            Vec::new()
        } else {
            prescribed_components(&conditions, mesh.nodes.len())
        };
        let symmetry = Symmetry::new(
            mesh.nodes.len(),
            conditions
                .symmetry
                .iter()
                .map(|p| (p.axis, p.at, &p.nodes[..])),
        );
        Ok(Model {
            mesh,
            integration,
            mass,
            materials,
            point_material,
            conditions,
            controls,
            history_stride,
            element_volume,
            element_wave_modulus,
            wave_modulus_varies,
            point_length,
            surface,
            constrained,
            symmetry,
            initial_temperature,
            rk: None,
            fracture: None,
        })
    }

    /// Memory held by the per-node and per-point arrays a step reads (bytes): the stencils,
    /// masses, the RK map and supports, the reference mesh.
    pub fn bytes(&self) -> usize {
        use std::mem::size_of_val;
        self.integration.bytes()
            + size_of_val(&self.mesh.nodes[..])
            + size_of_val(&self.mesh.hexes[..])
            + size_of_val(&self.mass[..])
            + size_of_val(&self.point_material[..])
            + size_of_val(&self.point_length[..])
            + size_of_val(&self.constrained[..])
            + size_of_val(&self.symmetry.on_plane[..])
            + size_of_val(&self.element_volume[..])
            + size_of_val(&self.element_wave_modulus[..])
            + self.rk.as_ref().map_or(0, |rk| {
                size_of_val(&rk.support[..]) + size_of_val(&rk.coupling[..])
            })
    }

    /// Whether every point is an RK particle from the start (R = 1): the state then builds
    /// stencils of its own for every point, which replace the model's FE ones for good.
    pub fn all_rk(&self) -> bool {
        self.rk
            .as_ref()
            .is_some_and(|rk| rk.coupling.iter().all(|&r| r >= 1.0))
    }

    /// This model without its FE stencils ([`NodalIntegration::release_stencils`]; volumes and
    /// the sub-cells' layout kept), for a run whose state holds its own for every point: an
    /// [`Self::all_rk`] model once its state is built. A state built later from it builds
    /// every row anew, as the first one did.
    pub fn with_fe_stencils_released(mut self) -> Model {
        assert!(
            self.all_rk(),
            "only a model of RK points runs on stencils of its own"
        );
        self.integration.release_stencils();
        self
    }

    /// The same model with every point an RK particle of normalized support `c`: RK stencils
    /// smoothed over the same nodal domains and sub-cells, and the nodal-value map.
    pub fn into_rk(self, c: f64) -> Result<Model, crate::rk::IllConditioned> {
        let n = self.points();
        self.into_coupled(c, vec![1.0; n])
    }

    /// The same model with FE → RK conversion by `triggers` (R starts at 0), zone `zone`.
    pub fn into_converting(
        self,
        c: f64,
        triggers: Vec<crate::coupling::Trigger>,
        zone: crate::coupling::Zone,
    ) -> Result<Model, crate::rk::IllConditioned> {
        let n = self.points();
        let mut model = self.into_coupled(c, vec![0.0; n])?;
        if let Some(rk) = &mut model.rk {
            rk.triggers = triggers;
            rk.zone = zone;
        }
        Ok(model)
    }

    /// The same model with points that blend FE and RK by the coupling field `coupling` at
    /// t = 0 (R per node, 0 = FE, 1 = RK): the state builds the stencils of the coupled
    /// functions Φ_J = (1 − R) N_J + R φ_J smoothed over the nodal domains and sub-cells, and
    /// the map Λ_IJ = Φ_J(X_I) between coefficients and nodal values.
    pub fn into_coupled(
        mut self,
        c: f64,
        coupling: Vec<f64>,
    ) -> Result<Model, crate::rk::IllConditioned> {
        let support = crate::rk::supports_of(&self.mesh, c, &self.symmetry)?;
        self.rk = Some(RkSpace {
            normalized_support: c,
            support,
            coupling,
            triggers: Vec::new(),
            zone: crate::coupling::Zone::default(),
            rebase_strain: None,
            rebase_integration: crate::rebase::Integration::default(),
        });
        Ok(self)
    }
}
