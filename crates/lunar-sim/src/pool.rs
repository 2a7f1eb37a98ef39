//! A rayon-parallel pool of worlds stepped in place.
//!
//! Worlds are split into one contiguous chunk per rayon thread, and each thread
//! runs its chunk for all the physics steps of a call before the pool
//! synchronises: a barrier on every physics step costs 12–27 % on 2 threads
//! (`shared/notes/RAPIER_PERFORMANCE.md` §6). The pool itself allocates nothing
//! per step; targets are copied from a caller-owned flat buffer.

use std::sync::Arc;

use rayon::prelude::*;

use crate::config::NUM_JOINTS;
use crate::world::{World, WorldTemplate};

/// N independent worlds sharing one template (robot model and terrain).
pub struct WorldPool {
    worlds: Vec<World>,
}

impl WorldPool {
    /// `n` worlds, each in the template's default standing state at the origin.
    pub fn new(template: &Arc<WorldTemplate>, n: usize) -> Self {
        let worlds = (0..n)
            .into_par_iter()
            .map(|_| World::new(template.clone()))
            .collect();
        Self { worlds }
    }

    /// Number of worlds.
    pub fn len(&self) -> usize {
        self.worlds.len()
    }

    /// True when the pool holds no world.
    pub fn is_empty(&self) -> bool {
        self.worlds.is_empty()
    }

    /// The worlds, for reading.
    pub fn worlds(&self) -> &[World] {
        &self.worlds
    }

    /// The worlds, for resets and per-world edits.
    pub fn worlds_mut(&mut self) -> &mut [World] {
        &mut self.worlds
    }

    fn chunk_len(&self) -> usize {
        self.worlds
            .len()
            .div_ceil(rayon::current_num_threads())
            .max(1)
    }

    /// Sets each world's PD targets from `targets` (N × 18, row per world, rad)
    /// and advances every world by `steps` physics steps.
    ///
    /// # Panics
    /// If `targets.len() != N * 18`.
    pub fn step(&mut self, targets: &[f32], steps: usize) {
        assert_eq!(
            targets.len(),
            self.worlds.len() * NUM_JOINTS,
            "targets must hold {} joints for each of {} worlds",
            NUM_JOINTS,
            self.worlds.len()
        );
        let chunk = self.chunk_len();
        self.worlds
            .par_chunks_mut(chunk)
            .zip(targets.par_chunks(chunk * NUM_JOINTS))
            .for_each(|(worlds, targets)| {
                for (world, t) in worlds.iter_mut().zip(targets.chunks_exact(NUM_JOINTS)) {
                    let t: &[f32; NUM_JOINTS] = t.try_into().expect("chunks_exact yields 18");
                    world.set_targets(t);
                    for _ in 0..steps {
                        world.step();
                    }
                }
            });
    }

    /// Runs `f` on every world in parallel, chunked like [`WorldPool::step`].
    /// `f` gets the world's index in the pool.
    pub fn for_each_mut<F>(&mut self, f: F)
    where
        F: Fn(usize, &mut World) + Sync,
    {
        let chunk = self.chunk_len();
        self.worlds
            .par_chunks_mut(chunk)
            .enumerate()
            .for_each(|(c, worlds)| {
                for (k, world) in worlds.iter_mut().enumerate() {
                    f(c * chunk + k, world);
                }
            });
    }
}
