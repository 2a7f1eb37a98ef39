//! Episode replay to MCAP for Foxglove: link transforms, the robot as primitives,
//! the terrain, the target marker and the EE trail, and per-step scalars.
//!
//! Messages are JSON with hand-written JSON Schemas under Foxglove's schema names
//! (`foxglove.FrameTransform`, `foxglove.SceneUpdate`), so Foxglove shows them
//! in its 3D panel, and any MCAP reader can decode them without protobuf.
//! Timestamps are simulation time.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use cat_rl::env::ConstraintSpec;
use lunar_sim::config::JOINT_NAMES;
use lunar_sim::env::task_shared;
use lunar_sim::task::constraint::{CONSTRAINT_NAMES, HARD, P_RANGE};
use lunar_sim::task::reward::{joint_power, REWARD_TERMS};
use lunar_sim::task::{Env, TaskConfig, ACTION_DIM};
use lunar_sim::world::{World, WorldTemplate};
use rapier3d::prelude::*;
use serde_json::{json, Value};

/// Channel topics and their schema names, in the order they are registered.
pub const CHANNELS: [(&str, &str); 5] = [
    ("/tf", "foxglove.FrameTransform"),
    ("/scene/robot", "foxglove.SceneUpdate"),
    ("/scene/terrain", "foxglove.SceneUpdate"),
    ("/scene/target", "foxglove.SceneUpdate"),
    ("/step", "lunar_cat.Step"),
];

/// The world frame every transform hangs from.
pub const WORLD_FRAME: &str = "world";

/// Where the actions come from.
pub enum ActionSource {
    /// A trained policy (deterministic mean).
    Policy(Box<policy::InferencePolicy>),
    /// All zeros: the PD controller holds the default pose.
    Zero,
    /// Uniform in ±1 (action units) every step, seeded.
    Random(Box<rand_chacha::ChaCha8Rng>),
}

/// CaT's δ at the end of training, when the running maxima are known (checkpoints).
pub struct DeltaModel {
    /// Running maximum violation c_max per constraint.
    pub running_max: Vec<f32>,
    /// Final termination probability p_max per constraint (1 for hard ones).
    pub p_max: Vec<f32>,
}

impl DeltaModel {
    /// The model of a checkpoint or policy file whose running maxima are `running_max`, with
    /// the p_max its training used: the constraint list in its `checkpoint` metadata (which
    /// holds any `train.cat.p_max` of the run), else SPEC's (`P_RANGE`). Why: a replay's δ
    /// should be the one the policy was trained under.
    pub fn new(running_max: Vec<f32>, checkpoint_metadata: Option<&str>) -> Self {
        let trained: Vec<ConstraintSpec> = checkpoint_metadata
            .and_then(|m| serde_json::from_str::<serde_json::Value>(m).ok())
            .and_then(|mut v| serde_json::from_value(v["constraints"].take()).ok())
            .unwrap_or_default();
        let p_max = CONSTRAINT_NAMES
            .iter()
            .enumerate()
            .map(|(k, name)| match trained.iter().find(|c| c.name == *name) {
                _ if HARD[k] => 1.0,
                Some(c) => c.p_max,
                None => P_RANGE[k].1,
            })
            .collect();
        DeltaModel { running_max, p_max }
    }

    /// δ = maxᵢ pᵢ·clip(cᵢ/c_maxᵢ, 0, 1) with each pᵢ at its final (max) value.
    pub fn delta(&self, violations: &[f32]) -> f32 {
        violations
            .iter()
            .zip(&self.running_max)
            .zip(&self.p_max)
            .enumerate()
            .map(|(k, ((c, m), p))| {
                if HARD[k] && *c > 0.0 {
                    1.0
                } else if *m > 0.0 {
                    p * (c / m).clamp(0.0, 1.0)
                } else {
                    0.0
                }
            })
            .fold(0.0, f32::max)
    }
}

