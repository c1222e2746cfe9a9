//! The committed seed corpus of both fuzz targets decodes and re-encodes
//! (wire format v2: `link/examples/fuzz_seeds.rs` writes it).

use teleop_link::{Packet, WIRE_LEN, encode};

#[test]
fn committed_seeds_are_valid_packets() {
    for target in ["decode", "decode_crc_fixed"] {
        seeds_of(target);
    }
}

fn seeds_of(target: &str) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz/corpus")
        .join(target);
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
