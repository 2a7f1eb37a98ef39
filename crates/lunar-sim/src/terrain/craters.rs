//! Simple (bowl-shaped) impact craters: size-frequency sampling, shape and stamping.
//!
//! Facts (SPEC §3): the cumulative number of craters per area with diameter > D follows
//! N(>D) ∝ D^-b, b = 2 (equilibrium, old mare) .. 2.8 (fresh production); fresh simple craters have
//! depth ≈ 0.2·D (rim crest to floor) degrading to ≈ 0.05·D, inner walls 20–40°, outer flanks
//! 5–15°, rim height ≈ 0.04·D above the pre-impact surface.

use super::HeightGrid;
use rand::Rng;

/// Radius, in crater radii, at which the ejecta blanket is cut to zero height.
///
/// Why: the power-law ejecta profile never reaches zero; cutting it at 3 R keeps each crater's
/// footprint finite (the height left at 3 R is under 4 % of the rim height and is removed smoothly).
pub const EJECTA_CUTOFF_RADII: f32 = 3.0;

/// One simple crater, as stamped into a [`HeightGrid`]. All lengths in metres.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Crater {
    /// Centre (x, y) in the world frame, m.
    pub center: [f32; 2],
    /// Rim-crest diameter D, m.
    pub diameter: f32,
    /// Depth from rim crest to floor, m (Pike's convention for d/D).
    pub depth: f32,
    /// Rim-crest height above the pre-impact surface, m.
    pub rim_height: f32,
    /// Exponent n of the ejecta blanket's thickness ∝ (r/R)^-n outside the rim (McGetchin et al.
    /// 1973 found n ≈ 3).
    pub ejecta_exponent: f32,
}

impl Crater {
    /// Builds a crater of diameter `diameter` (m) and freshness `freshness` in [0, 1]
    /// (1 = fresh, 0 = fully degraded).
    ///
    /// Why: degradation lowers depth and rim together. Depth/diameter is interpolated linearly
    /// between `depth_degraded` and `depth_fresh` (≈ 0.05 and 0.2), and the rim height keeps the
    /// fresh rim/depth ratio: `rim_height = rim_fresh · D · (d/D) / depth_fresh`, so a fresh crater
    /// has rim ≈ 0.04·D and a degraded one ≈ 0.01·D.
    pub fn with_freshness(
        center: [f32; 2],
        diameter: f32,
        freshness: f32,
        shape: &CraterShapeParams,
    ) -> Self {
        let f = freshness.clamp(0.0, 1.0);
        let dd = shape.depth_degraded + (shape.depth_fresh - shape.depth_degraded) * f;
        let rim_ratio = if shape.depth_fresh > 0.0 {
            shape.rim_fresh * dd / shape.depth_fresh
        } else {
            0.0
        };
        Crater {
            center,
            diameter,
            depth: dd * diameter,
            rim_height: rim_ratio * diameter,
            ejecta_exponent: shape.ejecta_exponent,
        }
    }

    /// Radius of the crater's footprint (rim radius times [`EJECTA_CUTOFF_RADII`]), m.
    pub fn footprint_radius(&self) -> f32 {
        0.5 * self.diameter * EJECTA_CUTOFF_RADII
    }
}

/// The depth, rim and ejecta parameters shared by every crater of one terrain (see
/// [`Crater::with_freshness`]). Ratios are dimensionless (per metre of diameter).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CraterShapeParams {
    /// depth/diameter of a fresh crater (≈ 0.2).
    pub depth_fresh: f32,
    /// depth/diameter of a fully degraded crater (≈ 0.05).
    pub depth_degraded: f32,
    /// rim height/diameter of a fresh crater (≈ 0.04).
    pub rim_fresh: f32,
    /// Ejecta thickness exponent n (≈ 3).
    pub ejecta_exponent: f32,
}

