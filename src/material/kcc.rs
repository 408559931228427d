//! K&C concrete (KCC, Release III) with tensile and compressive damage tracked apart
//! (`docs/method.md#kcc`).
//!
//! # Equations
//!
//! Malvar, Crawford, Wesevich & Simons, "A plasticity concrete material model for DYNA3D",
//! Int. J. Impact Eng. 19 (1997) 847–873; the Release III card of LS-DYNA's
//! *MAT_CONCRETE_DAMAGE_REL3. Compression and pressure p positive, p = −tr σ / 3; the shear
//! measure is q = √(3 J₂).
//!
//! - Three strength surfaces on the compressive meridian, Δσᵢ(p) = a0ᵢ + p / (a1ᵢ + a2ᵢ p):
//!   maximum (m), yield (y), residual (r, a0 = 0). Below p = f′c/3 the maximum surface is the
//!   straight tensile meridian through the uniaxial tension point, 1.5 (p + f_t), over ψ(p)
//!   (below); it meets the formula at f′c/3 and reaches zero at the hydrostatic tensile
//!   strength p = −f_t. Below p = 0 the yield surface is the maximum one times
//!   Δσ_y(0)/Δσ_m(0), and the residual surface has no tensile strength. Neither is taken
//!   above the maximum surface (the generated yield surface's a0y = 0.2232 f′c would pass
//!   the maximum surface's 3 f_t at p = 0 for f′c above about 66 MPa, or for a low f_t).
//! - The current surface moves with the damage λ through η(λ) (a 13-point table, η = 1 at
//!   λ_m): Δσ = η (Δσ_m − Δσ_y) + Δσ_y for λ ≤ λ_m, η (Δσ_m − Δσ_r) + Δσ_r after.
//! - Third invariant: q = r′(θ, ψ) r_f Δσ(p / r_f) with the Willam–Warnke ratio r′
//!   (r′ = ψ on the tensile meridian, 1 on the compressive one) and ψ(p) = 1/2 for p ≤ 0,
//!   rising linearly to 1.5 (f′c/3 + f_t) / Δσ_m(f′c/3) at p = f′c/3 (1/2 + 3 f_t / (2 f′c)
//!   where Δσ_m(f′c/3) = f′c: the two branches of the surface meet exactly), then to 0.637 at the equal-biaxial
//!   point (f_bc = 1.15 f′c, p = 0.767 f′c), and held there. This ψ(p) is reconstructed, not
//!   read in a source: Release III's own law was not found.
//! - Rate: r_f is the dynamic increase factor of the effective strain rate √(2/3 D : D),
//!   tension (Malvar & Crawford 1998) for p ≤ 0, compression (CEB-FIP 1990) for p ≥ f′c/3,
//!   linear in p between (both continuous; their check values: `docs/decisions.md#kcc-dif`),
//!   each held past its rate limit, the fastest tests behind it ([`TENSION_RATE_LIMIT`],
//!   [`COMPRESSION_RATE_LIMIT`]; `docs/decisions.md#dif-rate-limits`).
//! - Damage: Δλ = Δε̄ᵖ / (r_f (1 + p / (r_f f_t))^b), b = b1 for p ≥ 0 and b2 for p < 0 (the
//!   bracket taken no lower than 0.01, as p cannot pass the cutoff); in hydrostatic tension
//!   (q/|p| < 0.1) the volumetric plastic strain at the tension cutoff adds
//!   Δλ = b3 f_d Δε_vᵖ, f_d = 1 − (q/|p|)/0.1 (k_d = 1: its value was not found).
//!   Increments under tension accumulate in λ_t, the others in λ_c; λ = λ_t + λ_c moves the
//!   surface. Damage is printed as δ = 2λ/(λ + λ_m), the LS-DYNA manual's formula: 0 intact,
//!   1 at the peak, and towards 2 as λ grows; a criterion of δ ≥ 2 would never fire
//!   (`docs/decisions.md#kcc-parameters`). δ_t and δ_c are the same of λ_t and λ_c: the
//!   tensile and compressive damage Wu et al. (2013; `docs/method.md#references`) track apart.
//! - Partially associative flow: the plastic potential q − ω r′ r_f Δσ(p / r_f) gives a
//!   dilatant plastic volumetric strain Δε_vᵖ = ω Δε̄ᵖ r′ d(r_f Δσ)/dp (ω = 0.5; ω = 1 is
//!   associative), which the equation of state sees (its strain is ε_v − ε_vᵖ). λ grows
//!   with the deviatoric Δε̄ᵖ only.
//! - Crack band (opt-in, [`CrackBand`], `docs/method.md#crack-band`): past the peak the plastic
//!   strain per unit of damage is stretched in proportion to the strength lost, so that a band
//!   of points of characteristic length h dissipates G_f in tension and G_c in compression per
//!   unit area at any h.
//! - Pressure from the tabulated compaction equation of state: p(ε_v) piecewise linear
//!   through ten points (ε_v = ln V/V₀ < 0 in compression), unloading from the most
//!   compressed state reached along that point's unloading bulk modulus; tension follows the
//!   unloading line down to the cutoff p = −r_f f_t (times η once past the peak, so that
//!   hydrostatic tension softens too).
//!
//! # Integration over a step
//!
//! Elastic predictor for the deviator, s* = sₙ + 2G Δe; pressure from the equation of state.
//! If q* exceeds the current surface at the trial Lode angle, one scalar equation for Δε̄ᵖ,
//! q* − 3G Δε̄ᵖ = r′ r_f Δσ(p(Δε̄ᵖ)/r_f, λ(Δε̄ᵖ)), with the dilatancy in p and the damage in
//! λ, solved inside a bracket by Newton's method (bisection when a step leaves it); the
//! deviator is then scaled radially.
//!
//! # Parameters from f′c (the Release III automatic generation, [`Kcc::from_strength`])
//!
//! - Maximum surface a0 = 0.2956 f′c, a1 = 0.4463, a2 = 0.0808/f′c; yield a0y = 0.2232 f′c,
//!   a1y = 0.625, a2y = 0.2575/f′c; residual a1f = 0.4417, a2f = 0.1183/f′c: read in public
//!   LS-DYNA decks of generated parameters (`docs/decisions.md#kcc-parameters`).
//! - f_t = 1.58 f′c^(2/3) with f′c in psi (3.83 MPa at 45.4 MPa), matched to four digits by
//!   a public deck.
//! - b1 = 1.6, b2 = 1.35, b3 = 1.15, ω = 0.5 and the η(λ) table (λ_m = 5.6e−5): the values of
//!   public decks, recalled as the generation's defaults, not confirmed in LS-DYNA's text.
//! - The equation of state: the 45.4 MPa sample of the LS-DYNA manual (as a public deck
//!   carries it), with its pressures and unloading moduli scaled by √(f′c / 45.4 MPa), which
//!   keeps E ∝ √f′c as ACI 318 has it. Its first slope is the elastic bulk modulus
//!   (15.67 GPa at 45.4 MPa); with ν = 0.16, E = 31.96 GPa (ACI's 57000 √f′c psi gives
//!   31.89 GPa).

