//! The stencils of a state whose coupling field or links differ from the model's FE ones, and
//! the map Λ between RK coefficients and nodal values. A conversion or a broken link rebuilds
//! only the rows of the points it touches.

use super::Model;
use crate::fracture::FractureState;
use crate::nodal_integration::{ImageStencils, NodalIntegration};
use crate::rebase::Basis;
use crate::rk::PointValues;
use crate::transform::NodalMap;
use crate::Mat3;
use std::collections::HashMap;

/// The stencils of a state whose coupling field or links differ from the model's FE ones,
/// and the map u = Λ d once some point has R > 0.
#[derive(Clone, Debug)]
pub struct LiveStencils {
    /// Point volumes (of the living octants) and the point and sub-cell stencils.
    pub integration: NodalIntegration,
    /// Λ, once some point has R > 0.
    pub rk: Option<RkMap>,
    /// The basis of every point, once some point has been re-based (None: the reference
    /// configuration's).
    pub bases: Option<Vec<Option<Basis>>>,
    /// The RK values at the face points of the octants in elements that are converting
    /// (some corner with R < 1), by point, with the update that last rebuilt the point: a
    /// conversion sums those octants' rows again from them ([`crate::rk::smoothed_rows`]).
    kept: HashMap<usize, (u64, PointValues)>,
    /// The number of updates so far.
    updates: u64,
}

/// The number of updates after which the kept values of a point no update has rebuilt are
/// dropped: a conversion front that has stopped leaves no values behind.
const KEPT_UPDATES: u64 = 32;

/// The map between RK coefficients and nodal values.
#[derive(Clone, Debug)]
pub struct RkMap {
    /// The rows of Λ.
    pub(super) lambda_rows: Vec<Vec<(usize, f64)>>,
    /// The rows' entries on mirror images of nodes (J, image, Λ_IJ'), in a symmetric model;
    /// empty otherwise.
    pub(super) lambda_images: Vec<Vec<(usize, u8, f64)>>,
    /// u = Λ d and its inverse ([`crate::transform`]).
    pub map: NodalMap,
    /// The number of RK kernel neighbours of every point with R > 0 (the linked nodes whose
    /// kernel covers it; 0 for FE points).
    pub neighbours: Vec<u32>,
}

impl RkMap {
    /// Row k of Λ: the nodes J with Φ_J(X_k) ≠ 0 and the values.
    pub fn row(&self, k: usize) -> &[(usize, f64)] {
        &self.lambda_rows[k]
    }

    /// Row k's entries on mirror images of nodes: (J, image, Λ_kJ'), none without symmetry
    /// planes.
    pub fn row_images(&self, k: usize) -> &[(usize, u8, f64)] {
        self.lambda_images.get(k).map_or(&[], |r| &r[..])
    }

    /// The number of rows (= nodes).
    pub fn rows(&self) -> usize {
        self.lambda_rows.len()
    }
}

impl LiveStencils {
    /// The model's FE stencils, to be updated.
    pub(super) fn new(model: &Model) -> LiveStencils {
        LiveStencils {
            integration: model.integration.clone(),
            rk: None,
            bases: None,
            kept: HashMap::new(),
            updates: 0,
        }
    }

    /// Point i's basis, if it has been re-based.
    pub fn basis(&self, i: usize) -> Option<&Basis> {
        self.bases.as_ref().and_then(|b| b[i].as_ref())
    }

    /// The deformation gradient point i's stencil measures, of the point's F: F F_reset⁻¹
    /// since its last reset, F itself while it has none.
    pub fn relative(&self, i: usize, f: &Mat3) -> Mat3 {
        self.basis(i).map_or(*f, |b| f * b.inverse)
    }

