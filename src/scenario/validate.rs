//! What the schema alone cannot check: ranges, consistency between sections, names that must
//! exist. Every error names the file, the field and the reason.

use super::build::{block_lines, projectile_of};
use super::document::invalid;
use super::materials::MaterialSection;
use super::schema::*;
use super::ScenarioError;
use crate::frame::Field;
use crate::Vec3;

/// Checks every value that the schema alone cannot, section by section (the first error
/// found is returned).
pub fn validate(s: &Scenario, file: &str) -> Result<(), ScenarioError> {
    method(s, file)?;
    output(s, file)?;
    positive(file, "initial_temperature", s.initial_temperature)?;
    solver(&s.solver, file)?;
    materials(s, file)?;
    mesh(&s.mesh, file)?;
    for (field, material) in s.mesh.materials() {
        let body = body_material(s, file, &field, material)?;
        triggers(s, file, &body, material)?;
        if let Some(f) = &s.fracture {
            fracture(f, file, &body, material)?;
        }
    }
    coupling(&s.coupling, file)?;
    for (k, c) in s.condition.iter().enumerate() {
        condition(c, k, file)?;
    }
    symmetry_planes(s, file)?;
    Ok(())
}

/// At most one symmetry plane per axis: a part between two parallel mirror planes would be a
/// periodic strip, which the mirror images do not model.
fn symmetry_planes(s: &Scenario, file: &str) -> Result<(), ScenarioError> {
    let mut seen = [false; 3];
    for (k, c) in s.condition.iter().enumerate() {
        if let ConditionSection::Symmetry { axis, .. } = c {
            if std::mem::replace(&mut seen[axis.index()], true) {
                return Err(invalid(
                    file,
                    &format!("condition[{k}].axis"),
                    "a symmetry plane normal to this axis is already given; a model has at most one per axis",
                ));
            }
        }
    }
    Ok(())
}

/// A coupled run needs a trigger.
fn method(s: &Scenario, file: &str) -> Result<(), ScenarioError> {
    let bad = |field: &str, reason: String| Err(invalid(file, field, &reason));
    match s.method {
        Method::Fe | Method::Rk => {}
        Method::Coupled => {
            if s.trigger.is_empty() {
                return bad(
                    "trigger",
                    "method \"coupled\" needs at least one [[trigger]] (variable, threshold)"
                        .into(),
                );
            }
        }
    }
    Ok(())
}

/// The end time, the frame cadence and the colouring field.
fn output(s: &Scenario, file: &str) -> Result<(), ScenarioError> {
    let bad = |field: &str, reason: String| Err(invalid(file, field, &reason));
    positive(file, "end_time", s.end_time)?;
    if let Some(dt) = s.output.interval {
        positive(file, "output.interval", dt)?;
        if s.end_time / dt > MAX_FRAMES {
            return bad(
                "output.interval",
                format!(
                    "{dt} s gives {:.0} frames; at most {MAX_FRAMES:.0} per run",
                    s.end_time / dt
                ),
            );
        }
    }
    if s.output.history_every == 0 {
        return bad("output.history_every", "must be at least 1".into());
    }
    let materials: Vec<_> = s
        .material
        .iter()
        .filter_map(|m| m.material().ok())
        .collect();
    let scene = crate::frame::Scene {
        rk: s.method != Method::Fe,
        fracture: s.fracture.is_some(),
        rebase: s.method != Method::Fe && s.solver.rebase,
    };
    let recorded: Vec<&str> = crate::frame::recorded_fields(scene, |name| {
        materials.iter().any(|m| m.variable(name).is_some())
    })
    .into_iter()
    .map(Field::name)
    .collect();
    if !recorded.contains(&s.output.color.as_str()) {
        return bad(
            "output.color",
            format!(
                "'{}' is not recorded by this run; one of {}",
                s.output.color,
                recorded.join(", ")
            ),
        );
    }
    Ok(())
}

