//! Failure, erosion, broken links and fragments (`docs/method.md#fracture`).
//!
//! # Failure and erosion
//!
//! A point *fails* when its failure condition holds: a state variable of its material at or
//! past a threshold (`[fracture] failure`, e.g. effective plastic strain ≥ 0.5). From then on
//! its stress keeps only its compressive pressure, σ → −max(p, 0) 1, p = −tr σ / 3: no
//! deviatoric stress and no tension; its sub-cell stabilization stresses likewise.
//!
//! A point that is not fully converted (R < 1) *erodes* at a critical effective plastic strain
//! (`[fracture] erosion_plastic_strain`): it loses every link and becomes free debris, with no
//! stress and no force (pressure loads skip the faces it is on), and its mass and momentum
//! kept. This is the erosion of Wu et al. (2013; `docs/method.md#references`) for FE points
//! whose elements are too distorted to go on; a fully converted point never erodes, since it
//! carries its large deformation as a particle, so an `rk` run has no erosion at all. (LS-DYNA
//! deletes an eroded element with its mass; here no mass leaves the model.) A point whose last
//! living element dies is *freed*: free debris in the same way, since it has no domain left to
//! carry stress in, and as an RK point it would otherwise still tie the pieces around it
//! together through their kernels. A point with R > 0 that has failed and whose deformation
//! inverts (or whose links leave it too few neighbours for a linear basis, which makes its
//! rows empty and its F zero) is freed the same way, during the force evaluation
//! ([`BreakKind::Inverted`]); one that has not failed stays a numerical failure.
//!
//! # Crack tracking
//!
//! A failed point is a hole in the mesh one node spacing across, and the stress concentrates
//! at the corners of such holes, so a crack of failed points on a square grid runs along the
//! grid's diagonals and lines whatever the stress says (`docs/decisions.md#crack-tracking`).
//! With `tracking`, a crack goes where its stress sends it: a point whose failure condition
//! holds fails only if it lies on the path of the crack around it, or if there is no crack
//! near. The crack around a point is every failed point within `radius` node spacings of it
//! (reference positions); its plane passes through their centroid, normal to their mean crack
//! normal (the leading eigenvector of Σ n nᵀ, so n and −n count alike), and the point is on its
//! path when it lies within `half_width` spacings of that plane (a distance at either limit to
//! within a relative 1e-9 counts as within it, so that a tie on a regular grid is not decided
//! by round-off). A failed point's crack normal
//! is the direction of its largest principal stress as it fails (taken in the reference
//! configuration, as befits the small strains of brittle cracking), so the crack runs across
//! the largest principal stress at its tip (the maximum-hoop-stress rule of Erdogan and Sih, J.
//! Basic Eng. 85 (1963) 519–527). This is the crack tracking of smeared-crack models (Cervera
//! and Chiumenti, Comput. Methods Appl. Mech. Engrg. 196 (2006) 304–320) carried over to failed
//! points; it is for tensile cracks, so its failure variable is the largest principal stress.
//! A point's node spacing is its characteristic length (the mean V/A_max of its elements, the
//! time step's), and the radius is a distance in space: where an element is several spacings
//! thick, as through the Kalthoff–Winkler plate, each layer of points tracks its own crack.
//! Points are tested against the cracks of the step before, so the order they are tested in
//! does not matter. A point held back keeps its stress, whatever its tension, and is tested
//! again at every step on its state then.
//!
//! # Links
//!
//! Two points are linked when they share a living element (FE adjacency) or when the RK kernel
//! of one covers the other or its nodal domain. A link breaks, for good, when both ends have
//! failed, when either end has eroded, or when its length has grown past `link_stretch` times
//! its reference length. A link between RK points also breaks when the straight line between
//! its ends (in the reference configuration, where the kernels live) passes through a failed
//! or eroded point: within 0.75/c of it in that point's support metric, 0.75 node spacings.
//! This is the visibility criterion (Belytschko, Krongauz, Fleming, Organ & Liu, J. Comput.
//! Appl. Math. 74 (1996) 111–126) with the failed points as the opaque crack: a kernel
//! spans 1.5 node spacings and would otherwise bridge a crack one point thick, so that the
//! body never separates (`docs/decisions.md#visibility`). 0.75 spacings is past the 0.71 of the
//! farthest a line through a square grid of failed points can stay from all of them, and short
//! of the 1 spacing of a line beside the crack.
//!
//! An element lives while every pair of its nodes is linked. A dead element leaves the nodal
//! domains of its nodes: their volumes lose its octants, their masses stay. The RK functions of
//! a point drop the neighbours it is no longer linked to (at its octant faces and in its row
//! of Λ). The stencils of every point whose links changed are rebuilt, so a broken link
//! carries no force. A point with no living element and no RK link left is free: no stencil,
//! no stress, no limit on the time step.
//!
//! Since every rebuilt stencil keeps Σ_J g_IJ = 0 (a partition of unity at every face point)
//! and Λ keeps unit row sums, the internal forces still sum to zero: breaking links conserves
//! momentum.
//!
//! # Fragments
//!
//! The connected components of the link graph, by union–find: every point is joined with
//! the nodes its stencil uses and the nodes of its row of Λ, which after the rebuilds are
//! exactly the nodes it is still linked to. A
//! fragment's id is its smallest point index, so a piece keeps its id (and its colour in the
//! recording) while smaller pieces break off it. Per fragment: mass, centroid, velocity
//! (momentum over mass), kinetic energy and point count.

