//! PNG rendering of a terrain: height colour map × hillshade, optional tile borders.
//!
//! Orientation: image columns run along +x, image rows along −y (north, +y, is up).

use super::Terrain;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// How [`render_png`] draws a terrain.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOptions {
    /// Longest image side, pixels; larger grids are box-averaged to fit (0 = never downsample).
    pub max_px: usize,
    /// Darken the lines between tiles (useful for the curriculum).
    pub tile_borders: bool,
    /// Direction the sunlight comes from, degrees clockwise from +y (315 = north-west).
    pub sun_azimuth_deg: f32,
    /// Sun elevation above the horizon, degrees; a low sun (≈ 25°) brings out craters as on
    /// lunar orbital images.
    pub sun_elevation_deg: f32,
    /// Factor applied to slopes for the shading only (1 = true relief).
    pub vertical_exaggeration: f32,
}

impl Default for RenderOptions {
    /// 1024 px, no borders, sun from the north-west at 25°, no exaggeration.
    fn default() -> Self {
        RenderOptions {
            max_px: 1024,
            tile_borders: false,
            sun_azimuth_deg: 315.0,
            sun_elevation_deg: 25.0,
            vertical_exaggeration: 1.0,
        }
    }
}

/// Colour-map stops (height fraction, sRGB): dark blue-grey lows to pale highs.
const STOPS: [(f32, [f32; 3]); 5] = [
    (0.0, [38.0, 44.0, 72.0]),
    (0.25, [82.0, 96.0, 122.0]),
    (0.5, [140.0, 138.0, 128.0]),
    (0.75, [196.0, 178.0, 140.0]),
    (1.0, [244.0, 236.0, 214.0]),
];

fn colormap(t: f32) -> [f32; 3] {
    let t = t.clamp(0.0, 1.0);
    for w in STOPS.windows(2) {
        let (t0, c0) = w[0];
        let (t1, c1) = w[1];
        if t <= t1 {
            let a = (t - t0) / (t1 - t0);
            return [
                c0[0] + a * (c1[0] - c0[0]),
                c0[1] + a * (c1[1] - c0[1]),
                c0[2] + a * (c1[2] - c0[2]),
            ];
        }
    }
    STOPS[STOPS.len() - 1].1
}

/// Robust height range for the colour map: the 0.5 % and 99.5 % quantiles of a sub-sample, so a
/// few rocks or one deep crater do not wash out the rest.
fn colour_range(h: &[f32]) -> (f32, f32) {
    let stride = (h.len() / 200_000).max(1);
    let mut s: Vec<f32> = h
        .iter()
        .step_by(stride)
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    if s.is_empty() {
        return (0.0, 0.0);
    }
    s.sort_by(f32::total_cmp);
    let q = |f: f64| s[((s.len() - 1) as f64 * f).round() as usize];
    (q(0.005), q(0.995))
}

