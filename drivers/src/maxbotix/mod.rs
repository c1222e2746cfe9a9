//! MaxBotix serial rangefinders (feature `maxbotix`).
//!
//! Protocol (MaxBotix datasheets, LV-MaxSonar-EZ, HRLV-MaxSonar-EZ,
//! XL-MaxSonar-EZ): 9600 baud, 8N1, RS232-level or TTL (a TTL sensor
//! needs an inverter or an adapter that accepts its polarity). Each
//! reading is ASCII `R`, then a fixed number of decimal digits, then
//! carriage return (0x0D): `R` + 3 digits in inches (LV: 6-254, 254 =
//! nothing in range), `R` + 3 digits in centimetres (XL: 20-765), `R` + 4
//! digits in millimetres (HRLV: 300-5000, 5000 = nothing in range).
//!
//! The parser resynchronises on the next `R` after any unexpected byte,
//! never panics and never allocates.
//!
//! - [`codec`]: the models and the byte-at-a-time [`codec::Parser`]. Pure,
//!   tested on its own.
//! - [`Maxbotix`]: the driver behind [`RangeFinder`](crate::RangeFinder),
//!   and its [`MaxbotixError`].

pub mod codec;
mod driver;

pub use driver::{Maxbotix, MaxbotixError};
