//! The smoothed stencils of RK points in the nodal integration: the octants' boundary
//! quadrature, the smoothed gradient rows of each point and its sub-cells, and the map Λ from
//! RK coefficients to nodal values.

use super::{IllConditioned, Neighbours, Support};
use crate::nodal_integration::StencilRows;
use crate::Vec3;

/// One quadrature point on the boundary of an octant: its position and its area-weighted
/// outward normal n dA.
#[derive(Clone, Copy, Debug)]
pub struct FacePoint {
    /// Position X.
    pub position: Vec3,
    /// n dA (m²).
    pub normal_area: Vec3,
    /// The element's trilinear shape functions N_b at the point.
    pub shape: [f64; 8],
}

/// The 6 × 4 Gauss points on the faces of octant `corner` of the hexahedron with nodes `x`.
///
/// In natural coordinates the octant is the box between 0 and the corner's ±1 in each
/// direction. On each face the 2 × 2 Gauss points carry n dA = cof(J) N dA_ξ (Nanson), N the
/// outward natural normal; the point set is symmetric, so a face shared by two octants or two
/// elements gets the same points from both sides and its contributions cancel (to round-off). Faces
/// come in the order (axis 0: ξ = 0, ξ = ±1), (axis 1: …), (axis 2: …), four points each.
pub fn octant_face_points(x: &[Vec3; 8], corner: usize) -> [FacePoint; 24] {
    let c = crate::mesh::HEX_CORNERS[corner];
    let g = 0.5 / 3f64.sqrt();
    let mut out = [FacePoint {
        position: Vec3::zeros(),
        normal_area: Vec3::zeros(),
        shape: [0.0; 8],
    }; 24];
    let mut slot = 0;
    for axis in 0..3 {
        for at in [0.0, c[axis]] {
            // The outward natural normal: towards the corner on its face, away on ξ = 0.
            let sign = if at == 0.0 { -c[axis] } else { c[axis] };
            let (p, q) = ((axis + 1) % 3, (axis + 2) % 3);
            for (s, t) in [(-g, -g), (g, -g), (g, g), (-g, g)] {
                let mut xi = [0.0; 3];
                xi[axis] = at;
                xi[p] = 0.5 * c[p] + s;
                xi[q] = 0.5 * c[q] + t;
                let n = crate::fe::shape(xi);
                let dn = crate::fe::shape_gradients(xi);
                let position = (0..8).map(|b| x[b] * n[b]).sum();
                let cof = crate::fe::cofactor(&crate::fe::jacobian(x, &dn));
                let mut normal = Vec3::zeros();
                normal[axis] = sign;
                // The face is a unit square in ξ-space: four points of weight ¼.
                out[slot] = FacePoint {
                    position,
                    normal_area: cof * normal * 0.25,
                    shape: n,
                };
                slot += 1;
            }
        }
    }
    out
}

/// Where a coupled shape function value belongs: the FE part of the element's corner b, or
/// the RK part of the candidate at position k of the octant's candidates.
#[derive(Clone, Copy, Debug)]
enum Entry {
    /// The element's node b.
    Corner(usize),
    /// The candidate `candidates[k]`.
    Candidate(usize),
}

/// Calls `add(entry, f)` for the coupled shape functions at face point `fp` of the element
/// with nodes `hex`: Φ_J = (1 − R) N_J + R φ_J (`docs/method.md#coupling`), R(x) =
/// Σ_b N_b(x) R_b the element's interpolation of the nodal coupling field (R ≡ 1 without one),
/// each part named by its [`Entry`]: (1 − R) N_b for every corner b, R φ_J for every candidate
/// whose kernel covers the point. The RK functions are evaluated only where R(x) > 0, over the
/// kernel neighbours among `candidates` (the octant's, [`octant_candidates`]); `scale` is
/// their basis scaling.
///
/// With `kept` (the octant's kept values and the face point's number among them), the RK
/// values at the point are taken from it once computed, and kept in it when computed here.
#[allow(clippy::too_many_arguments)]
fn coupled_values(
    neighbours: Option<&Neighbours>,
    scale: Vec3,
    candidates: &[usize],
    hex: &[usize; 8],
    fp: &FacePoint,
    coupling: Option<&[f64]>,
    scratch: &mut (Vec<usize>, Vec<f64>),
    kept: Option<(&mut OctantValues, usize)>,
    mut add: impl FnMut(Entry, f64),
) -> Result<(), IllConditioned> {
    let r = coupling.map_or(1.0, |c| (0..8).map(|b| fp.shape[b] * c[hex[b]]).sum());
    if r < 1.0 {
        for b in 0..8 {
            add(Entry::Corner(b), (1.0 - r) * fp.shape[b]);
        }
    }
    if r > 0.0 {
        let (near, phi) = scratch;
        match kept {
            Some((octant, q)) if octant.faces[q].is_some() => {
                let (near, phi) = octant.face(q);
                for (&k, &f) in near.iter().zip(phi) {
                    add(Entry::Candidate(k as usize), r * f);
                }
                return Ok(());
            }
            kept => {
                let neighbours = neighbours.expect("R > 0 needs RK supports");
                neighbours.values_among(fp.position, scale, candidates, near, phi)?;
                if let Some((octant, q)) = kept {
                    octant.keep(q, near, phi);
                }
            }
        }
        for (&k, &f) in near.iter().zip(phi.iter()) {
            add(Entry::Candidate(k), r * f);
        }
    }
    Ok(())
}

