//! The virtual-environment loop's tick as a pure function of its state and
//! inputs (Drake style): [`VpCore::tick`] takes the clock, the flight
//! loop's estimate as read and the `q(k)` packets the link delivered, and
//! returns the feedback sends and the `vp/state` sample.
//! [`VpLoop`](super::virtual_point::VpLoop) calls it with what its topics
//! gave; `teleop replay` calls it with what a recording holds, so both
//! run the very same code.
//!
//! The order of operations is the simulator's slave tick: receptions
//! through the session and sequence gates, the link watchdog (hold, land,
//! deliberate re-engage), the virtual point (4.25)-(4.28), the feedback `y`
//! (4.35). A packet of a new master session (the master restarted) resets
//! the sequence gate and is a link loss: the virtual point stops until the
//! operator re-engages; a packet of a retired session is refused.
//!
//! A slave started at any time but the run's scheduled start (a restart)
//! begins in its hold state, exactly as after a link loss: the virtual
//! point is placed where the vehicle's first fresh estimate puts it and
//! stays there (motors idle if the vehicle is on the ground), and only a
//! packet with the operator's re-engage flag makes it follow `q(k)`.

use nalgebra::Vector3;
use teleop_control::pspm::SequenceGate;
use teleop_control::uav::DesiredTrajectory;
use teleop_control::virtual_point::{VirtualPoint, VirtualPointParams, VpOutput};
use teleop_control::watchdog::{LinkState, LinkWatchdog, WatchdogParams};
use teleop_link::Admission;
use teleop_roles::SendTimer;
use teleop_sim::scenario::uav::teleop::link_state_code;
use teleop_topics::{DownSample, UavEstimateSample, VpState, all_finite, flags};

use super::{arr, due_sends, nanos, secs, v3};
use crate::link::SessionLedger;

/// An estimate older than this is no estimate: the virtual point stops
/// (the slave's safe state) until a fresh one arrives \[s\].
pub const ESTIMATE_TIMEOUT: f64 = 0.5;

/// A vehicle this close above the ground (or below it) when the virtual
/// point is placed in the hold state is on the ground: its motors stay
/// idle until the operator re-engages \[m\] (3 cm: the simulator's
/// touch-down margin).
pub const ON_GROUND: f64 = 0.03;

/// A `q(k)` packet as the virtual point uses it (decoded and checked by
/// the link's receiver).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct UpPacket {
    /// The master's session (the session gate's).
    pub session: u64,
    /// Sequence number (the gate's).
    pub seq: u64,
    /// Device-reading time of the sample \[ns\].
    pub origin_t_ns: u64,
    /// The master's position `q(k)` \[m\]; finite.
    pub sample: [f64; 3],
    /// The packet's flags ([`flags::REENGAGE`], ...).
    pub flags: u32,
}

/// The parameters of a [`VpCore`] (sections of the run's config).
#[derive(Debug, Clone, Copy)]
pub struct VpSettings {
    /// Virtual point and obstacles.
    pub virtual_point: VirtualPointParams,
    /// Link watchdog.
    pub watchdog: WatchdogParams,
    /// Start position (NED) \[m\].
    pub start: Vector3<f64>,
    /// Loop period \[s\].
    pub period: f64,
    /// Feedback send period \[s\].
    pub send_period: f64,
    /// Descent speed when landing \[m/s\].
    pub landing_speed: f64,
    /// Ground altitude `z` (NED) \[m\].
    pub ground_z: f64,
    /// Start in the hold state, awaiting the operator's re-engage: any
    /// start but the run's scheduled one (see the module documentation).
    pub start_held: bool,
}

impl VpSettings {
    /// The settings of a run's scenario `s`, starting engaged (the run's
    /// scheduled start; set [`start_held`](Self::start_held) otherwise).
    pub fn of(s: &teleop_sim::scenario::uav::teleop::Config) -> Self {
        Self {
            virtual_point: s.virtual_point,
            watchdog: s.watchdog,
            start: Vector3::from(s.start),
            period: s.loops.virtual_point,
            send_period: s.link.slave_to_master.send_period,
            landing_speed: s.checks.landing_speed,
            ground_z: s.quadrotor.ground_z,
            start_held: false,
        }
    }
}

