//! Tests of the seeded lunar terrain generator (`lunar_sim::terrain`, docs/TERRAIN.md).

use lunar_sim::terrain::{
    crater_number_density, crater_profile, generate, generate_with_features, render_png,
    rock_cumulative_area_fraction, rock_number_density, rock_q, sample_crater_diameter,
    sample_rock_diameters, stamp_crater, Crater, CraterShapeParams, HeightGrid, RenderOptions,
    Terrain, TerrainConfig, TerrainPreset,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A config with every feature off, to switch single features on.
fn bare(seed: u64) -> TerrainConfig {
    TerrainConfig {
        roughness_rms: 0.0,
        hill_rms: 0.0,
        slope_deg: 0.0,
        crater_density: 0.0,
        rock_k: 0.0,
        ..TerrainConfig::preset(TerrainPreset::Rough, seed)
    }
}

fn rms(v: &[f32]) -> f64 {
    let n = v.len() as f64;
    let mean = v.iter().map(|&x| x as f64).sum::<f64>() / n;
    (v.iter().map(|&x| (x as f64 - mean).powi(2)).sum::<f64>() / n).sqrt()
}

/// Least-squares slope of y against x.
fn fit_slope(pts: &[(f64, f64)]) -> f64 {
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}

/// Heights of the samples inside the square of half-width `half` (m) around `c`.
fn window(grid: &HeightGrid, c: [f32; 2], half: f32) -> Vec<f32> {
    let mut out = Vec::new();
    for ix in 0..grid.nx {
        for iy in 0..grid.ny {
            let p = grid.position(ix, iy);
            if (p[0] - c[0]).abs() <= half && (p[1] - c[1]).abs() <= half {
                out.push(grid.heights[grid.index(ix, iy)]);
            }
        }
    }
    out
}

#[test]
fn same_seed_same_terrain_different_seed_differs() {
    for p in [TerrainPreset::Rough, TerrainPreset::Craters] {
        let a = generate(&TerrainConfig::preset(p, 7));
        let b = generate(&TerrainConfig::preset(p, 7));
        assert_eq!(a, b, "{p}: same seed must give the same terrain");
        let c = generate(&TerrainConfig::preset(p, 8));
        assert_eq!(a.grid.heights.len(), c.grid.heights.len());
        let differing = a
            .grid
            .heights
            .iter()
            .zip(&c.grid.heights)
            .filter(|(x, y)| x != y)
            .count();
        assert!(
            differing > a.grid.heights.len() / 2,
            "{p}: a different seed changed only {differing} samples"
        );
    }
}

#[test]
fn default_grid_layout_matches_docs() {
    let cfg = TerrainConfig::default();
    assert_eq!(cfg.preset, TerrainPreset::Rough);
    let t = generate(&cfg);
    let g = &t.grid;
    assert_eq!((g.nx, g.ny), (481, 481));
    assert_eq!(g.heights.len(), g.nx * g.ny);
    assert_eq!(g.index(2, 3), 2 * g.ny + 3);
    let (min, max) = g.extent();
    assert!((min[0] + 12.0).abs() < 1e-4 && (min[1] + 12.0).abs() < 1e-4);
    assert!((max[0] - 12.0).abs() < 1e-3 && (max[1] - 12.0).abs() < 1e-3);
    assert_eq!(t.tiles.len(), 9);
    let centre = &t.tiles[4];
    assert_eq!((centre.row, centre.col), (1, 1));
    assert!(centre.center[0].abs() < 1e-4 && centre.center[1].abs() < 1e-4);
    assert_eq!(centre.size, 8.0);
    assert!(g.heights.iter().all(|h| h.is_finite()));
    let (lo, hi) = g.min_max();
    assert!(lo < 0.0 && hi > 0.0 && hi - lo < 3.0, "range {lo}..{hi}");
}

#[test]
fn flat_preset_is_exactly_zero() {
    let t = generate(&TerrainConfig::preset(TerrainPreset::Flat, 3));
    assert!(t
        .grid
        .heights
        .iter()
        .all(|&h| h == 0.0 && h.is_sign_positive()));
    assert!(t.tiles.iter().all(|t| t.difficulty == 0.0));
    // Flat means flat even if other fields would add features.
    let cfg = TerrainConfig {
        preset: TerrainPreset::Flat,
        difficulty: 1.0,
        ..TerrainConfig::preset(TerrainPreset::Craters, 3)
    };
    let t = generate(&cfg);
    assert_eq!(t.grid.min_max(), (0.0, 0.0));
    assert_eq!(t.grid.height_at(1.234, -5.0), 0.0);
}

#[test]
fn crater_diameters_follow_the_power_law() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for b in [2.0f32, 2.8] {
        let (d_min, d_max) = (0.5f32, 500.0f32);
        let n = 200_000;
        let mut d: Vec<f32> = (0..n)
            .map(|_| sample_crater_diameter(&mut rng, d_min, d_max, b))
            .collect();
        assert!(d.iter().all(|&x| (d_min..=d_max).contains(&x)));
        d.sort_by(f32::total_cmp);
        // log N(>D) against log D for D from 0.5 m to 0.5·2^4.5 m ≈ 11 m, where the truncation at
        // 500 m changes N(>D) by < 0.02 %.
        let pts: Vec<(f64, f64)> = (0..10)
            .map(|k| {
                let dk = d_min as f64 * 2f64.powf(k as f64 / 2.0);
                let above = d.len() - d.partition_point(|&x| (x as f64) <= dk);
                (dk.ln(), (above as f64).ln())
            })
            .collect();
        let slope = fit_slope(&pts);
        assert!(
            (slope + b as f64).abs() < 0.05,
            "b = {b}: fitted log N(>D) slope {slope}"
        );
    }
}

