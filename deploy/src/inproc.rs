//! Running a fleet program against the simulated world inside one process: the
//! master's coordinator, each robot's behavior executor and the world, stepped
//! together. No transport: this is the quick way to see what a program does to the
//! physics (and the baseline the benchmarks compare the real processes with).

use std::sync::Arc;

use serde::Serialize;

use manyhands_agent::behavior::{Progress, Site, StateRun};
use manyhands_basic_nodes::payload::{CommandFrame, hold_reason};
use manyhands_master::coordinator::Coordinator;
use manyhands_shared::program::FleetProgram;
use manyhands_world::{Scene, World};

/// A state as it ran.
#[derive(Debug, Clone, Serialize)]
pub struct StateSpanRun {
    /// Robot id.
    pub robot: String,
    /// State name.
    pub state: String,
    /// First tick.
    pub start_tick: u64,
    /// Tick it completed (or faulted).
    pub end_tick: Option<u64>,
    /// How it ended.
    pub outcome: String,
}

/// What an in-process run did.
#[derive(Debug, Clone, Serialize)]
pub struct Outcome {
    /// The world's predicate held.
    pub success: bool,
    /// Every robot finished its program.
    pub complete: bool,
    /// Ticks simulated.
    pub ticks: u64,
    /// The states, in start order.
    pub states: Vec<StateSpanRun>,
    /// Faults (timeouts), as text.
    pub faults: Vec<String>,
    /// The predicate's tracker.
    pub success_detail: manyhands_world::success::Success,
    /// Grip events.
    pub grips: Vec<manyhands_world::grasp::GripEvent>,
    /// Collisions.
    pub collisions: Vec<manyhands_world::success::Collision>,
    /// Whether an object was dropped.
    pub dropped: bool,
    /// Trajectory digest.
    pub digest: String,
}

/// Runs `program` in `scene` for at most `max_ticks`, plus 1.5 s after the programs end.
pub fn run(
    program: Arc<FleetProgram>,
    scene: Scene,
    seed: u64,
    noise: f32,
    max_ticks: u64,
) -> anyhow::Result<(Outcome, World)> {
    let catalog = scene.catalog();
    let mut world = World::new(scene, &catalog, seed, noise)?;
    let mut coord = Coordinator::new(program.clone());
    let n = program.robots.len();
    let slot: Vec<usize> = program
        .robots
        .iter()
        .map(|r| {
            world
                .robot_index(&r.id)
                .ok_or_else(|| anyhow::anyhow!("the scene has no robot {}", r.id))
        })
        .collect::<Result<_, _>>()?;
    for i in 0..world.robots.len() {
        world.set_hold(i, hold_reason::NONE);
    }
    let mut runs: Vec<Option<(u16, StateRun, u64)>> = vec![None; n];
    let mut states = Vec::new();
    let mut faults = Vec::new();
    let mut ended_at: Option<u64> = None;
    loop {
        for g in coord.grants() {
            let r = g.robot as usize;
            let st = program.machines[r].states[g.state as usize].clone();
            let robot = &world.robots[slot[r]];
            let site = Site {
                grasp_height_m: robot.grasp_height_m,
                has_lift: robot.spec.has_lift(),
                lift_travel_m: robot.spec.lift_travel_m() as f32,
            };
            let start = world.tick + (g.delay_ms as u64) / 10;
            states.push(StateSpanRun {
                robot: program.robots[r].id.clone(),
                state: st.name.clone(),
                start_tick: start,
                end_tick: None,
                outcome: "running".into(),
            });
            runs[r] = Some((g.state, StateRun::new(st, site), start));
        }
        let frames = world.sense();
        let mut finished = Vec::new();
        for r in 0..n {
            let frame = &frames[slot[r]];
            let cmd = match &mut runs[r] {
                Some((s, run, start)) if world.tick >= *start => {
                    let (cmd, progress) = run.tick(frame);
                    match progress {
                        Progress::StateDone => finished.push((r, *s, "completed".to_string())),
                        Progress::TimedOut { step, event } => finished.push((
                            r,
                            *s,
                            format!("timed out in step {step} waiting for {event}"),
                        )),
                        _ => {}
                    }
                    cmd
                }
                _ => StateRun::hold(frame.stamp()),
            };
            world.command(slot[r], &cmd);
        }
        for (r, s, how) in finished {
            runs[r] = None;
            if let Some(span) = states
                .iter_mut()
                .rev()
                .find(|x| x.robot == program.robots[r].id && x.end_tick.is_none())
            {
                span.end_tick = Some(world.tick);
                span.outcome = how.clone();
            }
            if how == "completed" {
                coord.finish(r as u16, s)?;
            } else {
                faults.push(format!(
                    "{} {:?}: {how}",
                    program.robots[r].id, program.machines[r].states[s as usize].name
                ));
            }
        }
        let _ = CommandFrame::default();
        world.step();
        let quiet = runs.iter().all(Option::is_none);
        if ended_at.is_none() && (coord.complete() || (!faults.is_empty() && quiet)) {
            ended_at = Some(world.tick);
        }
        if let Some(e) = ended_at
            && world.tick >= e + 150
        {
            break;
        }
        if world.tick >= max_ticks {
            break;
        }
    }
    let outcome = Outcome {
        success: world.success.succeeded(),
        complete: coord.complete(),
        ticks: world.tick,
        states,
        faults,
        success_detail: world.success.clone(),
        grips: world.grip_events.clone(),
        collisions: world.collisions.clone(),
        dropped: world.dropped(),
        digest: world.digest(),
    };
    Ok((outcome, world))
}
