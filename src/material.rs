//! Materials: parameters, per-point state and a pure stress update.
//!
//! All stress updates are hypoelastic in the Jaumann rate, σ̇ = C : D + Wσ − σW
//! (`docs/method.md#jaumann-rate`).
//! The rotation part is integrated with the Hughes–Winget increment
//! Q = (1 − ½Δt W)⁻¹ (1 + ½Δt W), σ ← Q σ Qᵀ (Hughes & Winget, IJNME 15 (1980) 1862–1867):
//! Q is exactly orthogonal, so a rigid rotation rotates the stress and creates none.
//! The constitutive part then takes the strain increment Δε = D Δt in the rotated frame.
//!
//! Sign convention: stress positive in tension; pressure p = −tr σ / 3, positive in compression.
//!
//! Per-point state is the Cauchy stress (in [`crate::solver::MaterialPoints::stress`]) and a history
//! vector of named scalars ([`Material::variables`]), so triggers, the recording and the
//! material-point driver can ask for a variable by name.

use crate::Mat3;

pub mod bcj;
pub mod kcc;

pub use bcj::Bcj;
pub use kcc::Kcc;

/// Isotropic linear elasticity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Elastic {
    /// Mass density ρ₀ in the reference configuration (kg/m³).
    pub density: f64,
    /// Young's modulus E (Pa).
    pub youngs_modulus: f64,
    /// Poisson's ratio ν (−).
    pub poisson_ratio: f64,
}

impl Elastic {
    /// Lamé constants (λ, μ).
    pub fn lame(&self) -> (f64, f64) {
        let (e, nu) = (self.youngs_modulus, self.poisson_ratio);
        (
            e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)),
            e / (2.0 * (1.0 + nu)),
        )
    }

    /// Adds C : Δε to σ.
    fn add_elastic(&self, sigma: &mut Mat3, strain: &Mat3) {
        let (lambda, mu) = self.lame();
        *sigma += 2.0 * mu * strain + Mat3::identity() * (lambda * strain.trace());
    }
}

/// Isotropic hardening laws for J2 plasticity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Hardening {
    /// σ_y = σ_y0 + H ε̄ᵖ with H = E E_t / (E − E_t) from the tangent modulus E_t of the
    /// uniaxial stress–strain curve.
    Linear {
        /// Initial yield stress σ_y0 (Pa).
        yield_stress: f64,
        /// Tangent modulus E_t of the bilinear uniaxial curve (Pa).
        tangent_modulus: f64,
    },
    /// Johnson & Cook (1983): σ_y = [A + B ε̄ᵖⁿ][1 + C ln ε̇*][1 − T*ᵐ],
    /// ε̇* = max(ε̇ᵖ/ε̇₀, 1), T* = (T − T_room)/(T_melt − T_room), with adiabatic heating
    /// Ṫ = χ σ_y ε̄̇ᵖ / (ρ c_v).
    JohnsonCook {
        /// A (Pa).
        a: f64,
        /// B (Pa).
        b: f64,
        /// n (−).
        n: f64,
        /// C (−).
        c: f64,
        /// m (−).
        m: f64,
        /// Melting temperature (K).
        melt_temperature: f64,
        /// Room (reference) temperature (K).
        room_temperature: f64,
        /// Reference strain rate ε̇₀ (1/s).
        reference_strain_rate: f64,
        /// Specific heat c_v (J/kg K).
        specific_heat: f64,
        /// Taylor–Quinney fraction χ of plastic work turned into heat.
        taylor_quinney: f64,
    },
}

/// J2 (von Mises) plasticity with isotropic hardening, radial return.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plastic {
    /// Elastic constants.
    pub elastic: Elastic,
    /// Hardening law.
    pub hardening: Hardening,
}

/// A material model with its parameters.
#[derive(Clone, Debug, PartialEq)]
pub enum Material {
    /// Linear elastic (hypoelastic, Jaumann rate).
    Elastic(Elastic),
    /// J2 plasticity (hypoelastic, Jaumann rate, radial return).
    Plastic(Plastic),
    /// BCJ viscoplasticity with damage ([`bcj`]).
    Bcj(Bcj),
    /// K&C concrete, Release III ([`kcc`]).
    Kcc(Box<Kcc>),
}

