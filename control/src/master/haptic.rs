//! The 3-DOF haptic master control of §4.3.2: the law (4.36) with one PSPM
//! (4.37)-(4.38) on the received feedback `y(k)` of (4.35).

use nalgebra::Vector3;

use super::params::HapticParams;
use super::saturation::{accounting_velocity, saturate_norm};
use crate::error::ParamError;
use crate::pspm::{Accepted, Excess, Pspm, Rejection, SequenceGate, half_norm_sq};

/// The law (4.36) with erratum 4 of `docs/errata.md`:
/// `τ = −B q̇ − K₁ q − K (q − ȳ(k))` (the thesis prints `−K₁q̇`, but its
/// storage (4.39) and its steady state (4.40) both need the spring `K₁q`).
/// Diagonal gains as vectors; no guard (the caller checks finiteness).
pub fn haptic_law(
    damping: &Vector3<f64>,
    centring: &Vector3<f64>,
    coupling: &Vector3<f64>,
    q: &Vector3<f64>,
    q_dot: &Vector3<f64>,
    set_position: &Vector3<f64>,
) -> Vector3<f64> {
    -damping.component_mul(q_dot)
        - centring.component_mul(q)
        - coupling.component_mul(&(q - set_position))
}

/// What one servo tick of [`HapticMaster`] produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HapticOutput {
    /// The force to command to the device \[N\]: the law's force, radially
    /// saturated at `force_limit`; zero when `valid` is false.
    pub force: Vector3<f64>,
    /// The law's force (4.36) before saturation (zero when `valid` is
    /// false).
    pub law: Vector3<f64>,
    /// The law asked for more than `force_limit`.
    pub saturated: bool,
    /// `false` when an input (period, `q`, `q̇`) was not finite or the law
    /// overflowed: the safe output (zero force) was returned.
    pub valid: bool,
    /// `ȳ(k)`, the set-position the spring `K` coupled to \[m\].
    pub set_position: Vector3<f64>,
}

/// Counters of a [`HapticMaster`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct HapticStats {
    /// Servo ticks.
    pub steps: u64,
    /// Ticks that returned the safe output (non-finite input).
    pub invalid_inputs: u64,
    /// Ticks whose force was saturated.
    pub saturations: u64,
    /// Ticks whose period exceeded twice `servo_period` (the sampled-data
    /// damping margin is then not guaranteed; the exact `D_min` still
    /// charges the larger spring leak, so passivity holds but PSPM
    /// modulates more).
    pub overruns: u64,
    /// Receptions accepted.
    pub accepted: u64,
    /// Receptions refused (stale, duplicate or malformed).
    pub rejected: u64,
}

/// Master haptic control (4.34)-(4.38) of Th. 4.2 for a 3-DOF device.
///
/// Per servo tick `t_j`: first [`receive`](Self::receive) every feedback
/// packet `(seq, y(k))` that has arrived, with the measured `q(t_j)`; then
/// [`step`](Self::step) with the same `q` and `q̇`, and command the returned
/// force. This order makes the force held over `[t_j, t_{j+1})` use the
/// `ȳ(k)` whose energy jump PSPM just paid for at `q(t_j)` (the other
/// order would hold one period of force computed with the old set-position
/// and leave a `K·Δȳ·Δq` hole in the balance); the damping work of the
/// period that ends at `t_j` is recorded by `step` and recycled at the
/// next reception, which is exact too. Only one PSPM is used and its excess is discarded
/// (§4.3.2); `local_stiffness = K₁` so `D_min` charges the sampled leak of
/// both springs. With this and the saturation-exact accounting of
/// [`saturation`](super::saturation), Th. 4.2 i) holds for the sampled
/// loop, in the form (4.39) (`∫fᵀq̇ ≥ V_m(T) − V_m(0) + E(N) − E(0)`, hence
/// `∫fᵀq̇ ≥ −(V_m(0) + E(0))`), with
/// `V_m = ½‖q̇‖²_M + ½‖q‖²_{K₁} + ½‖q − ȳ(k)‖²_K`, whatever the delays,
/// losses and order of the feedback; under sustained saturation only up to
/// the PSPM's reported deficit (see [`saturation`](super::saturation)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HapticMaster {
    params: HapticParams,
    damping: Vector3<f64>,
    centring: Vector3<f64>,
    coupling: Vector3<f64>,
    pspm: Pspm<3>,
    /// Newest-only filter for the raw (`use_pspm = false`) mode.
    gate: SequenceGate,
    /// The raw set-position `y(k)` in the raw mode.
    raw: Vector3<f64>,
    /// Where the period that began at the last step started, booked from
    /// the device's reported work: `(q, W, ȳ)` at that step.
    work_from: Option<(Vector3<f64>, f64, Vector3<f64>)>,
    /// [`measured_work`](Self::measured_work) was called this tick.
    measured: bool,
    stats: HapticStats,
}