/// The RK values at an octant's face points, kept between the rebuilds of its row. They do
/// not depend on the coupling field, only on the octant's candidates (the kernels and the
/// links), so while an element's corners convert one by one its octants' rows are summed
/// again from them rather than evaluated again: Φ = (1 − R) N + R φ at each face point with
/// the present R.
#[derive(Clone, Debug, Default)]
pub struct OctantValues {
    /// The octant's candidates the values were computed among.
    candidates: Vec<u32>,
    /// Each face point's range in `near` and `phi`, once a rebuild needed its values (R > 0
    /// there).
    faces: [Option<(u32, u32)>; 24],
    /// The positions, among `candidates`, of the nodes whose kernels cover the face points.
    near: Vec<u16>,
    /// φ_J at the face points, in the order of `near`.
    phi: Vec<f64>,
}

impl OctantValues {
    /// Empty values for the candidates `candidates`.
    fn new(candidates: &[usize]) -> OctantValues {
        OctantValues {
            candidates: candidates.iter().map(|&c| c as u32).collect(),
            ..OctantValues::default()
        }
    }

    /// Whether the values were computed among the candidates `candidates`.
    fn among(&self, candidates: &[usize]) -> bool {
        self.candidates
            .iter()
            .map(|&c| c as usize)
            .eq(candidates.iter().copied())
    }

    /// Face point q's values: the positions among the candidates and φ.
    fn face(&self, q: usize) -> (&[u16], &[f64]) {
        let (start, end) = self.faces[q].expect("the face point's values are kept");
        let range = start as usize..end as usize;
        (&self.near[range.clone()], &self.phi[range])
    }

    /// Keeps face point q's values.
    fn keep(&mut self, q: usize, near: &[usize], phi: &[f64]) {
        let start = self.near.len() as u32;
        self.near.extend(near.iter().map(|&k| k as u16));
        self.phi.extend_from_slice(phi);
        self.faces[q] = Some((start, self.near.len() as u32));
    }

    /// Gives back the room the vectors grew beyond their entries.
    fn shrink(&mut self) {
        self.near.shrink_to_fit();
        self.phi.shrink_to_fit();
    }

    /// Memory held (bytes).
    fn bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + self.candidates.capacity() * 4
            + self.near.capacity() * 2
            + self.phi.capacity() * 8
    }
}

/// The kept RK values of a point's octants, one per (element, corner) pair of the point in the
/// order of [`crate::mesh::Mesh::node_elements`]; empty when none is kept.
pub type PointValues = Vec<Option<Box<OctantValues>>>;

/// Memory held by a point's kept values (bytes).
pub fn point_values_bytes(values: &PointValues) -> usize {
    values.capacity() * std::mem::size_of::<Option<Box<OctantValues>>>()
        + values.iter().flatten().map(|v| v.bytes()).sum::<usize>()
}

/// Fills `out` with the RK candidates whose node `keep` accepts for the face points `points` of
/// an octant (one grid query per octant rather than per point); left empty where no face point
/// has R > 0, or without RK supports.
fn octant_candidates(
    neighbours: Option<&Neighbours>,
    points: &[FacePoint],
    hex: &[usize; 8],
    coupling: Option<&[f64]>,
    keep: impl Fn(usize) -> bool,
    out: &mut Vec<usize>,
) {
    out.clear();
    let Some(neighbours) = neighbours else {
        return;
    };
    if coupling.is_some_and(|c| hex.iter().all(|&n| c[n] == 0.0)) {
        return;
    }
    let (lo, hi) =
        crate::mesh::bounding_box(&points.iter().map(|p| p.position).collect::<Vec<_>>());
    neighbours.near_box(lo, hi, |c| keep(neighbours.source(c).0), out);
}

