//! Seeded lunar terrain: a regular height grid built from the physical facts of SPEC §3.
//!
//! Model (details and sources in `docs/TERRAIN.md`): height = fractal regolith roughness (fBm,
//! Hurst exponent ≈ 0.8, a few cm RMS at 5 cm – 1 m) + low-frequency hills + gentle slopes +
//! simple craters drawn from a power-law size-frequency distribution + half-buried boulders drawn
//! from the Golombek & Rapp rock-abundance law. The grid is split into square tiles (default
//! 8 m) on which robots spawn; in the [`TerrainPreset::Curriculum`] preset tile rows rise in
//! difficulty and columns cycle through terrain kinds, with parameters blended between tile
//! centres so the surface is continuous across seams.
//!
//! Layout: tile `row` spans x ∈ [origin_x + row·size, origin_x + (row+1)·size] and tile `col`
//! spans y likewise; the whole grid is centred on the world origin, so with an odd number of
//! rows and columns the middle tile's centre is (0, 0). Everything is deterministic for a given
//! [`TerrainConfig`]: all randomness comes from ChaCha8 seeded with `cfg.seed`.

mod craters;
mod noise;
mod render;
mod rocks;

pub use craters::{
    crater_number_density, crater_profile, sample_crater_diameter, stamp_crater, Crater,
    CraterShapeParams, EJECTA_CUTOFF_RADII,
};
pub use render::{render_png, render_size, RenderOptions};
pub use rocks::{
    rock_cumulative_area_fraction, rock_number_density, rock_q, sample_rock_diameter,
    sample_rock_diameters, stamp_rock, Rock,
};

use noise::Fbm;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Largest grid accepted by [`TerrainConfig::validate`], in samples (25 M samples = 100 MB of
/// f32), so that a typo in a config cannot exhaust memory.
pub const MAX_GRID_SAMPLES: usize = 25_000_000;

/// Largest expected number of craters or rocks accepted by [`TerrainConfig::validate`], so a bad
/// density cannot make generation run for minutes.
pub const MAX_FEATURES: f64 = 2_000_000.0;

/// Fraction of `roughness_rms` kept at difficulty 0: even the easiest tile keeps some regolith
/// texture (difficulty δ scales roughness by `ROUGHNESS_FLOOR + (1 − ROUGHNESS_FLOOR)·δ`).
pub const ROUGHNESS_FLOOR: f32 = 0.2;

/// Regular height grid in the world frame (z up). Sample (ix, iy) is at
/// `x = origin[0] + ix*cell`, `y = origin[1] + iy*cell`; `heights[ix * ny + iy]` in metres.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HeightGrid {
    /// Number of samples along x.
    pub nx: usize,
    /// Number of samples along y.
    pub ny: usize,
    /// Sample spacing, m (the same along x and y).
    pub cell: f32,
    /// World (x, y) of sample (0, 0), m.
    pub origin: [f32; 2],
    /// Heights, m, x-major: `heights[ix * ny + iy]`.
    pub heights: Vec<f32>,
}

/// One square tile of the terrain on which robots spawn; difficulty in [0, 1].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Tile {
    /// World (x, y) of the tile centre, m.
    pub center: [f32; 2],
    /// Edge length, m.
    pub size: f32,
    /// Tile index along x (curriculum: difficulty level, 0 = easiest).
    pub row: usize,
    /// Tile index along y (curriculum: terrain kind, see [`TileKind::for_column`]).
    pub col: usize,
    /// Scale applied to the configured feature amplitudes on this tile, in [0, 1]
    /// (0 for the flat preset).
    pub difficulty: f32,
}

/// A generated terrain: the height grid plus its tiles (row-major: `tiles[row * cols + col]`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Terrain {
    /// The heights.
    pub grid: HeightGrid,
    /// The spawn tiles, row-major.
    pub tiles: Vec<Tile>,
}

/// The discrete features placed while generating a terrain (for summaries, debugging and tests).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TerrainFeatures {
    /// Every crater stamped, in stamping order.
    pub craters: Vec<Crater>,
    /// Every rock stamped, in stamping order.
    pub rocks: Vec<Rock>,
}

/// Named starting points for a [`TerrainConfig`] (see [`TerrainConfig::preset`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TerrainPreset {
    /// Exactly zero height everywhere (debugging, baselines).
    Flat,
    /// Old mare: regolith roughness, sparse degraded craters, scattered rocks, gentle slope.
    Rough,
    /// Harder: dense, fresher (steeper) craters and more rocks.
    Craters,
    /// Harder: large low-frequency relief (≈ 0.6 m RMS at 16 m) and steeper slopes.
    Hills,
    /// Tiles in rows of rising difficulty (row 0 ≈ flat) and columns cycling terrain kinds.
    Curriculum,
}

