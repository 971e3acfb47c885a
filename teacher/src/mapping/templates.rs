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
//! | flip | lift up, the base following the object's pull (until it has risen by the demonstrated height), then creep forward until the object pulls the tool forward (it tipped past its balance point) |
//! | lower | lift down (until it has fallen by the demonstrated height) |
//! | move | move forward or backward (until the base has travelled the demonstrated distance) |
//! | release | open the jaws (until reached) |
//!
//! Speeds follow the demonstration: the demonstrated displacement over the state's
//! duration times the program's time scale, clamped to what a small robot does
//! safely. Every step times out at the state's deadline.

use manyhands_shared::catalog::RobotType;
use manyhands_shared::program::{Action, Cmp, LiftTarget, Sensor, Step, StopEvent};

use super::primitive::Primitive;

/// Robot time per demonstrated time: small robots move more slowly than people.
pub const TIME_SCALE: f64 = 2.0;
/// Approach speed toward the object, m/s.
pub const APPROACH_MPS: f32 = 0.12;
/// Creeping speed once the object is near, m/s.
pub const CREEP_MPS: f32 = 0.04;
/// Slowest and fastest lift speeds, m/s.
pub const LIFT_MPS: (f64, f64) = (0.02, 0.08);
/// Slowest and fastest base speeds while carrying, m/s.
pub const CARRY_MPS: (f64, f64) = (0.03, 0.15);

/// After raising the edge, a flip creeps forward, pushing the object past its
/// balance point (a person's hand gives it that last push), until the object pulls
/// the tool forward by this much: it is falling over, away from the robot. Newtons.
pub const TIPPED_LOAD_N: f32 = 3.0;

/// Expected duration and deadline of a state, ms of robot time.
pub fn timing(demo_ms: f64) -> (u32, u32) {
    let expected = (demo_ms * TIME_SCALE).round().max(200.0);
    let deadline = (4.0 * expected).max(expected + 15_000.0);
    (expected as u32, deadline as u32)
}

fn step(priority: u8, actions: Vec<Action>, until: StopEvent, timeout_ms: u32) -> Step {
    Step { priority, actions, until, timeout_ms }
}

/// The default steps of `p` for a robot of type `t`; `demo_ms` is the demonstrated
/// duration of the state.
pub fn steps_for(p: Primitive, t: &RobotType, demo_ms: f64) -> Vec<Step> {
    let (expected, deadline) = timing(demo_ms);
    let robot_s = (expected as f64 / 1000.0).max(0.2);
    let open = t.jaw_opening_m() as f32;
    let grip = t.grasp_force_n as f32;
    let speed = |d: f64, (lo, hi): (f64, f64)| (d.abs() / robot_s).clamp(lo, hi) as f32;
    match p {
        Primitive::Approach => {
            let mut v = vec![step(0, vec![Action::OpenGripper { opening_m: open }], StopEvent::Reached, deadline)];
            if t.has_lift() {
                v.push(step(1, vec![Action::LiftTo { target: LiftTarget::GraspSite }], StopEvent::Reached, deadline));
            }
            v.push(step(2, vec![Action::Drive { speed_mps: APPROACH_MPS }], StopEvent::Contact, deadline));
            v
        }
        Primitive::Touch => vec![step(0, vec![Action::Drive { speed_mps: CREEP_MPS }], StopEvent::Contact, deadline)],
        Primitive::Grasp => vec![step(
            0,
            vec![Action::CloseGripper { force_n: grip }],
            StopEvent::ForceAbove { newtons: 0.9 * grip },
            deadline,
        )],
        Primitive::Hold => vec![step(0, vec![Action::Hold], StopEvent::Timeout { ms: expected }, deadline.max(expected + 1000))],
        Primitive::Lift { dz, forward } => {
            let lift = speed(dz, LIFT_MPS);
            let mut actions = Vec::new();
            if forward.abs() >= 0.04 {
                // The hand also moved along the robot's axis: drive that way in
                // proportion, and follow the object's pull on top of it.
                actions.push(Action::Drive { speed_mps: (forward / dz.max(1e-3)) as f32 * lift });
            }
            actions.push(Action::Lift { speed_mps: lift, comply: forward.abs() >= 0.04 });
            vec![step(0, actions, StopEvent::Changed { sensor: Sensor::LiftHeight, by: dz.min(t.lift_travel_m()) as f32 }, deadline)]
        }
        Primitive::Flip { dz, .. } => vec![
            step(
                0,
                vec![Action::Lift { speed_mps: speed(dz, LIFT_MPS), comply: true }],
                StopEvent::Changed { sensor: Sensor::LiftHeight, by: dz.min(t.lift_travel_m()) as f32 },
                deadline,
            ),
            step(
                1,
                vec![Action::Drive { speed_mps: CREEP_MPS }],
                StopEvent::Value { sensor: Sensor::Load, cmp: Cmp::AtLeast, value: TIPPED_LOAD_N },
                deadline,
            ),
        ],
        Primitive::Lower { dz } => vec![step(
            0,
            vec![Action::Lift { speed_mps: -speed(dz, LIFT_MPS), comply: false }],
            StopEvent::Changed { sensor: Sensor::LiftHeight, by: -(dz as f32) },
            deadline,
        )],
        Primitive::Move { forward } => {
            let v = speed(forward, CARRY_MPS) * forward.signum() as f32;
            vec![step(
                0,
                vec![Action::Drive { speed_mps: v }],
                StopEvent::Changed { sensor: Sensor::Travelled, by: forward.abs() as f32 },
                deadline,
            )]
        }
        Primitive::Release => vec![step(0, vec![Action::OpenGripper { opening_m: open }], StopEvent::Reached, deadline)],
    }
}

/// The states a support robot performs (rule 8): approach the object, grasp it,
/// and hold it against slipping while the others work.
pub fn support_states(t: &RobotType) -> Vec<(&'static str, Vec<Step>, bool)> {
    let (_, deadline) = timing(5_000.0);
    vec![
        ("support approach", steps_for(Primitive::Approach, t, 3_000.0), false),
        ("support grasp", steps_for(Primitive::Grasp, t, 1_000.0), false),
        (
            "support",
            vec![step(0, vec![Action::Support], StopEvent::Timeout { ms: 500 }, deadline)],
            true,
        ),
    ]
}
