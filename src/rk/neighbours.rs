//! The deterministic neighbour search of RK points: a uniform cell grid over the nodes (and
//! their mirror images at symmetry planes), and the kernels that cover a point.

use std::borrow::Cow;

use super::{evaluate, IllConditioned, Support};
use crate::symmetry::Symmetry;
use crate::Vec3;

/// A uniform grid of box cells over a point set for neighbour queries. Cells hold point
/// indices in increasing order and queries return them sorted, so the same query gives the
/// same neighbours in the same order on every run. (A k-d tree crate would serve too; supports
/// here are all about the same size, for which a uniform grid is the simpler and faster
/// structure, and it is built in one counting pass.)
#[derive(Clone, Debug)]
pub struct CellGrid {
    origin: Vec3,
    cell: Vec3,
    dims: [usize; 3],
    /// Cell c holds `points[starts[c]..starts[c + 1]]`.
    starts: Vec<usize>,
    points: Vec<u32>,
}

impl CellGrid {
    /// A grid of box cells of edges `cell` over `positions`.
    pub fn new(positions: &[Vec3], cell: Vec3) -> CellGrid {
        let (lo, hi) = crate::mesh::bounding_box(positions);
        let dims = [0, 1, 2].map(|a| (((hi[a] - lo[a]) / cell[a]).floor() as usize + 1).max(1));
        let index = |x: &Vec3| {
            let c = [0, 1, 2].map(|a| (((x[a] - lo[a]) / cell[a]) as usize).min(dims[a] - 1));
            c[0] + dims[0] * (c[1] + dims[1] * c[2])
        };
        let count = dims[0] * dims[1] * dims[2];
        let mut starts = vec![0usize; count + 1];
        for x in positions {
            starts[index(x) + 1] += 1;
        }
        for c in 0..count {
            starts[c + 1] += starts[c];
        }
        let mut fill = starts.clone();
        let mut points = vec![0u32; positions.len()];
        for (i, x) in positions.iter().enumerate() {
            let c = index(x);
            points[fill[c]] = i as u32;
            fill[c] += 1;
        }
        CellGrid {
            origin: lo,
            cell,
            dims,
            starts,
            points,
        }
    }

    /// Fills `out` with every point p for which `keep(p)` holds among those within the box
    /// |X_p − x| < `half` (per axis), in increasing order.
    pub fn within(
        &self,
        positions: &[Vec3],
        x: Vec3,
        half: Vec3,
        keep: impl Fn(usize) -> bool,
        out: &mut Vec<usize>,
    ) {
        out.clear();
        let range = |a: usize| {
            let lo = ((x[a] - half[a] - self.origin[a]) / self.cell[a]).floor() as isize;
            let hi = ((x[a] + half[a] - self.origin[a]) / self.cell[a]).floor() as isize;
            lo.max(0)..=hi.min(self.dims[a] as isize - 1)
        };
        for k in range(2) {
            for j in range(1) {
                for i in range(0) {
                    let c = i as usize + self.dims[0] * (j as usize + self.dims[1] * k as usize);
                    for &p in &self.points[self.starts[c]..self.starts[c + 1]] {
                        let d = positions[p as usize] - x;
                        if (0..3).all(|a| d[a].abs() < half[a]) && keep(p as usize) {
                            out.push(p as usize);
                        }
                    }
                }
            }
        }
        out.sort_unstable();
    }
}

/// The kernel neighbours of every point of `positions` whose supports are `support`:
/// a grid with cells as large as the largest support, and the query "every J with
/// φ_aJ(x − X_J) > 0". In a symmetric model the candidates also hold the mirror images of the
/// nodes whose kernels cross a symmetry plane ([`crate::symmetry`]): candidate indices past the
/// node count are such images, and [`Neighbours::source`] names the node and the image.
pub struct Neighbours<'a> {
    positions: Cow<'a, [Vec3]>,
    support: Cow<'a, [Support]>,
    /// The node and the image (planes crossed) of every candidate past the nodes.
    images: Vec<(u32, u8)>,
    /// The number of nodes (the candidates before the images).
    nodes: usize,
    reach: Vec3,
    grid: CellGrid,
}