use super::{decreasing_root, deviator, Elastic};
use crate::Mat3;

/// Number of η(λ) pairs.
pub const ETA_POINTS: usize = 13;
/// Number of points of the equation of state.
pub const EOS_POINTS: usize = 10;

/// KCC parameters (SI units).
#[derive(Clone, Debug, PartialEq)]
pub struct Kcc {
    /// Density, E (from the equation of state's first slope) and ν.
    pub elastic: Elastic,
    /// Unconfined compressive strength f′c (Pa).
    pub compressive_strength: f64,
    /// Tensile strength f_t (Pa).
    pub tensile_strength: f64,
    /// Maximum surface a0 (Pa), a1, a2 (1/Pa).
    pub max_surface: [f64; 3],
    /// Yield surface a0y (Pa), a1y, a2y (1/Pa).
    pub yield_surface: [f64; 3],
    /// Residual surface a1f, a2f (1/Pa).
    pub residual_surface: [f64; 2],
    /// Damage exponents b1 (compression), b2 (tension) and the volumetric factor b3.
    pub b: [f64; 3],
    /// Fractional dilatancy ω.
    pub omega: f64,
    /// λ of the η(λ) table, increasing.
    pub lambda: [f64; ETA_POINTS],
    /// η of the table.
    pub eta: [f64; ETA_POINTS],
    /// Volumetric strains ln V/V₀ of the equation of state, 0 then decreasing.
    pub eos_strain: [f64; EOS_POINTS],
    /// Pressures at them (Pa).
    pub eos_pressure: [f64; EOS_POINTS],
    /// Unloading bulk moduli at them (Pa).
    pub eos_unloading: [f64; EOS_POINTS],
    /// Whether the strength depends on the strain rate (the DIF).
    pub rate_effects: bool,
    /// The strain rates (1/s) past which the DIF is held at its value there, in tension and
    /// in compression: the formulas are fits to tests, and past the fastest tests they are
    /// extrapolations ([`TENSION_RATE_LIMIT`], [`COMPRESSION_RATE_LIMIT`]).
    pub rate_limits: [f64; 2],
    /// The crack-band regularization of the softening (none: the damage grows as the module
    /// docs' law has it at every size of point).
    pub crack_band: Option<CrackBand>,
}

/// The crack-band regularization of the softening (Bažant & Oh 1983): past the peak, a point
/// of characteristic length h takes k(h) times the law's plastic strain per unit of damage
/// where it has lost all its strength, and in proportion to the strength lost between,
/// dε̄ᵖ = (1 + (k − 1)(1 − η)) (dε̄ᵖ of the law), so that at its peak, where the points around a
/// band pass before the band forms, the law keeps its own shape. The energy per unit volume
/// the point then dissipates from the peak to zero stress is g₀ + (k − 1) g₁, with g₀ the
/// law's own and g₁ the same integral weighted by 1 − η ([`Kcc::softening_energy`]); k is
/// chosen so that it equals G/h, and a band h wide dissipates G per unit area at any h.
/// Tension (p < 0, and the b3 damage at the cutoff) takes G_f, compression G_c, or the law's
/// own softening where compression is not regularized.
#[derive(Clone, Debug, PartialEq)]
pub struct CrackBand {
    /// The fracture energy in tension G_f (J/m²).
    pub tension: f64,
    /// The fracture energy in compression G_c (J/m²); none: the law's own softening in
    /// compression (k = 1).
    pub compression: Option<f64>,
    /// [g₀, g₁] in uniaxial tension and in uniaxial compression (J/m³).
    pub density: [[f64; 2]; 2],
}

/// The smallest stretch k: a point so large that even k → 0 would dissipate more than G/h
/// past its peak loses its strength as fast as this allows (the crack band's snap-back limit).
pub const SMALLEST_STRETCH: f64 = 0.01;

impl CrackBand {
    /// The regularization of `kcc` with the fracture energies G_f (`tension`) and G_c
    /// (`compression`, J/m²; none: compression as the law has it); none where the law alone
    /// dissipates no finite energy past the peak (η does not fall back to 0).
    pub fn of(kcc: &Kcc, tension: f64, compression: Option<f64>) -> Option<CrackBand> {
        let density = [kcc.softening_energy(true)?, kcc.softening_energy(false)?];
        Some(CrackBand {
            tension,
            compression,
            density,
        })
    }

    /// The stretch k of the plastic strain per unit damage where the strength is all lost, in
    /// tension and in compression, at a point of characteristic length `length` (m).
    pub fn stretches(&self, length: f64) -> (f64, f64) {
        let k = |energy: f64, [g0, g1]: [f64; 2]| {
            (1.0 + (energy / length - g0) / g1).max(SMALLEST_STRETCH)
        };
        (
            k(self.tension, self.density[0]),
            self.compression.map_or(1.0, |g| k(g, self.density[1])),
        )
    }
}

/// The fracture energy in tension G_f = 73 f_cm^0.18 N/m (f_cm in MPa, here f′c) of the fib
/// Model Code 2010 (eq. 5.1-9), in J/m².
pub fn fracture_energy_of(fc: f64) -> f64 {
    73.0 * (fc / 1e6).powf(0.18)
}

/// The fracture energy in compression G_c = 8.8 √f′c N/mm (f′c in MPa) of Nakamura & Higai
/// (2001), from the post-peak energy of cylinders of several heights, in J/m².
pub fn compressive_fracture_energy_of(fc: f64) -> f64 {
    8.8e3 * (fc / 1e6).sqrt()
}

/// History layout.
const PLASTIC_STRAIN: usize = 0;
const PLASTIC_STRAIN_RATE: usize = 1;
const LAMBDA: usize = 2;
pub(super) const DAMAGE: usize = 3;
const TENSILE_DAMAGE: usize = 4;
const COMPRESSIVE_DAMAGE: usize = 5;
const LAMBDA_TENSION: usize = 6;
const LAMBDA_COMPRESSION: usize = 7;
const VOLUMETRIC_STRAIN: usize = 8;
const PLASTIC_VOLUMETRIC_STRAIN: usize = 9;
pub(super) const COMPACTION: usize = 10;
pub(super) const STRENGTH: usize = 11;
const RATE_FACTOR: usize = 12;