/// The solver controls' ranges.
fn solver(sv: &SolverSection, file: &str) -> Result<(), ScenarioError> {
    let bad = |field: &str, reason: String| Err(invalid(file, field, &reason));
    if !(sv.time_step_safety > 0.0 && sv.time_step_safety <= 1.0) {
        return bad(
            "solver.time_step_safety",
            format!("must be in (0, 1], got {}", sv.time_step_safety),
        );
    }
    non_negative(
        file,
        "solver.bulk_viscosity_linear",
        sv.bulk_viscosity_linear,
    )?;
    non_negative(
        file,
        "solver.bulk_viscosity_quadratic",
        sv.bulk_viscosity_quadratic,
    )?;
    if !(0.0..=1.0).contains(&sv.stabilization) {
        return bad(
            "solver.stabilization",
            format!(
                "must be in [0, 1] (1 integrates the octants exactly; more would outrun the stable time step), got {}",
                sv.stabilization
            ),
        );
    }
    if !(sv.min_time_step_ratio > 0.0 && sv.min_time_step_ratio < 1.0) {
        return bad(
            "solver.min_time_step_ratio",
            format!(
                "must be in (0, 1) (a fraction of the first time step), got {}",
                sv.min_time_step_ratio
            ),
        );
    }
    if !(1.0..=3.0).contains(&sv.rk_support) {
        return bad(
            "solver.rk_support",
            format!(
                "must be in [1, 3] (below 1 a kernel misses its neighbours; above 3 stencils hold hundreds of nodes), got {}",
                sv.rk_support
            ),
        );
    }
    if !(sv.rebase_strain.is_finite() && sv.rebase_strain > 0.0) {
        return bad(
            "solver.rebase_strain",
            format!(
                "must be a positive logarithmic stretch (switch re-basing off with solver.rebase = false), got {}",
                sv.rebase_strain
            ),
        );
    }
    Ok(())
}

/// At least one material, names unique, each valid.
fn materials(s: &Scenario, file: &str) -> Result<(), ScenarioError> {
    let bad = |field: &str, reason: String| Err(invalid(file, field, &reason));
    if s.material.is_empty() {
        return bad("material", "at least one [[material]] is needed".into());
    }
    for (k, m) in s.material.iter().enumerate() {
        let name = m.name();
        if s.material[..k].iter().any(|o| o.name() == name) {
            return bad(
                &format!("material[{k}].name"),
                format!("a material named '{name}' is already defined"),
            );
        }
        m.check(file, &format!("material[{k}]."))?;
    }
    Ok(())
}

/// The mesh generator's parameters.
fn mesh(mesh: &MeshSection, file: &str) -> Result<(), ScenarioError> {
    match mesh {
        MeshSection::Block {
            size,
            divisions,
            grading,
            ..
        } => block(file, size, divisions, grading, mesh),
        MeshSection::Cylinder {
            radius,
            length,
            radial_divisions,
            axial_divisions,
            ..
        } => cylinder(file, *radius, *length, *radial_divisions, *axial_divisions),
        MeshSection::WideFlange {
            depth,
            flange_width,
            flange_thickness,
            web_thickness,
            length,
            divisions,
            half,
            half_depth,
            half_length,
            ..
        } => wide_flange(
            file,
            [
                *depth,
                *flange_width,
                *flange_thickness,
                *web_thickness,
                *length,
            ],
            divisions,
            [*half, *half_depth, *half_length],
        ),
        MeshSection::File {
            path,
            format,
            scale,
            material,
            parts,
        } => {
            if material.is_some() != parts.is_empty() {
                return Err(invalid(
                    file,
                    "mesh.material",
                    "give either `material` (every part's) or `parts` (part id → material), not both nor neither",
                ));
            }
            if path.trim().is_empty() {
                return Err(invalid(file, "mesh.path", "names no file"));
            }
            positive(file, "mesh.scale", *scale)?;
            if format.is_none() && MeshFormat::of_path(path).is_none() {
                return Err(invalid(
                    file,
                    "mesh.format",
                    &format!("cannot be told from the extension of '{path}': give format = \"keyword\" (LS-DYNA, .k, .key, .dyn) or \"gmsh\" (.msh)"),
                ));
            }
            Ok(())
        }
    }
}

