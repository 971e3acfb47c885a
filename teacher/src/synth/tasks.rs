//! The paper's four tasks as glove scripts (§4.1.2, Fig. 12, Figs. 15–17, Table 3).
//!
//! What each script commits to, and why:
//! - Every grasp is vertical (Fig. 16): the glove's closing axis is turned to world z
//!   before the grasp. Task 4's right hand searches with the hand horizontal.
//! - Forces (Fig. 15, Table 5): tasks 1 and 2 stay under 5 kgf (≈ 30–34 N); task 3
//!   holds ≈ 64 N (6.5 kgf, above 5 kgf); task 4's right hand peaks at ≈ 38 N
//!   (under 5 kgf) and its left near 7 kgf (≈ 66 N) during the pull-out.
//! - Task 4's windows (§4.2): right hand 5–20 s, left 13–20 s, pull-out motion
//!   15–17 s with the hands moving in opposite directions (right +y, left −y).
//! - States start and end where a person scrubbing the video would put them: on a
//!   contact, on a force plateau, on the start or end of a motion.
//!
//! Every state carries force except the reserved `Idle`/`Keep State` of an idle hand,
//! as the paper's validity rule demands.

use std::f64::consts::FRAC_PI_2;

use manyhands_shared::PaperTask;
use manyhands_shared::math::{Quat, Vec3};

use super::script::HandScript;

/// The two hands' scripts of a task and the answers to the two questions.
#[derive(Debug, Clone)]
pub struct TaskScript {
    /// The right hand.
    pub right: HandScript,
    /// The left hand.
    pub left: HandScript,
    /// Ground-truth states of an idle hand that a person marks anyway (Table 3's
    /// `Idle` and `Keep State` rows): `(hand is left, name, start_s, end_s)`.
    pub idle_marks: Vec<(bool, &'static str, f64, f64)>,
    /// "Did you flip the object?"
    pub flipped: bool,
    /// "Did the object slip?"
    pub slipped: bool,
}

/// Glove frame with the closing axis (glove y) along world z: a vertical grasp.
pub fn vertical() -> Quat {
    Quat::from_axis_angle(Vec3::X, FRAC_PI_2)
}

/// Glove frame with the closing axis along world y: the hand horizontal.
pub fn horizontal() -> Quat {
    Quat::IDENTITY
}

/// The vertical grasp pitched by `deg` about world y (the hand follows a flip).
fn pitched(deg: f64) -> Quat {
    Quat::from_axis_angle(Vec3::Y, -deg.to_radians()).compose(vertical())
}

fn idle_hand(duration_s: f64) -> HandScript {
    let mut s = HandScript::new(horizontal());
    s.rest_until(duration_s);
    s
}

/// A one-hand flip (tasks 1 and 2): approach with light contact, grasp the edge,
/// lift it up and over while the hand pitches, release.
fn flip(
    grasp_n: f64,
    flip_n: f64,
    forward_m: f64,
    up_m: f64,
    flip_end_s: f64,
    total_s: f64,
) -> HandScript {
    let mut s = HandScript::new(horizontal());
    s.then(1.5, None).turn(vertical(), Some(1.0));
    s.then(3.5, Some("approach"))
        .force(4.0, Some(0.25))
        .moving(0.25, 0.0, 0.0);
    s.then(4.7, Some("grasp")).force(grasp_n, None);
    s.then(flip_end_s, Some("flip"))
        .force(flip_n, Some(0.4))
        .wobble(1.5)
        .moving(forward_m, 0.0, up_m)
        .turn(pitched(45.0), None);
    s.then(flip_end_s + 1.0, Some("release")).force(0.3, None);
    s.rest_until(total_s);
    s
}

/// Task 3: grasp the scale's edge, lift it clear of the table, hold it.
fn lift_scale() -> HandScript {
    let mut s = HandScript::new(horizontal());
    s.then(1.5, None).turn(vertical(), Some(1.0));
    s.then(3.0, Some("approach"))
        .force(4.0, Some(0.25))
        .moving(0.20, 0.0, 0.0);
    s.then(4.5, Some("grasp")).force(60.0, None);
    s.then(7.0, Some("lift"))
        .force(64.0, Some(0.4))
        .wobble(1.5)
        .moving(0.0, 0.0, 0.15);
    s.then(11.0, Some("hold")).wobble(2.0);
    // The person lets go after the demonstration; not a state of the task.
    s.then(11.5, None).force(0.0, None);
    s.rest_until(12.0);
    s
}

/// Task 4, right hand (Table 3, left column).
fn chair_right() -> HandScript {
    let mut s = HandScript::new(horizontal());
    s.rest_until(5.0);
    s.then(7.0, Some("searching horizontal"))
        .force(4.0, Some(0.25))
        .moving(0.20, 0.0, 0.0);
    s.then(8.0, Some("found"))
        .force(8.0, Some(0.3))
        .turn(vertical(), Some(0.3));
    s.then(9.5, Some("grasp")).force(34.0, None);
    s.then(13.0, Some("hold vertical"))
        .force(37.0, Some(0.3))
        .wobble(1.0)
        .moving(0.0, 0.0, 0.15);
    s.then(15.0, Some("Keep State")).wobble(1.0);
    s.then(17.2, Some("pull_out"))
        .force(19.0, Some(0.5))
        .wobble(1.0)
        .moving(0.0, 0.15, 0.12);
    s.then(20.0, Some("Keep State")).wobble(0.8);
    s.then(20.4, None).force(0.0, None);
    s.rest_until(21.0);
    s
}

/// Task 4, left hand (Table 3, right column).
fn chair_left() -> HandScript {
    let mut s = HandScript::new(vertical());
    s.rest_until(13.0);
    s.then(13.8, Some("searching vertical"))
        .force(4.0, Some(0.2))
        .moving(0.10, 0.0, 0.0);
    s.then(14.3, Some("found")).force(9.0, Some(0.2));
    s.then(15.0, Some("grasp")).force(42.0, None);
    s.then(17.2, Some("pull_out"))
        .force(65.0, Some(0.6))
        .wobble(1.5)
        .moving(0.0, -0.15, 0.0);
    s.then(20.0, Some("Keep State"))
        .force(60.0, Some(0.5))
        .wobble(1.0);
    s.then(20.4, None).force(0.0, None);
    s.rest_until(21.0);
    s
}

impl TaskScript {
    /// The same task done `factor` times as slowly ([`HandScript::stretched`]).
    pub fn stretched(&self, factor: f64) -> TaskScript {
        TaskScript {
            right: self.right.stretched(factor),
            left: self.left.stretched(factor),
            idle_marks: self
                .idle_marks
                .iter()
                .map(|&(left, name, a, b)| (left, name, a * factor, b * factor))
                .collect(),
            ..self.clone()
        }
    }

