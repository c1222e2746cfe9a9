//! The work a haptic device's actuator did, booked by its driver from the
//! forces it wrote and the tip positions it read between them
//! ([`HapticReading::actuator_work`](crate::traits::HapticReading::actuator_work)):
//! between two of the driver's events the amplifier holds the force last
//! written, so its work there is that force times the displacement. The
//! master books each period from it (errata item 9), whatever the timing
//! of its writes.

use nalgebra::Vector3;

/// `∫τᵀdq` of the held force over the positions the driver saw.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ActuatorWork {
    total: f64,
    held: Vector3<f64>,
    at: Option<Vector3<f64>>,
    known: bool,
}

impl ActuatorWork {
    /// The tip is at `q` (a read): the held force's work up to here is
    /// booked. The total \[J\], or `None` while the force is not known (no
    /// write yet, or the last one failed: the amplifier may or may not
    /// have taken it).
    pub fn at(&mut self, q: &Vector3<f64>) -> Option<f64> {
        if let Some(a) = self.at {
            self.total += self.held.dot(&(q - a));
        }
        self.at = Some(*q);
        self.known.then_some(self.total)
    }

    /// From the tip at `q` on, the amplifier holds `force` (a write the
    /// device took).
    pub fn holds(&mut self, q: &Vector3<f64>, force: &Vector3<f64>) {
        self.at(q);
        self.held = *force;
        self.known = true;
    }

    /// A write the device may not have taken: the force is unknown until
    /// the next one.
    pub fn unknown(&mut self) {
        self.known = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn books_the_held_force_between_events_and_nothing_while_unknown() {
        let mut w = ActuatorWork::default();
        let (q0, q1, q2) = (
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(0.001, 0.0, 0.0),
            Vector3::new(0.001, 0.002, 0.0),
        );
        assert_eq!(w.at(&q0), None, "no force written yet");
        let f = Vector3::new(2.0, -1.0, 0.0);
        w.holds(&q0, &f);
        assert_eq!(w.at(&q1), Some(0.002));
        // A later write at q1 (after the read): the old force up to it.
        let g = Vector3::new(0.0, 3.0, 0.0);
        w.holds(&q1, &g);
        assert_eq!(w.at(&q2), Some(0.002 + 0.006));
        w.unknown();
        assert_eq!(w.at(&q0), None);
    }
}