/// A block: positive sizes, gradings within 1e-3–1e3, at least one division per axis, not
/// too many points, and cutouts that cut.
fn block(
    file: &str,
    size: &[f64; 3],
    divisions: &[usize; 3],
    grading: &[f64; 3],
    mesh: &MeshSection,
) -> Result<(), ScenarioError> {
    let bad = |field: &str, reason: String| Err(invalid(file, field, &reason));
    for (a, v) in size.iter().enumerate() {
        positive(file, &format!("mesh.size[{a}]"), *v)?;
    }
    for (a, v) in grading.iter().enumerate() {
        if !(1e-3..=1e3).contains(v) {
            return bad(
                &format!("mesh.grading[{a}]"),
                format!("must be within 1e-3–1e3 (last element over first), got {v}"),
            );
        }
    }
    if divisions.contains(&0) {
        return bad("mesh.divisions", "every division must be at least 1".into());
    }
    let points: u128 = divisions.iter().map(|&d| d as u128 + 1).product();
    too_many_points(file, "mesh.divisions", points)?;
    check_cutouts(file, mesh)?;
    Ok(())
}

/// A cylinder: positive dimensions, at least 2 divisions across the radius and 1 along the
/// axis, not too many points.
fn cylinder(
    file: &str,
    radius: f64,
    length: f64,
    radial_divisions: usize,
    axial_divisions: usize,
) -> Result<(), ScenarioError> {
    let bad = |field: &str, reason: String| Err(invalid(file, field, &reason));
    positive(file, "mesh.radius", radius)?;
    positive(file, "mesh.length", length)?;
    if radial_divisions < 2 {
        return bad(
            "mesh.radial_divisions",
            format!("must be at least 2, got {radial_divisions}"),
        );
    }
    if axial_divisions == 0 {
        return bad("mesh.axial_divisions", "must be at least 1".into());
    }
    // A full disc has fewer than 4 (radial + 1)² nodes per layer.
    let points = 4 * (radial_divisions as u128 + 1).pow(2) * (axial_divisions as u128 + 1);
    too_many_points(file, "mesh", points)?;
    Ok(())
}

/// A wide-flange section: positive dimensions that fit together, at least one division per
/// part, even divisions where a symmetry cut halves a part, not too many points.
fn wide_flange(
    file: &str,
    [depth, flange_width, flange_thickness, web_thickness, length]: [f64; 5],
    n: &FlangeDivisions,
    [half, half_depth, half_length]: [bool; 3],
) -> Result<(), ScenarioError> {
    let bad = |field: &str, reason: String| Err(invalid(file, field, &reason));
    for (field, v) in [
        ("depth", depth),
        ("flange_width", flange_width),
        ("flange_thickness", flange_thickness),
        ("web_thickness", web_thickness),
        ("length", length),
    ] {
        positive(file, &format!("mesh.{field}"), v)?;
    }
    if web_thickness >= flange_width {
        return bad(
            "mesh.web_thickness",
            format!("must be less than flange_width ({flange_width}), got {web_thickness}"),
        );
    }
    if 2.0 * flange_thickness >= depth {
        return bad(
            "mesh.flange_thickness",
            format!("two flanges must fit in the depth ({depth}), got {flange_thickness}"),
        );
    }
    for (field, v) in [
        ("flange_thickness", n.flange_thickness),
        ("outstand", n.outstand),
        ("web_thickness", n.web_thickness),
        ("web_depth", n.web_depth),
        ("length", n.length),
    ] {
        if v == 0 {
            return bad(
                &format!("mesh.divisions.{field}"),
                "must be at least 1".into(),
            );
        }
    }
    for (cut, field, v, what) in [
        (
            half,
            "web_thickness",
            n.web_thickness,
            "half (the plane halves the web)",
        ),
        (
            half_depth,
            "web_depth",
            n.web_depth,
            "half_depth (the plane halves the web's depth)",
        ),
        (
            half_length,
            "length",
            n.length,
            "half_length (the plane halves the length)",
        ),
    ] {
        if cut && v % 2 == 1 {
            return bad(
                &format!("mesh.divisions.{field}"),
                format!("must be even with {what}, got {v}"),
            );
        }
    }
    let across = 2 * n.outstand as u128 + n.web_thickness as u128 + 1;
    let up = 2 * n.flange_thickness as u128 + n.web_depth as u128 + 1;
    too_many_points(file, "mesh.divisions", across * up * (n.length as u128 + 1))?;
    Ok(())
}