/// Height (m) of a crater's profile at distance `r` (m) from its centre, relative to the
/// pre-impact surface.
///
/// Why this shape: inside the rim (r ≤ R = D/2) a parabolic bowl
/// `h = h_rim − d + d·(r/R)²` (floor at h_rim − d, rim crest h_rim at r = R; wall slope
/// 2d/R·(r/R), i.e. 38.7° at the rim and 21.8° on average for d = 0.2·D, matching the 20–40°
/// inner walls); outside, a power-law ejecta blanket
/// `h = h_rim · ((R/r)^n − c) / (1 − c)`, `c = (1/3)^n`, for R < r < 3R and 0 beyond, whose outer
/// flank slope at the rim is `n·h_rim/(R(1−c))` = 14° for a fresh crater (h_rim = 0.04·D, n = 3),
/// within the 5–15° observed.
pub fn crater_profile(crater: &Crater, r: f32) -> f32 {
    let radius = 0.5 * crater.diameter;
    if radius <= 0.0 {
        return 0.0;
    }
    let s = r.abs() / radius;
    if s <= 1.0 {
        crater.rim_height - crater.depth + crater.depth * s * s
    } else if s < EJECTA_CUTOFF_RADII {
        let n = crater.ejecta_exponent;
        let c = EJECTA_CUTOFF_RADII.powf(-n);
        crater.rim_height * (s.powf(-n) - c) / (1.0 - c)
    } else {
        0.0
    }
}

/// Adds a crater's profile ([`crater_profile`]) to every grid sample within its footprint.
///
/// Why additive: overlapping craters then superpose (an old crater's rim survives inside a
/// younger, shallower one as on a real mare), and the result stays continuous everywhere.
pub fn stamp_crater(grid: &mut HeightGrid, crater: &Crater) {
    let reach = crater.footprint_radius();
    let Some((ix0, ix1, iy0, iy1)) = grid.cells_within(crater.center, reach) else {
        return;
    };
    let radius = 0.5 * crater.diameter;
    let n = crater.ejecta_exponent;
    let c = EJECTA_CUTOFF_RADII.powf(-n);
    let inv_r2 = 1.0 / (radius * radius);
    let reach2 = reach * reach;
    let ny = grid.ny;
    for ix in ix0..=ix1 {
        let dx = grid.origin[0] + ix as f32 * grid.cell - crater.center[0];
        let row = &mut grid.heights[ix * ny..(ix + 1) * ny];
        for (iy, h) in row.iter_mut().enumerate().take(iy1 + 1).skip(iy0) {
            let dy = grid.origin[1] + iy as f32 * grid.cell - crater.center[1];
            let r2 = dx * dx + dy * dy;
            if r2 >= reach2 {
                continue;
            }
            let s2 = r2 * inv_r2;
            *h += if s2 <= 1.0 {
                crater.rim_height - crater.depth + crater.depth * s2
            } else {
                // (R/r)^n = s2^(-n/2)
                crater.rim_height * (s2.powf(-0.5 * n) - c) / (1.0 - c)
            };
        }
    }
}

/// Draws one crater diameter (m) from the truncated power law N(>D) ∝ D^-b on [d_min, d_max].
///
/// Why: inverse-CDF sampling of the observed cumulative size-frequency distribution. The fraction
/// of craters larger than D is `P(>D) = (D^-b − d_max^-b) / (d_min^-b − d_max^-b)`; setting it
/// to a uniform u in [0, 1) and solving gives `D = (d_max^-b + u·(d_min^-b − d_max^-b))^(-1/b)`.
/// Computed in f64 so that wide ranges (d_max/d_min = 1000, b = 2.8) keep their tails.
pub fn sample_crater_diameter<R: Rng>(rng: &mut R, d_min: f32, d_max: f32, b: f32) -> f32 {
    let (lo, hi, b) = (d_min as f64, d_max as f64, b as f64);
    let u: f64 = rng.random();
    let a_lo = lo.powf(-b);
    let a_hi = hi.powf(-b);
    let d = (a_hi + u * (a_lo - a_hi)).powf(-1.0 / b);
    (d as f32).clamp(d_min, d_max)
}

/// Expected number of craters per m² with diameter in [d_min, d_max] for a cumulative law
/// N(>D) = `density_1m` · D^-b (D in m, `density_1m` = craters larger than 1 m per m²).
///
/// Why: sets the Poisson mean of the crater count of a tile. For reference, the lunar
/// equilibrium (saturation) density of Gault (1970) is N(>D) ≈ 0.079·D^-2 per m².
pub fn crater_number_density(density_1m: f32, d_min: f32, d_max: f32, b: f32) -> f64 {
    let b = b as f64;
    density_1m as f64 * ((d_min as f64).powf(-b) - (d_max as f64).powf(-b)).max(0.0)
}