/// Gradient stencils of the coupled functions Φ_J = (1 − R) N_J + R φ_J (the RK functions
/// φ_J without a coupling field) smoothed over the same nodal domains and octant sub-cells as
/// FE points (SCNI-like strain smoothing, Chen et al., IJNME 50 (2001) 435–466):
///
/// g^k_J = (1/Vₖ) ∮_∂Ωₖ Φ_J n dA,   g_IJ = (1/V_I) Σ_{k∈I} Vₖ g^k_J,
///
/// with the octant boundary integrals of [`octant_face_points`]. Because Φ reproduces linear
/// fields and the faces integrate X ⊗ n exactly, the stencils reproduce linear fields; because
/// interior faces cancel, Σ_I V_I g_IJ = ∮_∂Ω Φ_J n dA (the integration constraint that makes
/// the Galerkin patch test pass). `support[J]` is node J's kernel support a_J; `coupling`
/// the nodal R, interpolated in each element by its shape functions. Rows come in the
/// order of [`crate::nodal_integration::NodalIntegration`]: points by index; sub-cells grouped by
/// owner, each owner's adjacent (element, corner) pairs in order. Without symmetry planes (as
/// here) no entry is on a mirror image.
pub fn smoothed_stencils(
    mesh: &crate::mesh::Mesh,
    integration: &crate::nodal_integration::NodalIntegration,
    support: &[Support],
    coupling: Option<&[f64]>,
) -> Result<(StencilRows, StencilRows), IllConditioned> {
    let all: Vec<usize> = (0..mesh.nodes.len()).collect();
    let adjacent = mesh.node_elements();
    let neighbours = (!support.is_empty()).then(|| Neighbours::new(&mesh.nodes, support));
    let per_point = smoothed_rows(
        mesh,
        &adjacent,
        integration,
        support,
        neighbours.as_ref(),
        coupling,
        None,
        &all,
        None,
        None,
    )?;
    let mut point_rows = Vec::with_capacity(mesh.nodes.len());
    let mut subcell_rows = Vec::with_capacity(integration.subcell_volume.len());
    for rows in per_point {
        point_rows.push(rows.point);
        subcell_rows.extend(rows.cells);
    }
    Ok((point_rows, subcell_rows))
}

/// A stencil row on nodes: its `(node, weight)` entries.
pub type Row = Vec<(usize, Vec3)>;

/// A stencil row on mirror images of nodes: its `(node, image, weight)` entries
/// ([`crate::symmetry`]).
pub type ImageRow = Vec<(usize, u8, Vec3)>;

/// Stencil rows on mirror images of nodes, one per row.
pub type ImageRows = Vec<ImageRow>;

/// A point's stencil row and its sub-cell rows, each split into the entries on nodes and those
/// on mirror images of nodes (empty without symmetry planes).
#[derive(Clone, Debug, Default)]
pub struct PointRows {
    /// The point's row on nodes.
    pub point: Row,
    /// The point's row on mirror images.
    pub point_images: ImageRow,
    /// Its sub-cells' rows on nodes.
    pub cells: StencilRows,
    /// Its sub-cells' rows on mirror images.
    pub cell_images: ImageRows,
}

/// A row accumulated by (node, image), in increasing order, split into its node and image
/// entries, each weight divided by `volume`.
fn split_row(row: impl IntoIterator<Item = ((usize, u8), Vec3)>, volume: f64) -> (Row, ImageRow) {
    let mut direct = Vec::new();
    let mut images = Vec::new();
    for ((j, image), g) in row {
        if image == 0 {
            direct.push((j, g / volume));
        } else {
            images.push((j, image, g / volume));
        }
    }
    (direct, images)
}