/// A material of the body (given by `field`) exists; returns it.
fn body_material(
    s: &Scenario,
    file: &str,
    field: &str,
    material: &str,
) -> Result<crate::material::Material, ScenarioError> {
    let body = s
        .material
        .iter()
        .enumerate()
        .find(|(_, m)| m.name() == material);
    let Some((k, m)) = body else {
        return Err(invalid(
            file,
            field,
            &format!(
                "no material named '{material}' (defined: {})",
                s.material
                    .iter()
                    .map(MaterialSection::name)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ));
    };
    m.check(file, &format!("material[{k}]."))
}

/// Every trigger's variable belongs to the body's material.
fn triggers(
    s: &Scenario,
    file: &str,
    body: &crate::material::Material,
    material: &str,
) -> Result<(), ScenarioError> {
    let bad = |field: &str, reason: String| Err(invalid(file, field, &reason));
    for (k, t) in s.trigger.iter().enumerate() {
        if body.variable(&t.variable).is_none() {
            return bad(
                &format!("trigger[{k}].variable"),
                format!(
                    "material '{material}' has no variable '{}'; it has {}",
                    t.variable,
                    body.variables().join(", ")
                ),
            );
        }
    }
    Ok(())
}

/// Fracture criteria the body's material can meet, and crack tracking's needs and ranges.
fn fracture(
    fracture: &FractureSection,
    file: &str,
    body: &crate::material::Material,
    material: &str,
) -> Result<(), ScenarioError> {
    let bad = |field: &str, reason: String| Err(invalid(file, field, &reason));
    if fracture.failure.is_none()
        && fracture.erosion_plastic_strain.is_none()
        && fracture.link_stretch.is_none()
    {
        return bad(
            "fracture",
            "give at least one of failure, erosion_plastic_strain, link_stretch".into(),
        );
    }
    if let Some(f) = &fracture.failure {
        if body.variable(&f.variable).is_none() {
            return bad(
                "fracture.failure.variable",
                format!(
                    "material '{material}' has no variable '{}'; it has {}",
                    f.variable,
                    body.variables().join(", ")
                ),
            );
        }
    }
    if let Some(limit) = fracture.erosion_plastic_strain {
        positive(file, "fracture.erosion_plastic_strain", limit)?;
        if body.variable("plastic_strain").is_none() {
            return bad(
                "fracture.erosion_plastic_strain",
                format!("material '{material}' has no plastic strain"),
            );
        }
    }
    if let Some(limit) = fracture.link_stretch {
        if limit <= 1.0 {
            return bad(
                "fracture.link_stretch",
                format!("must be more than 1, got {limit}"),
            );
        }
    }
    if let Some(t) = &fracture.tracking {
        tracking(t, fracture.failure.as_ref(), file)?;
    }
    Ok(())
}

/// Crack tracking: on a tensile failure condition, radius and half width in range.
fn tracking(
    t: &TrackingSection,
    failure: Option<&TriggerSection>,
    file: &str,
) -> Result<(), ScenarioError> {
    let bad = |field: &str, reason: String| Err(invalid(file, field, &reason));
    match failure {
        None => {
            return bad(
                "fracture.tracking",
                "tracks where points fail, so it needs a failure condition".into(),
            )
        }
        Some(f) if f.variable != "max_principal_stress" => {
            return bad(
                "fracture.tracking",
                format!(
                    "tracks tensile cracks across the largest principal stress, so the \
                     failure variable must be max_principal_stress, not '{}'",
                    f.variable
                ),
            )
        }
        Some(_) => {}
    }
    if !(t.radius >= 1.0 && t.radius.is_finite()) {
        return bad(
            "fracture.tracking.radius",
            format!(
                "must be at least 1 node spacing, or no failed point is ever near, got {}",
                t.radius
            ),
        );
    }
    if !(0.5..=t.radius).contains(&t.half_width) {
        return bad(
            "fracture.tracking.half_width",
            format!(
                "must be from 0.5 node spacings (narrower, a crack across the grid finds \
                 no point to grow into) to the radius, {}, got {}",
                t.radius, t.half_width
            ),
        );
    }
    Ok(())
}

/// The conversion zone: d1 ≥ 0 and d2 beyond it.
fn coupling(c: &CouplingSection, file: &str) -> Result<(), ScenarioError> {
    let bad = |field: &str, reason: String| Err(invalid(file, field, &reason));
    non_negative(file, "coupling.d1", c.d1)?;
    if c.d2_ratio <= 1.0 {
        return bad(
            "coupling.d2_ratio",
            format!("must be more than 1, got {}", c.d2_ratio),
        );
    }
    Ok(())
}

/// Condition `k`: its selections, curves and parameters.
fn condition(c: &ConditionSection, k: usize, file: &str) -> Result<(), ScenarioError> {
    let bad = |field: &str, reason: String| Err(invalid(file, field, &reason));
    let f = |name: &str| format!("condition[{k}].{name}");
    match c {
        ConditionSection::Fixed { nodes, .. } => check_selection(file, &f("nodes"), nodes)?,
        ConditionSection::Velocity {
            nodes,
            velocity,
            curve,
        } => {
            check_selection(file, &f("nodes"), nodes)?;
            if velocity.x.is_none() && velocity.y.is_none() && velocity.z.is_none() {
                return bad(&f("velocity"), "give at least one of x, y, z".into());
            }
            check_curve(file, &f("curve"), curve)?;
        }
        ConditionSection::Symmetry { .. } => {}
        ConditionSection::InitialVelocity { nodes, .. } => {
            if let Some(nodes) = nodes {
                check_selection(file, &f("nodes"), nodes)?;
            }
        }
        ConditionSection::RigidWall { normal, .. } => {
            if Vec3::from(*normal).norm() == 0.0 {
                return bad(&f("normal"), "must not be zero".into());
            }
        }
        ConditionSection::Pressure { faces, curve, .. } => {
            check_selection(file, &f("faces"), faces)?;
            check_curve(file, &f("curve"), curve)?;
        }
        ConditionSection::Blast {
            charge,
            position,
            detonation,
            faces,
            ..
        } => {
            positive(file, &f("charge"), *charge)?;
            if position.iter().any(|p| !p.is_finite()) {
                return bad(&f("position"), format!("must be finite, got {position:?}"));
            }
            non_negative(file, &f("detonation"), *detonation)?;
            if let Some(faces) = faces {
                check_selection(file, &f("faces"), faces)?;
            }
        }
        ConditionSection::RigidProjectile { .. } => projectile(c, k, file)?,
    }
    Ok(())
}

/// A rigid projectile: positive dimensions and mass, a velocity to give its axis, a crh for an
/// ogive only, and a length no shorter than the nose.
fn projectile(c: &ConditionSection, k: usize, file: &str) -> Result<(), ScenarioError> {
    let bad = |field: &str, reason: String| Err(invalid(file, field, &reason));
    let f = |name: &str| format!("condition[{k}].{name}");
    let ConditionSection::RigidProjectile {
        nose,
        crh,
        radius,
        length,
        mass,
        velocity,
        ..
    } = c
    else {
        return Ok(());
    };
    positive(file, &f("radius"), *radius)?;
    positive(file, &f("length"), *length)?;
    positive(file, &f("mass"), *mass)?;
    if Vec3::from(*velocity).norm() == 0.0 {
        return bad(
            &f("velocity"),
            "must not be zero: its direction is the axis".into(),
        );
    }
    match (nose, crh) {
        (NoseKind::Ogive, None) => return bad(&f("crh"), "an ogive nose needs its crh".into()),
        (NoseKind::Ogive, Some(crh)) if *crh < 0.5 => {
            return bad(&f("crh"), format!("must be at least 0.5, got {crh}"))
        }
        (NoseKind::Flat, Some(_)) => return bad(&f("crh"), "a flat nose has no crh".into()),
        _ => {}
    }
    let projectile = projectile_of(c).expect("a rigid projectile");
    if projectile.nose_length() > *length {
        return bad(
            &f("length"),
            format!(
                "must be at least the nose length {:.6e} m, got {length}",
                projectile.nose_length()
            ),
        );
    }
    Ok(())
}

/// The most frames a run may write.
const MAX_FRAMES: f64 = 1e6;

/// The most points a model may have: about 5 kB each (stencils, sub-cells, state) keeps
/// 4 million within a 24 GiB machine.
pub const MAX_POINTS: u128 = 4_000_000;

/// Each cutout of a block is a box (min below max, finite) that takes at least one element, and
/// the cutouts together leave at least one.
fn check_cutouts(file: &str, mesh: &MeshSection) -> Result<(), ScenarioError> {
    let MeshSection::Block {
        origin,
        size,
        divisions,
        grading,
        cutouts,
        ..
    } = mesh
    else {
        return Ok(());
    };
    // The centroid of element (i, j, k) along each axis.
    let lines = block_lines(origin, size, divisions, grading);
    let centre = |a: usize, i: usize| 0.5 * (lines[a][i] + lines[a][i + 1]);
    for (k, c) in cutouts.iter().enumerate() {
        let field = format!("mesh.cutouts[{k}]");
        for a in 0..3 {
            if !(c.min[a].is_finite() && c.max[a].is_finite() && c.min[a] < c.max[a]) {
                return Err(invalid(
                    file,
                    &field,
                    &format!(
                        "min must be below max on every axis, got {:?} and {:?}",
                        c.min, c.max
                    ),
                ));
            }
        }
        let takes = (0..3)
            .all(|a| (0..divisions[a]).any(|i| c.min[a] < centre(a, i) && centre(a, i) < c.max[a]));
        if !takes {
            return Err(invalid(
                file,
                &field,
                "holds no element's centroid, so it cuts nothing",
            ));
        }
    }
    if !cutouts.is_empty() {
        let [nx, ny, nz] = *divisions;
        let keeps = (0..nz).any(|k| {
            (0..ny).any(|j| {
                (0..nx).any(|i| {
                    let c = Vec3::new(centre(0, i), centre(1, j), centre(2, k));
                    !cutouts.iter().any(|b| b.contains(c))
                })
            })
        });
        if !keeps {
            return Err(invalid(file, "mesh.cutouts", "cut away every element"));
        }
    }
    Ok(())
}

fn too_many_points(file: &str, field: &str, points: u128) -> Result<(), ScenarioError> {
    if points > MAX_POINTS {
        return Err(invalid(
            file,
            field,
            &format!("gives up to {points} points; at most {MAX_POINTS} fit in memory"),
        ));
    }
    Ok(())
}

pub(crate) fn positive(file: &str, field: &str, v: f64) -> Result<(), ScenarioError> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(invalid(file, field, &format!("must be positive, got {v}")))
    }
}

