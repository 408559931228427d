//! The re-basing phase of a step's evolution ([`crate::rebase`]): which fully converted points
//! are due, and the rebuilding of their stencils, volumes, sub-cells and rows of Λ on the
//! current configuration.

use rayon::prelude::*;

use super::state::Rebasing;
use super::{Failure, Model, State};
use crate::nodal_integration::ImageStencils;
use crate::rebase::{Basis, Column, Rebuilt};
use crate::rk::Neighbours;
use crate::symmetry::Symmetry;
use crate::transform::NodalMap;
use crate::{Mat3, Vec3};
use std::collections::BTreeMap;

/// The points due for a new basis, sorted: every fully converted point (R = 1) with a domain
/// whose deformation since its last basis passes the model's tolerance (none without
/// re-basing).
pub(super) fn due(model: &Model, state: &State) -> Vec<usize> {
    let (Some(strain), Some(stencils)) = (
        model.rk.as_ref().and_then(|rk| rk.rebase_strain),
        &state.approximation.stencils,
    ) else {
        return Vec::new();
    };
    let ni = &stencils.integration;
    let coupling = &state.conversion.coupling;
    let work = &state.points.work;
    (0..model.points())
        .into_par_iter()
        .filter(|&i| coupling[i] == 1.0 && ni.volume[i] > 0.0)
        .filter(|&i| crate::rebase::log_stretch(&stencils.relative(i, &work[i].def_grad)) > strain)
        .collect()
}

