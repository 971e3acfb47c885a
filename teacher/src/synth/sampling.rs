//! A wireless glove's sampling, applied to a synthesised log: samples lost, times
//! stamped late or early, a stretch of one glove lost altogether, and each glove's
//! clock off and drifting against the video's frame times.
//!
//! The samples themselves are what the glove measured at their true times; what
//! the radio link and the glove's clock do is to their *time stamps* and to which of
//! them arrive. A Bluetooth glove of the paper's kind loses about one sample in
//! eight, stamps each within a few ms, drops out for a fraction of a second now and
//! then, and its clock (a crystal of ±50–100 ppm, started by hand) runs off the
//! camera's by tens of ms and drifts against it by up to a few tenths of a percent
//! over a recording whose frame times come from another clock.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use manyhands_shared::Hand;
use manyhands_shared::teaching::GloveSample;

use crate::demo::GloveLog;

/// One glove's clock against the video's: a stamp reads `t · (1 + drift) + offset`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ClockError {
    /// Offset, ms (at least 0: stamps stay after the demonstration's start).
    pub offset_ms: f64,
    /// Drift, a fraction (0.005 is 0.5 %).
    pub drift: f64,
}

/// A stretch over which one glove delivers nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gap {
    /// The glove.
    pub hand: Hand,
    /// Start, ms of the true clock.
    pub start_ms: f64,
    /// Length, ms.
    pub len_ms: f64,
}

/// What the link and the clocks do to a glove log.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sampling {
    /// The share of samples lost, each independently (0.2 loses one in five).
    pub drop_share: f64,
    /// Each stamp is off its true time by up to ± this, uniformly, ms.
    pub jitter_ms: f64,
    /// One glove's gap, if any.
    pub gap: Option<Gap>,
    /// The right glove's clock.
    pub right_clock: ClockError,
    /// The left glove's clock.
    pub left_clock: ClockError,
}

impl Sampling {
    /// The log as such a link delivers it, every draw from `seed`. Stamps stay in
    /// order (a jittered stamp that would come before its predecessor is put just
    /// after it, as a receiver's queue does) and the first sample of each glove is
    /// kept, so every glove still starts the log.
    pub fn apply(&self, log: &GloveLog, seed: u64) -> GloveLog {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        GloveLog {
            right: self.one(&log.right, Hand::Right, self.right_clock, &mut rng),
            left: self.one(&log.left, Hand::Left, self.left_clock, &mut rng),
        }
    }

    fn one(
        &self,
        samples: &[GloveSample],
        hand: Hand,
        clock: ClockError,
        rng: &mut ChaCha8Rng,
    ) -> Vec<GloveSample> {
        let mut out: Vec<GloveSample> = Vec::with_capacity(samples.len());
        for (i, s) in samples.iter().enumerate() {
            let lost = rng.r#gen::<f64>() < self.drop_share;
            let jitter = (rng.r#gen::<f64>() * 2.0 - 1.0) * self.jitter_ms;
            let in_gap = self.gap.is_some_and(|g| {
                g.hand == hand && s.t_ms >= g.start_ms && s.t_ms < g.start_ms + g.len_ms
            });
            if i > 0 && (lost || in_gap) {
                continue;
            }
            let true_ms = if i == 0 { s.t_ms } else { s.t_ms + jitter };
            let mut t_ms = true_ms.max(0.0) * (1.0 + clock.drift) + clock.offset_ms.max(0.0);
            if let Some(prev) = out.last() {
                t_ms = t_ms.max(prev.t_ms + 0.1);
            }
            out.push(GloveSample {
                t_ms: (t_ms * 10.0).round() / 10.0,
                ..s.clone()
            });
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{DEFAULT_NOISE, SynthOptions, synthesize};
    use manyhands_shared::PaperTask;

    fn log() -> GloveLog {
        synthesize(SynthOptions {
            task: PaperTask::Task4,
            seed: 1,
            noise: DEFAULT_NOISE,
        })
        .expect("synth")
        .log
    }

    #[test]
    fn drops_gaps_and_clocks_do_what_they_say() {
        let l = log();
        let s = Sampling {
            drop_share: 0.2,
            jitter_ms: 10.0,
            gap: Some(Gap {
                hand: Hand::Left,
                start_ms: 15_000.0,
                len_ms: 1_000.0,
            }),
            right_clock: ClockError {
                offset_ms: 50.0,
                drift: 0.005,
            },
            left_clock: ClockError::default(),
        };
        let d = s.apply(&l, 7);
        let kept = d.right.len() as f64 / l.right.len() as f64;
        assert!((0.75..0.85).contains(&kept), "{kept}");
        assert!(
            d.left
                .iter()
                .all(|x| !(15_010.0..15_990.0).contains(&x.t_ms)),
            "the gap"
        );
        for w in d.right.windows(2).chain(d.left.windows(2)) {
            assert!(w[1].t_ms > w[0].t_ms, "stamps in order");
        }
        assert_eq!(s.apply(&l, 7), d, "deterministic per seed");
        // The clock alone: every stamp 0.5 % + 50 ms ahead, nothing lost.
        let clock = Sampling {
            right_clock: s.right_clock,
            ..Sampling::default()
        };
        let c = clock.apply(&l, 7);
        assert_eq!(c.right.len(), l.right.len());
        for (x, y) in l.right.iter().zip(&c.right) {
            assert!(
                (y.t_ms - (x.t_ms * 1.005 + 50.0)).abs() <= 0.06,
                "{} {}",
                x.t_ms,
                y.t_ms
            );
        }
        assert_eq!(c.left, l.left, "the left glove's clock is right");
    }
}
