//! Writes the seed corpus of the `decode` fuzz target: a few valid packets
//! of wire format v2.
//!
//! `cargo run -p teleop-link --example fuzz_seeds -- link/fuzz/corpus/decode`

use std::path::PathBuf;

use teleop_link::{Direction, Echo, Packet, SampleKind, encode, flags};

/// The seed packets, one per sample kind, both directions, both flags, with
/// and without an echo.
fn seeds() -> [(&'static str, Packet); 3] {
    [
        (
            "seed-up-position.bin",
            Packet {
                direction: Direction::Up,
                kind: SampleKind::Position,
                session: 0x0123_4567_89ab_cdef,
                seq: 1,
                t_ns: 1_000_000_000,
                origin_t_ns: 999_000_000,
                sample: [0.1, -0.2, 1.5],
                energy: 0.0,
                echo: Echo::NONE,
                flags: 0,
            },
        ),
        (
            "seed-down-feedback.bin",
            Packet {
                direction: Direction::Down,
                kind: SampleKind::Feedback,
                session: 0xfedc_ba98_7654_3210,
                seq: 123_456,
                t_ns: 1_765_000_000_123_456_789,
                origin_t_ns: 1_765_000_000_000_000_000,
                sample: [-0.0, f64::MIN_POSITIVE / 2.0, 2.0],
                energy: 0.0125,
                echo: Echo {
                    session: 0x0123_4567_89ab_cdef,
                    seq: 24_690,
                    t_ns: 1_764_999_999_800_000_000,
                    age_ns: 3_500_000,
                },
                flags: flags::ESTOP,
            },
        ),
        (
            "seed-up-wmr.bin",
            Packet {
                direction: Direction::Up,
                kind: SampleKind::WmrSetPoint,
                session: u64::MAX,
                seq: u64::MAX,
                t_ns: u64::MAX,
                origin_t_ns: 0,
                sample: [f64::MAX, f64::MIN, 0.5],
                energy: 1e3,
                echo: Echo {
                    session: 1,
                    seq: u64::MAX,
                    t_ns: u64::MAX,
                    age_ns: u64::MAX,
                },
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
