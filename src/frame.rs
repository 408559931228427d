//! The one adapter from the solver to the recording: the per-point [`Field`]s, the run's
//! [`Setup`], the scalar history samples and the [`Frame`]s, each carrying only what is new
//! since the one before ([`Frames`]).

use crate::material;
use crate::record::{Frame, History, Setup, Wall};
use crate::scenario::Loaded;
use crate::solver::{Energies, Model, State};
use crate::Vec3;

/// A per-point field of the recording (`world/points`, component `Sim:NAME`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// `R`: the coupling field (0 = FE, 1 = RK).
    Coupling,
    /// `fragment`: the id of the point's fragment, its smallest point index
    /// ([`crate::fracture`]).
    Fragment,
    /// `failure`: 0 intact, 1 failed, 2 free debris (eroded or freed).
    Failure,
    /// `plastic_strain`: the effective plastic strain ε̄ᵖ (0 for materials without it).
    PlasticStrain,
    /// `temperature`: K (the initial temperature for materials without heating).
    Temperature,
    /// `pressure`: p = −tr σ / 3 (Pa, positive in compression).
    Pressure,
    /// `von_mises`: the equivalent stress (Pa).
    VonMises,
    /// `speed`: |v| (m/s).
    Speed,
    /// `volume_ratio`: J = det F.
    VolumeRatio,
    /// `support_radius`: the largest semi-axis of the point's RK kernel support (m; 0 for FE
    /// points).
    SupportRadius,
    /// `rk_neighbours`: the number of nodes whose RK kernel covers the point (0 for FE points).
    RkNeighbours,
    /// `resets`: how many times the point has been re-based (recorded with re-basing only).
    Resets,
    /// `damage`: BCJ φ, KCC δ.
    Damage,
    /// `tensile_damage`: KCC's tensile damage.
    TensileDamage,
    /// `compressive_damage`: KCC's compressive damage.
    CompressiveDamage,
    /// `lambda`: KCC's damage variable λ.
    Lambda,
    /// `kappa`: BCJ's isotropic hardening κ.
    Kappa,
    /// `max_principal_stress`: the elastic material's largest principal stress (0 in
    /// compression; at a failed point, that of its stress before failure removed the tension).
    MaxPrincipalStress,
}

impl Field {
    /// The fields of the solver state, in recording order; a run records those its scene can
    /// have ([`recorded_fields`]).
    pub const STATE: [Field; 11] = [
        Field::Coupling,
        Field::Fragment,
        Field::Failure,
        Field::PlasticStrain,
        Field::Temperature,
        Field::Pressure,
        Field::VonMises,
        Field::Speed,
        Field::VolumeRatio,
        Field::SupportRadius,
        Field::RkNeighbours,
    ];

    /// The state variables recorded when a material of the model has them (0 at points whose
    /// material lacks them), in recording order.
    pub const MATERIAL: [Field; 6] = [
        Field::Damage,
        Field::TensileDamage,
        Field::CompressiveDamage,
        Field::Lambda,
        Field::Kappa,
        Field::MaxPrincipalStress,
    ];

