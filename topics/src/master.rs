//! `master/state`: what the haptic master loop did at its tick.

use iceoryx2::prelude::*;

use crate::header::{Header, stamped};

/// The master's state after its tick (4.36)-(4.38), for the recorder and
/// the report.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("teleop::MasterState")]
pub struct MasterState {
    /// Sequence and time.
    pub header: Header,
    /// Device position `q` the law used \[m\].
    pub q: [f64; 3],
    /// Force `τ` commanded (after saturation) \[N\].
    pub tau: [f64; 3],
    /// Modulated set-position `ȳ(k)` \[m\].
    pub ybar: [f64; 3],
    /// PSPM reservoir `E(k)` \[J\].
    pub energy: f64,
    /// `½‖q‖²_K₁ + ½‖q − ȳ‖²_K` \[J\].
    pub spring_energy: f64,
    /// PSPM's net dissipation recorded since its last accepted reception,
    /// not yet credited to `E` (the damping's work less the sampled
    /// springs' leak, `Σ v_jᵀBΔq_j − ½Δq_jᵀ(K+K₁)Δq_j`, errata item 8) \[J\]:
    /// the pending term of the storage (4.39). Zero without PSPM.
    pub pending_dissipation: f64,
    /// PSPM's deficit so far: energy no reservoir covered (Algorithm 1
    /// requires 0) \[J\].
    pub deficit: f64,
    /// Feedback packets accepted / modulated by PSPM / rejected.
    pub accepted: u64,
    /// Receptions PSPM had to modulate.
    pub modulated: u64,
    /// Packets refused (stale, duplicate, non-finite).
    pub rejected: u64,
    /// Device readings refused (the loop went to zero force).
    pub bad_readings: u64,
    /// Timestamp of the device reading the law used \[ns\] (pairs this
    /// state with the `haptic/state` sample for the storage check).
    pub reading_t_ns: u64,
    /// Link watchdog state code (0 engaged, 1 holding, 2 landing, 3 awaiting re-engage).
    pub link_state: u32,
    /// Reserved, zero.
    pub reserved: u32,
}

stamped!(MasterState);