/// What the core counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct VpCoreCounts {
    /// `q(k)` packets given to the core.
    pub received: u64,
    /// Accepted by the sequence gate.
    pub accepted: u64,
    /// Refused by the gates (stale, duplicate, retired session).
    pub rejected: u64,
    /// Ticks without a valid, fresh UAV estimate (virtual point stopped).
    pub bad_inputs: u64,
}

/// What one tick produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VpTick {
    /// How many feedback packets to send this tick (each is `down`).
    pub sends: u64,
    /// The feedback packet `y(k)` (header left to the publisher).
    pub down: DownSample,
    /// The state to publish (header left to the publisher).
    pub state: VpState,
    /// The last of this tick's `packets` the gates accepted (the one to
    /// echo back), if any.
    pub echo: Option<usize>,
}

/// The slave's gate, watchdog, virtual point and send timer, stepped by
/// [`tick`](Self::tick).
pub struct VpCore {
    sessions: SessionLedger,
    gate: SequenceGate,
    watchdog: LinkWatchdog,
    vp: VirtualPoint,
    timer: SendTimer,
    dt: f64,
    landing_speed: f64,
    ground_z: f64,
    q_k: Vector3<f64>,
    q_origin_t_ns: u64,
    out: VpOutput,
    desired: DesiredTrajectory,
    landing_z: Option<f64>,
    placed: bool,
    state: LinkState,
    feedback: Vector3<f64>,
    estimate: Option<(f64, Vector3<f64>, Vector3<f64>)>,
    counts: VpCoreCounts,
}

impl VpCore {
    /// The core with settings `s`, started at `t0` (seconds).
    pub fn new(s: &VpSettings, t0: f64) -> Result<Self, teleop_control::ParamError> {
        let vp = VirtualPoint::new(s.virtual_point, s.start)?;
        let out = *vp.output();
        let (watchdog, state) = if s.start_held {
            let w = LinkWatchdog::awaiting_reengage(s.watchdog, t0)?;
            (w, LinkState::AwaitingReengage)
        } else {
            (LinkWatchdog::new(s.watchdog, t0)?, LinkState::Engaged)
        };
        Ok(Self {
            sessions: SessionLedger::new(),
            gate: SequenceGate::new(),
            watchdog,
            timer: SendTimer::from_secs(s.send_period)?.with_phase(nanos(t0)),
            vp,
            dt: s.period,
            landing_speed: s.landing_speed,
            ground_z: s.ground_z,
            q_k: Vector3::zeros(),
            q_origin_t_ns: 0,
            out,
            desired: DesiredTrajectory::hold(s.start),
            landing_z: None,
            placed: false,
            state,
            feedback: Vector3::zeros(),
            estimate: None,
            counts: VpCoreCounts::default(),
        })
    }