/// Names of the history variables, in history order.
pub(super) const VARIABLES: &[&str] = &[
    "plastic_strain",
    "plastic_strain_rate",
    "lambda",
    "damage",
    "tensile_damage",
    "compressive_damage",
    "lambda_tension",
    "lambda_compression",
    "volumetric_strain",
    "plastic_volumetric_strain",
    "compaction",
    "strength",
    "rate_factor",
];

/// The reference f′c of the equation-of-state sample (Pa).
const EOS_REFERENCE_STRENGTH: f64 = 45.4e6;
/// f′c₀ of the DIF formulas (Pa).
const DIF_REFERENCE_STRENGTH: f64 = 10e6;
/// The strain rate (1/s) past which the tensile DIF is held: the fastest test in the data
/// Malvar & Ross fitted their formula to (ACI Mater. J. 95(6), 1998: a DIF of about 7 at the
/// highest reported experimental strain rate, 157 /s).
pub const TENSION_RATE_LIMIT: f64 = 157.0;
/// The strain rate (1/s) past which the compressive DIF is held: the upper end of the range
/// the CEB-FIP relation is given for (30 to 300 /s for its cube-root branch, fib Model Code
/// 2010, §5.1.11.2).
pub const COMPRESSION_RATE_LIMIT: f64 = 300.0;

/// The dynamic increase factor in compression (CEB-FIP 1990) at strain rate `rate` (1/s).
pub fn dif_compression(rate: f64, fc: f64) -> f64 {
    let static_rate = 30e-6;
    let alpha = 1.0 / (5.0 + 9.0 * fc / DIF_REFERENCE_STRENGTH);
    let ratio = (rate / static_rate).max(1.0);
    if rate <= 30.0 {
        ratio.powf(1.026 * alpha)
    } else {
        let gamma = 10f64.powf(6.156 * alpha - 2.0);
        gamma * ratio.cbrt()
    }
}

/// The dynamic increase factor in tension (Malvar & Crawford 1998) at strain rate `rate`.
pub fn dif_tension(rate: f64, fc: f64) -> f64 {
    let static_rate = 1e-6;
    let delta = 1.0 / (1.0 + 8.0 * fc / DIF_REFERENCE_STRENGTH);
    let ratio = (rate / static_rate).max(1.0);
    if rate <= 1.0 {
        ratio.powf(delta)
    } else {
        let beta = 10f64.powf(6.0 * delta - 2.0);
        beta * ratio.cbrt()
    }
}

/// Piecewise-linear interpolation in a table with increasing `xs`, constant outside.
fn interpolate(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    if x <= xs[0] {
        return ys[0];
    }
    for k in 1..xs.len() {
        if x <= xs[k] {
            let t = (x - xs[k - 1]) / (xs[k] - xs[k - 1]);
            return ys[k - 1] + t * (ys[k] - ys[k - 1]);
        }
    }
    ys[xs.len() - 1]
}

impl Kcc {
    /// The Release III parameters generated from f′c (module docs give the sources), with
    /// density `density`.
    pub fn from_strength(fc: f64, density: f64) -> Self {
        let psi = 6894.757;
        let ft = 1.58 * (fc / psi).powf(2.0 / 3.0) * psi;
        let scale = (fc / EOS_REFERENCE_STRENGTH).sqrt();
        let eos_pressure = [
            0.0, 23.5036, 51.23785, 82.2626, 156.2989, 235.7411, 334.4562, 511.6733, 2987.307,
            4569.1,
        ]
        .map(|p| p * 1e6 * scale);
        let mut eos_unloading = [
            15669.07, 15669.07, 15888.43, 16687.55, 19852.71, 23033.53, 26198.68, 28596.04,
            64337.18, 78345.33,
        ]
        .map(|k| k * 1e6 * scale);
        // The sample's K1 = 15669.07 MPa rounds its first slope, 23.5036 / 0.0015 =
        // 15669.067 MPa; the slope itself is the elastic bulk modulus.
        let first_slope = eos_pressure[1] / 0.0015;
        eos_unloading[0] = first_slope;
        eos_unloading[1] = first_slope;
        let nu = 0.16;
        Kcc {
            elastic: Elastic {
                density,
                youngs_modulus: 3.0 * eos_unloading[0] * (1.0 - 2.0 * nu),
                poisson_ratio: nu,
            },
            compressive_strength: fc,
            tensile_strength: ft,
            max_surface: [0.2956 * fc, 0.4463, 0.0808 / fc],
            yield_surface: [0.2232 * fc, 0.625, 0.2575 / fc],
            residual_surface: [0.4417, 0.1183 / fc],
            b: [1.6, 1.35, 1.15],
            omega: 0.5,
            lambda: [
                0.0, 8e-6, 2.4e-5, 4e-5, 5.6e-5, 7.2e-5, 8.8e-5, 3.2e-4, 5.2e-4, 5.7e-4, 1.0, 10.0,
                1e10,
            ],
            eta: [
                0.0, 0.85, 0.97, 0.99, 1.0, 0.99, 0.97, 0.5, 0.1, 0.0, 0.0, 0.0, 0.0,
            ],
            eos_strain: [
                0.0, -0.0015, -0.0043, -0.0101, -0.0305, -0.0513, -0.0726, -0.0943, -0.174, -0.208,
            ],
            eos_pressure,
            eos_unloading,
            rate_effects: true,
            rate_limits: [TENSION_RATE_LIMIT, COMPRESSION_RATE_LIMIT],
            crack_band: None,
        }
    }

