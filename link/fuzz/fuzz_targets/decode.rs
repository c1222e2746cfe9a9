//! Decode arbitrary bytes: never panic; whatever is accepted must encode
//! back to exactly the same bytes.
#![no_main]

use libfuzzer_sys::fuzz_target;
use teleop_link::{Packet, encode};

fuzz_target!(|data: &[u8]| {
    if let Ok(p) = Packet::decode(data) {
        let again = encode(&p).expect("a decoded packet must encode");
        assert_eq!(&again[..], data, "decode/encode is not the identity");
        assert_eq!(Packet::decode(&again), Ok(p));
    }
});