/// The rows of [`smoothed_stencils`] for the points `points` only. With `links`
/// ([`crate::fracture`]), dead elements leave empty sub-cell rows and RK functions keep only
/// the neighbours linked to the point; `integration` then holds the volumes of the living
/// octants. Without RK supports (`support` empty, `neighbours` none) every R must be 0.
/// `adjacent` is the mesh's [`crate::mesh::Mesh::node_elements`]. `neighbours` is the search
/// over the nodes and their supports; in a symmetric model it holds the mirror images of the
/// nodes whose kernels cross a plane ([`Neighbours::with_images`]). With `unchanged`, the
/// octants (point, element) it names keep their rows in `integration.subcells` (a conversion
/// changes only the octants of the elements whose nodes' R changed). With `kept` (one entry per
/// point of `points`), the RK values at the octants' face points are taken from it where its
/// candidates are still the octant's, and kept in it for the octants of elements with a
/// corner still short of R = 1 ([`OctantValues`]); the rows are the same to the bit.
#[allow(clippy::too_many_arguments)]
pub fn smoothed_rows(
    mesh: &crate::mesh::Mesh,
    adjacent: &[Vec<(usize, usize)>],
    integration: &crate::nodal_integration::NodalIntegration,
    support: &[Support],
    neighbours: Option<&Neighbours>,
    coupling: Option<&[f64]>,
    links: Option<&crate::fracture::FractureState>,
    points: &[usize],
    unchanged: Option<&(dyn Fn(usize, usize) -> bool + Sync)>,
    kept: Option<&mut [PointValues]>,
) -> Result<Vec<PointRows>, IllConditioned> {
    use rayon::prelude::*;
    use std::collections::BTreeMap;
    let keep_values = kept.is_some();
    let mut none = Vec::new();
    let kept = match kept {
        Some(kept) => kept,
        None => {
            none.resize(points.len(), PointValues::new());
            &mut none[..]
        }
    };
    assert_eq!(kept.len(), points.len(), "one kept entry per point");
    points
        .par_iter()
        .zip(kept.par_iter_mut())
        .map(|(&i, values)| {
            let adjacent = &adjacent[i];
            if keep_values {
                values.resize(adjacent.len(), None);
            }
            let mut scratch = (Vec::new(), Vec::new());
            let mut candidates = Vec::new();
            let (mut keys, mut candidate_slots, mut sums) = (Vec::new(), Vec::new(), Vec::new());
            let mut point: BTreeMap<(usize, u8), Vec3> = BTreeMap::new();
            let mut rows = PointRows {
                cells: Vec::with_capacity(adjacent.len()),
                cell_images: Vec::with_capacity(adjacent.len()),
                ..PointRows::default()
            };
            let keep = |j: usize| links.is_none_or(|l| l.linked(i, j));
            let scale = support.get(i).map_or(Vec3::zeros(), |s| s.reach);
            for (slot, &(e, a)) in adjacent.iter().enumerate() {
                let k = integration.subcell_offsets[i] + slot;
                if links.is_some_and(|l| !l.alive[e]) {
                    if keep_values {
                        values[slot] = None;
                    }
                    rows.cells.push(Vec::new());
                    rows.cell_images.push(Vec::new());
                    continue;
                }
                let vk = integration.subcell_volume[k];
                if unchanged.is_some_and(|u| u(i, e)) {
                    let current = &integration.subcells;
                    let row: Vec<(usize, Vec3)> = current.row(k).collect();
                    for &(j, g) in &row {
                        *point.entry((j, 0)).or_insert_with(Vec3::zeros) += g * vk;
                    }
                    let images = integration
                        .subcell_images
                        .as_ref()
                        .map_or_else(Vec::new, |s| s.row(k));
                    for &(j, image, g) in &images {
                        *point.entry((j, image)).or_insert_with(Vec3::zeros) += g * vk;
                    }
                    rows.cells.push(row);
                    rows.cell_images.push(images);
                    continue;
                }
                let hex = &mesh.hexes[e];
                let face_points = octant_face_points(&hex.map(|n| mesh.nodes[n]), a);
                octant_candidates(
                    neighbours,
                    &face_points,
                    hex,
                    coupling,
                    keep,
                    &mut candidates,
                );
                // The octant's row is accumulated by (node, image) in slots: the element's
                // nodes and the candidates' sources, sorted, each once.
                let source = |c: usize| {
                    neighbours
                        .expect("candidates come from the RK supports")
                        .source(c)
                };
                keys.clear();
                keys.extend(hex.iter().map(|&j| (j, 0)));
                keys.extend(candidates.iter().map(|&c| source(c)));
                keys.sort_unstable();
                keys.dedup();
                let slot_of = |key: (usize, u8)| {
                    keys.binary_search(&key)
                        .expect("every entry's key is among the slots")
                };
                let corner_slots: [usize; 8] = std::array::from_fn(|b| slot_of((hex[b], 0)));
                candidate_slots.clear();
                candidate_slots.extend(candidates.iter().map(|&c| slot_of(source(c))));
                sums.clear();
                sums.resize(keys.len(), None);
                // Values are kept while the element has a corner short of R = 1, whose
                // conversion would change the octant's row again; the last rebuild still
                // uses them.
                let converting = coupling.is_some_and(|c| hex.iter().any(|&n| c[n] < 1.0));
                let mut octant = match values.get_mut(slot) {
                    Some(kept) => {
                        if kept.as_ref().is_some_and(|v| !v.among(&candidates)) {
                            *kept = None;
                        }
                        // (A face point's values name their candidates in 16 bits.)
                        let fits = !candidates.is_empty() && candidates.len() <= 1 << 16;
                        if kept.is_none() && converting && fits {
                            *kept = Some(Box::new(OctantValues::new(&candidates)));
                        }
                        kept.as_deref_mut()
                    }
                    _ => None,
                };
                for (q, fp) in face_points.iter().enumerate() {
                    let found = coupled_values(
                        neighbours,
                        scale,
                        &candidates,
                        hex,
                        fp,
                        coupling,
                        &mut scratch,
                        octant.as_deref_mut().map(|o| (o, q)),
                        |entry, f| {
                            if f != 0.0 {
                                let s = match entry {
                                    Entry::Corner(b) => corner_slots[b],
                                    Entry::Candidate(k) => candidate_slots[k],
                                };
                                *sums[s].get_or_insert_with(Vec3::zeros) += fp.normal_area * f;
                            }
                        },
                    );
                    match found {
                        // A failed point left with too few linked neighbours for a linear
                        // basis: empty rows, so that it measures F = 0 and becomes free
                        // debris in the force evaluation (crate::solver).
                        Err(_) if links.is_some_and(|l| l.failed[i]) => {
                            return Ok(PointRows {
                                cells: vec![Vec::new(); adjacent.len()],
                                cell_images: vec![Vec::new(); adjacent.len()],
                                ..PointRows::default()
                            });
                        }
                        other => other?,
                    }
                }
                if keep_values {
                    if converting {
                        if let Some(kept) = values[slot].as_mut() {
                            kept.shrink();
                        }
                    } else {
                        values[slot] = None;
                    }
                }
                let cell = keys
                    .iter()
                    .zip(&sums)
                    .filter_map(|(&key, g)| g.map(|g| (key, g)));
                for (key, g) in cell.clone() {
                    *point.entry(key).or_insert_with(Vec3::zeros) += g;
                }
                let (direct, images) = split_row(cell, vk);
                rows.cells.push(direct);
                rows.cell_images.push(images);
            }
            let vi = integration.volume[i];
            if vi != 0.0 {
                (rows.point, rows.point_images) = split_row(point, vi);
            }
            if values.iter().all(Option::is_none) {
                *values = PointValues::new();
            }
            Ok(rows)
        })
        .collect()
}

