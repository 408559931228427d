//! Contact of free debris (`[fracture] debris_contact`, `docs/method.md#debris-contact`).
//!
//! A free point (eroded, or freed when its last element died) carries no stress, so without
//! contact it would pass through the body and through other debris as if they were not there:
//! the rubble a projectile crushes ahead of its nose would stop pushing on the crater wall, and
//! the material around it would lose its confinement. With debris contact every free point is
//! a rigid sphere of radius h/2 (h its node spacing, the characteristic length of its
//! elements), and it may not approach any other point (free or not) closer than the sum of
//! their radii: a point freed among its neighbours touches the nearest of them without
//! overlap, and the pile of rubble carries compression but no tension, like a granular solid
//! without friction.
//!
//! Each step, after the kinematic conditions, the walls and the rigid projectiles, the
//! contacts (a free point and another point within the sum of their radii at the start of the
//! step) get the impulses of a perfectly inelastic, frictionless contact: the velocities
//! closest to the unconstrained ones in the kinetic-energy norm (so with the least kinetic
//! energy lost) that leave no contact approaching, with impulses that only push and act only
//! on contacts that end the step closing at zero speed (the linear complementarity conditions
//! Λ ≥ 0, approach ≥ 0, Λ · approach = 0). They are found by projected Gauss–Seidel, as
//! rigid-body and discrete-element solvers resolve contacts: the contacts in increasing order,
//! each impulse corrected in turn and kept non-negative, sweep after sweep until no correction
//! changes an approach by more than a thousandth of the first sweep's largest change (at most
//! 16 sweeps). Each impulse conserves its pair's momentum (the kinematic contact of the rigid
//! projectiles is the same idea against a rigid surface). Components a kinematic condition
//! prescribes are not changed: the impulse acts through the others, as if the point were
//! infinitely heavy in those. In a symmetric model a free point also touches the mirror images
//! of points across the symmetry planes (its own included), and the impulse on an image goes to
//! its point mirrored, as the whole body's mirrored contact acts on it; so a half model
//! collides as the whole body does, and debris cannot cross a symmetry plane. The order is
//! fixed, so the result is the same for any number of threads. The kinetic energy the impulses
//! remove goes to the contact energy of the balance.
//!
//! This is how explicit codes keep eroded material in the problem: LS-DYNA keeps the mass of
//! eroded elements at their nodes and lets its eroding contacts find the surfaces the erosion
//! exposes, or converts the eroded elements to particles that collide (discrete elements); the
//! contact here is the simplest such law, without parameters of its own.

use rayon::prelude::*;

use crate::bc::Components;
use crate::symmetry::Symmetry;
use crate::Vec3;

/// The points a contact sweep acts on.
pub struct Points<'a> {
    /// Positions at the start of the step.
    pub x: &'a [Vec3],
    /// Masses.
    pub mass: &'a [f64],
    /// Node spacings h (the contact radius is h/2).
    pub spacing: &'a [f64],
    /// Which points are free debris.
    pub free: &'a [bool],
    /// The components a kinematic condition prescribes, per point (empty: none).
    pub constrained: &'a [Components],
    /// The model's symmetry planes: a point touches the mirror images of points too.
    pub symmetry: &'a Symmetry,
}

/// A free point i touching point j, or j's mirror image across the planes `image` (bits per
/// axis, 0 for j itself; [`crate::symmetry`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Contact {
    /// The smaller of the two points (i = j for a point touching its own image).
    pub i: usize,
    /// The larger.
    pub j: usize,
    /// The planes j's image is reflected across (|xᵢ − M xⱼ| = |M xᵢ − xⱼ|, so either end's
    /// image names the same contact).
    pub image: u8,
}

