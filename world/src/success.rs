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
    /// The tick at which the task came undone: the first at which the predicate
    /// stopped holding after it was achieved (`None` when it never was, or never
    /// stopped holding since).
    pub fell_at_tick: Option<u64>,
    /// The last tick at which the predicate stopped holding, achieved or not.
    #[serde(skip)]
    last_fall_tick: Option<u64>,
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
            fell_at_tick: None,
            last_fall_tick: None,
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
        conditions(self.task, m).iter().all(|c| c.holds)
    }

    /// The predicate's conditions, measured at the end (the last update).
    pub fn conditions(&self) -> Vec<Condition> {
        conditions(self.task, &self.last)
    }

    /// Why the task failed, in words, or `None` when it succeeded: the conditions
    /// that do not hold at the end with their values, and when the predicate stopped
    /// holding (or that it never held, or not for long enough).
    pub fn why_not(&self) -> Option<String> {
        if self.succeeded() {
            return None;
        }
        let s = |tick: u64| tick as f64 * crate::sim::DT_S as f64;
        let failing: Vec<String> = self
            .conditions()
            .iter()
            .filter(|c| !c.holds)
            .map(|c| c.words(self.best(c.measure)))
            .collect();
        let at_end = if failing.is_empty() {
            String::new()
        } else {
            failing.join("; ")
        };
        Some(
            match (
                self.achieved_at_tick,
                self.fell_at_tick.or(self.last_fall_tick),
                self.since,
            ) {
                (Some(done), Some(fell), _) => format!(
                    "{at_end}; it held from {:.2} s and stopped holding at {:.2} s",
                    s(done + 1 - HOLD_TICKS),
                    s(fell)
                ),
                (None, _, Some(since)) => format!(
                    "the task's conditions held only from {:.2} s to the end, under the {:.1} s they must",
                    s(since),
                    s(HOLD_TICKS)
                ),
                (None, Some(fell), None) => format!(
                    "{at_end}; it held for less than {:.1} s, last until {:.2} s",
                    s(HOLD_TICKS),
                    s(fell)
                ),
                _ => format!("{at_end}; it never held"),
            },
        )
    }

    /// The best value a measure reached over the run, when it is tracked.
    fn best(&self, measure: &str) -> Option<f32> {
        match measure {
            "tilt_deg" => Some(self.max_tilt_deg),
            "clearance_m" => Some(self.max_clearance_m),
            "hinge_deg" => Some(self.max_hinge_deg),
            _ => None,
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
        } else if self.since.take().is_some() {
            self.last_fall_tick = Some(tick);
            if self.achieved_at_tick.is_some() && self.fell_at_tick.is_none() {
                self.fell_at_tick = Some(tick);
            }
        }
    }

    /// Whether the task succeeded: the predicate was reached, held for
    /// [`HOLD_TICKS`], and still holds at the end of the run (a scale lifted and then
    /// dropped is a failure).
    pub fn succeeded(&self) -> bool {
        self.achieved_at_tick.is_some() && self.holds_at_end
    }
}

/// One named condition of a task's predicate, measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Condition {
    /// What must be true, in words: "the chair's hinge is open ≥ 30°".
    pub what: &'static str,
    /// The measure it reads ([`Measures`]' field).
    pub measure: &'static str,
    /// Its value, in the measure's unit.
    pub value: f32,
    /// The bound it is compared with, in the same unit.
    pub bound: f32,
    /// `true` when the value must be at least the bound, `false` at most (below,
    /// for a speed).
    pub at_least: bool,
    /// Whether it holds.
    pub holds: bool,
}

impl Condition {
    fn new(
        what: &'static str,
        measure: &'static str,
        value: f32,
        bound: f32,
        at_least: bool,
    ) -> Self {
        let holds = if at_least {
            value >= bound
        } else if measure == "speed_mps" {
            value < bound
        } else {
            value <= bound
        };
        Condition {
            what,
            measure,
            value,
            bound,
            at_least,
            holds,
        }
    }

    /// The value for people, in the unit a person reads it in.
    fn shown(&self, v: f32) -> String {
        match self.measure {
            "tilt_deg" | "hinge_deg" => format!("{v:.1}°"),
            "speed_mps" => format!("{:.1} cm/s", v * 100.0),
            _ => format!("{:.1} cm", v * 100.0),
        }
    }

    /// "the chair's hinge is open ≥ 30°: 0.0° at the end (34.4° at most)".
    pub fn words(&self, best: Option<f32>) -> String {
        let best = best
            .filter(|_| self.at_least)
            .map(|b| format!(" ({} at most)", self.shown(b)))
            .unwrap_or_default();
        format!("{}: {} at the end{best}", self.what, self.shown(self.value))
    }
}

/// The conditions of `task`'s predicate on the measures `m`.
pub fn conditions(task: PaperTask, m: &Measures) -> Vec<Condition> {
    let c = Condition::new;
    let at_rest = c(
        "the object is at rest (under 5 cm/s)",
        "speed_mps",
        m.speed_mps,
        0.05,
        false,
    );
    match task {
        PaperTask::Task1 => vec![
            c(
                "the briefcase is tilted ≥ 75° from lying flat",
                "tilt_deg",
                m.tilt_deg,
                75.0,
                true,
            ),
            at_rest,
        ],
        PaperTask::Task2 => vec![
            c(
                "the scale is tilted ≥ 75° from lying flat",
                "tilt_deg",
                m.tilt_deg,
                75.0,
                true,
            ),
            c(
                "the scale's pivot edge moved ≤ 8 cm",
                "pivot_shift_m",
                m.pivot_shift_m,
                PIVOT_SLIDE_M,
                false,
            ),
            at_rest,
        ],
        PaperTask::Task3 => vec![
            c(
                "the scale is ≥ 2 cm clear of the table",
                "clearance_m",
                m.clearance_m,
                0.02,
                true,
            ),
            c(
                "the scale is level within 15°",
                "tilt_deg",
                m.tilt_deg,
                15.0,
                false,
            ),
        ],
        PaperTask::Task4 => vec![c(
            "the chair's hinge is open ≥ 30°",
            "hinge_deg",
            m.hinge_deg,
            30.0,
            true,
        )],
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_conditions_are_the_predicate_and_name_what_failed() {
        let open = Measures {
            hinge_deg: 34.0,
            ..Default::default()
        };
        let shut = Measures {
            hinge_deg: 12.5,
            ..Default::default()
        };
        let c = conditions(PaperTask::Task4, &open);
        assert!(c.iter().all(|c| c.holds), "{c:?}");
        let c = conditions(PaperTask::Task4, &shut);
        assert!(!c[0].holds);
        assert_eq!(
            c[0].words(Some(34.4)),
            "the chair's hinge is open ≥ 30°: 12.5° at the end (34.4° at most)"
        );
        // Task 3: clear of the table but tipped.
        let tipped = Measures {
            clearance_m: 0.05,
            tilt_deg: 20.0,
            ..Default::default()
        };
        let c = conditions(PaperTask::Task3, &tipped);
        let failing: Vec<&str> = c.iter().filter(|c| !c.holds).map(|c| c.what).collect();
        assert_eq!(failing, ["the scale is level within 15°"]);
        assert_eq!(
            c[0].words(None),
            "the scale is ≥ 2 cm clear of the table: 5.0 cm at the end"
        );
        // A speed is "under" its bound: 5 cm/s is not at rest.
        let moving = Measures {
            tilt_deg: 80.0,
            speed_mps: 0.05,
            ..Default::default()
        };
        assert!(!conditions(PaperTask::Task1, &moving)[1].holds);
    }
}