fn fresh_shape() -> CraterShapeParams {
    CraterShapeParams {
        depth_fresh: 0.2,
        depth_degraded: 0.05,
        rim_fresh: 0.04,
        ejecta_exponent: 3.0,
    }
}

#[test]
fn single_crater_on_flat_ground_has_documented_shape() {
    // D = 4 m fresh crater: depth 0.2·D = 0.8 m (rim crest to floor), rim 0.04·D = 0.16 m, so the
    // floor is at 0.16 − 0.8 = −0.64 m. Bowl: h(1 m) = −0.64 + 0.8·(1/2)² = −0.44 m. Ejecta:
    // h(4 m) = 0.16·((1/2)³ − (1/3)³)/(1 − (1/3)³) = 0.014615 m; zero from 3R = 6 m on.
    let mut g = HeightGrid::flat(241, 241, 0.05, [-6.0, -6.0]);
    let c = Crater::with_freshness([0.0, 0.0], 4.0, 1.0, &fresh_shape());
    assert!((c.depth - 0.8).abs() < 1e-6 && (c.rim_height - 0.16).abs() < 1e-6);
    stamp_crater(&mut g, &c);
    let at = |x: f32| g.height_at(x, 0.0);
    assert!((at(0.0) + 0.64).abs() < 1e-5, "floor {}", at(0.0));
    assert!((at(1.0) + 0.44).abs() < 1e-5, "h(1 m) {}", at(1.0));
    assert!((at(2.0) - 0.16).abs() < 1e-5, "rim {}", at(2.0));
    assert!((at(4.0) - 0.014_615).abs() < 1e-5, "h(4 m) {}", at(4.0));
    assert_eq!(g.height_at(0.0, -6.0), 0.0);
    assert_eq!(g.height_at(4.25, 4.25), 0.0); // r = 6.01 m > 3R
    let (lo, hi) = g.min_max();
    assert!(
        (lo + 0.64).abs() < 1e-5 && (hi - 0.16).abs() < 1e-5,
        "{lo} {hi}"
    );
    // Depth/diameter and rim/diameter as measured on the grid.
    assert!(((hi - lo) / 4.0 - 0.2).abs() < 1e-5);
    assert!((hi / 4.0 - 0.04).abs() < 1e-5);
    // Inner wall just inside the rim 20–40°, outer flank just outside 5–15°.
    let inner = ((at(2.0) - at(1.95)) / 0.05).atan().to_degrees();
    let outer = ((at(2.0) - at(2.05)) / 0.05).atan().to_degrees();
    assert!((20.0..=40.0).contains(&inner), "inner wall {inner}°");
    assert!((5.0..=15.0).contains(&outer), "outer flank {outer}°");
    // The grid agrees with the profile function.
    for r in [0.3f32, 1.7, 2.5, 5.0] {
        assert!((at(r) - crater_profile(&c, r)).abs() < 1e-5);
    }
    // A fully degraded crater: depth 0.05·D, rim 0.01·D.
    let old = Crater::with_freshness([0.0, 0.0], 4.0, 0.0, &fresh_shape());
    assert!((old.depth - 0.2).abs() < 1e-6 && (old.rim_height - 0.04).abs() < 1e-6);
    assert!((crater_profile(&old, 0.0) + 0.16).abs() < 1e-6);
}

