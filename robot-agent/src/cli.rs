//! The `robot-agent` command line.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};

use manyhands_basic_nodes::ControllerNodes;
use manyhands_basic_nodes::config::node;
use manyhands_fleet_bus::Role;
use manyhands_shared::keys::{FleetKeys, agent_node};
use manyhands_shared::program::{RobotState, decode_program};

use manyhands_shared::runtime::{DEFAULT_HEARTBEAT_DEADLINE_MS, Deadlines};

use crate::behavior::Site;
use crate::bus::{Identity, Shared, connect};
use crate::control::{self, Control, Ending};

/// Run one robot's part of a fleet program.
#[derive(Debug, Parser)]
#[command(name = "robot-agent", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Args)]
struct SiteArgs {
    /// Lift height that reaches this robot's grasp feature, metres (deployment knowledge).
    #[arg(long, default_value_t = 0.0)]
    grasp_height_m: f32,
}

#[derive(Debug, clap::Args)]
struct RunArgs {
    /// The run's id (iceoryx2 prefix shared with the world).
    #[arg(long)]
    run_id: String,
    /// The fleet's id (zenoh keys); defaults to the run id.
    #[arg(long)]
    fleet: Option<String>,
    /// This robot's id.
    #[arg(long)]
    robot: String,
    /// This robot's catalog type.
    #[arg(long = "type")]
    robot_type: String,
    /// The program, from a file; without it, fetched from the master.
    #[arg(long)]
    program: Option<PathBuf>,
    /// zenoh endpoints to connect to (the master's router, or the link to it).
    #[arg(long, required = true)]
    connect: Vec<String>,
    #[command(flatten)]
    security: manyhands_fleet_bus::security::SecurityArgs,
    /// The master declares a robot silent this long lost, ms; the agent holds its
    /// robot two heartbeat periods earlier when its master is silent.
    #[arg(long, default_value_t = DEFAULT_HEARTBEAT_DEADLINE_MS)]
    heartbeat_deadline_ms: u64,
    #[command(flatten)]
    site: SiteArgs,
}

#[derive(Debug, clap::Args)]
struct ScriptArgs {
    /// The run's id.
    #[arg(long)]
    run_id: String,
    /// The robot.
    #[arg(long)]
    robot: String,
    /// States to run (JSON array of program states).
    #[arg(long)]
    states: PathBuf,
    /// Whether the robot has a lift axis, and its travel (m).
    #[arg(long, default_value_t = 0.45)]
    lift_travel_m: f32,
    #[command(flatten)]
    site: SiteArgs,
    /// Write the outcome (JSON) here.
    #[arg(long)]
    outcome: Option<PathBuf>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run as the fleet's agent for one robot.
    Run(RunArgs),
    /// Run a scripted list of states with no master (for testing a world).
    Script(ScriptArgs),
}

fn run_agent(a: RunArgs) -> Result<ExitCode> {
    manyhands_shared::keys::check_name("--run-id", &a.run_id).map_err(anyhow::Error::msg)?;
    manyhands_shared::keys::check_name("--robot", &a.robot).map_err(anyhow::Error::msg)?;
    let _cleanup = manyhands_basic_nodes::config::RunCleanup::new(&a.run_id);
    let shared = Arc::new(Shared::default());
    manyhands_telemetry::signals::install(shared.stop.clone()).map_err(anyhow::Error::msg)?;
    let fleet = a.fleet.clone().unwrap_or_else(|| a.run_id.clone());
    let keys = FleetKeys::new(&fleet);
    let role = Role::Client {
        connect: a.connect.clone(),
    };
    let security = a
        .security
        .resolve(&manyhands_shared::keys::agent_process(&a.robot), None)?;
    // The program: from a file, else fetched; the hash is checked against the master's.
    let file_bytes = match &a.program {
        Some(p) => Some(std::fs::read(p).with_context(|| format!("cannot read {}", p.display()))?),
        None => None,
    };
    let file_hash = match (&file_bytes, &a.program) {
        (Some(b), Some(p)) => Some(
            decode_program(b)
                .with_context(|| format!("{}: the program file is refused", p.display()))?
                .1,
        ),
        _ => None,
    };
    let deadlines = Deadlines::from_ms(a.heartbeat_deadline_ms)?;
    let who = Identity {
        run: &a.run_id,
        robot: &a.robot,
        robot_type: &a.robot_type,
    };
    let (bus, inbox) = connect(&role, &security, keys, who, shared.clone())?;
    let master_bytes = bus
        .fetch_program(Duration::from_secs(30))
        .context("cannot get the program from the master")?;
    let (master_program, master_hash) =
        decode_program(&master_bytes).context("the master's program is refused")?;
    if let Some(h) = file_hash
        && h != master_hash
    {
        bail!(
            "the program file's hash {} does not match the master's {}: refusing to run it",
            h.short(),
            master_hash.short()
        );
    }
    if let Ok(mut p) = shared.program.lock() {
        *p = Some(master_hash);
    }
    serve(
        a,
        bus,
        inbox,
        master_program,
        master_hash,
        shared,
        deadlines,
    )
}

