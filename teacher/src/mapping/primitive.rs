//! What kind of primitive motion a demonstrated state is, read from its features.
//!
//! Names are free text, so the mapping does not trust them; it reads the state's
//! force and motion:
//! - light touch (mean force under the grip threshold): moving → *approach*, still → *touch*;
//! - the force climbs by at least 6 N with the hand still → *grasp*;
//! - the force falls to under 40 % of where it was → *release*;
//! - gripping and moving: turning more than 20° while rising → *flip*; rising or
//!   sinking at least 4 cm → *lift* / *lower* (with horizontal motion the base
//!   follows); otherwise horizontal motion of at least 4 cm → *move*;
//! - gripping and still → *hold*.

use serde::Serialize;

use manyhands_shared::math::Vec3;

use crate::classify::GRIP_N;
use crate::features::{MOTION_THRESHOLD_M, StateFeatures};

/// Turn above which a rising, gripping motion is a flip, degrees.
pub const FLIP_TURN_DEG: f64 = 20.0;

/// A primitive motion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "primitive", rename_all = "snake_case")]
pub enum Primitive {
    /// Moving with a light touch toward the object.
    Approach,
    /// A still, light touch: the object found.
    Touch,
    /// Closing on the object.
    Grasp,
    /// Holding still.
    Hold,
    /// Raising the grasp by `dz` metres, while moving `forward` metres horizontally.
    Lift {
        /// Rise, metres.
        dz: f64,
        /// Horizontal travel along the robot's forward axis, metres.
        forward: f64,
    },
    /// Lowering the grasp by `dz` metres.
    Lower {
        /// Fall, metres (positive).
        dz: f64,
    },
    /// Turning the object over by raising its edge `dz` metres.
    Flip {
        /// Rise, metres.
        dz: f64,
        /// Horizontal travel along the robot's forward axis, metres.
        forward: f64,
    },
    /// Moving the object horizontally, `forward` metres along the robot's forward axis.
    Move {
        /// Signed distance, metres.
        forward: f64,
    },
    /// Letting go.
    Release,
}

impl Primitive {
    /// The state starts with the object in the jaws.
    pub fn needs_grip(self) -> bool {
        !matches!(
            self,
            Primitive::Approach | Primitive::Touch | Primitive::Grasp
        )
    }

    /// A short name.
    pub fn name(self) -> &'static str {
        match self {
            Primitive::Approach => "approach",
            Primitive::Touch => "touch",
            Primitive::Grasp => "grasp",
            Primitive::Hold => "hold",
            Primitive::Lift { .. } => "lift",
            Primitive::Lower { .. } => "lower",
            Primitive::Flip { .. } => "flip",
            Primitive::Move { .. } => "move",
            Primitive::Release => "release",
        }
    }
}

/// Reads the primitive of a state; `forward` is the robot's forward axis in the
/// demonstration's horizontal plane (unit vector).
pub fn primitive_of(f: &StateFeatures, forward: [f64; 2]) -> Primitive {
    let d: Vec3 = f.displacement_m;
    let along = d.x * forward[0] + d.y * forward[1];
    let horizontal = (d.x * d.x + d.y * d.y).sqrt();
    if f.mean_force_n < GRIP_N && f.start_force_n < GRIP_N && f.end_force_n < GRIP_N {
        return if d.norm() >= MOTION_THRESHOLD_M {
            Primitive::Approach
        } else {
            Primitive::Touch
        };
    }
    if f.end_force_n < 0.4 * f.start_force_n.max(f.mean_force_n) {
        return Primitive::Release;
    }
    let moving = d.norm() >= MOTION_THRESHOLD_M;
    if !moving && f.end_force_n - f.start_force_n >= 6.0 {
        return Primitive::Grasp;
    }
    if !moving {
        return Primitive::Hold;
    }
    if d.z >= MOTION_THRESHOLD_M && f.rotation_deg > FLIP_TURN_DEG {
        return Primitive::Flip {
            dz: d.z,
            forward: along,
        };
    }
    if d.z >= MOTION_THRESHOLD_M {
        return Primitive::Lift {
            dz: d.z,
            forward: along,
        };
    }
    if d.z <= -MOTION_THRESHOLD_M {
        return Primitive::Lower { dz: -d.z };
    }
    if horizontal >= MOTION_THRESHOLD_M {
        return Primitive::Move { forward: along };
    }
    Primitive::Hold
}

/// The robot's forward axis for a hand: the horizontal direction of the hand's
/// largest horizontal displacement while gripping, or the demonstration's +x (toward
/// the object) when the hand never moves the object sideways. A differential-drive
/// base faces that direction; motions across it are not replicated.
pub fn forward_axis(states: &[&StateFeatures]) -> [f64; 2] {
    let best = states
        .iter()
        .filter(|f| f.mean_force_n >= GRIP_N)
        .map(|f| (f.displacement_m.x, f.displacement_m.y))
        .max_by(|a, b| (a.0.hypot(a.1)).total_cmp(&b.0.hypot(b.1)));
    match best {
        Some((x, y)) if x.hypot(y) >= MOTION_THRESHOLD_M => [x / x.hypot(y), y / x.hypot(y)],
        _ => [1.0, 0.0],
    }
}