/// The contacts of the free points with the points (and their images) closer than the sum
/// of their radii, each once, in increasing order. An image across a plane that either point
/// lies on is not another point (such a point is its own image there), so it is left out.
pub fn touching(points: &Points) -> Vec<Contact> {
    let Points {
        x,
        spacing,
        free,
        symmetry,
        ..
    } = *points;
    let reach = |i: usize, j: usize| 0.5 * (spacing[i] + spacing[j]);
    let debris: Vec<usize> = (0..x.len()).filter(|&i| free[i]).collect();
    let cell = spacing.iter().copied().fold(0.0, f64::max);
    if debris.is_empty() || cell.is_nan() || cell <= 0.0 {
        return Vec::new();
    }
    // Where each free point looks: at itself and at its images across the planes within reach.
    let queries: Vec<(usize, u8, Vec3)> = debris
        .iter()
        .flat_map(|&i| {
            let on = symmetry.planes_of(i);
            std::iter::once(0)
                .chain(symmetry.images(x[i], Vec3::repeat(cell), on))
                .map(move |image| (i, image, symmetry.point(image, x[i])))
        })
        .collect();
    let key = |p: &Vec3| {
        let k = |c: f64| (c / cell).floor() as i64;
        [k(p.x), k(p.y), k(p.z)]
    };
    let (mut low, mut high) = (queries[0].2, queries[0].2);
    for (_, _, y) in &queries {
        low = low.inf(y);
        high = high.sup(y);
    }
    let margin = Vec3::repeat(cell);
    let (low, high) = (low - margin, high + margin);
    // Every point near the queries, sorted by its cell and index.
    let mut cells: Vec<([i64; 3], usize)> = x
        .iter()
        .enumerate()
        .filter(|(_, p)| (0..3).all(|c| p[c] >= low[c] && p[c] <= high[c]))
        .map(|(i, p)| (key(p), i))
        .collect();
    cells.sort_unstable();
    let in_cell = |k: [i64; 3]| {
        let first = cells.partition_point(|&(c, _)| c < k);
        let last = cells.partition_point(|&(c, _)| c <= k);
        cells[first..last].iter().map(|&(_, j)| j)
    };
    let mut contacts: Vec<Contact> = queries
        .par_iter()
        .flat_map_iter(|&(i, image, y)| {
            let [a, b, c] = key(&y);
            let mut near = Vec::new();
            for da in -1..=1 {
                for db in -1..=1 {
                    for dc in -1..=1 {
                        near.extend(in_cell([a + da, b + db, c + dc]).filter(|&j| {
                            (j != i || image != 0)
                                && image & symmetry.planes_of(j) == 0
                                && (y - x[j]).norm() < reach(i, j)
                        }));
                    }
                }
            }
            near.into_iter().map(move |j| Contact {
                i: i.min(j),
                j: i.max(j),
                image,
            })
        })
        .collect();
    contacts.sort_unstable();
    contacts.dedup();
    contacts
}

/// At most this many sweeps over the contacts in a step.
pub const SWEEPS: usize = 16;

/// The sweeps stop once no contact's correction changes its approach by more than this
/// fraction of the largest change of the first sweep.
pub const CONVERGED: f64 = 1e-3;

/// Sweeps over the `contacts` (from [`touching`]): the impulses that leave no contact in `v`
/// approaching, each conserving its pair's momentum and none pulling (the perfectly inelastic
/// contact: Λ ≥ 0, approach ≥ 0, and no impulse where a contact separates), by projected
/// Gauss–Seidel in the contacts' order, sweep after sweep until no correction changes an
/// approach by more than [`CONVERGED`] of the first sweep's largest change, or [`SWEEPS`]
/// sweeps. The velocities this converges to are the unique ones of least kinetic energy
/// lost, whatever the order. At a mirror image the impulse on the image goes to its point
/// mirrored (the whole body's mirrored contact acting on it). Returns each point's total
/// impulse Σ m Δv (zero where no contact acted).
pub fn collide(points: &Points, contacts: &[Contact], v: &mut [Vec3]) -> Vec<Vec3> {
    let Points {
        x,
        mass,
        constrained,
        symmetry,
        ..
    } = *points;
    // A vector with the components a condition prescribes at point i zeroed: the directions
    // an impulse can move the point in (a prescribed component acts as an infinite mass).
    let movable = |i: usize, mut p: Vec3| {
        if let Some(k) = constrained.get(i) {
            (0..3).filter(|&c| k[c]).for_each(|c| p[c] = 0.0);
        }
        p
    };
    // Each contact's normal n (from the image of j to i), the velocity changes of i and j
    // per unit impulse λ n on i, and the change of the approach per unit λ, once.
    let solved: Vec<(usize, usize, u8, Vec3, Vec3, Vec3, f64)> = contacts
        .iter()
        .filter_map(|&Contact { i, j, image }| {
            let gap = x[i] - symmetry.point(image, x[j]);
            let distance = gap.norm();
            // Two points pushed onto the same spot (the axis of a projectile) have no normal.
            let n = (distance > 0.0).then(|| gap / distance)?;
            let mut di = movable(i, n) / mass[i];
            let mut dj = -movable(j, Symmetry::vector(image, n)) / mass[j];
            if i == j {
                // A point against its own image: both impulses act on it.
                di += dj;
                dj = di;
            }
            let compliance = (di - Symmetry::vector(image, dj)).dot(&n);
            (compliance > 0.0).then_some((i, j, image, n, di, dj, compliance))
        })
        .collect();
    // Projected Gauss–Seidel: each contact's impulse over the step, Λ ≥ 0, is corrected in
    // turn towards the one that leaves it neither approaching nor (while Λ > 0) separating.
    let mut accumulated = vec![0.0; solved.len()];
    let mut impulse = vec![Vec3::zeros(); v.len()];
    let mut tolerance = 0.0;
    for _ in 0..SWEEPS {
        let mut largest: f64 = 0.0;
        for (&(i, j, image, n, di, dj, compliance), total) in solved.iter().zip(&mut accumulated) {
            let approach = (v[i] - Symmetry::vector(image, v[j])).dot(&n);
            let lambda = (*total - approach / compliance).max(0.0) - *total;
            if lambda.is_nan() || lambda == 0.0 {
                continue;
            }
            *total += lambda;
            largest = largest.max((lambda * compliance).abs());
            v[i] += di * lambda;
            impulse[i] += mass[i] * di * lambda;
            if i != j {
                v[j] += dj * lambda;
                impulse[j] += mass[j] * dj * lambda;
            }
        }
        if tolerance == 0.0 {
            tolerance = CONVERGED * largest;
        }
        if largest <= tolerance {
            break;
        }
    }
    impulse
}