    /// The energy per unit volume the law dissipates (σ : dεᵖ, static, no crack band) from the
    /// peak to zero stress under uniaxial stress, in tension or in compression, and the same
    /// integral weighted by the strength lost, 1 − η (J/m³): along λ from λ_m to the first λ
    /// past it where η is 0, the uniaxial stress σ(λ) on the current surface (the tensile
    /// meridian in tension, the compressive one in compression) and dε̄ᵖ = (1 + p/f_t)^b dλ,
    /// with the dilatancy's work −p dε_vᵖ. None if η never falls back to 0 (the softening
    /// then never ends).
    pub fn softening_energy(&self, tension: bool) -> Option<[f64; 2]> {
        let m = self.lambda_m();
        let end = (0..ETA_POINTS)
            .find(|&k| self.lambda[k] > m && self.eta[k] == 0.0)
            .map(|k| self.lambda[k])?;
        let (fc, ft) = (self.compressive_strength, self.tensile_strength);
        let sign = if tension { -1.0 } else { 1.0 };
        let cos3 = if tension { 1.0 } else { -1.0 };
        // σ − r′ Δσ(p, λ) with p = ±σ/3 rises through 0 once in [0, 2 max(f′c, f_t)].
        let stress = |lambda: f64| {
            let excess = |s: f64| {
                let p = sign * s / 3.0;
                s - willam_warnke(cos3, self.psi(p)) * self.surface_at(p, lambda)
            };
            let (mut lo, mut hi) = (0.0, 2.0 * fc.max(ft));
            for _ in 0..80 {
                let mid = 0.5 * (lo + hi);
                if excess(mid) > 0.0 {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            0.5 * (lo + hi)
        };
        let rate = |lambda: f64| {
            let s = stress(lambda);
            let p = sign * s / 3.0;
            let exponent = if p >= 0.0 { self.b[0] } else { self.b[1] };
            let strain = (1.0 + p / ft).max(0.01).powf(exponent);
            let h = 1e-2 * fc;
            let lode = willam_warnke(cos3, self.psi(p));
            let slope = lode * (self.surface_at(p + h, lambda) - self.surface_at(p - h, lambda))
                / (2.0 * h);
            strain * (s - p * self.omega * slope.max(0.0))
        };
        // Simpson's rule over each segment of the table between λ_m and the end.
        let mut knots: Vec<f64> = self
            .lambda
            .iter()
            .copied()
            .filter(|&l| l > m && l < end)
            .collect();
        knots.insert(0, m);
        knots.push(end);
        let steps = 64;
        let mut energy = [0.0; 2];
        for w in knots.windows(2) {
            let h = (w[1] - w[0]) / steps as f64;
            for k in 0..=steps {
                let weight = if k == 0 || k == steps {
                    1.0
                } else if k % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                let lambda = w[0] + k as f64 * h;
                let r = weight * rate(lambda) * h / 3.0;
                energy[0] += r;
                energy[1] += r * (1.0 - self.eta_of(lambda));
            }
        }
        Some(energy)
    }

    /// λ_m: the first λ of the table where η reaches its largest value.
    pub fn lambda_m(&self) -> f64 {
        let mut best = 0;
        for k in 1..ETA_POINTS {
            if self.eta[k] > self.eta[best] {
                best = k;
            }
        }
        self.lambda[best]
    }

    /// η(λ).
    pub fn eta_of(&self, lambda: f64) -> f64 {
        interpolate(&self.lambda, &self.eta, lambda)
    }

    /// The printed damage δ = 2λ/(λ + λ_m).
    pub fn damage_of(&self, lambda: f64) -> f64 {
        let m = self.lambda_m();
        2.0 * lambda / (lambda + m)
    }

    /// ψ(p), the ratio of the tensile to the compressive meridian (module docs).
    pub fn psi(&self, p: f64) -> f64 {
        self.psi_with(p, &self.constants())
    }

    /// What the surfaces read of the parameters alone, computed once for an update (its
    /// return evaluates the surfaces a dozen times).
    fn constants(&self) -> Constants {
        let fc = self.compressive_strength;
        let psi_uniaxial = self.uniaxial_meridian_ratio().clamp(0.5, 1.0);
        let biaxial_strength = 1.15 * fc;
        let p_biaxial = 2.0 / 3.0 * biaxial_strength;
        let psi_biaxial = (biaxial_strength / self.max_formula(p_biaxial)).clamp(psi_uniaxial, 1.0);
        let mut constants = Constants {
            lambda_m: self.lambda_m(),
            psi_uniaxial,
            psi_biaxial,
            p_biaxial,
            max_at_zero: 0.0,
        };
        constants.max_at_zero = self.max_with(0.0, &constants).1;
        constants
    }

    /// ψ(p) with the constants `c` of [`Kcc::constants`].
    fn psi_with(&self, p: f64, c: &Constants) -> f64 {
        let fc = self.compressive_strength;
        let (at_uniaxial, at_biaxial) = (c.psi_uniaxial, c.psi_biaxial);
        if p <= 0.0 {
            0.5
        } else if p <= fc / 3.0 {
            0.5 + (at_uniaxial - 0.5) * p / (fc / 3.0)
        } else if p <= c.p_biaxial {
            at_uniaxial + (at_biaxial - at_uniaxial) * (p - fc / 3.0) / (c.p_biaxial - fc / 3.0)
        } else {
            at_biaxial
        }
    }

    /// ψ at p = f′c/3: the ratio at which the tensile meridian 1.5 (p + f_t) over ψ meets the
    /// formula there exactly (0.5 + 1.5 f_t / f′c where the formula passes through f′c). A
    /// usable parameter set keeps it in [½, 1) (checked when a scenario loads).
    pub fn uniaxial_meridian_ratio(&self) -> f64 {
        let fc = self.compressive_strength;
        1.5 * (fc / 3.0 + self.tensile_strength) / self.max_formula(fc / 3.0)
    }

    fn max_formula(&self, p: f64) -> f64 {
        let [a0, a1, a2] = self.max_surface;
        a0 + p / (a1 + a2 * p)
    }

    /// The maximum surface Δσ_m(p) on the compressive meridian (static).
    pub fn max_surface_at(&self, p: f64) -> f64 {
        self.max_with(p, &self.constants()).1
    }

    /// ψ(p) and the maximum surface Δσ_m(p), with the constants `c`.
    fn max_with(&self, p: f64, c: &Constants) -> (f64, f64) {
        let (fc, ft) = (self.compressive_strength, self.tensile_strength);
        let psi = self.psi_with(p, c);
        let max = if p >= fc / 3.0 {
            self.max_formula(p)
        } else {
            (1.5 * (p + ft) / psi).max(0.0)
        };
        (psi, max)
    }

    /// The yield surface Δσ_y(p) (static), never above the maximum surface.
    pub fn yield_surface_at(&self, p: f64) -> f64 {
        let c = self.constants();
        self.yield_with(p, self.max_with(p, &c).1, &c)
    }

    /// The yield surface at p where the maximum surface is `max`, with the constants `c`.
    fn yield_with(&self, p: f64, max: f64, c: &Constants) -> f64 {
        let [a0, a1, a2] = self.yield_surface;
        if p >= 0.0 {
            (a0 + p / (a1 + a2 * p)).min(max)
        } else {
            max * (a0 / c.max_at_zero).min(1.0)
        }
    }

    /// The residual surface Δσ_r(p) (static), never above the maximum surface.
    pub fn residual_surface_at(&self, p: f64) -> f64 {
        self.residual_with(p, self.max_surface_at(p))
    }

    /// The residual surface at p where the maximum surface is `max`.
    fn residual_with(&self, p: f64, max: f64) -> f64 {
        let [a1, a2] = self.residual_surface;
        if p > 0.0 {
            (p / (a1 + a2 * p)).min(max)
        } else {
            0.0
        }
    }

    /// The current surface Δσ(p, λ) on the compressive meridian, static.
    pub fn surface_at(&self, p: f64, lambda: f64) -> f64 {
        self.surface_with(p, lambda, &self.constants()).1
    }

    /// ψ(p) and the current surface Δσ(p, λ), with the constants `c`.
    fn surface_with(&self, p: f64, lambda: f64, c: &Constants) -> (f64, f64) {
        let eta = self.eta_of(lambda);
        let (psi, m) = self.max_with(p, c);
        let surface = if lambda <= c.lambda_m {
            let y = self.yield_with(p, m, c);
            eta * (m - y) + y
        } else {
            let r = self.residual_with(p, m);
            eta * (m - r) + r
        };
        (psi, surface)
    }

    /// The dynamic increase factor at pressure p and effective strain rate `rate`.
    pub fn rate_factor(&self, p: f64, rate: f64) -> f64 {
        if !self.rate_effects {
            return 1.0;
        }
        let fc = self.compressive_strength;
        let [tension_limit, compression_limit] = self.rate_limits;
        let t = || dif_tension(rate.min(tension_limit), fc);
        let c = || dif_compression(rate.min(compression_limit), fc);
        if p <= 0.0 {
            t()
        } else if p >= fc / 3.0 {
            c()
        } else {
            let (t, c) = (t(), c());
            t + (c - t) * p / (fc / 3.0)
        }
    }

    /// The pressure of the equation of state at volumetric strain `ev` with the most
    /// compressed strain reached `compaction` (≤ 0, updated on loading), before the cutoff,
    /// and the unloading modulus there.
    pub fn eos(&self, ev: f64, compaction: &mut f64) -> (f64, f64) {
        let (xs, ps, ks) = (&self.eos_strain, &self.eos_pressure, &self.eos_unloading);
        let loading = |e: f64| -> f64 {
            // The curve in compression (e < 0), extended past its last point by the last slope.
            let n = EOS_POINTS;
            for k in 1..n {
                if e >= xs[k] {
                    let t = (e - xs[k - 1]) / (xs[k] - xs[k - 1]);
                    return ps[k - 1] + t * (ps[k] - ps[k - 1]);
                }
            }
            let slope = (ps[n - 1] - ps[n - 2]) / (xs[n - 2] - xs[n - 1]);
            ps[n - 1] + slope * (xs[n - 1] - e)
        };
        if ev < *compaction {
            *compaction = ev;
        }
        let c = *compaction;
        let k_unload = {
            // The unloading modulus at the most compressed point, interpolated in the table.
            let mut k = ks[0];
            for j in 1..EOS_POINTS {
                if c <= xs[j - 1] {
                    let t = ((c - xs[j - 1]) / (xs[j] - xs[j - 1])).clamp(0.0, 1.0);
                    k = ks[j - 1] + t * (ks[j] - ks[j - 1]);
                }
            }
            k
        };
        if ev <= c {
            (loading(ev), k_unload)
        } else {
            (loading(c) - k_unload * (ev - c), k_unload)
        }
    }

    /// The elastic bulk and shear moduli (Pa).
    pub fn moduli(&self) -> (f64, f64) {
        let (lambda, mu) = self.elastic.lame();
        (lambda + 2.0 / 3.0 * mu, mu)
    }

    /// The unloading bulk modulus at the compaction reached + 4/3 G (Pa).
    pub fn wave_modulus(&self, history: &[f64]) -> f64 {
        let mut compaction = history[COMPACTION];
        let (_, k_unload) = self.eos(compaction, &mut compaction);
        k_unload + 4.0 / 3.0 * self.moduli().1
    }

    /// The current strength (the surface radius q at the point's pressure and Lode angle, Pa).
    pub fn flow_stress(&self, history: &[f64]) -> f64 {
        history[STRENGTH]
    }

    /// Advances the (already rotated) Cauchy stress and the history by the strain increment
    /// `strain` over `dt` (module docs) at a point of characteristic length `length` (m; none:
    /// the law without its crack band, as at a material point).
    pub fn update(
        &self,
        sigma: &mut Mat3,
        history: &mut [f64],
        strain: &Mat3,
        dt: f64,
        length: Option<f64>,
    ) {
        // The crack band's factors on the damage rate past the peak, at the strength lost at
        // the start of the step (1 without it).
        let (scale_tension, scale_compression) = match (&self.crack_band, length) {
            (Some(band), Some(h)) => {
                let (k_tension, k_compression) = band.stretches(h);
                let lost = 1.0 - self.eta_of(history[LAMBDA]);
                (
                    1.0 / (1.0 + (k_tension - 1.0) * lost),
                    1.0 / (1.0 + (k_compression - 1.0) * lost),
                )
            }
            _ => (1.0, 1.0),
        };
        let (_, g) = self.moduli();
        let constants = self.constants();
        let lambda_m = constants.lambda_m;
        let ft = self.tensile_strength;
        let s_trial = deviator(sigma) + 2.0 * g * deviator(strain);
        let q_trial = (1.5 * s_trial.dot(&s_trial)).sqrt();
        history[VOLUMETRIC_STRAIN] += strain.trace();
        let rate = if dt > 0.0 {
            (2.0 / 3.0 * strain.dot(strain)).sqrt() / dt
        } else {
            0.0
        };
        // The Lode angle of the trial deviator: cos 3θ = (3√3/2) J₃ / J₂^(3/2).
        let j2 = 0.5 * s_trial.dot(&s_trial);
        let cos3 = if j2 > 0.0 {
            (1.5 * 3f64.sqrt() * s_trial.determinant() / j2.powf(1.5)).clamp(-1.0, 1.0)
        } else {
            1.0
        };
        let lode = Lode::of(cos3);
        let ev = history[VOLUMETRIC_STRAIN];
        let ep_v0 = history[PLASTIC_VOLUMETRIC_STRAIN];
        let (lambda_t0, lambda_c0) = (history[LAMBDA_TENSION], history[LAMBDA_COMPRESSION]);
        let lambda0 = lambda_t0 + lambda_c0;
        // What the return holds fixed: the pressure of the trial strain (total ε_v, the last
        // ε_vᵖ), its rate factor, and the flow direction's volumetric part r′ dΔσ/dp there,
        // as a central difference over ±1 % of f′c (the maximum surface has a kink at f′c/3;
        // a secant keeps the dilatancy, and so the response, continuous across it).
        let (p_trial, _) = self.eos(ev - ep_v0, &mut history[COMPACTION].clone());
        let rf = self.rate_factor(p_trial, rate);
        let slope = {
            let h = 1e-2 * self.compressive_strength;
            let surface = |p: f64| rf * self.surface_with(p / rf, lambda0, &constants).1;
            let ratio = lode.ratio(self.psi_with(p_trial / rf, &constants));
            ratio * (surface(p_trial + h) - surface(p_trial - h)) / (2.0 * h)
        };
        let at = |dp: f64| {
            let mut compaction = history[COMPACTION];
            let dilatancy = self.omega * dp * slope.max(0.0);
            let (p, k_unload) = self.eos(ev - ep_v0 - dilatancy, &mut compaction);
            let bracket = (1.0 + p / (rf * ft)).max(0.01);
            let (exponent, scale) = if p >= 0.0 {
                (self.b[0], scale_compression)
            } else {
                (self.b[1], scale_tension)
            };
            let d_lambda = soften(lambda0, dp / (rf * bracket.powf(exponent)), scale, lambda_m);
            let (psi, surface) = self.surface_with(p / rf, lambda0 + d_lambda, &constants);
            Returned {
                q: lode.ratio(psi) * rf * surface,
                p,
                d_lambda,
                dilatancy,
                compaction,
                k_unload,
            }
        };
        let elastic = at(0.0);
        let q0 = elastic.q;
        let dp = if q_trial <= q0 {
            0.0
        } else {
            let residual = |dp: f64| q_trial - 3.0 * g * dp - at(dp).q;
            decreasing_root(
                |dp| {
                    let (r, h) = (residual(dp), 1e-7 * dp.max(1e-12));
                    (r, (residual(dp + h) - r) / h)
                },
                (0.0, q_trial / (3.0 * g)),
                (q_trial - q0) / (3.0 * g),
                1e-12 * q_trial,
            )
        };
        let Returned {
            q,
            mut p,
            d_lambda,
            dilatancy,
            compaction,
            k_unload,
        } = if dp == 0.0 { elastic } else { at(dp) };
        let s = if dp > 0.0 && q_trial > 0.0 {
            s_trial * (q / q_trial)
        } else {
            s_trial
        };
        let mut ep_v = ep_v0 + dilatancy;
        let mut d_lambda_t = if p < 0.0 { d_lambda } else { 0.0 };
        let d_lambda_c = d_lambda - d_lambda_t;
        // The tension cutoff: beyond it the volumetric strain is plastic, and near the
        // hydrostatic axis it damages through b3.
        let lambda_now = lambda0 + d_lambda;
        let eta = self.eta_of(lambda_now);
        let cutoff = -rf * ft * if lambda_now > lambda_m { eta } else { 1.0 };
        if p < cutoff {
            let excess = (cutoff - p) / k_unload;
            ep_v += excess;
            p = cutoff;
            let ratio = if p != 0.0 { q / p.abs() } else { 0.0 };
            if ratio < 0.1 {
                let volumetric = self.b[2] * (1.0 - ratio / 0.1) * excess;
                d_lambda_t += soften(lambda_now, volumetric, scale_tension, lambda_m);
            }
        }
        let lambda_t = lambda_t0 + d_lambda_t;
        let lambda_c = lambda_c0 + d_lambda_c;
        let lambda = lambda_t + lambda_c;
        *sigma = s - Mat3::identity() * p;
        history[PLASTIC_STRAIN] += dp;
        history[PLASTIC_STRAIN_RATE] = if dt > 0.0 { dp / dt } else { 0.0 };
        history[LAMBDA] = lambda;
        history[LAMBDA_TENSION] = lambda_t;
        history[LAMBDA_COMPRESSION] = lambda_c;
        history[DAMAGE] = self.damage_of(lambda);
        history[TENSILE_DAMAGE] = self.damage_of(lambda_t);
        history[COMPRESSIVE_DAMAGE] = self.damage_of(lambda_c);
        history[PLASTIC_VOLUMETRIC_STRAIN] = ep_v;
        history[COMPACTION] = compaction;
        history[RATE_FACTOR] = rf;
        let (psi, surface) = self.surface_with(p / rf, lambda, &constants);
        history[STRENGTH] = lode.ratio(psi) * rf * surface;
    }
}

/// The damage increment `d_lambda` of the law from λ = `lambda`, with its part past the peak
/// λ_m = `peak` taken `scale` times (the crack band; before the peak the hardening is the
/// law's own).
fn soften(lambda: f64, d_lambda: f64, scale: f64, peak: f64) -> f64 {
    if scale == 1.0 {
        // The law itself, to the last bit.
        return d_lambda;
    }
    let before = (peak - lambda).clamp(0.0, d_lambda);
    before + scale * (d_lambda - before)
}

/// The state a trial plastic strain increment returns to.
#[derive(Clone, Copy)]
struct Returned {
    /// The surface q at the end pressure and damage (Pa).
    q: f64,
    /// The pressure (Pa).
    p: f64,
    /// The damage increment.
    d_lambda: f64,
    /// The dilatant plastic volumetric strain.
    dilatancy: f64,
    /// The most compressed volumetric strain reached.
    compaction: f64,
    /// The unloading bulk modulus there (Pa).
    k_unload: f64,
}

/// The Willam–Warnke ratio r′ of the meridian at Lode angle θ (cos 3θ = `cos3`; 1 on the
/// tensile meridian, −1 on the compressive one) to the compressive meridian, for a ratio ψ
/// of the tensile to the compressive meridian in [½, 1].
pub fn willam_warnke(cos3: f64, psi: f64) -> f64 {
    Lode::of(cos3).ratio(psi)
}

/// The Lode angle's part of [`willam_warnke`], cos θ, computed once for a deviator.
#[derive(Clone, Copy)]
struct Lode(f64);

impl Lode {
    /// At cos 3θ = `cos3`.
    fn of(cos3: f64) -> Lode {
        // θ from the tensile meridian: cos 3θ = 1 at θ = 0, −1 at θ = 60°.
        let theta = cos3.clamp(-1.0, 1.0).acos() / 3.0;
        Lode(theta.cos())
    }

    /// The ratio r′ for a ratio ψ of the tensile to the compressive meridian.
    fn ratio(self, psi: f64) -> f64 {
        let psi = psi.clamp(0.5, 1.0);
        let c = self.0;
        let a = 1.0 - psi * psi;
        let num = 2.0 * a * c
            + (2.0 * psi - 1.0)
                * (4.0 * a * c * c + 5.0 * psi * psi - 4.0 * psi)
                    .max(0.0)
                    .sqrt();
        let den = 4.0 * a * c * c + (1.0 - 2.0 * psi).powi(2);
        if den > 0.0 {
            num / den
        } else {
            1.0
        }
    }
}

/// What the surfaces read of the parameters alone ([`Kcc::constants`]).
#[derive(Clone, Copy)]
struct Constants {
    /// λ_m ([`Kcc::lambda_m`]).
    lambda_m: f64,
    /// ψ at p = f′c/3, clamped to [½, 1].
    psi_uniaxial: f64,
    /// ψ at the biaxial point, clamped to [ψ at f′c/3, 1].
    psi_biaxial: f64,
    /// The biaxial point's pressure, ⅔ · 1.15 f′c (Pa).
    p_biaxial: f64,
    /// The maximum surface at p = 0 (Pa).
    max_at_zero: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The DIF formulas against the LS-DYNA manual's sample curve for f′c = 45.4 MPa
    /// (compression 1.027, 1.081, 1.138, 1.198, 1.261, 1.328, 1.36 at 1e−4 … 30 /s; tension
    /// 1.063, 1.202, 1.446, 2.085, 3.114, 6.71 at 1e−5, 1e−3, 1, 3, 10, 100 /s) to 0.2 %; the
    /// check values at f′c = 45 MPa of `docs/decisions.md#kcc-dif` to their last digit
    /// (± 0.005): compression 2.04 at 100 /s, tension 1.45 at 1 /s and 6.74 at 100 /s (a target
    /// of 1.27 in compression at 1 /s does not follow from the formula, which gives 1.2647; the
    /// manual's curve has 1.261 at 45.4 MPa); both laws continuous at their breakpoints to 1e-3.
    #[test]
    fn dif_values_and_continuity() {
        let manual = 45.4e6;
        let compression = [
            (1e-4, 1.027),
            (1e-3, 1.081),
            (1e-2, 1.138),
            (0.1, 1.198),
            (1.0, 1.261),
            (10.0, 1.328),
            (30.0, 1.36),
        ];
        let tension = [
            (1e-5, 1.063),
            (1e-3, 1.202),
            (1.0, 1.446),
            (3.0, 2.085),
            (10.0, 3.114),
            (100.0, 6.71),
        ];
        for (rate, expected) in compression {
            let got = dif_compression(rate, manual);
            assert!(
                (got / expected - 1.0).abs() < 2e-3,
                "{rate}: {got} against {expected}"
            );
        }
        for (rate, expected) in tension {
            let got = dif_tension(rate, manual);
            assert!(
                (got / expected - 1.0).abs() < 2e-3,
                "{rate}: {got} against {expected}"
            );
        }
        let fc = 45e6;
        for (got, expected) in [
            (dif_compression(100.0, fc), 2.04),
            (dif_tension(1.0, fc), 1.45),
            (dif_tension(100.0, fc), 6.74),
        ] {
            assert!((got - expected).abs() <= 5e-3, "{got} against {expected}");
        }
        for (below, above) in [
            (
                dif_compression(30.0, fc),
                dif_compression(30.0 * (1.0 + 1e-12), fc),
            ),
            (dif_tension(1.0, fc), dif_tension(1.0 + 1e-12, fc)),
        ] {
            assert!((below - above).abs() < 1e-3, "{below} against {above}");
        }
        assert_eq!(dif_compression(1e-6, fc), 1.0);
        assert_eq!(dif_tension(1e-7, fc), 1.0);
    }

    /// Past its rate limit each DIF is held at its value there (157 /s in tension, 300 /s in
    /// compression by default), below it the formula stands, and a limit can be moved.
    #[test]
    fn dif_is_held_past_the_rate_limits() {
        let mut k = Kcc::from_strength(48e6, 2300.0);
        let fc = k.compressive_strength;
        let compressed = fc / 3.0;
        for rate in [1e-3, 1.0, 100.0, 150.0] {
            assert_eq!(k.rate_factor(-1e6, rate), dif_tension(rate, fc));
            assert_eq!(k.rate_factor(compressed, rate), dif_compression(rate, fc));
        }
        let held = dif_tension(TENSION_RATE_LIMIT, fc);
        let held_c = dif_compression(COMPRESSION_RATE_LIMIT, fc);
        for rate in [TENSION_RATE_LIMIT, 1e3, 1e5, 1e8] {
            assert_eq!(k.rate_factor(-1e6, rate), held);
        }
        for rate in [COMPRESSION_RATE_LIMIT, 1e3, 1e5] {
            assert_eq!(k.rate_factor(compressed, rate), held_c);
        }
        assert!(held > dif_tension(150.0, fc) && dif_tension(1e4, fc) > 3.0 * held);
        k.rate_limits = [1e4, 1e4];
        assert_eq!(k.rate_factor(-1e6, 1e5), dif_tension(1e4, fc));
        assert_eq!(k.rate_factor(compressed, 1e5), dif_compression(1e4, fc));
    }

    /// The equation of state's first segment has the elastic bulk modulus (from E and ν) as
    /// its slope, in loading and in tension (1e-12), passes through its table points, and
    /// unloads along the table's modulus from the most compressed point reached.
    #[test]
    fn eos_starts_with_the_elastic_bulk_modulus() {
        let k = Kcc::from_strength(45.4e6, 2300.0);
        let (bulk, _) = k.moduli();
        let mut compaction = 0.0;
        let (p, _) = k.eos(-1e-4, &mut compaction);
        assert!((p / (bulk * 1e-4) - 1.0).abs() < 1e-12, "{p}");
        let (p, _) = k.eos(2e-5, &mut compaction);
        assert!((p / (-bulk * 2e-5) - 1.0).abs() < 1e-12, "{p}");
        // Compact to the third point, then unload by 1e-4 along the third unloading modulus.
        let mut compaction = 0.0;
        let (p3, _) = k.eos(-0.0043, &mut compaction);
        assert!((p3 / k.eos_pressure[2] - 1.0).abs() < 1e-12);
        let (p, ku) = k.eos(-0.0042, &mut compaction);
        assert!((ku / k.eos_unloading[2] - 1.0).abs() < 1e-12);
        assert!(((p3 - p) / (ku * 1e-4) - 1.0).abs() < 1e-9);
    }

    /// The generated maximum surface passes through the uniaxial compression point
    /// (p = f′c/3, q = f′c) and, on the tensile meridian, through uniaxial tension
    /// (p = −f_t/3, q = f_t); it is continuous at f′c/3; the yield surface lies below it and
    /// the residual surface below it for p > 0.
    #[test]
    fn surfaces_pass_through_the_uniaxial_points() {
        let k = Kcc::from_strength(45.4e6, 2300.0);
        let (fc, ft) = (k.compressive_strength, k.tensile_strength);
        assert!((k.max_surface_at(fc / 3.0) / fc - 1.0).abs() < 1e-3);
        let below = k.max_surface_at(fc / 3.0 * (1.0 - 1e-12));
        assert!((below / k.max_surface_at(fc / 3.0) - 1.0).abs() < 1e-3);
        let tensile = willam_warnke(1.0, k.psi(-ft / 3.0)) * k.max_surface_at(-ft / 3.0);
        assert!((tensile / ft - 1.0).abs() < 1e-12, "{tensile} against {ft}");
        assert!((ft - 3.8270e6).abs() < 1e3, "f_t = {ft}");
        // The surfaces nest for every strength, and for a tensile strength half the
        // generated one (where the generated yield surface alone would pass the maximum).
        for fc in [20e6, 45.4e6, 80e6, 120e6] {
            for ft_scale in [1.0, 0.5] {
                let mut k = Kcc::from_strength(fc, 2300.0);
                k.tensile_strength *= ft_scale;
                let ft = k.tensile_strength;
                for i in 0..=400 {
                    let p = -ft + i as f64 * 0.025 * fc;
                    let max = k.max_surface_at(p);
                    assert!(k.yield_surface_at(p) <= max, "f′c {fc}, p = {p}");
                    assert!(k.residual_surface_at(p) <= max, "f′c {fc}, p = {p}");
                    assert!((0.5..=1.0).contains(&k.psi(p)));
                }
            }
        }
    }

    /// Willam–Warnke: ψ on the tensile meridian, 1 on the compressive one, monotone between.
    #[test]
    fn willam_warnke_meridians() {
        for psi in [0.5, 0.626, 0.8, 1.0] {
            assert!((willam_warnke(1.0, psi) - psi).abs() < 1e-12);
            assert!((willam_warnke(-1.0, psi) - 1.0).abs() < 1e-12);
            let mut last = willam_warnke(1.0, psi);
            for i in 1..=20 {
                let r = willam_warnke(1.0 - 0.1 * i as f64, psi);
                assert!(r >= last - 1e-12);
                last = r;
            }
        }
    }

    fn state(k: &Kcc) -> (crate::material::Material, Mat3, Vec<f64>) {
        let m = crate::material::Material::Kcc(Box::new(k.clone()));
        let mut h = vec![0.0; VARIABLES.len()];
        m.initial_history(&mut h, 293.0);
        (m, Mat3::zeros(), h)
    }

    /// Objectivity: a point loaded past its peak under confinement and then spun a quarter
    /// turn in 200 steps of pure spin keeps its stress, rotated by the accumulated
    /// Hughes–Winget rotation (1e-10), and its history exactly.
    #[test]
    fn a_rigid_rotation_creates_no_stress() {
        let mut k = Kcc::from_strength(45.4e6, 2300.0);
        k.rate_effects = false;
        let (m, mut sigma, mut h) = state(&k);
        let dt = 1.0;
        let d = Mat3::new(-2e-5, 5e-6, 0.0, 5e-6, -5e-6, 0.0, 0.0, 0.0, -4e-6);
        for _ in 0..200 {
            m.update(&mut sigma, &mut h, &d, &Mat3::zeros(), dt);
        }
        assert!(h[LAMBDA] > 0.0);
        let (sigma0, h0) = (sigma, h.clone());
        let omega = std::f64::consts::FRAC_PI_2 / 200.0;
        let w = Mat3::new(0.0, 0.0, omega, 0.0, 0.0, 0.0, -omega, 0.0, 0.0);
        let mut r = Mat3::identity();
        for _ in 0..200 {
            m.update(&mut sigma, &mut h, &Mat3::zeros(), &w, dt);
            r = crate::material::hughes_winget(&w, dt) * r;
        }
        assert!((sigma - r * sigma0 * r.transpose()).norm() < 1e-10 * sigma0.norm());
        // Every state variable but the rates, which fall to zero when the straining stops.
        for (k, (a, b)) in h.iter().zip(&h0).enumerate() {
            if k != PLASTIC_STRAIN_RATE && k != RATE_FACTOR {
                assert!(
                    (a - b).abs() <= 1e-12 * b.abs(),
                    "{}: {a} against {b}",
                    VARIABLES[k]
                );
            }
        }
    }

    /// The plastic work σ : Δεᵖ = s : Δeᵖ − p Δε_vᵖ is never negative over compression,
    /// tension and shear (to 1e-9 of the step's work scale).
    #[test]
    fn dissipation_is_never_negative() {
        let mut k = Kcc::from_strength(45.4e6, 2300.0);
        k.rate_effects = false;
        let (_, g) = k.moduli();
        let (m, mut sigma, mut h) = state(&k);
        let dt = 1.0;
        let compress = Mat3::from_diagonal(&crate::Vec3::new(-1e-5, 2e-6, 2e-6));
        let pull = Mat3::from_diagonal(&crate::Vec3::new(2e-6, -3e-7, -3e-7));
        let mut shear = Mat3::zeros();
        shear[(0, 1)] = 4e-6;
        shear[(1, 0)] = 4e-6;
        let mut plastic_steps = 0;
        for (d, steps) in [(compress, 400), (pull, 300), (shear, 300), (compress, 200)] {
            for _ in 0..steps {
                let (s0, ev0) = (deviator(&sigma), h[PLASTIC_VOLUMETRIC_STRAIN]);
                m.update(&mut sigma, &mut h, &d, &Mat3::zeros(), dt);
                let plastic = deviator(&(d * dt)) - (deviator(&sigma) - s0) / (2.0 * g);
                let p = -sigma.trace() / 3.0;
                let work =
                    deviator(&sigma).dot(&plastic) - p * (h[PLASTIC_VOLUMETRIC_STRAIN] - ev0);
                let scale = sigma.norm() * (d * dt).norm();
                assert!(work >= -1e-9 * scale, "work {work}");
                if h[PLASTIC_STRAIN_RATE] > 0.0 {
                    plastic_steps += 1;
                }
            }
        }
        assert!(plastic_steps > 300, "{plastic_steps}");
    }
}