#[test]
fn rock_area_fraction_follows_golombek_rapp() {
    for (seed, k) in [(5u64, 0.05f32), (6, 0.02)] {
        let (d_min, d_max, area) = (0.1f32, 0.5f32, 100_000.0f32);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let d = sample_rock_diameters(&mut rng, k, d_min, d_max, area);
        assert!(d.iter().all(|&x| (d_min..=d_max).contains(&x)));
        let expected_n = area as f64 * rock_number_density(k, d_min, d_max);
        let n = d.len() as f64;
        assert!(
            (n - expected_n).abs() < 5.0 * expected_n.sqrt(),
            "k = {k}: {n} rocks, expected {expected_n}"
        );
        for dd in [0.1f32, 0.15, 0.25] {
            let covered: f64 = d
                .iter()
                .filter(|&&x| x >= dd)
                .map(|&x| std::f64::consts::PI * (x as f64).powi(2) / 4.0)
                .sum::<f64>()
                / area as f64;
            // Rocks above d_max are not placed, so the model fraction is F(D) − F(d_max).
            let model =
                rock_cumulative_area_fraction(k, dd) - rock_cumulative_area_fraction(k, d_max);
            assert!(
                (covered / model - 1.0).abs() < 0.05,
                "k = {k}, D ≥ {dd}: area fraction {covered}, model {model}"
            );
        }
    }
    assert!((rock_q(0.05) - (1.79 + 0.152 / 0.05)).abs() < 1e-6);
    assert_eq!(rock_number_density(0.0, 0.1, 0.5), 0.0);
}

#[test]
fn generated_feature_counts_match_densities() {
    // Craters and rocks only, 4 × 4 tiles of 8 m on a coarse grid (the counts do not depend on
    // the cell).
    let cfg = TerrainConfig {
        cell: 0.25,
        rows: 4,
        cols: 4,
        crater_density: 0.05,
        rock_k: 0.05,
        ..bare(21)
    };
    let (t, f) = generate_with_features(&cfg).expect("valid config");
    let area = 16.0 * 64.0;
    let ec = area * crater_number_density(0.05, cfg.crater_d_min, cfg.crater_d_max, cfg.crater_b);
    let er = area * rock_number_density(0.05, cfg.rock_d_min, cfg.rock_d_max);
    let (nc, nr) = (f.craters.len() as f64, f.rocks.len() as f64);
    assert!(
        (nc - ec).abs() < 5.0 * ec.sqrt(),
        "{nc} craters, expected {ec}"
    );
    assert!(
        (nr - er).abs() < 5.0 * er.sqrt(),
        "{nr} rocks, expected {er}"
    );
    let (lo, hi) = t.grid.min_max();
    assert!(lo < -0.05 && hi > 0.05, "features must show in the heights");
    for c in &f.craters {
        let dd = c.depth / c.diameter;
        assert!((0.05 - 1e-6..=0.2 + 1e-6).contains(&dd), "d/D {dd}");
        assert!((c.rim_height / c.depth - 0.2).abs() < 1e-4);
    }
    for r in &f.rocks {
        assert!(r.height <= 0.5 * r.diameter + 1e-6 && r.height >= 0.25 * r.diameter - 1e-6);
        let area_ratio = 4.0 * r.semi_axes[0] * r.semi_axes[1] / (r.diameter * r.diameter);
        assert!((area_ratio - 1.0).abs() < 1e-4);
    }
}