impl TerrainPreset {
    /// Every preset, in documentation order.
    pub const ALL: [TerrainPreset; 5] = [
        TerrainPreset::Flat,
        TerrainPreset::Rough,
        TerrainPreset::Craters,
        TerrainPreset::Hills,
        TerrainPreset::Curriculum,
    ];

    /// The snake_case name used by serde, the CLI and file names.
    pub fn name(self) -> &'static str {
        match self {
            TerrainPreset::Flat => "flat",
            TerrainPreset::Rough => "rough",
            TerrainPreset::Craters => "craters",
            TerrainPreset::Hills => "hills",
            TerrainPreset::Curriculum => "curriculum",
        }
    }
}

impl std::fmt::Display for TerrainPreset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for TerrainPreset {
    type Err = String;
    /// Parses a snake_case preset name (case-insensitive), e.g. for the CLI.
    fn from_str(s: &str) -> Result<Self, String> {
        let lower = s.trim().to_ascii_lowercase();
        TerrainPreset::ALL
            .into_iter()
            .find(|p| p.name() == lower)
            .ok_or_else(|| {
                let names: Vec<&str> = TerrainPreset::ALL.iter().map(|p| p.name()).collect();
                format!(
                    "unknown terrain preset {s:?}; expected one of {}",
                    names.join(", ")
                )
            })
    }
}

/// Terrain kind of one curriculum column (`col % 4`); the single presets use [`TileKind::Mixed`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TileKind {
    /// Roughness + rocks (+ slope).
    Rough,
    /// Roughness + craters (+ slope).
    Craters,
    /// Roughness + hills (+ slope).
    Hills,
    /// Everything configured.
    Mixed,
}

impl TileKind {
    /// The kind of curriculum column `col`: Rough, Craters, Hills, Mixed, repeating.
    pub fn for_column(col: usize) -> TileKind {
        [
            TileKind::Rough,
            TileKind::Craters,
            TileKind::Hills,
            TileKind::Mixed,
        ][col % 4]
    }

    fn has_rocks(self) -> bool {
        matches!(self, TileKind::Rough | TileKind::Mixed)
    }
    fn has_craters(self) -> bool {
        matches!(self, TileKind::Craters | TileKind::Mixed)
    }
    fn has_hills(self) -> bool {
        matches!(self, TileKind::Hills | TileKind::Mixed)
    }
}

