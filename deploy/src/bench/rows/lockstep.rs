//! Lockstep simulation: ticks/s, real-time factor, physics and IPC shares of the
//! four paper tasks (real runs as processes, the median of several), and the
//! world's physics alone with 1, 3, 8 and 32 robots standing in task 1's scene (in
//! this process, no agents).

use std::time::Instant;

use anyhow::Result;
use serde::Serialize;

use manyhands_shared::PaperTask;

use super::{Line, fmt};
use crate::bench::runs::PaperRun;
use crate::bench::target::{Judged, Target};

/// The row's key.
pub const NAME: &str = "lockstep";

/// Issue 17, item 3: each paper task at least 100 times real time.
pub const TARGET: Target = Target::at_least(100.0, "× real time");

/// Robots standing in the physics-only cases.
pub const PHYSICS_ROBOTS: [usize; 4] = [1, 3, 8, 32];

/// A paper task's run.
#[derive(Debug, Clone, Serialize)]
pub struct Task {
    /// The task.
    pub task: String,
    /// Its robots.
    pub robots: usize,
    /// Ticks per wall second.
    pub ticks_per_s: Option<f64>,
    /// Simulated seconds per wall second.
    pub real_time_factor: Option<f64>,
    /// Share of tick time in physics.
    pub physics_share: Option<f64>,
    /// Share of tick time in IPC and agents.
    pub ipc_share: Option<f64>,
    /// Whether every run succeeded.
    pub success: bool,
    /// Every run's real-time factor, in the order they ran.
    pub runs_real_time_factor: Vec<Option<f64>>,
}

/// The physics alone.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Physics {
    /// Robots standing.
    pub robots: usize,
    /// Ticks per wall second.
    pub ticks_per_s: f64,
    /// Simulated seconds per wall second.
    pub real_time_factor: f64,
}

/// The row.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// The target of every paper task.
    pub target: Target,
    /// The paper tasks.
    pub tasks: Vec<Task>,
    /// The physics alone.
    pub physics_only: Vec<Physics>,
    /// What the physics-only figures are.
    pub note: &'static str,
}

/// The row, from the paper runs (per task, its runs) and `ticks` of physics per
/// case. A task's figures are those of its run of median real-time factor (the
/// lower of the two middle ones for an even count; a run without one counts as
/// slowest).
pub fn measure(runs: &[Vec<PaperRun>], ticks: u64) -> Result<Row> {
    let tasks = runs
        .iter()
        .filter_map(|task_runs| {
            let r = median_run(task_runs)?;
            let x = r.timing();
            Some(Task {
                task: r.task.clone(),
                robots: r.robots.len(),
                ticks_per_s: x.ticks_per_s,
                real_time_factor: x.real_time_factor,
                physics_share: x.physics_share,
                ipc_share: x.ipc_share,
                success: task_runs.iter().all(|r| r.success),
                runs_real_time_factor: task_runs
                    .iter()
                    .map(|r| r.timing().real_time_factor)
                    .collect(),
            })
        })
        .collect();
    let physics_only = PHYSICS_ROBOTS
        .iter()
        .map(|&n| physics(n, ticks))
        .collect::<Result<_>>()?;
    Ok(Row {
        target: TARGET,
        tasks,
        physics_only,
        note: "physics_only: the world stepping task 1's scene with N robots standing, no agents (in process)",
    })
}

/// The run of median real-time factor (None: no runs).
fn median_run(runs: &[PaperRun]) -> Option<&PaperRun> {
    let mut sorted: Vec<&PaperRun> = runs.iter().collect();
    let rtf = |r: &PaperRun| r.timing().real_time_factor.unwrap_or(f64::NEG_INFINITY);
    sorted.sort_by(|a, b| rtf(a).total_cmp(&rtf(b)));
    let n = sorted.len();
    sorted.get(n.saturating_sub(1) / 2).copied()
}

