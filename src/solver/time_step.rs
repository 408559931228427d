//! The stable time step.
//!
//! Δt = s · min_e L_e / (Q + √(Q² + c²)), Q = C_L c + C_Q L_e max(−tr D, 0) (the bulk
//! viscosity's effect; the LS-DYNA theory manual takes Q = 0 in expansion, which makes the step
//! jump with the sign of a round-off tr D, `docs/decisions.md#bulk-viscosity-step`), tr D the most
//! compressive of the element's points, L_e = V_e / A_max the element's volume over its
//! largest face, c = √((λ + 2μ)/ρ) at the current density. For a material whose stiffness
//! changes with its state (KCC concrete, which compaction stiffens) the modulus is the one the
//! points' histories hold now ([`crate::material::Material::wave_modulus`]), the largest over
//! the element's nodes. The safety factor s defaults to 0.9.
//!
//! RK points have a step of their own that needs no element: Δt_I = s κ ℓ_I / (Q + √(Q² + c²))
//! with ℓ_I = ℓ_I⁰ s_I, ℓ_I⁰ the mean reference length V/A_max of the point's elements and s_I
//! how much the thinnest direction of the point's kernel support has stretched
//! (`support_stretch`), c at the current density and κ = [`RK_TIME_STEP_FACTOR`]. Elements
//! whose nodes are all RK particles are skipped, so an RK region whose FE elements tangle does
//! not stop the run. A re-based point's ℓ_I⁰ is the spacing of its support at its reset, or
//! the length its rows' stiffness acts over if shorter: 1/‖g‖ of its steepest row, or the
//! Gershgorin bound of all re-based rows on its columns ([`crate::rebase::Basis`],
//! `docs/decisions.md#rebase-step`). An element with some RK nodes keeps the element formula
//! times 1 − (1 − κ) max R. κ < 1 because RK stiffness acts on nodal values through Λ⁻¹, which
//! raises the highest frequency above FE's on irregular meshes. The measurements behind s and
//! κ are in `docs/decisions.md`.

use rayon::prelude::*;

use super::{is_positive, Failure, Model, State};
use crate::fe;
use crate::material::symmetric_extremes;
use crate::Mat3;

/// The factor κ on the stable time step of an element with RK nodes (see the module docs).
pub const RK_TIME_STEP_FACTOR: f64 = 0.9;

/// What sets the stable time step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Limiter {
    /// An FE element (index).
    Element(usize),
    /// An RK point (node index).
    Point(usize),
}

impl std::fmt::Display for Limiter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Limiter::Element(e) => write!(f, "element {e}"),
            Limiter::Point(i) => write!(f, "point {i}"),
        }
    }
}

/// The stable time step and the element or point that sets it (see the module docs).
pub fn stable_time_step(model: &Model, state: &State) -> Result<(f64, Limiter), Failure> {
    let (dt, element, volume) = element_step(model, state);
    if dt == f64::NEG_INFINITY {
        return Err(Failure::InvertedElement {
            element,
            time: state.clock.time,
            volume,
        });
    }
    let mut limit = (dt, Limiter::Element(element));
    if state.approximation.coefficients.is_some() {
        let (dt_point, point) = point_step(model, state);
        if dt_point < limit.0 {
            limit = (dt_point, Limiter::Point(point));
        }
    }
    Ok((model.controls.time_step_safety * limit.0, limit.1))
}

/// L / (Q + √(Q² + c²)): the stable step of a length L at wave speed c and rate tr D, with the
/// bulk viscosity's Q = C_L c + C_Q L max(−tr D, 0): its linear term always, so that the step
/// is continuous in tr D (`docs/decisions.md#bulk-viscosity-step`).
fn wave_step(model: &Model, length: f64, c: f64, trace_d: f64) -> f64 {
    let (c_l, c_q) = (model.controls.bulk_linear, model.controls.bulk_quadratic);
    let q = c_l * c + c_q * length * (-trace_d).max(0.0);
    length / (q + (q * q + c * c).sqrt())
}

