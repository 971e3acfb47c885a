//! Which states of the two hands were performed together.
//!
//! Two states of different hands are *performed together* when they start within
//! [`TOGETHER_MS`] of each other and both hands grip during them (mean smoothed force
//! of at least [`GRIP_N`]) — task 4's pull-out. The allocator
//! shares their force among the robots (the paper averages it), and the compiler
//! starts them with one transition of the coordination net.

use manyhands_shared::Hand;
use manyhands_shared::teaching::StatesFile;

use crate::classify::GRIP_N;
use crate::features::Signals;
use crate::signal;

/// Largest difference of start times of states performed together, ms (a few video
/// frames: a person marks simultaneous states on nearby frames).
pub const TOGETHER_MS: f64 = 200.0;

/// A pair of states performed together: indices into the states file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TogetherPair {
    /// The right hand's state.
    pub right: usize,
    /// The left hand's state.
    pub left: usize,
}

fn grips(signals: &Signals<'_>, hand: Hand, start_ms: f64, end_ms: f64) -> bool {
    let stream = signals.data().hand(hand);
    let r = signal::range(stream, start_ms, end_ms);
    let f = &signals.force(hand)[r];
    !f.is_empty() && f.iter().sum::<f64>() / f.len() as f64 >= GRIP_N
}

/// Every pair of states performed together.
pub fn together_pairs(states: &StatesFile, signals: &Signals<'_>) -> Vec<TogetherPair> {
    let mut out = Vec::new();
    for (i, r) in states
        .states
        .iter()
        .enumerate()
        .filter(|(_, s)| s.hand == Hand::Right)
    {
        for (j, l) in states
            .states
            .iter()
            .enumerate()
            .filter(|(_, s)| s.hand == Hand::Left)
        {
            if (r.start_ms - l.start_ms).abs() <= TOGETHER_MS
                && grips(signals, Hand::Right, r.start_ms, r.end_ms)
                && grips(signals, Hand::Left, l.start_ms, l.end_ms)
            {
                out.push(TogetherPair { right: i, left: j });
            }
        }
    }
    out
}

/// The largest per-robot force when `n_robots` share the two hands' force at each
/// instant of `[start_ms, end_ms)`: max over time of (F_right + F_left) / n, with each
/// hand's force taken at its latest sample. Returns the force and when it occurs.
pub fn shared_peak(
    signals: &Signals<'_>,
    start_ms: f64,
    end_ms: f64,
    n_robots: usize,
) -> (f64, f64) {
    let data = signals.data();
    let (r, l) = (&data.right, &data.left);
    let (fr, fl) = (signals.force(Hand::Right), signals.force(Hand::Left));
    let mut best = (0.0, start_ms);
    let mut j = 0usize;
    for k in signal::range(r, start_ms, end_ms) {
        let t = r[k].t_ms;
        while j + 1 < l.len() && l[j + 1].t_ms <= t {
            j += 1;
        }
        let left_now = if l.get(j).is_some_and(|s| s.t_ms <= t) {
            fl[j]
        } else {
            0.0
        };
        let share = (fr[k] + left_now) / n_robots.max(1) as f64;
        if share > best.0 {
            best = (share, t);
        }
    }
    best
}