/// `ticks` of task 1's scene with `n` robots standing in a row behind the first.
fn physics(n: usize, ticks: u64) -> Result<Physics> {
    let mut scene = manyhands_world::Scene::paper(PaperTask::Task1, false);
    let proto = scene.robot[0].clone();
    scene.robot.clear();
    for i in 0..n {
        let mut r = proto.clone();
        r.id = format!("lift-{}", i + 1);
        // A row of robots behind the first, 0.5 m apart.
        r.pose_m[1] = proto.pose_m[1] + (i as f64 - (n as f64 - 1.0) / 2.0) * 0.5;
        r.pose_m[0] = proto.pose_m[0] - 0.5;
        scene.robot.push(r);
    }
    let catalog = scene.catalog();
    let mut world =
        manyhands_world::World::new(scene, &catalog, 1, 1.0).map_err(|e| anyhow::anyhow!("{e}"))?;
    let t = Instant::now();
    for _ in 0..ticks {
        let _ = world.sense();
        world.step();
    }
    let s = t.elapsed().as_secs_f64();
    Ok(Physics {
        robots: n,
        ticks_per_s: ticks as f64 / s,
        real_time_factor: ticks as f64 * f64::from(manyhands_world::sim::DT_S) / s,
    })
}

/// " (median of 3: a, b, c)" for more than one run, nothing for one.
fn of_runs(rtfs: &[Option<f64>]) -> String {
    if rtfs.len() < 2 {
        return String::new();
    }
    let each: Vec<String> = rtfs.iter().map(|&x| fmt(x, 1)).collect();
    format!(" (median of {}: {})", rtfs.len(), each.join(", "))
}

impl Row {
    /// Its lines: one per paper task, one per physics-only case.
    pub fn lines(&self) -> Vec<Line> {
        let pct = |x: Option<f64>| fmt(x.map(|v| v * 100.0), 0);
        let mut out: Vec<Line> = self
            .tasks
            .iter()
            .map(|t| {
                Line::plain(
                    format!("lockstep {} ({} robots)", t.task, t.robots),
                    format!(
                        "{} ticks/s, RTF {}{}; physics {} %, IPC+agents {} %{}",
                        fmt(t.ticks_per_s, 0),
                        fmt(t.real_time_factor, 1),
                        of_runs(&t.runs_real_time_factor),
                        pct(t.physics_share),
                        pct(t.ipc_share),
                        if t.success { "" } else { " (a run failed)" }
                    ),
                )
                .against("real time")
                .judged(Judged::new(
                    NAME,
                    format!("{}: real-time factor", t.task),
                    t.real_time_factor,
                    None,
                    self.target,
                ))
            })
            .collect();
        out.extend(self.physics_only.iter().map(|p| {
            Line::plain(
                format!("physics only, {} robots (no agents)", p.robots),
                format!(
                    "{:.0} ticks/s, RTF {:.1}",
                    p.ticks_per_s, p.real_time_factor
                ),
            )
            .against("real time")
        }));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(rtf: Option<f64>) -> PaperRun {
        let timing = match rtf {
            Some(x) => serde_json::json!({ "real_time_factor": x }),
            None => serde_json::json!({}),
        };
        serde_json::from_value(serde_json::json!({ "world": { "timing": timing } }))
            .expect("a result")
    }

    fn median_of(rtfs: &[Option<f64>]) -> Option<Option<f64>> {
        let runs: Vec<PaperRun> = rtfs.iter().map(|&x| run(x)).collect();
        median_run(&runs).map(|r| r.timing().real_time_factor)
    }

    #[test]
    fn a_task_is_judged_on_its_median_run_and_a_run_without_a_figure_is_slowest() {
        assert_eq!(
            median_of(&[Some(120.0), Some(90.0), Some(101.0)]),
            Some(Some(101.0))
        );
        assert_eq!(
            median_of(&[Some(120.0), None, Some(90.0)]),
            Some(Some(90.0))
        );
        assert_eq!(median_of(&[Some(100.0), Some(80.0)]), Some(Some(80.0)));
        assert_eq!(median_of(&[None]), Some(None));
        assert_eq!(median_of(&[]), None);
    }

    #[test]
    fn several_runs_are_listed_and_one_is_not() {
        assert_eq!(
            of_runs(&[Some(88.06), None, Some(110.3)]),
            " (median of 3: 88.1, –, 110.3)"
        );
        assert_eq!(of_runs(&[Some(88.0)]), "");
    }
}
