//! The re-basing phase of a step's evolution ([`crate::rebase`]): which fully converted points
//! are due, and the rebuilding of their stencils, volumes, sub-cells and rows of Λ on the
//! current configuration.

use rayon::prelude::*;

use super::state::Rebasing;
use super::{Failure, Model, State};
use crate::nodal_integration::ImageStencils;
use crate::rebase::{Basis, Column, Integration, Rebuilt, Sample};
use crate::rk::Neighbours;
use crate::{Mat3, Vec3};
use std::collections::BTreeMap;

/// Whether a fully converted point (R = 1) with a domain has deformed past the model's
/// tolerance since its last basis (never without re-basing).
pub(super) fn due(model: &Model, state: &State) -> bool {
    let (Some(strain), Some(stencils)) = (
        model.rk.as_ref().and_then(|rk| rk.rebase_strain),
        &state.approximation.stencils,
    ) else {
        return false;
    };
    let ni = &stencils.integration;
    let coupling = &state.conversion.coupling;
    let work = &state.points.work;
    (0..model.points())
        .into_par_iter()
        .filter(|&i| coupling[i] == 1.0 && ni.volume[i] > 0.0)
        .any(|i| crate::rebase::log_stretch(&stencils.relative(i, &work[i].def_grad)) > strain)
}

/// Re-bases the points `points` (sorted) on the current positions: their kernels, neighbours,
/// point and sub-cell stencils and volumes, corrected for the integration constraint and
/// composed with Λ, which stays as it is ([`crate::rebase`]). `adjacent`: the mesh's
/// [`crate::mesh::Mesh::node_elements`]. The RK coefficients are solved for the current
/// positions first.
pub(super) fn rebase(
    model: &Model,
    state: &mut State,
    points: &[usize],
    adjacent: &[Vec<(usize, usize)>],
) -> Result<(), Failure> {
    let rk = model.rk.as_ref().expect("re-basing needs RK supports");
    let started = std::time::Instant::now();
    let time = state.clock.time;
    state.sync_coefficients(model)?;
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
    let target = integration_target(stencils, work, points);
    let integration = rk.rebase_integration;
    let reach = 1.0 + 1.0 / rk.normalized_support;
    let mut rebuilt: Vec<Rebuilt> = prepared
        .par_iter()
        .map(|(i, _, volume, fractions)| {
            let i = *i;
            // The principal axes of the point's current support, for its smoothing boxes.
            let frame = (integration == Integration::SmoothingDomains).then(|| {
                let eigen = supports[i].metric.symmetric_eigen();
                (
                    eigen.eigenvectors,
                    eigen
                        .eigenvalues
                        .map(|v| 1.0 / v.max(f64::MIN_POSITIVE).sqrt()),
                )
            });
            let samples: Vec<Option<Sample>> = adjacent[i]
                .iter()
                .zip(fractions)
                .map(|(&(e, _), &fraction)| {
                    (fraction > 0.0).then(|| {
                        let centroid =
                            model.mesh.hexes[e].iter().map(|&j| x[j]).sum::<Vec3>() / 8.0;
                        match &frame {
                            None => Sample::Point(x[i] + 0.5 * (centroid - x[i])),
                            Some((axes, semi_axes)) => Sample::smoothing_box(
                                x[i],
                                centroid,
                                volume * fraction,
                                (axes, *semi_axes),
                            ),
                        }
                    })
                })
                .collect();
            let keep = |j: usize| links.is_none_or(|l| l.linked(i, j));
            crate::rebase::rebuild(
                &neighbours,
                i,
                (x[i], *volume, supports[i].reach, reach),
                &samples,
                keep,
            )
        })
        .collect::<Result<_, _>>()
        .map_err(|error| Failure::RkSupport { time, error })?;
    let map = stencils
        .rk
        .as_ref()
        .expect("fully converted points have a map");
    let coefficients = &state
        .approximation
        .coefficients
        .as_ref()
        .expect("fully converted points have coefficients")
        .x;
    let position = |(j, image): Column| model.symmetry.point(image, coefficients[j]);
    rebuilt.par_iter_mut().for_each(|r| {
        r.compose(|j| (map.row(j), map.row_images(j)), position);
    });
    let keep = |i: usize, j: usize| links.is_none_or(|l| l.linked(i, j));
    let lengths: Vec<f64> = rebuilt
        .iter()
        .map(|r| supports[r.point].thinnest / rk.normalized_support)
        .collect();
    let correction = crate::rebase::correct(
        &mut rebuilt,
        &target,
        &neighbours,
        (reach, &position),
        keep,
        &lengths,
    );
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
    let offsets = ni.subcell_offsets.clone();
    let offsets = &offsets;
    ni.subcells.replace_rows(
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
        point_images.replace_rows(
            points.iter().zip(&point_rows).map(|(&i, r)| (i, &r.1[..])),
            n,
        );
        let subcell_images = ni
            .subcell_images
            .get_or_insert_with(|| empty(ni.subcells.rows()));
        subcell_images.replace_rows(
            points.iter().zip(&cell_rows).flat_map(|(&i, rows)| {
                rows.iter()
                    .enumerate()
                    .map(move |(slot, row)| (offsets[i] + slot, &row.1[..]))
            }),
            n,
        );
    }
    ni.set_point_rows(points.iter().zip(&point_rows).map(|(&i, r)| (i, &r.0[..])));
    let bases = stencils.bases.get_or_insert_with(|| vec![None; n]);
    for r in &rebuilt {
        let (i, f) = (r.point, work[r.point].def_grad);
        bases[i] = Some(Basis {
            def_grad: f,
            inverse: f.try_inverse().unwrap_or_else(Mat3::identity),
            support: supports[i],
            gradient_length: r.gradient_length(),
            column_length: f64::INFINITY,
            resets: bases[i].map_or(0, |b| b.resets) + 1,
        });
    }
    bound_by_columns(model, stencils, rk.rebase_integration);
    if let Some(map) = &mut stencils.rk {
        for r in &rebuilt {
            map.neighbours[r.point] = r.kernel_neighbours as u32;
        }
    }
    state.conversion.rebasings.push(Rebasing {
        time,
        points: points.len(),
        iterations: correction.iterations,
        residual: correction.residual,
        relaxation: correction.relaxation,
        seconds: started.elapsed().as_secs_f64(),
    });
    Ok(())
}

