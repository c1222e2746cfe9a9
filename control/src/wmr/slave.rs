//! The slave (WMR) side of tele-driving: `u_ν`, `u_ω` of ch. 3, with a PSPM
//! on `u_ω` in the heading modes.

use nalgebra::{Vector1, Vector2};

use super::laws::{force_velocity_feedback, heading_kinematic, heading_servo, velocity_servo};
use super::mode::WmrMode;
use super::packets::{
    LinkStats, MasterToSlave, PacketFlags, PacketRejection, SlaveToMaster, screen,
};
use super::params::WmrSlaveParams;
use super::scaling::WmrScaling;
use crate::error::ParamError;
use crate::master::accounting_velocity;
use crate::pspm::{Excess, FirstOrderPspm, Pspm, PspmStats, SequenceGate};

/// The WMR state the slave laws use.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct WmrMeasurement {
    /// Forward velocity `ν` [m/s].
    pub nu: f64,
    /// Turning rate `ω = φ̇` [rad/s], counter-clockwise positive.
    pub omega: f64,
    /// Heading `φ` \[rad\], counter-clockwise positive, **unwrapped**
    /// (continuous; a wrap to (−π, π] would look like a 2π jump to the
    /// heading spring).
    pub phi: f64,
}

impl WmrMeasurement {
    /// Every field is finite.
    pub fn is_finite(&self) -> bool {
        self.nu.is_finite() && self.omega.is_finite() && self.phi.is_finite()
    }
}

/// The command for the WMR's drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WmrCommand {
    /// Dynamic WMR (3.3): `(force \[N\], torque [N m])` on `(ν, ω)`.
    Torque(Vector2<f64>),
    /// Kinematic WMR (3.4): `(ν [m/s], ω [rad/s])`.
    Velocity(Vector2<f64>),
}

impl WmrCommand {
    /// The two numbers, whatever the kind.
    pub fn value(&self) -> Vector2<f64> {
        match self {
            WmrCommand::Torque(v) | WmrCommand::Velocity(v) => *v,
        }
    }
}

/// What one servo tick of [`WmrSlave`] produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlaveOutput {
    /// The command to send to the drive. Dynamic modes: `u + δ` (the
    /// rendered obstacle force is *applied* to the robot, ch. 5.1, and also
    /// fed back through `p_ν`, `p_ω`). Kinematic modes: `u`. When `stopped`:
    /// the stop command (dynamic: braking `(−b_ν ν, −b_ω ω)`, each term zero
    /// if it is not finite; kinematic: zero velocity).
    pub command: WmrCommand,
    /// The laws' `u = (u_ν, u_ω)` (zero when not `valid`).
    pub u: Vector2<f64>,
    /// `false` when an input (period, state, `δ`) was not finite or a law
    /// overflowed.
    pub valid: bool,
    /// The stop command was returned (invalid input or peer fault).
    pub stopped: bool,
    /// The set-points in force, slave units: `(η₁q₁(k) [m/s],
    /// q̄₂(k) \[rad\])` in the heading modes, `(η₁q₁(k), η₂q₂(k) [rad/s])` in
    /// the rate modes.
    pub set_position: Vector2<f64>,
    /// The last master packet was flagged faulty.
    pub peer_fault: bool,
}

/// The outcome of an accepted master packet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlaveReception {
    /// The set-points now in force (as in [`SlaveOutput::set_position`]).
    pub set_position: Vector2<f64>,
    /// The heading PSPM changed the received `η₂q₂(k)`.
    pub modulated: bool,
    /// `E_ω(k)` after the reception (slave units; 0 in the rate modes).
    pub energy: f64,
}

/// Counters of a [`WmrSlave`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WmrSlaveStats {
    /// Servo ticks.
    pub steps: u64,
    /// Ticks with a non-finite input.
    pub invalid_inputs: u64,
    /// Ticks that returned the stop command.
    pub stops: u64,
    /// Ticks whose period exceeded twice `servo_period`.
    pub overruns: u64,
    /// Packets sent and received.
    pub link: LinkStats,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum HeadingPspm {
    /// Rate modes: no PSPM on `u_ω`.
    None,
    /// Mode 1: (3.9) on the `I φ̈` plant, second-order PSPM on `(φ, φ̇)`.
    Dynamic(Pspm<1>),
    /// Mode 3: (3.33), the first-order PSPM (3.34)-(3.35).
    Kinematic(FirstOrderPspm<1>),
}

