//! Master-side haptic control: the 3-DOF law (4.34)-(4.38) of §4.3.2 and
//! the pieces every PSPM-coupled master device shares (force saturation
//! with exact energy accounting, reservoir sizing, the sampled-data damping
//! condition). The 2-DOF tele-driving master of ch. 3 is
//! [`wmr::WmrMaster`](crate::wmr::WmrMaster) and builds on these.
//!
//! - [`HapticMaster`]: `τ = −B q̇ − K₁ q − K (q − ȳ(k))`, one `Pspm<3>`
//!   with its excess discarded, `y(k)` the received feedback (4.35).
//!   **Erratum** (`docs/errata.md`, item 4): (4.36) prints `−K₁q̇`; the centring term is
//!   `−K₁q`, as the storage of (4.39) and the steady state (4.40) require.
//! - [`predicted_free_flight_force`], [`predicted_contact_force`]: Th. 4.2
//!   ii a)/b) for the simulator's tests.
//! - [`saturate_norm`], [`accounting_velocity`]: a device force limit and
//!   why passivity survives it (see [`saturation`]).
//!
//! Further misprints in §4.3.2 (none changes the law; the code follows the
//! corrected forms): (4.39) integrates `fᵀẋ` where `fᵀq̇` is meant; `V_m`
//! lacks the `½` on `‖q‖²_{K₁}` and writes `q(t_k)` where `q(t)` is meant;
//! in the proof of Th. 4.2 ii b) "`p → 0`" is `ṗ → 0` and
//! "`0 = q − ∂φ_o/∂pᵀ`" is `0 = ηq − ∂φ_o/∂pᵀ` (from (4.25)), which is
//! what makes the `1/η` of the result appear.
//!
//! Units: `q` in m, forces in N, energies in J (master side).

mod haptic;
mod params;
mod reservoir;
mod sampled;
pub mod saturation;
mod steady_state;

pub use haptic::{HapticMaster, HapticOutput, HapticStats, haptic_law};
pub use params::HapticParams;
pub use reservoir::ReservoirParams;
pub use sampled::{DAMPING_MARGIN, check_sampled_damping};
pub use saturation::{accounting_velocity, saturate_norm};
pub use steady_state::{predicted_contact_force, predicted_free_flight_force};
