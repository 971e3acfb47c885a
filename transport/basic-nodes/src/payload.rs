//! The basic nodes' payloads: the contract between a robot (simulated or real) and
//! its controller. Every type is `#[repr(C)]`, `ZeroCopySend` and carries an explicit
//! `type_name` with a version. Two of them travel: a robot's [`SensorFrame`] (every
//! sensor node's reading of one tick, stamped once with the tick and the robot time)
//! and its controller's [`CommandFrame`] (every motor command and the answer to that
//! tick) — one sample and one notification each way per tick.
//!
//! Layout invariants: only fixed-size numbers and arrays; booleans are `u8` (0/1) so
//! any reader can check them; no padding-sensitive comparisons are made on bytes.

use iceoryx2::prelude::*;

/// When a sample was taken or which tick a command answers.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("manyhands::Stamp/v1")]
#[repr(C)]
pub struct Stamp {
    /// The world's tick number.
    pub tick: u64,
    /// Simulated (or robot) time of the tick, nanoseconds since the run started.
    pub time_ns: u64,
}

/// Jaw force sensor.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("manyhands::JawForce/v2")]
#[repr(C)]
pub struct JawForce {
    /// Squeezing force of the jaws, newtons.
    pub force_n: f32,
}

/// Jaw contact sensor.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("manyhands::Contact/v2")]
#[repr(C)]
pub struct Contact {
    /// 1 when something other than the floor is between the jaws.
    pub touching: u8,
    /// 1 when the jaws hold an object (closed on it and squeezing).
    pub gripping: u8,
}

/// Gripper opening sensor.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("manyhands::Opening/v2")]
#[repr(C)]
pub struct Opening {
    /// Distance between the jaws, metres.
    pub opening_m: f32,
}

/// Lift height sensor.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("manyhands::LiftHeight/v2")]
#[repr(C)]
pub struct LiftHeight {
    /// Height of the carriage above its lowest position, metres.
    pub height_m: f32,
}

/// Pose and odometry of the base.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("manyhands::Odometry/v2")]
#[repr(C)]
pub struct Odometry {
    /// Position in the world, metres.
    pub x_m: f64,
    /// Position in the world, metres.
    pub y_m: f64,
    /// Heading, radians, counter-clockwise from world x.
    pub yaw_rad: f64,
    /// Forward speed, m/s.
    pub v_mps: f32,
    /// Yaw rate, rad/s.
    pub w_radps: f32,
    /// Distance travelled since the start, metres (wheel odometry, unsigned).
    pub travelled_m: f64,
}

/// Inertial measurement unit on the base.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("manyhands::Imu/v2")]
#[repr(C)]
pub struct Imu {
    /// Linear acceleration in the base frame, gravity removed, m/s².
    pub accel_mps2: [f32; 3],
    /// Angular rate in the base frame, rad/s.
    pub gyro_radps: [f32; 3],
}

/// Forward distance ray, from the tool.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("manyhands::Range/v2")]
#[repr(C)]
pub struct Range {
    /// Distance to the first thing ahead, metres; `max_m` when nothing is in range.
    pub distance_m: f32,
    /// The ray's range, metres.
    pub max_m: f32,
}

/// Load on the tool: the force the held object (or an obstacle) exerts on the
/// gripper carriage, in the base frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("manyhands::Load/v2")]
#[repr(C)]
pub struct Load {
    /// Force along the base's forward axis, newtons (positive pulls the tool forward).
    pub forward_n: f32,
    /// Force along the lift axis carried by the lift motor, newtons (positive: load hangs).
    pub vertical_n: f32,
}

/// Why a robot's motors are in safe hold.
pub mod hold_reason {
    /// Motors run on commands.
    pub const NONE: u8 = 0;
    /// No controller has answered yet.
    pub const NO_CONTROLLER: u8 = 1;
    /// The controller's process died.
    pub const CONTROLLER_DEAD: u8 = 2;
    /// The controller missed too many ticks.
    pub const CONTROLLER_SILENT: u8 = 3;
    /// The world waits for every controller before its first tick: the frames are a
    /// preview, answered with flags only; no command is applied.
    pub const STARTING: u8 = 4;
    /// The controller said it is done (the master stopped the run): the robot holds
    /// where it is from then on.
    pub const CONTROLLER_DONE: u8 = 5;
}

/// The tick number of the world's start-gate frames (see [`hold_reason::STARTING`]):
/// never a real tick, so an answer to the gate is never taken for an answer to tick 0.
pub const GATE_TICK: u64 = u64::MAX;