/// Sets every re-based point's [`Basis::column_length`] from the rows of all re-based points.
///
/// The rows r of the re-based points are each point row g_I with the point's volume V_I and
/// each living sub-cell's difference row g_k − g_I with α s V_k (the stabilization's
/// stiffness, s its share for `integration`). An isotropic material of P-wave modulus M puts
/// on the block (J, K) of their stiffness at most M Σ_r w_r |h_rJ| |h_rK|, so by Gershgorin's
/// theorem the largest ω² of the motions of the columns J is at most M G_J / m_J, with
/// G_J = Σ_r w_r |h_rJ| Σ_K |h_rK| and m_J the nodal mass, and the central-difference step
/// 2/ω at least 2 (m_J / (ρ G_J))^½ / c. A row's own norm cannot say this: several corrected
/// rows leaning on the same few columns add up there (`docs/decisions.md#rebase-step`). A
/// column's images count as the column (their entries' magnitudes add). The sums run over
/// the re-based rows only; the other points' rows on the same columns have the step of their
/// octants.
fn bound_by_columns(model: &Model, stencils: &mut super::LiveStencils, integration: Integration) {
    let ni = &stencils.integration;
    let Some(bases) = stencils.bases.as_mut() else {
        return;
    };
    let alpha = model.controls.stabilization * integration.stabilization_share();
    let based: Vec<usize> = (0..model.points())
        .filter(|&i| bases[i].is_some() && ni.volume[i] > 0.0)
        .collect();
    let rows: Vec<Vec<WeightedRow>> = based
        .par_iter()
        .map(|&i| weighted_rows(ni, i, alpha))
        .collect();
    let mut sums = vec![0.0; model.points()];
    for row in rows.iter().flatten() {
        for &(j, h) in &row.nodes {
            sums[j] += row.weight * h * row.sum;
        }
    }
    for (&i, rows) in based.iter().zip(&rows) {
        let density = model.material_of(i).density();
        let length = rows
            .iter()
            .flat_map(|r| &r.nodes)
            .map(|&(j, _)| 2.0 * (model.mass[j] / (density * sums[j])).sqrt())
            .fold(f64::INFINITY, f64::min);
        if let Some(basis) = &mut bases[i] {
            basis.column_length = length;
        }
    }
}