/// The smallest step over the living elements that have an FE node (before the safety
/// factor): (step, element, its volume); the step is −∞ at an inverted element.
fn element_step(model: &Model, state: &State) -> (f64, usize, f64) {
    let coupling = &state.conversion.coupling;
    model
        .mesh
        .hexes
        .par_iter()
        .enumerate()
        .map(|(e, hex)| {
            if state.fracture.as_ref().is_some_and(|l| !l.alive[e]) {
                // A dead element carries nothing.
                return (f64::INFINITY, e, 0.0);
            }
            let least = hex.iter().map(|&i| coupling[i]).fold(1.0, f64::min);
            if least == 1.0 && state.approximation.coefficients.is_some() {
                // Only RK particles: their own step below, the element is not needed.
                return (f64::INFINITY, e, 0.0);
            }
            let (volume, length) = fe::characteristic_length(&hex.map(|i| state.motion.x[i]));
            if !is_positive(volume) {
                return (f64::NEG_INFINITY, e, volume);
            }
            let modulus = if model.wave_modulus_varies {
                hex.iter()
                    .map(|&i| {
                        let m = model.material_of(i);
                        m.wave_modulus(state.history_of(model, i)) / m.density()
                    })
                    .fold(0.0, f64::max)
            } else {
                model.element_wave_modulus[e]
            };
            let c = (modulus * volume / model.element_volume[e]).sqrt();
            let trace_d = hex
                .iter()
                .map(|&i| state.points.work[i].trace_d)
                .fold(0.0, f64::min);
            let most = hex.iter().map(|&i| coupling[i]).fold(0.0, f64::max);
            let factor = 1.0 - (1.0 - RK_TIME_STEP_FACTOR) * most;
            (factor * wave_step(model, length, c, trace_d), e, volume)
        })
        .reduce(
            || (f64::INFINITY, usize::MAX, 0.0),
            |a, b| if (b.0, b.1) < (a.0, a.1) { b } else { a },
        )
}

/// The smallest step over the points with R > 0 that still have a domain (before the safety
/// factor), and the point.
fn point_step(model: &Model, state: &State) -> (f64, usize) {
    let ni = state.approximation.integration(model);
    state
        .points
        .work
        .par_iter()
        .enumerate()
        .map(|(i, work)| {
            if state.conversion.coupling[i] == 0.0 || ni.volume[i] == 0.0 {
                return (f64::INFINITY, i);
            }
            let f = work.def_grad;
            let basis = state
                .approximation
                .stencils
                .as_ref()
                .and_then(|s| s.basis(i));
            let length = match (basis, model.rk.as_ref()) {
                // A re-based point: the spacing of its neighbours at the reset (its support's
                // thinnest semi-axis over c), or the length its rows' gradients act over, or
                // the one the re-based rows' column sums allow, if shorter, stretched since.
                (Some(b), Some(rk)) => {
                    (b.support.thinnest / rk.normalized_support)
                        .min(b.gradient_length)
                        .min(b.column_length)
                        * support_stretch(&(f * b.inverse), &b.support)
                }
                (None, Some(rk)) => model.point_length[i] * support_stretch(&f, &rk.support[i]),
                (_, None) => model.point_length[i] * smallest_stretch(&f),
            };
            let m = model.material_of(i);
            let modulus = m.wave_modulus(state.history_of(model, i));
            let c = (modulus / m.density() * f.determinant().max(0.0)).sqrt();
            (
                RK_TIME_STEP_FACTOR * wave_step(model, length, c, work.trace_d),
                i,
            )
        })
        .reduce(
            || (f64::INFINITY, usize::MAX),
            |a, b| if b < a { b } else { a },
        )
}

/// The smallest principal stretch σ_min(F) = √λ_min(FᵀF).
pub(super) fn smallest_stretch(f: &Mat3) -> f64 {
    symmetric_extremes(&(f.transpose() * f)).0.max(0.0).sqrt()
}

