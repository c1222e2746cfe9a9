//! PSPM for a first-order (kinematic) controller, (3.33)-(3.35).

use nalgebra::SVector;

use super::core::{Accepted, PspmCore, PspmStats, Rejection};
use super::params::PspmParams;
use crate::error::ParamError;

/// PSPM for a kinematic law `φ̇ = u = -K(φ - q̄(k))` ((3.33) with (3.4)),
/// whose storage `V = ½‖φ - q̄(k)‖²_K` has the jump (3.34) at each reception
/// and decreases in between by `D(k-1) = V(t_{k-1}) - V(t_k⁻)` (3.35).
///
/// `D(k-1)` is computed exactly from the storage at the two ends of the
/// interval (the state is measured), so no velocity bound is needed; the
/// safety factor still discounts a positive `D` and a negative one (a plant
/// that did not follow its command, e.g. saturated wheels) is charged in
/// full. Here `x` is the slave's own state (φ) and `y(k)` the received
/// master signal (`q₂(k)`), `ȳ(k)` is `q̄₂(k)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirstOrderPspm<const N: usize> {
    core: PspmCore<N>,
    /// `V(t_{k-1})`, the storage just after the previous reception.
    storage_after_last: f64,
}

impl<const N: usize> FirstOrderPspm<N> {
    /// A first-order PSPM for gain `stiffness` (`k_ω` of (3.33)) starting at
    /// state `x0` with `q̄(0) = x0`.
    pub fn new(
        stiffness: SVector<f64, N>,
        params: PspmParams,
        x0: SVector<f64, N>,
    ) -> Result<Self, ParamError> {
        let core = PspmCore::new(stiffness, params, x0)?;
        Ok(Self {
            core,
            storage_after_last: 0.0,
        })
    }

    /// A reception at state `x = φ(t_k)`.
    pub fn receive(
        &mut self,
        seq: u64,
        x: &SVector<f64, N>,
        y: &SVector<f64, N>,
        delta_e_in: f64,
    ) -> Result<Accepted<N>, Rejection> {
        let before = self.core.spring_energy(x);
        let d = self.storage_after_last - before;
        let d_min = if d.is_finite() {
            d - (1.0 - self.core.params().dissipation_safety) * d.max(0.0)
        } else {
            d
        };
        let out = self.core.receive(seq, x, y, delta_e_in, d_min)?;
        self.storage_after_last = self.core.spring_energy(x);
        Ok(out)
    }

    /// `q̄(k)`.
    pub fn set_position(&self) -> &SVector<f64, N> {
        self.core.set_position()
    }

    /// `E(k)`.
    pub fn energy(&self) -> f64 {
        self.core.energy()
    }

    /// The storage `V = ½‖x - q̄(k)‖²_K` at state `x`.
    pub fn storage(&self, x: &SVector<f64, N>) -> f64 {
        self.core.spring_energy(x)
    }

    /// The peer restarted: see [`PspmCore::new_session`] (the gate forgets,
    /// `E(k)` and `ȳ(k)` carry over).
    pub fn new_session(&mut self) {
        self.core.new_session();
    }

    /// Energy waiting to be shuffled to the peer.
    pub fn take_outgoing_energy(&mut self) -> f64 {
        self.core.take_outgoing_energy()
    }

    /// Counters.
    pub fn stats(&self) -> &PspmStats {
        self.core.stats()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pspm::Excess;
    use nalgebra::Vector1;

    /// (3.42): for the kinematic loop, `V(T) - V(0) + E(N) - E(0) + ΣΔE_x -
    /// ΣΔE_y ≤ 0` at every instant, whatever the received signal.
    #[test]
    fn storage_inequality_3_42_holds_and_fails_without_pspm() {
        let k = 4.0;
        let dt = 2e-3;
        let mut seed = 0x1234_5678_u64;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for use_pspm in [true, false] {
            let params = PspmParams {
                excess: Excess::ShuffleToPeer,
                initial_energy: 0.0,
                ..Default::default()
            };
            let mut p = FirstOrderPspm::new(Vector1::new(k), params, Vector1::new(0.0)).unwrap();
            let mut phi = 0.0f64;
            let mut raw = 0.0f64;
            let mut worst = f64::NEG_INFINITY;
            let mut sum_in = 0.0;
            for j in 0..20_000u64 {
                if j % 15 == 0 {
                    let y = Vector1::new(4.0 * rnd() - 2.0);
                    let de = if rnd() < 0.2 { 0.01 * rnd() } else { 0.0 };
                    if use_pspm {
                        if p.receive(j, &Vector1::new(phi), &y, de).is_ok() {
                            sum_in += de;
                        }
                    } else {
                        raw = y[0];
                    }
                }
                let target = if use_pspm { p.set_position()[0] } else { raw };
                // Exact solution of φ̇ = -k(φ - q̄) over the period.
                phi = target + (phi - target) * (-k * dt).exp();
                let v = 0.5 * k * (phi - target) * (phi - target);
                let e = if use_pspm { p.energy() } else { 0.0 };
                let out = p.stats().energy_out;
                worst = worst.max(v + e + out - sum_in - params.initial_energy);
            }
            if use_pspm {
                assert!(worst <= 1e-12, "(3.42) violated by {worst}");
                assert!(p.stats().modulated > 100);
            } else {
                assert!(
                    worst > 0.1,
                    "raw set-points should pump storage, got {worst}"
                );
            }
        }
    }
}
