//! Writes the seed corpus of the `decode` fuzz target: a few valid packets.
//!
//! `cargo run -p teleop-link --example fuzz_seeds -- link/fuzz/corpus/decode`

use std::path::PathBuf;

use teleop_link::{Direction, Packet, SampleKind, encode, flags};

/// The seed packets, one per sample kind, both directions, both flags.
fn seeds() -> [(&'static str, Packet); 3] {
    [
        (
            "seed-up-position.bin",
            Packet {
                direction: Direction::Up,
                kind: SampleKind::Position,
                seq: 1,
                t_ns: 1_000_000_000,
                origin_t_ns: 999_000_000,
                sample: [0.1, -0.2, 1.5],
                energy: 0.0,
                flags: 0,
            },
        ),
        (
            "seed-down-feedback.bin",
            Packet {
                direction: Direction::Down,
                kind: SampleKind::Feedback,
                seq: 123_456,
                t_ns: 1_765_000_000_123_456_789,
                origin_t_ns: 1_765_000_000_000_000_000,
                sample: [-0.0, f64::MIN_POSITIVE / 2.0, 2.0],
                energy: 0.0125,
                flags: flags::ESTOP,
            },
        ),
        (
            "seed-up-wmr.bin",
            Packet {
                direction: Direction::Up,
                kind: SampleKind::WmrSetPoint,
                seq: u64::MAX,
                t_ns: u64::MAX,
                origin_t_ns: 0,
                sample: [f64::MAX, f64::MIN, 0.5],
                energy: 1e3,
                flags: flags::KNOWN,
            },
        ),
    ]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir: PathBuf = std::env::args_os()
        .nth(1)
        .ok_or("usage: fuzz_seeds <output dir>")?
        .into();
    std::fs::create_dir_all(&dir)?;
    for (name, p) in seeds() {
        let path = dir.join(name);
        std::fs::write(&path, encode(&p)?)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
