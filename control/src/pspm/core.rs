//! The reception step of Algorithm 1, shared by the second-order and the
//! first-order PSPM.

use nalgebra::SVector;

use super::ellipsoid::{half_norm_sq, nearest_in_ellipsoid};
use super::params::PspmParams;
use super::reservoir::Reservoir;
use super::sequence::{SequenceGate, Stale};
use crate::error::{ParamError, all_positive};

/// Why a reception was refused. Nothing of a refused reception is used: its
/// set-position is ignored and its energy is not credited.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rejection {
    /// Same sequence number as the last accepted one.
    Duplicate,
    /// Older than the last accepted one.
    OutOfOrder,
    /// `y`, `x` or `ΔE_y` not finite.
    NonFinite,
    /// `ΔE_y < 0`: a peer never sends negative energy.
    NegativeEnergy,
}

impl From<Stale> for Rejection {
    fn from(s: Stale) -> Self {
        match s {
            Stale::Duplicate => Rejection::Duplicate,
            Stale::OutOfOrder => Rejection::OutOfOrder,
        }
    }
}

/// The outcome of an accepted reception `k`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Accepted<const N: usize> {
    /// `ȳ(k)`, the modulated set-position now in force.
    pub set_position: SVector<f64, N>,
    /// `true` when `ȳ(k) ≠ y(k)` (the energy did not suffice).
    pub modulated: bool,
    /// `E(k)` after the ceiling.
    pub energy: f64,
    /// `ΔE_x(k)`, the excess above `Ē` (sent to the peer or discarded).
    pub excess: f64,
    /// `D_min(k-1)` used.
    pub d_min: f64,
    /// `ΔP̄(k)`, the modulated spring-energy jump.
    pub energy_jump: f64,
    /// Energy the reservoir could not cover (`> 0` only if the sampled
    /// spring leak exceeded all available energy; see
    /// [`PspmStats::deficit`]).
    pub deficit: f64,
}

/// Counters of one PSPM, for reports and tests.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PspmStats {
    /// Receptions accepted (`k`).
    pub accepted: u64,
    /// Of those, receptions where `ȳ(k) ≠ y(k)`.
    pub modulated: u64,
    /// Refused duplicates.
    pub duplicates: u64,
    /// Refused late (out-of-order) receptions.
    pub out_of_order: u64,
    /// Refused malformed receptions (non-finite or negative energy).
    pub malformed: u64,
    /// `Σ ΔE_y` credited (after the shuffle scale).
    pub energy_in: f64,
    /// `Σ ΔE_x` above the ceiling (sent or discarded).
    pub energy_out: f64,
    /// `Σ D_min` recycled.
    pub recycled: f64,
    /// Energy that no reservoir covered. Zero when the damping dominates the
    /// sampled-spring leak (`b ≥ kT/2` per axis for servo period `T`);
    /// non-zero values are a configuration error and are reported.
    pub deficit: f64,
}

/// Algorithm 1's state shared by both variants: `K`, `ȳ`, `E`, the gate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PspmCore<const N: usize> {
    stiffness: SVector<f64, N>,
    params: PspmParams,
    reservoir: Reservoir,
    gate: SequenceGate,
    set_position: SVector<f64, N>,
    stats: PspmStats,
}

impl<const N: usize> PspmCore<N> {
    /// Step 1 of Algorithm 1: `ȳ(0) = x(0)`, `E(0)` from the params.
    pub fn new(
        stiffness: SVector<f64, N>,
        params: PspmParams,
        x0: SVector<f64, N>,
    ) -> Result<Self, ParamError> {
        all_positive("stiffness", stiffness.as_slice())?;
        params.validate()?;
        if !x0.iter().all(|v| v.is_finite()) {
            return Err(ParamError::new("x0", "initial position must be finite"));
        }
        Ok(Self {
            stiffness,
            params,
            reservoir: Reservoir::new(params.initial_energy, params.energy_ceiling, params.excess),
            gate: SequenceGate::new(),
            set_position: x0,
            stats: PspmStats::default(),
        })
    }

