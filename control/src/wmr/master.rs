//! The master side of WMR tele-driving: the laws `c₁`, `c₂` of ch. 3 with
//! one PSPM per axis.

use nalgebra::{Vector1, Vector2};

use super::laws::{position_axis_force, rate_axis_force};
use super::mode::WmrMode;
use super::packets::{
    LinkStats, MasterToSlave, PacketFlags, PacketRejection, SlaveToMaster, screen,
};
use super::params::WmrMasterParams;
use super::scaling::WmrScaling;
use crate::error::ParamError;
use crate::master::{accounting_velocity, saturate_norm};
use crate::pspm::{Excess, Pspm, SequenceGate};

/// What one servo tick of [`WmrMaster`] produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MasterOutput {
    /// `(c₁, c₂)` to command to the device \[N\], radially saturated at
    /// `force_limit`; zero when `valid` is false.
    pub force: Vector2<f64>,
    /// The laws' `(c₁, c₂)` before saturation (zero when not `valid`).
    pub law: Vector2<f64>,
    /// The laws asked for more than `force_limit`.
    pub saturated: bool,
    /// `false` when an input (period, `q`, `q̇`) was not finite or a law
    /// overflowed: the safe output (zero force) was returned.
    pub valid: bool,
    /// The set-positions in force \[m\]: `p̄_ν` or `ν̄` for `c₁`; `φ̄`, `p̄_ω`
    /// or `ω̄` for `c₂` (raw received values when `use_pspm` is false).
    pub set_position: Vector2<f64>,
    /// The last packet from the slave was flagged faulty.
    pub peer_fault: bool,
}

/// The outcome of an accepted slave packet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MasterReception {
    /// The set-positions now in force \[m\].
    pub set_position: Vector2<f64>,
    /// Per axis: PSPM changed the received value (`ȳ ≠ y`).
    pub modulated: [bool; 2],
    /// `(E₁(k), E₂(k))` after the reception \[J\].
    pub energy: [f64; 2],
}

/// Counters of a [`WmrMaster`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WmrMasterStats {
    /// Servo ticks.
    pub steps: u64,
    /// Ticks that returned the safe output.
    pub invalid_inputs: u64,
    /// Ticks whose force was saturated.
    pub saturations: u64,
    /// Ticks whose period exceeded twice `servo_period`.
    pub overruns: u64,
    /// Packets sent and received.
    pub link: LinkStats,
}

/// The master (2-DOF device) side of the four tele-driving modes.
///
/// Axis 1 (`q₁`) always runs the rate law `c₁ = −b₁q̇₁ − k₀q₁ − k₁(q₁ −
/// ȳ₁(k))` ((3.6), (3.30)) with a PSPM that discards its excess (no peer:
/// `u_ν` has no PSPM, §3.2.1). Axis 2 runs `c₂ = −b₂q̇₂ − k₂(q₂ − φ̄(k))`
/// ((3.8), (3.32)) with a PSPM shuffling with the slave's `u_ω` PSPM (scale
/// `1/ρ_s`, (3.10)) in the heading modes, and the rate law
/// `c₂ = −b₂q̇₂ − k₀'q₂ − k₂(q₂ − ȳ₂(k))` ((3.24), (3.43)) with a discarding
/// PSPM in the rate modes. The master never needs `η`: the slave sends its
/// signals in master metres ([`scaling`](super::scaling)). Each PSPM is
/// told its axis's local spring (`k₀`, `k₀'`) so `D_min` charges the
/// sampled leak of both springs, and the dissipation is computed from the
/// force actually applied (see [`saturation`](crate::master::saturation)).
///
/// Per tick: [`receive`](Self::receive) each packet that arrived, with the
/// measured `q`; then [`step`](Self::step) with the same `q` (so the force
/// held over the coming period uses the set-positions PSPM just paid for;
/// see [`HapticMaster`](crate::master::HapticMaster)); then
/// [`packet`](Self::packet) when a packet is due. Guarantees (sampled loop, any delay/loss/order):
/// `∫f₁q̇₁ ≥ −(V₁(0) + E₁(0))` (3.19), the same for `q₂` in the rate modes,
/// and the two-port bound of [`scaling`](super::scaling) in the heading
/// modes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WmrMaster {
    mode: WmrMode,
    params: WmrMasterParams,
    damping: Vector2<f64>,
    /// `(k₀, k₀')`, with `k₀' = 0` in the heading modes.
    centring: Vector2<f64>,
    coupling: Vector2<f64>,
    pspm: [Pspm<1>; 2],
    gate: SequenceGate,
    raw: Vector2<f64>,
    last_q: Vector2<f64>,
    last_valid: bool,
    next_seq: u64,
    peer_fault: bool,
    stats: WmrMasterStats,
}

