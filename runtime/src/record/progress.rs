//! The progress of a `teleop run` on stderr, from the thread that waits
//! for the run's end (never a loop thread): on a terminal a bar with the
//! elapsed and total time and the messages recorded, shown after the
//! first second; otherwise one plain line every 10 s.

use std::io::IsTerminal as _;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Seconds between two plain progress lines.
const LINE_PERIOD_S: f64 = 10.0;

/// A run's progress display.
#[derive(Debug)]
pub struct RunProgress {
    duration: f64,
    recorded: Option<Arc<AtomicU64>>,
    bar: Option<ProgressBar>,
    next_line: f64,
}

impl RunProgress {
    /// The progress of a run of `duration` seconds; `recorded` counts the
    /// messages written to its MCAP file, if it records one.
    pub fn new(duration: f64, recorded: Option<Arc<AtomicU64>>) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = ProgressBar::with_draw_target(
                Some((duration * 1e3).max(1.0) as u64),
                ProgressDrawTarget::hidden(),
            );
            if let Ok(style) = ProgressStyle::with_template("teleop run [{bar:40}] {msg}") {
                b.set_style(style.progress_chars("=> "));
            }
            b
        });
        Self {
            duration,
            recorded,
            bar,
            next_line: LINE_PERIOD_S,
        }
    }

    fn text(&self, elapsed: f64) -> String {
        let mut t = format!("{:.1} / {:.1} s", elapsed.min(self.duration), self.duration);
        if let Some(n) = &self.recorded {
            t.push_str(&format!(
                ", {} messages recorded",
                n.load(Ordering::Relaxed)
            ));
        }
        t
    }

    /// `elapsed` seconds of the run have passed.
    pub fn tick(&mut self, elapsed: f64) {
        let elapsed = elapsed.max(0.0);
        if let Some(b) = &self.bar {
            if elapsed >= 1.0 && b.is_hidden() {
                b.set_draw_target(ProgressDrawTarget::stderr());
            }
            b.set_position((elapsed * 1e3) as u64);
            b.set_message(self.text(elapsed));
        } else if elapsed >= self.next_line {
            eprintln!("teleop run: {}", self.text(elapsed));
            self.next_line += LINE_PERIOD_S;
        }
    }

    /// The run ended: clear the bar.
    pub fn finish(self) {
        if let Some(b) = self.bar {
            b.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_line_says_time_and_messages() {
        let n = Arc::new(AtomicU64::new(1234));
        let p = RunProgress::new(60.0, Some(n));
        assert_eq!(p.text(12.34), "12.3 / 60.0 s, 1234 messages recorded");
        let p = RunProgress::new(5.0, None);
        assert_eq!(p.text(9.0), "5.0 / 5.0 s");
    }
}
