//! Telling when a robot's controller died, from the run's iceoryx2 node list.
//!
//! An agent process has two nodes: its own (`agent-<robot>`) and its waker's
//! (`waker-<robot>`, used only by the agent's own services). A controller died when
//!
//! - a node of it is listed dead — one it saw alive, or any while none is alive;
//! - a node of it that the world saw alive is missing from two looks in a row
//!   (iceoryx2 removes a dead node when any process opens a service the node used,
//!   so the world may never see it listed dead; a single miss could be a list read
//!   while files change);
//! - it answered the world but neither of its nodes was ever seen, and none is there
//!   on two looks in a row (it died within milliseconds of starting, before the
//!   world looked).
//!
//! Nodes are told apart by their unique ids, not their names: a restarted agent
//! reuses its names. A list with unreadable nodes (state or name) tells deaths only
//! by nodes listed dead, and a controller that said it is done may leave (its robot
//! then holds as finished). A death missed here is still caught once ticks run: a
//! controller silent for 10 ticks leaves its robot holding.

use std::collections::BTreeSet;

use manyhands_basic_nodes::config::Census;

/// What the world knows of one robot's controller processes.
#[derive(Debug, Clone)]
pub struct Watch {
    agent: String,
    waker: String,
    /// Ids of its nodes alive at the last look.
    known: Vec<u128>,
    /// Ids of its dead nodes already taken into account.
    handled: BTreeSet<u128>,
    /// The last look found a node of it missing (`known` was kept).
    missing: bool,
}

impl Watch {
    /// Watches the controller whose nodes are named `agent` and `waker`.
    pub fn new(agent: &str, waker: &str) -> Watch {
        Watch {
            agent: agent.to_string(),
            waker: waker.to_string(),
            known: Vec::new(),
            handled: BTreeSet::new(),
            missing: false,
        }
    }

    fn mine(&self, name: &str) -> bool {
        name == self.agent || name == self.waker
    }

    /// Takes one look at the node list. `attached`: the controller answered since it
    /// last died; `done`: it said it is done. True when it died since the last look.
    pub fn look(&mut self, c: &Census, attached: bool, done: bool) -> bool {
        let alive: Vec<u128> = c
            .alive
            .iter()
            .filter(|(n, _)| self.mine(n))
            .map(|(_, id)| *id)
            .collect();
        let newly_dead: Vec<u128> = c
            .dead
            .iter()
            .filter(|(n, id)| self.mine(n) && !self.handled.contains(id))
            .map(|(_, id)| *id)
            .collect();
        self.handled.extend(&newly_dead);
        let listed_dead = self.known.iter().any(|id| newly_dead.contains(id))
            || (!newly_dead.is_empty() && alive.is_empty());
        if done || listed_dead {
            self.known = alive;
            self.missing = false;
            return !done;
        }
        if c.unreadable > 0 {
            return false;
        }
        let missing = self.known.iter().any(|id| !alive.contains(id))
            || (attached && self.known.is_empty() && alive.is_empty());
        if missing && !self.missing {
            // Look again before deciding, with what was known.
            self.missing = true;
            return false;
        }
        self.known = alive;
        self.missing = false;
        missing
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn census(alive: &[(&str, u128)], dead: &[(&str, u128)]) -> Census {
        let own = |v: &[(&str, u128)]| v.iter().map(|(n, i)| (n.to_string(), *i)).collect();
        Census {
            alive: own(alive),
            dead: own(dead),
            unreadable: 0,
        }
    }

    fn watch() -> Watch {
        Watch::new("agent-a", "waker-a")
    }

    #[test]
    fn a_node_seen_alive_then_missing_twice_is_a_death_once() {
        let mut w = watch();
        assert!(!w.look(&census(&[("agent-a", 1), ("waker-a", 2)], &[]), true, false));
        assert!(
            !w.look(&census(&[], &[]), true, false),
            "missing once: look again"
        );
        assert!(
            w.look(&census(&[], &[]), true, false),
            "removed before listed dead"
        );
        assert!(!w.look(&census(&[], &[]), false, false), "told once");
        assert!(!w.look(&census(&[], &[]), false, false), "told once");
    }

    #[test]
    fn a_node_missing_from_one_look_only_is_alive() {
        let mut w = watch();
        assert!(!w.look(&census(&[("agent-a", 1)], &[]), true, false));
        assert!(!w.look(&census(&[], &[]), true, false));
        assert!(!w.look(&census(&[("agent-a", 1)], &[]), true, false));
        assert!(
            !w.look(&census(&[], &[]), true, false),
            "a new miss starts over"
        );
    }

    #[test]
    fn a_known_node_listed_dead_is_a_death_at_once() {
        let mut w = watch();
        assert!(!w.look(&census(&[("agent-a", 1), ("waker-a", 2)], &[]), true, false));
        assert!(w.look(&census(&[("agent-a", 1)], &[("waker-a", 2)]), true, false));
    }

    #[test]
    fn a_dead_listed_node_is_a_death_even_if_never_seen() {
        let mut w = watch();
        assert!(w.look(&census(&[], &[("waker-a", 2)]), false, false));
        assert!(
            !w.look(&census(&[], &[("waker-a", 2)]), false, false),
            "a node still listed dead is taken into account once"
        );
    }

    #[test]
    fn answering_but_never_seen_and_not_there_is_a_death() {
        let mut w = watch();
        assert!(!w.look(&census(&[], &[]), false, false), "not started yet");
        assert!(
            !w.look(&census(&[], &[]), true, false),
            "missing once: look again"
        );
        assert!(w.look(&census(&[], &[]), true, false));
    }

    #[test]
    fn a_restart_is_a_death_then_a_life() {
        let mut w = watch();
        assert!(!w.look(&census(&[("agent-a", 1)], &[]), true, false));
        assert!(
            w.look(&census(&[("agent-a", 3)], &[("agent-a", 1)]), true, false),
            "the old node died, whatever the new one's name"
        );
        assert!(!w.look(&census(&[("agent-a", 3)], &[("agent-a", 1)]), true, false));
        assert!(
            w.look(&census(&[], &[("agent-a", 3)]), true, false),
            "the new one died too"
        );
    }

    #[test]
    fn a_dead_old_node_beside_a_live_new_one_is_no_new_death() {
        let mut w = watch();
        assert!(!w.look(&census(&[("agent-a", 3)], &[("agent-a", 1)]), true, false));
    }

    #[test]
    fn a_finished_controller_may_leave() {
        let mut w = watch();
        assert!(!w.look(&census(&[("agent-a", 1)], &[]), true, false));
        assert!(!w.look(&census(&[], &[]), true, true));
        assert!(!w.look(&census(&[], &[]), true, true));
    }

    #[test]
    fn an_unreadable_list_tells_deaths_only_by_dead_nodes() {
        let mut w = watch();
        assert!(!w.look(&census(&[("agent-a", 1), ("waker-a", 2)], &[]), true, false));
        let mut c = census(&[], &[]);
        c.unreadable = 1;
        assert!(
            !w.look(&c, true, false),
            "a missing node may be the unreadable one"
        );
        assert!(!w.look(&c, true, false));
        c.dead.push(("waker-a".into(), 2));
        assert!(w.look(&c, true, false), "a dead node is a death even so");
    }

    #[test]
    fn other_robots_nodes_are_not_mine() {
        let mut w = watch();
        assert!(!w.look(&census(&[("agent-b", 1)], &[("waker-b", 2)]), false, false));
    }
}