/// Hardware status of the robot.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("manyhands::Status/v2")]
#[repr(C)]
pub struct Status {
    /// 1 when the motors hold (base stopped, lift and gripper kept).
    pub motors_held: u8,
    /// Why, one of [`hold_reason`].
    pub hold_reason: u8,
    /// Commands refused or clamped so far (NaN, out of range).
    pub rejected_commands: u32,
}

/// Base velocity command.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("manyhands::BaseCommand/v2")]
#[repr(C)]
pub struct BaseCommand {
    /// Forward speed, m/s.
    pub v_mps: f32,
    /// Yaw rate, rad/s.
    pub w_radps: f32,
}

/// Lift command modes.
pub mod lift_mode {
    /// Keep the current height.
    pub const HOLD: u8 = 0;
    /// Move at `value` m/s.
    pub const VELOCITY: u8 = 1;
    /// Go to `value` metres.
    pub const POSITION: u8 = 2;
}

/// Lift command.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("manyhands::LiftCommand/v2")]
#[repr(C)]
pub struct LiftCommand {
    /// One of [`lift_mode`].
    pub mode: u8,
    /// Speed (m/s) or height (m), by mode.
    pub value: f32,
}

/// Gripper command modes.
pub mod gripper_mode {
    /// Keep the jaws as they are.
    pub const HOLD: u8 = 0;
    /// Open to `value` metres.
    pub const OPEN: u8 = 1;
    /// Close, squeezing with `value` newtons.
    pub const CLOSE: u8 = 2;
}

/// Gripper command.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("manyhands::GripperCommand/v2")]
#[repr(C)]
pub struct GripperCommand {
    /// One of [`gripper_mode`].
    pub mode: u8,
    /// Opening (m) or force (N), by mode.
    pub value: f32,
}

/// Flags of a controller's answer.
pub mod answer_flags {
    /// The controller has its program and may start.
    pub const READY: u32 = 1;
    /// The controller waits for the master's answer to a report.
    pub const AWAITING: u32 = 2;
    /// The controller is a spare, standing by.
    pub const STANDBY: u32 = 4;
    /// The controller's run is over (the master stopped it); it leaves next.
    pub const DONE: u32 = 8;
    /// The controller holds its robot because its master is silent: a lockstep
    /// world then goes at wall-clock pace (the robot meets a world moving as the
    /// real one would, not one racing ahead while nobody decides).
    pub const MASTER_LOST: u32 = 16;
}

/// A controller's answer to one tick: what it knows when its commands for the tick
/// are out.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("manyhands::Answer/v2")]
#[repr(C)]
pub struct Answer {
    /// The tick answered.
    pub stamp: Stamp,
    /// Sequence number of the latest master decision the controller has seen.
    pub decision_seq: u64,
    /// [`answer_flags`].
    pub flags: u32,
    /// The controller's process id.
    pub pid: u32,
}

/// Everything a robot's sensors report for one tick: one sample on the robot's
/// sensor service per tick.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("manyhands::SensorFrame/v1")]
#[repr(C)]
pub struct SensorFrame {
    /// The tick and its robot time: when every part was read.
    pub stamp: Stamp,
    /// Jaw force.
    pub jaw_force: JawForce,
    /// Contact.
    pub contact: Contact,
    /// Opening.
    pub opening: Opening,
    /// Lift height.
    pub lift: LiftHeight,
    /// Odometry.
    pub odometry: Odometry,
    /// IMU.
    pub imu: Imu,
    /// Range.
    pub range: Range,
    /// Load.
    pub load: Load,
    /// Status.
    pub status: Status,
}

/// Every motor command of one tick.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("manyhands::Commands/v1")]
#[repr(C)]
pub struct Commands {
    /// Base.
    pub base: BaseCommand,
    /// Lift.
    pub lift: LiftCommand,
    /// Gripper.
    pub gripper: GripperCommand,
}

/// A controller's answer to a tick with its motor commands: one sample on the
/// robot's command service per answer.
///
/// An answer re-sent for the same tick (a newer decision seen) carries the tick's
/// commands again, so the newest sample is always the whole answer; one for another
/// tick without commands of its own (the start gate's) has `has_commands` 0, and
/// its `commands` drive nothing.
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("manyhands::CommandFrame/v1")]
#[repr(C)]
pub struct CommandFrame {
    /// The answer: the tick answered, the latest decision seen, the flags.
    pub answer: Answer,
    /// The motor commands for `answer.stamp.tick`.
    pub commands: Commands,
    /// 1 when `commands` are the commands for the tick answered, 0 when there are
    /// none (an answer to the start gate).
    pub has_commands: u8,
}