/// The slave (WMR) side of the four tele-driving modes.
///
/// - Mode 1: `u_ν = −b_ν(ν − η₁q₁(k))` (3.7), no PSPM;
///   `u_ω = −b_ω φ̇ − k_ω(φ − q̄₂(k))` (3.9), `q̄₂` the PSPM-modulated
///   `η₂q₂(k)`, PSPM shuffling with the master's `c₂` (credit `×ρρ_s`, send
///   `/ρ`); feedback `(p_ν/η₁, φ/η₂)`.
/// - Mode 2: (3.7) and `u_ω = −b_ω(ω − η₂q₂(k))` (3.25); feedback
///   `(p_ν/η₁, p_ω/η₂)`, `p_ω = ω + δ_ω/b_ω` (erratum in the module docs).
/// - Mode 3: `u_ν = η₁q₁(k)` (3.31), `u_ω = −k_ω(φ − q̄₂(k))` (3.33) with
///   [`FirstOrderPspm`]; feedback `(ν/η₁, φ/η₂)`.
/// - Mode 4: `u_ν = η₁q₁(k)`, `u_ω = η₂q₂(k)` (3.44); feedback
///   `(ν/η₁, ω/η₂)`.
///
/// Before the first packet the set-points are `q(0) = 0` (stop) and, in
/// the heading modes, the initial heading. Per tick:
/// [`receive`](Self::receive) each packet that arrived, with the measured
/// state; then [`step`](Self::step) with the same state (the command held
/// over the coming period then uses the set-point PSPM just paid for);
/// then [`packet`](Self::packet) when one is due.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WmrSlave {
    mode: WmrMode,
    params: WmrSlaveParams,
    scaling: WmrScaling,
    heading: HeadingPspm,
    gate: SequenceGate,
    /// The last accepted master sample `q(k)` \[m\].
    q: Vector2<f64>,
    last_state: WmrMeasurement,
    last_delta: Vector2<f64>,
    last_valid: bool,
    next_seq: u64,
    peer_fault: bool,
    /// Held by the caller (link watchdog, silent sensors): the stop command.
    held: bool,
    /// Heading storage just after the last accepted reception (mode 3).
    storage_after_reception: f64,
    stats: WmrSlaveStats,
}

impl WmrSlave {
    /// A slave in `mode` starting from `initial` (its heading is `q̄₂(0)`
    /// in the heading modes). Validates everything.
    pub fn new(
        mode: WmrMode,
        params: WmrSlaveParams,
        scaling: &WmrScaling,
        initial: &WmrMeasurement,
    ) -> Result<Self, ParamError> {
        params.validate()?;
        scaling.validate()?;
        if !initial.is_finite() {
            return Err(ParamError::new(
                "initial",
                "initial WMR state must be finite",
            ));
        }
        let pspm_params = params
            .reservoir
            .pspm(Excess::ShuffleToPeer, scaling.slave_shuffle_scale());
        let phi0 = Vector1::new(initial.phi);
        let heading = match mode {
            WmrMode::DynamicHeading => HeadingPspm::Dynamic(Pspm::new(
                Vector1::new(params.k_omega),
                Vector1::new(params.b_omega),
                Vector1::zeros(),
                pspm_params,
                phi0,
            )?),
            WmrMode::KinematicHeading => HeadingPspm::Kinematic(FirstOrderPspm::new(
                Vector1::new(params.k_omega_kinematic),
                pspm_params,
                phi0,
            )?),
            WmrMode::DynamicRate | WmrMode::KinematicRate => HeadingPspm::None,
        };
        let q2 = if mode.steers_heading() {
            initial.phi / scaling.eta2
        } else {
            0.0
        };
        Ok(Self {
            mode,
            params,
            scaling: *scaling,
            heading,
            gate: SequenceGate::new(),
            q: Vector2::new(0.0, q2),
            last_state: *initial,
            last_delta: Vector2::zeros(),
            last_valid: true,
            next_seq: 1,
            peer_fault: false,
            held: false,
            storage_after_reception: 0.0,
            stats: WmrSlaveStats::default(),
        })
    }

