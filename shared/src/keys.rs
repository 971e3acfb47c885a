//! Every zenoh key expression and iceoryx2 service name of manyhands, in one place.
//! Nothing else formats a key or a service name.
//!
//! zenoh (the fleet bus), per fleet `F` (the run id):
//!
//! | key | direction | what |
//! |---|---|---|
//! | `mh/F/program/get` | agent → master (query) | fetch the program and its hash |
//! | `mh/F/decision` | master → agents | each decision: authorizations, holds, resumes |
//! | `mh/F/report/R` | agent `R` → master | state started/completed, stop events, faults |
//! | `mh/F/heartbeat/R` | agent `R` → master | liveness beside the liveliness token |
//! | `mh/F/master/beat` | master → agents | the master's heartbeat |
//! | `mh/F/status` | any → master (query) | the fleet's state as JSON |
//! | `mh/F/alive/master` | master (liveliness) | the master is up |
//! | `mh/F/alive/robot/R/T/Z` | agent (liveliness) | robot `R` of type `T` is up, from zenoh session `Z` |
//!
//! iceoryx2 (a robot's basic nodes), inside one host, under a per-run prefix set in
//! the iceoryx2 configuration: `robot/R/sensors` (world → controller: every sensor's
//! reading of a tick, one frame) and `robot/R/commands` (controller → world: every
//! motor command and the answer, one frame), and `robot/R/tick`, `robot/R/answer`,
//! `robot/R/wake` for the events. The world's own
//! clock, under the same prefix: `world/clock` (world → anyone: tick, robot time,
//! paused at a breakpoint) and `world/breakpoint` (a supervisor → world: pause at a
//! robot time, release).

/// Checks a name that becomes part of a key or a service name (a run id, a fleet
/// id, a robot id): 1 to 48 letters, digits, `-` or `_`.
pub fn check_name(what: &str, name: &str) -> Result<(), String> {
    if name.is_empty() || name.len() > 48 {
        return Err(format!("{what} {name:?} must have 1 to 48 characters"));
    }
    if let Some(c) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '-' || *c == '_'))
    {
        return Err(format!(
            "{what} {name:?} has {c:?}; use letters, digits, '-' and '_'"
        ));
    }
    Ok(())
}

/// The fleet's zenoh keys.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FleetKeys {
    fleet: String,
}

impl FleetKeys {
    /// Keys of fleet `fleet` (a run id: letters, digits, `-`, `_`).
    pub fn new(fleet: &str) -> FleetKeys {
        FleetKeys {
            fleet: fleet.to_string(),
        }
    }
    /// The fleet id.
    pub fn fleet(&self) -> &str {
        &self.fleet
    }
    /// Where agents fetch the program.
    pub fn program_get(&self) -> String {
        format!("mh/{}/program/get", self.fleet)
    }
    /// The master's decisions.
    pub fn decision(&self) -> String {
        format!("mh/{}/decision", self.fleet)
    }
    /// Reports of robot `robot`.
    pub fn report(&self, robot: &str) -> String {
        format!("mh/{}/report/{robot}", self.fleet)
    }
    /// Reports of every robot.
    pub fn reports(&self) -> String {
        format!("mh/{}/report/*", self.fleet)
    }
    /// Heartbeats of robot `robot`.
    pub fn heartbeat(&self, robot: &str) -> String {
        format!("mh/{}/heartbeat/{robot}", self.fleet)
    }
    /// Heartbeats of every robot.
    pub fn heartbeats(&self) -> String {
        format!("mh/{}/heartbeat/*", self.fleet)
    }
    /// The master's heartbeat.
    pub fn master_beat(&self) -> String {
        format!("mh/{}/master/beat", self.fleet)
    }
    /// The status queryable.
    pub fn status(&self) -> String {
        format!("mh/{}/status", self.fleet)
    }
    /// The master's liveliness token.
    pub fn master_alive(&self) -> String {
        format!("mh/{}/alive/master", self.fleet)
    }
    /// The liveliness token of robot `robot` of type `robot_type`, declared by zenoh
    /// session `session` (hex): only the session that joined as the robot counts.
    pub fn robot_alive(&self, robot: &str, robot_type: &str, session: &str) -> String {
        format!(
            "mh/{}/alive/robot/{robot}/{robot_type}/{session}",
            self.fleet
        )
    }
    /// Every robot's liveliness token.
    pub fn robots_alive(&self) -> String {
        format!("mh/{}/alive/robot/*/*/*", self.fleet)
    }
    /// The liveliness tokens robot `robot` may declare (any type, any session).
    pub fn robot_alive_any(&self, robot: &str) -> String {
        format!("mh/{}/alive/robot/{robot}/**", self.fleet)
    }
    /// Splits a robot liveliness key into `(robot, type, session)`.
    pub fn parse_robot_alive(&self, key: &str) -> Option<(String, String, String)> {
        let rest = key.strip_prefix(&format!("mh/{}/alive/robot/", self.fleet))?;
        let mut parts = rest.split('/');
        let (robot, t, z) = (parts.next()?, parts.next()?, parts.next()?);
        (parts.next().is_none() && !robot.is_empty() && !t.is_empty() && !z.is_empty())
            .then(|| (robot.to_string(), t.to_string(), z.to_string()))
    }
    /// The robot id at the end of a report or heartbeat key.
    pub fn robot_of(&self, key: &str) -> Option<String> {
        let last = key.rsplit('/').next()?;
        (key.starts_with(&format!("mh/{}/", self.fleet)) && !last.is_empty())
            .then(|| last.to_string())
    }
}

