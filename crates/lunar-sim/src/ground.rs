//! The terrain as the physics sees it: a parry `HeightField` built from a
//! [`HeightGrid`], and height queries that read the grid directly.
//!
//! Reading the grid (instead of casting rays) is exact, allocation-free and about
//! a hundred times cheaper than a ray cast, which matters for the 187-point height
//! scan taken every policy step. To give the same answer as the collider, the
//! query uses parry's own triangulation of each cell (tested against ray casts).

use std::sync::Arc;

use rapier3d::prelude::*;

use crate::terrain::{HeightGrid, Terrain};

/// Rotation taking parry's heightfield frame (rows along local z, columns along
/// local x, heights along local y) to the world (x forward, y left, z up):
/// local x → world y, local y → world z, local z → world x. It is the proper
/// rotation of 120° about (1, 1, 1)/√3, so grid row `ix` runs along world x and
/// column `iy` along world y, exactly the [`HeightGrid`] layout.
fn heightfield_rotation() -> Rotation {
    Rotation::from_xyzw(0.5, 0.5, 0.5, 0.5)
}

/// A terrain shared (read-only) by every world of a pool.
#[derive(Clone)]
pub struct Ground {
    terrain: Arc<Terrain>,
    shape: SharedShape,
    pose: Pose,
    /// Parry's vertex coordinates along world x and y, relative to the centre, m.
    vertices: Arc<[Vec<f64>; 2]>,
}

impl Ground {
    /// Builds the collision shape once; clones of the returned value share it.
    pub fn new(terrain: Terrain) -> Self {
        let g = &terrain.grid;
        assert!(
            g.nx >= 2 && g.ny >= 2,
            "a height grid needs at least 2x2 samples"
        );
        assert_eq!(g.heights.len(), g.nx * g.ny, "height grid size mismatch");
        // Parry's matrix is column-major with rows along world x (see
        // `heightfield_rotation`): entry (ix, iy) lives at ix + iy * nx.
        let mut column_major = vec![0.0; g.nx * g.ny];
        for ix in 0..g.nx {
            for iy in 0..g.ny {
                column_major[ix + iy * g.nx] = g.heights[ix * g.ny + iy];
            }
        }
        let heights = rapier3d::parry::utils::Array2::new(g.nx, g.ny, column_major);
        let extent_x = (g.nx - 1) as f32 * g.cell;
        let extent_y = (g.ny - 1) as f32 * g.cell;
        let shape = SharedShape::heightfield(heights, Vector::new(extent_y, 1.0, extent_x));
        let centre = Vector::new(
            g.origin[0] + 0.5 * extent_x,
            g.origin[1] + 0.5 * extent_y,
            0.0,
        );
        let pose = Pose::from_parts(centre, heightfield_rotation());
        let vertices = Arc::new([
            parry_vertices(g.nx, extent_x),
            parry_vertices(g.ny, extent_y),
        ]);
        Self {
            terrain: Arc::new(terrain),
            shape,
            pose,
            vertices,
        }
    }

    /// The terrain this ground was built from.
    pub fn terrain(&self) -> &Terrain {
        &self.terrain
    }

    /// The height grid.
    pub fn grid(&self) -> &HeightGrid {
        &self.terrain.grid
    }

    /// The parry heightfield (in its own Y-up frame).
    pub fn shape(&self) -> &SharedShape {
        &self.shape
    }

    /// World pose of the heightfield collider.
    pub fn pose(&self) -> Pose {
        self.pose
    }

    /// Terrain height (world z, m) under the point (x, y), on the same triangles
    /// as the collider. Outside the grid the nearest edge point is used.
    pub fn height_at(&self, x: f32, y: f32) -> f32 {
        self.height_at_f64(x as f64, y as f64) as f32
    }

    /// [`Ground::height_at`] in f64.
    ///
    /// The vertices are placed where parry places them, `(-0.5 + j/(n-1))·extent`
    /// in f32 about the collider's centre, not at the ideal `origin + j·cell`:
    /// the two differ by up to ~1 µm on a 24 m grid, which on a steep crater wall
    /// would show as a height difference of the same order.
    pub fn height_at_f64(&self, x: f64, y: f64) -> f64 {
        let g = &self.terrain.grid;
        let centre = self.pose.translation;
        // Heightfield-local coordinates: rows along world x, columns along world y.
        let (row, fx) = parry_cell(x - centre.x as f64, &self.vertices[0]);
        let (col, fy) = parry_cell(y - centre.y as f64, &self.vertices[1]);
        let h = |i: usize, j: usize| g.heights[i * g.ny + j] as f64;
        let (h00, h10, h01, h11) = (
            h(row, col),
            h(row + 1, col),
            h(row, col + 1),
            h(row + 1, col + 1),
        );
        // Parry splits each cell along the diagonal from (row + 1, col) to (row, col + 1).
        if fx + fy <= 1.0 {
            h00 + fx * (h10 - h00) + fy * (h01 - h00)
        } else {
            h11 + (1.0 - fx) * (h01 - h11) + (1.0 - fy) * (h10 - h11)
        }
    }
}

/// Parry's vertex coordinates along one axis with `n` samples spanning
/// `extent` m, relative to the centre: `(-0.5 + j/(n-1))·extent`, in f32 as parry
/// computes them.
fn parry_vertices(n: usize, extent: f32) -> Vec<f64> {
    let unit = 1.0f32 / (n as f32 - 1.0);
    (0..n)
        .map(|j| ((-0.5 + unit * j as f32) * extent) as f64)
        .collect()
}

/// The cell index along one axis whose vertices are `v`, and the fraction of
/// the way across it, for a coordinate `u` (m, relative to the centre);
/// clamped to the grid.
fn parry_cell(u: f64, v: &[f64]) -> (usize, f64) {
    let n = v.len();
    let cell = (v[n - 1] - v[0]) / (n - 1) as f64;
    let guess = ((u - v[0]) / cell).floor();
    let mut j = (guess.max(0.0) as usize).min(n - 2);
    while j > 0 && u < v[j] {
        j -= 1;
    }
    while j + 2 < n && u >= v[j + 1] {
        j += 1;
    }
    (j, ((u - v[j]) / (v[j + 1] - v[j])).clamp(0.0, 1.0))
}