use std::collections::BTreeSet;

use crate::coupling::Trigger;
use crate::{Mat3, Vec3};

/// When points fail, erode and break apart (a model without any of them has no fracture).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Criteria {
    /// A point fails when this variable reaches the threshold.
    pub failure: Option<Trigger>,
    /// A point not fully converted (R < 1) erodes at this effective plastic strain.
    pub erosion_plastic_strain: Option<f64>,
    /// A link breaks when its length exceeds this multiple of its reference length.
    pub link_stretch: Option<f64>,
    /// Failure only on the path of the cracks already there ([`Tracking`]).
    pub tracking: Option<Tracking>,
    /// Free debris may not approach other points closer than their radii
    /// ([`crate::debris`]).
    pub debris_contact: bool,
}

/// Where a point may fail: on the path of the crack around it (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tracking {
    /// The crack around a point: the failed points within this many node spacings of it.
    pub radius: f64,
    /// A point is on the crack's path within this many node spacings of its plane.
    pub half_width: f64,
}

impl Tracking {
    /// Whether a point at `x` (reference position) with node spacing `spacing` may fail, given
    /// every failed point's reference position and crack normal (unit): when no failed point
    /// lies within the radius, or when it lies within the half width of their plane.
    pub fn on_path(
        &self,
        x: Vec3,
        spacing: f64,
        cracks: impl Iterator<Item = (Vec3, Vec3)>,
    ) -> bool {
        let radius = self.radius * spacing * (1.0 + TIE);
        let mut count = 0;
        let mut centroid = Vec3::zeros();
        let mut normals = Mat3::zeros();
        for (p, n) in cracks.filter(|(p, _)| (p - x).norm() <= radius) {
            count += 1;
            centroid += p;
            normals += n * n.transpose();
        }
        if count == 0 {
            return true;
        }
        centroid /= count as f64;
        let normal = largest_direction(&normals);
        normal.dot(&(x - centroid)).abs() <= self.half_width * spacing * (1.0 + TIE)
    }
}

/// How far past a limit a distance may lie, relative to the limit, and still count as within
/// it. On a regular grid some failed points lie exactly the tracking radius from a point (three
/// spacings along a grid line), and a point's spacing is a mean V/A_max that carries round-off
/// of its own, which differs with the node numbering and the mesh's orientation; so without it
/// such a point would be in the crack around another in one orientation and out of it in
/// another (the Kalthoff–Winkler plate turned about its diagonal failed 158 points against 212).
const TIE: f64 = 1e-9;

/// The crack normal of a point failing under `sigma`: the direction of its largest principal
/// stress.
pub fn crack_normal(sigma: &Mat3) -> Vec3 {
    largest_direction(sigma)
}

/// The unit eigenvector of the largest eigenvalue of a symmetric matrix.
fn largest_direction(m: &Mat3) -> Vec3 {
    let eigen = m.symmetric_eigen();
    let k = eigen.eigenvalues.imax();
    eigen.eigenvectors.column(k).into_owned()
}

