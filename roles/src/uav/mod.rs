//! The UAV teleoperation's roles of ch. 4 (§5.2): the haptic master
//! (1 kHz, (4.34)-(4.40)), the slave's virtual environment (100 Hz,
//! (4.25)-(4.35)) and its flight stack (50 Hz, (4.15)-(4.17)); [`record`]
//! gives their inputs and outputs a byte form and makes them
//! [`Core`](crate::Core)s.

pub mod flight;
pub mod master;
pub mod record;
pub mod virtual_environment;

pub use flight::{Flight, FlightInputs, FlightOutputs};
pub use master::{Master, MasterInputs, MasterOutputs};
pub use virtual_environment::{VeInputs, VeOutputs, VeSettings, VirtualEnvironment};