fn serve(
    a: RunArgs,
    bus: crate::bus::Bus,
    inbox: std::sync::mpsc::Receiver<crate::bus::Inbound>,
    program: manyhands_shared::program::FleetProgram,
    hash: manyhands_shared::program::ProgramHash,
    shared: Arc<Shared>,
    deadlines: Deadlines,
) -> Result<ExitCode> {
    let spec = program
        .catalog
        .get(&a.robot_type)
        .with_context(|| {
            format!(
                "robot type {:?} is not in the program's catalog",
                a.robot_type
            )
        })?
        .clone();
    if let Some(i) = program.robot_index(&a.robot)
        && program.robots[i].robot_type != a.robot_type
    {
        bail!(
            "{} is a {} robot, but the program's slot {} needs a {}",
            a.robot,
            a.robot_type,
            a.robot,
            program.robots[i].robot_type
        );
    }
    let site = Site {
        grasp_height_m: a.site.grasp_height_m,
        has_lift: spec.has_lift(),
        lift_travel_m: spec.lift_travel_m() as f32,
    };
    let program = Arc::new(program);
    let iox = node(&a.run_id, &agent_node(&a.robot))?;
    let nodes = ControllerNodes::open(&iox, &a.robot)?;
    let who = control::Identity {
        robot: a.robot.clone(),
        robot_type: a.robot_type.clone(),
        session: bus.session_id(),
        pid: std::process::id(),
    };
    let mut control = Control::new(who, program, hash, site, deadlines);
    tracing::info!(robot = %a.robot, slot = ?control.slot(), program = %hash.short(), "agent running");
    let clock = manyhands_shared::clock::system();
    let ending = crate::run::run(&iox, &nodes, &bus, &inbox, &mut control, &shared, &clock)?;
    shared.stop.store(true, Ordering::Relaxed);
    tracing::info!(robot = %a.robot, ?ending, refused = ?control.refused(), "agent ending");
    // Hold the robot on the way out: one last hold command is the motors' default.
    drop(nodes);
    drop(iox);
    bus.close();
    match ending {
        // Told to stop by its master, completed or not: the agent did its part.
        Ending::Stopped { .. } => Ok(ExitCode::SUCCESS),
        // Asked to stop by anyone else (a signal): not its own end, so its restart
        // policy applies (docs/formats.md §8: 128 + the signal's number).
        Ending::Interrupted => Ok(interrupted()),
    }
}

/// The exit status of an agent stopped by a signal.
fn interrupted() -> ExitCode {
    let sig = manyhands_telemetry::signals::received();
    tracing::info!(signal = ?sig, "agent stopped by a signal, not by its master");
    ExitCode::from(sig.map_or(1, manyhands_telemetry::signals::exit_status))
}

fn run_script(a: ScriptArgs) -> Result<ExitCode> {
    manyhands_shared::keys::check_name("--run-id", &a.run_id).map_err(anyhow::Error::msg)?;
    let _cleanup = manyhands_basic_nodes::config::RunCleanup::new(&a.run_id);
    let stop = Arc::new(AtomicBool::new(false));
    manyhands_telemetry::signals::install(stop.clone()).map_err(anyhow::Error::msg)?;
    let text = std::fs::read_to_string(&a.states)
        .with_context(|| format!("cannot read {}", a.states.display()))?;
    let states: Vec<RobotState> = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a JSON list of states", a.states.display()))?;
    let site = Site {
        grasp_height_m: a.site.grasp_height_m,
        has_lift: a.lift_travel_m > 0.0,
        lift_travel_m: a.lift_travel_m,
    };
    let outcome = crate::script::run(&a.run_id, &a.robot, states, site, &stop)?;
    if let Some(p) = &a.outcome {
        std::fs::write(p, serde_json::to_vec(&outcome)?)
            .with_context(|| format!("cannot write {}", p.display()))?;
    }
    Ok(ExitCode::SUCCESS)
}

/// Runs the command line; the binary's whole `main`.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let robot = match &cli.command {
        Command::Run(a) => a.robot.clone(),
        Command::Script(a) => a.robot.clone(),
    };
    manyhands_telemetry::init(&manyhands_shared::keys::agent_process(&robot));
    manyhands_basic_nodes::config::quiet_logs();
    let r = match cli.command {
        Command::Run(a) => run_agent(a),
        Command::Script(a) => run_script(a),
    };
    match r {
        Ok(c) => c,
        Err(e) => {
            eprintln!("robot-agent: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