/// Every knob of the generator. Lengths in metres, angles in degrees.
///
/// Missing fields deserialize from [`TerrainConfig::default`] (the Rough preset), not from the
/// named `preset`; to start from another preset use [`TerrainConfig::preset`] and override.
/// The feature amplitudes are those of a tile of difficulty 1: a tile of difficulty δ gets
/// roughness × (0.2 + 0.8 δ), hills × δ, slope angle × δ, crater density × δ with crater
/// freshness × δ, and rock abundance k × δ.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TerrainConfig {
    /// Which preset this is; `Flat` forces zero height, `Curriculum` makes rows of rising
    /// difficulty and columns of different kinds, the others apply the fields uniformly.
    pub preset: TerrainPreset,
    /// Seed of the ChaCha8 generator; same config ⇒ same terrain.
    pub seed: u64,
    /// Grid spacing, m (default 0.05: a Go2 foot, r ≈ 0.022 m, spans about one cell).
    pub cell: f32,
    /// Tile edge, m (default 8); must be a whole number of cells.
    pub tile_size: f32,
    /// Number of tile rows, along x (curriculum: difficulty levels).
    pub rows: usize,
    /// Number of tile columns, along y (curriculum: kinds, see [`TileKind::for_column`]).
    pub cols: usize,
    /// Feature scale in [0, 1]: single presets use it on every tile, the curriculum's rows rise
    /// linearly from 0 (row 0) to it (last row).
    pub difficulty: f32,
    /// RMS height of the regolith roughness at difficulty 1, m (a few cm).
    pub roughness_rms: f32,
    /// Outer scale (longest wavelength) of the roughness, m. Default 2 m, so the field is
    /// self-affine (RMS height difference ∝ lag^H) over 5 cm – ~0.5 m and saturates beyond; the
    /// shortest wavelength is one cell.
    pub roughness_wavelength: f32,
    /// Hurst exponent H of the roughness (RMS height difference ∝ lag^H), in (0, 1]; 0.7–0.9.
    pub hurst: f32,
    /// RMS height of the low-frequency hills at difficulty 1, m.
    pub hill_rms: f32,
    /// Longest wavelength of the hills, m (they span it down to `roughness_wavelength`).
    pub hill_wavelength: f32,
    /// Ground slope along x at each tile row's centre at difficulty 1, degrees; the sign
    /// alternates from row to row (smooth ridges and valleys at the row seams).
    pub slope_deg: f32,
    /// Exponent b of the crater size-frequency law N(>D) ∝ D^-b (2 old mare – 2.8 fresh).
    pub crater_b: f32,
    /// Craters larger than 1 m per m² at difficulty 1 (lunar equilibrium ≈ 0.079).
    pub crater_density: f32,
    /// Smallest crater diameter, m.
    pub crater_d_min: f32,
    /// Largest crater diameter, m.
    pub crater_d_max: f32,
    /// depth/diameter of a fresh crater (≈ 0.2), depth measured rim crest to floor.
    pub crater_depth_fresh: f32,
    /// depth/diameter of a fully degraded crater (≈ 0.05).
    pub crater_depth_degraded: f32,
    /// rim height/diameter of a fresh crater (≈ 0.04); degraded rims scale with depth.
    pub crater_rim_fresh: f32,
    /// Degradation exponent κ: each crater's freshness is u^κ (u uniform), so κ > 1 makes most
    /// craters degraded (old surfaces), κ < 1 most fresh.
    pub crater_degradation: f32,
    /// Ejecta thickness exponent n, thickness ∝ (r/R)^-n (≈ 3).
    pub crater_ejecta_exponent: f32,
    /// Golombek & Rapp rock abundance k at difficulty 1 (0.01–0.1 on mare; 0 = no rocks).
    pub rock_k: f32,
    /// Smallest rock diameter placed, m (smaller ones are part of the roughness).
    pub rock_d_min: f32,
    /// Largest rock diameter placed, m.
    pub rock_d_max: f32,
    /// Largest rock height as a fraction of its diameter; each rock's is uniform in
    /// [0.5, 1] × this (0.5 = an exposed hemisphere).
    pub rock_height_ratio: f32,
}

impl Default for TerrainConfig {
    /// The Rough preset with seed 0: 3 × 3 tiles of 8 m (24 m × 24 m, 481 × 481 samples of
    /// 5 cm, 0.9 MB), centre tile at the origin; generates in ~25 ms (release or dev build).
    fn default() -> Self {
        TerrainConfig::preset(TerrainPreset::Rough, 0)
    }
}

impl TerrainConfig {
    /// The documented parameters of preset `p` (see the presets table in `docs/TERRAIN.md`).
    pub fn preset(p: TerrainPreset, seed: u64) -> Self {
        let rough = TerrainConfig {
            preset: TerrainPreset::Rough,
            seed,
            cell: 0.05,
            tile_size: 8.0,
            rows: 3,
            cols: 3,
            difficulty: 1.0,
            roughness_rms: 0.03,
            roughness_wavelength: 2.0,
            hurst: 0.8,
            hill_rms: 0.0,
            hill_wavelength: 16.0,
            slope_deg: 2.0,
            crater_b: 2.0,
            crater_density: 0.01,
            crater_d_min: 0.5,
            crater_d_max: 6.0,
            crater_depth_fresh: 0.2,
            crater_depth_degraded: 0.05,
            crater_rim_fresh: 0.04,
            crater_degradation: 2.0,
            crater_ejecta_exponent: 3.0,
            rock_k: 0.02,
            rock_d_min: 0.1,
            rock_d_max: 0.4,
            rock_height_ratio: 0.5,
        };
        match p {
            TerrainPreset::Flat => TerrainConfig {
                preset: p,
                difficulty: 0.0,
                roughness_rms: 0.0,
                slope_deg: 0.0,
                crater_density: 0.0,
                rock_k: 0.0,
                ..rough
            },
            TerrainPreset::Rough => rough,
            TerrainPreset::Craters => TerrainConfig {
                preset: p,
                crater_b: 2.5,
                crater_density: 0.06,
                crater_d_max: 8.0,
                crater_degradation: 0.5,
                rock_k: 0.04,
                rock_d_max: 0.5,
                ..rough
            },
            TerrainPreset::Hills => TerrainConfig {
                preset: p,
                hill_rms: 0.6,
                slope_deg: 6.0,
                ..rough
            },
            TerrainPreset::Curriculum => TerrainConfig {
                preset: p,
                rows: 10,
                cols: 8,
                roughness_rms: 0.05,
                hill_rms: 0.6,
                slope_deg: 8.0,
                crater_b: 2.5,
                crater_density: 0.06,
                crater_degradation: 0.7,
                rock_k: 0.06,
                rock_d_max: 0.5,
                ..rough
            },
        }
    }