    /// One tick at `t`: `estimate` is the `uav/estimate` sample read this
    /// tick (`None`: nothing new, the last is kept), `packets` the `q(k)`
    /// receptions in arrival order. An invalid or non-finite estimate, or
    /// one older than [`ESTIMATE_TIMEOUT`], stops the virtual point (safe
    /// state). Allocation-free.
    pub fn tick(
        &mut self,
        t: f64,
        estimate: Option<&UavEstimateSample>,
        packets: &[UpPacket],
    ) -> VpTick {
        self.read_estimate(t, estimate);
        let mut echo = None;
        for (i, p) in packets.iter().enumerate() {
            self.counts.received += 1;
            let opened = match self.sessions.admit(t, p.session) {
                Ok(Admission::Switched { .. }) => {
                    // The master restarted: its numbers start again, and
                    // nothing moves until the operator re-engages.
                    self.gate = SequenceGate::new();
                    self.watchdog.peer_restarted(t);
                    true
                }
                Ok(_) => false,
                Err(_) => {
                    self.counts.rejected += 1;
                    continue;
                }
            };
            if self.gate.accept(p.seq).is_ok() {
                self.counts.accepted += 1;
                self.sessions.accepted();
                echo = Some(i);
                self.q_k = v3(&p.sample);
                self.q_origin_t_ns = p.origin_t_ns;
                let reengage = !opened && p.flags & flags::REENGAGE != 0;
                self.watchdog.packet(t, reengage);
            } else {
                self.counts.rejected += 1;
                self.sessions.rejected();
            }
        }
        let state = self.watchdog.update(t);
        let fresh = self.estimate.filter(|(te, ..)| t - te <= ESTIMATE_TIMEOUT);
        if fresh.is_none() && self.estimate.is_some() {
            // Stale (the flight loop stopped publishing): safe state.
            self.counts.bad_inputs += 1;
        }
        match fresh {
            Some((_, p, _)) if !self.placed => self.place(state, p),
            Some(_) => {}
            // No estimate: no trajectory the flight loop could trust.
            None => self.placed = false,
        }
        match state {
            LinkState::Engaged if fresh.is_some() => {
                if self.state != LinkState::Engaged || self.vp.is_stopped() {
                    // Coming back: restart the virtual point where the
                    // UAV is, so it does not jump.
                    if let Some((_, p, _)) = fresh {
                        let _ = self.vp.reset(p);
                    }
                    self.vp.resume();
                    self.landing_z = None;
                }
                self.out = self.vp.step(self.dt, &self.q_k);
                self.desired = self.out.trajectory();
            }
            LinkState::Engaged | LinkState::Holding | LinkState::AwaitingReengage => {
                if self.landing_z.is_none() {
                    self.vp.stop();
                    self.out = self.vp.step(self.dt, &self.q_k);
                    self.desired = self.out.trajectory();
                }
            }
            LinkState::Landing => self.land(),
        }
        self.state = state;
        let velocity = fresh.map_or_else(Vector3::zeros, |(_, _, v)| v);
        self.feedback = self.vp.feedback(&velocity);
        VpTick {
            sends: due_sends(&mut self.timer, t, 4),
            down: DownSample {
                y: arr(&self.feedback),
                ..Default::default()
            },
            state: self.state_sample(),
            echo,
        }
    }

    fn read_estimate(&mut self, t: f64, estimate: Option<&UavEstimateSample>) {
        match estimate {
            Some(e) if e.valid != 0 && all_finite(&e.position) && all_finite(&e.velocity) => {
                let te = secs(e.header.t_ns).min(t);
                self.estimate = Some((te, v3(&e.position), v3(&e.velocity)));
            }
            // No frame yet (start-up, or the estimator lost the vehicle).
            Some(e) if e.valid == 0 => self.estimate = None,
            Some(_) => {
                self.counts.bad_inputs += 1;
                self.estimate = None;
            }
            None => {}
        }
    }

    /// Put the virtual point at the vehicle's estimated position `p` (the
    /// first fresh estimate since none was): stopped there unless the link
    /// is engaged, and, in the hold state, on the ground the motors stay
    /// idle (the landed target) until the operator re-engages.
    /// A vehicle inside an obstacle's floor sphere cannot be placed: the
    /// point stays unplaced and the flight loop holds the vehicle.
    fn place(&mut self, state: LinkState, p: Vector3<f64>) {
        if self.vp.reset(p).is_err() {
            return;
        }
        self.vp.stop();
        self.out = *self.vp.output();
        self.desired = DesiredTrajectory::hold(p);
        self.placed = true;
        if state != LinkState::Engaged && p.z >= self.ground_z - ON_GROUND {
            self.landing_z = Some(self.ground_z);
        }
    }

