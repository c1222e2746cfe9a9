//! Like `decode`, but a 112-byte input gets its CRC-32 rewritten first, so
//! the field checks behind the checksum (direction, kind, reserved byte,
//! session, floats, echo, flags) are reached by every mutation, not only by
//! the seeds.
#![no_main]

use libfuzzer_sys::fuzz_target;
use teleop_link::wire::CRC_COVERS;
use teleop_link::wire::crc::crc32;
use teleop_link::{Packet, WIRE_LEN, encode};

fuzz_target!(|data: &[u8]| {
    let mut buf = [0u8; WIRE_LEN];
    let bytes: &[u8] = if data.len() == WIRE_LEN {
        buf.copy_from_slice(data);
        let crc = crc32(&buf[..CRC_COVERS]);
        buf[CRC_COVERS..].copy_from_slice(&crc.to_le_bytes());
        &buf
    } else {
        data
    };
    if let Ok(p) = Packet::decode(bytes) {
        let again = encode(&p).expect("a decoded packet must encode");
        assert_eq!(&again[..], bytes, "decode/encode is not the identity");
    }
});