/// History layout of [`Material::Plastic`].
const PLASTIC_STRAIN: usize = 0;
const PLASTIC_STRAIN_RATE: usize = 1;
const TEMPERATURE: usize = 2;

impl Material {
    /// The elastic constants.
    pub fn elastic(&self) -> &Elastic {
        match self {
            Material::Elastic(e) => e,
            Material::Plastic(p) => &p.elastic,
            Material::Bcj(b) => &b.elastic,
            Material::Kcc(k) => &k.elastic,
        }
    }

    /// Reference density ρ₀ (kg/m³).
    pub fn density(&self) -> f64 {
        self.elastic().density
    }

    /// λ + 2μ, the modulus of the dilatational wave in the initial state (Pa).
    pub fn dilatational_modulus(&self) -> f64 {
        let (lambda, mu) = self.elastic().lame();
        lambda + 2.0 * mu
    }

    /// The modulus of the dilatational wave at a point's present state (Pa): for KCC, whose
    /// equation of state stiffens as it compacts (its unloading modulus rises to five times the
    /// elastic one), the unloading bulk modulus at the compaction reached + 4/3 G; for the
    /// others [`Material::dilatational_modulus`]. The time step and the bulk viscosity take it.
    pub fn wave_modulus(&self, history: &[f64]) -> f64 {
        match self {
            Material::Kcc(k) => k.wave_modulus(history),
            _ => self.dilatational_modulus(),
        }
    }

    /// Whether [`Material::wave_modulus`] changes with the state (KCC's compaction).
    pub fn wave_modulus_varies(&self) -> bool {
        matches!(self, Material::Kcc(_))
    }

