//! The haptic master's energy balance of Th. 4.2, from one sample of its
//! books per master tick: the storage inequality (4.39) over every
//! interval of a run, and the port bound of Th. 4.2 i) with the energy the
//! reservoir has really released. The lockstep simulator and the
//! real-time recorder feed it the same figures, so both report the same
//! checks.

/// One master tick's energy figures \[J\], all at the device reading the
/// tick's law used.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BooksSample {
    /// `∫fᵀq̇` since the start.
    pub port: f64,
    /// The device's kinetic plus end-stop energy.
    pub device: f64,
    /// The law's springs, `½‖q‖²_K₁ + ½‖q − ȳ(k)‖²_K`.
    pub spring: f64,
    /// PSPM's reservoir `E(k)`.
    pub energy: f64,
    /// PSPM's pending dissipation `P`: recorded since its last accepted
    /// reception, credited to `E` at the next one
    /// ([`HapticMaster::pending_dissipation`](teleop_control::master::HapticMaster::pending_dissipation)).
    pub pending: f64,
}

/// The running balance: `m(t) = ∫₀ᵗfᵀq̇ − (S(t) − S(0))` with the books'
/// storage `S = V_m + E + P` (`V_m` the device's and the springs' energy).
/// For the sampled loop with PSPM, `P` makes the books exact (errata item
/// 8): `m` changes only by what leaves them, all of it non-negative (the
/// device's own damping, the part of `D` the safety factor withholds, the
/// excess above `Ē` discarded), less PSPM's deficit. So `m` never falls,
/// over any interval: (4.39) holds on every `[t₁, t₂]`, not only from the
/// start, where dissipation early in a run would hide a later leak.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Balance {
    initial: f64,
    port0: f64,
    segments: u64,
    peak: f64,
    worst_interval: f64,
    min_margin: f64,
    min_port: f64,
    margin: f64,
    samples: u64,
}

impl Default for Balance {
    fn default() -> Self {
        Self::new(0.0)
    }
}

impl Balance {
    /// A balance whose books start at `initial` = `V_m(0) + E(0)` (and
    /// `P = 0`, `∫fᵀq̇ = 0`: `m(0) = 0`).
    pub fn new(initial: f64) -> Self {
        Self {
            initial,
            port0: 0.0,
            segments: 1,
            peak: 0.0,
            worst_interval: 0.0,
            min_margin: f64::INFINITY,
            min_port: f64::INFINITY,
            margin: 0.0,
            samples: 0,
        }
    }

    /// The books start again at `s` (a new master process with its own
    /// reservoir, or a new device with its own port integral): `m` is 0
    /// there, and from then on (4.39) and Th. 4.2 i) are checked from `s`
    /// as from a start. The worst values so far are kept; an interval
    /// that spans the restart is not checked (the two books share
    /// nothing). Returns `m = 0`.
    pub fn restart(&mut self, s: &BooksSample) -> f64 {
        self.initial = Self::books(s);
        self.port0 = s.port;
        self.peak = 0.0;
        if self.samples > 0 {
            self.segments += 1;
        }
        self.sample(s)
    }

    /// How many books the run had: 1, plus one per [`restart`](Self::restart)
    /// after the first sample (a restart at the first sample begins the
    /// books there).
    pub fn segments(&self) -> u64 {
        self.segments
    }

    fn books(s: &BooksSample) -> f64 {
        s.device + s.spring + s.energy + s.pending
    }

    /// Add one tick's figures; returns `m(t)`.
    pub fn sample(&mut self, s: &BooksSample) -> f64 {
        let books = Self::books(s);
        let port = s.port - self.port0;
        self.margin = port - (books - self.initial);
        self.peak = self.peak.max(self.margin);
        self.worst_interval = self.worst_interval.min(self.margin - self.peak);
        self.min_margin = self.min_margin.min(self.margin);
        // Th. 4.2 i) with V_m(t) ≥ 0 dropped from (4.39):
        // ∫fᵀq̇ ≥ −(V_m(0) + E(0) − E(t) − P(t)).
        self.min_port = self
            .min_port
            .min(port + self.initial - s.energy - s.pending);
        self.samples += 1;
        self.margin
    }

