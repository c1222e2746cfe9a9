//! `D_min(k-1)`: the recycled damping dissipation of Algorithm 1.

use nalgebra::SVector;

/// Accumulates a provable lower bound `D_min(k-1)` of the energy that the
/// local damping `B` dissipated between two receptions, from the samples the
/// servo loop actually used.
///
/// The thesis writes `D_min(k) ≤ D(k) := ∫ ‖ẋ‖²_B dt` for a continuous-time
/// damper. A digital servo holds its force over each period `[t_j, t_j+1)`
/// (zero-order hold), so what it really dissipates is the work of the held
/// damping force, `v_jᵀ B Δx_j` (`v_j` the velocity the law used, `Δx_j`
/// the displacement over the period), and a held spring force `-K(x_j - ȳ)`
/// *adds* `½ Δx_jᵀ K Δx_j` per period compared with the spring's storage
/// (the well-known sampled-spring energy leak). This accumulator therefore
/// sums the exact net dissipation of the sampled law,
///
/// `D(k-1) = Σ_j [ v_jᵀ B Δx_j - ½ Δx_jᵀ (K + K_loc) Δx_j ]`,
///
/// (`K_loc` any other local spring of the law that is also sampled, e.g.
/// `k₀` in (3.6) or `K₁` in (4.36)), and reports
/// `D_min = D - (1 - s)·max(D, 0)` with the safety factor `s ∈ (0, 1]`: a
/// positive dissipation is credited only in part, a negative one (the leak
/// exceeding the damping) is charged in full. With this, (2.5) holds exactly
/// for the sampled controller, not only for its continuous idealisation; `s`
/// covers what the servo cannot see (encoder quantisation, force-sensor bias).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DissipationBound<const N: usize> {
    damping: SVector<f64, N>,
    leak_stiffness: SVector<f64, N>,
    safety: f64,
    previous: Option<(SVector<f64, N>, SVector<f64, N>)>,
    accumulated: f64,
}

impl<const N: usize> DissipationBound<N> {
    /// A bound for damping diagonal `damping` (B), total sampled stiffness
    /// diagonal `leak_stiffness` (K + K_loc) and safety factor `safety`.
    pub fn new(damping: SVector<f64, N>, leak_stiffness: SVector<f64, N>, safety: f64) -> Self {
        Self {
            damping,
            leak_stiffness,
            safety,
            previous: None,
            accumulated: 0.0,
        }
    }

    /// Record the servo sample at `t_j`: position `x` and the velocity `v`
    /// the damping term used for the period that starts now. Non-finite
    /// samples are skipped and break the chain (the next finite sample starts
    /// a new one), so they can never add energy.
    pub fn observe(&mut self, x: &SVector<f64, N>, v: &SVector<f64, N>) {
        if !(x.iter().all(|a| a.is_finite()) && v.iter().all(|a| a.is_finite())) {
            self.previous = None;
            return;
        }
        if let Some((x0, v0)) = self.previous {
            let dx = x - x0;
            let mut d = 0.0;
            for i in 0..N {
                d += v0[i] * self.damping[i] * dx[i] - 0.5 * self.leak_stiffness[i] * dx[i] * dx[i];
            }
            self.accumulated += d;
        }
        self.previous = Some((*x, *v));
    }

    /// The period that ends at `x` dissipated `d`, as measured from the
    /// work the device's actuator reports (`d = −W − ΔV`, `W` the work of
    /// the force really applied, `ΔV` the change of the law's springs):
    /// booked instead of the held-force sum of [`observe`](Self::observe),
    /// and `x` starts the next period (the next `observe` at the same `x`
    /// adds nothing). A non-finite `d` or `x` breaks the chain.
    pub fn measured(&mut self, x: &SVector<f64, N>, d: f64) {
        if !(d.is_finite() && x.iter().all(|a| a.is_finite())) {
            self.previous = None;
            return;
        }
        self.accumulated += d;
        self.previous = Some((*x, SVector::zeros()));
    }

    /// The net dissipation accumulated since the last [`take`](Self::take).
    pub fn raw(&self) -> f64 {
        self.accumulated
    }

    /// `D_min(k-1)` for the interval that ends now, and restart the sum.
    pub fn take(&mut self) -> f64 {
        let d = self.accumulated;
        self.accumulated = 0.0;
        d - (1.0 - self.safety) * d.max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector1;

    #[test]
    fn exact_for_a_held_damper_and_charges_the_leak() {
        let mut d = DissipationBound::new(Vector1::new(2.0), Vector1::new(0.0), 1.0);
        d.observe(&Vector1::new(0.0), &Vector1::new(1.0));
        d.observe(&Vector1::new(0.001), &Vector1::new(1.0));
        // v B Δx = 1·2·0.001
        assert!((d.take() - 0.002).abs() < 1e-15);
        let mut leak = DissipationBound::new(Vector1::new(0.0), Vector1::new(100.0), 0.9);
        leak.observe(&Vector1::new(0.0), &Vector1::new(0.0));
        leak.observe(&Vector1::new(0.01), &Vector1::new(0.0));
        // pure leak -½·100·1e-4, charged in full despite s = 0.9
        assert!((leak.take() + 0.005).abs() < 1e-15);
    }

    #[test]
    fn safety_factor_discounts_positive_dissipation() {
        let mut d = DissipationBound::new(Vector1::new(1.0), Vector1::new(0.0), 0.5);
        d.observe(&Vector1::new(0.0), &Vector1::new(1.0));
        d.observe(&Vector1::new(1.0), &Vector1::new(1.0));
        assert!((d.take() - 0.5).abs() < 1e-15);
        assert_eq!(d.take(), 0.0);
    }

    #[test]
    fn non_finite_sample_adds_nothing() {
        let mut d = DissipationBound::new(Vector1::new(1.0), Vector1::new(0.0), 1.0);
        d.observe(&Vector1::new(0.0), &Vector1::new(1.0));
        d.observe(&Vector1::new(f64::NAN), &Vector1::new(1.0));
        d.observe(&Vector1::new(5.0), &Vector1::new(1.0));
        assert_eq!(d.take(), 0.0);
    }
}