/// How much the thinnest direction of the kernel support `support` has stretched under `f`:
/// its smallest semi-axis now over its smallest semi-axis in the reference configuration.
/// The support {Y : Yᵀ A Y < 1} maps to {y : yᵀ F⁻ᵀ A F⁻¹ y < 1}, whose smallest semi-axis is
/// 1/√λ_max(F⁻ᵀ A F⁻¹). For a sphere this is σ_min(F); for an ellipsoid it follows each
/// direction's own spacing (a support thin radially and crushed axially is limited by
/// whichever is thinner now, not by the product of the two). Never below σ_min(F).
fn support_stretch(f: &Mat3, support: &crate::rk::Support) -> f64 {
    let Some(f_inv) = f.try_inverse() else {
        return 0.0;
    };
    let now = symmetric_extremes(&(f_inv.transpose() * support.metric * f_inv)).1;
    if now > 0.0 {
        1.0 / (now.sqrt() * support.thinnest)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Vec3;

    /// The closed form's λ_min and λ_max agree with an iterative eigen-solve to 1e-12 λ_max
    /// (1e-7 for a λ_max that another eigenvalue shares: the method's √ε), for isotropic,
    /// crushed (stretches 15.6, 12.7, 0.005 as at the Taylor rod's wall) and rotated, sheared
    /// gradients.
    #[test]
    fn smallest_stretch_matches_the_eigen_solve() {
        let rotation = nalgebra::Rotation3::from_euler_angles(0.3, -1.1, 2.0).into_inner();
        let cases = [
            Mat3::identity(),
            Mat3::identity() * 0.7,
            Mat3::from_diagonal(&Vec3::new(15.6, 12.7, 0.005)),
            rotation * Mat3::from_diagonal(&Vec3::new(15.6, 12.7, 0.005)),
            rotation * Mat3::new(1.0, 0.8, 0.0, 0.0, 1.0, 0.3, 0.1, 0.0, 0.9),
            Mat3::new(2.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 1e-3),
        ];
        for f in cases {
            let c = f.transpose() * f;
            let reference = c.symmetric_eigenvalues();
            let got = smallest_stretch(&f).powi(2);
            assert!(
                (got - reference.min()).abs() <= 1e-12 * reference.max(),
                "{f}: λ_min {got} against {}",
                reference.min()
            );
            let (_, largest) = symmetric_extremes(&c);
            let coincident = reference
                .iter()
                .filter(|&&v| reference.max() - v < 1e-6 * reference.max())
                .count()
                > 1;
            let tolerance = if coincident { 1e-7 } else { 1e-12 };
            assert!(
                (largest - reference.max()).abs() <= tolerance * reference.max(),
                "{f}: λ_max {largest} against {}",
                reference.max()
            );
        }
    }

    /// The support stretch is σ_min(F) for a sphere, and follows each direction's own
    /// spacing for an ellipsoid: semi-axes (1, 1, 0.5) mm crushed to 0.8 along z give 0.8;
    /// squeezed to 0.6 along x they give 1 (the thinnest semi-axis is still the 0.5 along z),
    /// where σ_min(F) would say 0.6. To 1e-12.
    #[test]
    fn support_stretch_follows_the_thinnest_direction() {
        let rotation = nalgebra::Rotation3::from_euler_angles(0.3, -1.1, 2.0).into_inner();
        let f = rotation * Mat3::new(1.0, 0.8, 0.0, 0.0, 1.0, 0.3, 0.1, 0.0, 0.9);
        let sphere = crate::rk::Support::sphere(1e-3);
        assert!((support_stretch(&f, &sphere) - smallest_stretch(&f)).abs() < 1e-12);
        let ellipsoid =
            crate::rk::Support::from_tensor(Mat3::from_diagonal(&Vec3::new(1.0, 1.0, 0.25)) * 1e-6)
                .unwrap();
        for (stretches, expected) in [([1.0, 1.0, 0.8], 0.8), ([0.6, 1.0, 1.0], 1.0)] {
            let f = rotation * Mat3::from_diagonal(&Vec3::from(stretches));
            let got = support_stretch(&f, &ellipsoid);
            assert!((got - expected).abs() < 1e-12, "{stretches:?}: {got}");
        }
    }
}
