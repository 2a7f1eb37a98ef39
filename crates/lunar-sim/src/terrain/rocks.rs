//! Boulders: the Golombek & Rapp (1997) rock size-frequency law, sampling and stamping.
//!
//! Fact (SPEC §3): the cumulative fractional area covered by rocks of diameter ≥ D is
//! F(D) = k·exp(−q·D), q = 1.79 + 0.152/k, with k ≈ 0.01–0.1 on the lunar mare (D in m).

use super::HeightGrid;
use rand::Rng;

/// One boulder, stamped as a half-buried ellipsoid. Lengths in metres, angle in radians.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Rock {
    /// Centre (x, y) in the world frame, m.
    pub center: [f32; 2],
    /// Equivalent diameter D (of the circle with the same footprint area), m.
    pub diameter: f32,
    /// Height of the top above the local ground, m.
    pub height: f32,
    /// Footprint semi-axes (a ≥ b) with a·b = D²/4, m.
    pub semi_axes: [f32; 2],
    /// Direction of the long axis from +x, rad.
    pub angle: f32,
}

/// Exponent q (1/m) of the Golombek & Rapp law for rock abundance `k`: q = 1.79 + 0.152/k.
pub fn rock_q(k: f32) -> f64 {
    1.79 + 0.152 / k as f64
}

/// Cumulative fractional area F(D) = k·exp(−q·D) covered by rocks of diameter ≥ `d` (m).
///
/// Why: the Golombek & Rapp model the rock field is built to reproduce; tests compare the
/// sampled rocks against it.
pub fn rock_cumulative_area_fraction(k: f32, d: f32) -> f64 {
    if k <= 0.0 {
        return 0.0;
    }
    k as f64 * (-rock_q(k) * d as f64).exp()
}

/// Expected number of rocks per m² with diameter in [d_min, d_max] (m).
///
/// Why: the number density per diameter follows from the area law,
/// `n(D) dD = −dF/(π D²/4) = 4 k q exp(−q D) / (π D²) dD`; its integral (Simpson's rule, 512
/// intervals) is the Poisson mean of the rock count per m².
pub fn rock_number_density(k: f32, d_min: f32, d_max: f32) -> f64 {
    if k <= 0.0 || d_max <= d_min {
        return 0.0;
    }
    let q = rock_q(k);
    let (a, b) = (d_min as f64, d_max as f64);
    let f = |d: f64| 4.0 * k as f64 * q * (-q * d).exp() / (std::f64::consts::PI * d * d);
    let n = 512;
    let h = (b - a) / n as f64;
    let mut s = f(a) + f(b);
    for i in 1..n {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        s += w * f(a + i as f64 * h);
    }
    s * h / 3.0
}

/// Draws one rock diameter (m) from n(D) ∝ exp(−q D)/D² truncated to [d_min, d_max].
///
/// Why: exact rejection sampling: propose from the truncated D^-2 law by inverse CDF
/// (1/D = 1/d_min − u·(1/d_min − 1/d_max)), accept with probability exp(−q (D − d_min)) ≤ 1.
pub fn sample_rock_diameter<R: Rng>(rng: &mut R, k: f32, d_min: f32, d_max: f32) -> f32 {
    let q = rock_q(k);
    let (a, b) = (d_min as f64, d_max as f64);
    loop {
        let u: f64 = rng.random();
        let d = 1.0 / (1.0 / a - u * (1.0 / a - 1.0 / b));
        let accept: f64 = rng.random();
        if accept < (-q * (d - a)).exp() {
            return (d as f32).clamp(d_min, d_max);
        }
    }
}

/// Draws the diameters (m) of all rocks on `area` m² of ground: a Poisson count with mean
/// `area · rock_number_density(k, d_min, d_max)`, each diameter from [`sample_rock_diameter`].
///
/// Why: the rock field of a tile; its cumulative area fraction reproduces F(D) − F(d_max)
/// for d_min ≤ D ≤ d_max.
pub fn sample_rock_diameters<R: Rng>(
    rng: &mut R,
    k: f32,
    d_min: f32,
    d_max: f32,
    area: f32,
) -> Vec<f32> {
    let mean = area as f64 * rock_number_density(k, d_min, d_max);
    let n = super::sample_poisson(rng, mean);
    (0..n)
        .map(|_| sample_rock_diameter(rng, k, d_min, d_max))
        .collect()
}

/// Adds a rock's half-ellipsoid bump `h·sqrt(1 − ρ²)` (ρ = normalised elliptical radius) to
/// every grid sample inside its footprint.
///
/// Why: a boulder partly buried in regolith shows a dome whose footprint area is π D²/4, so the
/// stamped field keeps the area fraction of the Golombek & Rapp law.
pub fn stamp_rock(grid: &mut HeightGrid, rock: &Rock) {
    let a = rock.semi_axes[0].max(rock.semi_axes[1]);
    let Some((ix0, ix1, iy0, iy1)) = grid.cells_within(rock.center, a) else {
        return;
    };
    let (s, c) = rock.angle.sin_cos();
    let inv_a2 = 1.0 / (rock.semi_axes[0] * rock.semi_axes[0]);
    let inv_b2 = 1.0 / (rock.semi_axes[1] * rock.semi_axes[1]);
    let ny = grid.ny;
    for ix in ix0..=ix1 {
        let dx = grid.origin[0] + ix as f32 * grid.cell - rock.center[0];
        let row = &mut grid.heights[ix * ny..(ix + 1) * ny];
        for (iy, h) in row.iter_mut().enumerate().take(iy1 + 1).skip(iy0) {
            let dy = grid.origin[1] + iy as f32 * grid.cell - rock.center[1];
            let u = c * dx + s * dy;
            let v = -s * dx + c * dy;
            let rho2 = u * u * inv_a2 + v * v * inv_b2;
            if rho2 < 1.0 {
                *h += rock.height * (1.0 - rho2).sqrt();
            }
        }
    }
}
