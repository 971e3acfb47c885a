//! What the page asks of a run (`POST /api/runs`), checked field by field, and the
//! manifest it becomes for `fleet up` (the format of deploy/manifests/*.toml).

use std::path::{Path, PathBuf};

use serde::Serialize;
use serde_json::{Map, Value};

use manyhands_shared::PaperTask;
use manyhands_shared::program::FleetProgram;
use manyhands_shared::runtime::{ClockMode, MAX_RTF, OnLoss};

use crate::studio::error::ApiError;

/// Restarts per process when a request names none (the page's form starts there
/// too): an agent killed from the page comes back.
pub const DEFAULT_RESTARTS: u32 = 2;
/// The most restarts the page offers per process.
pub const MAX_RESTARTS: u32 = 10;
/// Wait before a crashed agent is started again, ms (doubled for each further
/// restart): long enough that the fleet's hold is seen while it lasts.
pub const RESTART_BACKOFF_MS: u64 = 500;

/// A run the page asked for.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunRequest {
    /// `lockstep` or `paced`.
    pub clock: ClockMode,
    /// Simulated seconds per wall second, for `paced`.
    pub rtf: f64,
    /// A paper task's scene, or a scene file.
    pub scene: String,
    /// Restarts of each crashed agent (and of the master).
    pub restarts: u32,
    /// What the master does when a robot is lost.
    pub on_loss: OnLoss,
    /// The world's seed.
    pub seed: u64,
    /// How often the live view asks the master, ms.
    pub watch_interval_ms: u64,
}

const FIELDS: [&str; 7] = [
    "clock",
    "rtf",
    "scene",
    "restarts",
    "on_loss",
    "seed",
    "watch_interval_ms",
];

fn number(o: &Map<String, Value>, k: &str, what: &str) -> Result<Option<f64>, ApiError> {
    match o.get(k) {
        None | Some(Value::Null) => Ok(None),
        Some(v) => v
            .as_f64()
            .filter(|x| x.is_finite())
            .map(Some)
            .ok_or_else(|| ApiError::field(k, format!("{k} must be {what}"))),
    }
}

fn whole(
    o: &Map<String, Value>,
    k: &str,
    range: std::ops::RangeInclusive<u64>,
) -> Result<Option<u64>, ApiError> {
    match o.get(k) {
        None | Some(Value::Null) => Ok(None),
        Some(v) => v
            .as_u64()
            .filter(|x| range.contains(x))
            .map(Some)
            .ok_or_else(|| {
                ApiError::field(
                    k,
                    format!(
                        "{k} must be a whole number from {} to {}",
                        range.start(),
                        range.end()
                    ),
                )
            }),
    }
}

impl RunRequest {
    /// Reads the request; `scene_base` resolves a relative scene file, and
    /// `default_scene` is used when none is asked.
    pub fn parse(
        o: &Map<String, Value>,
        scene_base: &Path,
        default_scene: Option<String>,
    ) -> Result<RunRequest, ApiError> {
        crate::studio::params::only_fields(o, &FIELDS)?;
        let clock = match o.get("clock").and_then(Value::as_str) {
            None if o.get("clock").is_none_or(Value::is_null) => ClockMode::Lockstep,
            Some("lockstep") => ClockMode::Lockstep,
            Some("paced") => ClockMode::Paced,
            _ => {
                return Err(ApiError::field(
                    "clock",
                    "clock must be \"lockstep\" (as fast as the agents answer) or \"paced\" (lockstep, at most rtf times real time)",
                ));
            }
        };
        let rtf = number(o, "rtf", "a real-time factor (simulated s per wall s)")?.unwrap_or(1.0);
        if !(0.001..=MAX_RTF).contains(&rtf) {
            return Err(ApiError::field(
                "rtf",
                format!("rtf = {rtf} is outside 0.001 … {MAX_RTF} simulated s per wall s"),
            ));
        }
        let scene = match o.get("scene") {
            None | Some(Value::Null) => default_scene.ok_or_else(|| {
                ApiError::field(
                    "scene",
                    "which scene? give task1 … task4 or a scene file (this demonstration names none)",
                )
            })?,
            Some(Value::String(s)) if s.parse::<PaperTask>().is_ok() => s.trim().to_string(),
            Some(Value::String(s)) => {
                let p = scene_base.join(s);
                if !p.is_file() {
                    return Err(ApiError::field(
                        "scene",
                        format!(
                            "scene {s:?} is neither task1 … task4 nor a scene file ({} does not exist)",
                            p.display()
                        ),
                    ));
                }
                p.display().to_string()
            }
            Some(_) => {
                return Err(ApiError::field(
                    "scene",
                    "scene must be task1 … task4 or a scene file's path",
                ));
            }
        };
        let on_loss = match o.get("on_loss") {
            None | Some(Value::Null) => OnLoss::Recover,
            Some(Value::String(s)) => {
                OnLoss::parse(s).map_err(|e| ApiError::field("on_loss", e))?
            }
            Some(_) => {
                return Err(ApiError::field(
                    "on_loss",
                    "on_loss must be recover, reassign, restart or abort",
                ));
            }
        };
        Ok(RunRequest {
            clock,
            rtf,
            scene,
            restarts: whole(o, "restarts", 0..=u64::from(MAX_RESTARTS))?
                .unwrap_or(u64::from(DEFAULT_RESTARTS)) as u32,
            on_loss,
            seed: whole(o, "seed", 0..=u64::from(u32::MAX))?.unwrap_or(1),
            watch_interval_ms: whole(o, "watch_interval_ms", 5..=10_000)?.unwrap_or(50),
        })
    }