    /// Number of grid cells along one tile edge.
    pub fn cells_per_tile(&self) -> usize {
        (self.tile_size / self.cell).round().max(0.0) as usize
    }

    /// Grid size (nx, ny) in samples: `rows·cells_per_tile + 1` by `cols·cells_per_tile + 1`.
    pub fn grid_dims(&self) -> (usize, usize) {
        let c = self.cells_per_tile();
        (
            self.rows.saturating_mul(c).saturating_add(1),
            self.cols.saturating_mul(c).saturating_add(1),
        )
    }

    /// Checks every field's range and the grid size; the message names the offending field.
    ///
    /// Why: configs come from users (CLI, TOML); [`generate`] relies on this to never produce
    /// NaN, spikes or a grid that exhausts memory.
    pub fn validate(&self) -> Result<(), String> {
        fn range(name: &str, v: f32, lo: f32, hi: f32) -> Result<(), String> {
            if v >= lo && v <= hi {
                Ok(())
            } else {
                Err(format!("{name} = {v} is outside [{lo}, {hi}]"))
            }
        }
        fn positive(name: &str, v: f32, hi: f32) -> Result<(), String> {
            if v > 0.0 && v <= hi {
                Ok(())
            } else {
                Err(format!("{name} = {v} must be > 0 and <= {hi}"))
            }
        }
        positive("tile_size", self.tile_size, 1000.0)?;
        positive("cell", self.cell, self.tile_size.min(10.0))?;
        let ratio = self.tile_size / self.cell;
        if (ratio - ratio.round()).abs() > 1e-3 * ratio.max(1.0) {
            return Err(format!(
                "tile_size = {} is not a whole number of cells of {} m",
                self.tile_size, self.cell
            ));
        }
        if !(1..=1000).contains(&self.rows) || !(1..=1000).contains(&self.cols) {
            return Err(format!(
                "rows = {} and cols = {} must both be in 1..=1000",
                self.rows, self.cols
            ));
        }
        let (nx, ny) = self.grid_dims();
        if nx.saturating_mul(ny) > MAX_GRID_SAMPLES {
            return Err(format!(
                "grid of {nx} x {ny} samples exceeds the limit of {MAX_GRID_SAMPLES}; \
                 use a larger cell or fewer tiles"
            ));
        }
        range("difficulty", self.difficulty, 0.0, 1.0)?;
        range("roughness_rms", self.roughness_rms, 0.0, 1.0)?;
        positive("roughness_wavelength", self.roughness_wavelength, 100.0)?;
        if self.roughness_rms > 0.0 && self.roughness_wavelength < self.cell {
            return Err(format!(
                "roughness_wavelength = {} must be at least one cell ({} m)",
                self.roughness_wavelength, self.cell
            ));
        }
        positive("hurst", self.hurst, 1.0)?;
        range("hill_rms", self.hill_rms, 0.0, 20.0)?;
        positive("hill_wavelength", self.hill_wavelength, 10_000.0)?;
        range("slope_deg", self.slope_deg, 0.0, 30.0)?;
        range("crater_b", self.crater_b, 1.0, 4.0)?;
        range("crater_density", self.crater_density, 0.0, 10.0)?;
        positive("crater_d_min", self.crater_d_min, 1000.0)?;
        range("crater_d_max", self.crater_d_max, self.crater_d_min, 1000.0)?;
        range("crater_depth_fresh", self.crater_depth_fresh, 0.0, 0.5)?;
        range(
            "crater_depth_degraded",
            self.crater_depth_degraded,
            0.0,
            self.crater_depth_fresh,
        )?;
        range("crater_rim_fresh", self.crater_rim_fresh, 0.0, 0.2)?;
        positive("crater_degradation", self.crater_degradation, 100.0)?;
        range(
            "crater_ejecta_exponent",
            self.crater_ejecta_exponent,
            1.0,
            10.0,
        )?;
        range("rock_k", self.rock_k, 0.0, 0.5)?;
        positive("rock_d_min", self.rock_d_min, 10.0)?;
        range("rock_d_max", self.rock_d_max, self.rock_d_min, 10.0)?;
        range("rock_height_ratio", self.rock_height_ratio, 0.0, 1.0)?;
        let area = (self.rows * self.cols) as f64 * (self.tile_size as f64).powi(2);
        let craters = area
            * crater_number_density(
                self.crater_density,
                self.crater_d_min,
                self.crater_d_max,
                self.crater_b,
            );
        let rocks = area * rock_number_density(self.rock_k, self.rock_d_min, self.rock_d_max);
        if craters > MAX_FEATURES || rocks > MAX_FEATURES {
            return Err(format!(
                "expected {craters:.0} craters and {rocks:.0} rocks; the limit is {MAX_FEATURES} \
                 of each: lower crater_density / rock_k or raise crater_d_min / rock_d_min"
            ));
        }
        Ok(())
    }