/// The name of robot `robot`'s agent process: its log file, its supervisor entry,
/// its certificate's common name.
pub fn agent_process(robot: &str) -> String {
    format!("agent-{robot}")
}

/// The two frames of a robot's basic nodes, each on one iceoryx2 service.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum RobotFrame {
    /// Robot → controller: every sensor node's reading of a tick.
    Sensors,
    /// Controller → robot: every motor command and the answer to a tick.
    Commands,
}

/// iceoryx2 service of robot `robot`'s frame `frame`.
pub fn robot_frame_service(robot: &str, frame: RobotFrame) -> String {
    let which = match frame {
        RobotFrame::Sensors => "sensors",
        RobotFrame::Commands => "commands",
    };
    format!("robot/{robot}/{which}")
}

/// iceoryx2 event service the world notifies when a robot's sensors of a tick are out.
pub fn tick_event(robot: &str) -> String {
    format!("robot/{robot}/tick")
}

/// iceoryx2 event service a robot's controller notifies when it has answered a tick.
pub fn answer_event(robot: &str) -> String {
    format!("robot/{robot}/answer")
}

/// iceoryx2 event service inside an agent process: wakes its control loop when a
/// message from the master arrives.
pub fn wake_event(robot: &str) -> String {
    format!("robot/{robot}/wake")
}

/// iceoryx2 node name of a robot's agent: its process's name.
pub fn agent_node(robot: &str) -> String {
    agent_process(robot)
}

/// iceoryx2 node name of the thread of robot `robot`'s agent that wakes its control
/// loop (a second node of the same process).
pub fn waker_node(robot: &str) -> String {
    format!("waker-{robot}")
}

/// iceoryx2 node name of the world.
pub const WORLD_NODE: &str = "world";

/// iceoryx2 service on which the world publishes its clock every tick.
pub const WORLD_CLOCK_SERVICE: &str = "world/clock";

/// iceoryx2 service on which a supervisor asks the world to pause at a robot time,
/// and releases it.
pub const WORLD_BREAKPOINT_SERVICE: &str = "world/breakpoint";

/// iceoryx2 node name of a process reading the world's clock (a supervisor, a test).
pub const WORLD_CLOCK_CLIENT_NODE: &str = "world-clock";

/// The iceoryx2 prefix of run `run` (short: it is part of socket paths of ≤ 108 bytes).
pub fn iceoryx2_prefix(run: &str) -> String {
    format!("mh{run}_")
}

/// The iceoryx2 root directory of run `run`.
pub fn iceoryx2_root(run: &str) -> String {
    format!("/tmp/mh-iox2-{run}/")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robot_liveliness_keys_round_trip() {
        let k = FleetKeys::new("run7");
        let key = k.robot_alive("lift-1", "lift", "a1b2");
        assert_eq!(
            k.parse_robot_alive(&key),
            Some(("lift-1".into(), "lift".into(), "a1b2".into()))
        );
        assert_eq!(
            k.parse_robot_alive("mh/other/alive/robot/lift-1/lift/a1b2"),
            None
        );
        assert_eq!(k.parse_robot_alive("mh/run7/alive/robot/lift-1/lift"), None);
        assert_eq!(
            k.robot_of(&k.report("parallel-1")),
            Some("parallel-1".into())
        );
    }
}
