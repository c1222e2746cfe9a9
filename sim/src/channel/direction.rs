//! The random stream each direction of a teleoperation link draws from.

use teleop_link::wire::Direction;

use crate::rng::Rng;

/// The random stream of a direction of the master-slave link
/// ([`Direction`], the wire's own).
///
/// Each direction's channel draws its delays, losses and duplicates from
/// its own random stream, forked from the run's seed by the direction's
/// config path ([`key`](Self::key)). The lockstep simulator and the
/// real-time link emulator both fork it here, so for one seed they give
/// every packet the same fate.
pub trait LinkStream {
    /// The direction's config path, e.g. `link.master_to_slave`.
    fn key(self) -> &'static str;

    /// The direction's random stream for a run seeded with `seed`.
    fn rng(self, seed: u64) -> Rng;
}

impl LinkStream for Direction {
    fn key(self) -> &'static str {
        match self {
            Direction::Up => "link.master_to_slave",
            Direction::Down => "link.slave_to_master",
        }
    }

    fn rng(self, seed: u64) -> Rng {
        Rng::fork(seed, self.key())
    }
}