    fn crater_shape(&self) -> CraterShapeParams {
        CraterShapeParams {
            depth_fresh: self.crater_depth_fresh,
            depth_degraded: self.crater_depth_degraded,
            rim_fresh: self.crater_rim_fresh,
            ejecta_exponent: self.crater_ejecta_exponent,
        }
    }

    /// Difficulty of tile row `row`.
    fn row_difficulty(&self, row: usize) -> f32 {
        match self.preset {
            TerrainPreset::Flat => 0.0,
            TerrainPreset::Curriculum if self.rows > 1 => {
                self.difficulty * row as f32 / (self.rows - 1) as f32
            }
            _ => self.difficulty,
        }
    }

    fn tile_kind(&self, col: usize) -> TileKind {
        match self.preset {
            TerrainPreset::Curriculum => TileKind::for_column(col),
            _ => TileKind::Mixed,
        }
    }
}

/// Per-tile amplitudes after applying difficulty and kind.
#[derive(Clone, Copy, Debug, Default)]
struct TileParams {
    rough: f32,
    hill: f32,
    crater_density: f32,
    freshness: f32,
    rock_k: f32,
}

fn tile_params(cfg: &TerrainConfig, kind: TileKind, d: f32) -> TileParams {
    TileParams {
        rough: cfg.roughness_rms * (ROUGHNESS_FLOOR + (1.0 - ROUGHNESS_FLOOR) * d),
        hill: if kind.has_hills() {
            cfg.hill_rms * d
        } else {
            0.0
        },
        crater_density: if kind.has_craters() {
            cfg.crater_density * d
        } else {
            0.0
        },
        freshness: d,
        rock_k: if kind.has_rocks() {
            cfg.rock_k * d
        } else {
            0.0
        },
    }
}

impl HeightGrid {
    /// An all-zero grid of `nx` × `ny` samples spaced `cell` m from `origin` (m).
    pub fn flat(nx: usize, ny: usize, cell: f32, origin: [f32; 2]) -> Self {
        HeightGrid {
            nx,
            ny,
            cell,
            origin,
            heights: vec![0.0; nx * ny],
        }
    }

    /// Index of sample (ix, iy) in `heights`: `ix * ny + iy`.
    #[inline]
    pub fn index(&self, ix: usize, iy: usize) -> usize {
        debug_assert!(ix < self.nx && iy < self.ny);
        ix * self.ny + iy
    }

    /// World (x, y) of sample (ix, iy), m.
    #[inline]
    pub fn position(&self, ix: usize, iy: usize) -> [f32; 2] {
        [
            self.origin[0] + ix as f32 * self.cell,
            self.origin[1] + iy as f32 * self.cell,
        ]
    }

    /// (min corner, max corner) of the sampled area in world (x, y), m.
    pub fn extent(&self) -> ([f32; 2], [f32; 2]) {
        (
            self.origin,
            self.position(self.nx.saturating_sub(1), self.ny.saturating_sub(1)),
        )
    }