    /// The latest `m(t)` \[J\].
    pub fn margin(&self) -> f64 {
        self.margin
    }

    /// `min over t₁ ≤ t₂ of m(t₂) − m(t₁)` (≤ 0): the largest shortfall of
    /// (4.39) over any interval \[J\]; NaN before any sample.
    pub fn worst_interval(&self) -> f64 {
        self.or_nan(self.worst_interval)
    }

    /// `min over t of m(t)`: (4.39) from the start only \[J\]; NaN before
    /// any sample.
    pub fn min_from_start(&self) -> f64 {
        self.or_nan(self.min_margin)
    }

    /// `min over t of ∫₀ᵗfᵀq̇ + V_m(0) + E(0) − E(t) − P(t)` \[J\]: Th. 4.2
    /// i) with the energy the reservoir has released instead of all of
    /// `E(0)`; NaN before any sample.
    pub fn port_margin(&self) -> f64 {
        self.or_nan(self.min_port)
    }

    fn or_nan(&self, v: f64) -> f64 {
        if self.samples == 0 { f64::NAN } else { v }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(port: f64, spring: f64, energy: f64, pending: f64) -> BooksSample {
        BooksSample {
            port,
            spring,
            energy,
            pending,
            ..Default::default()
        }
    }

    #[test]
    fn a_late_leak_shows_though_early_dissipation_hides_it_from_the_start() {
        let mut b = Balance::new(0.05);
        assert!(b.worst_interval().is_nan());
        // The operator works 10 mJ, all dissipated (the excess discarded).
        assert_eq!(b.sample(&at(0.0, 0.0, 0.05, 0.0)), 0.0);
        b.sample(&at(0.010, 0.0, 0.05, 0.0));
        // Then the books gain 4 mJ the operator never paid: a leak.
        b.sample(&at(0.010, 0.004, 0.05, 0.0));
        assert!(
            (b.min_from_start() - 0.0).abs() < 1e-15,
            "hidden from the start"
        );
        assert!(
            (b.worst_interval() + 0.004).abs() < 1e-15,
            "seen on its interval"
        );
    }

    /// A new master's books (a full reservoir again) after a leak-free
    /// first one: without the restart the jump in `E` is a 40 mJ
    /// shortfall; with it both books are checked from their own start,
    /// and a leak in the second still shows.
    #[test]
    fn a_restart_checks_each_books_from_its_own_start() {
        for restarted in [false, true] {
            let mut b = Balance::new(0.05);
            b.sample(&at(0.0, 0.0, 0.05, 0.0));
            b.sample(&at(0.040, 0.0, 0.01, 0.0));
            let fresh = at(0.042, 0.0, 0.05, 0.0);
            if restarted {
                assert_eq!(b.restart(&fresh), 0.0);
                assert_eq!(b.segments(), 2);
            } else {
                b.sample(&fresh);
            }
            let shortfall = b.worst_interval();
            if restarted {
                assert!(shortfall.abs() < 1e-15, "{shortfall}");
                assert!((b.port_margin() - 0.0).abs() < 1e-15);
                // A 4 mJ leak in the new books.
                b.sample(&at(0.042, 0.004, 0.05, 0.0));
                assert!((b.worst_interval() + 0.004).abs() < 1e-15);
            } else {
                assert!((shortfall + 0.038).abs() < 1e-15, "{shortfall}");
            }
        }
    }

    #[test]
    fn the_pending_term_keeps_exact_books_level() {
        let mut b = Balance::new(0.05);
        // The human pushes 1 mJ into the springs, the damper's 0.2 mJ is
        // pending; then the reception credits 0.18 mJ (safety 0.9).
        b.sample(&at(0.0012, 0.001, 0.05, 0.0002));
        b.sample(&at(0.0012, 0.001, 0.05018, 0.0));
        assert!(b.worst_interval().abs() < 1e-15);
        assert!((b.margin() - 0.00002).abs() < 1e-15, "the withheld 10 %");
        // The port bound: the operator got back nothing the reservoir
        // did not release.
        assert!((b.port_margin() - 0.0010).abs() < 1e-15);
    }
}