#[test]
fn roughness_has_requested_rms_and_hurst_exponent() {
    let mut slopes = Vec::new();
    for (hurst, rms_m) in [(0.8f32, 0.04f32), (0.5, 0.02)] {
        let cfg = TerrainConfig {
            rows: 2,
            cols: 2,
            roughness_rms: rms_m,
            hurst,
            ..bare(9)
        };
        let t = generate(&cfg);
        let g = &t.grid;
        let total = rms(&g.heights);
        assert!(
            (total / rms_m as f64 - 1.0).abs() < 0.03,
            "H = {hurst}: RMS {total} m, requested {rms_m} m"
        );
        for tile in &t.tiles {
            // Each 8 m tile holds only ~64 patches of the 2 m outer scale: ±30 %.
            let local = rms(&window(g, tile.center, 4.0));
            assert!(
                (local / rms_m as f64 - 1.0).abs() < 0.3,
                "tile ({}, {}): RMS {local} m",
                tile.row,
                tile.col
            );
        }
        // Structure function: RMS height difference over lags of 1–4 cells (0.05–0.2 m) grows as
        // lag^H.
        let pts: Vec<(f64, f64)> = [1usize, 2, 3, 4]
            .iter()
            .map(|&lag| {
                let mut s = 0.0f64;
                let mut n = 0usize;
                for ix in 0..g.nx - lag {
                    for iy in (0..g.ny).step_by(3) {
                        let d = g.heights[g.index(ix + lag, iy)] - g.heights[g.index(ix, iy)];
                        s += (d as f64).powi(2);
                        n += 1;
                    }
                }
                ((lag as f64 * g.cell as f64).ln(), 0.5 * (s / n as f64).ln())
            })
            .collect();
        let slope = fit_slope(&pts);
        assert!(
            (slope - hurst as f64).abs() < 0.1,
            "H = {hurst}: structure-function slope {slope}"
        );
        slopes.push(slope);
    }
    assert!(
        slopes[0] > slopes[1] + 0.1,
        "Hurst exponent must matter: {slopes:?}"
    );
}

#[test]
fn hills_and_slopes_have_requested_amplitude() {
    // Hills only: RMS over the grid is the requested one.
    let t = generate(&TerrainConfig {
        hill_rms: 0.5,
        ..bare(13)
    });
    let r = rms(&t.grid.heights);
    assert!((r / 0.5 - 1.0).abs() < 0.03, "hills RMS {r} m");
    // Slope only: the ground at each row centre slopes along x by ±slope_deg, alternating, and
    // is level along y.
    let t = generate(&TerrainConfig {
        slope_deg: 3.0,
        ..bare(13)
    });
    let g = &t.grid;
    let mut signs = Vec::new();
    for tile in t.tiles.iter().filter(|t| t.col == 1) {
        let [x, y] = tile.center;
        let dzdx = (g.height_at(x + 0.05, y) - g.height_at(x - 0.05, y)) / 0.1;
        let dzdy = (g.height_at(x, y + 0.05) - g.height_at(x, y - 0.05)) / 0.1;
        let deg = dzdx.abs().atan().to_degrees();
        assert!((deg - 3.0).abs() < 0.05, "row {}: slope {deg}°", tile.row);
        assert!(dzdy.abs() < 1e-4);
        signs.push(dzdx.signum());
    }
    assert!(signs.windows(2).all(|w| w[0] == -w[1]), "{signs:?}");
    let (lo, hi) = g.min_max();
    assert!(hi - lo < 0.5, "slope relief {lo}..{hi} must stay bounded");
}