impl<'a> Neighbours<'a> {
    /// The search structure for nodes at `positions` with supports `support`.
    pub fn new(positions: &'a [Vec3], support: &'a [Support]) -> Neighbours<'a> {
        Neighbours::with_images(positions, support, &Symmetry::default())
    }

    /// The search structure of nodes and, across the planes of `symmetry`, their images.
    pub fn with_images(
        positions: &'a [Vec3],
        support: &'a [Support],
        symmetry: &Symmetry,
    ) -> Neighbours<'a> {
        let nodes = positions.len();
        let mut images = Vec::new();
        if !symmetry.is_empty() {
            for (j, (x, a)) in positions.iter().zip(support).enumerate() {
                let on = symmetry.planes_of(j);
                images.extend(
                    symmetry
                        .images(*x, a.reach, on)
                        .map(|image| (j as u32, image)),
                );
            }
        }
        let (positions, support): (Cow<'a, [Vec3]>, Cow<'a, [Support]>) = if images.is_empty() {
            (Cow::Borrowed(positions), Cow::Borrowed(support))
        } else {
            let mut all_positions = positions.to_vec();
            let mut all_support = support.to_vec();
            for &(j, image) in &images {
                all_positions.push(symmetry.point(image, positions[j as usize]));
                all_support.push(support[j as usize].mirrored(image));
            }
            (Cow::Owned(all_positions), Cow::Owned(all_support))
        };
        let reach = support.iter().fold(Vec3::zeros(), |r, a| r.sup(&a.reach));
        let grid = CellGrid::new(&positions, reach);
        Neighbours {
            positions,
            support,
            images,
            nodes,
            reach,
            grid,
        }
    }

    /// The node a candidate stands for and the image it is of it (0: the node itself).
    pub fn source(&self, candidate: usize) -> (usize, u8) {
        match candidate.checked_sub(self.nodes) {
            None => (candidate, 0),
            Some(k) => {
                let (j, image) = self.images[k];
                (j as usize, image)
            }
        }
    }

    /// The position and the support of a candidate (a node, or a mirror image of one).
    pub fn candidate(&self, candidate: usize) -> (Vec3, &Support) {
        (self.positions[candidate], &self.support[candidate])
    }

    /// Fills `out` with the nodes J whose support covers `x`, in increasing order.
    pub fn covering(&self, x: Vec3, out: &mut Vec<usize>) {
        self.grid
            .within(&self.positions, x, self.reach, |j| self.covers(j, x), out);
    }

    /// Whether node J's support covers `x`: its bounding box first (three comparisons, and
    /// most candidates lie outside it), then the ellipsoid.
    fn covers(&self, j: usize, x: Vec3) -> bool {
        let y = x - self.positions[j];
        let reach = &self.support[j].reach;
        (0..3).all(|a| y[a].abs() < reach[a]) && self.support[j].z(y) < 1.0
    }

    /// Fills `out` with the nodes J that `keep` accepts whose support may cover a point of
    /// the box of corners `lo`, `hi` (their support's bounding box meets it), in increasing
    /// order: the candidates of every point in the box.
    pub fn near_box(&self, lo: Vec3, hi: Vec3, keep: impl Fn(usize) -> bool, out: &mut Vec<usize>) {
        let (centre, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
        let (positions, support) = (&self.positions[..], &self.support[..]);
        self.grid.within(
            positions,
            centre,
            half + self.reach,
            |j| {
                let y = centre - positions[j];
                (0..3).all(|a| y[a].abs() < half[a] + support[j].reach[a]) && keep(j)
            },
            out,
        );
    }

    /// The shape function values at `x` (basis scale `scale`) of the nodes among `candidates`
    /// (sorted; from [`Neighbours::near_box`]) whose support covers it: fills `near` with the
    /// positions of those nodes in `candidates` and `phi` with their values.
    pub fn values_among(
        &self,
        x: Vec3,
        scale: Vec3,
        candidates: &[usize],
        near: &mut Vec<usize>,
        phi: &mut Vec<f64>,
    ) -> Result<(), IllConditioned> {
        near.clear();
        near.extend((0..candidates.len()).filter(|&k| self.covers(candidates[k], x)));
        let candidate = |k: usize| {
            let c = candidates[near[k]];
            (self.positions[c], &self.support[c])
        };
        evaluate(x, scale, near.len(), candidate, phi, None)
    }

    /// The shape functions at `x` (basis scale `scale`) of the nodes covering it that `keep`
    /// accepts: fills `near` with the nodes and `phi`, `grad` with their values and gradients.
    pub fn shape_functions(
        &self,
        x: Vec3,
        scale: Vec3,
        keep: impl Fn(usize) -> bool,
        near: &mut Vec<usize>,
        phi: &mut Vec<f64>,
        grad: &mut Vec<Vec3>,
    ) -> Result<(), IllConditioned> {
        self.evaluate(x, scale, keep, near, phi, Some(grad))
    }

    /// The values of [`Neighbours::shape_functions`] without the gradients.
    pub fn shape_values(
        &self,
        x: Vec3,
        scale: Vec3,
        keep: impl Fn(usize) -> bool,
        near: &mut Vec<usize>,
        phi: &mut Vec<f64>,
    ) -> Result<(), IllConditioned> {
        self.evaluate(x, scale, keep, near, phi, None)
    }

    fn evaluate(
        &self,
        x: Vec3,
        scale: Vec3,
        keep: impl Fn(usize) -> bool,
        near: &mut Vec<usize>,
        phi: &mut Vec<f64>,
        grad: Option<&mut Vec<Vec3>>,
    ) -> Result<(), IllConditioned> {
        self.covering(x, near);
        near.retain(|&j| keep(j));
        let candidate = |k: usize| (self.positions[near[k]], &self.support[near[k]]);
        evaluate(x, scale, near.len(), candidate, phi, grad)
    }
}