/// Re-bases the points `points` (sorted) on the current positions: their kernels, neighbours,
/// point and sub-cell stencils, volumes and rows of Λ (the identity: their coefficients are
/// their nodal values), corrected for the integration constraint ([`crate::rebase`]). The
/// map Λ is rebuilt. `adjacent`: the mesh's [`crate::mesh::Mesh::node_elements`].
pub(super) fn rebase(
    model: &Model,
    state: &mut State,
    points: &[usize],
    adjacent: &[Vec<(usize, usize)>],
) -> Result<(), Failure> {
    let rk = model.rk.as_ref().expect("re-basing needs RK supports");
    let time = state.clock.time;
    let x = &state.motion.x;
    let supports = crate::rk::supports_at(
        &model.mesh,
        x,
        rk.normalized_support,
        &model.symmetry,
        adjacent,
    )
    .map_err(|error| Failure::RkSupport { time, error })?;
    let neighbours = Neighbours::with_images(x, &supports, &model.symmetry);
    let stencils = state
        .approximation
        .stencils
        .as_mut()
        .expect("fully converted points have live stencils");
    let links = state.fracture.as_ref();
    let work = &state.points.work;
    let reference = &model.integration;
    let ni = &stencils.integration;
    // The deformation each point's rows measure, and its volume now (the living part of its
    // domain, where elements died since its rows were built).
    let prepared: Vec<(usize, Mat3, f64, Vec<f64>)> = points
        .par_iter()
        .map(|&i| {
            let f = stencils.relative(i, &work[i].def_grad);
            let range = ni.subcell_offsets[i]..ni.subcell_offsets[i + 1];
            let living: Vec<f64> = range
                .clone()
                .zip(&adjacent[i])
                .map(|(k, &(e, _))| {
                    if links.is_none_or(|l| l.alive[e]) {
                        reference.subcell_volume[k]
                    } else {
                        0.0
                    }
                })
                .collect();
            let before: f64 = range
                .filter(|&k| ni.subcell_volume[k] > 0.0)
                .map(|k| reference.subcell_volume[k])
                .sum();
            let now: f64 = living.iter().sum();
            let volume = if before > 0.0 {
                ni.volume[i] * f.determinant() * now / before
            } else {
                0.0
            };
            let fractions = living
                .iter()
                .map(|v| v / now.max(f64::MIN_POSITIVE))
                .collect();
            (i, f, volume, fractions)
        })
        .collect();
    let target = integration_target(model, stencils, work, &prepared, time)?;
    let mut rebuilt: Vec<Rebuilt> = prepared
        .par_iter()
        .map(|(i, _, volume, fractions)| {
            let i = *i;
            let samples: Vec<Option<Vec3>> = adjacent[i]
                .iter()
                .zip(fractions)
                .map(|(&(e, _), &fraction)| {
                    (fraction > 0.0).then(|| {
                        let centroid =
                            model.mesh.hexes[e].iter().map(|&j| x[j]).sum::<Vec3>() / 8.0;
                        x[i] + 0.5 * (centroid - x[i])
                    })
                })
                .collect();
            let keep = |j: usize| links.is_none_or(|l| l.linked(i, j));
            crate::rebase::rebuild(
                &neighbours,
                i,
                (x[i], *volume, supports[i].reach),
                &samples,
                keep,
            )
        })
        .collect::<Result<_, _>>()
        .map_err(|error| Failure::RkSupport { time, error })?;
    let keep = |i: usize, j: usize| links.is_none_or(|l| l.linked(i, j));
    let reach = 1.0 + 1.0 / rk.normalized_support;
    let correction = crate::rebase::correct(&mut rebuilt, &target, &neighbours, reach, keep);
    let n = model.points();
    let ni = &mut stencils.integration;
    let split = |row: &mut dyn Iterator<Item = (Column, Vec3)>| {
        let (mut direct, mut images) = (Vec::new(), Vec::new());
        for ((j, image), g) in row {
            if image == 0 {
                direct.push((j, g));
            } else {
                images.push((j, image, g));
            }
        }
        direct.sort_by_key(|e| e.0);
        images.sort_by_key(|e| (e.0, e.1));
        (direct, images)
    };
    let point_rows: Vec<_> = rebuilt.iter().map(|r| split(&mut r.point_row())).collect();
    let cell_rows: Vec<Vec<_>> = rebuilt
        .iter()
        .map(|r| {
            r.cells
                .iter()
                .map(|c| split(&mut c.iter().copied()))
                .collect()
        })
        .collect();
    for ((i, _, volume, fractions), r) in prepared.iter().zip(&rebuilt) {
        debug_assert_eq!(*i, r.point);
        ni.volume[*i] = *volume;
        for (slot, fraction) in fractions.iter().enumerate() {
            ni.subcell_volume[ni.subcell_offsets[*i] + slot] = volume * fraction;
        }
    }
    ni.points = ni.points.with_rows_replaced(
        points.iter().zip(&point_rows).map(|(&i, r)| (i, &r.0[..])),
        n,
    );
    let offsets = ni.subcell_offsets.clone();
    let offsets = &offsets;
    ni.subcells = ni.subcells.with_rows_replaced(
        points.iter().zip(&cell_rows).flat_map(|(&i, rows)| {
            rows.iter()
                .enumerate()
                .map(move |(slot, row)| (offsets[i] + slot, &row.0[..]))
        }),
        n,
    );
    if !model.symmetry.is_empty() {
        let empty = |rows: usize| ImageStencils::from_rows(&vec![Vec::new(); rows], n);
        let point_images = ni
            .point_images
            .get_or_insert_with(|| empty(ni.points.rows()));
        *point_images = point_images.with_rows_replaced(
            points.iter().zip(&point_rows).map(|(&i, r)| (i, &r.1[..])),
            n,
        );
        let subcell_images = ni
            .subcell_images
            .get_or_insert_with(|| empty(ni.subcells.rows()));
        *subcell_images = subcell_images.with_rows_replaced(
            points.iter().zip(&cell_rows).flat_map(|(&i, rows)| {
                rows.iter()
                    .enumerate()
                    .map(move |(slot, row)| (offsets[i] + slot, &row.1[..]))
            }),
            n,
        );
    }
    let bases = stencils.bases.get_or_insert_with(|| vec![None; n]);
    for &i in points {
        let f = work[i].def_grad;
        bases[i] = Some(Basis {
            def_grad: f,
            inverse: f.try_inverse().unwrap_or_else(Mat3::identity),
            support: supports[i],
            resets: bases[i].map_or(0, |b| b.resets) + 1,
        });
    }
    if let Some(map) = &mut stencils.rk {
        for (&i, r) in points.iter().zip(&point_rows) {
            map.neighbours[i] = (r.0.len() + r.1.len()) as u32;
        }
    }
    state.conversion.rebasings.push(Rebasing {
        time,
        points: points.len(),
        iterations: correction.iterations,
        residual: correction.residual,
    });
    Ok(())
}

