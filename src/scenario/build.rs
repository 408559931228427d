//! Building a [`Model`] and its initial [`State`] from a validated scenario: the mesh, the
//! materials, the conditions and loads, the RK space and the fracture criteria.

use crate::bc::{
    Conditions, Kinematic, LoadCurve, Nose, Pressure, PressureHistory, RigidProjectile, RigidWall,
    SymmetryPlane,
};
use crate::blast::Charge;
use crate::material::Material;
use crate::mesh::{grid_lines, Axis, Mesh};
use crate::solver::{Controls, Failure, Model, State};
use crate::Vec3;

use super::document::invalid;
use super::schema::*;
use super::{BuildError, Loaded};

/// The projectile a `rigid-projectile` condition describes (validated), None for other
/// conditions.
pub(super) fn projectile_of(c: &ConditionSection) -> Option<RigidProjectile> {
    let ConditionSection::RigidProjectile {
        nose,
        crh,
        radius,
        length,
        mass,
        tip,
        velocity,
    } = c
    else {
        return None;
    };
    let v = Vec3::from(*velocity);
    Some(RigidProjectile {
        nose: match nose {
            NoseKind::Flat => Nose::Flat,
            NoseKind::Ogive => Nose::Ogive {
                crh: crh.unwrap_or(0.5),
            },
        },
        radius: *radius,
        length: *length,
        mass: *mass,
        axis: v.normalize(),
        tip: Vec3::from(*tip),
        speed: v.norm(),
    })
}

/// The grid lines of a block mesh along x, y and z.
pub(super) fn block_lines(
    origin: &[f64; 3],
    size: &[f64; 3],
    divisions: &[usize; 3],
    grading: &[f64; 3],
) -> [Vec<f64>; 3] {
    std::array::from_fn(|a| grid_lines(origin[a], size[a], divisions[a], grading[a]))
}