/// What [`record`] wrote.
#[derive(Clone, Debug, Default)]
pub struct PlaySummary {
    /// Episodes recorded.
    pub episodes: usize,
    /// Policy steps recorded.
    pub steps: usize,
    /// Messages per topic.
    pub messages: BTreeMap<String, u64>,
    /// Per episode: (final position error m, final orientation error rad, steps, terminated).
    pub episode_results: Vec<(f32, f32, usize, bool)>,
}

/// Records `episodes` episodes of one environment of `task` (seeded) to the MCAP
/// file `out`, written to a temporary name and renamed when complete.
pub fn record(
    task: TaskConfig,
    seed: u64,
    episodes: usize,
    mut actions: ActionSource,
    delta: Option<&DeltaModel>,
    out: &Path,
) -> Result<PlaySummary, String> {
    if episodes == 0 {
        return Err("episodes must be at least 1".into());
    }
    task.validate()?;
    let template = WorldTemplate::new(task.world.clone())?;
    let shared = task_shared(task.clone(), &template);
    let mut env = Env::new(World::new(template), &shared, seed);
    env.reset(&shared);
    let mut obs = vec![0.0f32; task.obs_dim()];
    env.observe(&shared, &mut obs);
    let tmp = out.with_extension("partial.mcap");
    let file = File::create(&tmp).map_err(|e| format!("cannot create {}: {e}", tmp.display()))?;
    let mut w = McapOut::new(BufWriter::new(file))?;
    // Integer nanoseconds, so that stamps do not drift with f32 time steps.
    let step_ns = (task.world.dt as f64 * 1e9).round() as u64 * task.decimation as u64;
    let mut summary = PlaySummary::default();
    let mut trail: Vec<Value> = Vec::new();
    let mut t = 0u64;
    w.write("/scene/terrain", t, &terrain_scene(env.world(), t))?;
    w.write("/scene/robot", t, &robot_scene(env.world(), t))?;
    w.write_transforms(env.world(), t)?;
    w.write("/scene/target", t, &target_scene(&env, &trail, t))?;
    let mut action = vec![0.0f32; ACTION_DIM];
    while summary.episodes < episodes {
        match &mut actions {
            ActionSource::Policy(p) => action.copy_from_slice(p.act(&obs)),
            ActionSource::Zero => action.fill(0.0),
            ActionSource::Random(rng) => {
                use rand::Rng;
                action
                    .iter_mut()
                    .for_each(|a| *a = rng.random_range(-1.0..1.0));
            }
        }
        let r = env.step(&action, &shared);
        summary.steps += 1;
        t = summary.steps as u64 * step_ns;
        let world = env.world();
        let (pos_err, rot_err) = env.ee_errors();
        let power = joint_power(world.qd(), world.tau());
        let step = json!({
            "timestamp": stamp(t),
            "episode": summary.episodes,
            "reward": r.reward,
            "reward_terms": named(&REWARD_TERMS, &r.terms.as_array()),
            "violations": named(&CONSTRAINT_NAMES, &r.violations),
            "delta": delta.map(|d| d.delta(&r.violations)),
            "terminated": r.terminated,
            "truncated": r.truncated,
            "action": action,
            "joint_torque": named(&JOINT_NAMES, world.tau()),
            "joint_position": named(&JOINT_NAMES, world.q()),
            "base_height_m": world.base_height(),
            "joint_power_w": power,
            "ee_position_error_m": pos_err,
            "ee_orientation_error_rad": rot_err,
            "body_contact_force_n": body_contacts(world),
        });
        w.write("/step", t, &step)?;
        let p = world.ee_pose().translation;
        trail.push(json!({"x": p.x, "y": p.y, "z": p.z}));
        if trail.len() > 300 {
            trail.remove(0);
        }
        w.write_transforms(env.world(), t)?;
        w.write("/scene/target", t, &target_scene(&env, &trail, t))?;
        if r.terminated || r.truncated {
            let e = env.episode();
            summary.episodes += 1;
            summary
                .episode_results
                .push((pos_err, rot_err, e.length, r.terminated));
            trail.clear();
            env.reset(&shared);
        }
        env.observe(&shared, &mut obs);
    }
    summary.messages = w.finish()?;
    std::fs::rename(&tmp, out).map_err(|e| format!("cannot write {}: {e}", out.display()))?;
    Ok(summary)
}