#[cfg(test)]
mod tests {
    use super::*;

    static NO_PLANES: Symmetry = Symmetry {
        at: [None; 3],
        on_plane: Vec::new(),
    };

    fn contact(i: usize, j: usize, image: u8) -> Contact {
        Contact { i, j, image }
    }

    fn points<'a>(
        x: &'a [Vec3],
        mass: &'a [f64],
        spacing: &'a [f64],
        free: &'a [bool],
    ) -> Points<'a> {
        Points {
            x,
            mass,
            spacing,
            free,
            constrained: &[],
            symmetry: &NO_PLANES,
        }
    }

    /// Two free points of masses 1 and 3 meeting head-on along a diagonal: after the sweep
    /// they move together along the line between them (no approaching velocity left), their
    /// momentum is kept to round-off, their tangential velocities are untouched, and the
    /// kinetic energy lost is that of a perfectly inelastic collision,
    /// ½ μ w², μ = m₁m₂/(m₁+m₂).
    #[test]
    fn a_head_on_pair_stops_approaching_and_keeps_its_momentum() {
        let n = Vec3::new(1.0, 1.0, 1.0).normalize();
        let t = Vec3::new(1.0, -1.0, 0.0).normalize();
        let x = [Vec3::zeros(), 0.9 * n];
        let (mass, spacing, free) = ([1.0, 3.0], [1.0, 1.0], [true, true]);
        let p = points(&x, &mass, &spacing, &free);
        let pairs = touching(&p);
        assert_eq!(pairs, vec![contact(0, 1, 0)]);
        let mut v = [2.0 * n + 0.5 * t, -1.0 * n - 0.25 * t];
        let before = v;
        let momentum = |v: &[Vec3]| mass[0] * v[0] + mass[1] * v[1];
        let energy =
            |v: &[Vec3]| 0.5 * (mass[0] * v[0].norm_squared() + mass[1] * v[1].norm_squared());
        let impulse = collide(&p, &pairs, &mut v);
        assert!((v[1] - v[0]).dot(&n).abs() < 1e-15);
        assert!((momentum(&v) - momentum(&before)).norm() < 1e-15);
        assert!((impulse[0] + impulse[1]).norm() < 1e-15);
        assert!((v[0].dot(&t) - 0.5).abs() < 1e-15 && (v[1].dot(&t) + 0.25).abs() < 1e-15);
        let mu = mass[0] * mass[1] / (mass[0] + mass[1]);
        let lost = energy(&before) - energy(&v);
        assert!((lost - 0.5 * mu * 9.0).abs() < 1e-14, "{lost}");
    }

    /// Pairs that do not act: separating, farther apart than their radii, or two points of
    /// which neither is free. A free point beside a body point acts on it.
    #[test]
    fn only_approaching_pairs_within_reach_with_a_free_point_act() {
        let x = [
            Vec3::zeros(),
            Vec3::new(0.8, 0.0, 0.0),
            Vec3::new(3.0, 0.0, 0.0),
            Vec3::new(3.0, 1.2, 0.0),
            Vec3::new(6.0, 0.0, 0.0),
            Vec3::new(6.0, 0.9, 0.0),
        ];
        let mass = [1.0; 6];
        let spacing = [1.0; 6];
        let free = [true, false, true, false, false, false];
        let p = points(&x, &mass, &spacing, &free);
        assert_eq!(touching(&p), vec![contact(0, 1, 0)]);
        let mut v = [
            Vec3::new(-1.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::zeros(),
            Vec3::zeros(),
            Vec3::zeros(),
            Vec3::zeros(),
        ];
        let separating = v;
        collide(&p, &[contact(0, 1, 0)], &mut v);
        assert_eq!(v, separating);
        v[0].x = 1.0;
        v[1].x = -1.0;
        collide(&p, &[contact(0, 1, 0)], &mut v);
        assert_eq!(v[0], Vec3::zeros());
        assert_eq!(v[1], Vec3::zeros());
    }

    /// A component a kinematic condition prescribes keeps its velocity: a free point on a
    /// symmetry plane x = 0 (u_x prescribed) struck along x by another keeps v_x = 0, and the
    /// striking point stops, as it would against the plane point's mirror-image partner in the
    /// whole body (which strikes it from the other side at the same time).
    #[test]
    fn prescribed_components_are_not_changed() {
        let x = [Vec3::zeros(), Vec3::new(0.5, 0.0, 0.0)];
        let (mass, spacing, free) = ([1.0, 1.0], [1.0, 1.0], [true, true]);
        let constrained = [[true, false, false], [false; 3]];
        let p = Points {
            constrained: &constrained,
            ..points(&x, &mass, &spacing, &free)
        };
        let mut v = [Vec3::zeros(), Vec3::new(-2.0, 0.0, 0.0)];
        collide(&p, &touching(&p), &mut v);
        assert_eq!(v[0], Vec3::zeros());
        assert_eq!(v[1], Vec3::zeros());
    }

    /// Mirror images at a symmetry plane x = 0: the half model gives the whole body's
    /// velocities. Free points A (0.25, 0, 0) and B (0.3, 0.5, 0), spacing 1 (contact distance
    /// 1): A touches B, its own image and B's; B touches A, A's image and its own. Their whole
    /// body adds the mirrored A′ and B′ with mirrored velocities. After the sweeps, A and B move
    /// as in the whole body, and the whole body's velocities stay mirror-symmetric, to
    /// [`CONVERGED`] of the speed (the sweeps stop there, in orders that differ between the
    /// two; measured 2.5e-5 and 1.6e-5); a free point alone moving into the plane stops there,
    /// as against its image, keeping its velocity along it.
    #[test]
    fn a_half_model_collides_like_the_whole_body() {
        let half = Symmetry::new(2, [(0, 0.0, &[][..])]);
        let (mass, spacing, free) = ([1.0, 2.0], [1.0, 1.0], [true, true]);
        let x = [Vec3::new(0.25, 0.0, 0.0), Vec3::new(0.3, 0.5, 0.0)];
        let v0 = [Vec3::new(-3.0, 1.0, 0.5), Vec3::new(-1.0, -2.0, 0.0)];
        let p = Points {
            symmetry: &half,
            ..points(&x, &mass, &spacing, &free)
        };
        let found = touching(&p);
        assert_eq!(
            found,
            vec![
                contact(0, 0, 1),
                contact(0, 1, 0),
                contact(0, 1, 1),
                contact(1, 1, 1)
            ]
        );
        let mut v = v0;
        collide(&p, &found, &mut v);
        let mirror = |a: Vec3| Vec3::new(-a.x, a.y, a.z);
        let whole_x = [x[0], x[1], mirror(x[0]), mirror(x[1])];
        let whole_v0 = [v0[0], v0[1], mirror(v0[0]), mirror(v0[1])];
        let (whole_mass, whole_spacing, whole_free) = ([1.0, 2.0, 1.0, 2.0], [1.0; 4], [true; 4]);
        let whole = points(&whole_x, &whole_mass, &whole_spacing, &whole_free);
        let mut w = whole_v0;
        collide(&whole, &touching(&whole), &mut w);
        let speed = v0[0].norm();
        for k in 0..2 {
            assert!(
                (v[k] - w[k]).norm() < CONVERGED * speed,
                "{k}: {} against {}",
                v[k],
                w[k]
            );
            assert!((mirror(w[k]) - w[k + 2]).norm() < CONVERGED * speed);
        }
        let alone = [Vec3::new(0.3, 0.0, 0.0)];
        let p = Points {
            symmetry: &Symmetry::new(1, [(0, 0.0, &[][..])]),
            ..points(&alone, &[1.0], &[1.0], &[true])
        };
        let mut v = [Vec3::new(-2.0, 1.0, 0.0)];
        collide(&p, &touching(&p), &mut v);
        assert!(v[0].x.abs() < 1e-15 && v[0].y == 1.0, "{}", v[0]);
    }
}
