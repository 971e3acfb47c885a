//! Default mapping templates: the steps a robot performs for each primitive motion,
//! so a demonstration compiles with no further input.
//!
//! | primitive | steps (each until its event) |
//! |---|---|
//! | approach | open the jaws (until reached); lift to the grasp site (until reached); move forward slowly (until contact) |
//! | touch | move forward creeping (until contact — at once when already touching) |
//! | grasp | close the jaws with the tool's full force (until the jaw force reaches 90 % of it) |
//! | hold | hold (for the demonstrated time, scaled) |
//! | lift | lift up (until it has risen by the demonstrated height); when the hand also moved along the robot's axis, the base drives that way in proportion and follows the object's pull |
//! | flip | lift up, the base following the object's pull (until it has risen by the demonstrated height, or the lift stalls at the top of the object's arc), then creep forward a short push (until the base has travelled 10 cm) so the object passes its balance point |
//! | lower | lift down (until it has fallen by the demonstrated height) |
//! | move | move forward or backward (until the base has travelled the demonstrated distance) |
//! | release | open the jaws (until reached); after a flip, set the object down first ([`release_after_flip`]); as a robot's last state of an object not set down (not right after a flip, nor after a lowering), hold instead (the person let go after the task: [`super::ENDS_HOLDING`]) |
//!
//! Speeds follow the demonstration: the demonstrated displacement over the state's
//! duration times the program's time scale, clamped to what a small robot does
//! safely. Every step times out at its state's deadline, never later: the state's
//! timing and its steps' come from one demonstrated duration ([`timing`]).

use manyhands_shared::catalog::RobotType;
use manyhands_shared::program::{Action, LiftTarget, Sensor, Step, StopEvent};

use super::primitive::Primitive;
use crate::features::MOTION_THRESHOLD_M;

/// Robot time per demonstrated time: small robots move more slowly than people.
pub const TIME_SCALE: f64 = 2.0;
/// Approach speed toward the object, m/s: the approach drives until the jaws touch
/// it, so this is also the speed of that contact — slow enough that the touch does
/// not shove the object out of place.
pub const APPROACH_MPS: f32 = 0.12;
/// Creeping speed once the object is near (touching, short pushes, setting down),
/// m/s: a third of the approach, so a push moves the object rather than knocks it.
pub const CREEP_MPS: f32 = 0.04;
/// Slowest and fastest lift speeds, m/s: the demonstrated speed is clamped into
/// this band — slower would make a rise indistinguishable from a stall, faster
/// swings a gripped object on the small robots' jaws.
pub const LIFT_MPS: (f64, f64) = (0.02, 0.08);
/// Slowest and fastest base speeds while carrying, m/s: the same clamp for the
/// base, a carried object on a floor being steadier than one on a lift.
pub const CARRY_MPS: (f64, f64) = (0.03, 0.15);

/// After raising the edge, a flip creeps forward this far, pushing the object past
/// its balance point (a person's hand gives it that last push). Metres; up to 5 cm
/// of it go into the compliant wrist. A robot cannot see the object's tilt, and the
/// wrist load does not tell reliably when it tipped (a gripped object that tips
/// hangs from the jaws and loads them barely a newton), so the push is a fixed,
/// short distance: harmless when the lift already tipped it, enough when the lift
/// stopped just short.
pub const TIP_PUSH_M: f32 = 0.10;

/// A flip's rise also ends when the lift has stayed within this band for
/// [`FLIP_STALL_MS`]: the edge is at the top of its arc (the object stands on its
/// far edge and the lift cannot carry all of it). Metres.
pub const FLIP_STALL_M: f32 = 0.003;
/// See [`FLIP_STALL_M`], milliseconds.
pub const FLIP_STALL_MS: u32 = 1500;
/// Backing off after a release, metres: enough for the open jaws to clear an
/// object that settles toward the robot.
pub const BACK_OFF_M: f32 = 0.08;
/// How far the base creeps forward while a release after a flip sets the object
/// down, metres.
pub const SET_DOWN_CREEP_M: f32 = 0.06;

/// The shortest expected duration of a state, ms of robot time: a state lasts at
/// least a few world ticks, and speeds are computed over it (a 0 ms state would ask
/// for infinite speed before the clamp).
pub const MIN_EXPECTED_MS: f64 = 200.0;
/// A state is overdue after this many times its expected duration…
pub const DEADLINE_FACTOR: f64 = 4.0;
/// …or this long after it, whichever is later, ms of robot time. Short states need
/// the slack: an approach's distance is not in the demonstration (the gloves see
/// the hand, not where the robot stands), and speeds are clamped to what a small
/// robot does safely, so a brisk human gesture can take a robot many times longer.
pub const DEADLINE_SLACK_MS: f64 = 15_000.0;
/// A grasp is complete when the jaw force reaches this fraction of the commanded
/// force: the jaws' force control settles just under its command (pad compliance,
/// friction in the drive), so waiting for all of it could wait forever.
pub const GRASP_DONE_FRACTION: f32 = 0.9;