    /// The name in the recording (`Sim:NAME`) and in scenario files (`output.color`).
    pub fn name(self) -> &'static str {
        match self {
            Field::Coupling => "R",
            Field::Fragment => "fragment",
            Field::Failure => "failure",
            Field::PlasticStrain => "plastic_strain",
            Field::Temperature => "temperature",
            Field::Pressure => "pressure",
            Field::VonMises => "von_mises",
            Field::Speed => "speed",
            Field::VolumeRatio => "volume_ratio",
            Field::SupportRadius => "support_radius",
            Field::RkNeighbours => "rk_neighbours",
            Field::Resets => "resets",
            Field::Damage => "damage",
            Field::TensileDamage => "tensile_damage",
            Field::CompressiveDamage => "compressive_damage",
            Field::Lambda => "lambda",
            Field::Kappa => "kappa",
            Field::MaxPrincipalStress => "max_principal_stress",
        }
    }

    /// The field of a name, if any.
    pub fn from_name(name: &str) -> Option<Field> {
        Field::STATE
            .into_iter()
            .chain(Field::MATERIAL)
            .chain([Field::Resets])
            .find(|f| f.name() == name)
    }

    /// Whether the field is drawn by category (a hue per value) rather than by value.
    pub fn categorical(self) -> bool {
        self == Field::Fragment
    }

    /// The value at every point, as f32 for the viewer; `fragment_of` is the fragment id of
    /// every point ([`State::fragments`]).
    pub fn values(self, model: &Model, state: &State, fragment_of: &[usize]) -> Vec<f32> {
        (0..model.points())
            .map(|i| self.value(model, state, fragment_of, i) as f32)
            .collect()
    }

    /// The value at point i.
    fn value(self, model: &Model, state: &State, fragment_of: &[usize], i: usize) -> f64 {
        let stress = &state.points.stress[i];
        match self {
            Field::Fragment => fragment_of[i] as f64,
            Field::Failure => state.fracture.as_ref().map_or(0.0, |l| {
                if l.eroded[i] {
                    2.0
                } else {
                    f64::from(u8::from(l.failed[i]))
                }
            }),
            Field::Coupling => state.conversion.coupling[i],
            Field::PlasticStrain => state.variable(model, i, "plastic_strain").unwrap_or(0.0),
            Field::Temperature => state
                .variable(model, i, "temperature")
                .unwrap_or(model.initial_temperature),
            Field::Pressure => material::pressure(stress),
            Field::VonMises => material::von_mises(stress),
            Field::Speed => state.motion.v[i].norm(),
            Field::VolumeRatio => state.points.work[i].def_grad.determinant(),
            Field::SupportRadius => match &model.rk {
                Some(rk) if state.conversion.coupling[i] > 0.0 => {
                    basis(state, i).map_or(rk.support[i].radius, |b| b.support.radius)
                }
                _ => 0.0,
            },
            Field::Resets => basis(state, i).map_or(0.0, |b| f64::from(b.resets)),
            Field::RkNeighbours => state
                .approximation
                .rk_map()
                .map_or(0.0, |rk| f64::from(rk.neighbours[i])),
            material_field => state
                .variable(model, i, material_field.name())
                .unwrap_or(0.0),
        }
    }
}

/// Point i's basis, if it has been re-based.
fn basis(state: &State, i: usize) -> Option<&crate::rebase::Basis> {
    state.approximation.stencils.as_ref()?.basis(i)
}

/// The per-point fields of a model's frames ([`recorded_fields`]).
pub fn fields(model: &Model) -> Vec<Field> {
    recorded_fields(
        Scene {
            rk: model.rk.is_some(),
            fracture: model.fracture.is_some(),
            rebase: model
                .rk
                .as_ref()
                .is_some_and(|rk| rk.rebase_strain.is_some()),
        },
        |name| model.materials.iter().any(|m| m.variable(name).is_some()),
    )
}

/// What a run has that decides which fields it records.
#[derive(Clone, Copy, Debug)]
pub struct Scene {
    /// Points can be RK (method rk or coupled).
    pub rk: bool,
    /// Points can fail and fragments form (`[fracture]`).
    pub fracture: bool,
    /// Fully converted points are re-based (`solver.rebase`).
    pub rebase: bool,
}