/// The state of the links: failed and eroded points, living elements, links cut by stretch.
#[derive(Clone, Debug, PartialEq)]
pub struct FractureState {
    /// Points that have failed.
    pub failed: Vec<bool>,
    /// Points that are free debris: eroded, or left without a living element.
    pub eroded: Vec<bool>,
    /// Elements that still live.
    pub alive: Vec<bool>,
    /// Links cut by stretching or by the visibility criterion, as (smaller, larger) point
    /// index.
    cut: BTreeSet<(u32, u32)>,
    /// Every failure and erosion so far, in order.
    pub events: Vec<Break>,
    /// With crack tracking, every failed point and its crack normal, in order of failure.
    pub cracks: Vec<(usize, Vec3)>,
    /// Points that became free debris during a force evaluation (failed points whose
    /// deformation inverted), whose links the next evolution cuts.
    pub pending: Vec<usize>,
}

/// A point that failed, eroded or was freed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Break {
    /// Simulated time (s).
    pub time: f64,
    /// The point.
    pub point: usize,
    /// What happened to it.
    pub kind: BreakKind,
}

/// What happened to a point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BreakKind {
    /// Its failure condition was reached.
    Failed,
    /// It reached the erosion strain: free debris.
    Eroded,
    /// Its last living element died: free debris.
    Freed,
    /// It had failed and its deformation inverted: free debris.
    Inverted,
}

impl std::fmt::Display for BreakKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            BreakKind::Failed => "fails",
            BreakKind::Eroded => "erodes (free debris)",
            BreakKind::Freed => "is freed (its last element died)",
            BreakKind::Inverted => "is freed (it had failed and its deformation inverted)",
        })
    }
}

impl FractureState {
    /// Every point intact, every element alive.
    pub fn new(points: usize, elements: usize) -> FractureState {
        FractureState {
            failed: vec![false; points],
            eroded: vec![false; points],
            alive: vec![true; elements],
            cut: BTreeSet::new(),
            events: Vec::new(),
            cracks: Vec::new(),
            pending: Vec::new(),
        }
    }

    /// Whether points i and j are still linked (a point always is to itself unless eroded).
    pub fn linked(&self, i: usize, j: usize) -> bool {
        if self.eroded[i] || self.eroded[j] {
            return false;
        }
        i == j || !(self.failed[i] && self.failed[j] || self.cut.contains(&pair(i, j)))
    }

    /// Cuts the link between i and j; returns whether it was not cut before.
    pub fn cut(&mut self, i: usize, j: usize) -> bool {
        self.cut.insert(pair(i, j))
    }

    /// Whether every pair of the element's nodes is linked.
    pub fn element_holds(&self, hex: &[usize; 8]) -> bool {
        (0..8).all(|a| (a + 1..8).all(|b| self.linked(hex[a], hex[b])))
    }

    /// Number of links cut by stretching or by the visibility criterion.
    pub fn cut_count(&self) -> usize {
        self.cut.len()
    }

    /// The links cut by stretching or by the visibility criterion, as (smaller, larger) point
    /// index, in increasing order.
    pub fn cut_links(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.cut.iter().map(|&(a, b)| (a as usize, b as usize))
    }
}

fn pair(i: usize, j: usize) -> (u32, u32) {
    let (a, b) = if i < j { (i, j) } else { (j, i) };
    (a as u32, b as u32)
}

/// The stress a failed point keeps: its pressure where it compresses, nothing else,
/// −max(p, 0) 1 with p = −tr σ / 3.
pub fn failed_stress(sigma: &Mat3) -> Mat3 {
    let p = -sigma.trace() / 3.0;
    Mat3::identity() * -p.max(0.0)
}

/// Whether the segment from `a` to `b` passes within `limit` of `centre` in the metric of
/// `support` (z of [`crate::rk::Support::z`]).
pub fn passes_through(
    a: Vec3,
    b: Vec3,
    centre: Vec3,
    support: &crate::rk::Support,
    limit: f64,
) -> bool {
    // The closest point of the segment in the metric A: minimize (a + t d − c)ᵀ A (a + t d − c).
    let d = b - a;
    let m = support.metric;
    let dd = d.dot(&(m * d));
    let t = if dd > 0.0 {
        ((centre - a).dot(&(m * d)) / dd).clamp(0.0, 1.0)
    } else {
        0.0
    };
    support.z(a + t * d - centre) < limit
}