/// The links other than the feet that pushed on the terrain during the last
/// physics step, by URDF link name, with their normal force (N): which link a
/// `body_contact` termination came from.
fn body_contacts(world: &World) -> Value {
    let links = &world.template().model.links;
    Value::Object(
        links
            .iter()
            .zip(world.body_contact_forces())
            .filter(|(_, f)| **f > 0.0)
            .map(|(l, f)| (l.name.clone(), json!(f)))
            .collect(),
    )
}

fn named(names: &[&str], values: &[f32]) -> Value {
    Value::Object(
        names
            .iter()
            .zip(values)
            .map(|(n, v)| (n.to_string(), json!(v)))
            .collect(),
    )
}

fn stamp(ns: u64) -> Value {
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

fn vec3(v: Vector) -> Value {
    json!({"x": v.x, "y": v.y, "z": v.z})
}

fn pose_json(p: &Pose) -> Value {
    let q = p.rotation;
    json!({"position": vec3(p.translation), "orientation": {"x": q.x, "y": q.y, "z": q.z, "w": q.w}})
}

fn color(r: f32, g: f32, b: f32, a: f32) -> Value {
    json!({"r": r, "g": g, "b": b, "a": a})
}

fn entity(id: &str, frame: &str, t: u64, fields: Value) -> Value {
    let mut e = json!({
        "timestamp": stamp(t), "frame_id": frame, "id": id,
        "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": true, "metadata": [],
        "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [],
        "triangles": [], "texts": [], "models": [],
    });
    if let (Some(e), Some(f)) = (e.as_object_mut(), fields.as_object()) {
        for (k, v) in f {
            e.insert(k.clone(), v.clone());
        }
    }
    e
}

/// Each link's colliders as Foxglove primitives, locked to the link's frame.
fn robot_scene(world: &World, t: u64) -> Value {
    let state = world.physics();
    let model = &world.template().model;
    let grey = color(0.75, 0.75, 0.78, 1.0);
    let entities: Vec<Value> = model
        .links
        .iter()
        .map(|link| {
            let (mut cubes, mut spheres, mut cylinders) = (vec![], vec![], vec![]);
            for h in state.bodies[link.body].colliders() {
                let c = &state.colliders[*h];
                let local = c.position_wrt_parent().copied().unwrap_or(Pose::IDENTITY);
                let shape = c.shape();
                if let Some(b) = shape.as_cuboid() {
                    let s = b.half_extents * 2.0;
                    cubes.push(json!({"pose": pose_json(&local), "size": vec3(s), "color": grey}));
                } else if let Some(b) = shape.as_ball() {
                    let d = 2.0 * b.radius;
                    spheres.push(json!({"pose": pose_json(&local),
                        "size": {"x": d, "y": d, "z": d}, "color": color(0.3, 0.3, 0.3, 1.0)}));
                } else if let Some(cy) = shape.as_cylinder() {
                    // Parry's cylinders lie along y, Foxglove's along z.
                    let turn =
                        Pose::from_rotation(Rotation::from_rotation_x(std::f32::consts::FRAC_PI_2));
                    let d = 2.0 * cy.radius;
                    cylinders.push(json!({"pose": pose_json(&(local * turn)),
                        "size": {"x": d, "y": d, "z": 2.0 * cy.half_height},
                        "bottom_scale": 1.0, "top_scale": 1.0, "color": grey}));
                } else if let Some(cp) = shape.as_capsule() {
                    let (a, b) = (cp.segment.a, cp.segment.b);
                    let d = 2.0 * cp.radius;
                    for end in [a, b] {
                        spheres.push(
                            json!({"pose": pose_json(&(local * Pose::from_translation(end))),
                            "size": {"x": d, "y": d, "z": d}, "color": grey}),
                        );
                    }
                    let axis = b - a;
                    let rot = Rotation::from_rotation_arc(Vector::Z, axis.normalize_or_zero());
                    let mid = Pose::from_parts((a + b) * 0.5, rot);
                    cylinders.push(json!({"pose": pose_json(&(local * mid)),
                        "size": {"x": d, "y": d, "z": axis.length()},
                        "bottom_scale": 1.0, "top_scale": 1.0, "color": grey}));
                }
            }
            entity(
                &link.name,
                &link.name,
                t,
                json!({"cubes": cubes, "spheres": spheres, "cylinders": cylinders}),
            )
        })
        .collect();
    json!({"deletions": [], "entities": entities})
}

/// The terrain within 4 m of the robot as a triangle list at 10 cm, coloured by height.
fn terrain_scene(world: &World, t: u64) -> Value {
    let ground = world.ground();
    let c = world.base_pose().translation;
    const HALF: f32 = 4.0;
    const STEP: f32 = 0.1;
    let n = (2.0 * HALF / STEP) as usize;
    let at = |i: usize, j: usize| {
        let (x, y) = (c.x - HALF + i as f32 * STEP, c.y - HALF + j as f32 * STEP);
        (x, y, ground.height_at(x, y))
    };
    let mut points = Vec::with_capacity(6 * n * n);
    let mut colors = Vec::with_capacity(6 * n * n);
    let base = ground.height_at(c.x, c.y);
    for i in 0..n {
        for j in 0..n {
            let quad = [
                at(i, j),
                at(i + 1, j),
                at(i + 1, j + 1),
                at(i, j),
                at(i + 1, j + 1),
                at(i, j + 1),
            ];
            for (x, y, z) in quad {
                points.push(json!({"x": x, "y": y, "z": z}));
                let shade = (0.55 + 1.5 * (z - base)).clamp(0.25, 0.9);
                colors.push(color(shade, shade, shade * 0.97, 1.0));
            }
        }
    }
    let tri = json!({"pose": pose_json(&Pose::IDENTITY), "points": points,
        "color": color(0.6, 0.6, 0.6, 1.0), "colors": colors, "indices": []});
    json!({"deletions": [], "entities": [entity("terrain", WORLD_FRAME, t, json!({"triangles": [tri]}))]})
}

/// The target pose as RGB axes (x red, y green, z blue, 10 cm) and the EE trail.
fn target_scene(env: &Env, trail: &[Value], t: u64) -> Value {
    let target = env.target();
    let axes: Vec<Value> = [
        (Rotation::IDENTITY, color(1.0, 0.1, 0.1, 1.0)),
        (
            Rotation::from_rotation_z(std::f32::consts::FRAC_PI_2),
            color(0.1, 0.9, 0.1, 1.0),
        ),
        (
            Rotation::from_rotation_y(-std::f32::consts::FRAC_PI_2),
            color(0.1, 0.3, 1.0, 1.0),
        ),
    ]
    .into_iter()
    .map(|(r, c)| {
        json!({"pose": pose_json(&(target * Pose::from_rotation(r))), "shaft_length": 0.08,
            "shaft_diameter": 0.008, "head_length": 0.02, "head_diameter": 0.016, "color": c})
    })
    .collect();
    let line = json!({"type": 0, "pose": pose_json(&Pose::IDENTITY), "thickness": 0.006,
        "scale_invariant": false, "points": trail, "color": color(1.0, 0.6, 0.0, 1.0),
        "colors": [], "indices": []});
    let mut target_entity = entity("target", WORLD_FRAME, t, json!({"arrows": axes}));
    target_entity["frame_locked"] = json!(false);
    let mut trail_entity = entity("ee_trail", WORLD_FRAME, t, json!({"lines": [line]}));
    trail_entity["frame_locked"] = json!(false);
    json!({"deletions": [], "entities": [target_entity, trail_entity]})
}

/// An MCAP writer with one channel per entry of [`CHANNELS`].
struct McapOut {
    w: mcap::Writer<BufWriter<File>>,
    channels: BTreeMap<&'static str, u16>,
    counts: BTreeMap<String, u64>,
}

impl McapOut {
    fn new(out: BufWriter<File>) -> Result<Self, String> {
        let mut w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("")
            .create(out)
            .map_err(|e| format!("mcap: {e}"))?;
        let mut schemas = BTreeMap::new();
        let mut channels = BTreeMap::new();
        for (topic, schema) in CHANNELS {
            let sid = match schemas.get(schema) {
                Some(id) => *id,
                None => {
                    let id = w
                        .add_schema(schema, "jsonschema", schema_json(schema).as_bytes())
                        .map_err(|e| format!("mcap: {e}"))?;
                    schemas.insert(schema, id);
                    id
                }
            };
            let cid = w
                .add_channel(sid, topic, "json", &BTreeMap::new())
                .map_err(|e| format!("mcap: {e}"))?;
            channels.insert(topic, cid);
        }
        Ok(Self {
            w,
            channels,
            counts: BTreeMap::new(),
        })
    }

    fn write(&mut self, topic: &str, t: u64, msg: &Value) -> Result<(), String> {
        let channel_id = self.channels[topic];
        let count = self.counts.entry(topic.to_string()).or_default();
        let ns = t;
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: *count as u32,
            log_time: ns,
            publish_time: ns,
        };
        *count += 1;
        self.w
            .write_to_known_channel(&header, msg.to_string().as_bytes())
            .map_err(|e| format!("mcap: {e}"))
    }

    /// One FrameTransform per link: world → link.
    fn write_transforms(&mut self, world: &World, t: u64) -> Result<(), String> {
        for (i, link) in world.template().model.links.iter().enumerate() {
            let p = world.link_pose(i);
            let q = p.rotation;
            let msg = json!({
                "timestamp": stamp(t), "parent_frame_id": WORLD_FRAME, "child_frame_id": link.name,
                "translation": vec3(p.translation),
                "rotation": {"x": q.x, "y": q.y, "z": q.z, "w": q.w},
            });
            self.write("/tf", t, &msg)?;
        }
        Ok(())
    }

    fn finish(mut self) -> Result<BTreeMap<String, u64>, String> {
        self.w.finish().map_err(|e| format!("mcap: {e}"))?;
        Ok(self.counts)
    }
}

