//! The simulated world: physics, robots and objects, advanced one fixed tick at a time.
//! Deterministic: the same scene, seed and commands give bit-identical trajectories
//! (checked with a running digest of every body's pose).

use rapier3d::prelude::*;
use serde::Serialize;

use manyhands_basic_nodes::payload::{Commands, SensorFrame, hold_reason};
use manyhands_shared::catalog::Catalog;

use crate::grasp::{GripEvent, GripEventKind, grip_after_step, jaws_before_step};
use crate::objects::{self, Object};
use crate::physics::{Physics, groups};
use crate::robot::Robot;
use crate::scene::{Scene, SceneError};
use crate::success::{Collision, Success};

/// The world's fixed step, seconds (100 Hz).
pub const DT_S: f32 = 0.01;

/// One tick of the record: every robot and body.
#[derive(Debug, Clone, Serialize)]
pub struct TickRecord {
    /// Tick.
    pub tick: u64,
    /// Simulated time, seconds.
    pub t_s: f64,
    /// Per robot: x, y, yaw, lift height, opening, jaw force, held (0/1), lift target.
    pub robots: Vec<[f32; 8]>,
    /// Per robot: commanded v, w, lift mode, lift value, gripper mode, gripper value.
    pub commands: Vec<[f32; 6]>,
    /// Per object body: x, y, z, qx, qy, qz, qw.
    pub bodies: Vec<[f32; 7]>,
    /// The predicate's measures.
    pub measures: crate::success::Measures,
}

/// A built world.
pub struct World {
    /// The rapier world.
    pub physics: Physics,
    /// The robots, scene order.
    pub robots: Vec<Robot>,
    /// The objects.
    pub objects: Vec<Object>,
    /// The scene.
    pub scene: Scene,
    /// The next tick to simulate.
    pub tick: u64,
    /// Whether the grip of robot i slipped and awaits reopening.
    slipped: Vec<bool>,
    /// Grip events so far.
    pub grip_events: Vec<GripEvent>,
    /// Collisions so far (first per robot pair).
    pub collisions: Vec<Collision>,
    /// The task's predicate.
    pub success: Success,
    /// Every tick's record.
    pub records: Vec<TickRecord>,
    /// Sensor noise multiplier (0: exact sensors).
    pub noise_scale: f32,
    last_commands: Vec<Commands>,
    table: Option<ColliderHandle>,
    digest: blake3::Hasher,
}

impl std::fmt::Debug for World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("World")
            .field("tick", &self.tick)
            .field("robots", &self.robots.len())
            .finish_non_exhaustive()
    }
}

