//! A simulated robot: a Pioneer 3-like differential-drive base carrying a gripper
//! tool (the paper's Fig. 10, Table 2), with its sensors and motor controllers.
//!
//! The model, and why:
//! - **Base**: a kinematic box 0.45 × 0.38 m (Pioneer 3), driven by the commanded
//!   forward speed and yaw rate with acceleration limits; top speed from the catalog.
//!   A 30 kg base against 2–5 kg objects is effectively unstoppable, which kinematic
//!   motion models honestly. It floats 2 cm above the floor (no wheel contact).
//! - **Tool carriage**: a 0.8 kg dynamic body joined to the base by a joint whose
//!   vertical axis is the lift — a position motor with the catalog's lifting capacity
//!   as its force limit, so an overloaded lift stalls — and whose forward axis is a
//!   stiff spring (a compliant wrist, ±5 cm, read by the load sensor). The parallel
//!   robot's two DoF are its jaws and a 0.10 m lift (the Pioneer gripper); a tool
//!   without a lift axis (1 DoF, or a travel of 0) sits on a soft vertical mount
//!   (±2 cm) that holds the jaws' height without carrying weight. How the parallel
//!   robot's horizontal jaws hold is in [`crate::grasp`].
//! - **Jaws**: a sensor volume between the jaws; they close at 0.1 m/s until they meet
//!   a grasp feature in the volume, then squeeze up to the commanded force (at most the
//!   catalog's). See [`crate::grasp`] for how holding works.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::*;

use manyhands_basic_nodes::payload::{self, gripper_mode, hold_reason, lift_mode};
use manyhands_shared::catalog::RobotType;
use manyhands_shared::task::GraspOrientation;

use crate::jaws::{GAP_AHEAD, GAP_HALF_DEPTH, Grip, Jaws, PAD_HALF_WIDTH};
use crate::physics::{Physics, groups};
use crate::scene::RobotPlacement;

/// Half extents of the base, metres (Pioneer 3: 0.45 × 0.38 m footprint).
pub const BASE_HALF: Vector = Vector::new(0.225, 0.19, 0.11);
/// Height of the base's centre, metres (2 cm ground clearance).
pub const BASE_Z: f32 = 0.02 + 0.11;
/// Carriage centre ahead of the base centre at rest, metres.
pub const CARRIAGE_X0: f32 = 0.265;
/// Height of the jaws' centre with the lift at its lowest, metres.
pub const JAW_Z0: f32 = 0.03;
/// Carriage mass, kilograms.
pub const CARRIAGE_KG: f32 = 0.8;
/// Stiffness of the compliant wrist, N/m.
pub const WRIST_N_PER_M: f32 = 600.0;
/// Travel of the compliant wrist, metres either way.
pub const WRIST_TRAVEL_M: f32 = 0.05;
/// Stiffness of the lift's position motor, N/m.
pub const LIFT_N_PER_M: f32 = 4000.0;
/// Stiffness of the soft vertical mount of a tool without a lift axis, N/m.
pub const MOUNT_N_PER_M: f32 = 300.0;
/// Base acceleration limit, m/s².
pub const BASE_ACCEL: f32 = 1.0;
/// Yaw-rate limit, rad/s.
pub const MAX_YAW_RATE: f32 = 2.0;
/// Yaw acceleration limit, rad/s².
pub const YAW_ACCEL: f32 = 4.0;
/// Range of the forward distance ray, metres.
pub const RAY_MAX_M: f32 = 2.0;
/// Ticks without an answer after which the motors hold.
pub const HOLD_AFTER_MISSED_TICKS: u64 = 10;

/// The last commands accepted.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Commands {
    /// Forward speed, m/s.
    pub v_mps: f32,
    /// Yaw rate, rad/s.
    pub w_radps: f32,
    /// Lift mode.
    pub lift_mode: u8,
    /// Lift value.
    pub lift_value: f32,
}