    /// Steps 3-13 for a reception `(seq, y, ΔE_y)` at position `x = x(t_k)`
    /// with the recycled dissipation `d_min = D_min(k-1)`.
    pub fn receive(
        &mut self,
        seq: u64,
        x: &SVector<f64, N>,
        y: &SVector<f64, N>,
        delta_e_in: f64,
        d_min: f64,
    ) -> Result<Accepted<N>, Rejection> {
        let finite = x.iter().chain(y.iter()).all(|v| v.is_finite())
            && delta_e_in.is_finite()
            && d_min.is_finite();
        if !finite {
            self.stats.malformed += 1;
            return Err(Rejection::NonFinite);
        }
        if delta_e_in < 0.0 {
            self.stats.malformed += 1;
            return Err(Rejection::NegativeEnergy);
        }
        if let Err(s) = self.gate.accept(seq) {
            match s {
                Stale::Duplicate => self.stats.duplicates += 1,
                Stale::OutOfOrder => self.stats.out_of_order += 1,
            }
            return Err(s.into());
        }
        let credited = self.params.shuffle_scale * delta_e_in;
        let before = half_norm_sq(&self.stiffness, &(x - self.set_position));
        // Available energy at t_k: the right-hand side of (2.4), written as
        // the ellipsoid level of erratum 5 (`docs/errata.md`) on (2.3)-(2.4).
        let mut level = self.reservoir.level() + credited + d_min + before;
        let mut deficit = 0.0;
        if level < 0.0 {
            deficit = -level;
            level = 0.0;
        }
        let (ybar, modulated) = nearest_in_ellipsoid(x, &self.stiffness, y, level);
        let after = half_norm_sq(&self.stiffness, &(x - ybar));
        // (2.4): E(k) = E(k-1) + ΔE_y + D_min - ΔP̄ ≥ 0.
        let excess = self.reservoir.settle(level - after);
        self.set_position = ybar;
        self.stats.accepted += 1;
        self.stats.modulated += u64::from(modulated);
        self.stats.energy_in += credited;
        self.stats.energy_out += excess;
        self.stats.recycled += d_min;
        self.stats.deficit += deficit;
        Ok(Accepted {
            set_position: ybar,
            modulated,
            energy: self.reservoir.level(),
            excess,
            d_min,
            energy_jump: after - before,
            deficit,
        })
    }

    /// The peer restarted (a new session, its numbers start again): the
    /// sequence gate forgets the last accepted number. `E(k)` and `ȳ(k)`
    /// are kept, so the storage inequality (2.5) runs on unbroken across
    /// the switch (resetting `E` to `Ē` would create energy); the "no data
    /// duplication" assumption (Th. 3.1) is kept by the caller's session
    /// gate, which never lets a packet of the old session through again.
    pub fn new_session(&mut self) {
        self.gate = SequenceGate::new();
    }

    /// `ȳ(k)`.
    pub fn set_position(&self) -> &SVector<f64, N> {
        &self.set_position
    }

    /// `E(k)`.
    pub fn energy(&self) -> f64 {
        self.reservoir.level()
    }

    /// The spring energy `½‖x - ȳ(k)‖²_K` at position `x`.
    pub fn spring_energy(&self, x: &SVector<f64, N>) -> f64 {
        half_norm_sq(&self.stiffness, &(x - self.set_position))
    }

    /// The coupling stiffness diagonal `K`.
    pub fn stiffness(&self) -> &SVector<f64, N> {
        &self.stiffness
    }

    /// Take the energy `ΔE_x` waiting to be shuffled to the peer (empty in
    /// [`Excess::Discard`](super::Excess::Discard) mode).
    pub fn take_outgoing_energy(&mut self) -> f64 {
        self.reservoir.take_outgoing()
    }

    /// Counters.
    pub fn stats(&self) -> &PspmStats {
        &self.stats
    }

    /// The parameters.
    pub fn params(&self) -> &PspmParams {
        &self.params
    }
}
