//! Classifying a demonstration: the manipulation style of the paper's Table 1 and the
//! bimanual class of the dual-arm paper (its Fig. 3).
//!
//! - Hands used: the hands with at least one state that is not `Idle`/`Keep State`
//!   and whose states carry at least [`HAND_FORCE_N`] somewhere.
//! - Style: from the answers to "Did you flip the object?" and "Did the object slip?"
//!   ([`ManipulationStyle::from_answers`]).
//! - Bimanual class, for two hands: the hands *coordinate* when both grip at once
//!   (smoothed force ≥ [`GRIP_N`]) for at least [`COORDINATED_MS`]; otherwise they are
//!   *uncoordinated* (the dual-arm paper: executable one after the other). While both
//!   grip, they are *symmetric* when they move rigidly together — their relative
//!   displacement is at most [`RIGID_ABS_M`] or [`RIGID_SHARE`] of their mean
//!   displacement, a closed kinematic chain — and *asymmetric* otherwise.

use serde::Serialize;

use manyhands_shared::Hand;
use manyhands_shared::task::{BimanualClass, ManipulationStyle};
use manyhands_shared::teaching::StatesFile;

use crate::features::{Signals, StateFeatures};

/// A hand is used when its states reach at least this force, newtons.
pub const HAND_FORCE_N: f64 = 5.0;
/// A hand grips (rather than touches) at or above this smoothed force, newtons.
pub const GRIP_N: f64 = 10.0;
/// Both hands must grip at once for this long to count as coordinated, ms.
pub const COORDINATED_MS: f64 = 300.0;
/// Relative displacement under which two gripping hands move rigidly together, m.
pub const RIGID_ABS_M: f64 = 0.05;
/// ... or under this share of their mean displacement.
pub const RIGID_SHARE: f64 = 0.3;

/// Where an answer came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AnswerSource {
    /// The states file.
    StatesFile,
    /// A command-line flag.
    Flag,
    /// Asked at the terminal.
    Terminal,
}

/// The answers to the paper's two questions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Answers {
    /// "Did you flip the object?"
    pub flipped: bool,
    /// Where that answer came from.
    pub flipped_from: AnswerSource,
    /// "Did the object slip?"
    pub slipped: bool,
    /// Where that answer came from.
    pub slipped_from: AnswerSource,
}

/// The classified task.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Classification {
    /// The hands that carry force, right first.
    pub hands_used: Vec<Hand>,
    /// The manipulation style.
    pub style: ManipulationStyle,
    /// The bimanual class.
    pub bimanual: BimanualClass,
    /// The column of the paper's Table 1 (1–6).
    pub table1_column: u8,
    /// The answers used.
    pub answers: Answers,
    /// Times when both hands grip at once, ms.
    pub both_grip_ms: Vec<[f64; 2]>,
    /// Displacement of each hand while both grip, metres (right, left).
    pub grip_displacement_m: Option<[[f64; 3]; 2]>,
    /// Length of the hands' relative displacement while both grip, metres.
    pub relative_motion_m: Option<f64>,
    /// The features of every state that carries force.
    pub states: Vec<StateFeatures>,
    /// Why: one sentence per decision.
    pub reasons: Vec<String>,
}

fn intervals(t_ms: impl Iterator<Item = (f64, bool)>) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    let mut start: Option<f64> = None;
    let mut last = 0.0;
    for (t, on) in t_ms {
        match (on, start) {
            (true, None) => start = Some(t),
            (false, Some(s)) => {
                out.push([s, t]);
                start = None;
            }
            _ => {}
        }
        last = t;
    }
    if let Some(s) = start {
        out.push([s, last]);
    }
    out
}

fn intersect(a: &[[f64; 2]], b: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    for x in a {
        for y in b {
            let (lo, hi) = (x[0].max(y[0]), x[1].min(y[1]));
            if hi > lo {
                out.push([lo, hi]);
            }
        }
    }
    out.sort_by(|p, q| p[0].total_cmp(&q[0]));
    out
}