/// The per-point fields a run records, in recording order: [`Field::STATE`] less what the
/// scene cannot have (the RK fields `R`, `support_radius` and `rk_neighbours` without RK
/// points, `fragment` and `failure` without fracture, `temperature` where no material has
/// it), `resets` with re-basing, then the [`Field::MATERIAL`] fields a material has
/// (`has_variable` of a state variable's name). `plastic_strain` stays in every run (0 for
/// materials without it): it is the default `output.color`.
pub fn recorded_fields(scene: Scene, has_variable: impl Fn(&str) -> bool) -> Vec<Field> {
    let mut fields: Vec<Field> = Field::STATE
        .into_iter()
        .filter(|f| match f {
            Field::Coupling | Field::SupportRadius | Field::RkNeighbours => scene.rk,
            Field::Fragment | Field::Failure => scene.fracture,
            Field::Temperature => has_variable(f.name()),
            _ => true,
        })
        .collect();
    if scene.rebase {
        fields.push(Field::Resets);
    }
    fields.extend(
        Field::MATERIAL
            .into_iter()
            .filter(|f| has_variable(f.name())),
    );
    fields
}

/// The series under `metrics/energy/` that every run records.
pub const ENERGY_SERIES: &[&str] = &[
    "kinetic",
    "internal",
    "stabilization",
    "viscous",
    "external_work",
    "contact",
    "total",
    "balance_error",
];

/// A position as the viewer takes it.
pub fn to_f32(x: &Vec3) -> [f32; 3] {
    [x.x as f32, x.y as f32, x.z as f32]
}

/// The fields of a model's frames that are constant over its run by construction: `R`
/// without triggers (nothing converts), `support_radius` without triggers or re-basing (the
/// supports never change), `rk_neighbours` without triggers, re-basing or fracture (no link
/// breaks), and `plastic_strain` where no material has it (0 everywhere).
pub fn constant_fields(model: &Model) -> Vec<Field> {
    let fixed_rk = model.rk.as_ref().filter(|rk| rk.triggers.is_empty());
    let fixed_support = fixed_rk.filter(|rk| rk.rebase_strain.is_none());
    let plastic = model
        .materials
        .iter()
        .any(|m| m.variable("plastic_strain").is_some());
    fields(model)
        .into_iter()
        .filter(|f| match f {
            Field::Coupling => fixed_rk.is_some(),
            Field::SupportRadius => fixed_support.is_some(),
            Field::RkNeighbours => fixed_support.is_some() && model.fracture.is_none(),
            Field::PlasticStrain => !plastic,
            _ => false,
        })
        .collect()
}

/// What a run records once, before the first frame.
pub fn setup(loaded: &Loaded, model: &Model, first_dt: f64, threads: usize) -> Setup {
    let (lo, hi) = model.mesh.bounds();
    let size = (hi - lo).norm();
    let default_color = loaded.scenario.output.color.as_str();
    let color_fields = std::iter::once(default_color.to_string())
        .chain(
            fields(model)
                .into_iter()
                .map(|f| f.name().to_string())
                .filter(|f| f != default_color),
        )
        .collect();
    Setup {
        app_id: "kcview".into(),
        scenario_name: loaded.name.clone(),
        scenario_text: loaded.text.clone(),
        metadata: vec![
            ("kcview version".into(), env!("CARGO_PKG_VERSION").into()),
            ("scenario".into(), loaded.name.clone()),
            ("source".into(), loaded.source.clone()),
            ("method".into(), loaded.scenario.method.name().into()),
            ("threads".into(), threads.to_string()),
            ("points".into(), model.points().to_string()),
            ("elements".into(), model.mesh.hexes.len().to_string()),
            ("first time step (s)".into(), format!("{:.4e}", first_dt)),
        ]
        .into_iter()
        .chain(model.rk.iter().map(|rk| {
            (
                "RK normalized support c".to_string(),
                rk.normalized_support.to_string(),
            )
        }))
        .collect(),
        surface_triangles: triangles(&model.surface),
        bounds: [to_f32(&lo), to_f32(&hi)],
        point_radii: model
            .integration
            .volume
            .iter()
            .map(|v| (0.5 * v.cbrt()) as f32)
            .collect(),
        material_ids: model.point_material.clone(),
        material_names: loaded
            .scenario
            .material
            .iter()
            .map(|m| m.name().to_string())
            .collect(),
        walls: model
            .conditions
            .walls
            .iter()
            .map(|w| Wall {
                point: to_f32(&w.point),
                normal: to_f32(&w.normal),
                half_size: (0.6 * size) as f32,
            })
            .collect(),
        color_fields,
        categorical_fields: Field::STATE
            .into_iter()
            .filter(|f| f.categorical())
            .map(|f| f.name().to_string())
            .collect(),
        static_fields: constant_fields(model)
            .into_iter()
            .map(|f| f.name().to_string())
            .collect(),
        body_mass: model.mass.iter().sum(),
        fracture: model.fracture.is_some(),
        energy_series: ENERGY_SERIES.iter().map(|s| s.to_string()).collect(),
    }
}

