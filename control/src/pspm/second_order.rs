//! PSPM for a second-order (mechanical) system: Algorithm 1 with the
//! damping-recycling `D_min` of (2.4).

use nalgebra::SVector;

use super::core::{Accepted, PspmCore, PspmStats, Rejection};
use super::dissipation::DissipationBound;
use super::params::PspmParams;
use crate::error::{ParamError, non_negative};

/// Passive set-position modulation for the coupling
/// `τ = -Bẋ - K(x - ȳ(k))` (2.2) of a second-order system (2.1), diagonal
/// `K`, `B`, dimension `N` (1, 2 or 3).
///
/// Per servo tick the loop calls [`observe`](Self::observe) with the
/// position and the velocity its damping term uses; on a reception it calls
/// [`receive`](Self::receive) and then couples to
/// [`set_position`](Self::set_position). With this, (2.5) holds for the
/// sampled loop: `∫fᵀẋ ≥ V(T) - V(0) + E(N) - E(0) + ΣΔE_x - ΣΔE_y`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pspm<const N: usize> {
    core: PspmCore<N>,
    dissipation: DissipationBound<N>,
}

impl<const N: usize> Pspm<N> {
    /// A PSPM for coupling stiffness `stiffness` (K), damping `damping` (B),
    /// other sampled local springs `local_stiffness` (`k₀` of (3.6), `K₁` of
    /// (4.36); zeros if none) and initial position `x0` (`ȳ(0) = x(0)`).
    pub fn new(
        stiffness: SVector<f64, N>,
        damping: SVector<f64, N>,
        local_stiffness: SVector<f64, N>,
        params: PspmParams,
        x0: SVector<f64, N>,
    ) -> Result<Self, ParamError> {
        for i in 0..N {
            non_negative("damping", damping[i])?;
            non_negative("local_stiffness", local_stiffness[i])?;
        }
        let core = PspmCore::new(stiffness, params, x0)?;
        let dissipation = DissipationBound::new(
            damping,
            stiffness + local_stiffness,
            params.dissipation_safety,
        );
        Ok(Self { core, dissipation })
    }

    /// Record the servo sample: position `x(t_j)` and the velocity the
    /// damping term `-Bẋ` uses for the coming period.
    pub fn observe(&mut self, x: &SVector<f64, N>, v: &SVector<f64, N>) {
        self.dissipation.observe(x, v);
    }

    /// The period that ends at `x` dissipated `d`, measured from the
    /// actuator's reported work ([`DissipationBound::measured`]); the next
    /// [`observe`](Self::observe) at the same `x` adds nothing.
    pub fn measured(&mut self, x: &SVector<f64, N>, d: f64) {
        self.dissipation.measured(x, d);
    }

    /// A reception `(seq, y(k), ΔE_y(k))` at `x = x(t_k)`; call after
    /// [`observe`](Self::observe) of the same tick. Refused receptions leave
    /// everything (including the accumulated dissipation) untouched.
    pub fn receive(
        &mut self,
        seq: u64,
        x: &SVector<f64, N>,
        y: &SVector<f64, N>,
        delta_e_in: f64,
    ) -> Result<Accepted<N>, Rejection> {
        let d_min_preview = {
            let mut d = self.dissipation;
            d.take()
        };
        let out = self.core.receive(seq, x, y, delta_e_in, d_min_preview)?;
        self.dissipation.take();
        Ok(out)
    }

    /// The peer restarted: see [`PspmCore::new_session`] (the gate forgets,
    /// `E`, `ȳ` and the pending dissipation are kept).
    pub fn new_session(&mut self) {
        self.core.new_session();
    }

    /// `ȳ(k)`, the set-position the spring couples to.
    pub fn set_position(&self) -> &SVector<f64, N> {
        self.core.set_position()
    }

    /// `E(k)`.
    pub fn energy(&self) -> f64 {
        self.core.energy()
    }

    /// `½‖x - ȳ(k)‖²_K`.
    pub fn spring_energy(&self, x: &SVector<f64, N>) -> f64 {
        self.core.spring_energy(x)
    }

    /// Energy waiting to be shuffled to the peer; the sender takes it once.
    pub fn take_outgoing_energy(&mut self) -> f64 {
        self.core.take_outgoing_energy()
    }

    /// The net dissipation recorded since the last accepted reception.
    pub fn pending_dissipation(&self) -> f64 {
        self.dissipation.raw()
    }

    /// Counters.
    pub fn stats(&self) -> &PspmStats {
        self.core.stats()
    }

    /// The parameters.
    pub fn params(&self) -> &PspmParams {
        self.core.params()
    }
}
