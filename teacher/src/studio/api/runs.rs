//! `/api/runs`: fleet runs of the compiled program — what a run can be started
//! with, starting one (`fleet up` on a manifest the studio writes), faults and
//! stopping it from the page, and every run of the runs directory with its result
//! and its replay.

use std::path::{Path, PathBuf};
use std::time::Duration;

use axum::body::Bytes;
use axum::extract::{Path as UrlPath, State};
use axum::http::StatusCode;
use axum::routing::{get, post};
use axum::{Json, Router};
use serde_json::{Value, json};

use manyhands_shared::program::{FleetProgram, decode_program};

use super::{AppState, blocking, json_object, only_fields};
use crate::studio::app::{App, StudioEvent};
use crate::studio::error::{ApiError, ApiResult};
use crate::studio::fleet::dirs::{detail, list, resolve};
use crate::studio::fleet::replay::replay;
use crate::studio::fleet::request::{RunRequest, default_scene, scene_base};
use crate::studio::fleet::run::{Phase, Start, start, unix_ms, write_note};

pub fn routes() -> Router<AppState> {
    Router::new()
        .route("/", get(runs).post(start_run))
        .route("/setup", get(setup))
        .route("/{id}", get(one))
        .route("/{id}/replay", get(replay_of))
        .route("/{id}/fault", post(fault))
        .route("/{id}/down", post(down))
}

/// The compiled program of the open demonstration.
fn program(app: &App) -> ApiResult<(PathBuf, FleetProgram, String)> {
    let s = app.session()?;
    let path = s.opened.sources.program.clone();
    let bytes = std::fs::read(&path).map_err(|_| {
        ApiError::unprocessable(format!(
            "{} is not compiled yet: compile it first (the Compile tab, or POST /api/compile)",
            path.display()
        ))
        .with_status(StatusCode::CONFLICT)
    })?;
    let (p, hash) = decode_program(&bytes)
        .map_err(|e| ApiError::unprocessable(format!("{} is refused: {e}", path.display())))?;
    Ok((path, p, hash.to_hex()))
}

async fn runs(State(app): State<AppState>) -> Json<Value> {
    let root = app.fleet.config.runs.clone();
    let current = app.fleet.current().map(|r| r.id.clone());
    let runs = tokio::task::spawn_blocking(move || list(&root))
        .await
        .unwrap_or_default();
    Json(json!({
        "runs": runs,
        "root": app.fleet.config.runs.display().to_string(),
        "current": current,
    }))
}

async fn setup(State(app): State<AppState>) -> ApiResult<Json<Value>> {
    blocking(move || {
        let s = app.session()?;
        let (path, p, hash) = program(&app)?;
        let base = scene_base(&s.opened.sources.opened);
        let mut scenes: Vec<String> = ["task1", "task2", "task3", "task4"].map(String::from).to_vec();
        if base.join("scene.toml").is_file() {
            scenes.insert(0, "scene.toml".into());
        }
        let current = app.fleet.current().filter(|r| !r.over()).map(|r| r.id.clone());
        Ok(Json(json!({
            "program": {"path": path.display().to_string(), "hash": hash, "task": p.task.name},
            "robots": p.robots.iter().map(|r| json!({"id": r.id, "type": r.robot_type, "role": r.role})).collect::<Vec<_>>(),
            "scenes": scenes,
            "default_scene": default_scene(&p, &base).map(|d| if d.ends_with("scene.toml") { "scene.toml".to_string() } else { d }),
            "runs": app.fleet.config.runs.display().to_string(),
            "fleet": app.fleet.config.binary.display().to_string(),
            "running": current,
        })))
    })
    .await
}

/// `YYYYmmdd-HHMMSS` (UTC) of a time in ms since the epoch.
fn stamp(unix_ms: f64) -> String {
    let secs = (unix_ms / 1000.0) as i64;
    let (days, rest) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}{m:02}{d:02}-{:02}{:02}{:02}",
        rest / 3600,
        rest / 60 % 60,
        rest % 60
    )
}

fn new_dir(root: &Path, name: &str, now: f64) -> ApiResult<(String, PathBuf)> {
    std::fs::create_dir_all(root)
        .map_err(|e| ApiError::internal(format!("cannot create {}: {e}", root.display())))?;
    let base = format!("{name}-{}", stamp(now));
    let mut id = base.clone();
    let mut n = 1;
    while root.join(&id).exists() {
        n += 1;
        id = format!("{base}.{n}");
    }
    let dir = root.join(&id);
    std::fs::create_dir(&dir)
        .map_err(|e| ApiError::internal(format!("cannot create {}: {e}", dir.display())))?;
    Ok((id, dir))
}