/// Two triangles per quadrilateral face.
fn triangles(faces: &[crate::mesh::Face]) -> Vec<[u32; 3]> {
    faces
        .iter()
        .flat_map(|f| {
            [
                [f[0] as u32, f[1] as u32, f[2] as u32],
                [f[0] as u32, f[2] as u32, f[3] as u32],
            ]
        })
        .collect()
}

/// The frames of one run: the history samples gathered between frames, and what the frames
/// sent so far carried, so that each frame carries only what is new.
#[derive(Clone, Debug)]
pub struct Frames<'a> {
    model: &'a Model,
    /// The history series' names (under `metrics/`), in the order of [`Frames::sample`]'s
    /// values.
    names: Vec<String>,
    history: History,
    conversions: usize,
    /// Re-basing steps already in a frame's events.
    rebasings: usize,
    breaks: usize,
    dead_elements: usize,
}

impl<'a> Frames<'a> {
    /// The frames of a run of `model`. The history holds the energies ([`ENERGY_SERIES`]) and
    /// the time step (`dt`); for a converting run the fractions of points with R = 1
    /// (`coupling/rk_fraction`) and with R > 0 (`coupling/coupled_fraction`); for each rigid
    /// projectile k its speed (`projectile_k/speed`, m/s) and how far its tip has moved along
    /// its axis (`projectile_k/travel`, m); for each fixed or prescribed-velocity condition K
    /// the force it exerts on the body (`reaction/condition_K/{x,y,z}`, N).
    pub fn new(model: &'a Model) -> Frames<'a> {
        let mut names: Vec<String> = ENERGY_SERIES
            .iter()
            .map(|s| format!("energy/{s}"))
            .collect();
        names.push("dt".to_string());
        if converting(model) {
            names.extend(["coupling/rk_fraction", "coupling/coupled_fraction"].map(String::from));
        }
        for k in 0..model.conditions.projectiles.len() {
            names.extend(["speed", "travel"].map(|s| format!("projectile_{k}/{s}")));
        }
        for name in reaction_names(model) {
            names.extend(["x", "y", "z"].map(|a| format!("reaction/{name}/{a}")));
        }
        Frames {
            model,
            names,
            history: History::default(),
            conversions: 0,
            rebasings: 0,
            breaks: 0,
            dead_elements: 0,
        }
    }

    /// Takes a history sample of the state, its energies and its balance error.
    pub fn sample(&mut self, state: &State, e: &Energies, balance_error: f64) {
        let model = self.model;
        let mut values = vec![
            e.kinetic,
            e.internal,
            e.stabilization,
            e.viscous,
            e.external_work,
            e.contact,
            e.total(),
            balance_error,
            state.clock.dt,
        ];
        if converting(model) {
            let coupling = &state.conversion.coupling;
            let n = coupling.len().max(1) as f64;
            let count = |p: fn(f64) -> bool| coupling.iter().filter(|&&r| p(r)).count() as f64;
            values.push(count(|r| r == 1.0) / n);
            values.push(count(|r| r > 0.0) / n);
        }
        for (motion, p) in state
            .contact
            .projectiles
            .iter()
            .zip(&model.conditions.projectiles)
        {
            values.push(motion.speed);
            values.push((motion.tip - p.tip).dot(&p.axis));
        }
        for (condition, reaction) in model
            .conditions
            .kinematic
            .iter()
            .zip(&state.contact.reactions)
        {
            if condition.reaction.is_some() {
                values.extend(reaction.iter());
            }
        }
        let history = &mut self.history;
        if history.series.is_empty() {
            history.series = self.names.iter().map(|n| (n.clone(), Vec::new())).collect();
        }
        history.steps.push(state.clock.step as i64);
        history.times.push(state.clock.time);
        for ((_, series), v) in history.series.iter_mut().zip(values) {
            series.push(v);
        }
    }

    /// The frame of the current state: positions, fields, the history samples since the last
    /// frame, and with fracture the fragments, the new events and the FE surface if elements
    /// died since the last frame.
    pub fn frame(&mut self, state: &State) -> Frame {
        let model = self.model;
        // Fragments form only where points fail; without fracture the field is not recorded.
        let fragments = state.fracture.as_ref().map(|_| state.fragments(model));
        let fragment_of = fragments.as_ref().map_or(&[][..], |f| &f.of_point[..]);
        let mut events: Vec<(f64, String)> = state.conversion.events[self.conversions..]
            .iter()
            .map(|c| {
                (
                    c.time,
                    format!(
                        "point {} converts to RK: {} = {:.6}",
                        c.point, c.variable, c.value
                    ),
                )
            })
            .collect();
        self.conversions = state.conversion.events.len();
        events.extend(
            state.conversion.rebasings[self.rebasings..]
                .iter()
                .map(|r| {
                    let relaxed = match r.relaxation {
                        0.0 => String::new(),
                        mu if mu.is_infinite() => ", left uncorrected".to_string(),
                        mu => format!(", relaxed by {mu:.0e}"),
                    };
                    (
                        r.time,
                        format!(
                            "{} points re-based on the current configuration (correction: {} iterations, residual {:.1e}{relaxed})",
                            r.points, r.iterations, r.residual
                        ),
                    )
                }),
        );
        self.rebasings = state.conversion.rebasings.len();
        let mut surface_triangles = None;
        let mut elements_alive = None;
        if let Some(fracture) = &state.fracture {
            events.extend(
                fracture.events[self.breaks..]
                    .iter()
                    .map(|b| (b.time, format!("point {} {}", b.point, b.kind))),
            );
            self.breaks = fracture.events.len();
            let dead = fracture.alive.iter().filter(|&&a| !a).count();
            if dead != self.dead_elements {
                self.dead_elements = dead;
                surface_triangles = Some(triangles(
                    &model.mesh.boundary_faces_of(|e| fracture.alive[e]),
                ));
                elements_alive = Some(fracture.alive.clone());
            }
        }
        events.sort_by(|a, b| a.0.total_cmp(&b.0));
        Frame {
            step: state.clock.step,
            time: state.clock.time,
            positions: state.motion.x.iter().map(to_f32).collect(),
            fields: fields(model)
                .into_iter()
                .map(|f| (f.name().to_string(), f.values(model, state, fragment_of)))
                .collect(),
            history: std::mem::take(&mut self.history),
            fragments: fragments.map(|f| f.list).unwrap_or_default(),
            events,
            surface_triangles,
            projectiles: model
                .conditions
                .projectiles
                .iter()
                .zip(&state.contact.projectiles)
                .map(|(p, motion)| {
                    p.outline(motion.tip)
                        .iter()
                        .map(|strip| strip.iter().map(to_f32).collect())
                        .collect()
                })
                .collect(),
            elements_alive,
        }
    }
}

/// Whether the model converts points from FE to RK as it runs.
fn converting(model: &Model) -> bool {
    model.rk.as_ref().is_some_and(|rk| !rk.triggers.is_empty())
}

/// The names the reaction forces are recorded under, in the order of the conditions.
fn reaction_names(model: &Model) -> impl Iterator<Item = &str> {
    model
        .conditions
        .kinematic
        .iter()
        .filter_map(|c| c.reaction.as_deref())
}