    /// Rebuilds the stencils of the points `points` for the coupling field `coupling` and the
    /// links `links`, and the rows of Λ of the nodes `nodes` (`adjacent`: the mesh's
    /// [`Mesh::node_elements`]); with `unchanged`, the octants (point, element) it names keep
    /// their rows.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn update(
        &mut self,
        model: &Model,
        coupling: &[f64],
        links: Option<&FractureState>,
        points: &[usize],
        nodes: &[usize],
        adjacent: &[Vec<(usize, usize)>],
        unchanged: Option<&(dyn Fn(usize, usize) -> bool + Sync)>,
    ) -> Result<(), crate::rk::IllConditioned> {
        let mesh = &model.mesh;
        let ni = &mut self.integration;
        if let Some(links) = links {
            for &i in points {
                let mut volume = 0.0;
                for (slot, &(e, _)) in adjacent[i].iter().enumerate() {
                    let k = ni.subcell_offsets[i] + slot;
                    ni.subcell_volume[k] = if links.alive[e] {
                        model.integration.subcell_volume[k]
                    } else {
                        0.0
                    };
                    volume += ni.subcell_volume[k];
                }
                ni.volume[i] = volume;
            }
        }
        let support = model.rk.as_ref().map_or(&[][..], |rk| &rk.support[..]);
        let symmetry = &model.symmetry;
        // One search over the nodes and their supports serves the octants' rows and Λ's.
        let neighbours = (!support.is_empty())
            .then(|| crate::rk::Neighbours::with_images(&mesh.nodes, support, symmetry));
        self.updates += 1;
        let now = self.updates;
        self.kept.retain(|_, (last, _)| now - *last <= KEPT_UPDATES);
        let mut kept: Vec<PointValues> = points
            .iter()
            .map(|i| self.kept.remove(i).map(|(_, v)| v).unwrap_or_default())
            .collect();
        let rows = crate::rk::smoothed_rows(
            mesh,
            adjacent,
            ni,
            support,
            neighbours.as_ref(),
            Some(coupling),
            links,
            points,
            unchanged,
            Some(&mut kept),
        )?;
        for (&i, values) in points.iter().zip(kept) {
            if !values.is_empty() {
                self.kept.insert(i, (now, values));
            }
        }
        let n = mesh.nodes.len();
        let offsets = &ni.subcell_offsets;
        // Only the octants whose rows changed are swapped in; the others keep theirs.
        let changed = |i: usize, slot: usize| unchanged.is_none_or(|u| !u(i, adjacent[i][slot].0));
        ni.subcells.replace_rows(
            points.iter().zip(&rows).flat_map(|(&i, r)| {
                r.cells
                    .iter()
                    .enumerate()
                    .filter(move |&(slot, _)| changed(i, slot))
                    .map(move |(slot, cell)| (offsets[i] + slot, &cell[..]))
            }),
            n,
        );
        if !symmetry.is_empty() {
            let empty = |rows: usize| ImageStencils::from_rows(&vec![Vec::new(); rows], n);
            let point_images = ni
                .point_images
                .get_or_insert_with(|| empty(ni.points.rows()));
            point_images.replace_rows(
                points
                    .iter()
                    .zip(&rows)
                    .map(|(&i, r)| (i, &r.point_images[..])),
                n,
            );
            let subcell_images = ni
                .subcell_images
                .get_or_insert_with(|| empty(ni.subcells.rows()));
            subcell_images.replace_rows(
                points.iter().zip(&rows).flat_map(|(&i, r)| {
                    r.cell_images
                        .iter()
                        .enumerate()
                        .filter(move |&(slot, _)| changed(i, slot))
                        .map(move |(slot, cell)| (offsets[i] + slot, &cell[..]))
                }),
                n,
            );
        }
        ni.set_point_rows(points.iter().zip(&rows).map(|(&i, r)| (i, &r.point[..])));
        if self.rk.is_none() && nodes.iter().all(|&k| coupling[k] == 0.0) {
            return Ok(());
        }
        let rk = self.rk.get_or_insert_with(|| RkMap {
            lambda_rows: (0..n).map(|i| vec![(i, 1.0)]).collect(),
            lambda_images: if symmetry.is_empty() {
                Vec::new()
            } else {
                vec![Vec::new(); n]
            },
            map: NodalMap::new(&[], &[]),
            neighbours: vec![0; n],
        });
        let lambda = crate::rk::nodal_value_rows(
            &mesh.nodes,
            support,
            neighbours
                .as_ref()
                .expect("a model with R > 0 has RK supports"),
            Some(coupling),
            links,
            nodes,
        )?;
        for (&k, row) in nodes.iter().zip(lambda) {
            // For R > 0 the row holds exactly the linked kernel neighbours (the node's own
            // entry is one of them) and their images.
            rk.neighbours[k] = if coupling[k] > 0.0 {
                (row.nodes.len() + row.images.len()) as u32
            } else {
                0
            };
            rk.lambda_rows[k] = row.nodes;
            if !symmetry.is_empty() {
                rk.lambda_images[k] = row.images;
            }
        }
        rk.map = NodalMap::new(&rk.lambda_rows, &rk.lambda_images);
        Ok(())
    }

    /// Memory held (bytes).
    pub(super) fn bytes(&self) -> usize {
        self.integration.bytes()
            + self
                .kept
                .values()
                .map(|(_, v)| {
                    std::mem::size_of::<(usize, (u64, PointValues))>()
                        + crate::rk::point_values_bytes(v)
                })
                .sum::<usize>()
            + self
                .bases
                .as_ref()
                .map_or(0, |b| std::mem::size_of_val(&b[..]))
            + self.rk.as_ref().map_or(0, |rk| {
                rk.lambda_rows
                    .iter()
                    .map(|r| r.len() * 16 + 24)
                    .sum::<usize>()
                    + rk.lambda_images
                        .iter()
                        .map(|r| r.len() * 24 + 24)
                        .sum::<usize>()
                    + rk.map.bytes()
                    + rk.neighbours.len() * 4
            })
    }
}