/// The blast of `charge` on the boundary faces of `mesh` that `faces` picks (all without it),
/// less those on a `symmetry` plane: one pulse per face, from the face's centroid and
/// outward normal in the reference configuration. The error (field, reason) says which face is
/// out of the fits' range, and how to fix it.
fn blast_load(
    mesh: &Mesh,
    charge: &Charge,
    faces: Option<Vec<crate::mesh::Face>>,
    symmetry: &[Selection],
    size: f64,
) -> Result<Pressure, (&'static str, String)> {
    let on_symmetry_plane = |f: &crate::mesh::Face| {
        symmetry.iter().any(|plane| {
            let on = plane.predicate(size);
            f.iter().all(|&i| on(&mesh.nodes[i]))
        })
    };
    let picked: Vec<crate::mesh::Face> = match faces {
        Some(faces) => faces,
        None => mesh.boundary_faces(),
    }
    .into_iter()
    .filter(|f| !on_symmetry_plane(f))
    .collect();
    if picked.is_empty() {
        return Err((
            "faces",
            "the blast loads no boundary face (off the symmetry planes)".into(),
        ));
    }
    let pulses = picked
        .iter()
        .map(|f| {
            let x = f.map(|i| mesh.nodes[i]);
            let centroid = x.iter().sum::<Vec3>() / 4.0;
            let normal = (x[2] - x[0]).cross(&(x[3] - x[1])).normalize();
            charge.pulse(centroid, normal).map_err(|e| {
                (
                    "position",
                    format!(
                        "{e}: the face at ({:.4}, {:.4}, {:.4}) m; move the charge or change its mass",
                        centroid.x, centroid.y, centroid.z
                    ),
                )
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Pressure {
        faces: picked,
        history: PressureHistory::Blast(pulses),
    })
}

/// The boundary faces whose four nodes `mask` picks.
fn faces_of(mesh: &Mesh, mask: &[bool]) -> Vec<crate::mesh::Face> {
    mesh.boundary_faces()
        .into_iter()
        .filter(|f| f.iter().all(|&i| mask[i]))
        .collect()
}

impl Selection {
    /// The nodes on the plane normal to `axis` at `at`.
    fn plane(axis: Axis, at: f64) -> Selection {
        Selection {
            plane: Some(axis),
            at: Some(at),
            ..Default::default()
        }
    }

    /// The predicate on reference coordinates; `size` (the body's bounding-box diagonal) sets
    /// the default tolerance.
    fn predicate(&self, size: f64) -> impl Fn(&Vec3) -> bool + '_ {
        let tol = self.tolerance.unwrap_or(1e-6 * size);
        move |x: &Vec3| {
            if self.all == Some(true) {
                true
            } else if let Some(axis) = self.plane {
                (x[axis.index()] - self.at.unwrap_or(0.0)).abs() <= tol
            } else {
                let (lo, hi) = (self.min.unwrap_or_default(), self.max.unwrap_or_default());
                (0..3).all(|a| x[a] >= lo[a] - tol && x[a] <= hi[a] + tol)
            }
        }
    }
}

impl Loaded {
    /// Output interval between frames (s).
    pub fn frame_interval(&self) -> f64 {
        self.scenario
            .output
            .interval
            .unwrap_or(self.scenario.end_time / 100.0)
    }

    /// The nodes `sel` picks, as a mask over `mesh`'s nodes: its predicate on the reference
    /// coordinates (the body's size `size` sets its default tolerance), or its node set of the
    /// mesh file. `field` names it in messages.
    fn picks(
        &self,
        sel: &Selection,
        mesh: &Mesh,
        size: f64,
        field: &str,
    ) -> Result<Vec<bool>, BuildError> {
        let Some(name) = &sel.set else {
            let pick = sel.predicate(size);
            return Ok(mesh.nodes.iter().map(&pick).collect());
        };
        let file = self.source.as_str();
        let Some(deck) = &self.mesh_file else {
            return Err(BuildError::Scenario(invalid(
                file,
                &format!("{field}.set"),
                "names a node set of a mesh file, and this scenario's mesh is not read from one (mesh.type = \"file\")",
            )));
        };
        let (id, title) = match name {
            SetName::Id(id) => (Some(*id), None),
            SetName::Title(t) => (None, Some(t.as_str())),
        };
        let of_segments: Option<Vec<usize>> = deck.segment_set(id, title).map(|faces| {
            let mut nodes: Vec<usize> = faces.iter().flatten().copied().collect();
            nodes.sort_unstable();
            nodes.dedup();
            nodes
        });
        let nodes = deck
            .node_set(id, title)
            .or(of_segments.as_deref())
            .ok_or_else(|| {
                BuildError::Scenario(invalid(
                    file,
                    &format!("{field}.set"),
                    &format!(
                        "no node or segment set {name} in the mesh file (its sets: {})",
                        deck.node_sets
                            .iter()
                            .map(|(id, t, _)| (id, t))
                            .chain(deck.segment_sets.iter().map(|(id, t, _)| (id, t)))
                            .map(|(id, t)| if t.is_empty() {
                                id.to_string()
                            } else {
                                format!("{id} '{t}'")
                            })
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ))
            })?;
        let mut mask = vec![false; mesh.nodes.len()];
        for &i in nodes {
            if let Some(slot) = mask.get_mut(i) {
                *slot = true;
            }
        }
        Ok(mask)
    }

    /// Each node's material from its elements' parts (`parts`: part id → material name,
    /// `index_of` a name's index): every part of the deck needs one, every part named must be
    /// in the deck, and a node shared by parts of different materials is refused, naming it.
    fn part_materials(
        &self,
        deck: &crate::keyword::FileMesh,
        parts: &std::collections::BTreeMap<String, String>,
        index_of: &dyn Fn(&str) -> u16,
        nodes: usize,
    ) -> Result<Vec<u16>, BuildError> {
        let file = self.source.as_str();
        let bad = |field: &str, reason: String| BuildError::Scenario(invalid(file, field, &reason));
        let mut by_part = std::collections::BTreeMap::new();
        let mut name_of = std::collections::BTreeMap::new();
        for (key, name) in parts {
            let id: i64 = key.parse().map_err(|_| {
                bad(
                    &format!("mesh.parts.{key}"),
                    "is not a part id (an integer)".into(),
                )
            })?;
            if !deck.parts.contains_key(&id) {
                return Err(bad(
                    &format!("mesh.parts.{key}"),
                    format!(
                        "the mesh file has no part {id} (its parts: {})",
                        deck.parts
                            .keys()
                            .map(i64::to_string)
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
            }
            by_part.insert(id, index_of(name));
            name_of.insert(id, name.as_str());
        }
        for (id, title) in &deck.parts {
            if !by_part.contains_key(id) {
                let named = if title.is_empty() {
                    String::new()
                } else {
                    format!(" ('{title}')")
                };
                return Err(bad(
                    "mesh.parts",
                    format!("part {id}{named} of the mesh file has no material"),
                ));
            }
        }
        let mut of_node: Vec<Option<(u16, i64)>> = vec![None; nodes];
        for (e, hex) in deck.mesh.hexes.iter().enumerate() {
            let part = deck.element_parts[e];
            let material = by_part[&part];
            for &i in hex {
                match of_node[i] {
                    Some((m, other)) if m != material => {
                        return Err(bad(
                            "mesh.parts",
                            format!(
                                "node {} is shared by part {other}, of {}, and part {part}, of {}; kcview keeps one material per node",
                                deck.node_ids[i], name_of[&other], name_of[&part]
                            ),
                        ));
                    }
                    _ => of_node[i] = Some((material, part)),
                }
            }
        }
        // A node of no element carries no mass; any material will do.
        Ok(of_node
            .into_iter()
            .map(|m| m.map_or(by_part.values().copied().next().unwrap_or(0), |(m, _)| m))
            .collect())
    }

    /// The boundary faces `sel` picks: a segment set of the mesh file it names, or the faces
    /// whose four nodes [`Loaded::picks`] picks.
    fn faces(
        &self,
        sel: &Selection,
        mesh: &Mesh,
        size: f64,
        field: &str,
    ) -> Result<Vec<crate::mesh::Face>, BuildError> {
        let segments = match (&sel.set, &self.mesh_file) {
            (Some(SetName::Id(id)), Some(deck)) => deck.segment_set(Some(*id), None),
            (Some(SetName::Title(t)), Some(deck)) => deck.segment_set(None, Some(t)),
            _ => None,
        };
        match segments {
            Some(faces) => Ok(faces.to_vec()),
            None => Ok(faces_of(mesh, &self.picks(sel, mesh, size, field)?)),
        }
    }

    /// The mesh of the scenario.
    pub fn mesh(&self) -> Mesh {
        match &self.scenario.mesh {
            MeshSection::File { .. } => self
                .mesh_file
                .as_ref()
                .map(|f| f.mesh.clone())
                .unwrap_or_default(),
            MeshSection::Block {
                origin,
                size,
                divisions,
                grading,
                cutouts,
                ..
            } => {
                let [xs, ys, zs] = block_lines(origin, size, divisions, grading);
                let block = Mesh::grid(&xs, &ys, &zs);
                if cutouts.is_empty() {
                    block
                } else {
                    block.without_elements(|c| cutouts.iter().any(|b| b.contains(c)))
                }
            }
            MeshSection::Cylinder {
                radius,
                length,
                radial_divisions,
                axial_divisions,
                quarter,
                ..
            } => Mesh::cylinder(
                *radius,
                *length,
                *radial_divisions,
                *axial_divisions,
                *quarter,
            ),
            MeshSection::WideFlange {
                depth,
                flange_width,
                flange_thickness,
                web_thickness,
                length,
                divisions: n,
                half,
                half_depth,
                half_length,
                ..
            } => {
                let mesh = Mesh::wide_flange(
                    *depth,
                    (*flange_width, *flange_thickness),
                    *web_thickness,
                    *length,
                    [
                        n.flange_thickness,
                        n.outstand,
                        n.web_thickness,
                        n.web_depth,
                        n.length,
                    ],
                    *half,
                );
                if *half_depth || *half_length {
                    mesh.without_elements(|c| {
                        (*half_depth && c.y > 0.5 * depth) || (*half_length && c.z > 0.5 * length)
                    })
                } else {
                    mesh
                }
            }
        }
    }

    /// Builds the model and the initial state. A selection that picks no node is an error
    /// naming its field.
    pub fn build(&self) -> Result<(Model, State), BuildError> {
        self.build_with_mesh(self.mesh())
    }

    /// Builds the model and the initial state on a given mesh (used by tests that distort it).
    pub fn build_with_mesh(&self, mesh: Mesh) -> Result<(Model, State), BuildError> {
        let s = &self.scenario;
        let file = self.source.as_str();
        if mesh.hexes.is_empty() {
            return Err(BuildError::Scenario(invalid(
                file,
                "mesh",
                "has no element left (its cutouts take them all)",
            )));
        }
        let materials = s
            .material
            .iter()
            .enumerate()
            .map(|(k, m)| m.check(file, &format!("material[{k}].")))
            .collect::<Result<Vec<Material>, _>>()?;
        let index_of = |name: &str| {
            s.material
                .iter()
                .position(|m| m.name() == name)
                .expect("validated: the mesh's materials exist") as u16
        };
        let point_material = match (&s.mesh, &self.mesh_file) {
            (MeshSection::File { parts, .. }, Some(deck)) if !parts.is_empty() => {
                self.part_materials(deck, parts, &index_of, mesh.nodes.len())?
            }
            _ => vec![index_of(s.mesh.materials()[0].1); mesh.nodes.len()],
        };
        let (conditions, velocity) = self.conditions(&mesh)?;
        let model = Model::new(
            mesh,
            materials,
            point_material,
            conditions,
            self.controls(),
            s.initial_temperature,
        )
        .map_err(|e| BuildError::Scenario(invalid(file, "mesh", &e.to_string())))?;
        let model = self
            .with_method(model)?
            .with_fracture(s.fracture.as_ref().map(FractureSection::criteria));
        let state = State::new(&model, velocity).map_err(|failure| match failure {
            // Supports too small for the moment matrices: the scenario's choice of c.
            Failure::RkSupport { error, .. } => self.rk_error(error),
            other => BuildError::Failure(other),
        })?;
        // An rk run's state has replaced every FE stencil with its own.
        let model = if model.all_rk() {
            model.with_fe_stencils_released()
        } else {
            model
        };
        Ok((model, state))
    }

    /// The solver controls.
    fn controls(&self) -> Controls {
        let s = &self.scenario;
        Controls {
            time_step_safety: s.solver.time_step_safety,
            bulk_linear: s.solver.bulk_viscosity_linear,
            bulk_quadratic: s.solver.bulk_viscosity_quadratic,
            stabilization: s.solver.stabilization,
            end_time: s.end_time,
            min_time_step_ratio: s.solver.min_time_step_ratio,
        }
    }

    /// The error of RK supports too small for their moment matrices: the scenario's c.
    fn rk_error(&self, e: crate::rk::IllConditioned) -> BuildError {
        BuildError::Scenario(invalid(&self.source, "solver.rk_support", &e.to_string()))
    }

    /// The model with the method's RK space: every point RK (`rk`), or R = 0 with the
    /// triggers and the conversion zone (`coupled`).
    fn with_method(&self, model: Model) -> Result<Model, BuildError> {
        let s = &self.scenario;
        let c = s.solver.rk_support;
        let mut model = match s.method {
            Method::Fe => return Ok(model),
            Method::Rk => model.into_rk(c).map_err(|e| self.rk_error(e))?,
            Method::Coupled => {
                let triggers = s.trigger.iter().map(TriggerSection::trigger).collect();
                let zone = crate::coupling::Zone {
                    d1: s.coupling.d1,
                    ratio: s.coupling.d2_ratio,
                };
                model
                    .into_converting(c, triggers, zone)
                    .map_err(|e| self.rk_error(e))?
            }
        };
        if let Some(rk) = &mut model.rk {
            rk.rebase_strain = s.solver.rebase.then_some(s.solver.rebase_strain);
            rk.rebase_integration = s.solver.rebase_integration;
        }
        Ok(model)
    }

    /// The conditions and loads on `mesh`, and the initial velocity of every node. A
    /// selection that picks no node (or no face) is an error naming its field.
    fn conditions(&self, mesh: &Mesh) -> Result<(Conditions, Vec<Vec3>), BuildError> {
        let s = &self.scenario;
        let file = self.source.as_str();
        let (lo, hi) = mesh.bounds();
        let size = (hi - lo).norm();
        let mut conditions = Conditions::default();
        let mut velocity = vec![Vec3::zeros(); mesh.nodes.len()];
        let nodes_of = |field: String, sel: &Selection| -> Result<Vec<usize>, BuildError> {
            let mask = self.picks(sel, mesh, size, &field)?;
            let nodes: Vec<usize> = (0..mask.len()).filter(|&i| mask[i]).collect();
            if nodes.is_empty() {
                return Err(BuildError::Scenario(invalid(
                    file,
                    &field,
                    "selects no node of the mesh",
                )));
            }
            Ok(nodes)
        };
        let symmetry: Vec<Selection> = s
            .condition
            .iter()
            .filter_map(|c| match c {
                ConditionSection::Symmetry { axis, at } => Some(Selection::plane(*axis, *at)),
                _ => None,
            })
            .collect();
        for (k, c) in s.condition.iter().enumerate() {
            let f = |name: &str| format!("condition[{k}].{name}");
            match c {
                ConditionSection::Fixed { nodes, components } => {
                    let mut mask = [false; 3];
                    for a in components {
                        mask[a.index()] = true;
                    }
                    conditions.kinematic.push(Kinematic {
                        nodes: nodes_of(f("nodes"), nodes)?,
                        components: mask,
                        velocity: Vec3::zeros(),
                        curve: LoadCurve::constant(),
                        reaction: Some(format!("condition_{k}")),
                    });
                }
                ConditionSection::Velocity {
                    nodes,
                    velocity: v,
                    curve: c,
                } => {
                    let parts = [v.x, v.y, v.z];
                    conditions.kinematic.push(Kinematic {
                        nodes: nodes_of(f("nodes"), nodes)?,
                        components: parts.map(|p| p.is_some()),
                        velocity: Vec3::from(parts.map(|p| p.unwrap_or(0.0))),
                        curve: load_curve(c),
                        reaction: Some(format!("condition_{k}")),
                    });
                }
                ConditionSection::Symmetry { axis, at } => {
                    let sel = Selection::plane(*axis, *at);
                    let nodes = nodes_of(f("at"), &sel)?;
                    let a = axis.index();
                    let tolerance = 1e-6 * size;
                    let below = mesh.nodes.iter().any(|x| x[a] < *at - tolerance);
                    let above = mesh.nodes.iter().any(|x| x[a] > *at + tolerance);
                    if below && above {
                        return Err(BuildError::Scenario(invalid(
                            file,
                            &f("at"),
                            "the plane cuts the body: a symmetric model lies on one side of its symmetry planes",
                        )));
                    }
                    let mut mask = [false; 3];
                    mask[axis.index()] = true;
                    conditions.kinematic.push(Kinematic {
                        nodes: nodes.clone(),
                        components: mask,
                        velocity: Vec3::zeros(),
                        curve: LoadCurve::constant(),
                        reaction: None,
                    });
                    conditions.symmetry.push(SymmetryPlane {
                        axis: axis.index(),
                        at: *at,
                        nodes,
                    });
                }
                ConditionSection::InitialVelocity { nodes, velocity: v } => {
                    let picked = match nodes {
                        Some(sel) => nodes_of(f("nodes"), sel)?,
                        None => (0..mesh.nodes.len()).collect(),
                    };
                    for i in picked {
                        velocity[i] = Vec3::from(*v);
                    }
                }
                ConditionSection::RigidProjectile { .. } => conditions
                    .projectiles
                    .push(projectile_of(c).expect("a rigid projectile")),
                ConditionSection::RigidWall { point, normal } => conditions.walls.push(RigidWall {
                    point: Vec3::from(*point),
                    normal: Vec3::from(*normal).normalize(),
                }),
                ConditionSection::Pressure {
                    faces,
                    pressure,
                    curve: c,
                } => {
                    let picked = self.faces(faces, mesh, size, &f("faces"))?;
                    if picked.is_empty() {
                        return Err(BuildError::Scenario(invalid(
                            file,
                            &f("faces"),
                            "selects no boundary face",
                        )));
                    }
                    conditions.pressures.push(Pressure {
                        faces: picked,
                        history: PressureHistory::Uniform {
                            pressure: *pressure,
                            curve: load_curve(c),
                        },
                    });
                }
                ConditionSection::Blast {
                    charge,
                    position,
                    burst,
                    detonation,
                    faces,
                } => {
                    let charge = Charge {
                        mass: *charge,
                        position: Vec3::from(*position),
                        burst: *burst,
                        detonation: *detonation,
                    };
                    let picked = match faces {
                        Some(sel) => Some(self.faces(sel, mesh, size, &f("faces"))?),
                        None => None,
                    };
                    let pressure = blast_load(mesh, &charge, picked, &symmetry, size)
                        .map_err(|(field, e)| BuildError::Scenario(invalid(file, &f(field), &e)))?;
                    conditions.pressures.push(pressure);
                }
            }
        }
        Ok((conditions, velocity))
    }
}

/// A scenario's load curve: its points, or the constant 1.
fn load_curve(c: &Option<Vec<[f64; 2]>>) -> LoadCurve {
    c.as_ref()
        .map(|p| LoadCurve::new(p.iter().map(|q| (q[0], q[1])).collect()))
        .unwrap_or_else(LoadCurve::constant)
}

impl MeshSection {
    /// The names of the body's materials, each with the field that gives it: the one material
    /// of a generated mesh, or of a mesh file's parts (`mesh.material`, or `mesh.parts.ID`).
    pub fn materials(&self) -> Vec<(String, &str)> {
        match self {
            MeshSection::Block { material, .. }
            | MeshSection::Cylinder { material, .. }
            | MeshSection::WideFlange { material, .. } => {
                vec![("mesh.material".to_string(), material.as_str())]
            }
            MeshSection::File {
                material, parts, ..
            } => match material {
                Some(m) => vec![("mesh.material".to_string(), m.as_str())],
                None => parts
                    .iter()
                    .map(|(id, m)| (format!("mesh.parts.{id}"), m.as_str()))
                    .collect(),
            },
        }
    }
}

impl TriggerSection {
    /// The condition the solver checks.
    fn trigger(&self) -> crate::coupling::Trigger {
        crate::coupling::Trigger {
            variable: self.variable.clone(),
            threshold: self.threshold,
        }
    }
}

impl FractureSection {
    /// The criteria the solver applies.
    fn criteria(&self) -> crate::fracture::Criteria {
        crate::fracture::Criteria {
            failure: self.failure.as_ref().map(TriggerSection::trigger),
            erosion_plastic_strain: self.erosion_plastic_strain,
            link_stretch: self.link_stretch,
            tracking: self.tracking.as_ref().map(|t| crate::fracture::Tracking {
                radius: t.radius,
                half_width: t.half_width,
            }),
            debris_contact: self.debris_contact,
        }
    }
}