/// The integration constraint the re-based points must meet, and their rows of Λ set to the
/// identity (the map rebuilt). A uniform Cauchy stress σ puts σ v cof(F_r) g_IJ on column J
/// through point I's row; the target keeps the nodal forces of every uniform stress as they
/// were: with w the columns' weights Σ_I v_I cof(F_r,I) g_IJ over every point (an image
/// column's taken to its node as M w) and Λ, Λ' the maps before and after, the re-based points'
/// rows must give Λ'ᵀ Λ⁻ᵀ w less what the other points' rows give. Image columns keep their
/// weights.
fn integration_target(
    model: &Model,
    stencils: &mut super::LiveStencils,
    work: &[super::PointWork],
    prepared: &[(usize, Mat3, f64, Vec<f64>)],
    time: f64,
) -> Result<BTreeMap<Column, Vec3>, Failure> {
    let n = model.points();
    let ni = &stencils.integration;
    let mut tensor = vec![Mat3::zeros(); n];
    for i in 0..n {
        if ni.volume[i] > 0.0 {
            let f = stencils.relative(i, &work[i].def_grad);
            tensor[i] = ni.volume[i] * crate::fe::cofactor(&f);
        }
    }
    let mut in_set = vec![false; n];
    for &(i, _, _, _) in prepared {
        in_set[i] = true;
    }
    let gather = |select: &(dyn Fn(usize) -> bool + Sync)| -> Vec<Vec3> {
        let t = |row: usize| {
            if select(row) {
                tensor[row]
            } else {
                Mat3::zeros()
            }
        };
        (0..n)
            .into_par_iter()
            .map(|j| {
                let mut w = ni.points.gather(j, t);
                if let Some(images) = &ni.point_images {
                    w += images.gather(j, t);
                }
                w
            })
            .collect()
    };
    let all = gather(&|_| true);
    let of_set = gather(&|i| in_set[i]);
    let mut images: BTreeMap<Column, Vec3> = BTreeMap::new();
    if let Some(rows) = &ni.point_images {
        for &(i, _, _, _) in prepared {
            for (j, image, g) in rows.row(i) {
                *images.entry((j, image)).or_insert_with(Vec3::zeros) += tensor[i] * g;
            }
        }
    }
    let failed = |error| Failure::Transform { time, error };
    let map = stencils
        .rk
        .as_mut()
        .expect("fully converted points have a map");
    let mut nodal = vec![Vec3::zeros(); n];
    map.map.solve_transposed(&all, &mut nodal).map_err(failed)?;
    for &(i, _, _, _) in prepared {
        map.lambda_rows[i] = vec![(i, 1.0)];
        if let Some(row) = map.lambda_images.get_mut(i) {
            row.clear();
        }
    }
    map.map = NodalMap::new(&map.lambda_rows, &map.lambda_images);
    let mut wanted = vec![Vec3::zeros(); n];
    map.map.apply_transposed(&nodal, &mut wanted);
    let mut target: BTreeMap<Column, Vec3> = BTreeMap::new();
    for j in 0..n {
        let b = wanted[j] - (all[j] - of_set[j]);
        if b != Vec3::zeros() {
            target.insert((j, 0), b);
        }
    }
    for (&(j, image), w) in &images {
        *target.entry((j, 0)).or_insert_with(Vec3::zeros) -= Symmetry::vector(image, *w);
        target.insert((j, image), *w);
    }
    Ok(target)
}