    /// Hold the robot (`true`) or release it: while held every
    /// [`step`](Self::step) gives the stop command (brake or zero velocity),
    /// as for a peer fault, and the PSPM books the brake's work. The link
    /// watchdog's hold (a silent master, a restarted one awaiting the
    /// operator's re-engage) and silent sensors hold the robot.
    pub fn hold(&mut self, on: bool) {
        self.held = on;
    }

    /// The master restarted (a packet of a new session): the sequence gates
    /// forget its numbers; `E(k)`, `q̄(k)` carry over.
    pub fn new_session(&mut self) {
        self.gate = SequenceGate::new();
        match &mut self.heading {
            HeadingPspm::Dynamic(p) => p.new_session(),
            HeadingPspm::Kinematic(p) => p.new_session(),
            HeadingPspm::None => {}
        }
    }

    /// The set-points in force (see [`SlaveOutput::set_position`]).
    pub fn set_position(&self) -> Vector2<f64> {
        let s = &self.scaling;
        let second = match (&self.heading, self.params.use_pspm) {
            (HeadingPspm::Dynamic(p), true) => p.set_position()[0],
            (HeadingPspm::Kinematic(p), true) => p.set_position()[0],
            _ => s.eta2 * self.q[1],
        };
        Vector2::new(s.eta1 * self.q[0], second)
    }

    /// The laws `u = (u_ν, u_ω)` at `state` with the set-points in force.
    pub fn law(&self, state: &WmrMeasurement) -> Vector2<f64> {
        let p = &self.params;
        let sp = self.set_position();
        match self.mode {
            WmrMode::DynamicHeading => Vector2::new(
                velocity_servo(p.b_nu, state.nu, sp[0]),
                heading_servo(p.b_omega, p.k_omega, state.phi, state.omega, sp[1]),
            ),
            WmrMode::DynamicRate => Vector2::new(
                velocity_servo(p.b_nu, state.nu, sp[0]),
                velocity_servo(p.b_omega, state.omega, sp[1]),
            ),
            WmrMode::KinematicHeading => Vector2::new(
                sp[0],
                heading_kinematic(p.k_omega_kinematic, state.phi, sp[1]),
            ),
            WmrMode::KinematicRate => sp,
        }
    }

    fn stop_command(&self, state: &WmrMeasurement) -> WmrCommand {
        if self.mode.is_dynamic() {
            let brake = |v: f64, b: f64| {
                let u = -b * v;
                if u.is_finite() { u } else { 0.0 }
            };
            WmrCommand::Torque(Vector2::new(
                brake(state.nu, self.params.b_nu),
                brake(state.omega, self.params.b_omega),
            ))
        } else {
            WmrCommand::Velocity(Vector2::zeros())
        }
    }