/// Classifies a validated demonstration with its states and answers.
pub fn classify(signals: &Signals<'_>, states: &StatesFile, answers: Answers) -> Classification {
    let data = signals.data();
    let features: Vec<StateFeatures> = states
        .states
        .iter()
        .map(|s| signals.of_state(s))
        .filter(|f| f.peak_force_n >= crate::states::APPLIED_FORCE_N)
        .collect();
    let mut reasons = Vec::new();
    let mut hands_used = Vec::new();
    for hand in Hand::BOTH {
        let acting = states.of_hand(hand).any(|s| !s.is_reserved());
        let peak = features
            .iter()
            .filter(|f| f.hand == hand)
            .map(|f| f.peak_force_n)
            .fold(0.0, f64::max);
        if acting && peak >= HAND_FORCE_N {
            reasons.push(format!(
                "the {hand} hand is used: its states reach {peak:.1} N (≥ {HAND_FORCE_N} N)"
            ));
            hands_used.push(hand);
        } else if acting {
            reasons.push(format!("the {hand} hand has states but never exceeds {HAND_FORCE_N} N ({peak:.1} N): not used"));
        }
    }
    let style = ManipulationStyle::from_answers(answers.flipped, answers.slipped);
    reasons.push(format!(
        "flipped = {}, slipped = {}: style {} ({})",
        yes_no(answers.flipped),
        yes_no(answers.slipped),
        style.paper_name(),
        style
    ));

    let mut both_grip_ms = Vec::new();
    let mut grip_displacement_m = None;
    let mut relative_motion_m = None;
    let bimanual = if hands_used.len() < 2 {
        BimanualClass::None
    } else {
        let grips: Vec<Vec<[f64; 2]>> = Hand::BOTH
            .iter()
            .map(|&h| {
                let stream = data.hand(h);
                intervals(
                    stream
                        .iter()
                        .zip(signals.force(h))
                        .map(|(s, f)| (s.t_ms, *f >= GRIP_N)),
                )
            })
            .collect();
        both_grip_ms = intersect(&grips[0], &grips[1]);
        let overlap: f64 = both_grip_ms.iter().map(|w| w[1] - w[0]).sum();
        if overlap < COORDINATED_MS {
            reasons.push(format!(
                "both hands grip at once for {overlap:.0} ms (< {COORDINATED_MS} ms): uncoordinated, the hands never need each other"
            ));
            BimanualClass::Uncoordinated
        } else {
            let disp = |h: Hand| {
                both_grip_ms
                    .iter()
                    .map(|w| signals.displacement(h, w[0], w[1]))
                    .fold(manyhands_shared::Vec3::ZERO, |a, b| a.plus(b))
            };
            let (dr, dl) = (disp(Hand::Right), disp(Hand::Left));
            let relative = dr.minus(dl).norm();
            let common = 0.5 * (dr.norm() + dl.norm());
            grip_displacement_m = Some([dr.to_array(), dl.to_array()]);
            relative_motion_m = Some(relative);
            let rigid = relative <= RIGID_ABS_M.max(RIGID_SHARE * common);
            reasons.push(format!(
                "both hands grip at once for {overlap:.0} ms; while they do, the right hand moves ({:+.2}, {:+.2}, {:+.2}) m and the left ({:+.2}, {:+.2}, {:+.2}) m: relative motion {relative:.2} m {} {:.2} m, {}",
                dr.x, dr.y, dr.z, dl.x, dl.y, dl.z,
                if rigid { "≤" } else { ">" },
                RIGID_ABS_M.max(RIGID_SHARE * common),
                if rigid { "symmetric coordinated (a closed kinematic chain)" } else { "asymmetric coordinated (the hands move relative to each other)" }
            ));
            if rigid {
                BimanualClass::Symmetric
            } else {
                BimanualClass::Asymmetric
            }
        }
    };
    let style_index = match style {
        ManipulationStyle::LiftPull => 1,
        ManipulationStyle::FlipNonSlip => 2,
        ManipulationStyle::FlipSlip => 3,
    };
    let table1_column = if hands_used.len() >= 2 {
        3 + style_index
    } else {
        style_index
    };
    Classification {
        hands_used,
        style,
        bimanual,
        table1_column,
        answers,
        both_grip_ms,
        grip_displacement_m,
        relative_motion_m,
        states: features,
        reasons,
    }
}

/// "yes" or "no".
pub fn yes_no(b: bool) -> &'static str {
    if b { "yes" } else { "no" }
}
