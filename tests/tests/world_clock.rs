//! The world's clock and its breakpoints, this test as the supervisor: the world
//! paused at exactly the tick of a robot time in lockstep and paced runs, standing
//! still while paused (a controller killed meanwhile found dead), released or timing
//! out, and reached from outside the network namespace the world runs in.

use std::process::Command;
use std::time::{Duration, Instant};

use serde_json::json;

use manyhands_basic_nodes::clock::WorldClock;
use manyhands_tests::wait_for;
use manyhands_tests::world::{Sim, scale_lifting_states};

/// How long the tests give the world's clock to answer a request.
const ANSWER: Duration = Duration::from_secs(30);

/// Over `window`, the world's clock stays at `at`: a paused world does not advance.
fn stays_paused(clock: &WorldClock, at: (u64, u64), window: Duration) {
    let until = Instant::now() + window;
    let mut looks = 0;
    while Instant::now() < until {
        assert_eq!(
            clock.paused().expect("clock"),
            Some(at),
            "paused where it stopped"
        );
        looks += 1;
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(looks > 5, "looked at the clock while paused");
}

/// The world of task 3 with both lift robots lifting the scale, started with
/// breakpoints at `at_ns` set before any controller is ready.
fn paused_scale_world(name: &str, world_args: &[&str], at_ns: &[u64]) -> (Sim, WorldClock) {
    paused_scale_world_in(None, name, world_args, at_ns)
}

/// The same, the world in network namespace `netns` if given.
fn paused_scale_world_in(
    netns: Option<&str>,
    name: &str,
    world_args: &[&str],
    at_ns: &[u64],
) -> (Sim, WorldClock) {
    let mut sim = Sim::world_in(netns, name, &["--task", "task3"], world_args);
    let clock = WorldClock::open(&sim.run).expect("the world's clock");
    for &t in at_ns {
        clock
            .pause_at(t, ANSWER)
            .expect("the world takes the breakpoint");
    }
    assert_eq!(
        clock.pending().expect("pending"),
        at_ns,
        "every breakpoint pending"
    );
    assert_eq!(
        clock.now().expect("clock"),
        Some((0, 0)),
        "at the start gate"
    );
    let states = scale_lifting_states();
    sim.controllers(&[("lift-1", 0.20, states.clone()), ("lift-2", 0.20, states)]);
    (sim, clock)
}

#[test]
fn a_breakpoint_pauses_the_lockstep_world_at_its_robot_time() {
    let (mut sim, clock) = paused_scale_world("bplock", &[], &[500_000_000, 25_000_000_000]);
    let at = clock
        .wait_paused(Duration::from_secs(60))
        .expect("paused")
        .expect("before the end");
    assert_eq!(at, (50, 500_000_000), "paused at the tick of 0.5 s");
    assert_eq!(clock.pending().expect("pending"), [25_000_000_000]);
    // The fault, injected while the world waits: a controller killed. The world
    // keeps watching its controllers while paused.
    let _ = sim.scripts[1].child().kill();
    sim.scripts[1].wait_timeout(Duration::from_secs(10));
    stays_paused(&clock, at, Duration::from_millis(300));
    assert_eq!(clock.release(ANSWER).expect("released"), Some(at));
    assert_eq!(clock.release(ANSWER).expect("nothing to release"), None);
    wait_for(ANSWER, "the world to go on", || {
        clock.now().ok().flatten().filter(|&(tick, _)| tick > 50)
    });
    drop(clock);
    let (r, _, _dir) = sim.finish();
    assert_eq!(
        r["stopped"], "maximum simulated time reached",
        "the run went on to its end"
    );
    let fired = &r["breakpoints"]["fired"];
    assert_eq!(fired.as_array().map(Vec::len), Some(1), "{fired:#}");
    assert_eq!(fired[0]["tick"], 50);
    assert_eq!(fired[0]["at_s"], 0.5);
    assert_eq!(fired[0]["outcome"], "released");
    assert_eq!(
        r["breakpoints"]["pending_s"],
        json!([25.0]),
        "never reached"
    );
    let holds = r["robots"][1]["holds"].as_array().expect("holds");
    assert!(
        holds
            .iter()
            .any(|h| h["reason"] == "controller dead" && h["from_tick"] == 50),
        "the controller killed during the pause was found dead at the pause's tick: {holds:#?}"
    );
}

#[test]
fn a_breakpoint_pauses_the_paced_world_and_one_nobody_releases_times_out() {
    let rtf = 4.0;
    let (sim, clock) = paused_scale_world(
        "bppaced",
        &[
            "--clock",
            "paced",
            "--rtf",
            "4",
            "--breakpoint-timeout-s",
            "1",
        ],
        &[500_000_000, 1_000_000_000],
    );
    let at = clock
        .wait_paused(Duration::from_secs(60))
        .expect("paused")
        .expect("before the end");
    assert_eq!(at, (50, 500_000_000), "paused at the tick of 0.5 s");
    stays_paused(&clock, at, Duration::from_millis(300));
    assert_eq!(clock.release(ANSWER).expect("released"), Some(at));
    let second = clock
        .wait_paused(Duration::from_secs(60))
        .expect("paused again")
        .expect("before the end");
    assert_eq!(second, (100, 1_000_000_000), "paused at the tick of 1 s");
    // Not released: the world goes on by itself after its breakpoint timeout.
    wait_for(ANSWER, "the world to go on by itself", || {
        clock.now().ok().flatten().filter(|&(tick, _)| tick > 100)
    });
    let timed_out = clock.sample().expect("clock").expect("a sample").timed_out;
    assert_eq!(timed_out, 1, "the clock says a pause timed out");
    drop(clock);
    let (r, _, _dir) = sim.finish();
    assert_eq!(
        r["stopped"], "maximum simulated time reached",
        "the run went on to its end"
    );
    let fired = r["breakpoints"]["fired"].as_array().expect("fired").clone();
    assert_eq!(fired.len(), 2, "{fired:#?}");
    assert_eq!(fired[0]["outcome"], "released");
    assert_eq!(fired[1]["tick"], 100);
    assert_eq!(fired[1]["outcome"], "timed out");
    assert!(fired[1]["paused_s"].as_f64() >= Some(1.0), "{:#}", fired[1]);
    // Pacing counts from each release: the world did not race to make up the pauses.
    let achieved = r["timing"]["real_time_factor"].as_f64().expect("rtf");
    assert!(
        achieved <= rtf * 1.005,
        "no faster than the real-time factor after the pauses: {achieved}"
    );
    assert_eq!(
        r["success"], true,
        "the pauses did not spoil the lift: {:#}",
        r["predicate"]
    );
}

/// A network namespace, deleted on drop.
struct Netns(String);

impl Netns {
    /// Makes namespace `name`, or says why it cannot (no root, no `ip`).
    fn make(name: &str) -> Result<Netns, String> {
        let o = Command::new("ip")
            .args(["netns", "add", name])
            .output()
            .map_err(|e| format!("ip: {e}"))?;
        if !o.status.success() {
            return Err(String::from_utf8_lossy(&o.stderr).trim().to_string());
        }
        Ok(Netns(name.to_string()))
    }
}

impl Drop for Netns {
    fn drop(&mut self) {
        let _ = Command::new("ip").args(["netns", "del", &self.0]).output();
    }
}

#[test]
fn the_worlds_clock_reaches_a_world_in_another_network_namespace() {
    let ns = match Netns::make(&format!("mh{}clk", std::process::id())) {
        Ok(ns) => ns,
        Err(why) => {
            eprintln!("skipped: cannot make a network namespace: {why}");
            return;
        }
    };
    // The world in its namespace; its controllers and this test (the supervisor)
    // outside: iceoryx2 goes through /dev/shm and /tmp, which namespaces share.
    let (sim, clock) = paused_scale_world_in(Some(&ns.0), "bpnetns", &[], &[500_000_000]);
    let at = clock
        .wait_paused(Duration::from_secs(60))
        .expect("paused")
        .expect("before the end");
    assert_eq!(at, (50, 500_000_000));
    assert_eq!(clock.release(ANSWER).expect("released"), Some(at));
    drop(clock);
    let (r, _, _dir) = sim.finish();
    assert_eq!(r["breakpoints"]["fired"][0]["outcome"], "released");
    assert_eq!(r["stopped"], "maximum simulated time reached");
}