    /// (lowest, highest) height, m; (0, 0) for an empty grid.
    pub fn min_max(&self) -> (f32, f32) {
        if self.heights.is_empty() {
            return (0.0, 0.0);
        }
        self.heights
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &h| {
                (lo.min(h), hi.max(h))
            })
    }

    /// Bilinearly interpolated height (m) at world (x, y), clamped to the grid's extent.
    ///
    /// Why: spawn heights and ground checks between samples.
    pub fn height_at(&self, x: f32, y: f32) -> f32 {
        if self.nx == 0 || self.ny == 0 {
            return 0.0;
        }
        let fx = ((x - self.origin[0]) / self.cell).clamp(0.0, (self.nx - 1) as f32);
        let fy = ((y - self.origin[1]) / self.cell).clamp(0.0, (self.ny - 1) as f32);
        let ix = (fx.floor() as usize).min(self.nx.saturating_sub(2));
        let iy = (fy.floor() as usize).min(self.ny.saturating_sub(2));
        let tx = fx - ix as f32;
        let ty = fy - iy as f32;
        let ix1 = (ix + 1).min(self.nx - 1);
        let iy1 = (iy + 1).min(self.ny - 1);
        let h00 = self.heights[self.index(ix, iy)];
        let h10 = self.heights[self.index(ix1, iy)];
        let h01 = self.heights[self.index(ix, iy1)];
        let h11 = self.heights[self.index(ix1, iy1)];
        let a = h00 + tx * (h10 - h00);
        let b = h01 + tx * (h11 - h01);
        a + ty * (b - a)
    }

    /// Inclusive index ranges (ix0, ix1, iy0, iy1) of samples within `reach` m (per axis) of
    /// `center`, or None if that box misses the grid.
    pub(crate) fn cells_within(
        &self,
        center: [f32; 2],
        reach: f32,
    ) -> Option<(usize, usize, usize, usize)> {
        if self.nx == 0 || self.ny == 0 || reach.is_nan() || reach < 0.0 {
            return None;
        }
        let span = |c: f32, o: f32, n: usize| -> Option<(usize, usize)> {
            let lo = ((c - reach - o) / self.cell).ceil();
            let hi = ((c + reach - o) / self.cell).floor();
            let last = (n - 1) as f32;
            if !(hi >= 0.0 && lo <= last && lo <= hi) {
                return None;
            }
            Some((lo.max(0.0) as usize, hi.min(last) as usize))
        };
        let (ix0, ix1) = span(center[0], self.origin[0], self.nx)?;
        let (iy0, iy1) = span(center[1], self.origin[1], self.ny)?;
        Some((ix0, ix1, iy0, iy1))
    }
}

/// Draws a Poisson-distributed count with mean `mean` (0 for a non-positive mean).
pub(crate) fn sample_poisson<R: Rng>(rng: &mut R, mean: f64) -> usize {
    use rand_distr::Distribution;
    if mean.is_nan() || mean <= 0.0 {
        return 0;
    }
    match rand_distr::Poisson::new(mean) {
        Ok(p) => p.sample(rng) as usize,
        Err(_) => mean.round() as usize,
    }
}

fn smoothstep(t: f32) -> f32 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// For each sample index along one axis: the two tile indices whose centres bracket it and the
/// smoothstep weight of the second (parameters blend between tile centres).
fn blend_axis(n_samples: usize, cells_per_tile: usize, n_tiles: usize) -> Vec<(usize, usize, f32)> {
    (0..n_samples)
        .map(|i| {
            let u = i as f32 / cells_per_tile as f32 - 0.5;
            let t0 = (u.floor().max(0.0) as usize).min(n_tiles - 1);
            let t1 = (t0 + 1).min(n_tiles - 1);
            let w = if t1 == t0 {
                0.0
            } else {
                smoothstep(u - t0 as f32)
            };
            (t0, t1, w)
        })
        .collect()
}

/// (mean, standard deviation) of an fBm over the grid, estimated on a sub-lattice of ~64 k
/// samples (at least 16 k).
fn field_stats(f: &Fbm, grid: &HeightGrid) -> (f32, f32) {
    let n = grid.nx * grid.ny;
    let stride = ((n as f64 / 65_536.0).sqrt().round() as usize).max(1);
    let (mut s, mut s2, mut m) = (0.0f64, 0.0f64, 0usize);
    for ix in (0..grid.nx).step_by(stride) {
        for iy in (0..grid.ny).step_by(stride) {
            let p = grid.position(ix, iy);
            let v = f.sample(p[0], p[1]) as f64;
            s += v;
            s2 += v * v;
            m += 1;
        }
    }
    if m == 0 {
        return (0.0, 0.0);
    }
    let mean = s / m as f64;
    let var = (s2 / m as f64 - mean * mean).max(0.0);
    (mean as f32, var.sqrt() as f32)
}

/// Generates the terrain described by `cfg` (deterministic: ChaCha8 seeded from `cfg.seed`).
///
/// # Panics
/// If `cfg.validate()` fails; use [`generate_with_features`] to get the error instead.
pub fn generate(cfg: &TerrainConfig) -> Terrain {
    match generate_with_features(cfg) {
        Ok((t, _)) => t,
        Err(e) => panic!("invalid TerrainConfig: {e}"),
    }
}