    /// One servo tick: `period` since the previous tick \[s\], the measured
    /// `state` and the rendered environment force `delta = (δ_ν \[N\],
    /// δ_ω [N m])` (e.g. from [`ObstacleForce`](super::ObstacleForce);
    /// unused by the kinematic laws). Any non-finite input gives the stop
    /// command and flags the next packet as faulty; a peer fault also
    /// gives the stop command.
    pub fn step(
        &mut self,
        period: f64,
        state: &WmrMeasurement,
        delta: &Vector2<f64>,
    ) -> SlaveOutput {
        self.stats.steps += 1;
        let set_position = self.set_position();
        let finite = period.is_finite()
            && period > 0.0
            && state.is_finite()
            && delta.iter().all(|v| v.is_finite());
        let law = if finite {
            self.law(state)
        } else {
            Vector2::repeat(f64::NAN)
        };
        // The dynamic command u + δ must be finite too (it could overflow).
        let total = law
            + if self.mode.is_dynamic() {
                *delta
            } else {
                Vector2::zeros()
            };
        if !(law.iter().chain(total.iter()).all(|v| v.is_finite())) {
            self.stats.invalid_inputs += 1;
            self.stats.stops += 1;
            self.last_valid = false;
            if let HeadingPspm::Dynamic(p) = &mut self.heading {
                let nan = Vector1::new(f64::NAN);
                p.observe(&nan, &nan);
            }
            return SlaveOutput {
                command: self.stop_command(state),
                u: Vector2::zeros(),
                valid: false,
                stopped: true,
                set_position,
                peer_fault: self.peer_fault,
            };
        }
        if period > 2.0 * self.params.servo_period {
            self.stats.overruns += 1;
        }
        self.last_state = *state;
        self.last_delta = *delta;
        self.last_valid = true;
        let stopped = self.peer_fault || self.held;
        let command = if stopped {
            self.stats.stops += 1;
            self.stop_command(state)
        } else if self.mode.is_dynamic() {
            WmrCommand::Torque(total)
        } else {
            WmrCommand::Velocity(law)
        };
        if let HeadingPspm::Dynamic(p) = &mut self.heading {
            // The velocity whose damping work is that of the torque actually
            // applied (the law's, or the brake's when stopped).
            let applied = command.value()[1] - if stopped { 0.0 } else { delta[1] };
            let v = accounting_velocity(
                &Vector1::new(state.omega),
                &Vector1::new(self.params.b_omega),
                &Vector1::new(law[1]),
                &Vector1::new(applied),
            );
            p.observe(&Vector1::new(state.phi), &v);
        }
        SlaveOutput {
            command,
            u: law,
            valid: true,
            stopped,
            set_position,
            peer_fault: self.peer_fault,
        }
    }

    /// A packet from the master, at the WMR state of this tick (before
    /// [`step`](Self::step)). In the
    /// heading modes `η₂q₂(k)` goes through the `u_ω` PSPM with the shuffled
    /// energy (credited `×ρρ_s`); otherwise the samples are used as
    /// received and the energy is ignored.
    pub fn receive(
        &mut self,
        packet: &MasterToSlave,
        state: &WmrMeasurement,
    ) -> Result<SlaveReception, PacketRejection> {
        let outcome = self.receive_inner(packet, state);
        self.stats.link.record(&outcome);
        outcome
    }

    fn receive_inner(
        &mut self,
        packet: &MasterToSlave,
        state: &WmrMeasurement,
    ) -> Result<SlaveReception, PacketRejection> {
        let screened = screen(
            &mut self.gate,
            self.mode,
            packet.seq,
            packet.flags,
            &packet.q,
            packet.energy,
        );
        if screened == Err(PacketRejection::PeerFault) {
            self.peer_fault = true;
        }
        screened?;
        let scaled = [
            self.scaling.eta1 * packet.q[0],
            self.scaling.eta2 * packet.q[1],
        ];
        let uses_phi = self.params.use_pspm && self.mode.steers_heading();
        if !(scaled.iter().all(|v| v.is_finite()) && (!uses_phi || state.phi.is_finite())) {
            return Err(PacketRejection::NonFinite);
        }
        let target = Vector1::new(scaled[1]);
        let x = Vector1::new(state.phi);
        let mut modulated = false;
        if self.params.use_pspm {
            match &mut self.heading {
                HeadingPspm::Dynamic(p) => {
                    modulated = p.receive(packet.seq, &x, &target, packet.energy)?.modulated;
                }
                HeadingPspm::Kinematic(p) => {
                    modulated = p.receive(packet.seq, &x, &target, packet.energy)?.modulated;
                }
                HeadingPspm::None => {}
            }
        }
        self.gate.accept(packet.seq)?;
        self.q = Vector2::from(packet.q);
        self.peer_fault = false;
        self.storage_after_reception = self.heading_storage(state.phi);
        Ok(SlaveReception {
            set_position: self.set_position(),
            modulated,
            energy: self.energy(),
        })
    }