/// A row h_r of [`bound_by_columns`].
struct WeightedRow {
    /// Its weight w_r.
    weight: f64,
    /// Σ_K |h_rK|.
    sum: f64,
    /// |h_rJ| by node J (a node's images added).
    nodes: Vec<(usize, f64)>,
}

/// Point i's rows for [`bound_by_columns`]: its point row with weight V_I and each living
/// sub-cell's difference row with weight α V_k.
fn weighted_rows(
    ni: &crate::nodal_integration::NodalIntegration,
    i: usize,
    alpha: f64,
) -> Vec<WeightedRow> {
    // A row by column, sorted, a column's repeated entries added.
    let by_column = |direct: Vec<(usize, Vec3)>, images: Option<Vec<(usize, u8, Vec3)>>| {
        let mut row: Vec<(Column, Vec3)> = direct.into_iter().map(|(j, g)| ((j, 0), g)).collect();
        row.extend(
            images
                .into_iter()
                .flatten()
                .map(|(j, image, g)| ((j, image), g)),
        );
        row.sort_unstable_by_key(|e| e.0);
        row.dedup_by(|later, kept| {
            let same = later.0 == kept.0;
            if same {
                kept.1 += later.1;
            }
            same
        });
        row
    };
    let weighted = |weight: f64, row: &[(Column, Vec3)]| {
        let mut nodes: Vec<(usize, f64)> = Vec::with_capacity(row.len());
        for &((j, _), g) in row {
            match nodes.last_mut() {
                Some(last) if last.0 == j => last.1 += g.norm(),
                _ => nodes.push((j, g.norm())),
            }
        }
        WeightedRow {
            weight,
            sum: nodes.iter().map(|e| e.1).sum(),
            nodes,
        }
    };
    let point = by_column(ni.point_row(i), ni.point_images.as_ref().map(|s| s.row(i)));
    let mut rows = vec![weighted(ni.volume[i], &point)];
    for k in ni.subcell_offsets[i]..ni.subcell_offsets[i + 1] {
        if ni.subcell_volume[k] == 0.0 {
            continue;
        }
        let cell = by_column(
            ni.subcells.row(k).collect(),
            ni.subcell_images.as_ref().map(|s| s.row(k)),
        );
        rows.push(weighted(
            alpha * ni.subcell_volume[k],
            &difference(&cell, &point),
        ));
    }
    rows
}

/// a − b of two rows sorted by column.
fn difference(a: &[(Column, Vec3)], b: &[(Column, Vec3)]) -> Vec<(Column, Vec3)> {
    let mut out = Vec::with_capacity(a.len() + b.len());
    let (mut p, mut q) = (0, 0);
    loop {
        match (a.get(p), b.get(q)) {
            (Some(x), Some(y)) if x.0 == y.0 => {
                out.push((x.0, x.1 - y.1));
                p += 1;
                q += 1;
            }
            (Some(x), y) if y.is_none_or(|y| x.0 < y.0) => {
                out.push(*x);
                p += 1;
            }
            (_, Some(y)) => {
                out.push((y.0, -y.1));
                q += 1;
            }
            (_, None) => return out,
        }
    }
}

/// The integration constraint the re-based points must meet: a uniform Cauchy stress σ puts
/// σ v cof(F_r) g_IJ on column J through point I's row, and the new rows of `points` must put
/// on every column (a node, or a mirror image of one) the force of every uniform stress their
/// previous rows put there, Σ_I V_I cof(F_r,I) g_IJ. Λ does not change, so the nodal forces
/// stay those of the previous stencils.
fn integration_target(
    stencils: &super::LiveStencils,
    work: &[super::PointWork],
    points: &[usize],
) -> BTreeMap<Column, Vec3> {
    let ni = &stencils.integration;
    let mut target: BTreeMap<Column, Vec3> = BTreeMap::new();
    for &i in points {
        let t = ni.volume[i] * crate::fe::cofactor(&stencils.relative(i, &work[i].def_grad));
        for (j, g) in ni.point_row(i) {
            *target.entry((j, 0)).or_insert_with(Vec3::zeros) += t * g;
        }
        if let Some(images) = &ni.point_images {
            for (j, image, g) in images.row(i) {
                *target.entry((j, image)).or_insert_with(Vec3::zeros) += t * g;
            }
        }
    }
    target
}