impl HapticMaster {
    /// A controller at device position `q0` (`ȳ(0) = q0`, Algorithm 1 step
    /// 1); validates the parameters.
    pub fn new(params: HapticParams, q0: Vector3<f64>) -> Result<Self, ParamError> {
        params.validate()?;
        let damping = params.damping_vector();
        let centring = params.centring_vector();
        let coupling = params.coupling_vector();
        let pspm = Pspm::new(
            coupling,
            damping,
            centring,
            params.reservoir.pspm(Excess::Discard, 1.0),
            q0,
        )?;
        Ok(Self {
            params,
            damping,
            centring,
            coupling,
            pspm,
            gate: SequenceGate::new(),
            raw: q0,
            work_from: None,
            measured: false,
            stats: HapticStats::default(),
        })
    }

    /// One servo tick: `period` the time since the previous tick \[s\], `q`
    /// \[m\], `q̇` [m/s]. Non-finite inputs give zero force (and break the
    /// PSPM's dissipation chain, so nothing is credited for the open
    /// period).
    pub fn step(&mut self, period: f64, q: &Vector3<f64>, q_dot: &Vector3<f64>) -> HapticOutput {
        self.stats.steps += 1;
        if !std::mem::take(&mut self.measured) {
            self.work_from = None;
        }
        let set_position = self.set_position();
        let finite = period.is_finite()
            && period > 0.0
            && q.iter().chain(q_dot.iter()).all(|v| v.is_finite());
        let law = if finite {
            haptic_law(
                &self.damping,
                &self.centring,
                &self.coupling,
                q,
                q_dot,
                &set_position,
            )
        } else {
            Vector3::repeat(f64::NAN)
        };
        if !law.iter().all(|v| v.is_finite()) {
            self.stats.invalid_inputs += 1;
            self.work_from = None;
            self.pspm
                .observe(&Vector3::repeat(f64::NAN), &Vector3::repeat(f64::NAN));
            return HapticOutput {
                force: Vector3::zeros(),
                law: Vector3::zeros(),
                saturated: false,
                valid: false,
                set_position,
            };
        }
        if period > 2.0 * self.params.servo_period {
            self.stats.overruns += 1;
        }
        let (force, saturated) = saturate_norm(&law, self.params.force_limit);
        self.stats.saturations += u64::from(saturated);
        let v_eff = accounting_velocity(q_dot, &self.damping, &law, &force);
        self.pspm.observe(q, &v_eff);
        HapticOutput {
            force,
            law,
            saturated,
            valid: true,
            set_position,
        }
    }