    /// The packet to send now: the feedback of the last valid tick (see
    /// [`SlaveToMaster`]), the heading PSPM's outgoing energy (taken,
    /// converted to master joules `/ρ`), the next sequence number. After an
    /// invalid tick it is flagged faulty and carries no energy.
    pub fn packet(&mut self) -> SlaveToMaster {
        let seq = self.next_seq;
        self.next_seq = seq.wrapping_add(1);
        let (s, d) = (&self.last_state, &self.last_delta);
        let p = &self.params;
        let sc = &self.scaling;
        let forward = if self.mode.is_dynamic() {
            force_velocity_feedback(s.nu, d[0], p.b_nu)
        } else {
            s.nu
        };
        let steer = match self.mode {
            WmrMode::DynamicHeading | WmrMode::KinematicHeading => s.phi,
            WmrMode::DynamicRate => force_velocity_feedback(s.omega, d[1], p.b_omega),
            WmrMode::KinematicRate => s.omega,
        };
        let energy = if self.last_valid {
            let e = match &mut self.heading {
                HeadingPspm::Dynamic(p) => p.take_outgoing_energy(),
                HeadingPspm::Kinematic(p) => p.take_outgoing_energy(),
                HeadingPspm::None => 0.0,
            };
            sc.slave_energy_to_wire(e)
        } else {
            0.0
        };
        self.stats.link.sent += 1;
        SlaveToMaster {
            seq,
            signal: [forward / sc.eta1, steer / sc.eta2],
            energy,
            flags: PacketFlags::new(self.mode, !self.last_valid),
        }
    }

    /// `E_ω(k)` of the heading PSPM (slave units; 0 without one or when
    /// `use_pspm` is false).
    pub fn energy(&self) -> f64 {
        if !self.params.use_pspm {
            return 0.0;
        }
        match &self.heading {
            HeadingPspm::Dynamic(p) => p.energy(),
            HeadingPspm::Kinematic(p) => p.energy(),
            HeadingPspm::None => 0.0,
        }
    }

    /// The heading spring's storage `½k_ω(φ − q̄₂(k))²` at heading `phi`
    /// (J in mode 1, the storage (3.34) in mode 3; 0 in the rate modes).
    pub fn heading_storage(&self, phi: f64) -> f64 {
        let k = match self.mode {
            WmrMode::DynamicHeading => self.params.k_omega,
            WmrMode::KinematicHeading => self.params.k_omega_kinematic,
            _ => return 0.0,
        };
        let e = phi - self.set_position()[1];
        0.5 * k * e * e
    }

    /// The dissipation of the heading loop since its last accepted
    /// reception, not yet recycled (it is `D(k-1)` of the next one): mode 1,
    /// the sampled net damping dissipation of the PSPM; mode 3, the storage
    /// decrease (3.35) `V_ω(t_{k-1}) − V_ω(now)` at heading `phi`; 0 in the
    /// rate modes. It can be negative for a while (mode 1: the sampled
    /// spring leak; mode 3: a plant that does not follow its command, e.g.
    /// a saturated or lagging drive, or the tick order of the docs of
    /// [`WmrSlave`] not kept); the next reception charges it in full. So
    /// the storage inequalities (2.5)/(3.42) hold at every reception and,
    /// in between, up to `min(0, pending)`.
    pub fn pending_dissipation(&self, phi: f64) -> f64 {
        match &self.heading {
            HeadingPspm::Dynamic(p) => p.pending_dissipation(),
            HeadingPspm::Kinematic(_) => self.storage_after_reception - self.heading_storage(phi),
            HeadingPspm::None => 0.0,
        }
    }

    /// Counters of the heading PSPM, if the mode has one.
    pub fn heading_pspm_stats(&self) -> Option<&PspmStats> {
        match &self.heading {
            HeadingPspm::Dynamic(p) => Some(p.stats()),
            HeadingPspm::Kinematic(p) => Some(p.stats()),
            HeadingPspm::None => None,
        }
    }

    /// The mode.
    pub fn mode(&self) -> WmrMode {
        self.mode
    }

    /// The parameters.
    pub fn params(&self) -> &WmrSlaveParams {
        &self.params
    }

    /// The scalings.
    pub fn scaling(&self) -> &WmrScaling {
        &self.scaling
    }

    /// The last master packet was flagged faulty.
    pub fn peer_fault(&self) -> bool {
        self.peer_fault
    }

    /// Counters.
    pub fn stats(&self) -> &WmrSlaveStats {
        &self.stats
    }
}