/// Validates `cfg`, then generates its terrain and also returns the craters and rocks placed.
///
/// Order: roughness, hills and slope (blended between tile centres), then each tile's craters,
/// then each tile's rocks, all added to the height field.
pub fn generate_with_features(cfg: &TerrainConfig) -> Result<(Terrain, TerrainFeatures), String> {
    cfg.validate()?;
    let cpt = cfg.cells_per_tile();
    let (nx, ny) = cfg.grid_dims();
    let size = cpt as f32 * cfg.cell;
    let origin = [-0.5 * cfg.rows as f32 * size, -0.5 * cfg.cols as f32 * size];
    let mut grid = HeightGrid::flat(nx, ny, cfg.cell, origin);
    let mut tiles = Vec::with_capacity(cfg.rows * cfg.cols);
    let mut params = Vec::with_capacity(cfg.rows * cfg.cols);
    for row in 0..cfg.rows {
        let d = cfg.row_difficulty(row);
        for col in 0..cfg.cols {
            tiles.push(Tile {
                center: [
                    origin[0] + (row as f32 + 0.5) * size,
                    origin[1] + (col as f32 + 0.5) * size,
                ],
                size,
                row,
                col,
                difficulty: d,
            });
            params.push(tile_params(cfg, cfg.tile_kind(col), d));
        }
    }
    let mut features = TerrainFeatures::default();
    if cfg.preset == TerrainPreset::Flat {
        return Ok((Terrain { grid, tiles }, features));
    }

    // Stream 0: continuous fields. Streams 1 + 2·tile and 2 + 2·tile: that tile's craters and
    // rocks, so each tile's features do not depend on how many draws other tiles made.
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let rough = Fbm::new(&mut rng, cfg.roughness_wavelength, cfg.cell, cfg.hurst);
    let hill_min = cfg
        .roughness_wavelength
        .min(cfg.hill_wavelength)
        .max(2.0 * cfg.cell);
    let hills = Fbm::new(&mut rng, cfg.hill_wavelength, hill_min, 1.0);
    let slope_sign: f32 = if rng.random::<bool>() { 1.0 } else { -1.0 };

    let any_rough = params.iter().any(|p| p.rough > 0.0) && !rough.is_empty();
    let any_hill = params.iter().any(|p| p.hill > 0.0) && !hills.is_empty();
    let (r_mean, r_std) = if any_rough {
        field_stats(&rough, &grid)
    } else {
        (0.0, 0.0)
    };
    let (h_mean, h_std) = if any_hill {
        field_stats(&hills, &grid)
    } else {
        (0.0, 0.0)
    };
    let r_scale = if r_std > 0.0 { 1.0 / r_std } else { 0.0 };
    let h_scale = if h_std > 0.0 { 1.0 / h_std } else { 0.0 };

    let bx = blend_axis(nx, cpt, cfg.rows);
    let by = blend_axis(ny, cpt, cfg.cols);

    // Slope: each row is tilted along x by ±tan(slope·δ_row), alternating sign so heights stay
    // bounded; the signed gradient is blended between row centres and integrated along x.
    let slope_h = {
        let grad: Vec<f32> = bx
            .iter()
            .map(|&(r0, r1, w)| {
                let g = |r: usize| {
                    let sign = if r.is_multiple_of(2) {
                        slope_sign
                    } else {
                        -slope_sign
                    };
                    sign * (cfg.slope_deg * cfg.row_difficulty(r)).to_radians().tan()
                };
                g(r0) + w * (g(r1) - g(r0))
            })
            .collect();
        let mut h = vec![0.0f32; nx];
        for i in 1..nx {
            h[i] = h[i - 1] + 0.5 * (grad[i - 1] + grad[i]) * cfg.cell;
        }
        let mean = h.iter().map(|&v| v as f64).sum::<f64>() / nx as f64;
        h.iter_mut().for_each(|v| *v -= mean as f32);
        h
    };
    let any_slope = cfg.slope_deg > 0.0 && (0..cfg.rows).any(|r| cfg.row_difficulty(r) > 0.0);

    if any_rough || any_hill || any_slope {
        let cols = cfg.cols;
        let cell = cfg.cell;
        // Fills whole x-rows of the grid starting at `ix_start`; samples are independent, so the
        // result does not depend on how rows are split between threads.
        let fill = |ix_start: usize, chunk: &mut [f32]| {
            for (k, row) in chunk.chunks_exact_mut(ny).enumerate() {
                let ix = ix_start + k;
                let (r0, r1, wx) = bx[ix];
                let x = origin[0] + ix as f32 * cell;
                for (iy, h) in row.iter_mut().enumerate() {
                    let (c0, c1, wy) = by[iy];
                    let y = origin[1] + iy as f32 * cell;
                    let p00 = &params[r0 * cols + c0];
                    let p10 = &params[r1 * cols + c0];
                    let p01 = &params[r0 * cols + c1];
                    let p11 = &params[r1 * cols + c1];
                    let bl = |a: f32, b: f32, c: f32, d: f32| {
                        let lo = a + wx * (b - a);
                        let hi = c + wx * (d - c);
                        lo + wy * (hi - lo)
                    };
                    let mut v = if any_slope { slope_h[ix] } else { 0.0 };
                    if any_rough {
                        let a = bl(p00.rough, p10.rough, p01.rough, p11.rough);
                        if a > 0.0 {
                            v += a * (rough.sample(x, y) - r_mean) * r_scale;
                        }
                    }
                    if any_hill {
                        let a = bl(p00.hill, p10.hill, p01.hill, p11.hill);
                        if a > 0.0 {
                            v += a * (hills.sample(x, y) - h_mean) * h_scale;
                        }
                    }
                    *h = v;
                }
            }
        };
        parallel_rows(&mut grid.heights, nx, ny, &fill);
    }

    let shape = cfg.crater_shape();
    for (t, (tile, p)) in tiles.iter().zip(&params).enumerate() {
        let mut trng = ChaCha8Rng::seed_from_u64(cfg.seed);
        trng.set_stream(1 + 2 * t as u64);
        let mean = tile.size as f64
            * tile.size as f64
            * crater_number_density(
                p.crater_density,
                cfg.crater_d_min,
                cfg.crater_d_max,
                cfg.crater_b,
            );
        let n = sample_poisson(&mut trng, mean);
        for _ in 0..n {
            let d =
                sample_crater_diameter(&mut trng, cfg.crater_d_min, cfg.crater_d_max, cfg.crater_b);
            let c = random_point(&mut trng, tile);
            let u: f32 = trng.random();
            let fresh = u.powf(cfg.crater_degradation) * p.freshness;
            let crater = Crater::with_freshness(c, d, fresh, &shape);
            stamp_crater(&mut grid, &crater);
            features.craters.push(crater);
        }
    }
    for (t, (tile, p)) in tiles.iter().zip(&params).enumerate() {
        if p.rock_k <= 0.0 {
            continue;
        }
        let mut trng = ChaCha8Rng::seed_from_u64(cfg.seed);
        trng.set_stream(2 + 2 * t as u64);
        let area = tile.size * tile.size;
        for d in sample_rock_diameters(&mut trng, p.rock_k, cfg.rock_d_min, cfg.rock_d_max, area) {
            let center = random_point(&mut trng, tile);
            let aspect: f32 = trng.random_range(0.6..=1.0);
            let a = 0.5 * d / aspect.sqrt();
            let b = 0.5 * d * aspect.sqrt();
            let rock = Rock {
                center,
                diameter: d,
                height: d * cfg.rock_height_ratio * trng.random_range(0.5..=1.0),
                semi_axes: [a, b],
                angle: trng.random_range(0.0..std::f32::consts::PI),
            };
            stamp_rock(&mut grid, &rock);
            features.rocks.push(rock);
        }
    }
    Ok((Terrain { grid, tiles }, features))
}

