//! The start gate: before the first tick, the world shows every controller tick 0's
//! sensors until each one is ready (or standing by as a spare), so every robot starts
//! on the same tick however long the processes took to come up.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use manyhands_basic_nodes::PortError;
use manyhands_basic_nodes::payload::{GATE_TICK, Stamp, clock_state, hold_reason};

use super::RunConfig;
use super::breakpoint::WorldClockPorts;
use super::link::Link;
use crate::sim::World;

/// How long the gate waits for answers between two showings of the frames.
const SHOW_EVERY: Duration = Duration::from_millis(20);

/// Holds every robot `starting` and shows the gate frames until every controller is
/// ready or dead (or `stop`); then lifts the holds of the live ones. Fails naming the
/// robots without a ready controller after the start timeout. The world's clock says
/// `starting` meanwhile, and takes breakpoints.
pub(super) fn open(
    link: &mut Link<'_>,
    world: &mut World,
    world_clock: &mut WorldClockPorts,
    cfg: &RunConfig,
    stop: &AtomicBool,
) -> Result<(), PortError> {
    let (clock, timeout, run) = (cfg.wall.as_ref(), cfg.start_timeout, &cfg.run);
    let gate = clock.now();
    // Sensed once: sensing draws sensor noise, and how long the gate lasts must not
    // change the run. The frames say `starting`: controllers answer them with flags
    // only, and take the first real tick as their first.
    for i in 0..link.robots.len() {
        link.set_hold(world, i, hold_reason::STARTING);
    }
    let mut frames = world.sense();
    for f in &mut frames {
        f.stamp = Stamp {
            tick: GATE_TICK,
            time_ns: 0,
        };
    }
    loop {
        world_clock.serve(world, clock_state::STARTING)?;
        link.publish(&frames)?;
        link.wait(SHOW_EVERY)?;
        link.poll(world.tick)?;
        // A controller that died at the gate does not hold the others back: its
        // robot holds, as after any death.
        link.reap(world, false)?;
        let waited = clock.now().saturating_duration_since(gate);
        if link.robots.iter().all(|l| l.ready_or_dead()) || stop.load(Ordering::Relaxed) {
            let flags: Vec<u32> = link.robots.iter().map(|l| l.flags).collect();
            tracing::info!(%run, waited_ms = waited.as_millis() as u64, ?flags, "every controller ready: first tick");
            break;
        }
        if waited > timeout {
            let missing: Vec<&str> = world
                .robots
                .iter()
                .zip(&link.robots)
                .filter(|(_, l)| !l.ready_or_dead())
                .map(|(r, _)| r.id.as_str())
                .collect();
            return Err(PortError::Io {
                what: "start".into(),
                reason: format!(
                    "no ready controller within {timeout:?} for: {}",
                    missing.join(", ")
                ),
            });
        }
    }
    for i in 0..link.robots.len() {
        if !link.robots[i].dead {
            link.set_hold(world, i, hold_reason::NONE);
        }
    }
    Ok(())
}
