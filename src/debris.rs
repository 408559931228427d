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
//! Each step, after the kinematic conditions, the walls and the rigid projectiles, sweeps over
//! the touching pairs (a free point and another point within the sum of their radii at the
//! start of the step), in increasing (i, j) order, remove each pair's approaching normal
//! velocity with a perfectly inelastic impulse that conserves their momentum: the velocity
//! constraint of a contact with zero restitution (the kinematic contact of the rigid projectiles
//! is the same idea against a rigid surface). Components a kinematic condition prescribes are
//! not changed: the impulse acts through the others, as if the point were infinitely heavy in
//! those (at a symmetry plane, the mirror image's impulse balances that share). A sweep is a
//! Gauss–Seidel pass, in which later pairs may leave earlier ones approaching again, so the
//! sweeps repeat until the fastest approach left is a thousandth of the first sweep's (at most
//! 16 sweeps; projected Gauss–Seidel, as rigid-body and discrete-element solvers resolve
//! contacts). The order is fixed, so the result is the same for any number of threads. The kinetic energy the impulses remove goes to the contact
//! energy of the balance.
//!
//! This is how explicit codes keep eroded material in the problem: LS-DYNA keeps the mass of
//! eroded elements at their nodes and lets its eroding contacts find the surfaces the erosion
//! exposes, or converts the eroded elements to particles that collide (discrete elements); the
//! contact here is the simplest such law, without parameters of its own.

use rayon::prelude::*;

use crate::bc::Components;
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
}

/// The pairs (i, j), i < j, of a free point and another point closer than the sum of their
/// radii, in increasing order.
pub fn touching(points: &Points) -> Vec<(usize, usize)> {
    let Points {
        x, spacing, free, ..
    } = *points;
    let reach = |i: usize, j: usize| 0.5 * (spacing[i] + spacing[j]);
    let debris: Vec<usize> = (0..x.len()).filter(|&i| free[i]).collect();
    if debris.is_empty() {
        return Vec::new();
    }
    let cell = spacing.iter().copied().fold(0.0, f64::max);
    if cell.is_nan() || cell <= 0.0 {
        return Vec::new();
    }
    let key = |p: &Vec3| {
        let k = |c: f64| (c / cell).floor() as i64;
        [k(p.x), k(p.y), k(p.z)]
    };
    let (mut low, mut high) = (x[debris[0]], x[debris[0]]);
    for &i in &debris {
        low = low.inf(&x[i]);
        high = high.sup(&x[i]);
    }
    let margin = Vec3::repeat(cell);
    let (low, high) = (low - margin, high + margin);
    // Every point near the debris, sorted by its cell and index.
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
    let mut pairs: Vec<(usize, usize)> = debris
        .par_iter()
        .flat_map_iter(|&i| {
            let [a, b, c] = key(&x[i]);
            let mut near = Vec::new();
            for da in -1..=1 {
                for db in -1..=1 {
                    for dc in -1..=1 {
                        near.extend(in_cell([a + da, b + db, c + dc]).filter(|&j| {
                            // A pair of free points is found from its smaller end only.
                            j != i && !(free[j] && j < i) && (x[i] - x[j]).norm() < reach(i, j)
                        }));
                    }
                }
            }
            near.into_iter().map(move |j| (i.min(j), i.max(j)))
        })
        .collect();
    pairs.sort_unstable();
    pairs.dedup();
    pairs
}

/// At most this many sweeps over the touching pairs in a step.
pub const SWEEPS: usize = 16;

/// The sweeps stop once no pair approaches faster than this fraction of the fastest approach
/// the first sweep met.
pub const CONVERGED: f64 = 1e-3;

/// Sweeps over the touching `pairs` (from [`touching`]): each pair's approaching normal
/// velocity in `v` is removed by an impulse that conserves its momentum, in the pairs' order,
/// sweep after sweep until the fastest approach left is below [`CONVERGED`] of the first
/// sweep's, or [`SWEEPS`] sweeps. Returns each point's total impulse Σ m Δv (zero where no
/// pair acted).
pub fn collide(points: &Points, pairs: &[(usize, usize)], v: &mut [Vec3]) -> Vec<Vec3> {
    let Points {
        x,
        mass,
        constrained,
        ..
    } = *points;
    // n with the components a condition prescribes at the point zeroed: the directions an
    // impulse along n can move it in.
    let free_part = |i: usize, n: Vec3| {
        let mut p = n;
        if let Some(k) = constrained.get(i) {
            (0..3).filter(|&c| k[c]).for_each(|c| p[c] = 0.0);
        }
        p
    };
    // Each pair's unit normal and its share of an impulse's effect, once.
    let contacts: Vec<(usize, usize, Vec3, Vec3, Vec3, f64)> = pairs
        .iter()
        .filter_map(|&(i, j)| {
            let gap = x[i] - x[j];
            let distance = gap.norm();
            // Two points pushed onto the same spot (the axis of a projectile) have no normal.
            let n = (distance > 0.0).then(|| gap / distance)?;
            // The impulse λ n on i (−λ n on j) acts through the components each point is free
            // to move in: a prescribed component acts as an infinite mass.
            let (ni, nj) = (free_part(i, n), free_part(j, n));
            let compliance = ni.dot(&n) / mass[i] + nj.dot(&n) / mass[j];
            (compliance > 0.0).then_some((i, j, n, ni, nj, compliance))
        })
        .collect();
    let mut impulse = vec![Vec3::zeros(); v.len()];
    let mut tolerance = 0.0;
    for _ in 0..SWEEPS {
        let mut fastest: f64 = 0.0;
        for &(i, j, n, ni, nj, compliance) in &contacts {
            let approach = (v[i] - v[j]).dot(&n);
            if approach.is_nan() || approach >= 0.0 {
                continue;
            }
            fastest = fastest.max(-approach);
            let lambda = -approach / compliance;
            v[i] += ni * (lambda / mass[i]);
            v[j] -= nj * (lambda / mass[j]);
            impulse[i] += ni * lambda;
            impulse[j] -= nj * lambda;
        }
        if tolerance == 0.0 {
            tolerance = CONVERGED * fastest;
        }
        if fastest <= tolerance {
            break;
        }
    }
    impulse
}

#[cfg(test)]
mod tests {
    use super::*;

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
        assert_eq!(pairs, vec![(0, 1)]);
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
        assert_eq!(touching(&p), vec![(0, 1)]);
        let mut v = [
            Vec3::new(-1.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::zeros(),
            Vec3::zeros(),
            Vec3::zeros(),
            Vec3::zeros(),
        ];
        let separating = v;
        collide(&p, &[(0, 1)], &mut v);
        assert_eq!(v, separating);
        v[0].x = 1.0;
        v[1].x = -1.0;
        collide(&p, &[(0, 1)], &mut v);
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
}