impl WmrMaster {
    /// A master in `mode` at device position `q0` (`ȳ(0) = q0`, Algorithm 1
    /// step 1). Only `scaling.rho_s` is used here. Validates everything.
    pub fn new(
        mode: WmrMode,
        params: WmrMasterParams,
        scaling: &WmrScaling,
        q0: Vector2<f64>,
    ) -> Result<Self, ParamError> {
        params.validate()?;
        scaling.validate()?;
        let damping = Vector2::from(params.damping);
        let coupling = Vector2::from(params.coupling);
        let centring = if mode.steers_heading() {
            Vector2::new(params.centring[0], 0.0)
        } else {
            Vector2::from(params.centring)
        };
        let axis2 = if mode.shuffles_energy() {
            params.reservoir[1].pspm(Excess::ShuffleToPeer, scaling.master_shuffle_scale())
        } else {
            params.reservoir[1].pspm(Excess::Discard, 1.0)
        };
        let axis1 = params.reservoir[0].pspm(Excess::Discard, 1.0);
        let pspm = [
            Pspm::new(
                Vector1::new(coupling[0]),
                Vector1::new(damping[0]),
                Vector1::new(centring[0]),
                axis1,
                Vector1::new(q0[0]),
            )?,
            Pspm::new(
                Vector1::new(coupling[1]),
                Vector1::new(damping[1]),
                Vector1::new(centring[1]),
                axis2,
                Vector1::new(q0[1]),
            )?,
        ];
        Ok(Self {
            mode,
            params,
            damping,
            centring,
            coupling,
            pspm,
            gate: SequenceGate::new(),
            raw: q0,
            last_q: q0,
            last_valid: true,
            next_seq: 1,
            peer_fault: false,
            stats: WmrMasterStats::default(),
        })
    }

    /// The laws `(c₁, c₂)` at `(q, q̇)` with the set-positions in force.
    pub fn law(&self, q: &Vector2<f64>, q_dot: &Vector2<f64>) -> Vector2<f64> {
        let y = self.set_position();
        let (b, k0, k) = (&self.damping, &self.centring, &self.coupling);
        let c1 = rate_axis_force(b[0], k0[0], k[0], q[0], q_dot[0], y[0]);
        let c2 = if self.mode.steers_heading() {
            position_axis_force(b[1], k[1], q[1], q_dot[1], y[1])
        } else {
            rate_axis_force(b[1], k0[1], k[1], q[1], q_dot[1], y[1])
        };
        Vector2::new(c1, c2)
    }

    /// One servo tick: `period` since the previous tick \[s\], device
    /// position `q` \[m\] and velocity `q̇` [m/s]. Non-finite inputs give
    /// zero force, break the PSPMs' dissipation chains (nothing is credited
    /// for the open period) and flag the next packet as faulty.
    pub fn step(&mut self, period: f64, q: &Vector2<f64>, q_dot: &Vector2<f64>) -> MasterOutput {
        self.stats.steps += 1;
        let set_position = self.set_position();
        let finite = period.is_finite()
            && period > 0.0
            && q.iter().chain(q_dot.iter()).all(|v| v.is_finite());
        let law = if finite {
            self.law(q, q_dot)
        } else {
            Vector2::repeat(f64::NAN)
        };
        if !law.iter().all(|v| v.is_finite()) {
            self.stats.invalid_inputs += 1;
            self.last_valid = false;
            let nan = Vector1::new(f64::NAN);
            for p in &mut self.pspm {
                p.observe(&nan, &nan);
            }
            return MasterOutput {
                force: Vector2::zeros(),
                law: Vector2::zeros(),
                saturated: false,
                valid: false,
                set_position,
                peer_fault: self.peer_fault,
            };
        }
        if period > 2.0 * self.params.servo_period {
            self.stats.overruns += 1;
        }
        let (force, saturated) = saturate_norm(&law, self.params.force_limit);
        self.stats.saturations += u64::from(saturated);
        let v_eff = accounting_velocity(q_dot, &self.damping, &law, &force);
        for i in 0..2 {
            self.pspm[i].observe(&Vector1::new(q[i]), &Vector1::new(v_eff[i]));
        }
        self.last_q = *q;
        self.last_valid = true;
        MasterOutput {
            force,
            law,
            saturated,
            valid: true,
            set_position,
            peer_fault: self.peer_fault,
        }
    }

    /// The device's force went to zero with the stick at `q` and stays
    /// zero until the next [`step`](Self::step): its amplifier let go of a
    /// stale force, or the loop commanded its safe state. As
    /// [`HapticMaster::release`](crate::master::HapticMaster::release) for
    /// the 3-DOF master: the period that began at the last step is booked
    /// with the law's force up to `q` and with no force from `q` on (the
    /// accounting velocity of an applied force of zero, the laws (3.6),
    /// (3.8) taken at `q` at rest), so each axis' `D_min` counts only the
    /// work the device really did (errata items 8-9). A non-finite `q`
    /// breaks the chains instead (nothing credited for the open period).
    pub fn release(&mut self, q: &Vector2<f64>) {
        let zero = Vector2::zeros();
        let law = self.law(q, &zero);
        let v = accounting_velocity(&zero, &self.damping, &law, &zero);
        for i in 0..2 {
            self.pspm[i].observe(&Vector1::new(q[i]), &Vector1::new(v[i]));
        }
    }