/// Writes `terrain` as an 8-bit RGB PNG at `path`: height colour map multiplied by a Lambertian
/// hillshade, box-downsampled to at most `opts.max_px` on the longest side, with tile borders if
/// asked. The image is nx × ny pixels, shrunk in proportion if that exceeds `opts.max_px`
/// (see [`render_size`]).
///
/// Why atomic: the PNG is written to a temporary file in the same directory and renamed over
/// `path`, so a reader never sees a half-written image.
pub fn render_png(terrain: &Terrain, path: &Path, opts: &RenderOptions) -> io::Result<()> {
    let g = &terrain.grid;
    if g.nx == 0 || g.ny == 0 || g.heights.len() != g.nx * g.ny {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "render_png: empty or inconsistent height grid",
        ));
    }
    let (f, w, h) = downsample(g.nx, g.ny, opts.max_px);
    if w > u32::MAX as usize || h > u32::MAX as usize {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "render_png: image too large",
        ));
    }

    let (lo, hi) = colour_range(&g.heights);
    let inv_span = if hi > lo { 1.0 / (hi - lo) } else { 0.0 };
    let az = opts.sun_azimuth_deg.to_radians();
    let el = opts.sun_elevation_deg.clamp(1.0, 90.0).to_radians();
    let sun = [az.sin() * el.cos(), az.cos() * el.cos(), el.sin()];
    let ve = opts.vertical_exaggeration;

    let mut acc = vec![0.0f32; w * h * 3];
    let mut cnt = vec![0u32; w * h];
    let at = |ix: usize, iy: usize| g.heights[ix * g.ny + iy];
    for ix in 0..g.nx {
        let (xa, xb) = (ix.saturating_sub(1), (ix + 1).min(g.nx - 1));
        for iy in 0..g.ny {
            let (ya, yb) = (iy.saturating_sub(1), (iy + 1).min(g.ny - 1));
            let gx = if xb > xa {
                (at(xb, iy) - at(xa, iy)) / ((xb - xa) as f32 * g.cell)
            } else {
                0.0
            };
            let gy = if yb > ya {
                (at(ix, yb) - at(ix, ya)) / ((yb - ya) as f32 * g.cell)
            } else {
                0.0
            };
            let (nxv, nyv) = (-gx * ve, -gy * ve);
            let norm = (nxv * nxv + nyv * nyv + 1.0).sqrt();
            let lambert = ((nxv * sun[0] + nyv * sun[1] + sun[2]) / norm).max(0.0);
            let bright = 0.3 + 0.7 * lambert / sun[2].max(0.2) * 0.8;
            let t = if inv_span > 0.0 {
                (at(ix, iy) - lo) * inv_span
            } else {
                0.5
            };
            let c = colormap(t);
            let px = ((ix as f32 / f) as usize).min(w - 1);
            let py = h - 1 - ((iy as f32 / f) as usize).min(h - 1);
            let k = py * w + px;
            acc[3 * k] += c[0] * bright;
            acc[3 * k + 1] += c[1] * bright;
            acc[3 * k + 2] += c[2] * bright;
            cnt[k] += 1;
        }
    }
    let mut rgb: Vec<u8> = acc
        .chunks_exact(3)
        .zip(&cnt)
        .flat_map(|(c, &n)| {
            let n = n.max(1) as f32;
            [c[0] / n, c[1] / n, c[2] / n].map(|v| v.round().clamp(0.0, 255.0) as u8)
        })
        .collect();

    if opts.tile_borders && terrain.tiles.len() > 1 {
        let (min, max) = g.extent();
        let mut xs: Vec<f32> = Vec::new();
        let mut ys: Vec<f32> = Vec::new();
        for t in &terrain.tiles {
            xs.push(t.center[0] - 0.5 * t.size);
            ys.push(t.center[1] - 0.5 * t.size);
        }
        let eps = 0.5 * g.cell;
        let mut darken = |px: usize, py: usize| {
            let k = 3 * (py * w + px);
            for v in &mut rgb[k..k + 3] {
                *v = (*v as f32 * 0.35) as u8;
            }
        };
        let to_px = |v: f32, o: f32| ((v - o) / g.cell / f).round().max(0.0) as usize;
        xs.sort_by(f32::total_cmp);
        xs.dedup_by(|a, b| (*a - *b).abs() < eps);
        for &x in xs.iter().filter(|&&x| x > min[0] + eps && x < max[0] - eps) {
            let px = to_px(x, min[0]).min(w - 1);
            for py in 0..h {
                darken(px, py);
            }
        }
        ys.sort_by(f32::total_cmp);
        ys.dedup_by(|a, b| (*a - *b).abs() < eps);
        for &y in ys.iter().filter(|&&y| y > min[1] + eps && y < max[1] - eps) {
            let py = h - 1 - to_px(y, min[1]).min(h - 1);
            for px in 0..w {
                darken(px, py);
            }
        }
    }

    let tmp = temp_path(path);
    let result =
        write_png_file(&tmp, w as u32, h as u32, &rgb).and_then(|()| std::fs::rename(&tmp, path));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

fn downsample(nx: usize, ny: usize, max_px: usize) -> (f32, usize, usize) {
    let longest = nx.max(ny);
    if max_px == 0 || longest <= max_px {
        return (1.0, nx, ny);
    }
    let f = longest as f32 / max_px as f32;
    let side = |n: usize| ((n as f32 / f).ceil() as usize).clamp(1, max_px);
    (f, side(nx), side(ny))
}

/// Size (width, height) in pixels of the image [`render_png`] writes for `terrain` with
/// `max_px`: width along x, height along y.
pub fn render_size(terrain: &Terrain, max_px: usize) -> (usize, usize) {
    let (_, w, h) = downsample(terrain.grid.nx, terrain.grid.ny, max_px);
    (w, h)
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "terrain.png".to_owned());
    path.with_file_name(format!(".{name}.tmp{}", std::process::id()))
}

fn write_png_file(path: &Path, w: u32, h: u32, rgb: &[u8]) -> io::Result<()> {
    let file = std::fs::File::create(path)?;
    let mut out = io::BufWriter::new(file);
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::High);
        let mut writer = enc.write_header().map_err(io::Error::other)?;
        writer.write_image_data(rgb).map_err(io::Error::other)?;
        writer.finish().map_err(io::Error::other)?;
    }
    out.flush()?;
    out.get_ref().sync_all()?;
    Ok(())
}