/// One robot in the world.
pub struct Robot {
    /// Robot id.
    pub id: String,
    /// Its catalog type.
    pub spec: RobotType,
    /// The base body.
    pub base: RigidBodyHandle,
    /// The base's collider.
    pub base_collider: ColliderHandle,
    /// The tool carriage.
    pub carriage: RigidBodyHandle,
    /// Base–carriage joint (lift and wrist).
    pub mount: ImpulseJointHandle,
    /// The jaw volume sensor.
    pub gap: ColliderHandle,
    /// Base pose: x, y (m), yaw (rad).
    pub x_m: f32,
    /// y, metres.
    pub y_m: f32,
    /// Heading, radians.
    pub yaw_rad: f32,
    /// Forward speed, m/s.
    pub v_mps: f32,
    /// Yaw rate, rad/s.
    pub w_radps: f32,
    prev_v_mps: f32,
    /// Odometry distance, metres.
    pub travelled_m: f64,
    /// Lift target height, metres.
    pub lift_target_m: f32,
    /// The jaws.
    pub jaws: Jaws,
    /// The grip on an object, when holding one.
    pub grip: Option<Grip>,
    /// Commands in force.
    pub commands: Commands,
    /// Why the motors hold, [`hold_reason`].
    pub hold: u8,
    /// Commands refused or clamped.
    pub rejected: u32,
    /// The last tick a controller answered.
    pub last_answer_tick: Option<u64>,
    /// Site: lift height that reaches this robot's grasp feature.
    pub grasp_height_m: f32,
    hold_lift_here: bool,
    noise: ChaCha8Rng,
}

impl std::fmt::Debug for Robot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Robot")
            .field("id", &self.id)
            .field("x", &self.x_m)
            .field("y", &self.y_m)
            .finish_non_exhaustive()
    }
}

fn base_pose(x: f32, y: f32, yaw: f32) -> Pose {
    Pose::from_parts(Vector::new(x, y, BASE_Z), Rotation::from_rotation_z(yaw))
}