    /// Names of the history variables, in history order.
    pub fn variables(&self) -> &'static [&'static str] {
        match self {
            Material::Elastic(_) => &["max_principal_stress"],
            Material::Plastic(Plastic {
                hardening: Hardening::Linear { .. },
                ..
            }) => &["plastic_strain", "plastic_strain_rate"],
            Material::Plastic(Plastic {
                hardening: Hardening::JohnsonCook { .. },
                ..
            }) => &["plastic_strain", "plastic_strain_rate", "temperature"],
            Material::Bcj(_) => bcj::VARIABLES,
            Material::Kcc(_) => kcc::VARIABLES,
        }
    }

    /// The scalar state variables a run summary reports: every variable but the components
    /// of a tensor (BCJ's back stress).
    pub fn scalar_variables(&self) -> &'static [&'static str] {
        match self {
            Material::Bcj(_) => &bcj::VARIABLES[..bcj::SCALARS],
            _ => self.variables(),
        }
    }

    /// Index of a named history variable.
    pub fn variable(&self, name: &str) -> Option<usize> {
        self.variables().iter().position(|v| *v == name)
    }

    /// The current flow stress of a plastic material (Pa); `None` for materials without one.
    pub fn flow_stress(&self, history: &[f64]) -> Option<f64> {
        match self {
            Material::Elastic(_) => None,
            Material::Plastic(p) => Some(p.flow_stress(
                history[PLASTIC_STRAIN],
                history[PLASTIC_STRAIN_RATE],
                p.temperature(history),
            )),
            Material::Bcj(b) => Some(b.flow_stress(history)),
            Material::Kcc(k) => Some(k.flow_stress(history)),
        }
    }

    /// Initial history values at temperature `temperature` (K).
    pub fn initial_history(&self, history: &mut [f64], temperature: f64) {
        history.fill(0.0);
        if let Some(slot) = self.variable("temperature") {
            history[slot] = temperature;
        }
        match self {
            Material::Bcj(b) => history[bcj::DAMAGE] = b.initial_damage,
            Material::Kcc(k) => history[kcc::STRENGTH] = k.yield_surface_at(0.0),
            _ => {}
        }
    }

    /// Rotates the stress and every tensor of the history by the incremental rotation `q`
    /// (σ ← Q σ Qᵀ): the Jaumann part of the update.
    pub fn rotate(&self, sigma: &mut Mat3, history: &mut [f64], q: &Mat3) {
        *sigma = crate::mat3::mul_transposed(&crate::mat3::mul(q, sigma), q);
        if let Material::Bcj(_) = self {
            let a = bcj::alpha(history);
            let rotated = crate::mat3::mul_transposed(&crate::mat3::mul(q, &a), q);
            bcj::set_alpha(history, &rotated);
        }
    }

    /// Advances the Cauchy stress `sigma` and the history over a step `dt` with rate of
    /// deformation `d` and spin `w` (see the module docs).
    pub fn update(&self, sigma: &mut Mat3, history: &mut [f64], d: &Mat3, w: &Mat3, dt: f64) {
        self.update_with_length(sigma, history, d, w, dt, None);
    }

    /// [`Material::update`] at a point of characteristic length `length` (m), which a
    /// softening regularized by a crack band needs (none: the law without it).
    pub fn update_with_length(
        &self,
        sigma: &mut Mat3,
        history: &mut [f64],
        d: &Mat3,
        w: &Mat3,
        dt: f64,
        length: Option<f64>,
    ) {
        self.rotate(sigma, history, &hughes_winget(w, dt));
        self.constitutive_with_length(sigma, history, &(d * dt), dt, length);
    }

    /// The constitutive part of [`Material::update`]: advances the (already rotated) stress by
    /// the strain increment `strain` over `dt`.
    pub fn constitutive(&self, sigma: &mut Mat3, history: &mut [f64], strain: &Mat3, dt: f64) {
        self.constitutive_with_length(sigma, history, strain, dt, None);
    }

    /// Whether the law is evaluated at every sub-cell of a point, each with its own history
    /// (a KCC concrete with a crack band: docs/decisions.md#crack-band). The point then holds
    /// their volume means, and its sub-cells carry no stabilization of their own.
    pub fn at_subcells(&self) -> bool {
        self.needs_length()
    }

    /// The history slot of a law evaluated at the sub-cells whose smallest value over a point's
    /// sub-cells the point keeps instead of their volume mean: a KCC concrete's compaction, the
    /// most compressed volumetric strain, which sets the unloading modulus and so the wave
    /// speed the time step and the bulk viscosity need.
    pub fn stiffest_of_subcells(&self) -> Option<usize> {
        match self {
            Material::Kcc(_) => Some(kcc::COMPACTION),
            _ => None,
        }
    }

    /// Whether the update reads the point's characteristic length (a KCC concrete with a crack
    /// band).
    pub fn needs_length(&self) -> bool {
        matches!(self, Material::Kcc(k) if k.crack_band.is_some())
    }

    /// [`Material::constitutive`] at a point of characteristic length `length` (m; see
    /// [`Material::update_with_length`]).
    pub fn constitutive_with_length(
        &self,
        sigma: &mut Mat3,
        history: &mut [f64],
        strain: &Mat3,
        dt: f64,
        length: Option<f64>,
    ) {
        match self {
            Material::Elastic(e) => {
                e.add_elastic(sigma, strain);
                // The largest principal stress where it is tensile, else 0. Gershgorin's
                // bound on the largest eigenvalue skips the eigenvalue solve wherever it
                // cannot be tensile (at every compressed point).
                let bound = (0..3)
                    .map(|i| {
                        sigma[(i, i)]
                            + (0..3)
                                .filter(|&j| j != i)
                                .map(|j| sigma[(i, j)].abs())
                                .sum::<f64>()
                    })
                    .fold(f64::MIN, f64::max);
                history[0] = if bound > 0.0 {
                    symmetric_extremes(sigma).1.max(0.0)
                } else {
                    0.0
                };
            }
            Material::Plastic(p) => p.update(sigma, history, strain, dt),
            Material::Bcj(b) => b.update(sigma, history, strain, dt),
            Material::Kcc(k) => k.update(sigma, history, strain, dt, length),
        }
    }
}

