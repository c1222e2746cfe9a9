//! The committed seed corpus of the fuzz target decodes and re-encodes.

use teleop_link::{Packet, WIRE_LEN, encode};

#[test]
fn committed_seeds_are_valid_packets() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/decode");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).expect("seed dir exists") {
        let path = entry.expect("dir entry").path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if !name.starts_with("seed-") {
            continue; // entries the fuzzer added locally (git-ignored)
        }
        let bytes = std::fs::read(&path).expect("readable");
        assert_eq!(bytes.len(), WIRE_LEN, "{name}");
        let p = Packet::decode(&bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(&encode(&p).expect("valid")[..], &bytes[..], "{name}");
        seen += 1;
    }
    assert!(seen >= 2, "only {seen} seeds in {}", dir.display());
}
