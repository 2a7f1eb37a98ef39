//! Seeded 2-D gradient noise and fractional-Brownian-motion (fBm) sums of it.
//!
//! The lattice gradients come from an integer hash of (lattice x, lattice y, octave seed), so the
//! noise has no period and needs no tables; each octave also gets a random rotation and offset so
//! lattice artefacts of different octaves do not line up.

use rand::Rng;

/// 16 unit gradient directions, evenly spaced in angle.
const GRADIENTS: [[f32; 2]; 16] = {
    let mut g = [[0.0f32; 2]; 16];
    // cos/sin of k * 22.5 degrees, written out because `const fn` has no trigonometry.
    let c = [
        1.0,
        0.923_879_5,
        0.707_106_77,
        0.382_683_43,
        0.0,
        -0.382_683_43,
        -0.707_106_77,
        -0.923_879_5,
        -1.0,
        -0.923_879_5,
        -0.707_106_77,
        -0.382_683_43,
        0.0,
        0.382_683_43,
        0.707_106_77,
        0.923_879_5,
    ];
    let mut k = 0;
    while k < 16 {
        g[k][0] = c[k];
        g[k][1] = c[(k + 12) % 16];
        k += 1;
    }
    g
};

#[inline]
fn hash(ix: i32, iy: i32, seed: u32) -> u32 {
    let mut h = (ix as u32).wrapping_mul(0x8da6_b343)
        ^ (iy as u32).wrapping_mul(0xd816_3841)
        ^ seed.wrapping_mul(0xcb1a_b31f);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2c1b_3c6d);
    h ^= h >> 12;
    h = h.wrapping_mul(0x297a_2d39);
    h ^= h >> 15;
    h
}

/// `x.floor() as i32` without a libm call (baseline x86-64 has no SSE4.1 `roundss`); valid for
/// |x| < 2^31, which the callers' coordinates (metres × ≤ 100 per m + offsets < 4096) respect.
#[inline]
fn fast_floor(x: f32) -> i32 {
    let i = x as i32;
    if (i as f32) > x {
        i - 1
    } else {
        i
    }
}

#[inline]
fn fade(t: f32) -> f32 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

#[inline]
fn grad_dot(ix: i32, iy: i32, seed: u32, dx: f32, dy: f32) -> f32 {
    let g = GRADIENTS[(hash(ix, iy, seed) & 15) as usize];
    g[0] * dx + g[1] * dy
}

/// Gradient (Perlin-type) noise of unit lattice spacing, roughly in [-1, 1], zero mean.
#[inline]
pub(crate) fn gradient_noise(x: f32, y: f32, seed: u32) -> f32 {
    let ix = fast_floor(x);
    let iy = fast_floor(y);
    let dx = x - ix as f32;
    let dy = y - iy as f32;
    let n00 = grad_dot(ix, iy, seed, dx, dy);
    let n10 = grad_dot(ix + 1, iy, seed, dx - 1.0, dy);
    let n01 = grad_dot(ix, iy + 1, seed, dx, dy - 1.0);
    let n11 = grad_dot(ix + 1, iy + 1, seed, dx - 1.0, dy - 1.0);
    let u = fade(dx);
    let v = fade(dy);
    let a = n00 + u * (n10 - n00);
    let b = n01 + u * (n11 - n01);
    a + v * (b - a)
}

#[derive(Clone, Debug)]
struct Octave {
    /// Spatial frequency, 1/m (inverse lattice spacing).
    freq: f32,
    /// Relative amplitude.
    amp: f32,
    cos: f32,
    sin: f32,
    offset: [f32; 2],
    seed: u32,
}

/// A sum of gradient-noise octaves with wavelengths `lambda_max * 2^-i` down to `lambda_min`
/// and amplitudes proportional to `lambda^hurst`, i.e. an fBm whose RMS height difference over a
/// lag L grows as L^hurst between the two wavelengths.
#[derive(Clone, Debug)]
pub(crate) struct Fbm {
    octaves: Vec<Octave>,
}

impl Fbm {
    pub(crate) fn new<R: Rng>(rng: &mut R, lambda_max: f32, lambda_min: f32, hurst: f32) -> Self {
        let mut octaves = Vec::new();
        let mut lambda = lambda_max;
        while lambda >= lambda_min * 0.999 && octaves.len() < 24 {
            let angle: f32 = rng.random_range(0.0..std::f32::consts::TAU);
            octaves.push(Octave {
                freq: 1.0 / lambda,
                amp: (lambda / lambda_max).powf(hurst),
                cos: angle.cos(),
                sin: angle.sin(),
                offset: [rng.random_range(0.0..4096.0), rng.random_range(0.0..4096.0)],
                seed: rng.random(),
            });
            lambda *= 0.5;
        }
        Fbm { octaves }
    }

    /// True when no octave fits between the two wavelengths (the field is identically zero).
    pub(crate) fn is_empty(&self) -> bool {
        self.octaves.is_empty()
    }

    /// Field value at world position (x, y) in metres (arbitrary units before normalisation).
    #[inline]
    pub(crate) fn sample(&self, x: f32, y: f32) -> f32 {
        let mut s = 0.0;
        for o in &self.octaves {
            let u = (o.cos * x - o.sin * y) * o.freq + o.offset[0];
            let v = (o.sin * x + o.cos * y) * o.freq + o.offset[1];
            s += o.amp * gradient_noise(u, v, o.seed);
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradients_are_unit() {
        for g in GRADIENTS {
            assert!((g[0] * g[0] + g[1] * g[1] - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn fast_floor_matches_floor() {
        for x in [
            -3.5f32, -3.0, -0.25, 0.0, 0.25, 2.0, 2.999, 4095.75, -4095.75,
        ] {
            assert_eq!(fast_floor(x), x.floor() as i32, "{x}");
        }
    }

    #[test]
    fn noise_is_bounded_and_continuous() {
        let mut prev = gradient_noise(0.0, 0.3, 7);
        for i in 1..10_000 {
            let x = i as f32 * 1e-3;
            let n = gradient_noise(x, 0.3, 7);
            assert!(n.abs() <= 1.0);
            assert!((n - prev).abs() < 0.01);
            prev = n;
        }
    }
}