    fn land(&mut self) {
        self.vp.halt();
        let z = self.landing_z.get_or_insert(self.desired.x.z);
        *z = (*z + self.landing_speed * self.dt).min(self.ground_z);
        let z = *z;
        let x = self.desired.x;
        self.desired = DesiredTrajectory::hold(Vector3::new(x.x, x.y, z));
        self.desired.v.z = if z < self.ground_z {
            self.landing_speed
        } else {
            0.0
        };
    }

    fn state_sample(&self) -> VpState {
        let d = &self.desired;
        VpState {
            x: arr(&d.x),
            v: arr(&d.v),
            a: arr(&d.a),
            j: arr(&d.j),
            p: arr(&self.out.p),
            p_dot: arr(&self.out.p_dot),
            gradient: arr(&self.out.gradient),
            feedback: arr(&self.feedback),
            link_state: link_state_code(self.state) as u32,
            landed: u32::from(self.landing_z.is_some_and(|z| z >= self.ground_z)),
            placed: u32::from(self.placed),
            up_received: self.counts.received,
            up_accepted: self.counts.accepted,
            up_rejected: self.counts.rejected,
            bad_inputs: self.counts.bad_inputs,
            origin_t_ns: self.q_origin_t_ns,
            ..Default::default()
        }
    }

    /// The counts so far.
    pub fn counts(&self) -> VpCoreCounts {
        self.counts
    }

    /// The watchdog (trips, state).
    pub fn watchdog(&self) -> &LinkWatchdog {
        &self.watchdog
    }

