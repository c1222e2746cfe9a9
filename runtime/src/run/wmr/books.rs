//! The WMR run's energy books, kept by the recorder from three processes'
//! samples: each `wmr/master` book paired with the `wmr/truth` step its
//! law read (the device's state and the human's work up to that instant,
//! as the simulator books them before the plants move) and, for the
//! heading modes' two-port bound, the newest `wmr/slave` book at or
//! before it. The margins are the simulator's
//! (`teleop_sim::scenario::wmr::teleop`): (3.12), (3.19), (3.39) per
//! master axis, (3.14) or (3.40)+(3.42) for the shuffled heading energy.

use teleop_control::wmr::WmrMode;
use teleop_sim::scenario::wmr::teleop::{Config, Margins};
use teleop_topics::{WmrMasterBooks, WmrSlaveBooks, WmrTruth};

/// The books' starting point: the first paired sample (the device at
/// rest at its centre, the reservoirs full), so a recorder counts from
/// what it saw first.
#[derive(Debug, Clone, Copy)]
struct Origin {
    work: [f64; 2],
    v: [f64; 2],
    e: [f64; 2],
    energy_in: [f64; 2],
    energy_out: [f64; 2],
    slave: Option<SlaveOrigin>,
}

#[derive(Debug, Clone, Copy)]
struct SlaveOrigin {
    storage: f64,
    energy: f64,
    env_work: f64,
}

/// The running books.
#[derive(Debug, Clone)]
pub struct WmrBooks {
    mode: WmrMode,
    master_pspm: bool,
    slave_pspm: bool,
    /// `ρρ_s`: slave joules per master joule of the two-port (3.14).
    w: f64,
    origin: Option<Origin>,
    /// The worst margins so far.
    pub worst: Margins,
    /// The latest `(port1, port2, storage)` margins (the trace's columns).
    pub now: [f64; 3],
    /// Master books paired with their device step.
    pub paired: u64,
    /// Master books whose device step the recorder no longer held.
    pub unpaired: u64,
}

impl WmrBooks {
    /// Empty books of the run `cfg`.
    pub fn new(cfg: &Config) -> Self {
        Self {
            mode: cfg.mode,
            master_pspm: cfg.master.use_pspm,
            slave_pspm: cfg.slave.use_pspm,
            w: cfg.scaling.two_port_weight(),
            origin: None,
            worst: Margins::NONE,
            now: [f64::NAN; 3],
            paired: 0,
            unpaired: 0,
        }
    }

    /// Book the master's state `m` with the device step `d` it read and
    /// the slave's newest book `s` (heading modes).
    pub fn book(&mut self, m: &WmrMasterBooks, d: &WmrTruth, s: Option<&WmrSlaveBooks>) {
        let v = [d.kinetic[0] + m.spring[0], d.kinetic[1] + m.spring[1]];
        let shuffles = self.mode.shuffles_energy();
        if shuffles && s.is_none() {
            return;
        }
        let o = *self.origin.get_or_insert(Origin {
            work: d.work,
            v,
            e: m.energy,
            energy_in: m.energy_in,
            energy_out: m.energy_out,
            slave: s.map(|s| SlaveOrigin {
                storage: s.storage,
                energy: s.energy,
                env_work: s.env_work,
            }),
        });
        self.paired += 1;
        let work = [d.work[0] - o.work[0], d.work[1] - o.work[1]];
        // No term for PSPM's deficit: uncovered energy shows as a negative
        // margin (and in `pspm_deficit_J`), as in the simulator.
        let (pend, out, inn) = if self.master_pspm {
            (
                [m.pending[0].min(0.0), m.pending[1].min(0.0)],
                [
                    m.energy_out[0] - o.energy_out[0],
                    m.energy_out[1] - o.energy_out[1],
                ],
                [
                    m.energy_in[0] - o.energy_in[0],
                    m.energy_in[1] - o.energy_in[1],
                ],
            )
        } else {
            ([0.0; 2], [0.0; 2], [0.0; 2])
        };
        let side = |i: usize| v[i] - o.v[i] + m.energy[i] - o.e[i] + out[i] - inn[i];
        let port1 = work[0] + o.v[0] + o.e[0] - pend[0];
        let s1 = work[0] - side(0) - pend[0];
        let (s2, port2) = match (shuffles, s, o.slave) {
            (true, Some(s), Some(so)) => {
                let w = self.w;
                let ps = if self.slave_pspm {
                    s.pending.min(0.0)
                } else {
                    0.0
                };
                let d2 = w * (o.v[1] + o.e[1]) + so.storage + so.energy;
                let lhs = w * work[1] + (s.env_work - so.env_work);
                let rhs = w * (v[1] - o.v[1] + m.energy[1] - o.e[1])
                    + (s.storage - so.storage)
                    + (s.energy - so.energy);
                (
                    (lhs - rhs) / w - pend[1] - ps / w,
                    (lhs + d2) / w - pend[1] - ps / w,
                )
            }
            _ => (
                work[1] - side(1) - pend[1],
                work[1] + o.v[1] + o.e[1] - pend[1],
            ),
        };
        self.now = [port1, port2, s1.min(s2)];
        let wst = &mut self.worst;
        wst.port1 = wst.port1.min(port1);
        wst.port2 = wst.port2.min(port2);
        wst.storage1 = wst.storage1.min(s1);
        wst.storage2 = wst.storage2.min(s2);
    }
}