#[test]
fn curriculum_difficulty_rises_by_row_and_seams_are_continuous() {
    let cfg = TerrainConfig {
        rows: 5,
        cols: 4,
        cell: 0.1,
        ..TerrainConfig::preset(TerrainPreset::Curriculum, 4)
    };
    let t = generate(&cfg);
    let g = &t.grid;
    assert_eq!(t.tiles.len(), 20);
    assert!(g.heights.iter().all(|h| h.is_finite()));
    let mut row_spread = vec![0.0f64; cfg.rows];
    for tile in &t.tiles {
        let expect = tile.row as f32 / (cfg.rows - 1) as f32;
        assert!((tile.difficulty - expect).abs() < 1e-6);
        assert!((0.0..=1.0).contains(&tile.difficulty));
        // Spread: RMS of heights in the tile's central 6 m × 6 m.
        let s = rms(&window(g, tile.center, 3.0));
        row_spread[tile.row] += s / cfg.cols as f64;
    }
    assert_eq!(t.tiles[0].difficulty, 0.0);
    assert_eq!(t.tiles.last().map(|t| t.difficulty), Some(1.0));
    for r in 1..cfg.rows {
        assert!(
            row_spread[r] > row_spread[r - 1],
            "spread must rise with difficulty: {row_spread:?}"
        );
    }
    assert!(
        row_spread[cfg.rows - 1] > 5.0 * row_spread[0],
        "{row_spread:?}"
    );
    // Row 0 is flat-ish: only 20 % of the roughness, no other features.
    assert!(
        row_spread[0] < 0.3 * cfg.roughness_rms as f64,
        "{row_spread:?}"
    );
    // Per column, the hardest tile is rougher than the easiest.
    for col in 0..cfg.cols {
        let first = rms(&window(g, t.tiles[col].center, 3.0));
        let last = rms(&window(
            g,
            t.tiles[(cfg.rows - 1) * cfg.cols + col].center,
            3.0,
        ));
        assert!(last > 2.0 * first, "col {col}: {first} -> {last}");
    }
    // Continuity: no step between neighbouring samples larger than the tallest rock
    // (0.5 · rock_d_max = 0.25 m), in particular none across tile seams.
    let mut worst = 0.0f32;
    for ix in 0..g.nx {
        for iy in 0..g.ny {
            let h = g.heights[g.index(ix, iy)];
            if ix + 1 < g.nx {
                worst = worst.max((g.heights[g.index(ix + 1, iy)] - h).abs());
            }
            if iy + 1 < g.ny {
                worst = worst.max((g.heights[g.index(ix, iy + 1)] - h).abs());
            }
        }
    }
    assert!(worst < 0.25, "largest step between samples {worst} m");
}

#[test]
fn validate_rejects_nonsense() {
    for p in TerrainPreset::ALL {
        let cfg = TerrainConfig::preset(p, 1);
        assert_eq!(cfg.validate(), Ok(()), "preset {p}");
        assert_eq!(p.to_string().parse::<TerrainPreset>(), Ok(p));
    }
    assert!("moon".parse::<TerrainPreset>().is_err());
    let base = TerrainConfig::default;
    let bad: Vec<(&str, TerrainConfig)> = vec![
        (
            "cell",
            TerrainConfig {
                cell: -0.05,
                ..base()
            },
        ),
        (
            "cell",
            TerrainConfig {
                cell: 0.0,
                ..base()
            },
        ),
        (
            "cell",
            TerrainConfig {
                cell: f32::NAN,
                ..base()
            },
        ),
        (
            "tile_size",
            TerrainConfig {
                cell: 0.03,
                ..base()
            },
        ),
        ("rows", TerrainConfig { rows: 0, ..base() }),
        (
            "grid",
            TerrainConfig {
                rows: 1000,
                cols: 1000,
                ..base()
            },
        ),
        (
            "difficulty",
            TerrainConfig {
                difficulty: 1.5,
                ..base()
            },
        ),
        (
            "roughness_rms",
            TerrainConfig {
                roughness_rms: f32::NAN,
                ..base()
            },
        ),
        (
            "hurst",
            TerrainConfig {
                hurst: 0.0,
                ..base()
            },
        ),
        (
            "crater_d_max",
            TerrainConfig {
                crater_d_max: 0.1,
                ..base()
            },
        ),
        (
            "crater_b",
            TerrainConfig {
                crater_b: -2.0,
                ..base()
            },
        ),
        (
            "crater_depth_degraded",
            TerrainConfig {
                crater_depth_degraded: 0.3,
                ..base()
            },
        ),
        (
            "rock_k",
            TerrainConfig {
                rock_k: 0.9,
                ..base()
            },
        ),
        (
            "rock_d_min",
            TerrainConfig {
                rock_d_min: 0.0,
                ..base()
            },
        ),
        (
            "slope_deg",
            TerrainConfig {
                slope_deg: 89.0,
                ..base()
            },
        ),
        (
            "limit",
            TerrainConfig {
                crater_density: 10.0,
                crater_d_min: 0.001,
                ..base()
            },
        ),
    ];
    for (field, cfg) in bad {
        match cfg.validate() {
            Ok(()) => panic!("{field}: accepted {cfg:?}"),
            Err(msg) => assert!(msg.contains(field), "{field}: message {msg:?}"),
        }
        assert!(generate_with_features(&cfg).is_err());
    }
}

