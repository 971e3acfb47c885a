//! The behavior library of a robot type: which basic behaviors its hardware can do,
//! and which sensors its stop events can watch.

use manyhands_shared::catalog::RobotType;
use manyhands_shared::program::{Action, Sensor};

/// The behaviors a type offers, by library name.
pub fn behaviors(t: &RobotType) -> Vec<&'static str> {
    let mut v = vec!["open_gripper", "close_gripper", "hold", "support", "wait"];
    if t.has_lift() {
        v.extend(["lift_to", "lift_up", "lift_down"]);
    }
    if t.mobile {
        v.extend(["move_forward", "move_backward", "turn", "push"]);
    }
    v
}

/// The sensors a type carries.
pub fn sensors(t: &RobotType) -> Vec<Sensor> {
    let mut v = vec![
        Sensor::JawForce,
        Sensor::JawOpening,
        Sensor::Distance,
        Sensor::Load,
    ];
    if t.has_lift() {
        v.extend([Sensor::LiftHeight, Sensor::LiftLoad]);
    }
    if t.mobile {
        v.push(Sensor::Travelled);
    }
    v
}

/// Whether `t` can perform `a`.
pub fn supports(t: &RobotType, a: &Action) -> bool {
    behaviors(t).contains(&a.name())
}
