//! What the last stress update changes in the method, at the start of a step's force
//! evaluation: conversion triggers fire and open their zones in R ([`crate::coupling`]);
//! points fail, erode or are freed, links are cut and elements die ([`crate::fracture`]); then
//! the stencils and the rows of Λ of every point touched are rebuilt. Stresses and state
//! variables stay at the points (no state transfer), and the nodal positions, velocities and
//! momentum do not change.

use rayon::prelude::*;

use super::state::{Conversion, MaterialPoints, State};
use super::stencils::{LiveStencils, RkMap};
use super::{Coefficients, Failure, Model, RkSpace};
use crate::fracture::{Break, BreakKind, Criteria, FractureState, Tracking};
use crate::mesh::Mesh;
use crate::nodal_integration::NodalIntegration;
use crate::{Mat3, Vec3};

/// The distance, in node spacings, within which a link between RK points that passes a failed
/// point breaks ([`crate::fracture`]).
const VISIBILITY: f64 = 0.75;

/// Fires conversion triggers ([`fire_triggers`]) and breaks links ([`break_links`]) on the
/// state variables of tⁿ at the positions of tⁿ⁺¹, then rebuilds the stencils and the map of
/// the points touched; the step's forces are the first evaluated with them. Returns whether
/// anything changed (the coefficients must then be solved for afresh).
pub(super) fn evolve(model: &Model, state: &mut State) -> Result<bool, Failure> {
    let converted = fire_triggers(model, state);
    let broken = break_links(model, state);
    let due = super::rebase::due(model, state);
    if converted.is_empty() && broken.is_empty() && !due {
        return Ok(false);
    }
    let adjacent = model.mesh.node_elements();
    let mut points = element_neighbourhood(&model.mesh, &adjacent, &converted);
    points.extend(&broken);
    points.sort_unstable();
    points.dedup();
    // A re-based point whose rows must change (a link it used broke) is re-based again, with
    // its links as they are now; its rows never return to the reference configuration.
    let mut rebased = vec![false; model.points()];
    if let Some(stencils) = &state.approximation.stencils {
        for &i in points.iter().chain(&broken) {
            rebased[i] = stencils.basis(i).is_some();
        }
    }
    let eroded = |i: usize| state.fracture.as_ref().is_some_and(|f| f.eroded[i]);
    // The rows of Λ rebuilt: those of the points that changed R or lost a link. A re-based
    // row is composed with the rows of Λ of its nodes (`crate::rebase`), so a re-based point
    // whose row uses a node whose row of Λ changes is re-based again.
    let coupling = &state.conversion.coupling;
    let mut nodes: Vec<usize> = broken
        .iter()
        .copied()
        .filter(|&k| coupling[k] > 0.0)
        .chain(converted.iter().copied())
        .collect();
    nodes.sort_unstable();
    nodes.dedup();
    // Only a point with a basis of its own can be due for another (none before the first
    // re-basing), so the scan of every point's row is skipped until then.
    if let Some(stencils) = state
        .approximation
        .stencils
        .as_ref()
        .filter(|s| !nodes.is_empty() && s.bases.is_some())
    {
        let ni = &stencils.integration;
        let mut marked = vec![false; model.points()];
        for &k in &nodes {
            marked[k] = true;
        }
        let images = nodes.iter().flat_map(|&k| {
            ni.point_images
                .iter()
                .flat_map(move |im| im.stencils.rows_using(k))
        });
        let direct = ni.point_rows_using_any(&marked).into_iter().map(|(r, _)| r);
        for r in direct.chain(images) {
            if stencils.basis(r).is_some() {
                rebased[r] = true;
            }
        }
    }
    // A re-basing takes every fully converted point with a domain at once (those whose R
    // changes now keep their rows for this step): the correction of a few points among
    // neighbours on older bases is ill-conditioned (`docs/decisions.md#rebasing`).
    if let Some(stencils) = state.approximation.stencils.as_ref() {
        if due || rebased.iter().any(|&b| b) {
            let mut rebuilt = vec![false; model.points()];
            for &i in &points {
                rebuilt[i] = true;
            }
            let ni = &stencils.integration;
            for i in 0..model.points() {
                if coupling[i] == 1.0 && ni.volume[i] > 0.0 && !rebuilt[i] {
                    rebased[i] = true;
                }
            }
        }
    }
    let rebase: Vec<usize> = (0..model.points())
        .filter(|&i| rebased[i] && !eroded(i))
        .collect();
    points.retain(|&i| !rebased[i] || eroded(i));
    // The octants whose rows stay: those of elements none of whose nodes changed R, at points
    // whose links did not change.
    let mut changed_element = vec![false; model.mesh.hexes.len()];
    for &k in &converted {
        for &(e, _) in &adjacent[k] {
            changed_element[e] = true;
        }
    }
    let mut relinked = vec![false; model.points()];
    for &i in &broken {
        relinked[i] = true;
    }
    let unchanged = |i: usize, e: usize| !changed_element[e] && !relinked[i];
    let time = state.clock.time;
    let coupling = &state.conversion.coupling;
    let approximation = &mut state.approximation;
    if !points.is_empty() || !nodes.is_empty() {
        approximation
            .stencils
            .get_or_insert_with(|| LiveStencils::new(model))
            .update(
                model,
                coupling,
                state.fracture.as_ref(),
                &points,
                &nodes,
                &adjacent,
                Some(&unchanged),
            )
            .map_err(|error| Failure::RkSupport { time, error })?;
    }
    if approximation.coefficients.is_none() && coupling.iter().any(|&r| r > 0.0) {
        approximation.coefficients = Some(Coefficients::new(model));
    }
    if !rebase.is_empty() {
        super::rebase::rebase(model, state, &rebase, &adjacent)?;
    }
    Ok(true)
}