impl World {
    /// Builds the scene. Robot types come from `catalog`; `seed` seeds sensor noise.
    pub fn new(
        scene: Scene,
        catalog: &Catalog,
        seed: u64,
        noise_scale: f32,
    ) -> Result<World, SceneError> {
        scene.validate("scene", catalog)?;
        let mut physics = Physics::new(DT_S);
        let floor = ColliderBuilder::cuboid(20.0, 20.0, 0.05)
            .translation(Vector::new(0.0, 0.0, -0.05))
            .friction(scene.floor_friction as f32)
            .friction_combine_rule(CoefficientCombineRule::Min)
            .collision_groups(InteractionGroups::new(
                groups::FLOOR,
                groups::OBJECT,
                InteractionTestMode::And,
            ))
            .build();
        physics.colliders.insert(floor);
        let mut table = None;
        if let Some(t) = &scene.table {
            let top = ColliderBuilder::cuboid(
                t.half_extents_m[0] as f32,
                t.half_extents_m[1] as f32,
                0.015,
            )
            .translation(Vector::new(
                t.center_m[0] as f32,
                t.center_m[1] as f32,
                t.height_m as f32 - 0.015,
            ))
            .friction(0.6)
            .collision_groups(InteractionGroups::new(
                groups::FIXED,
                groups::OBJECT | groups::ROBOT | groups::SENSOR,
                InteractionTestMode::And,
            ))
            .build();
            table = Some(physics.colliders.insert(top));
        }
        let objects: Vec<Object> = scene
            .object
            .iter()
            .map(|o| {
                let support = if o.on_table {
                    scene
                        .table
                        .as_ref()
                        .map(|t| t.height_m as f32)
                        .unwrap_or(0.0)
                } else {
                    0.0
                };
                objects::build(&mut physics, o, support)
            })
            .collect();
        let robots: Vec<Robot> = scene
            .robot
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let spec = catalog.get(&r.robot_type).expect("validated above");
                Robot::build(
                    &mut physics,
                    r,
                    spec,
                    seed.wrapping_mul(1_000_003).wrapping_add(i as u64),
                )
            })
            .collect();
        // Let contacts settle before the first tick anyone sees.
        for _ in 0..20 {
            physics.step();
        }
        let main = objects.first().ok_or_else(|| SceneError::Invalid {
            path: "scene".into(),
            field: "object".into(),
            reason: "the scene needs an object".into(),
        })?;
        let success = Success::new(scene.task, &physics, main);
        let n = robots.len();
        Ok(World {
            physics,
            robots,
            objects,
            scene,
            tick: 0,
            slipped: vec![false; n],
            grip_events: Vec::new(),
            collisions: Vec::new(),
            success,
            records: Vec::new(),
            noise_scale,
            last_commands: vec![Commands::default(); n],
            table,
            digest: blake3::Hasher::new(),
        })
    }

    /// Simulated time of the current tick, nanoseconds.
    pub fn time_ns(&self) -> u64 {
        self.time_ns_at(self.tick)
    }

    /// Simulated time of tick `tick`, nanoseconds.
    pub fn time_ns_at(&self, tick: u64) -> u64 {
        tick * (DT_S as f64 * 1e9).round() as u64
    }

    /// Every robot's sensors at the current tick.
    pub fn sense(&mut self) -> Vec<SensorFrame> {
        let (tick, t) = (self.tick, self.time_ns());
        let noise = self.noise_scale;
        let p = &self.physics;
        self.robots
            .iter_mut()
            .map(|r| r.sense(p, tick, t, DT_S, noise))
            .collect()
    }

    /// Gives robot `i` its commands for the coming step (`None`: nothing new).
    /// Returns how many values were refused or clamped.
    pub fn command(&mut self, i: usize, c: &Commands) -> u32 {
        let r = &mut self.robots[i];
        if r.hold != hold_reason::NONE {
            return 0;
        }
        self.last_commands[i] = *c;
        r.accept(&c.base, &c.lift, &c.gripper)
    }

    /// Puts robot `i`'s motors in safe hold, or lifts the hold.
    pub fn set_hold(&mut self, i: usize, reason: u8) {
        if reason == hold_reason::NONE {
            self.robots[i].hold = hold_reason::NONE;
        } else if self.robots[i].hold != reason {
            let p = &self.physics;
            self.robots[i].set_hold(p, reason);
        }
    }

    /// Advances the world by one tick.
    pub fn step(&mut self) {
        let tick = self.tick;
        for (i, r) in self.robots.iter_mut().enumerate() {
            r.actuate(&mut self.physics, DT_S);
            jaws_before_step(
                &mut self.physics,
                r,
                &self.objects,
                DT_S,
                tick,
                &mut self.slipped[i],
                &mut self.grip_events,
            );
        }
        self.physics.step();
        for (i, r) in self.robots.iter_mut().enumerate() {
            grip_after_step(
                &mut self.physics,
                r,
                &self.objects,
                tick,
                &mut self.slipped[i],
                &mut self.grip_events,
            );
        }
        self.detect_collisions();
        if let Some(o) = self.objects.first() {
            self.success.update(&self.physics, o, tick);
        }
        self.record(tick);
        self.tick += 1;
    }

    fn detect_collisions(&mut self) {
        for (i, r) in self.robots.iter().enumerate() {
            for pair in self
                .physics
                .narrow_phase
                .contact_pairs_with(r.base_collider)
            {
                let other = if pair.collider1 == r.base_collider {
                    pair.collider2
                } else {
                    pair.collider1
                };
                let with = if Some(other) == self.table {
                    "the table".to_string()
                } else if let Some(j) = self.robots.iter().position(|x| x.base_collider == other) {
                    if j < i {
                        continue;
                    }
                    self.robots[j].id.clone()
                } else {
                    continue;
                };
                let penetrating = pair
                    .find_deepest_contact()
                    .is_some_and(|(_, c)| c.dist <= 0.0);
                if penetrating
                    && !self
                        .collisions
                        .iter()
                        .any(|c| c.robot == r.id && c.with == with)
                {
                    self.collisions.push(Collision {
                        tick: self.tick,
                        robot: r.id.clone(),
                        with,
                    });
                }
            }
        }
    }

    fn record(&mut self, tick: u64) {
        let p = &self.physics;
        let robots: Vec<[f32; 8]> = self
            .robots
            .iter()
            .map(|r| {
                let (_, lift) = r.carriage_offset(p);
                [
                    r.x_m,
                    r.y_m,
                    r.yaw_rad,
                    lift,
                    r.jaws.opening_m,
                    r.jaws.force_n,
                    f32::from(u8::from(r.hold != hold_reason::NONE)),
                    r.lift_target_m,
                ]
            })
            .collect();
        let commands: Vec<[f32; 6]> = self
            .robots
            .iter()
            .zip(&self.last_commands)
            .map(|(r, c)| {
                [
                    r.commands.v_mps,
                    r.commands.w_radps,
                    c.lift.mode as f32,
                    c.lift.value,
                    r.jaws.mode as f32,
                    r.jaws.target,
                ]
            })
            .collect();
        let mut bodies = Vec::new();
        for o in &self.objects {
            for &b in &o.bodies {
                let pose = p.bodies[b].position();
                let (t, q) = (pose.translation, pose.rotation);
                bodies.push([t.x, t.y, t.z, q.x, q.y, q.z, q.w]);
            }
        }
        // Every body, robots included, into the digest: bit for bit.
        for (_, b) in p.bodies.iter() {
            let pose = b.position();
            for v in [
                pose.translation.x,
                pose.translation.y,
                pose.translation.z,
                pose.rotation.x,
                pose.rotation.y,
                pose.rotation.z,
                pose.rotation.w,
            ] {
                self.digest.update(&v.to_bits().to_le_bytes());
            }
        }
        self.records.push(TickRecord {
            tick,
            t_s: tick as f64 * DT_S as f64,
            robots,
            commands,
            bodies,
            measures: self.success.last,
        });
    }

    /// Digest of every body's pose at every tick so far, hex.
    pub fn digest(&self) -> String {
        self.digest.clone().finalize().to_hex().to_string()
    }

    /// Whether an object was dropped: a grip slipped while its object was clear of
    /// its support by more than 2 cm.
    pub fn dropped(&self) -> bool {
        self.grip_events.iter().any(
            |e| matches!(e.kind, GripEventKind::Slipped { clearance_m, .. } if clearance_m > 0.02),
        )
    }

    /// Index of robot `id`.
    pub fn robot_index(&self, id: &str) -> Option<usize> {
        self.robots.iter().position(|r| r.id == id)
    }
}