/// Whether the link between two points has stretched past `limit` times its reference length.
pub fn overstretched(reference: (Vec3, Vec3), current: (Vec3, Vec3), limit: f64) -> bool {
    (current.1 - current.0).norm() > limit * (reference.1 - reference.0).norm()
}

/// A fragment: a connected piece of the body, or one free point of debris.
#[derive(Clone, Debug, PartialEq)]
pub struct Fragment {
    /// Its id: its smallest point index.
    pub id: usize,
    /// Number of points.
    pub points: usize,
    /// Mass (kg).
    pub mass: f64,
    /// Centroid of the mass (m).
    pub centroid: Vec3,
    /// Velocity of the centroid: momentum over mass (m/s).
    pub velocity: Vec3,
    /// Kinetic energy ½ Σ m v² of its points (J).
    pub kinetic_energy: f64,
}

/// The fragments of a body and the fragment of every point.
#[derive(Clone, Debug, PartialEq)]
pub struct Fragments {
    /// The id of the fragment of each point.
    pub of_point: Vec<usize>,
    /// The fragments, by id.
    pub list: Vec<Fragment>,
}

/// The fragments of the graph on `n` points with the edges `links`, with the points' masses,
/// positions and velocities.
pub fn fragments(
    n: usize,
    links: impl Iterator<Item = (usize, usize)>,
    mass: &[f64],
    x: &[Vec3],
    v: &[Vec3],
) -> Fragments {
    let mut sets = UnionFind::new(n);
    for (i, j) in links {
        sets.join(i, j);
    }
    let of_point: Vec<usize> = (0..n).map(|i| sets.root(i)).collect();
    let mut slot = vec![usize::MAX; n];
    let mut list: Vec<Fragment> = Vec::new();
    for i in 0..n {
        let root = of_point[i];
        if slot[root] == usize::MAX {
            slot[root] = list.len();
            list.push(Fragment {
                id: root,
                points: 0,
                mass: 0.0,
                centroid: Vec3::zeros(),
                velocity: Vec3::zeros(),
                kinetic_energy: 0.0,
            });
        }
        let f = &mut list[slot[root]];
        f.points += 1;
        f.mass += mass[i];
        f.centroid += mass[i] * x[i];
        f.velocity += mass[i] * v[i];
        f.kinetic_energy += 0.5 * mass[i] * v[i].norm_squared();
    }
    for f in &mut list {
        f.centroid /= f.mass;
        f.velocity /= f.mass;
    }
    Fragments { of_point, list }
}

/// Disjoint sets whose representative is the smallest member.
struct UnionFind {
    parent: Vec<usize>,
}

impl UnionFind {
    fn new(n: usize) -> UnionFind {
        UnionFind {
            parent: (0..n).collect(),
        }
    }

    fn root(&mut self, mut i: usize) -> usize {
        while self.parent[i] != i {
            self.parent[i] = self.parent[self.parent[i]];
            i = self.parent[i];
        }
        i
    }

    fn join(&mut self, i: usize, j: usize) {
        let (a, b) = (self.root(i), self.root(j));
        if a != b {
            let (low, high) = if a < b { (a, b) } else { (b, a) };
            self.parent[high] = low;
        }
    }
}

/// The fragment table as CSV: one row per fragment, heaviest first.
pub fn csv(fragments: &Fragments) -> String {
    let mut rows: Vec<&Fragment> = fragments.list.iter().collect();
    sort_heaviest_first(&mut rows);
    let mut out = format!("{CSV_HEADER}\n");
    for f in rows {
        out.push_str(&csv_row(f));
        out.push('\n');
    }
    out
}

/// The columns of a fragment table ([`csv`], [`csv_row`]).
pub const CSV_HEADER: &str = "fragment,points,mass_kg,centroid_x_m,centroid_y_m,centroid_z_m,\
     velocity_x_m_s,velocity_y_m_s,velocity_z_m_s,kinetic_energy_j";

/// One fragment as a row of [`CSV_HEADER`]'s columns (no line end).
pub fn csv_row(f: &Fragment) -> String {
    format!(
        "{},{},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e}",
        f.id,
        f.points,
        f.mass,
        f.centroid.x,
        f.centroid.y,
        f.centroid.z,
        f.velocity.x,
        f.velocity.y,
        f.velocity.z,
        f.kinetic_energy
    )
}