    /// The device's actuator has done `work` \[J\] up to this tick's reading
    /// `q`: `∫τᵀdq` of the force it really applied, over its encoder
    /// positions, as its driver books it (cumulative). Call after the
    /// tick's [`receive`](Self::receive)s and before [`step`](Self::step).
    /// The period since the last step is then booked from it, not from the
    /// force the law assumed held (errata item 8 made exact):
    /// `D = −ΔW − (V(q) − V(q₀))`, `V = ½‖q‖²_{K₁} + ½‖q − ȳ‖²_K` with the
    /// `ȳ` the last step's force used, so a command applied late, held
    /// past its period, let go by the amplifier or saturated by the device
    /// is charged for what it did. A first call (or one after a tick
    /// without it) only starts the chain; the period before it is booked
    /// with the held force as before. A non-finite `work` breaks the chain.
    pub fn measured_work(&mut self, q: &Vector3<f64>, work: f64) {
        self.measured = true;
        if let Some((q0, w0, y0)) = self.work_from {
            let v = |x: &Vector3<f64>| {
                half_norm_sq(&self.centring, x) + half_norm_sq(&self.coupling, &(x - y0))
            };
            let d = -(work - w0) - (v(q) - v(&q0));
            self.pspm.measured(q, d);
        }
        self.work_from = (work.is_finite() && q.iter().all(|v| v.is_finite()))
            .then(|| (*q, work, self.set_position()));
    }

    /// The device's force went to zero with the tip at `q` and stays zero
    /// until the next [`step`](Self::step): its amplifier let go of a
    /// stale force, or the loop commanded its safe state. The period that
    /// began at the last step is booked with the law's force up to `q` and
    /// with no force from `q` on (the velocity [`accounting_velocity`]
    /// gives for an applied force of zero, the law taken at `q` at rest:
    /// the next step then books `−ΔV` of the springs, the work a device
    /// that pushes nothing leaves them), so `D_min` counts only the work
    /// the device really did (errata items 8-9). Without it the books
    /// would keep the force held and credit or charge `τᵀΔq` that never
    /// happened. A non-finite `q` breaks the chain instead (nothing is
    /// credited for the open period).
    pub fn release(&mut self, q: &Vector3<f64>) {
        let zero = Vector3::zeros();
        let law = haptic_law(
            &self.damping,
            &self.centring,
            &self.coupling,
            q,
            &zero,
            &self.set_position(),
        );
        let v = accounting_velocity(&zero, &self.damping, &law, &zero);
        self.pspm.observe(q, &v);
    }

    /// A feedback reception `(seq, y(k))` of (4.35) at device position `q`
    /// (this tick's measurement, before [`step`](Self::step)). `y` is in device
    /// metres (already divided by `η`). No energy is shuffled in
    /// (`ΔE_y = 0`, §4.3.2).
    pub fn receive(
        &mut self,
        seq: u64,
        y: &Vector3<f64>,
        q: &Vector3<f64>,
    ) -> Result<Accepted<3>, Rejection> {
        let result = if self.params.use_pspm {
            self.pspm.receive(seq, q, y, 0.0)
        } else {
            self.receive_raw(seq, y, q)
        };
        match result {
            Ok(_) => self.stats.accepted += 1,
            Err(_) => self.stats.rejected += 1,
        }
        result
    }

    fn receive_raw(
        &mut self,
        seq: u64,
        y: &Vector3<f64>,
        q: &Vector3<f64>,
    ) -> Result<Accepted<3>, Rejection> {
        if !y.iter().chain(q.iter()).all(|v| v.is_finite()) {
            return Err(Rejection::NonFinite);
        }
        self.gate.accept(seq)?;
        let before = half_norm_sq(&self.coupling, &(q - self.raw));
        self.raw = *y;
        let after = half_norm_sq(&self.coupling, &(q - self.raw));
        Ok(Accepted {
            set_position: *y,
            modulated: false,
            energy: 0.0,
            excess: 0.0,
            d_min: 0.0,
            energy_jump: after - before,
            deficit: 0.0,
        })
    }

    /// The slave restarted (a new session: its sequence numbers start at
    /// 1 again): the sequence gates forget the last accepted number, so the
    /// new slave's feedback is taken from its first packet. `E(k)` and
    /// `ȳ(k)` carry over: Th. 4.2 i) and (4.39) hold across the switch for
    /// whatever `y(k)` the new slave sends, so its feedback is used at once
    /// through PSPM (the slave, not the master, waits for the operator's
    /// re-engage).
    pub fn new_session(&mut self) {
        self.pspm.new_session();
        self.gate = SequenceGate::new();
    }