/// Expected duration and deadline of a state demonstrated in `demo_ms`, ms of robot
/// time. The state's steps time out at the same deadline.
pub fn timing(demo_ms: f64) -> (u32, u32) {
    let expected = (demo_ms * TIME_SCALE).round().max(MIN_EXPECTED_MS);
    let deadline = (DEADLINE_FACTOR * expected).max(expected + DEADLINE_SLACK_MS);
    (expected as u32, deadline as u32)
}

fn step(priority: u8, actions: Vec<Action>, until: StopEvent, timeout_ms: u32) -> Step {
    Step {
        priority,
        actions,
        until,
        timeout_ms,
    }
}

/// The default steps of `p` for a robot of type `t`; `demo_ms` is the demonstrated
/// duration of the state.
pub fn steps_for(p: Primitive, t: &RobotType, demo_ms: f64) -> Vec<Step> {
    let (expected, deadline) = timing(demo_ms);
    let robot_s = expected as f64 / 1000.0;
    let open = t.jaw_opening_m() as f32;
    let grip = t.grasp_force_n as f32;
    let speed = |d: f64, band: (f64, f64)| speed_over(d, robot_s, band);
    match p {
        Primitive::Approach => approach(t, deadline),
        Primitive::Touch => vec![step(
            0,
            vec![Action::Drive {
                speed_mps: CREEP_MPS,
            }],
            StopEvent::Contact,
            deadline,
        )],
        Primitive::Grasp => vec![step(
            0,
            vec![Action::CloseGripper { force_n: grip }],
            StopEvent::ForceAbove {
                newtons: GRASP_DONE_FRACTION * grip,
            },
            deadline,
        )],
        Primitive::Hold => vec![step(
            0,
            vec![Action::Hold],
            StopEvent::Timeout { ms: expected },
            deadline,
        )],
        Primitive::Lift { dz, forward } => lift(t, dz, forward, speed(dz, LIFT_MPS), deadline),
        Primitive::Flip { dz, .. } => flip(t, dz, speed(dz, LIFT_MPS), deadline),
        Primitive::Lower { dz } => vec![step(
            0,
            vec![Action::Lift {
                speed_mps: -speed(dz, LIFT_MPS),
                comply: false,
            }],
            StopEvent::Changed {
                sensor: Sensor::LiftHeight,
                by: -(dz as f32),
            },
            deadline,
        )],
        Primitive::Move { forward } => {
            let v = speed(forward, CARRY_MPS) * forward.signum() as f32;
            vec![step(
                0,
                vec![Action::Drive { speed_mps: v }],
                StopEvent::Changed {
                    sensor: Sensor::Travelled,
                    by: forward.abs() as f32,
                },
                deadline,
            )]
        }
        Primitive::Release => vec![step(
            0,
            vec![Action::OpenGripper { opening_m: open }],
            StopEvent::Reached,
            deadline,
        )],
    }
}

/// The demonstrated speed of a displacement `d` (m) over `robot_s` seconds of robot
/// time, clamped into `(lo, hi)`, m/s.
fn speed_over(d: f64, robot_s: f64, (lo, hi): (f64, f64)) -> f32 {
    (d.abs() / robot_s).clamp(lo, hi) as f32
}

/// An approach: open the jaws, lift to the grasp site (a robot with a lift), drive
/// slowly until contact.
fn approach(t: &RobotType, deadline: u32) -> Vec<Step> {
    let mut v = vec![step(
        0,
        vec![Action::OpenGripper {
            opening_m: t.jaw_opening_m() as f32,
        }],
        StopEvent::Reached,
        deadline,
    )];
    if t.has_lift() {
        v.push(step(
            1,
            vec![Action::LiftTo {
                target: LiftTarget::GraspSite,
            }],
            StopEvent::Reached,
            deadline,
        ));
    }
    v.push(step(
        2,
        vec![Action::Drive {
            speed_mps: APPROACH_MPS,
        }],
        StopEvent::Contact,
        deadline,
    ));
    v
}

/// A lift by `dz` at `lift` m/s; when the hand also moved `forward` along the
/// robot's axis, the base drives that way in proportion.
fn lift(t: &RobotType, dz: f64, forward: f64, lift: f32, deadline: u32) -> Vec<Step> {
    let mut actions = Vec::new();
    // The hand also moved along the robot's axis (as far as a motion word
    // needs): drive that way in proportion, and follow the object's pull on
    // top of it. `dz` is at least the same threshold (a lift rises by it).
    let along = forward.abs() >= MOTION_THRESHOLD_M;
    if along {
        actions.push(Action::Drive {
            speed_mps: (forward / dz.max(MOTION_THRESHOLD_M)) as f32 * lift,
        });
    }
    actions.push(Action::Lift {
        speed_mps: lift,
        comply: along,
    });
    vec![step(
        0,
        actions,
        StopEvent::Changed {
            sensor: Sensor::LiftHeight,
            by: dz.min(t.lift_travel_m()) as f32,
        },
        deadline,
    )]
}