impl Robot {
    /// Builds a robot of type `spec` where the scene places it.
    pub fn build(
        p: &mut Physics,
        placement: &RobotPlacement,
        spec: &RobotType,
        seed: u64,
    ) -> Robot {
        let (x, y, yaw) = (
            placement.pose_m[0] as f32,
            placement.pose_m[1] as f32,
            (placement.yaw_deg as f32).to_radians(),
        );
        let base_rb = RigidBodyBuilder::kinematic_position_based()
            .pose(base_pose(x, y, yaw))
            .build();
        let base_col = ColliderBuilder::cuboid(BASE_HALF.x, BASE_HALF.y, BASE_HALF.z)
            .friction(0.8)
            .collision_groups(InteractionGroups::new(
                groups::ROBOT,
                groups::OBJECT | groups::FIXED | groups::ROBOT,
                InteractionTestMode::And,
            ))
            .active_collision_types(
                ActiveCollisionTypes::default()
                    | ActiveCollisionTypes::KINEMATIC_FIXED
                    | ActiveCollisionTypes::KINEMATIC_KINEMATIC,
            )
            .build();
        let (base, bc) = p.add_body(base_rb, vec![base_col]);

        let carriage_pose = base_pose(x, y, yaw)
            * Pose::from_translation(Vector::new(CARRIAGE_X0, 0.0, JAW_Z0 - BASE_Z));
        let carriage_rb = RigidBodyBuilder::dynamic()
            .pose(carriage_pose)
            .can_sleep(false)
            .build();
        // The carriage's own collider only carries its mass: it touches nothing.
        let mass_col = ColliderBuilder::cuboid(0.015, 0.08, 0.02)
            .mass(CARRIAGE_KG)
            .collision_groups(InteractionGroups::none())
            .build();
        let gap_col = ColliderBuilder::cuboid(GAP_HALF_DEPTH, PAD_HALF_WIDTH, 0.06)
            .translation(Vector::new(GAP_AHEAD, 0.0, 0.0))
            .sensor(true)
            .collision_groups(InteractionGroups::new(
                groups::SENSOR,
                groups::OBJECT | groups::FIXED,
                InteractionTestMode::And,
            ))
            .build();
        let (carriage, cs) = p.add_body(carriage_rb, vec![mass_col, gap_col]);

        let has_lift = spec.has_lift();
        let lift_force = (spec.max_lift_kg as f32 + CARRIAGE_KG) * 9.81;
        let locked = JointAxesMask::LIN_Y
            | JointAxesMask::ANG_X
            | JointAxesMask::ANG_Y
            | JointAxesMask::ANG_Z;
        let mut joint = GenericJointBuilder::new(locked)
            .local_anchor1(Vector::new(CARRIAGE_X0, 0.0, JAW_Z0 - BASE_Z))
            .local_anchor2(Vector::ZERO)
            .limits(JointAxis::LinX, [-WRIST_TRAVEL_M, WRIST_TRAVEL_M])
            .motor_model(JointAxis::LinX, MotorModel::ForceBased)
            .motor_position(JointAxis::LinX, 0.0, WRIST_N_PER_M, 60.0)
            .contacts_enabled(false);
        if has_lift {
            joint = joint
                .limits(JointAxis::LinZ, [0.0, spec.lift_travel_m() as f32])
                .motor_model(JointAxis::LinZ, MotorModel::ForceBased)
                .motor_position(JointAxis::LinZ, 0.0, LIFT_N_PER_M, 250.0)
                .motor_max_force(JointAxis::LinZ, lift_force);
        } else {
            // No lift axis: the jaws sit on a soft vertical mount, so holding an edge
            // never carries the object's weight.
            joint = joint
                .limits(
                    JointAxis::LinZ,
                    [-0.03, 0.03 + CARRIAGE_KG * 9.81 / MOUNT_N_PER_M],
                )
                .motor_model(JointAxis::LinZ, MotorModel::ForceBased)
                // Preloaded against the carriage's own weight: at rest the jaws sit at JAW_Z0.
                .motor_position(
                    JointAxis::LinZ,
                    CARRIAGE_KG * 9.81 / MOUNT_N_PER_M,
                    MOUNT_N_PER_M,
                    30.0,
                );
        }
        let mount = p.joints.insert(base, carriage, joint.build(), true);
        Robot {
            id: placement.id.clone(),
            spec: spec.clone(),
            base,
            base_collider: bc[0],
            carriage,
            mount,
            gap: cs[1],
            x_m: x,
            y_m: y,
            yaw_rad: yaw,
            v_mps: 0.0,
            w_radps: 0.0,
            prev_v_mps: 0.0,
            travelled_m: 0.0,
            lift_target_m: 0.0,
            jaws: Jaws {
                opening_m: spec.jaw_opening_m() as f32,
                force_n: 0.0,
                mode: gripper_mode::HOLD,
                target: 0.0,
            },
            grip: None,
            commands: Commands::default(),
            hold: hold_reason::NO_CONTROLLER,
            rejected: 0,
            last_answer_tick: None,
            grasp_height_m: placement.grasp_height_m as f32,
            hold_lift_here: false,
            noise: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// Jaws close vertically (lift robot) or horizontally (parallel robot).
    pub fn vertical_jaws(&self) -> bool {
        self.spec.gripper == GraspOrientation::Vertical
    }

    /// The carriage's pose relative to the base: (wrist deflection, lift height), m.
    pub fn carriage_offset(&self, p: &Physics) -> (f32, f32) {
        let rel = p.bodies[self.base]
            .position()
            .inv_mul(p.bodies[self.carriage].position());
        (
            rel.translation.x - CARRIAGE_X0,
            rel.translation.z - (JAW_Z0 - BASE_Z),
        )
    }

    /// Holds the motors: base stopping, lift and jaws kept where they are.
    pub fn set_hold(&mut self, p: &Physics, reason: u8) {
        if self.hold == hold_reason::NONE {
            let (_, lift) = self.carriage_offset(p);
            self.lift_target_m = lift.max(0.0);
        }
        self.hold = reason;
        self.commands = Commands {
            v_mps: 0.0,
            w_radps: 0.0,
            lift_mode: lift_mode::HOLD,
            lift_value: 0.0,
        };
        if self.jaws.mode != gripper_mode::HOLD {
            self.jaws.mode = gripper_mode::HOLD;
        }
    }

    /// Accepts a tick's commands, clamping what is out of range and refusing what is
    /// not a number. Returns how many values were refused or clamped.
    pub fn accept(
        &mut self,
        base: &payload::BaseCommand,
        lift: &payload::LiftCommand,
        gripper: &payload::GripperCommand,
    ) -> u32 {
        if lift.mode == lift_mode::HOLD && self.commands.lift_mode != lift_mode::HOLD {
            // Holding means holding where the carriage is, not where a target ran to.
            self.hold_lift_here = true;
        }
        let bad = std::cell::Cell::new(0u32);
        let vmax = self.spec.max_speed_mps() as f32;
        let clamp = |v: f32, lo: f32, hi: f32| -> Option<f32> {
            if !v.is_finite() {
                bad.set(bad.get() + 1);
                None
            } else if v < lo || v > hi {
                bad.set(bad.get() + 1);
                Some(v.clamp(lo, hi))
            } else {
                Some(v)
            }
        };
        let v = clamp(base.v_mps, -vmax, vmax);
        let w = clamp(base.w_radps, -MAX_YAW_RATE, MAX_YAW_RATE);
        match (v, w) {
            (Some(v), Some(w)) => {
                self.commands.v_mps = v;
                self.commands.w_radps = w;
            }
            _ => {
                self.commands.v_mps = 0.0;
                self.commands.w_radps = 0.0;
            }
        }
        let travel = self.spec.lift_travel_m() as f32;
        match lift.mode {
            lift_mode::HOLD => self.commands.lift_mode = lift_mode::HOLD,
            lift_mode::VELOCITY => {
                if let Some(s) = clamp(lift.value, -0.2, 0.2) {
                    self.commands.lift_mode = lift_mode::VELOCITY;
                    self.commands.lift_value = s;
                }
            }
            lift_mode::POSITION => {
                if let Some(h) = clamp(lift.value, 0.0, travel) {
                    self.commands.lift_mode = lift_mode::POSITION;
                    self.commands.lift_value = h;
                }
            }
            _ => bad.set(bad.get() + 1),
        }
        let max_open = self.spec.jaw_opening_m() as f32;
        let max_force = self.spec.grasp_force_n as f32;
        match gripper.mode {
            gripper_mode::HOLD => self.jaws.mode = gripper_mode::HOLD,
            gripper_mode::OPEN => {
                if let Some(o) = clamp(gripper.value, 0.0, max_open) {
                    self.jaws.mode = gripper_mode::OPEN;
                    self.jaws.target = o;
                }
            }
            gripper_mode::CLOSE => {
                if let Some(f) = clamp(gripper.value, 0.0, max_force) {
                    self.jaws.mode = gripper_mode::CLOSE;
                    self.jaws.target = f;
                }
            }
            _ => bad.set(bad.get() + 1),
        }
        self.rejected += bad.get();
        bad.get()
    }

    /// Moves the base and sets the motors for the coming step.
    pub fn actuate(&mut self, p: &mut Physics, dt: f32) {
        let held = self.hold != hold_reason::NONE;
        let (v_cmd, w_cmd) = if held {
            (0.0, 0.0)
        } else {
            (self.commands.v_mps, self.commands.w_radps)
        };
        self.prev_v_mps = self.v_mps;
        self.v_mps += (v_cmd - self.v_mps).clamp(-BASE_ACCEL * dt, BASE_ACCEL * dt);
        self.w_radps += (w_cmd - self.w_radps).clamp(-YAW_ACCEL * dt, YAW_ACCEL * dt);
        self.yaw_rad += self.w_radps * dt;
        self.x_m += self.v_mps * self.yaw_rad.cos() * dt;
        self.y_m += self.v_mps * self.yaw_rad.sin() * dt;
        self.travelled_m += (self.v_mps * dt).abs() as f64;
        if let Some(b) = p.bodies.get_mut(self.base) {
            b.set_next_kinematic_position(base_pose(self.x_m, self.y_m, self.yaw_rad));
        }
        if self.spec.has_lift() {
            let travel = self.spec.lift_travel_m() as f32;
            let (_, actual) = self.carriage_offset(p);
            if std::mem::take(&mut self.hold_lift_here) {
                self.lift_target_m = actual.max(0.0);
            }
            if !held {
                match self.commands.lift_mode {
                    // The target leads the carriage by at most 2 cm: a stalled lift does
                    // not wind up a target it would jump to later.
                    lift_mode::VELOCITY => {
                        self.lift_target_m = (self.lift_target_m + self.commands.lift_value * dt)
                            .clamp(actual - 0.02, actual + 0.02);
                    }
                    lift_mode::POSITION => {
                        let step = 0.1 * dt;
                        self.lift_target_m +=
                            (self.commands.lift_value - self.lift_target_m).clamp(-step, step);
                    }
                    _ => {}
                }
            }
            self.lift_target_m = self.lift_target_m.clamp(0.0, travel);
            if let Some(j) = p.joints.get_mut(self.mount, true) {
                j.data
                    .set_motor_position(JointAxis::LinZ, self.lift_target_m, LIFT_N_PER_M, 250.0);
            }
        }
    }

    /// Measures the sensors after a step (with the robot's seeded sensor noise).
    pub fn sense(
        &mut self,
        p: &Physics,
        tick: u64,
        time_ns: u64,
        dt: f32,
        noise_scale: f32,
    ) -> payload::SensorFrame {
        use rand::Rng;
        let (wrist, lift) = self.carriage_offset(p);
        let touching = self.touching(p);
        let rng = &mut self.noise;
        let mut n = |sigma: f32| -> f32 {
            if noise_scale == 0.0 {
                return 0.0;
            }
            let u1: f32 = rng.r#gen::<f32>().max(1e-7);
            let u2: f32 = rng.r#gen::<f32>();
            noise_scale * sigma * (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
        };
        let carriage = p.bodies[self.carriage].position();
        let fwd = p.bodies[self.base].rotation() * Vector::X;
        let origin = carriage.translation + fwd * (GAP_AHEAD - GAP_HALF_DEPTH);
        let distance = p
            .cast_ray(origin, fwd, RAY_MAX_M, self.base, self.carriage)
            .unwrap_or(RAY_MAX_M);
        let mut f = payload::SensorFrame::default();
        f.jaw_force.force_n = (self.jaws.force_n + n(0.3)).max(0.0);
        f.contact.touching = u8::from(touching || self.grip.is_some());
        f.contact.gripping = u8::from(self.grip.is_some());
        f.opening.opening_m = self.jaws.opening_m;
        f.lift.height_m = lift.max(0.0) + n(0.0005);
        f.odometry = payload::Odometry {
            x_m: self.x_m as f64,
            y_m: self.y_m as f64,
            yaw_rad: self.yaw_rad as f64,
            v_mps: self.v_mps,
            w_radps: self.w_radps,
            travelled_m: self.travelled_m,
        };
        f.imu.accel_mps2 = [
            (self.v_mps - self.prev_v_mps) / dt + n(0.02),
            self.v_mps * self.w_radps + n(0.02),
            n(0.02),
        ];
        f.imu.gyro_radps = [n(0.002), n(0.002), self.w_radps + n(0.002)];
        f.range = payload::Range {
            distance_m: (distance + n(0.002)).max(0.0),
            max_m: RAY_MAX_M,
        };
        f.load.forward_n = wrist * WRIST_N_PER_M + n(0.1);
        f.load.vertical_n = if self.spec.has_lift() {
            (self.lift_target_m - lift) * LIFT_N_PER_M
        } else {
            0.0
        };
        f.status = payload::Status {
            motors_held: u8::from(self.hold != hold_reason::NONE),
            hold_reason: self.hold,
            rejected_commands: self.rejected,
        };
        f.stamp = payload::Stamp { tick, time_ns };
        f
    }

    /// Whether anything but the floor is inside the jaw volume.
    pub fn touching(&self, p: &Physics) -> bool {
        p.narrow_phase
            .intersection_pairs_with(self.gap)
            .any(|(_, _, hit)| hit)
    }

    /// Resizes the jaw volume to the current opening (vertical or horizontal jaws).
    pub fn shape_jaws(&self, p: &mut Physics) {
        let half_open = (self.jaws.opening_m / 2.0).max(0.004);
        let shape = if self.vertical_jaws() {
            SharedShape::cuboid(GAP_HALF_DEPTH, PAD_HALF_WIDTH, half_open)
        } else {
            SharedShape::cuboid(GAP_HALF_DEPTH, half_open, 0.02)
        };
        if let Some(c) = p.colliders.get_mut(self.gap) {
            c.set_shape(shape);
        }
    }
}