/// The points of every element around the nodes `nodes`, sorted: the points whose octant
/// faces see the nodes' coupling values (`adjacent`: the mesh's [`Mesh::node_elements`]).
pub(super) fn element_neighbourhood(
    mesh: &Mesh,
    adjacent: &[Vec<(usize, usize)>],
    nodes: &[usize],
) -> Vec<usize> {
    if nodes.is_empty() {
        return Vec::new();
    }
    let mut touched = vec![false; mesh.nodes.len()];
    for &k in nodes {
        for &(e, _) in &adjacent[k] {
            for &j in &mesh.hexes[e] {
                touched[j] = true;
            }
        }
    }
    (0..touched.len()).filter(|&i| touched[i]).collect()
}

/// Fires the triggers of the points whose state reached them (in point order) and opens their
/// conversion zones in R ([`crate::coupling`]). Returns the nodes whose R changed, sorted.
fn fire_triggers(model: &Model, state: &mut State) -> Vec<usize> {
    let Some(rk) = &model.rk else {
        return Vec::new();
    };
    if rk.triggers.is_empty() {
        return Vec::new();
    }
    let conversion = &mut state.conversion;
    let fired: Vec<(usize, usize, f64)> = {
        let slots: Vec<_> = rk.triggers.iter().map(|t| slots_of(model, t)).collect();
        let stride = model.history_stride;
        let history = &state.points.history;
        let already = &conversion.fired;
        (0..model.points())
            .into_par_iter()
            .filter(|&i| !already[i])
            .filter_map(|i| {
                let material = model.point_material[i] as usize;
                rk.triggers.iter().enumerate().find_map(|(t, trigger)| {
                    let value = history[i * stride + slots[t][material]?];
                    (value >= trigger.threshold).then_some((i, t, value))
                })
            })
            .collect()
    };
    let nodes = &model.mesh.nodes;
    let mut changed = Vec::new();
    for &(i, t, value) in &fired {
        conversion.fired[i] = true;
        conversion.events.push(Conversion {
            time: state.clock.time,
            point: i,
            variable: rk.triggers[t].variable.clone(),
            value,
        });
        let d1 = rk.zone.d1.max(rk.support[i].radius);
        let d2 = rk.zone.ratio * d1;
        // In a symmetric model the point's mirror images fire with it, and their zones reach
        // across the planes.
        let symmetry = &model.symmetry;
        let images = symmetry
            .images(nodes[i], Vec3::repeat(d2), symmetry.planes_of(i))
            .map(|image| symmetry.point(image, nodes[i]));
        for centre in std::iter::once(nodes[i]).chain(images) {
            let near: Vec<usize> = (0..nodes.len())
                .filter(|&k| (nodes[k] - centre).norm() < d2)
                .collect();
            changed.extend(crate::coupling::open_zone(
                nodes,
                centre,
                d1,
                d2,
                &near,
                &mut conversion.coupling,
            ));
        }
    }
    changed.sort_unstable();
    changed.dedup();
    changed
}