    /// The same task done by the other hand: the two hands' scripts swapped (for a
    /// one-hand task, the left hand works and the right one rests).
    pub fn mirrored(&self) -> TaskScript {
        TaskScript {
            right: self.left.clone(),
            left: self.right.clone(),
            idle_marks: self
                .idle_marks
                .iter()
                .map(|&(left, name, a, b)| (!left, name, a, b))
                .collect(),
            ..self.clone()
        }
    }
}

/// The script of one paper task.
pub fn script(task: PaperTask) -> TaskScript {
    match task {
        PaperTask::Task1 => TaskScript {
            right: flip(28.0, 31.0, 0.30, 0.32, 8.7, 11.0),
            left: idle_hand(11.0),
            idle_marks: vec![],
            flipped: true,
            slipped: false,
        },
        PaperTask::Task2 => TaskScript {
            // The scale slides forward as it is flipped: more forward travel than lift.
            right: flip(32.0, 34.0, 0.45, 0.34, 9.2, 12.0),
            left: idle_hand(12.0),
            idle_marks: vec![],
            flipped: true,
            slipped: true,
        },
        PaperTask::Task3 => TaskScript {
            right: lift_scale(),
            left: idle_hand(12.0),
            idle_marks: vec![],
            flipped: false,
            slipped: false,
        },
        PaperTask::Task4 => TaskScript {
            right: chair_right(),
            left: chair_left(),
            idle_marks: vec![(true, "Idle", 5.0, 7.0), (true, "Keep State", 7.0, 13.0)],
            flipped: true,
            slipped: false,
        },
    }
}