async fn start_run(
    State(app): State<AppState>,
    body: Bytes,
) -> ApiResult<(StatusCode, Json<Value>)> {
    blocking(move || {
        let o = if body.is_empty() {
            Default::default()
        } else {
            json_object(&body)?
        };
        let s = app.session()?;
        let (path, p, hash) = program(&app)?;
        let base = scene_base(&s.opened.sources.opened);
        let req = RunRequest::parse(&o, &base, default_scene(&p, &base))?;
        if let Some(r) = app.fleet.current().filter(|r| !r.over()) {
            return Err(ApiError::unprocessable(format!(
                "run {} is still going: stop it (POST /api/runs/{}/down) or let it end first",
                r.id, r.id
            ))
            .with_status(StatusCode::CONFLICT));
        }
        let now = unix_ms();
        let name = s
            .opened
            .sources
            .opened
            .file_stem()
            .map_or_else(|| "run".into(), |n| n.to_string_lossy().into_owned());
        let (id, dir) = new_dir(&app.fleet.config.runs, &name, now)?;
        std::fs::write(dir.join("manifest.toml"), req.manifest(&p, &path))
            .map_err(|e| ApiError::internal(format!("cannot write the manifest: {e}")))?;
        let note = json!({
            "asked": req, "demo": s.opened.sources.opened, "program": path, "program_hash": hash,
            "task": p.task.name, "started_unix_ms": now,
        });
        write_note(&dir, &note);
        let run = start(Start {
            fleet: &app.fleet.config.binary,
            launcher: &app.fleet.launcher,
            events: app.sender(),
            id: id.clone(),
            dir: dir.clone(),
            note,
            watch_interval_ms: req.watch_interval_ms,
        })
        .map_err(|e| {
            ApiError::internal(format!(
                "cannot start {} (it is not beside the teacher binary: build it with `cargo build --release -p manyhands-deploy`): {e}",
                app.fleet.config.binary.display()
            ))
        })?;
        app.fleet.set_current(run.clone());
        let answer = json!({"id": id, "dir": dir.display().to_string()});
        match run.phase() {
            Phase::Refused(why) => Err(ApiError::unprocessable(format!("the run did not start: {why}"))
                .with_detail(answer)),
            Phase::Starting => Ok((StatusCode::ACCEPTED, Json(json!({"state": "starting", "id": id, "dir": answer["dir"]})))),
            Phase::Running | Phase::Ended(_) => Ok((StatusCode::CREATED, Json(json!({"state": "running", "id": id, "dir": answer["dir"]})))),
        }
    })
    .await
}

async fn one(State(app): State<AppState>, UrlPath(id): UrlPath<String>) -> ApiResult<Json<Value>> {
    blocking(move || {
        let root = &app.fleet.config.runs;
        let dir = resolve(root, &id)?;
        Ok(Json(detail(root, &dir, app.fleet.live_events(&dir))))
    })
    .await
}

async fn replay_of(
    State(app): State<AppState>,
    UrlPath(id): UrlPath<String>,
) -> ApiResult<Json<Value>> {
    blocking(move || {
        let dir = resolve(&app.fleet.config.runs, &id)?;
        replay(&dir.join("world").join("world.mcap")).map(Json)
    })
    .await
}

/// The current run, if `id` names it and it runs.
fn running(app: &App, id: &str) -> ApiResult<PathBuf> {
    let dir = resolve(&app.fleet.config.runs, id)?;
    if !dir.join("fleet.sock").exists() || dir.join("result.json").exists() {
        return Err(ApiError::unprocessable(format!("run {id} is not running"))
            .with_status(StatusCode::CONFLICT));
    }
    Ok(dir)
}

/// `fleet kill` or `fleet partition` arguments for a fault the page asks.
fn fault_args(
    o: &serde_json::Map<String, Value>,
    robots: &[String],
    dir: &Path,
) -> ApiResult<Vec<String>> {
    only_fields(o, &["target", "action", "for_s"])?;
    let target = o
        .get("target")
        .and_then(Value::as_str)
        .unwrap_or_default()
        .to_string();
    if target != "master" && !robots.contains(&target) {
        return Err(ApiError::field(
            "target",
            format!(
                "target must be master or one of the run's robots: {}",
                robots.join(", ")
            ),
        ));
    }
    let for_s = match o.get("for_s") {
        None | Some(Value::Null) => None,
        Some(v) => Some(
            v.as_f64()
                .filter(|x| *x > 0.0 && *x <= 3600.0)
                .ok_or_else(|| {
                    ApiError::field(
                        "for_s",
                        "for_s must be a number of seconds above 0, at most 3600",
                    )
                })?,
        ),
    };
    let needs = |what: &str| {
        for_s.ok_or_else(|| {
            ApiError::field("for_s", format!("{what} needs for_s: how many seconds"))
        })
    };
    let run = ["--run".to_string(), dir.display().to_string()];
    let mut a: Vec<String> = match o.get("action").and_then(Value::as_str) {
        Some("kill") => vec!["kill".into(), target, "--signal".into(), "KILL".into()],
        Some("stop") => vec![
            "kill".into(),
            target,
            "--signal".into(),
            "STOP".into(),
            "--resume-after".into(),
            needs("stop")?.to_string(),
        ],
        Some("cut") if target == "master" => {
            return Err(ApiError::field(
                "target",
                "cut takes a robot's link; the master has none of its own",
            ));
        }
        Some("cut") => vec![
            "partition".into(),
            target,
            "--for".into(),
            needs("cut")?.to_string(),
        ],
        _ => {
            return Err(ApiError::field(
                "action",
                "action must be kill (SIGKILL), stop (SIGSTOP for for_s seconds) or cut (its link, for for_s seconds)",
            ));
        }
    };
    a.extend(run);
    Ok(a)
}