pub(crate) fn non_negative(file: &str, field: &str, v: f64) -> Result<(), ScenarioError> {
    if v >= 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(invalid(
            file,
            field,
            &format!("must not be negative, got {v}"),
        ))
    }
}

fn check_selection(file: &str, field: &str, s: &Selection) -> Result<(), ScenarioError> {
    let forms = [
        s.all.is_some(),
        s.plane.is_some(),
        s.min.is_some() || s.max.is_some(),
        s.set.is_some(),
    ];
    if forms.iter().filter(|f| **f).count() != 1 {
        return Err(invalid(
            file,
            field,
            "give exactly one of `all = true`, `plane = \"x|y|z\"` (with `at`), `min`/`max`, or `set` (a node set of a mesh file)",
        ));
    }
    if s.at.is_some() && s.plane.is_none() {
        return Err(invalid(file, field, "`at` belongs with `plane`"));
    }
    if (s.min.is_some() || s.max.is_some()) && (s.min.is_none() || s.max.is_none()) {
        return Err(invalid(file, field, "a box needs both `min` and `max`"));
    }
    if s.all == Some(false) {
        return Err(invalid(file, field, "`all = false` selects nothing"));
    }
    if let Some(t) = s.tolerance {
        positive(file, &format!("{field}.tolerance"), t)?;
    }
    Ok(())
}

fn check_curve(file: &str, field: &str, c: &Option<Vec<[f64; 2]>>) -> Result<(), ScenarioError> {
    let Some(points) = c else { return Ok(()) };
    if points.is_empty() {
        return Err(invalid(
            file,
            field,
            "a load curve needs at least one [t, value] pair",
        ));
    }
    if points
        .windows(2)
        .any(|w| w[1][0].partial_cmp(&w[0][0]) != Some(std::cmp::Ordering::Greater))
    {
        return Err(invalid(file, field, "times must increase strictly"));
    }
    Ok(())
}