    /// A packet from the slave, at device position `q` (this tick's
    /// measurement, before [`step`](Self::step)). Both axes' PSPMs take `y(k)` from
    /// `packet.signal`; the shuffled energy goes to the `c₂` PSPM in the
    /// heading modes (credited `×1/ρ_s`) and is ignored otherwise.
    pub fn receive(
        &mut self,
        packet: &SlaveToMaster,
        q: &Vector2<f64>,
    ) -> Result<MasterReception, PacketRejection> {
        let outcome = self.receive_inner(packet, q);
        self.stats.link.record(&outcome);
        outcome
    }

    fn receive_inner(
        &mut self,
        packet: &SlaveToMaster,
        q: &Vector2<f64>,
    ) -> Result<MasterReception, PacketRejection> {
        let screened = screen(
            &mut self.gate,
            self.mode,
            packet.seq,
            packet.flags,
            &packet.signal,
            packet.energy,
        );
        if screened == Err(PacketRejection::PeerFault) {
            self.peer_fault = true;
        }
        screened?;
        if !q.iter().all(|v| v.is_finite()) {
            return Err(PacketRejection::NonFinite);
        }
        let y = Vector2::from(packet.signal);
        let mut modulated = [false; 2];
        if self.params.use_pspm {
            let energy_in = [
                0.0,
                if self.mode.shuffles_energy() {
                    packet.energy
                } else {
                    0.0
                },
            ];
            // Screened above (fresh, finite, energy ≥ 0) and every PSPM has
            // seen the same accepted sequence, so both accept or neither.
            for i in 0..2 {
                let a = self.pspm[i].receive(
                    packet.seq,
                    &Vector1::new(q[i]),
                    &Vector1::new(y[i]),
                    energy_in[i],
                )?;
                modulated[i] = a.modulated;
            }
        } else {
            self.raw = y;
        }
        self.gate.accept(packet.seq)?;
        self.peer_fault = false;
        Ok(MasterReception {
            set_position: self.set_position(),
            modulated,
            energy: self.energy(),
        })
    }

    /// The packet to send now: `q` of the last valid tick, the `c₂` PSPM's
    /// outgoing energy (taken, heading modes), the next sequence number.
    /// After an invalid tick the packet is flagged faulty and carries no
    /// energy (it stays in the outbox for the next good packet).
    pub fn packet(&mut self) -> MasterToSlave {
        let seq = self.next_seq;
        self.next_seq = seq.wrapping_add(1);
        let energy = if self.last_valid {
            self.pspm[1].take_outgoing_energy()
        } else {
            0.0
        };
        self.stats.link.sent += 1;
        MasterToSlave {
            seq,
            q: [self.last_q[0], self.last_q[1]],
            energy,
            flags: PacketFlags::new(self.mode, !self.last_valid),
        }
    }

    /// The slave restarted (a packet of a new session): the sequence gates
    /// forget its numbers; `E(k)`, `ȳ(k)` carry over (see
    /// [`PspmCore::new_session`](crate::pspm::PspmCore::new_session)).
    pub fn new_session(&mut self) {
        self.gate = SequenceGate::new();
        for p in &mut self.pspm {
            p.new_session();
        }
    }

    /// The set-positions in force \[m\] (raw received values when `use_pspm`
    /// is false).
    pub fn set_position(&self) -> Vector2<f64> {
        if self.params.use_pspm {
            Vector2::new(
                self.pspm[0].set_position()[0],
                self.pspm[1].set_position()[0],
            )
        } else {
            self.raw
        }
    }

    /// `(E₁(k), E₂(k))` \[J\] (zeros when `use_pspm` is false).
    pub fn energy(&self) -> [f64; 2] {
        if self.params.use_pspm {
            [self.pspm[0].energy(), self.pspm[1].energy()]
        } else {
            [0.0; 2]
        }
    }

    /// Per axis, the spring storage of (3.19)/(3.40) without the kinetic
    /// term: `½k₀q² + ½k(q − ȳ(k))²` at `q` \[J\].
    pub fn spring_energy(&self, q: &Vector2<f64>) -> [f64; 2] {
        let y = self.set_position();
        let mut e = [0.0; 2];
        for (i, ei) in e.iter_mut().enumerate() {
            let d = q[i] - y[i];
            *ei = 0.5 * self.centring[i] * q[i] * q[i] + 0.5 * self.coupling[i] * d * d;
        }
        e
    }

    /// The two PSPMs (`c₁`, `c₂`).
    pub fn pspm(&self) -> &[Pspm<1>; 2] {
        &self.pspm
    }

    /// The mode.
    pub fn mode(&self) -> WmrMode {
        self.mode
    }

    /// The parameters.
    pub fn params(&self) -> &WmrMasterParams {
        &self.params
    }

    /// The last slave packet was flagged faulty.
    pub fn peer_fault(&self) -> bool {
        self.peer_fault
    }

    /// Counters.
    pub fn stats(&self) -> &WmrMasterStats {
        &self.stats
    }
}