async fn fault(
    State(app): State<AppState>,
    UrlPath(id): UrlPath<String>,
    body: Bytes,
) -> ApiResult<Json<Value>> {
    blocking(move || {
        let dir = running(&app, &id)?;
        let o = json_object(&body)?;
        let robots: Vec<String> = std::fs::read(dir.join("task.fleet"))
            .ok()
            .and_then(|b| decode_program(&b).ok())
            .map(|(p, _)| p.robots.iter().map(|r| r.id.clone()).collect())
            .unwrap_or_default();
        let args = fault_args(&o, &robots, &dir)?;
        let said = app.fleet.say(&args, Duration::from_secs(10))?;
        if !said.ok {
            return Err(ApiError::unprocessable(said.error));
        }
        let line = json!({"event": "injected", "by": "studio", "fault": o, "said": said.stdout, "unix_ms": unix_ms()});
        app.send(StudioEvent::Fleet { run: id, line: line.clone() });
        Ok(Json(line))
    })
    .await
}

async fn down(State(app): State<AppState>, UrlPath(id): UrlPath<String>) -> ApiResult<Json<Value>> {
    blocking(move || {
        let dir = running(&app, &id)?;
        let args = vec![
            "down".to_string(),
            "--run".into(),
            dir.display().to_string(),
        ];
        let said = app.fleet.say(&args, Duration::from_secs(70))?;
        if !said.ok {
            return Err(ApiError::unprocessable(said.error));
        }
        Ok(Json(json!({"down": true, "said": said.stdout})))
    })
    .await
}

#[cfg(test)]
mod tests {
    use super::{fault_args, stamp};
    use serde_json::json;

    #[test]
    fn faults_become_the_fleet_commands_or_name_their_field() {
        let robots = vec!["lift-1".to_string(), "lift-2".to_string()];
        let dir = std::path::Path::new("/r");
        let args = |v: serde_json::Value| fault_args(v.as_object().expect("object"), &robots, dir);
        assert_eq!(
            args(json!({"target": "lift-2", "action": "kill"})).expect("kill"),
            ["kill", "lift-2", "--signal", "KILL", "--run", "/r"]
        );
        assert_eq!(
            args(json!({"target": "lift-1", "action": "stop", "for_s": 2.5})).expect("stop"),
            [
                "kill",
                "lift-1",
                "--signal",
                "STOP",
                "--resume-after",
                "2.5",
                "--run",
                "/r"
            ]
        );
        assert_eq!(
            args(json!({"target": "lift-1", "action": "cut", "for_s": 3})).expect("cut"),
            ["partition", "lift-1", "--for", "3", "--run", "/r"]
        );
        assert_eq!(
            args(json!({"target": "master", "action": "kill"})).expect("master"),
            ["kill", "master", "--signal", "KILL", "--run", "/r"]
        );
        for (v, field) in [
            (json!({"target": "lift-9", "action": "kill"}), "target"),
            (json!({"target": "lift-1", "action": "explode"}), "action"),
            (json!({"target": "lift-1", "action": "cut"}), "for_s"),
            (
                json!({"target": "lift-1", "action": "stop", "for_s": -1}),
                "for_s",
            ),
            (
                json!({"target": "master", "action": "cut", "for_s": 1}),
                "target",
            ),
            (
                json!({"target": "lift-1", "action": "kill", "signal": "HUP"}),
                "signal",
            ),
        ] {
            assert_eq!(
                args(v.clone()).expect_err("refused").field.as_deref(),
                Some(field),
                "{v}"
            );
        }
    }

    #[test]
    fn stamps_are_utc_dates() {
        assert_eq!(stamp(0.0), "19700101-000000");
        assert_eq!(stamp(1_709_210_096_000.0), "20240229-123456");
    }
}