/// Runs `fill(first_row, rows)` over the x-rows of `heights` on up to 8 scoped threads (one per
/// available core, only for grids above 100 k samples); a chunk whose thread cannot be spawned
/// is filled on the calling thread.
fn parallel_rows(
    heights: &mut [f32],
    nx: usize,
    ny: usize,
    fill: &(dyn Fn(usize, &mut [f32]) + Sync),
) {
    let threads = if nx * ny < 100_000 {
        1
    } else {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
            .clamp(1, 8)
    };
    if threads == 1 || ny == 0 {
        fill(0, heights);
        return;
    }
    let rows_per = nx.div_ceil(threads);
    let chunk_len = rows_per * ny;
    let mut failed = Vec::new();
    std::thread::scope(|s| {
        for (k, chunk) in heights.chunks_mut(chunk_len).enumerate() {
            let spawned = std::thread::Builder::new()
                .name("terrain".into())
                .spawn_scoped(s, move || fill(k * rows_per, chunk));
            if spawned.is_err() {
                failed.push(k);
            }
        }
    });
    // Chunks whose thread could not be spawned are filled here, once the others are done.
    for k in failed {
        let start = k * chunk_len;
        let end = (start + chunk_len).min(heights.len());
        fill(k * rows_per, &mut heights[start..end]);
    }
}

fn random_point<R: Rng>(rng: &mut R, tile: &Tile) -> [f32; 2] {
    let h = 0.5 * tile.size;
    [
        tile.center[0] + rng.random_range(-h..h),
        tile.center[1] + rng.random_range(-h..h),
    ]
}