/// The smallest and the largest eigenvalue of the symmetric matrix `c`, in closed form (the
/// trigonometric solution of the characteristic cubic, Smith 1961): λ = q + 2 p cos(φ + 2πk/3)
/// with q = tr c / 3, p² = |c − q 1|² / 6, cos 3φ = det((c − q 1)/p) / 2; k = 0 gives the
/// largest, k = 1 the smallest. The time step needs one for every compressed point and the
/// elastic material one for every point, every step, where the closed form is far faster
/// than nalgebra's iterative `symmetric_eigenvalues` (`docs/decisions.md#closed-form-eigenvalues`).
/// Its error is of order ε |λ|_max, but of order √ε |λ|_max for an eigenvalue that nearly
/// coincides with another (acos is ill-conditioned at ±1): ample for a step length or a
/// failure threshold.
pub fn symmetric_extremes(c: &Mat3) -> (f64, f64) {
    let q = c.trace() / 3.0;
    let shifted = c - Mat3::identity() * q;
    let p = (shifted.norm_squared() / 6.0).sqrt();
    if p <= f64::EPSILON * q.abs() {
        return (q, q);
    }
    let cos_3phi = (0.5 * (shifted / p).determinant()).clamp(-1.0, 1.0);
    let phi = cos_3phi.acos() / 3.0;
    let largest = q + 2.0 * p * phi.cos();
    let smallest = q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
    (smallest, largest)
}

/// The Hughes–Winget rotation Q = (1 − ½Δt W)⁻¹ (1 + ½Δt W) of a spin W over Δt: exactly
/// orthogonal for skew W.
pub fn hughes_winget(w: &Mat3, dt: f64) -> Mat3 {
    // For skew W, 1 − ½ΔtW has eigenvalues 1 and 1 ± iθ: det = 1 + θ² ≥ 1, so the inverse
    // exists; it is written out as adj/det to need no fallible call.
    let a = Mat3::identity() - 0.5 * dt * w;
    let inverse = crate::fe::cofactor(&a).transpose() / a.determinant();
    inverse * (Mat3::identity() + 0.5 * dt * w)
}

/// The root of a decreasing function r on the bracket (lo, hi), r(lo) > 0 ≥ r(hi): Newton's
/// method from `start`, with bisection wherever the slope is not negative or a step would
/// leave the bracket, which every evaluation narrows. `eval(x)` gives (r(x), r′(x)). It stops
/// at |r| ≤ `tolerance`, at a bracket narrower than 1e-15 of its top, or after 100 steps, so
/// it converges at any rate and step: the return mappings' scalar equation.
pub(crate) fn decreasing_root(
    mut eval: impl FnMut(f64) -> (f64, f64),
    bracket: (f64, f64),
    start: f64,
    tolerance: f64,
) -> f64 {
    let (mut lo, mut hi) = bracket;
    let mut x = start;
    for _ in 0..100 {
        let (r, slope) = eval(x);
        if r > 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        if r.abs() <= tolerance || hi - lo <= 1e-15 * hi {
            break;
        }
        let newton = x - r / slope;
        x = if slope < 0.0 && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
    }
    x
}

/// Deviatoric part of a tensor.
#[inline]
pub fn deviator(a: &Mat3) -> Mat3 {
    a - Mat3::identity() * (a.trace() / 3.0)
}

/// Von Mises equivalent stress √(3/2 s:s).
pub fn von_mises(sigma: &Mat3) -> f64 {
    let s = deviator(sigma);
    (1.5 * s.dot(&s)).sqrt()
}

/// Pressure p = −tr σ / 3 (positive in compression).
pub fn pressure(sigma: &Mat3) -> f64 {
    -sigma.trace() / 3.0
}

impl Plastic {
    /// The temperature in a history (K); materials that do not track it are at 0 K in the
    /// flow stress, which only Johnson–Cook hardening reads.
    fn temperature(&self, history: &[f64]) -> f64 {
        match self.hardening {
            Hardening::JohnsonCook { .. } => history[TEMPERATURE],
            Hardening::Linear { .. } => 0.0,
        }
    }

    /// Flow stress at plastic strain `ep`, plastic strain rate `rate` and temperature `t`.
    pub fn flow_stress(&self, ep: f64, rate: f64, t: f64) -> f64 {
        match self.hardening {
            Hardening::Linear {
                yield_stress,
                tangent_modulus,
            } => {
                let e = self.elastic.youngs_modulus;
                yield_stress + e * tangent_modulus / (e - tangent_modulus) * ep
            }
            Hardening::JohnsonCook {
                a,
                b,
                n,
                c,
                m,
                melt_temperature,
                room_temperature,
                reference_strain_rate,
                ..
            } => {
                let strain = a + b * ep.max(0.0).powf(n);
                let rate_factor = 1.0 + c * (rate / reference_strain_rate).max(1.0).ln();
                let homologous = ((t - room_temperature) / (melt_temperature - room_temperature))
                    .clamp(0.0, 1.0);
                strain * rate_factor * (1.0 - homologous.powf(m))
            }
        }
    }