    /// `ȳ(k)` now in force (the raw `y(k)` when `use_pspm` is false).
    pub fn set_position(&self) -> Vector3<f64> {
        if self.params.use_pspm {
            *self.pspm.set_position()
        } else {
            self.raw
        }
    }

    /// `E(k)` (zero when `use_pspm` is false).
    pub fn energy(&self) -> f64 {
        if self.params.use_pspm {
            self.pspm.energy()
        } else {
            0.0
        }
    }

    /// The net dissipation recorded since the last accepted reception and
    /// not yet credited to `E(k)` ([`Pspm::pending_dissipation`]): the
    /// pending term of (4.39) for the sampled loop (errata item 8). Zero
    /// when `use_pspm` is false (no reservoir is credited).
    pub fn pending_dissipation(&self) -> f64 {
        if self.params.use_pspm {
            self.pspm.pending_dissipation()
        } else {
            0.0
        }
    }

    /// The storage `V_m` of (4.39) without the kinetic term:
    /// `½‖q‖²_{K₁} + ½‖q − ȳ(k)‖²_K` at `q`.
    pub fn spring_energy(&self, q: &Vector3<f64>) -> f64 {
        half_norm_sq(&self.centring, q) + half_norm_sq(&self.coupling, &(q - self.set_position()))
    }

    /// The PSPM (its stats, pending dissipation, …).
    pub fn pspm(&self) -> &Pspm<3> {
        &self.pspm
    }

    /// Counters.
    pub fn stats(&self) -> &HapticStats {
        &self.stats
    }