#[test]
fn height_at_interpolates_bilinearly() {
    let mut g = HeightGrid::flat(3, 2, 0.5, [1.0, 2.0]);
    let i = g.index(1, 1);
    g.heights[i] = 1.0;
    assert_eq!(g.height_at(1.5, 2.5), 1.0);
    assert!((g.height_at(1.25, 2.5) - 0.5).abs() < 1e-6);
    assert!((g.height_at(1.5, 2.25) - 0.5).abs() < 1e-6);
    assert_eq!(g.height_at(-10.0, 2.5), 0.0); // clamped to the edge sample
    assert_eq!(g.extent(), ([1.0, 2.0], [2.0, 2.5]));
    assert_eq!(g.min_max(), (0.0, 1.0));
}

fn decode_png(path: &std::path::Path) -> (u32, u32, Vec<u8>) {
    let file = std::fs::File::open(path).expect("png exists");
    let decoder = png::Decoder::new(std::io::BufReader::new(file));
    let mut reader = decoder.read_info().expect("valid png header");
    let mut buf = vec![0u8; reader.output_buffer_size().expect("buffer size")];
    let info = reader.next_frame(&mut buf).expect("valid png data");
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

#[test]
fn render_png_writes_a_valid_png() {
    let dir = std::env::temp_dir().join(format!("lunar-terrain-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let cfg = TerrainConfig {
        cell: 0.1,
        rows: 3,
        cols: 2,
        ..TerrainConfig::preset(TerrainPreset::Curriculum, 2)
    };
    let t: Terrain = generate(&cfg);
    assert_eq!((t.grid.nx, t.grid.ny), (241, 161));
    let path = dir.join("full.png");
    let opts = RenderOptions {
        max_px: 0,
        tile_borders: true,
        ..RenderOptions::default()
    };
    render_png(&t, &path, &opts).expect("render");
    let (w, h, px) = decode_png(&path);
    assert_eq!((w, h), (241, 161));
    assert_eq!(px.len(), 241 * 161 * 3);
    // Not a constant image.
    assert!(px.chunks(3).any(|p| p != &px[0..3]));
    // Downsampled to fit 100 px.
    let small = dir.join("small.png");
    let opts = RenderOptions {
        max_px: 100,
        ..RenderOptions::default()
    };
    render_png(&t, &small, &opts).expect("render small");
    let (w, h, _) = decode_png(&small);
    assert_eq!((w, h), (100, 67));
    // Written atomically: no temporary file left behind.
    let names: Vec<String> = std::fs::read_dir(&dir)
        .expect("list")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
    // An unwritable path is an error, not a panic.
    assert!(render_png(&t, &dir.join("missing/x.png"), &opts).is_err());
    std::fs::remove_dir_all(&dir).expect("cleanup");
}