    /// Radial return (Simo & Hughes, Computational Inelasticity, Box 3.2) on the rotated
    /// stress with a strain increment `strain`. The consistency condition
    /// q_trial − 3μΔε̄ᵖ = σ_y(ε̄ᵖ + Δε̄ᵖ, Δε̄ᵖ/Δt, T) is solved by safeguarded Newton
    /// iteration (closed form for linear hardening); the temperature is taken at the start of
    /// the step and then advanced by the plastic work.
    fn update(&self, sigma: &mut Mat3, history: &mut [f64], strain: &Mat3, dt: f64) {
        self.elastic.add_elastic(sigma, strain);
        let (_, mu) = self.elastic.lame();
        let ep = history[PLASTIC_STRAIN];
        let temperature = self.temperature(history);
        let s = deviator(sigma);
        let q_trial = (1.5 * s.dot(&s)).sqrt();
        let yield_now = self.flow_stress(ep, 0.0, temperature);
        if q_trial <= yield_now {
            history[PLASTIC_STRAIN_RATE] = 0.0;
            return;
        }
        let residual =
            |dep: f64| q_trial - 3.0 * mu * dep - self.flow_stress(ep + dep, dep / dt, temperature);
        let dep = match self.hardening {
            Hardening::Linear {
                tangent_modulus, ..
            } => {
                let e = self.elastic.youngs_modulus;
                let h = e * tangent_modulus / (e - tangent_modulus);
                (q_trial - yield_now) / (3.0 * mu + h)
            }
            Hardening::JohnsonCook { .. } => decreasing_root(
                |dep| {
                    let (r, h) = (residual(dep), 1e-8 * dep.max(1e-12));
                    (r, (residual(dep + h) - r) / h)
                },
                (0.0, q_trial / (3.0 * mu)),
                (q_trial - yield_now) / (3.0 * mu),
                1e-12 * q_trial,
            ),
        };
        let scale = 1.0 - 3.0 * mu * dep / q_trial;
        let p = sigma.trace() / 3.0;
        *sigma = s * scale + Mat3::identity() * p;
        history[PLASTIC_STRAIN] = ep + dep;
        history[PLASTIC_STRAIN_RATE] = dep / dt;
        if let Hardening::JohnsonCook {
            specific_heat,
            taylor_quinney,
            ..
        } = self.hardening
        {
            let flow = q_trial - 3.0 * mu * dep;
            history[TEMPERATURE] +=
                taylor_quinney * flow * dep / (self.elastic.density * specific_heat);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The elastic material's variable is its largest principal stress now, where tensile:
    /// a rotated uniaxial tension raised in steps, then unloaded into compression, to 1e-12,
    /// and 0 once every principal stress is compressive.
    #[test]
    fn elastic_reports_its_principal_tension() {
        let steel = Material::Elastic(Elastic {
            density: 8000.0,
            youngs_modulus: 190e9,
            poisson_ratio: 0.3,
        });
        let axis = crate::Vec3::new(1.0, 2.0, 2.0) / 3.0;
        let stretch = axis * axis.transpose() * 1e-4;
        let mut sigma = Mat3::zeros();
        let mut history = [0.0];
        let (lambda, mu) = steel.elastic().lame();
        let mut strain = 0.0;
        for k in [1.0, 1.0, 1.0, -2.0, -3.0] {
            steel.constitutive(&mut sigma, &mut history, &(stretch * k), 1e-7);
            strain += 1e-4 * k;
            // Along the axis, λ + 2μ times the strain; across it, λ times it.
            let expected = (strain * (lambda + 2.0 * mu)).max(strain * lambda).max(0.0);
            let max = sigma.symmetric_eigenvalues().max();
            assert!(
                (history[0] - expected).abs() <= 1e-12 * (lambda + 2.0 * mu) * 3e-4,
                "{strain}: {history:?} against {expected}"
            );
            assert!((history[0] - max.max(0.0)).abs() <= 1e-3, "{max}");
        }
        assert_eq!(history[0], 0.0);
    }

    fn copper_jc() -> Plastic {
        Plastic {
            elastic: Elastic {
                density: 8960.0,
                youngs_modulus: 124e9,
                poisson_ratio: 0.34,
            },
            hardening: Hardening::JohnsonCook {
                a: 90e6,
                b: 292e6,
                n: 0.31,
                c: 0.025,
                m: 1.09,
                melt_temperature: 1356.0,
                room_temperature: 293.0,
                reference_strain_rate: 1.0,
                specific_heat: 383.0,
                taylor_quinney: 0.9,
            },
        }
    }

    /// Return mapping lands on the yield surface: after a plastic step the von Mises stress
    /// equals the flow stress at the new plastic strain and rate (to 1e-9 relative).
    #[test]
    fn radial_return_lands_on_yield_surface() {
        let m = Material::Plastic(copper_jc());
        let mut sigma = Mat3::zeros();
        let mut h = [0.0; 3];
        m.initial_history(&mut h, 293.0);
        let d = Mat3::new(1e4, 0.0, 0.0, 0.0, -0.5e4, 0.0, 0.0, 0.0, -0.5e4);
        for _ in 0..199 {
            m.update(&mut sigma, &mut h, &d, &Mat3::zeros(), 1e-7);
        }
        let start_temperature = h[2];
        m.update(&mut sigma, &mut h, &d, &Mat3::zeros(), 1e-7);
        let Material::Plastic(p) = m else {
            unreachable!()
        };
        assert!(h[0] > 0.1 && h[2] > start_temperature);
        // The flow stress of the step is evaluated at the start-of-step temperature.
        let q = von_mises(&sigma);
        let y = p.flow_stress(h[0], h[1], start_temperature);
        assert!((q - y).abs() / y < 1e-9, "q = {q}, y = {y}");
    }

    /// Adiabatic heating is exactly ΔT = Σ χ σ_y Δε̄ᵖ / (ρ c_v) with σ_y the flow stress the
    /// return mapping landed on (to 1e-12 relative over 300 steps).
    #[test]
    fn adiabatic_heating_is_the_plastic_work_fraction() {
        let p = copper_jc();
        let m = Material::Plastic(p);
        let mut sigma = Mat3::zeros();
        let mut h = [0.0; 3];
        m.initial_history(&mut h, 293.0);
        let d = Mat3::new(2e4, 3e3, 0.0, 3e3, -1e4, 0.0, 0.0, 0.0, -1e4);
        let mut expected = 293.0;
        for _ in 0..300 {
            let before = h[0];
            m.update(&mut sigma, &mut h, &d, &Mat3::zeros(), 1e-7);
            expected += 0.9 * von_mises(&sigma) * (h[0] - before) / (8960.0 * 383.0);
        }
        assert!(h[0] > 0.3);
        assert!(
            (h[2] - expected).abs() < 1e-12 * expected,
            "T = {}, expected {expected}",
            h[2]
        );
    }

    #[test]
    fn linear_hardening_uniaxial_tangent() {
        let e = Elastic {
            density: 8930.0,
            youngs_modulus: 117e9,
            poisson_ratio: 0.35,
        };
        let m = Material::Plastic(Plastic {
            elastic: e,
            hardening: Hardening::Linear {
                yield_stress: 400e6,
                tangent_modulus: 100e6,
            },
        });
        let mut sigma = Mat3::zeros();
        let mut h = [0.0; 3];
        // Strain-driven deviatoric path: the equivalent stress follows σ_y + H ε̄ᵖ exactly.
        let d = Mat3::new(1.0, 0.0, 0.0, 0.0, -0.5, 0.0, 0.0, 0.0, -0.5);
        for _ in 0..1000 {
            m.update(&mut sigma, &mut h, &d, &Mat3::zeros(), 1e-4);
        }
        let hmod = 117e9 * 100e6 / (117e9 - 100e6);
        let expected = 400e6 + hmod * h[0];
        assert!((von_mises(&sigma) - expected).abs() < 1e-9 * expected);
    }
}
