//! lunar-sim against MuJoCo loading the same URDF (tests/python/mujoco_reference.py),
//! and the standing test on rough lunar terrain.
//!
//! Needs a Python with the `mujoco` package: `$LUNAR_CAT_PYTHON`, or the repo's
//! `.venv` that `scripts/test.sh` creates.

// Joint-indexed arrays read more clearly with index loops.
#![allow(clippy::needless_range_loop)]

use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::Arc;

use lunar_sim::config::{Gravity, WorldConfig, NUM_JOINTS};
use lunar_sim::terrain::{TerrainConfig, TerrainPreset};
use lunar_sim::world::{World, WorldTemplate};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::*;
use serde_json::{json, Value};

fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Runs the MuJoCo reference script on one JSON request.
fn mujoco(request: Value) -> Value {
    let python = std::env::var_os("LUNAR_CAT_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join(".venv/bin/python"));
    assert!(
        python.exists(),
        "no Python with mujoco at {} (run scripts/test.sh, or set LUNAR_CAT_PYTHON)",
        python.display()
    );
    let mut child = Command::new(&python)
        .arg(repo_root().join("tests/python/mujoco_reference.py"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("python starts");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(request.to_string().as_bytes())
        .expect("request written");
    let out = child.wait_with_output().expect("python runs");
    assert!(out.status.success(), "mujoco_reference.py failed");
    serde_json::from_slice(&out.stdout).expect("JSON reply")
}

fn template(preset: TerrainPreset) -> Arc<WorldTemplate> {
    WorldTemplate::new(WorldConfig {
        terrain: TerrainConfig::preset(preset, 1),
        ..WorldConfig::default()
    })
    .expect("default config builds")
}

#[test]
fn forward_kinematics_matches_mujoco() {
    let mut world = World::new(template(TerrainPreset::Flat));
    let model = world.template().model.clone();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut configs = Vec::new();
    let mut ours = Vec::new();
    for _ in 0..25 {
        let mut s = world.default_state(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            0.0,
        );
        s.base_position.z = rng.random_range(0.2..0.6);
        s.base_rotation = Rotation::from_euler(
            rapier3d::glamx::EulerRot::ZYX,
            rng.random_range(-3.1..3.1),
            rng.random_range(-0.5..0.5),
            rng.random_range(-0.5..0.5),
        );
        for j in 0..NUM_JOINTS {
            let [lo, hi] = model.joints[j].limits;
            s.q[j] = rng.random_range(lo..hi);
        }
        world.reset(&s);
        let r = s.base_rotation;
        configs.push(json!({
            "base_pos": s.base_position.to_array(),
            "base_quat_wxyz": [r.w, r.x, r.y, r.z],
            "q": s.q,
        }));
        let mut poses: Vec<(String, Pose)> = model
            .links
            .iter()
            .enumerate()
            .map(|(i, l)| (l.name.clone(), world.link_pose(i)))
            .collect();
        poses.push(("ee_gripper_link".into(), world.ee_pose()));
        ours.push(poses);
    }
    let reply = mujoco(json!({"cmd": "fk", "configs": configs}));
    let links = reply["links"].as_object().expect("links");
    let (mut worst_pos, mut worst_rot) = (0.0f64, 0.0f64);
    let mut compared = 0;
    for (k, poses) in ours.iter().enumerate() {
        for (name, pose) in poses {
            let theirs = links
                .get(name)
                .unwrap_or_else(|| panic!("MuJoCo has no body {name}"))[k]
                .as_array()
                .expect("pose")
                .iter()
                .map(|v| v.as_f64().expect("number"))
                .collect::<Vec<_>>();
            let p = pose.translation;
            let d = [
                p.x as f64 - theirs[0],
                p.y as f64 - theirs[1],
                p.z as f64 - theirs[2],
            ];
            worst_pos = worst_pos.max(d.iter().map(|x| x * x).sum::<f64>().sqrt());
            // Angle of the relative rotation, from its vector part (acos of the dot
            // product would turn f32 rounding into milliradians).
            let q = pose.rotation;
            let (a, b) = (
                [q.w as f64, q.x as f64, q.y as f64, q.z as f64],
                &theirs[3..7],
            );
            let rel = [
                a[0] * b[1] - a[1] * b[0] - a[2] * b[3] + a[3] * b[2],
                a[0] * b[2] + a[1] * b[3] - a[2] * b[0] - a[3] * b[1],
                a[0] * b[3] - a[1] * b[2] + a[2] * b[1] - a[3] * b[0],
            ];
            let w = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]).abs();
            let v = rel.iter().map(|x| x * x).sum::<f64>().sqrt();
            worst_rot = worst_rot.max(2.0 * v.atan2(w));
            compared += 1;
        }
    }
    assert_eq!(compared, 25 * (model.links.len() + 1));
    assert!(
        worst_pos <= 1e-5,
        "link positions differ by up to {worst_pos} m"
    );
    assert!(
        worst_rot <= 1e-4,
        "link orientations differ by up to {worst_rot} rad"
    );
}

/// Base height and foot positions while standing in the default pose.
struct Stance {
    base_height: Vec<f32>,
    foot_positions: Vec<[Vector; 4]>,
    foot_loaded: Vec<[bool; 4]>,
    load_over_weight: Vec<f32>,
}

fn stand(world: &mut World, seconds: f32) -> Stance {
    let model = world.template().model.clone();
    let weight = model.total_mass * world.gravity().length();
    let steps = (seconds / world.dt()).round() as usize;
    let mut out = Stance {
        base_height: Vec::new(),
        foot_positions: Vec::new(),
        foot_loaded: Vec::new(),
        load_over_weight: Vec::new(),
    };
    for _ in 0..steps {
        world.step();
        out.base_height.push(world.base_height());
        out.foot_positions.push(world.foot_positions());
        out.foot_loaded
            .push(world.foot_forces().map(|f| f > 0.01 * weight));
        out.load_over_weight
            .push(world.foot_forces().iter().sum::<f32>() / weight);
    }
    out
}

#[test]
fn default_pose_stands_on_rough_lunar_terrain() {
    let t = template(TerrainPreset::Rough);
    let mut world = World::new(t);
    let s = world.default_state(0.0, 0.0, 0.0);
    world.reset(&s);
    let stance = stand(&mut world, 10.0);
    // The rigid stance finds its three- or four-point support and rocks to rest
    // slowly in lunar gravity: judge 5..10 s.
    let from = 1000;
    let heights = &stance.base_height[from..];
    let (lo, hi) = heights
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), h| (a.min(*h), b.max(*h)));
    assert!(hi - lo < 2.5e-3, "base height wandered {} m", hi - lo);
    // Horizontal slip of each supporting foot: its travel between loaded samples
    // (a foot lifted by the rocking may move freely in the air).
    let mut slide = 0.0f32;
    for f in 0..4 {
        let loaded: Vec<Vector> = (from..stance.foot_positions.len())
            .filter(|k| stance.foot_loaded[*k][f])
            .map(|k| stance.foot_positions[k][f])
            .collect();
        if let Some(first) = loaded.first() {
            for p in &loaded {
                slide = slide.max((*p - *first).truncate().length());
            }
        }
    }
    assert!(slide < 5e-3, "feet slid {slide} m");
    let load: f32 = stance.load_over_weight[from..].iter().sum::<f32>() / heights.len() as f32;
    assert!(
        (load - 1.0).abs() < 0.02,
        "foot forces carry {load} of the weight"
    );
    eprintln!("height range {} m, slide {slide} m, load {load}", hi - lo);
    assert!(!world.body_contact(), "only the feet touch the ground");
}

#[test]
fn standing_height_matches_mujoco() {
    let t = template(TerrainPreset::Flat);
    let cfg = t.config.robot.clone();
    let mut world = World::new(t);
    let stance = stand(&mut world, 5.0);
    let ours: f32 = stance.base_height[800..].iter().sum::<f32>() / 200.0;
    let (kp, kd) = (cfg.per_joint(|g| g.kp), cfg.per_joint(|g| g.kd));
    let armature = cfg.per_joint(|g| g.armature);
    let reply = mujoco(json!({
        "cmd": "stand", "gravity": Gravity::Moon.magnitude(), "duration": 5.0, "dt": 0.005,
        "q_default": cfg.default_q, "kp": kp, "kd": kd, "effort": cfg.effort_limit,
        "armature": armature, "spawn_height": cfg.spawn_height,
    }));
    let theirs: Vec<f64> = reply["base_height"]
        .as_array()
        .expect("heights")
        .iter()
        .map(|v| v.as_f64().expect("number"))
        .collect();
    let theirs = theirs[800..].iter().sum::<f64>() / 200.0;
    assert!(
        (ours as f64 - theirs).abs() < 5e-3,
        "standing height {ours} m here, {theirs} m in MuJoCo"
    );
}