    /// The parameters.
    pub fn params(&self) -> &HapticParams {
        &self.params
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn law_4_36_with_centring_on_position() {
        let b = Vector3::new(2.0, 3.0, 4.0);
        let k1 = Vector3::new(20.0, 10.0, 5.0);
        let k = Vector3::new(40.0, 30.0, 60.0);
        let q = Vector3::new(0.01, -0.02, 0.03);
        let qd = Vector3::new(0.1, 0.0, -0.2);
        let yb = Vector3::new(0.0, 0.01, 0.03);
        let tau = haptic_law(&b, &k1, &k, &q, &qd, &yb);
        // Hand-computed, axis by axis.
        let expect = Vector3::new(
            -2.0 * 0.1 - 20.0 * 0.01 - 40.0 * 0.01,
            -0.0 - 10.0 * -0.02 - 30.0 * (-0.02 - 0.01),
            -4.0 * -0.2 - 5.0 * 0.03 - 0.0,
        );
        assert!((tau - expect).norm() < 1e-14, "{tau} vs {expect}");
        // A velocity-only change must not move the K₁ term (the misprint
        // −K₁q̇ would): doubling q̇ changes τ by exactly −B q̇.
        let tau2 = haptic_law(&b, &k1, &k, &q, &(qd * 2.0), &yb);
        assert!((tau2 - tau + b.component_mul(&qd)).norm() < 1e-14);
    }

    #[test]
    fn non_finite_inputs_give_zero_force_and_are_counted() {
        let mut m = HapticMaster::new(HapticParams::default(), Vector3::zeros()).unwrap();
        let out = m.step(1e-3, &Vector3::new(f64::NAN, 0.0, 0.0), &Vector3::zeros());
        assert!(!out.valid);
        assert_eq!(out.force, Vector3::zeros());
        let out = m.step(f64::INFINITY, &Vector3::zeros(), &Vector3::zeros());
        assert!(!out.valid);
        let out = m.step(1e-3, &Vector3::new(1e308, 0.0, 0.0), &Vector3::zeros());
        assert!(!out.valid, "overflowing law must give the safe output");
        assert_eq!(m.stats().invalid_inputs, 3);
        assert!(
            m.receive(1, &Vector3::new(f64::NAN, 0.0, 0.0), &Vector3::zeros())
                .is_err()
        );
        let out = m.step(1e-3, &Vector3::new(0.01, 0.0, 0.0), &Vector3::zeros());
        assert!(out.valid);
        assert!((out.force[0] + 0.6).abs() < 1e-12);
    }

    /// The device pushes the law's force from `q0` to `x` and nothing from
    /// `x` to `q1`: with `release(x)` the books (springs plus pending
    /// dissipation) change by exactly minus the work the device did;
    /// without it they miss the force the books believed held from `x`.
    #[test]
    fn release_books_the_zero_force_exactly() {
        let books =
            |m: &HapticMaster, q: &Vector3<f64>| m.spring_energy(q) + m.pending_dissipation();
        let (q0, x, q1) = (
            Vector3::new(0.01, -0.02, 0.005),
            Vector3::new(0.013, -0.018, 0.004),
            Vector3::new(0.02, -0.01, 0.0),
        );
        let v0 = Vector3::new(0.3, 0.2, -0.1);
        for released in [true, false] {
            let mut m = HapticMaster::new(HapticParams::default(), Vector3::zeros()).unwrap();
            assert!(m.receive(1, &Vector3::new(0.004, 0.0, 0.0), &q0).is_ok());
            let tau = m.step(1e-3, &q0, &v0).force;
            let before = books(&m, &q0);
            if released {
                m.release(&x);
            }
            m.step(1e-3, &q1, &Vector3::zeros());
            let work = tau.dot(&(x - q0));
            let change = books(&m, &q1) - before;
            if released {
                assert!((change + work).abs() < 1e-15, "{change} vs {}", -work);
            } else {
                let missed = tau.dot(&(q1 - x));
                assert!((change + work + missed).abs() < 1e-15);
                assert!(missed.abs() > 1e-4, "the fault must show: {missed}");
            }
        }
        // At the last sample (the loop's own safe state): the held stretch
        // is empty, the rest is booked as no force.
        let mut m = HapticMaster::new(HapticParams::default(), Vector3::zeros()).unwrap();
        m.step(1e-3, &q0, &v0);
        let before = books(&m, &q0);
        m.release(&q0);
        m.release(&q0);
        m.step(1e-3, &q1, &Vector3::zeros());
        assert!((books(&m, &q1) - before).abs() < 1e-15);
    }

    #[test]
    fn measured_work_books_the_force_the_device_really_applied() {
        let books =
            |m: &HapticMaster, q: &Vector3<f64>| m.spring_energy(q) + m.pending_dissipation();
        let qs = [
            Vector3::new(0.01, -0.02, 0.005),
            Vector3::new(0.013, -0.018, 0.004),
            Vector3::new(0.02, -0.01, 0.0),
        ];
        let v = Vector3::new(0.3, 0.2, -0.1);
        // The set-position moves at every reception: the period's springs
        // are the ones its force used, not the ones just received.
        let ys = [
            Vector3::new(0.004, 0.0, 0.0),
            Vector3::new(0.008, 0.003, 0.0),
            Vector3::new(0.0, -0.004, 0.002),
        ];
        // The device applies each force on time: the measured books are the
        // held-force books, to round-off.
        let mut held = HapticMaster::new(HapticParams::default(), Vector3::zeros()).unwrap();
        let mut measured = held;
        let mut w = 0.0;
        let mut tau = Vector3::zeros();
        for (k, q) in qs.iter().enumerate() {
            if k > 0 {
                w += tau.dot(&(q - qs[k - 1]));
            }
            for m in [&mut held, &mut measured] {
                assert!(m.receive(k as u64 + 1, &ys[k], q).is_ok());
            }
            measured.measured_work(q, w);
            tau = held.step(1e-3, q, &v).force;
            assert_eq!(measured.step(1e-3, q, &v).force, tau);
            let (a, b) = (books(&held, q), books(&measured, q));
            assert!((a - b).abs() < 1e-15, "tick {k}: {a} vs {b}");
        }
        // The device applied the force of the tick before (the command came
        // late): the measured books change by minus the work really done;
        // the held-force books miss the difference.
        let mut m = HapticMaster::new(HapticParams::default(), Vector3::zeros()).unwrap();
        let stale = m.step(1e-3, &qs[0], &v).force;
        m.measured_work(&qs[1], 0.0);
        let fresh = m.step(1e-3, &qs[1], &v).force;
        let before = books(&m, &qs[1]);
        let mut unmeasured = m;
        let work = stale.dot(&(qs[2] - qs[1]));
        m.measured_work(&qs[2], work);
        m.step(1e-3, &qs[2], &v);
        unmeasured.step(1e-3, &qs[2], &v);
        assert!((books(&m, &qs[2]) - before + work).abs() < 1e-15);
        let missed = (fresh - stale).dot(&(qs[2] - qs[1]));
        let change = books(&unmeasured, &qs[2]) - before;
        assert!((change + work + missed).abs() < 1e-15);
        assert!(missed.abs() > 1e-5, "the fault must show: {missed}");
    }

    #[test]
    fn saturation_is_radial_and_counted() {
        let mut m = HapticMaster::new(HapticParams::default(), Vector3::zeros()).unwrap();
        // 20 N/m + 40 N/m at 0.1 m on two axes: |τ| = 6√2 = 8.49 N > 7.9 N.
        let out = m.step(1e-3, &Vector3::new(0.1, 0.1, 0.0), &Vector3::zeros());
        assert!(out.saturated);
        assert!((out.force.norm() - 7.9).abs() < 1e-12);
        assert!((out.force[0] - out.force[1]).abs() < 1e-15);
        assert_eq!(m.stats().saturations, 1);
        // Default gains at the ±5 cm workspace corner do not saturate.
        let out = m.step(
            1e-3,
            &Vector3::new(0.05, 0.05, 0.05),
            &Vector3::new(0.3, 0.3, 0.3),
        );
        assert!(!out.saturated);
    }

    #[test]
    fn duplicates_and_late_packets_are_refused_in_both_modes() {
        for use_pspm in [true, false] {
            let params = HapticParams {
                use_pspm,
                ..Default::default()
            };
            let mut m = HapticMaster::new(params, Vector3::zeros()).unwrap();
            let q = Vector3::zeros();
            m.step(1e-3, &q, &q);
            assert!(m.receive(5, &Vector3::new(0.001, 0.0, 0.0), &q).is_ok());
            assert_eq!(
                m.receive(5, &Vector3::new(0.002, 0.0, 0.0), &q),
                Err(Rejection::Duplicate)
            );
            assert_eq!(
                m.receive(4, &Vector3::new(0.002, 0.0, 0.0), &q),
                Err(Rejection::OutOfOrder)
            );
            assert_eq!(m.set_position(), Vector3::new(0.001, 0.0, 0.0));
            assert_eq!(m.stats().rejected, 2);
        }
    }

    #[test]
    fn a_new_session_takes_the_restarted_slaves_numbers_and_keeps_the_energy() {
        for use_pspm in [true, false] {
            let params = HapticParams {
                use_pspm,
                ..HapticParams::default()
            };
            let mut m = HapticMaster::new(params, Vector3::zeros()).unwrap();
            let q = Vector3::zeros();
            m.step(1e-3, &q, &q);
            assert!(m.receive(500, &Vector3::new(0.001, 0.0, 0.0), &q).is_ok());
            let (e, ybar) = (m.energy(), m.set_position());
            // The restarted slave numbers from 1: refused until the switch.
            assert_eq!(
                m.receive(1, &Vector3::new(0.002, 0.0, 0.0), &q),
                Err(Rejection::OutOfOrder)
            );
            m.new_session();
            assert_eq!((m.energy(), m.set_position()), (e, ybar), "carried over");
            assert!(m.receive(1, &Vector3::new(0.002, 0.0, 0.0), &q).is_ok());
            assert!(m.receive(2, &Vector3::new(0.002, 0.0, 0.0), &q).is_ok());
            assert_eq!(
                m.receive(2, &Vector3::new(0.003, 0.0, 0.0), &q),
                Err(Rejection::Duplicate)
            );
            assert_eq!(m.stats().accepted, 3);
        }
    }
}
