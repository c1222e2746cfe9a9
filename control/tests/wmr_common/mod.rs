//! Shared harness of the WMR tests: ideal plants integrated exactly over
//! each held command, a delay line with loss, duplication and reordering,
//! and the complete master ↔ slave loop with its port-energy bookkeeping.

#![allow(dead_code)]

use nalgebra::Vector2;
use teleop_control::wmr::{
    MasterToSlave, SlaveToMaster, WmrCommand, WmrMaster, WmrMasterParams, WmrMeasurement, WmrMode,
    WmrScaling, WmrSlave, WmrSlaveParams,
};

/// Deterministic xorshift64* generator.
pub struct Rng(pub u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// A one-way network: each packet is lost, or delivered after a delay
/// drawn per packet (so packets overtake each other), sometimes twice.
pub struct DelayLine<P: Copy> {
    pub in_flight: Vec<(f64, P)>,
    pub loss: f64,
    pub duplicate: f64,
    pub delay: (f64, f64),
}

impl<P: Copy> DelayLine<P> {
    pub fn new(loss: f64, duplicate: f64, delay: (f64, f64)) -> Self {
        Self {
            in_flight: Vec::new(),
            loss,
            duplicate,
            delay,
        }
    }
    pub fn send(&mut self, now: f64, p: P, rng: &mut Rng) {
        if rng.next() < self.loss {
            return;
        }
        self.in_flight
            .push((now + rng.range(self.delay.0, self.delay.1), p));
        if rng.next() < self.duplicate {
            self.in_flight
                .push((now + rng.range(self.delay.0, self.delay.1), p));
        }
    }
    /// Packets due by `now`, in arrival-list order (not send order).
    pub fn deliver(&mut self, now: f64, out: &mut Vec<P>) {
        out.clear();
        let mut i = 0;
        while i < self.in_flight.len() {
            if self.in_flight[i].0 <= now + 1e-12 {
                out.push(self.in_flight.swap_remove(i).1);
            } else {
                i += 1;
            }
        }
    }
}

/// The 2-DOF joystick (3.5), `h q̈ = c + f`, exact for held `c + f`.
#[derive(Clone, Copy)]
pub struct Joystick {
    pub h: f64,
    pub q: Vector2<f64>,
    pub v: Vector2<f64>,
}

impl Joystick {
    /// Advance by `dt` under held `force`; returns the displacement.
    pub fn advance(&mut self, dt: f64, force: &Vector2<f64>) -> Vector2<f64> {
        let a = force / self.h;
        let dq = self.v * dt + a * (0.5 * dt * dt);
        self.q += dq;
        self.v += a * dt;
        dq
    }
}

/// Ideal WMR plant: dynamic (3.3) with `d = 0` (`m ν̇ = u_ν`, `I ω̇ = u_ω`)
/// or kinematic (3.4); pose by (3.1). Exact for held commands (pose by
/// small sub-steps).
#[derive(Clone, Copy)]
pub struct Wmr {
    pub mass: f64,
    pub inertia: f64,
    pub x: f64,
    pub y: f64,
    pub phi: f64,
    pub nu: f64,
    pub omega: f64,
}

impl Wmr {
    pub fn new() -> Self {
        Wmr {
            mass: 12.0,
            inertia: 0.35,
            x: 0.0,
            y: 0.0,
            phi: 0.0,
            nu: 0.0,
            omega: 0.0,
        }
    }
    pub fn state(&self) -> WmrMeasurement {
        WmrMeasurement {
            nu: self.nu,
            omega: self.omega,
            phi: self.phi,
        }
    }
    /// Advance by `dt` under the held command; returns `Δφ`.
    pub fn advance(&mut self, dt: f64, cmd: &WmrCommand) -> f64 {
        let phi0 = self.phi;
        match cmd {
            WmrCommand::Torque(u) => {
                let (a, al) = (u[0] / self.mass, u[1] / self.inertia);
                let n = 4;
                let h = dt / n as f64;
                for _ in 0..n {
                    let phi_mid = self.phi + self.omega * 0.5 * h + 0.125 * al * h * h;
                    let nu_mid = self.nu + 0.5 * a * h;
                    self.x += nu_mid * phi_mid.cos() * h;
                    self.y += nu_mid * phi_mid.sin() * h;
                    self.phi += self.omega * h + 0.5 * al * h * h;
                    self.nu += a * h;
                    self.omega += al * h;
                }
            }
            WmrCommand::Velocity(u) => {
                self.nu = u[0];
                self.omega = u[1];
                let phi_mid = self.phi + 0.5 * self.omega * dt;
                self.x += self.nu * phi_mid.cos() * dt;
                self.y += self.nu * phi_mid.sin() * dt;
                self.phi += self.omega * dt;
            }
        }
        self.phi - phi0
    }
    pub fn kinetic_omega(&self) -> f64 {
        0.5 * self.inertia * self.omega * self.omega
    }
}

/// The environment force the slave renders, from the WMR's pose.
pub type Environment = fn(&Wmr, f64) -> Vector2<f64>;

pub fn no_environment(_: &Wmr, _: f64) -> Vector2<f64> {
    Vector2::zeros()
}

/// Network and timing of one loop run.
#[derive(Clone, Copy)]
pub struct Network {
    pub loss: f64,
    pub duplicate: f64,
    /// One-way delay range [s].
    pub delay: (f64, f64),
    /// Packet separation range [s] (both directions).
    pub separation: (f64, f64),
}

impl Network {
    /// Packets every slave tick, no delay, no loss.
    pub fn ideal() -> Self {
        Network {
            loss: 0.0,
            duplicate: 0.0,
            delay: (0.0, 0.0),
            separation: (0.002, 0.002),
        }
    }
}

/// Master ↔ slave loop with ideal plants, master at 1 kHz, slave at
/// 500 Hz. Energy bookkeeping per port for the passivity tests.
pub struct Loop {
    pub mode: WmrMode,
    pub scaling: WmrScaling,
    pub master: WmrMaster,
    pub slave: WmrSlave,
    pub stick: Joystick,
    pub wmr: Wmr,
    pub to_slave: DelayLine<MasterToSlave>,
    pub to_master: DelayLine<SlaveToMaster>,
    pub rng: Rng,
    pub net: Network,
    pub t: f64,
    pub tick: u64,
    next_master_send: f64,
    next_slave_send: f64,
    pub slave_cmd: WmrCommand,
    pub delta: Vector2<f64>,
    /// `∫ f_i q̇_i` per master axis [J].
    pub human_work: [f64; 2],
    /// `∫ δ_ω ω` [J] (slave environment port of (3.14)).
    pub env_work_omega: f64,
    /// The master's last applied force.
    pub force: Vector2<f64>,
    /// The last master `q` sent in an accepted packet (for Th. 3.3).
    pub last_accepted_q: Option<[f64; 2]>,
    inbox_s: Vec<MasterToSlave>,
    inbox_m: Vec<SlaveToMaster>,
}

pub const MASTER_DT: f64 = 1e-3;
pub const SLAVE_DT: f64 = 2e-3;

impl Loop {
    pub fn new(
        mode: WmrMode,
        master: WmrMasterParams,
        slave: WmrSlaveParams,
        scaling: WmrScaling,
        net: Network,
        seed: u64,
    ) -> Self {
        let wmr = Wmr::new();
        let stick = Joystick {
            h: 0.045,
            q: Vector2::zeros(),
            v: Vector2::zeros(),
        };
        let m = WmrMaster::new(mode, master, &scaling, stick.q).unwrap();
        let s = WmrSlave::new(mode, slave, &scaling, &wmr.state()).unwrap();
        let slave_cmd = if mode.is_dynamic() {
            WmrCommand::Torque(Vector2::zeros())
        } else {
            WmrCommand::Velocity(Vector2::zeros())
        };
        Loop {
            mode,
            scaling,
            master: m,
            slave: s,
            stick,
            wmr,
            to_slave: DelayLine::new(net.loss, net.duplicate, net.delay),
            to_master: DelayLine::new(net.loss, net.duplicate, net.delay),
            rng: Rng::new(seed),
            net,
            t: 0.0,
            tick: 0,
            next_master_send: 0.0,
            next_slave_send: 0.0,
            slave_cmd,
            delta: Vector2::zeros(),
            human_work: [0.0; 2],
            env_work_omega: 0.0,
            force: Vector2::zeros(),
            last_accepted_q: None,
            inbox_s: Vec::new(),
            inbox_m: Vec::new(),
        }
    }

    /// The controllers' part of one master tick at time `t`: master
    /// receptions, step, send; on even ticks the same for the slave. Then the
    /// plants are advanced by one master period under the human force `f`.
    /// Returns `true` on ticks where both sides just stepped (the instants
    /// at which the bounds are checked, before the plants move).
    pub fn controllers(&mut self, env: Environment) -> bool {
        let t = self.t;
        self.to_master.deliver(t, &mut self.inbox_m);
        for p in self.inbox_m.iter() {
            let _ = self.master.receive(p, &self.stick.q);
        }
        let out = self.master.step(MASTER_DT, &self.stick.q, &self.stick.v);
        self.force = out.force;
        if t + 1e-12 >= self.next_master_send {
            let p = self.master.packet();
            self.to_slave.send(t, p, &mut self.rng);
            self.next_master_send =
                t + self.rng.range(self.net.separation.0, self.net.separation.1);
        }
        let slave_tick = self.tick.is_multiple_of(2);
        if slave_tick {
            self.delta = env(&self.wmr, t);
            let state = self.wmr.state();
            self.to_slave.deliver(t, &mut self.inbox_s);
            for p in self.inbox_s.iter() {
                if self.slave.receive(p, &state).is_ok() {
                    self.last_accepted_q = Some(p.q);
                }
            }
            let out = self.slave.step(SLAVE_DT, &state, &self.delta);
            self.slave_cmd = out.command;
            if t + 1e-12 >= self.next_slave_send {
                let p = self.slave.packet();
                self.to_master.send(t, p, &mut self.rng);
                self.next_slave_send =
                    t + self.rng.range(self.net.separation.0, self.net.separation.1);
            }
        }
        slave_tick
    }

    /// Advance the plants by one master period under human force `f`.
    pub fn plants(&mut self, f: &Vector2<f64>) {
        let dq = self.stick.advance(MASTER_DT, &(self.force + f));
        for i in 0..2 {
            self.human_work[i] += f[i] * dq[i];
        }
        if self.tick.is_multiple_of(2) {
            let dphi = self.wmr.advance(SLAVE_DT, &self.slave_cmd);
            if self.mode.is_dynamic() {
                self.env_work_omega += self.delta[1] * dphi;
            }
        }
        self.tick += 1;
        self.t = self.tick as f64 * MASTER_DT;
    }

    /// Master storage per axis: `½hq̇ᵢ² + springs` [J].
    pub fn master_storage(&self) -> [f64; 2] {
        let s = self.master.spring_energy(&self.stick.q);
        [
            0.5 * self.stick.h * self.stick.v[0] * self.stick.v[0] + s[0],
            0.5 * self.stick.h * self.stick.v[1] * self.stick.v[1] + s[1],
        ]
    }

    /// Slave heading storage `V_ω` (with `½Iω²` in mode 1).
    pub fn slave_storage(&self) -> f64 {
        let spring = self.slave.heading_storage(self.wmr.phi);
        if self.mode.is_dynamic() {
            spring + self.wmr.kinetic_omega()
        } else {
            spring
        }
    }
}
