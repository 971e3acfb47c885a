//! Whether the task was done, judged by the world from physics, and what went wrong.
//!
//! | task | predicate (held for 1 s) |
//! |---|---|
//! | 1 | the briefcase stands up or lies turned: tilted ≥ 75° from lying flat, at rest |
//! | 2 | the scale is tilted ≥ 75° and its far edge — the flip's pivot line — moved ≤ 8 cm |
//! | 3 | the scale is clear of the table (its lowest point ≥ 2 cm above the top) and level within 15° |
//! | 4 | the chair's hinge is open ≥ 30° (its frames spread apart; the demonstration raises the top frame to about 35°) |
//!
//! Also flagged: an object *dropped* (a grip slipped while the object was clear of
//! its support), and a robot *collided* (its base interpenetrated another robot or
//! the table).

use rapier3d::prelude::*;
use serde::Serialize;

use manyhands_shared::PaperTask;

use crate::objects::Object;
use crate::physics::Physics;

/// How far the flip's pivot line may move for task 2 to count as "without sliding
/// away", metres. The support pins a corner tab that sits on the far rim, 1.8 cm
/// from the pivot line, so even a well-supported flip turns about the pin and moves
/// the line by up to about 3 cm, and the support's jaws centring the tab when they
/// close move the scale by up to the robot's misplacement (2 cm); an unsupported flip
/// on task 2's slippery floor drags it by about 30 cm (`tests/tests/fleet_run.rs`,
/// `task2_without_the_support_the_scale_slides_away`).
pub const PIVOT_SLIDE_M: f32 = 0.08;

/// Ticks a predicate must hold for (1 s at 100 Hz).
pub const HOLD_TICKS: u64 = 100;

/// The outer bottom edge of the scale's far rim, in its frame: the line a flip
/// pivots about.
pub const SCALE_PIVOT: Vector = Vector::new(0.19, 0.0, -0.005);

/// The measured quantities of the predicate at one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Measures {
    /// Tilt of the main body from lying flat, degrees.
    pub tilt_deg: f32,
    /// The main body's speed, m/s.
    pub speed_mps: f32,
    /// Horizontal displacement of the flip pivot (task 2), metres.
    pub pivot_shift_m: f32,
    /// Lowest point above the object's support, metres.
    pub clearance_m: f32,
    /// Chair hinge opening, degrees.
    pub hinge_deg: f32,
}

/// Follows the predicate through a run.
#[derive(Debug, Clone, Serialize)]
pub struct Success {
    /// The task.
    pub task: PaperTask,
    /// Tick since which the predicate holds, if it does.
    #[serde(skip)]
    since: Option<u64>,
    /// Tick at which it had held for [`HOLD_TICKS`].
    pub achieved_at_tick: Option<u64>,
    /// Measures at the end (or the last update).
    pub last: Measures,
    /// Measures when achieved.
    pub at_achievement: Option<Measures>,
    /// Whether the predicate holds at the last update.
    pub holds_at_end: bool,
    /// Largest tilt seen, degrees.
    pub max_tilt_deg: f32,
    /// Largest clearance seen, metres.
    pub max_clearance_m: f32,
    /// Largest hinge opening seen, degrees.
    pub max_hinge_deg: f32,
    #[serde(skip)]
    pivot0: Vector,
}

impl Success {
    /// Starts following `task` on `object`.
    pub fn new(task: PaperTask, p: &Physics, object: &Object) -> Success {
        Success {
            task,
            since: None,
            achieved_at_tick: None,
            last: Measures::default(),
            at_achievement: None,
            holds_at_end: false,
            max_tilt_deg: 0.0,
            max_clearance_m: 0.0,
            max_hinge_deg: 0.0,
            pivot0: object.world_point(p, SCALE_PIVOT),
        }
    }

    /// Measures the object now.
    pub fn measure(&self, p: &Physics, o: &Object) -> Measures {
        let pivot = o.world_point(p, SCALE_PIVOT);
        Measures {
            tilt_deg: o.tilt_deg(p),
            speed_mps: p.bodies[o.bodies[0]].linvel().length(),
            pivot_shift_m: Vector::new(pivot.x - self.pivot0.x, pivot.y - self.pivot0.y, 0.0)
                .length(),
            clearance_m: o.lowest_z(p) - o.support_z_m,
            hinge_deg: o.hinge_deg(p).unwrap_or(0.0),
        }
    }

    fn holds(&self, m: &Measures) -> bool {
        match self.task {
            PaperTask::Task1 => m.tilt_deg >= 75.0 && m.speed_mps < 0.05,
            PaperTask::Task2 => {
                m.tilt_deg >= 75.0 && m.pivot_shift_m <= PIVOT_SLIDE_M && m.speed_mps < 0.05
            }
            PaperTask::Task3 => m.clearance_m >= 0.02 && m.tilt_deg <= 15.0,
            PaperTask::Task4 => m.hinge_deg >= 30.0,
        }
    }

    /// Updates with tick `tick`.
    pub fn update(&mut self, p: &Physics, o: &Object, tick: u64) {
        let m = self.measure(p, o);
        self.max_tilt_deg = self.max_tilt_deg.max(m.tilt_deg);
        self.max_clearance_m = self.max_clearance_m.max(m.clearance_m);
        self.max_hinge_deg = self.max_hinge_deg.max(m.hinge_deg);
        self.last = m;
        self.holds_at_end = self.holds(&m);
        if self.holds_at_end {
            let since = *self.since.get_or_insert(tick);
            if self.achieved_at_tick.is_none() && tick + 1 - since >= HOLD_TICKS {
                self.achieved_at_tick = Some(tick);
                self.at_achievement = Some(m);
            }
        } else {
            self.since = None;
        }
    }

    /// Whether the task succeeded: the predicate was reached, held for
    /// [`HOLD_TICKS`], and still holds at the end of the run (a scale lifted and then
    /// dropped is a failure).
    pub fn succeeded(&self) -> bool {
        self.achieved_at_tick.is_some() && self.holds_at_end
    }
}

/// A robot's base interpenetrating something it must not touch.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Collision {
    /// Tick.
    pub tick: u64,
    /// The robot.
    pub robot: String,
    /// What it hit.
    pub with: String,
}
