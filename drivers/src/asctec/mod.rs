//! AscTec Hummingbird low-level processor serial protocol (feature `asctec`).
//!
//! Sources (public AscTec SDK material and open drivers built on it:
//! the UPenn/Penn `asctec_ll` packet parser, CCNY `asctec_autopilot`,
//! and ground-station code for the same firmware); the SDK manual itself
//! was not available here.
//!
//! - Vehicle → host frames: `>*>`, payload length (u16 LE), packet
//!   descriptor (u8), payload, CRC16 of the payload (u16 LE), `<#<`. The
//!   CRC is the CCITT update used by avr-libc's `_crc_ccitt_update`
//!   (reflected polynomial 0x8408) started at 0xFF. Payload at most 239
//!   bytes (250 with the 11 framing bytes).
//! - Polling: the host sends `>*>p` and a u16 LE bit mask of the packets
//!   wanted; bit 0x0001 asks for `LL_STATUS`, answered with descriptor
//!   0x02 and 16 bytes: battery voltages 1 and 2 (i16, mV), status (i16),
//!   cpu load (i16, cycles/s), compass enabled, checksum error, flying,
//!   motors on (i8 each), flight mode (i16; 0x80 emergency, 0x20 serial
//!   commands enabled by the RC switch, 0x40 serial commands active),
//!   up time (i16).
//! - Commands: `>*>di` and `CTRL_INPUT`: pitch, roll, yaw, thrust, ctrl,
//!   chksum (i16 LE each); pitch/roll/yaw in ±2047, thrust in 0..4095,
//!   ctrl a bit mask of the axes the serial link controls (0x01 pitch,
//!   0x02 roll, 0x04 yaw, 0x08 thrust, 0x10 height, 0x20 GPS), chksum =
//!   pitch + roll + yaw + thrust + ctrl + 0xAAAA (wrapping 16-bit).
//!
//! Not confirmed on a vehicle: the scaling from rad/s and N to stick
//! units (linear here, [`Scaling`]; the stock firmware treats pitch/roll
//! as attitude commands and yaw as a rate, so a lab must set the scaling
//! for its firmware), the exact meaning of `status`, and the motor
//! start/stop stick sequence (not sent: the e-stop commands zero thrust).
//!
//! # Silence
//!
//! What the driver sends, and when: `read` polls `LL_STATUS` (`>*>p`) at
//! most every `poll_period`; `write` sends one `CTRL_INPUT` per call and
//! only while active; nothing else sends anything (no thread, no timer).
//! A caller that stops calling `write` therefore stops the commands on the
//! wire at once; the last command is never repeated for it.
//!
//! What the vehicle does then, from the public sources (the stock
//! firmware that answers `>*>di` is closed; its own serial timeout could
//! not be read):
//! - the HL SDKs that replace it drop serial control when commands stop:
//!   AscTec's own SDK 3 after 200 cycles of its 1 kHz loop (0.2 s,
//!   `asctec-research/asctec_autopilot_sdk` `src/ext_com.c`
//!   `ExtComSpinOnce`, then `SDK_CMD_MODE_OFF`), the ETH framework after
//!   three 100 ms windows without a command (`ethz-asl/asctec_mav_framework`
//!   `asctec_hl_firmware/sdk.c`, `CMD_MAX_PERIOD`). The axes then follow
//!   the R/C transmitter again (a `ctrl` bit cleared gives that axis back
//!   to the sticks: CCNY `asctec_autopilot` `telemetry.h`), and the flight
//!   mode's 0x40 bit ("active when control commands are sent to the LL",
//!   SDK 3 `src/sdkio.c`) clears;
//! - the LL's emergency mode (0x80) is the procedure for a lost R/C link
//!   (SDK 3 `src/sdkio.h`: direct landing 0x01, wait and land 0x02, come
//!   home 0x04, come home high 0x08, set with `SDKSetEmergencyMode`). With
//!   no transmitter the vehicle is in it.
//!
//! So a vehicle flown through this driver needs a safety pilot's
//! transmitter on, its serial switch on (0x20), and its emergency mode set
//! to *direct landing* for the case where the transmitter is lost too.
//!
//! The driver's side: once it has seen 0x40 set while active, a status
//! with 0x40 cleared or 0x80 set means the vehicle took control back;
//! the driver latches that ([`AsctecError::ControlLost`], [`Asctec::control_lost`])
//! and refuses every `write` (nothing sent) until `deactivate` and a
//! deliberate `activate`. `deactivate`, `finalize` and dropping an active
//! driver send one `CTRL_INPUT` with `ctrl = 0` (every axis back to the
//! sticks at once instead of after the vehicle's timeout) and nothing
//! more; only the e-stop sends zero thrust under serial control.

//!
//! - [`codec`]: the frames, their CRC, `LL_STATUS`, `CTRL_INPUT` and the
//!   resynchronising [`codec::Framer`]. Pure, tested on its own.
//! - [`Asctec`]: the driver behind [`Uav`](crate::Uav), and its
//!   [`Scaling`] and [`AsctecError`].

pub mod codec;
mod driver;

#[cfg(test)]
mod fake;

pub use driver::{Asctec, AsctecError, Scaling};
