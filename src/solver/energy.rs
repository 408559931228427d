//! The energy balance: the energies of the run so far, the ledger of the works done on the
//! body, and the balance error.
//!
//! Internal energy is the stress power Σ V J ½(σⁿ + σⁿ⁺¹) : D Δt at the points (independent of
//! the forces); stabilization energy is the work of the sub-cell stabilization stresses
//! (stored and, where they are capped, dissipated); viscous energy the work of the bulk
//! viscosity q; external work and contact work are Σ impulse · ½(v^{n−½} + v^{n+½}). All terms
//! are taken at the half step t^{n+½}, where the leapfrog velocities live. The balance error is
//! the defect |E_kin + E_int + E_stab + E_visc + E_contact − E₀ − W_ext| over the largest
//! energy scale seen so far ([`BalanceMonitor`]). It measures the time-integration error; it
//! is not zero by construction.

use rayon::prelude::*;

use super::{Model, State};

/// The works done on the body over the run so far, which the points do not hold (J).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnergyLedger {
    /// Work done on the body by loads and kinematic conditions.
    pub external_work: f64,
    /// Energy taken by contact with rigid walls and projectiles, and between free debris and
    /// the points it touches.
    pub contact: f64,
    /// Total energy at the start.
    pub initial: f64,
}

/// Energies of the run so far (J).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energies {
    /// ½ Σ m v² at the last half step t^{n+½}.
    pub kinetic: f64,
    /// Stress work of the materials.
    pub internal: f64,
    /// Work of the stabilization stresses.
    pub stabilization: f64,
    /// Work of the bulk viscosity (dissipated).
    pub viscous: f64,
    /// Work done on the body by loads and kinematic conditions.
    pub external_work: f64,
    /// Energy taken by contact with rigid walls and projectiles, and between free debris and
    /// the points it touches.
    pub contact: f64,
    /// Total energy at the start.
    pub initial: f64,
}

impl Energies {
    /// E_kin + E_int + E_stab + E_visc + E_contact.
    pub fn total(&self) -> f64 {
        self.kinetic + self.internal + self.stabilization + self.viscous + self.contact
    }

    /// The stabilization's work over the peak internal energy `peak_internal` (the larger of
    /// it and this moment's; [`STABILIZATION_RULE_OF_THUMB`]); none before any internal
    /// energy.
    pub fn stabilization_share(&self, peak_internal: f64) -> Option<f64> {
        let peak = peak_internal.max(self.internal);
        (peak > 0.0).then(|| self.stabilization / peak)
    }

    /// The balance defect E_kin + E_int + E_stab + E_visc + E_contact − E₀ − W_ext (J).
    pub fn defect(&self) -> f64 {
        self.total() - (self.initial + self.external_work)
    }

    /// The energy scale of this moment: max(|E₀ + W_ext|, E_kin + E_int + …) (J).
    pub fn scale(&self) -> f64 {
        (self.initial + self.external_work)
            .abs()
            .max(self.total().abs())
    }
}

/// The energy balance over a run. A run that starts from rest has almost no energy at first,
/// so the instantaneous energy is no yardstick: errors are taken relative to the largest energy
/// scale seen so far, and the run's error is its largest defect over its largest scale.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BalanceMonitor {
    scale: f64,
    max_defect: f64,
    last_error: f64,
    peak_internal: f64,
}

/// The share of the peak internal energy above which the stabilization's work is reported as
/// large: the rule of thumb for the hourglass energy of one-point elements, "small relative
/// to peak internal energy for each part (<10% as a rule-of-thumb)" (LS-DYNA support,
/// <https://www.dynasupport.com/howtos/element/hourglass>). The sub-cell stabilization plays
/// the hourglass control's part for nodal integration: it resists the octants' departures
/// from their point's mean deformation, so a large share says that much of the work goes
/// through the stabilization (its factor α and its cap at the flow stress) rather than
/// through the material law at the points. Refining the mesh need not lower it: on
/// `plate-punch` it is 55, 61 and 49 % at 14 × 14 × 6, 20 × 20 × 8 and 30 × 30 × 12.
pub const STABILIZATION_RULE_OF_THUMB: f64 = 0.10;

impl BalanceMonitor {
    /// Takes a sample; returns its error |defect| / (largest scale so far).
    pub fn record(&mut self, e: &Energies) -> f64 {
        self.scale = self.scale.max(e.scale());
        self.max_defect = self.max_defect.max(e.defect().abs());
        self.last_error = ratio(e.defect().abs(), self.scale);
        self.peak_internal = self.peak_internal.max(e.internal);
        self.last_error
    }

    /// The largest internal energy of the samples so far (J).
    pub fn peak_internal(&self) -> f64 {
        self.peak_internal
    }

    /// The error of the last sample: its |defect| over the largest scale so far.
    pub fn last_error(&self) -> f64 {
        self.last_error
    }

    /// The run's error so far: the largest |defect| over the largest scale.
    pub fn max_error(&self) -> f64 {
        ratio(self.max_defect, self.scale)
    }
}

fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 {
        a / b
    } else {
        0.0
    }
}

impl State {
    /// Energies at the last half step t^{n+½}, where the leapfrog velocities live: the kinetic
    /// energy from v^{n+½}, the works as accumulated through t^{n+½}, and the point energies
    /// less half of their last increment (the midpoint of the last step).
    pub fn energies(&self, model: &Model) -> Energies {
        let v = &self.motion.v;
        let kinetic = fixed_sum(v.len(), |i| 0.5 * model.mass[i] * v[i].norm_squared())
            + model
                .conditions
                .projectiles
                .iter()
                .zip(&self.contact.projectiles)
                .map(|(p, m)| 0.5 * p.mass * m.speed * m.speed)
                .sum::<f64>();
        let p = &self.points.work;
        Energies {
            kinetic,
            internal: fixed_sum(p.len(), |i| p[i].total.internal - 0.5 * p[i].last.internal),
            stabilization: fixed_sum(p.len(), |i| {
                p[i].total.stabilization - 0.5 * p[i].last.stabilization
            }),
            viscous: fixed_sum(p.len(), |i| p[i].total.viscous - 0.5 * p[i].last.viscous),
            external_work: self.energy.external_work,
            contact: self.energy.contact,
            initial: self.energy.initial,
        }
    }
}

/// Σ f(i) for i in 0..n, in fixed chunks added in order (deterministic for any thread count).
pub fn fixed_sum<T: Send + std::iter::Sum<T>>(n: usize, f: impl Fn(usize) -> T + Sync) -> T {
    const CHUNK: usize = 4096;
    let partial: Vec<T> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| (c * CHUNK..((c + 1) * CHUNK).min(n)).map(&f).sum())
        .collect();
    partial.into_iter().sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The monitor keeps the largest internal energy of its samples, and the stabilization's
    /// share is its work over that peak (or over the present internal energy, if larger).
    #[test]
    fn the_stabilization_share_is_over_the_peak_internal_energy() {
        let sample = |internal: f64, stabilization: f64| Energies {
            internal,
            stabilization,
            ..Energies::default()
        };
        let mut monitor = BalanceMonitor::default();
        assert_eq!(sample(0.0, 0.0).stabilization_share(0.0), None);
        for (internal, stabilization) in [(2.0, 0.1), (8.0, 0.4), (5.0, 0.6)] {
            monitor.record(&sample(internal, stabilization));
        }
        assert_eq!(monitor.peak_internal(), 8.0);
        assert_eq!(sample(5.0, 0.6).stabilization_share(8.0), Some(0.075));
        assert_eq!(sample(10.0, 2.0).stabilization_share(8.0), Some(0.2));
    }
}