/// The order of a fragment table's rows: heaviest first, then by id.
pub fn sort_heaviest_first(rows: &mut [&Fragment]) {
    rows.sort_by(|a, b| b.mass.total_cmp(&a.mass).then(a.id.cmp(&b.id)));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Mesh;

    /// Crack tracking on a crack of three failed points along 60° from the origin, 1 mm apart,
    /// with normals across it (one of them reversed): a point 1 mm on along the crack is on
    /// its path, and so is one 0.4 mm off it; one 0.6 mm off it is not (half width 0.5 mm),
    /// nor is one 0.6 mm off the crack beside its last point, on the other side, nor one 2 mm
    /// from the crack's start along −x, 1.7 mm off its line; a point 4 mm away (radius 3 mm)
    /// has no crack near and may fail anywhere.
    #[test]
    fn tracking_keeps_failure_on_the_crack_path() {
        let tracking = Tracking {
            radius: 3.0,
            half_width: 0.5,
        };
        let (s, c) = 60f64.to_radians().sin_cos();
        let along = Vec3::new(c, s, 0.0) * 1e-3;
        let across = Vec3::new(s, -c, 0.0);
        let cracks = [
            (Vec3::zeros(), across),
            (along, -across),
            (2.0 * along, across),
        ];
        let on_path = |x: Vec3| tracking.on_path(x, 1e-3, cracks.iter().copied());
        assert!(on_path(3.0 * along));
        assert!(on_path(3.0 * along + 0.4e-3 * across));
        assert!(!on_path(3.0 * along + 0.6e-3 * across));
        assert!(!on_path(2.0 * along - 0.6e-3 * across));
        assert!(on_path(Vec3::new(-4e-3, 0.0, 0.0)));
        assert!(!on_path(Vec3::new(-2e-3, 0.0, 0.0)));
    }

    #[test]
    fn links_break_by_failure_erosion_and_stretch() {
        let mut links = FractureState::new(4, 0);
        assert!(links.linked(0, 1));
        links.failed[0] = true;
        assert!(links.linked(0, 1), "one failed end keeps the link");
        links.failed[1] = true;
        assert!(!links.linked(0, 1) && !links.linked(1, 0));
        assert!(links.linked(1, 1));
        links.eroded[2] = true;
        assert!(!links.linked(2, 3) && !links.linked(2, 2));
        assert!(links.cut(3, 0));
        assert!(!links.cut(0, 3));
        assert!(!links.linked(0, 3));
        assert_eq!(links.cut_count(), 1);
    }

    #[test]
    fn fragments_are_the_components_with_their_mass_and_momentum() {
        let mesh = Mesh::block(Vec3::zeros(), Vec3::new(3.0, 1.0, 1.0), [3, 1, 1]);
        let n = mesh.nodes.len();
        let mass: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
        let v: Vec<Vec3> = mesh
            .nodes
            .iter()
            .map(|p| Vec3::new(p.x, 0.0, 0.0))
            .collect();
        // The links of the outer elements only: two pieces.
        let edges = |extra: Vec<(usize, usize)>| {
            [0, 2]
                .into_iter()
                .flat_map(|e| mesh.hexes[e].map(|j| (mesh.hexes[e][0], j)))
                .chain(extra)
                .collect::<Vec<_>>()
        };
        let f = fragments(n, edges(vec![]).into_iter(), &mass, &mesh.nodes, &v);
        assert_eq!(f.list.len(), 2);
        let total: f64 = f.list.iter().map(|p| p.mass).sum();
        assert_eq!(total, mass.iter().sum::<f64>());
        let momentum: Vec3 = f.list.iter().map(|p| p.mass * p.velocity).sum();
        let expected: Vec3 = (0..n).map(|i| mass[i] * v[i]).sum();
        assert!((momentum - expected).norm() < 1e-12 * expected.norm());
        assert_eq!(f.list.iter().map(|p| p.points).sum::<usize>(), n);
        for (i, &id) in f.of_point.iter().enumerate() {
            assert!(id <= i);
            assert!(f.of_point[id] == id);
        }
        // A link across the gap joins them again.
        let f = fragments(n, edges(vec![(1, 2)]).into_iter(), &mass, &mesh.nodes, &v);
        assert_eq!(f.list.len(), 1);
        assert!(csv(&f).lines().count() == 2);
    }
}
