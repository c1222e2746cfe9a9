//! The WMR loops' end of the link: the decoded wire packets (sample kind
//! 3) as the cores' [`Incoming`] packets, and the cores' packets as the
//! topic samples the relay puts on the wire. One place for the mapping of
//! `teleop_control::wmr::{MasterToSlave, SlaveToMaster}` onto wire v2.

use teleop_control::wmr::{MasterToSlave, PacketFlags, SlaveToMaster};
use teleop_roles::Received as Arrived;
use teleop_roles::wmr::{Incoming, MAX_PACKETS};

use crate::link::packets::wmr_law_flags;
use crate::link::{LinkReceiver, Received};

/// A WMR packet type of the cores, built from a decoded wire packet.
pub trait FromWire: Copy + Default {
    /// The packet with sequence number `seq`, samples, energy and law
    /// flags.
    fn from_wire(seq: u64, sample: [f64; 2], energy: f64, flags: PacketFlags) -> Self;
}

impl FromWire for MasterToSlave {
    fn from_wire(seq: u64, q: [f64; 2], energy: f64, flags: PacketFlags) -> Self {
        Self {
            seq,
            q,
            energy,
            flags,
        }
    }
}

impl FromWire for SlaveToMaster {
    fn from_wire(seq: u64, signal: [f64; 2], energy: f64, flags: PacketFlags) -> Self {
        Self {
            seq,
            signal,
            energy,
            flags,
        }
    }
}

/// Take up to [`MAX_PACKETS`] decoded packets from `rx` into `into`
/// (cleared first), keeping each wire packet in `wire` at the same index
/// for the echo; a packet whose third sample is no `PacketFlags` is
/// counted in `malformed` and skipped. More than the slots wait a tick.
pub fn take<P: FromWire>(
    rx: &mut LinkReceiver,
    into: &mut Arrived<Incoming<P>, MAX_PACKETS>,
    wire: &mut [Option<Received>; MAX_PACKETS],
    malformed: &mut u64,
) {
    into.clear();
    while into.len() < MAX_PACKETS {
        let Some(r) = rx.receive() else { break };
        let p = &r.packet;
        let Some(flags) = wmr_law_flags(p.sample[2]) else {
            *malformed += 1;
            continue;
        };
        wire[into.len()] = Some(r);
        into.push(Incoming {
            session: p.session,
            packet: P::from_wire(
                p.seq,
                [p.sample[0], p.sample[1]],
                p.energy,
                PacketFlags(flags),
            ),
        });
    }
}
