//! The robots still free while the allocator assigns them.

use manyhands_shared::catalog::{Catalog, RobotType};

/// Free robots per catalog type, handed out in catalog order (`lift-1`, `lift-2`, …).
#[derive(Debug, Clone)]
pub struct Pool<'a> {
    catalog: &'a Catalog,
    taken: Vec<u32>,
}

impl<'a> Pool<'a> {
    /// Every robot of the catalog free.
    pub fn new(catalog: &'a Catalog) -> Pool<'a> {
        Pool {
            catalog,
            taken: vec![0; catalog.robot_type.len()],
        }
    }

    /// The catalog.
    pub fn catalog(&self) -> &'a Catalog {
        self.catalog
    }

    /// How many robots of type `t` (index) are still free.
    pub fn free(&self, t: usize) -> u32 {
        self.catalog.robot_type[t].count - self.taken[t]
    }

    /// Types with at least one free robot, with their index.
    pub fn types(&self) -> impl Iterator<Item = (usize, &'a RobotType)> + '_ {
        self.catalog
            .robot_type
            .iter()
            .enumerate()
            .filter(move |(i, _)| self.free(*i) > 0)
    }

    /// Takes `n` free robots of type `t`; returns their ids.
    pub fn take(&mut self, t: usize, n: u32) -> Vec<String> {
        let name = &self.catalog.robot_type[t].name;
        let ids = (0..n)
            .map(|k| format!("{name}-{}", self.taken[t] + k + 1))
            .collect();
        self.taken[t] += n;
        ids
    }
}