/// The nodal values of the coupled shape functions, Λ_IJ = Φ_J(X_I) = (1 − R_I) δ_IJ +
/// R_I φ_J(X_I) (R ≡ 1 without a coupling field), one row per node: the map u = Λ d from
/// coefficients d to nodal values u. Entries with Φ = 0 are left out; a node with R = 0 has
/// the identity row.
pub fn nodal_values(
    nodes: &[Vec3],
    support: &[Support],
    coupling: Option<&[f64]>,
) -> Result<Vec<Vec<(usize, f64)>>, IllConditioned> {
    let all: Vec<usize> = (0..nodes.len()).collect();
    let neighbours = Neighbours::new(nodes, support);
    let rows = nodal_value_rows(nodes, support, &neighbours, coupling, None, &all)?;
    Ok(rows.into_iter().map(|r| r.nodes).collect())
}

/// A row of Λ: its entries on nodes and, in a symmetric model, on mirror images of nodes
/// ([`crate::symmetry`]; empty without symmetry planes).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MapRow {
    /// (J, Λ_IJ).
    pub nodes: Vec<(usize, f64)>,
    /// (J, image, Λ_IJ') for the images J' of nodes J.
    pub images: Vec<(usize, u8, f64)>,
}

/// The rows of [`nodal_values`] for the nodes `which` only; `neighbours` is the search over
/// the nodes and their supports, with the mirror images of nodes across the symmetry planes
/// in a symmetric model ([`Neighbours::with_images`]). With `links` ([`crate::fracture`]) a
/// node's RK functions keep only its linked neighbours (an image, as its node); a node left
/// with too few of them for a linear basis (eroded, or failed among failed ones) gets the
/// identity row: it moves with its own coefficient.
pub fn nodal_value_rows(
    nodes: &[Vec3],
    support: &[Support],
    neighbours: &Neighbours,
    coupling: Option<&[f64]>,
    links: Option<&crate::fracture::FractureState>,
    which: &[usize],
) -> Result<Vec<MapRow>, IllConditioned> {
    use rayon::prelude::*;
    let identity = |i: usize| MapRow {
        nodes: vec![(i, 1.0)],
        images: Vec::new(),
    };
    which
        .par_iter()
        .map(|&i| {
            let x = nodes[i];
            let r = coupling.map_or(1.0, |c| c[i]);
            if r == 0.0 {
                return Ok(identity(i));
            }
            let (mut near, mut phi) = (Vec::new(), Vec::new());
            let keep = |c: usize| links.is_none_or(|l| l.linked(i, neighbours.source(c).0));
            let found = neighbours.shape_values(x, support[i].reach, keep, &mut near, &mut phi);
            match found {
                Err(_) if links.is_some() => return Ok(identity(i)),
                other => other?,
            }
            let mut row = MapRow::default();
            for (&c, &f) in near.iter().zip(&phi) {
                if f == 0.0 {
                    continue;
                }
                match neighbours.source(c) {
                    (j, 0) => row.nodes.push((j, r * f)),
                    (j, image) => row.images.push((j, image, r * f)),
                }
            }
            if r < 1.0 {
                match row.nodes.iter_mut().find(|(j, _)| *j == i) {
                    Some(entry) => entry.1 += 1.0 - r,
                    None => {
                        row.nodes.push((i, 1.0 - r));
                        row.nodes.sort_by_key(|e| e.0);
                    }
                }
            }
            Ok(row)
        })
        .collect()
}