    /// The master's sessions seen (switches, refusals, per-session counts).
    pub fn sessions(&self) -> &SessionLedger {
        &self.sessions
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use teleop_sim::scenario::uav::teleop::{TELEOP, load_config};
    use teleop_topics::Header;

    /// A valid estimate `k` at `t`, the UAV at `position`.
    fn estimate_at(k: u64, t: f64, position: [f64; 3]) -> UavEstimateSample {
        UavEstimateSample {
            header: Header {
                seq: k,
                t_ns: nanos(t),
            },
            position,
            valid: 1,
            ..Default::default()
        }
    }

    /// `uav_teleop`'s virtual point, the master pushing 3 cm north, fed a
    /// valid estimate every tick; `nan_at` replaces the estimate at that
    /// tick by one with a NaN position, and none arrives after it. The
    /// speed `|ṗ|` after `ticks` ticks.
    fn drive(ticks: u64, nan_at: Option<u64>) -> (f64, VpCoreCounts) {
        let cfg = load_config(TELEOP, None).unwrap();
        let mut core = VpCore::new(&VpSettings::of(&cfg), 0.0).unwrap();
        let mut speed = 0.0;
        for k in 1..=ticks {
            let t = k as f64 * cfg.loops.virtual_point;
            let mut e = estimate_at(k, t, cfg.start);
            let estimate = match nan_at {
                Some(n) if k == n => {
                    e.position[0] = f64::NAN;
                    Some(e)
                }
                Some(n) if k > n => None,
                _ => Some(e),
            };
            let packet = UpPacket {
                session: 1,
                seq: k,
                origin_t_ns: nanos(t),
                sample: [0.03, 0.0, 0.0],
                flags: 0,
            };
            let out = core.tick(t, estimate.as_ref(), &[packet]);
            speed = v3(&out.state.p_dot).norm();
        }
        (speed, core.counts())
    }

    /// A NaN estimate is refused and counted, and the virtual point stops
    /// following `q(k)` (the slave's safe state): 1 s later it has slowed
    /// to a fraction of the speed it keeps with valid estimates.
    #[test]
    fn a_nan_estimate_stops_the_virtual_point() {
        let (moving, good) = drive(150, None);
        let (stopping, bad) = drive(150, Some(50));
        assert_eq!(good.bad_inputs, 0);
        assert!(bad.bad_inputs >= 1, "{bad:?}");
        assert!(
            moving > 0.01,
            "the pushed virtual point moves: {moving} m/s"
        );
        assert!(
            stopping < 0.2 * moving,
            "stopped {stopping} m/s vs following {moving} m/s"
        );
    }

    /// A slave over a vehicle at `at` (away from the start, as one the
    /// failsafe flew on; clear of the obstacle's field), the master pushing
    /// 3 cm east in every packet, re-engage flagged from tick `press` on:
    /// each tick's state.
    fn restart(start_held: bool, at: [f64; 3], press: u64) -> Vec<VpState> {
        let cfg = load_config(TELEOP, None).unwrap();
        let s = VpSettings {
            start_held,
            ..VpSettings::of(&cfg)
        };
        let mut core = VpCore::new(&s, 0.0).unwrap();
        (1..=300u64)
            .map(|k| {
                let t = k as f64 * cfg.loops.virtual_point;
                // No estimate in the first 20 ticks (the flight loop has
                // no frame yet), then one each tick.
                let e = (k > 20).then(|| UavEstimateSample {
                    header: Header {
                        seq: k,
                        t_ns: nanos(t),
                    },
                    position: at,
                    valid: 1,
                    ..Default::default()
                });
                let packet = UpPacket {
                    seq: 1000 + k,
                    session: 7,
                    origin_t_ns: nanos(t),
                    sample: [0.0, 0.03, 0.0],
                    flags: if k >= press { flags::REENGAGE } else { 0 },
                };
                core.tick(t, e.as_ref(), &[packet]).state
            })
            .collect()
    }

    /// Started held, the slave publishes no placed trajectory before the
    /// first estimate, then holds the vehicle where it is (the virtual
    /// point at the estimate, not at the configured start, at rest) while
    /// the master pushes, and follows only from the operator's re-engage
    /// on; started engaged (the run's scheduled start) the same push moves
    /// it at once: the check fails on a slave that engages at once.
    #[test]
    fn a_slave_started_held_waits_for_the_operators_reengage() {
        let at = [0.0, -3.0, -1.0];
        let held = restart(true, at, 200);
        assert!(held[..20].iter().all(|s| s.placed == 0), "{:?}", held[0]);
        for s in &held[20..199] {
            assert_eq!(s.placed, 1);
            assert_eq!(s.link_state, 3, "{s:?}");
            assert!((v3(&s.p) - v3(&at)).norm() < 1e-9, "{:?}", s.p);
            assert!(v3(&s.p_dot).norm() < 1e-9 && v3(&s.v).norm() < 1e-9);
        }
        let after = &held[299];
        assert_eq!(after.link_state, 0);
        assert!(
            after.p_dot[1] > 0.1,
            "not following after the press: {after:?}"
        );
        let engaged = restart(false, at, u64::MAX);
        assert!(
            engaged[150].p_dot[1] > 0.1,
            "the scheduled start follows at once: {:?}",
            engaged[150]
        );
    }

    /// Started held with the vehicle on the ground (the failsafe landed
    /// it): the motors stay idle (`landed`) until the operator re-engages.
    #[test]
    fn a_slave_started_held_over_a_landed_vehicle_keeps_its_motors_idle() {
        let ground = [0.0, -3.0, 0.0];
        let held = restart(true, ground, 200);
        assert!(
            held[25..199].iter().all(|s| s.landed == 1),
            "{:?}",
            held[25]
        );
        assert_eq!(held[299].landed, 0);
        let airborne = restart(true, [0.0, -3.0, -1.0], 200);
        assert!(airborne[25..199].iter().all(|s| s.landed == 0));
    }

    /// `uav_teleop`'s virtual point fed a valid estimate every tick and
    /// one `q(k)` packet per tick from `packet(k)` (`None`: none that
    /// tick); the `(tick, |ṗ|, link state code)` of every tick, and the
    /// core.
    fn drive_packets(
        ticks: u64,
        packet: impl Fn(u64) -> Option<UpPacket>,
    ) -> (Vec<(u64, f64, u32)>, VpCore) {
        let cfg = load_config(TELEOP, None).unwrap();
        let mut core = VpCore::new(&VpSettings::of(&cfg), 0.0).unwrap();
        let mut out = Vec::new();
        for k in 1..=ticks {
            let t = k as f64 * cfg.loops.virtual_point;
            let e = estimate_at(k, t, cfg.start);
            let p = packet(k);
            let tick = core.tick(t, Some(&e), p.as_slice());
            if p.is_none() {
                assert_eq!(tick.echo, None, "an echo only of a packet given");
            }
            out.push((k, v3(&tick.state.p_dot).norm(), tick.state.link_state));
        }
        (out, core)
    }

    const OLD: u64 = 0x0A0A;
    const NEW: u64 = 0x0B0B;

    /// The master pushes 3 cm north; at tick 100 a new master (session
    /// `NEW`) takes over with no silence, its numbers from 1; the
    /// operator presses re-engage from tick 250. At tick 150 a packet of
    /// the old session is replayed with a number far above the new ones.
    fn restart_scenario(k: u64) -> Option<UpPacket> {
        let push = [0.03, 0.0, 0.0];
        Some(match k {
            1..=99 => UpPacket {
                session: OLD,
                seq: 1000 + k,
                sample: push,
                ..Default::default()
            },
            150 => UpPacket {
                session: OLD,
                seq: 5000,
                sample: [-0.03, 0.0, 0.0],
                flags: flags::REENGAGE,
                ..Default::default()
            },
            _ => UpPacket {
                session: NEW,
                seq: k - 99,
                sample: push,
                flags: if k >= 250 { flags::REENGAGE } else { 0 },
                ..Default::default()
            },
        })
    }

    /// A new master session with no silence before it is a link loss: the
    /// virtual point stops and waits for re-engage (code 3), from the new
    /// master's first packet on; the replayed packet of the old session is
    /// refused and counted; after the re-engage the virtual point follows
    /// the new master. Fails if the switch does not reset the sequence gate
    /// (the new master is refused until its numbers pass 1099: it never
    /// re-engages), is not treated as a link loss (the virtual point keeps
    /// moving), or does not retire the old session (the replay is taken,
    /// switching back).
    #[test]
    fn a_new_master_session_stops_the_virtual_point_until_re_engaged() {
        let (ticks, core) = drive_packets(400, restart_scenario);
        let speed = |k: u64| ticks[k as usize - 1].1;
        let state = |k: u64| ticks[k as usize - 1].2;
        assert!(speed(99) > 0.1, "following the old master: {}", speed(99));
        assert!((100..250).all(|k| state(k) == 3), "awaiting re-engage");
        // Stopped within the filter's settling (4 / a = 0.4 s) of the
        // switch, and holding still until the re-engage.
        let held = (150..250).map(speed).fold(0.0, f64::max);
        assert!(held < 0.02, "held at {held} m/s");
        assert!((252..400).all(|k| state(k) == 0), "re-engaged");
        assert!(speed(399) > 0.1, "following the new master: {}", speed(399));
        let l = core.sessions();
        assert_eq!((l.gate().switches(), l.gate().refused()), (1, 1));
        assert_eq!(l.sessions(), 2);
        let new = l.rows()[1];
        assert_eq!(new.id, NEW);
        assert_eq!(new.before_first_accept, 0, "accepted from its first packet");
        assert_eq!((new.received, new.accepted), (300, 300));
        assert_eq!(core.watchdog().trips(), 1);
        assert_eq!(core.counts().rejected, 1);
    }

    /// The packet that opens a new session cannot re-engage by itself: a
    /// new master whose operator holds the button from its first packet
    /// re-engages on its second.
    #[test]
    fn the_first_packet_of_a_session_does_not_re_engage() {
        let (ticks, _) = drive_packets(120, |k| {
            Some(UpPacket {
                session: if k < 100 { OLD } else { NEW },
                seq: k,
                sample: [0.03, 0.0, 0.0],
                flags: if k >= 100 { flags::REENGAGE } else { 0 },
                ..Default::default()
            })
        });
        assert_eq!(ticks[99].2, 3, "the switch: awaiting re-engage");
        assert_eq!(ticks[100].2, 0, "the next packet's button re-engages");
    }
}