impl CommandFrame {
    /// The commands for the tick answered, when the frame carries them.
    pub fn commands(&self) -> Option<&Commands> {
        (self.has_commands == 1).then_some(&self.commands)
    }
}

/// How many breakpoints the world keeps pending at most.
pub const BREAKPOINTS_MAX: usize = 8;

/// How many of the latest commands the world's clock acknowledges.
pub const ACKS_KEPT: usize = 4;

/// What the world's clock is doing ([`WorldClockSample::state`]).
pub mod clock_state {
    /// At the start gate, waiting for every controller (tick 0, robot time 0).
    pub const STARTING: u8 = 1;
    /// Ticking.
    pub const RUNNING: u8 = 2;
    /// Paused at a breakpoint, before stepping past it, until released.
    pub const PAUSED: u8 = 3;
    /// The run is over; nothing more will tick.
    pub const ENDED: u8 = 4;
}

/// What became of a [`BreakpointCommand`] ([`CommandAck::result`]).
pub mod breakpoint_result {
    /// Done: the breakpoint is pending, cancelled, or the pause released.
    pub const APPLIED: u8 = 1;
    /// A breakpoint at that time was already pending (nothing changed).
    pub const DUPLICATE: u8 = 2;
    /// Refused: [`super::BREAKPOINTS_MAX`] breakpoints are already pending.
    pub const FULL: u8 = 3;
    /// Ignored: nothing to cancel or release (not pending; not paused at that tick).
    pub const IGNORED: u8 = 4;
    /// Refused: not a known operation.
    pub const UNKNOWN: u8 = 5;
}

/// Operations of a [`BreakpointCommand`].
pub mod breakpoint_op {
    /// Pause when robot time reaches `time_ns`: before the step that would pass it.
    pub const PAUSE_AT: u8 = 1;
    /// Forget the pending breakpoint at `time_ns`.
    pub const CANCEL: u8 = 2;
    /// Go on from the pause at tick `tick`.
    pub const RELEASE: u8 = 3;
}

/// A command the world applied, and what became of it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("manyhands::CommandAck/v1")]
#[repr(C)]
pub struct CommandAck {
    /// The command's sequence number (per sender).
    pub seq: u64,
    /// The sender's process id.
    pub pid: u32,
    /// One of [`breakpoint_result`].
    pub result: u8,
}

/// The world's clock, published every tick (and while paused, and once at the end).
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("manyhands::WorldClock/v1")]
#[repr(C)]
pub struct WorldClockSample {
    /// The tick about to be simulated and its robot time: the world's "now".
    pub stamp: Stamp,
    /// Paused: the breakpoint (robot time, ns) it paused for (the earliest, when
    /// several came due at once).
    pub paused_for_ns: u64,
    /// Pending breakpoints, robot time in ns, ascending; the first `pending` count.
    pub pending_ns: [u64; BREAKPOINTS_MAX],
    /// Commands applied since the world started.
    pub commands: u64,
    /// The latest commands applied, newest first (unused entries have `seq` 0).
    pub acks: [CommandAck; ACKS_KEPT],
    /// Pauses that ended because nobody released them in time.
    pub timed_out: u32,
    /// One of [`clock_state`].
    pub state: u8,
    /// How many of `pending_ns` are pending.
    pub pending: u8,
}

impl WorldClockSample {
    /// The pending breakpoints, robot time in ns, ascending.
    pub fn pending(&self) -> &[u64] {
        &self.pending_ns[..usize::from(self.pending).min(BREAKPOINTS_MAX)]
    }

    /// What became of command `seq` of process `pid`, if it is among the latest.
    pub fn ack(&self, pid: u32, seq: u64) -> Option<u8> {
        self.acks
            .iter()
            .find(|a| a.seq == seq && a.pid == pid && seq != 0)
            .map(|a| a.result)
    }
}

/// A request to the world's clock: pause at a robot time, cancel it, or release a
/// pause.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("manyhands::BreakpointCommand/v1")]
#[repr(C)]
pub struct BreakpointCommand {
    /// Sequence number, per sender, from 1.
    pub seq: u64,
    /// [`breakpoint_op::PAUSE_AT`], [`breakpoint_op::CANCEL`]: robot time, ns.
    pub time_ns: u64,
    /// [`breakpoint_op::RELEASE`]: the tick the world is paused at.
    pub tick: u64,
    /// The sender's process id.
    pub pid: u32,
    /// One of [`breakpoint_op`].
    pub op: u8,
}
