//! Boundary and initial conditions, load curves, pressure loads and rigid planar walls, in the
//! form the solver applies them (node lists already resolved from the scenario's selections).

use crate::mesh::Face;
use crate::Vec3;

/// A piecewise-linear function of time, constant beyond its ends.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadCurve {
    points: Vec<(f64, f64)>,
}

impl LoadCurve {
    /// The constant curve f(t) = 1.
    pub fn constant() -> LoadCurve {
        LoadCurve {
            points: vec![(0.0, 1.0)],
        }
    }

    /// A curve through `points`, whose times must be strictly increasing (checked when the
    /// scenario is loaded).
    pub fn new(points: Vec<(f64, f64)>) -> LoadCurve {
        LoadCurve { points }
    }

    /// The value at time `t`.
    pub fn at(&self, t: f64) -> f64 {
        let p = &self.points;
        if t <= p[0].0 {
            return p[0].1;
        }
        let last = p[p.len() - 1];
        if t >= last.0 {
            return last.1;
        }
        let k = p.partition_point(|q| q.0 <= t);
        let (a, b) = (p[k - 1], p[k]);
        a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0)
    }
}

/// Components of a nodal vector a condition acts on.
pub type Components = [bool; 3];

/// A kinematic condition on a node set: the selected velocity components are prescribed
/// (zero for fixed and symmetry conditions).
#[derive(Clone, Debug)]
pub struct Kinematic {
    /// The constrained nodes.
    pub nodes: Vec<usize>,
    /// Which components are prescribed.
    pub components: Components,
    /// The prescribed velocity (m/s) of each component, scaled by `curve`.
    pub velocity: Vec3,
    /// Time dependence of `velocity`.
    pub curve: LoadCurve,
}

/// A uniform pressure on boundary faces, following a load curve (positive pushes into the body).
#[derive(Clone, Debug)]
pub struct Pressure {
    /// The loaded faces, outward normal by the right-hand rule.
    pub faces: Vec<Face>,
    /// Peak pressure (Pa).
    pub pressure: f64,
    /// Time dependence.
    pub curve: LoadCurve,
}

/// A fixed, frictionless, rigid plane; the body stays on the side the normal points to.
#[derive(Clone, Copy, Debug)]
pub struct RigidWall {
    /// A point of the plane (m).
    pub point: Vec3,
    /// Unit normal pointing into the body's side.
    pub normal: Vec3,
}

/// Every condition of a model.
#[derive(Clone, Debug, Default)]
pub struct Conditions {
    /// Fixed, prescribed-velocity and symmetry conditions, applied in this order.
    pub kinematic: Vec<Kinematic>,
    /// Pressure loads.
    pub pressures: Vec<Pressure>,
    /// Rigid planar walls.
    pub walls: Vec<RigidWall>,
}

impl Pressure {
    /// Adds the current-configuration pressure forces at time `t` to `force`: each node of a
    /// face takes a quarter of −p times the face's vector area ½ (d₁ × d₂), which is exact for
    /// the total force on any quadrilateral, planar or not.
    pub fn add_forces(&self, x: &[Vec3], t: f64, force: &mut [Vec3]) {
        let p = self.pressure * self.curve.at(t);
        if p == 0.0 {
            return;
        }
        for f in &self.faces {
            let d1 = x[f[2]] - x[f[0]];
            let d2 = x[f[3]] - x[f[1]];
            let share = -0.125 * p * d1.cross(&d2);
            for &i in f {
                force[i] += share;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn load_curve_interpolates_and_clamps() {
        let c = LoadCurve::new(vec![(0.0, 0.0), (1.0, 2.0), (3.0, 2.0)]);
        assert_eq!(c.at(-1.0), 0.0);
        assert_eq!(c.at(0.5), 1.0);
        assert_eq!(c.at(2.0), 2.0);
        assert_eq!(c.at(5.0), 2.0);
    }

    #[test]
    fn pressure_on_unit_square_gives_total_force() {
        let x = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let p = Pressure {
            faces: vec![[0, 1, 2, 3]],
            pressure: 5.0,
            curve: LoadCurve::constant(),
        };
        let mut f = vec![Vec3::zeros(); 4];
        p.add_forces(&x, 0.0, &mut f);
        let total: Vec3 = f.iter().sum();
        assert!((total - Vec3::new(0.0, 0.0, -5.0)).norm() < 1e-14);
    }
}