/// The history slot of a condition's variable in each material (None where it has none).
fn slots_of(model: &Model, condition: &crate::coupling::Trigger) -> Vec<Option<usize>> {
    model
        .materials
        .iter()
        .map(|m| m.variable(&condition.variable))
        .collect()
}

/// A point about to fail or erode: (point, fails, erodes).
type Failing = (usize, bool, bool);

/// Fails and erodes the points whose state reached the criteria, cuts the links stretched past
/// the limit, kills the elements that lost a link, frees the points left without a living
/// element, and cuts the RK links that cross a failed or freed point ([`crate::fracture`]).
/// Returns the points whose stencils must be rebuilt, sorted: the ends of every cut link,
/// every point whose stencil or row of Λ used a failed, eroded or freed point, and the nodes
/// of the dead elements.
fn break_links(model: &Model, state: &mut State) -> Vec<usize> {
    let (Some(criteria), Some(fracture)) = (&model.fracture, &mut state.fracture) else {
        return Vec::new();
    };
    let coupling = &state.conversion.coupling;
    let news = failing_points(model, criteria, fracture, &state.points, coupling);
    let time = state.clock.time;
    let points = &mut state.points;
    // Points whose links may all change: failed, eroded or freed this step.
    let mut broken = fail_and_erode(fracture, &mut points.stress, &news, time);
    broken.append(&mut fracture.pending);
    let map = state.approximation.rk_map();
    let mut touched = match criteria.link_stretch {
        Some(limit) => cut_stretched(model, fracture, &state.motion.x, map, limit),
        None => Vec::new(),
    };
    if broken.is_empty() && touched.is_empty() {
        return touched;
    }
    let adjacent = model.mesh.node_elements();
    kill_elements(
        model,
        &adjacent,
        fracture,
        &mut points.stress,
        time,
        &mut broken,
        &mut touched,
    );
    let ni = state.approximation.integration(model);
    let mut is_broken = vec![false; model.points()];
    for &k in &broken {
        is_broken[k] = true;
    }
    // The point rows that use a broken point, with it: (row, broken point).
    let using = if broken.is_empty() {
        Vec::new()
    } else {
        ni.point_rows_using_any(&is_broken)
    };
    if let Some(rk) = &model.rk {
        let crossing = crossing_links(model, rk, &adjacent, fracture, ni, coupling, &using);
        for (i, j) in crossing {
            if fracture.cut(i, j) {
                touched.extend([i, j]);
            }
        }
    }
    // Every point whose stencil or row of Λ used a broken point (or its mirror image).
    if !broken.is_empty() {
        touched.extend(&broken);
        touched.extend(using.iter().map(|&(r, _)| r));
        if let Some(images) = &ni.point_images {
            for &k in &broken {
                touched.extend(images.stencils.rows_using(k));
            }
        }
    }
    if let Some(rk) = map {
        touched.extend(
            rk.lambda_rows
                .iter()
                .enumerate()
                .filter(|&(k, row)| {
                    row.iter().any(|&(j, _)| is_broken[j])
                        || rk.row_images(k).iter().any(|&(j, _, _)| is_broken[j])
                })
                .map(|(k, _)| k),
        );
    }
    touched.sort_unstable();
    touched.dedup();
    touched
}