    /// The manifest of this run of `program` (the file at `program_path`).
    pub fn manifest(&self, program: &FleetProgram, program_path: &Path) -> String {
        let mut t = toml::Table::new();
        let s = |x: &str| toml::Value::String(x.to_string());
        t.insert("program".into(), s(&program_path.display().to_string()));
        t.insert("scene".into(), s(&self.scene));
        t.insert("seed".into(), toml::Value::Integer(self.seed as i64));
        let clock = match self.clock {
            ClockMode::Paced => "paced",
            ClockMode::Realtime => "realtime",
            ClockMode::Lockstep => "lockstep",
        };
        t.insert("clock".into(), s(clock));
        t.insert("rtf".into(), toml::Value::Float(self.rtf));
        t.insert("on_loss".into(), s(self.on_loss.name()));
        let restart = || {
            let mut r = toml::Table::new();
            let policy = if self.restarts > 0 {
                "on-failure"
            } else {
                "never"
            };
            r.insert("policy".into(), s(policy));
            r.insert("max".into(), toml::Value::Integer(i64::from(self.restarts)));
            r.insert(
                "backoff_ms".into(),
                toml::Value::Integer(RESTART_BACKOFF_MS as i64),
            );
            toml::Value::Table(r)
        };
        let mut master = toml::Table::new();
        master.insert("restart".into(), restart());
        t.insert("master".into(), toml::Value::Table(master));
        let robots: Vec<toml::Value> = program
            .robots
            .iter()
            .map(|r| {
                let mut x = toml::Table::new();
                x.insert("id".into(), s(&r.id));
                x.insert("type".into(), s(&r.robot_type));
                x.insert("restart".into(), restart());
                toml::Value::Table(x)
            })
            .collect();
        t.insert("robot".into(), toml::Value::Array(robots));
        format!(
            "# Written by the manyhands studio: fleet up manifest.toml --out . --json\n{}",
            toml::to_string(&t).unwrap_or_default()
        )
    }
}

/// The scene a paper demonstration is run in when the page names none: the
/// demonstration directory's `scene.toml`, else the paper task a demonstration of
/// the program's style and hands is: flip and slip → task 2, lift or pull → task 3,
/// flip with two hands → task 4, flip with one → task 1.
pub fn default_scene(program: &FleetProgram, demo_dir: &Path) -> Option<String> {
    let file = demo_dir.join("scene.toml");
    if file.is_file() {
        return Some(file.display().to_string());
    }
    use manyhands_shared::task::ManipulationStyle as S;
    let task = match (program.task.style, program.task.hands) {
        (S::FlipSlip, _) => "task2",
        (S::LiftPull, _) => "task3",
        (S::FlipNonSlip, 2) => "task4",
        (S::FlipNonSlip, _) => "task1",
    };
    Some(task.into())
}

/// A scene file named relative to the demonstration, resolved.
pub fn scene_base(demo: &Path) -> PathBuf {
    if demo.is_dir() {
        demo.to_path_buf()
    } else {
        demo.parent().unwrap_or(Path::new(".")).to_path_buf()
    }
}
