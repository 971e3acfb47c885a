//! The rapier3d world: bodies, colliders, joints and one fixed time step.
//!
//! rapier 0.36 does its math in glam (`Vector` = `Vec3`, `Pose` = `Pose3`, f32),
//! re-exported by rapier; this crate uses those types and nothing else.

use rapier3d::prelude::*;

/// Collision groups.
pub mod groups {
    use rapier3d::prelude::Group;
    /// The floor.
    pub const FLOOR: Group = Group::GROUP_1;
    /// Fixed furniture (the table).
    pub const FIXED: Group = Group::GROUP_2;
    /// The objects the robots manipulate.
    pub const OBJECT: Group = Group::GROUP_3;
    /// Robot bases.
    pub const ROBOT: Group = Group::GROUP_4;
    /// Jaw sensors.
    pub const SENSOR: Group = Group::GROUP_5;
}

/// Everything rapier needs, stepped with a fixed `dt`.
pub struct Physics {
    /// Gravity, m/s².
    pub gravity: Vector,
    /// Integration parameters (fixed dt).
    pub params: IntegrationParameters,
    pipeline: PhysicsPipeline,
    /// Islands.
    pub islands: IslandManager,
    /// Broad phase.
    pub broad_phase: BroadPhaseBvh,
    /// Narrow phase.
    pub narrow_phase: NarrowPhase,
    /// Bodies.
    pub bodies: RigidBodySet,
    /// Colliders.
    pub colliders: ColliderSet,
    /// Joints between bodies.
    pub joints: ImpulseJointSet,
    multibody: MultibodyJointSet,
    soft: SoftBodySet,
    ccd: CCDSolver,
}

impl std::fmt::Debug for Physics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Physics")
            .field("bodies", &self.bodies.len())
            .field("colliders", &self.colliders.len())
            .finish_non_exhaustive()
    }
}

/// Solver substeps per step: joint motors and grips stay stiff with a 10 ms step.
pub const SUBSTEPS: usize = 8;

impl Physics {
    /// An empty world with z up and a fixed step of `dt_s` seconds.
    pub fn new(dt_s: f32) -> Physics {
        let params = IntegrationParameters {
            dt: dt_s,
            num_solver_iterations: SUBSTEPS,
            ..Default::default()
        };
        Physics {
            gravity: Vector::new(0.0, 0.0, -9.81),
            params,
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase: BroadPhaseBvh::new(),
            narrow_phase: NarrowPhase::new(),
            bodies: RigidBodySet::new(),
            colliders: ColliderSet::new(),
            joints: ImpulseJointSet::new(),
            multibody: MultibodyJointSet::new(),
            soft: SoftBodySet::new(),
            ccd: CCDSolver::new(),
        }
    }

    /// The time of one solver substep, seconds (joint impulses are per substep).
    pub fn substep_dt(&self) -> f32 {
        self.params.dt / SUBSTEPS as f32
    }

    /// Advances the world by one step.
    pub fn step(&mut self) {
        self.pipeline.step(
            self.gravity,
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.joints,
            &mut self.multibody,
            &mut self.soft,
            &mut self.ccd,
            &(),
            &(),
        );
    }

    /// Adds a body with its colliders.
    pub fn add_body(
        &mut self,
        body: RigidBody,
        colliders: Vec<Collider>,
    ) -> (RigidBodyHandle, Vec<ColliderHandle>) {
        let h = self.bodies.insert(body);
        let cs = colliders
            .into_iter()
            .map(|c| self.colliders.insert_with_parent(c, h, &mut self.bodies))
            .collect();
        (h, cs)
    }

    /// Removes a joint.
    pub fn remove_joint(&mut self, j: ImpulseJointHandle) {
        self.joints.remove(j, true);
    }

    /// A short-lived query view (after a step).
    pub fn cast_ray(
        &self,
        origin: Vector,
        dir: Vector,
        max_m: f32,
        exclude: RigidBodyHandle,
        also_exclude: RigidBodyHandle,
    ) -> Option<f32> {
        let skip = |_h: ColliderHandle, c: &Collider| {
            c.parent() != Some(exclude) && c.parent() != Some(also_exclude)
        };
        let filter = QueryFilter::default().exclude_sensors().predicate(&skip);
        let qp = self.broad_phase.as_query_pipeline(
            self.narrow_phase.query_dispatcher(),
            &self.bodies,
            &self.colliders,
            filter,
        );
        let ray = Ray::new(origin, dir.normalize());
        qp.cast_ray(&ray, max_m, true).map(|(_, toi)| toi)
    }
}