/// The points whose state reached the failure or the erosion criterion this step (in point
/// order), held back by crack tracking where it applies.
fn failing_points(
    model: &Model,
    criteria: &Criteria,
    fracture: &mut FractureState,
    points: &MaterialPoints,
    coupling: &[f64],
) -> Vec<Failing> {
    let stride = model.history_stride;
    let failure = criteria
        .failure
        .as_ref()
        .map(|t| (slots_of(model, t), t.threshold));
    let erosion = criteria.erosion_plastic_strain.map(|limit| {
        let t = crate::coupling::Trigger {
            variable: "plastic_strain".to_owned(),
            threshold: limit,
        };
        (slots_of(model, &t), limit)
    });
    let reached = |condition: &Option<(Vec<Option<usize>>, f64)>, i: usize| {
        condition.as_ref().is_some_and(|(slots, threshold)| {
            slots[model.point_material[i] as usize]
                .is_some_and(|k| points.history[i * stride + k] >= *threshold)
        })
    };
    let state: &FractureState = fracture;
    let news: Vec<Failing> = (0..model.points())
        .into_par_iter()
        .filter(|&i| !state.eroded[i])
        .filter_map(|i| {
            let fails = !state.failed[i] && reached(&failure, i);
            // Erosion is for FE points: a fully converted point carries its large
            // deformation as a particle.
            let erodes = coupling[i] < 1.0 && reached(&erosion, i);
            (fails || erodes).then_some((i, fails, erodes))
        })
        .collect();
    match criteria.tracking {
        Some(tracking) if news.iter().any(|&(_, fails, _)| fails) => {
            track_cracks(model, &points.stress, fracture, &tracking, news)
        }
        _ => news,
    }
}

/// Marks the points `news` failed or eroded (an eroded point loses its stress) and logs the
/// events; returns the points.
fn fail_and_erode(
    fracture: &mut FractureState,
    stress: &mut [Mat3],
    news: &[Failing],
    time: f64,
) -> Vec<usize> {
    let mut broken = Vec::new();
    for &(i, fails, erodes) in news {
        fracture.failed[i] |= fails;
        if erodes {
            fracture.eroded[i] = true;
            stress[i] = Mat3::zeros();
        }
        let kind = if erodes {
            BreakKind::Eroded
        } else {
            BreakKind::Failed
        };
        fracture.events.push(Break {
            time,
            point: i,
            kind,
        });
        broken.push(i);
    }
    broken
}

/// Cuts the links of living elements and of Λ's rows that have stretched past `limit` times
/// their reference length; returns the ends of the links cut.
fn cut_stretched(
    model: &Model,
    fracture: &mut FractureState,
    x: &[Vec3],
    map: Option<&RkMap>,
    limit: f64,
) -> Vec<usize> {
    let reference = &model.mesh.nodes;
    let stretched = |i: usize, j: usize| {
        crate::fracture::overstretched((reference[i], reference[j]), (x[i], x[j]), limit)
    };
    let state: &FractureState = fracture;
    let mut cuts: Vec<(usize, usize)> = model
        .mesh
        .hexes
        .par_iter()
        .enumerate()
        .filter(|&(e, _)| state.alive[e])
        .flat_map_iter(|(_, hex)| {
            (0..8).flat_map(move |a| (a + 1..8).map(move |b| (hex[a], hex[b])))
        })
        .filter(|&(i, j)| state.linked(i, j) && stretched(i, j))
        .collect();
    if let Some(rk) = map {
        cuts.extend(
            rk.lambda_rows
                .par_iter()
                .enumerate()
                .flat_map_iter(|(k, row)| row.iter().map(move |&(j, _)| (k, j)))
                .filter(|&(k, j)| k != j && state.linked(k, j) && stretched(k, j))
                .collect::<Vec<_>>(),
        );
    }
    let mut touched = Vec::new();
    for (i, j) in cuts {
        if fracture.cut(i, j) {
            touched.extend([i, j]);
        }
    }
    touched
}