/// ∮_∂Ω Φ_J n dA for every node J (the coupled functions of [`smoothed_stencils`]; the RK
/// ones without a coupling field), with the face points of [`octant_face_points`] on the
/// octant faces that lie on the body's boundary: what the Galerkin patch test compares the
/// internal force with (f_J = P ∮ Φ_J n dA for a uniform first Piola–Kirchhoff stress P).
pub fn boundary_integrals(
    mesh: &crate::mesh::Mesh,
    support: &[Support],
    coupling: Option<&[f64]>,
) -> Result<Vec<Vec3>, IllConditioned> {
    let boundary_faces: std::collections::HashSet<[usize; 4]> = mesh
        .boundary_faces()
        .into_iter()
        .map(|mut f| {
            f.sort_unstable();
            f
        })
        .collect();
    let neighbours = Neighbours::new(&mesh.nodes, support);
    let mut scratch = (Vec::new(), Vec::new());
    let mut candidates = Vec::new();
    let mut boundary = vec![Vec3::zeros(); mesh.nodes.len()];
    for hex in &mesh.hexes {
        let x = hex.map(|i| mesh.nodes[i]);
        for corner in 0..8 {
            let c = crate::mesh::HEX_CORNERS[corner];
            let points = octant_face_points(&x, corner);
            octant_candidates(
                Some(&neighbours),
                &points,
                hex,
                coupling,
                |_| true,
                &mut candidates,
            );
            for axis in 0..3 {
                // Only the octant face at the corner's ±1 can lie on an element face; it is
                // on the body's boundary if that element face is.
                let Some(face) = crate::mesh::HEX_FACES.iter().find(|f| {
                    f.iter()
                        .all(|&b| crate::mesh::HEX_CORNERS[b][axis] == c[axis])
                }) else {
                    continue;
                };
                let mut key = face.map(|b| hex[b]);
                key.sort_unstable();
                if !boundary_faces.contains(&key) {
                    continue;
                }
                for fp in &points[(2 * axis + 1) * 4..(2 * axis + 2) * 4] {
                    coupled_values(
                        Some(&neighbours),
                        support[hex[corner]].reach,
                        &candidates,
                        hex,
                        fp,
                        coupling,
                        &mut scratch,
                        None,
                        |entry, f| {
                            let j = match entry {
                                Entry::Corner(b) => hex[b],
                                Entry::Candidate(k) => neighbours.source(candidates[k]).0,
                            };
                            boundary[j] += fp.normal_area * f
                        },
                    )?;
                }
            }
        }
    }
    Ok(boundary)
}