/// JSON Schemas of the message types, following Foxglove's published schemas for
/// the fields written here.
fn schema_json(name: &str) -> String {
    let time = json!({"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}});
    let v3 = json!({"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}});
    let quat = json!({"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}, "w": {"type": "number"}}});
    let pose = json!({"type": "object", "properties": {"position": v3, "orientation": quat}});
    let color = json!({"type": "object", "properties": {"r": {"type": "number"}, "g": {"type": "number"}, "b": {"type": "number"}, "a": {"type": "number"}}});
    let list =
        |props: Value| json!({"type": "array", "items": {"type": "object", "properties": props}});
    let schema = match name {
        "foxglove.FrameTransform" => json!({
            "title": name, "type": "object",
            "properties": {"timestamp": time, "parent_frame_id": {"type": "string"},
                "child_frame_id": {"type": "string"}, "translation": v3, "rotation": quat},
        }),
        "foxglove.SceneUpdate" => json!({
            "title": name, "type": "object",
            "properties": {
                "deletions": {"type": "array", "items": {"type": "object"}},
                "entities": {"type": "array", "items": {"type": "object", "properties": {
                    "timestamp": time, "frame_id": {"type": "string"}, "id": {"type": "string"},
                    "lifetime": time, "frame_locked": {"type": "boolean"},
                    "metadata": {"type": "array"},
                    "arrows": list(json!({"pose": pose, "shaft_length": {"type": "number"}, "shaft_diameter": {"type": "number"}, "head_length": {"type": "number"}, "head_diameter": {"type": "number"}, "color": color})),
                    "cubes": list(json!({"pose": pose, "size": v3, "color": color})),
                    "spheres": list(json!({"pose": pose, "size": v3, "color": color})),
                    "cylinders": list(json!({"pose": pose, "size": v3, "bottom_scale": {"type": "number"}, "top_scale": {"type": "number"}, "color": color})),
                    "lines": list(json!({"type": {"type": "integer"}, "pose": pose, "thickness": {"type": "number"}, "scale_invariant": {"type": "boolean"}, "points": {"type": "array", "items": v3}, "color": color, "colors": {"type": "array", "items": color}, "indices": {"type": "array", "items": {"type": "integer"}}})),
                    "triangles": list(json!({"pose": pose, "points": {"type": "array", "items": v3}, "color": color, "colors": {"type": "array", "items": color}, "indices": {"type": "array", "items": {"type": "integer"}}})),
                    "texts": {"type": "array"}, "models": {"type": "array"},
                }}},
            },
        }),
        _ => json!({
            "title": name, "type": "object",
            "description": "One policy step of lunar_cat play: rewards, CaT violations and delta, joint torques (N·m), positions (rad), base height (m), joint power (W), EE errors (m, rad), and the normal force (N) on each non-foot link touching the terrain.",
            "properties": {"timestamp": time, "episode": {"type": "integer"}, "reward": {"type": "number"},
                "reward_terms": {"type": "object"}, "violations": {"type": "object"},
                "delta": {"type": ["number", "null"]}, "terminated": {"type": "boolean"}, "truncated": {"type": "boolean"},
                "action": {"type": "array", "items": {"type": "number"}},
                "joint_torque": {"type": "object"}, "joint_position": {"type": "object"},
                "base_height_m": {"type": "number"}, "joint_power_w": {"type": "number"},
                "ee_position_error_m": {"type": "number"}, "ee_orientation_error_rad": {"type": "number"},
                "body_contact_force_n": {"type": "object"}},
        }),
    };
    schema.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delta_by_hand() {
        let mut running_max = vec![1.0; 11];
        running_max[2] = 4.0;
        let d = DeltaModel::new(running_max.clone(), None);
        let mut c = vec![0.0; 11];
        assert_eq!(d.delta(&c), 0.0);
        c[2] = 2.0; // joint_torque: p_max 0.25 · 2/4
        assert!((d.delta(&c) - 0.125).abs() < 1e-7);
        c[0] = 5.0; // joint_position: p_max 0.9 · clip(5/1) = 0.9
        assert!((d.delta(&c) - 0.9).abs() < 1e-7);
        c[7] = 1e-3; // a hard constraint: δ = 1
        assert_eq!(d.delta(&c), 1.0);

        // A run that raised joint_torque's p_max to 0.8 (`train.cat.p_max`): 0.8 · 2/4. A
        // hard constraint listed with another p stays at 1.
        let meta = r#"{"iteration": 3, "constraints": [
            {"name": "joint_torque", "p_min": 0.05, "p_max": 0.8, "hard": false},
            {"name": "fall", "p_min": 1.0, "p_max": 0.5, "hard": true}]}"#;
        let d = DeltaModel::new(running_max, Some(meta));
        assert_eq!(d.p_max[2], 0.8);
        assert_eq!(d.p_max[7], 1.0);
        assert_eq!(d.p_max[0], 0.9, "an unlisted constraint keeps SPEC's");
        let mut c = vec![0.0; 11];
        c[2] = 2.0;
        assert!((d.delta(&c) - 0.4).abs() < 1e-7);
    }
}