/// Kills the living elements around the points `broken` and `touched` that lost a link, and
/// frees the points left without a living element (free debris, like an eroded point; they
/// join `broken`); the nodes of every dead element join `touched`.
fn kill_elements(
    model: &Model,
    adjacent: &[Vec<(usize, usize)>],
    fracture: &mut FractureState,
    stress: &mut [Mat3],
    time: f64,
    broken: &mut Vec<usize>,
    touched: &mut Vec<usize>,
) {
    let mut dead = Vec::new();
    for &i in broken.iter().chain(touched.iter()) {
        for &(e, _) in &adjacent[i] {
            if fracture.alive[e] && !fracture.element_holds(&model.mesh.hexes[e]) {
                fracture.alive[e] = false;
                dead.push(e);
            }
        }
    }
    for &e in &dead {
        for &k in &model.mesh.hexes[e] {
            if !fracture.eroded[k] && adjacent[k].iter().all(|&(e, _)| !fracture.alive[e]) {
                // No domain left: free debris, like an eroded point.
                fracture.eroded[k] = true;
                stress[k] = Mat3::zeros();
                fracture.events.push(Break {
                    time,
                    point: k,
                    kind: BreakKind::Freed,
                });
                broken.push(k);
            }
            touched.push(k);
        }
    }
}

/// The visibility criterion: the linked pairs of points (one of them with R > 0, no living
/// element shared) of the point rows in `using` (each row that uses a broken point, with that
/// point) whose segment passes through that broken point: each pair once, (i, j) with i < j,
/// sorted.
fn crossing_links(
    model: &Model,
    rk: &RkSpace,
    adjacent: &[Vec<(usize, usize)>],
    fracture: &FractureState,
    ni: &NodalIntegration,
    coupling: &[f64],
    using: &[(usize, usize)],
) -> Vec<(usize, usize)> {
    let limit = VISIBILITY / rk.normalized_support;
    let nodes = &model.mesh.nodes;
    let share_element = |i: usize, j: usize| {
        adjacent[i]
            .iter()
            .any(|&(e, _)| fracture.alive[e] && model.mesh.hexes[e].contains(&j))
    };
    // Each link (i, j) is taken with i < j, whichever of its ends uses the broken point, so
    // that whether it is cut does not depend on the nodes' numbering.
    let mut crossing: Vec<(usize, usize)> = using
        .par_iter()
        .flat_map_iter(|&(i, k)| {
            ni.point_nodes(i)
                .into_iter()
                .map(move |j| (k, i.min(j), i.max(j)))
        })
        .filter(|&(k, i, j)| {
            i < j
                && k != i
                && k != j
                && (coupling[i] > 0.0 || coupling[j] > 0.0)
                && fracture.linked(i, j)
                && !share_element(i, j)
                && crate::fracture::passes_through(
                    nodes[i],
                    nodes[j],
                    nodes[k],
                    &rk.support[k],
                    limit,
                )
        })
        .map(|(_, i, j)| (i, j))
        .collect();
    crossing.sort_unstable();
    crossing.dedup();
    crossing
}

/// Crack tracking ([`crate::fracture`]): of the points about to fail (or erode), those whose
/// failure is not on the path of the cracks around them do not fail this step; every point
/// that does gets its crack normal.
fn track_cracks(
    model: &Model,
    stress: &[Mat3],
    fracture: &mut FractureState,
    tracking: &Tracking,
    news: Vec<Failing>,
) -> Vec<Failing> {
    let nodes = &model.mesh.nodes;
    let cracks = &fracture.cracks;
    let kept: Vec<Failing> = news
        .into_par_iter()
        .map(|(i, fails, erodes)| {
            let on_path = || {
                let around = cracks.iter().map(|&(k, n)| (nodes[k], n));
                tracking.on_path(nodes[i], model.point_length[i], around)
            };
            (i, fails && on_path(), erodes)
        })
        .filter(|&(_, fails, erodes)| fails || erodes)
        .collect();
    fracture.cracks.extend(
        kept.iter()
            .filter(|&&(_, fails, _)| fails)
            .map(|&(i, _, _)| (i, crate::fracture::crack_normal(&stress[i]))),
    );
    kept
}