/// A flip: rise by `dz` at `lift` m/s following the object's pull (or until the
/// lift stalls at the top of the object's arc), then the short tip push.
fn flip(t: &RobotType, dz: f64, lift: f32, deadline: u32) -> Vec<Step> {
    vec![
        step(
            0,
            vec![Action::Lift {
                speed_mps: lift,
                comply: true,
            }],
            // The object turns about its far edge: the grasped edge cannot rise
            // beyond the top of that arc, however high the hand went.
            StopEvent::AnyOf {
                events: vec![
                    StopEvent::Changed {
                        sensor: Sensor::LiftHeight,
                        by: dz.min(t.lift_travel_m()) as f32,
                    },
                    StopEvent::Stalled {
                        sensor: Sensor::LiftHeight,
                        within: FLIP_STALL_M,
                        ms: FLIP_STALL_MS,
                    },
                ],
            },
            deadline,
        ),
        step(
            1,
            vec![Action::Drive {
                speed_mps: CREEP_MPS,
            }],
            StopEvent::Changed {
                sensor: Sensor::Travelled,
                by: TIP_PUSH_M,
            },
            deadline,
        ),
    ]
}

/// A release after a flip: set the object down while nudging it forward — lower
/// slowly and creep forward [`SET_DOWN_CREEP_M`] at once — then open the jaws and
/// back off. A flipped object hangs from the jaws a little above the floor; lowered
/// straight down it settles back onto the tool, released where it hangs it falls
/// either way; carried forward as it lands, it goes past its balance point.
pub fn release_after_flip(t: &RobotType, demo_ms: f64) -> Vec<Step> {
    let (_, deadline) = timing(demo_ms);
    let mut v = Vec::new();
    if t.mobile {
        let mut actions = vec![Action::Drive {
            speed_mps: CREEP_MPS,
        }];
        if t.has_lift() {
            actions.push(Action::Lift {
                speed_mps: -LIFT_MPS.0 as f32,
                comply: false,
            });
        }
        v.push(step(
            0,
            actions,
            StopEvent::Changed {
                sensor: Sensor::Travelled,
                by: SET_DOWN_CREEP_M,
            },
            deadline,
        ));
    }
    let mut open = steps_for(Primitive::Release, t, demo_ms);
    open[0].priority = 1;
    v.extend(open);
    if t.mobile {
        v.push(step(
            2,
            vec![Action::Drive {
                speed_mps: -CREEP_MPS,
            }],
            StopEvent::Changed {
                sensor: Sensor::Travelled,
                by: BACK_OFF_M,
            },
            deadline,
        ));
    }
    v
}

/// The demonstrated duration a support robot's approach is timed as, ms: it
/// replicates no hand, so its timing is the teacher's (a 3 s approach of a person
/// is 6 s of robot time, overdue after 24 s).
pub const SUPPORT_APPROACH_DEMO_MS: f64 = 3_000.0;
/// The same for its grasp, ms (2 s of robot time, overdue after 17 s).
pub const SUPPORT_GRASP_DEMO_MS: f64 = 1_000.0;
/// The same for establishing its hold, ms (overdue after 19 s).
pub const SUPPORT_HOLD_DEMO_MS: f64 = 2_000.0;
/// The hold is established once the support has kept its grip this long, ms of
/// robot time: the grip has settled and the others may start (rule 8's "until
/// the support is established"). The support goes on holding after the state.
pub const SUPPORT_SETTLE_MS: u32 = 500;

/// One state of a support robot, its steps timed by the state's own timing.
#[derive(Debug, Clone, PartialEq)]
pub struct SupportState {
    /// Its name.
    pub name: &'static str,
    /// Its steps.
    pub steps: Vec<Step>,
    /// Whether it starts with the object in the jaws.
    pub needs_grip: bool,
    /// Expected duration, ms of robot time.
    pub expected_ms: u32,
    /// Deadline, ms of robot time: no step times out later.
    pub deadline_ms: u32,
}

/// The states a support robot performs (rule 8): approach the object, grasp it,
/// and hold it against slipping while the others work.
pub fn support_states(t: &RobotType) -> Vec<SupportState> {
    let state = |name, demo_ms: f64, steps: Vec<Step>, needs_grip| {
        let (expected_ms, deadline_ms) = timing(demo_ms);
        SupportState {
            name,
            steps,
            needs_grip,
            expected_ms,
            deadline_ms,
        }
    };
    let (_, hold_deadline) = timing(SUPPORT_HOLD_DEMO_MS);
    vec![
        state(
            "support approach",
            SUPPORT_APPROACH_DEMO_MS,
            steps_for(Primitive::Approach, t, SUPPORT_APPROACH_DEMO_MS),
            false,
        ),
        state(
            "support grasp",
            SUPPORT_GRASP_DEMO_MS,
            steps_for(Primitive::Grasp, t, SUPPORT_GRASP_DEMO_MS),
            false,
        ),
        state(
            "support",
            SUPPORT_HOLD_DEMO_MS,
            vec![step(
                0,
                vec![Action::Support],
                StopEvent::Timeout {
                    ms: SUPPORT_SETTLE_MS,
                },
                hold_deadline,
            )],
            true,
        ),
    ]
}
