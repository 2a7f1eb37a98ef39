//! Physics of one world against analytic truth: free fall, momentum in zero
//! gravity, torque clipping, joint limits, determinism, exact reset, the
//! height scan against parry ray casts, and the loaded inertias against the URDF.

// Joint-indexed arrays read more clearly with index loops.
#![allow(clippy::needless_range_loop)]

use std::sync::Arc;

use lunar_sim::config::{Gravity, WorldConfig, JOINT_NAMES, NUM_JOINTS};
use lunar_sim::ground::Ground;
use lunar_sim::pool::WorldPool;
use lunar_sim::terrain::{generate, TerrainConfig, TerrainPreset};
use lunar_sim::world::{RobotState, World, WorldTemplate, SCAN_POINTS};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::parry::query::Ray;
use rapier3d::prelude::*;

fn template(gravity: Gravity, preset: TerrainPreset) -> Arc<WorldTemplate> {
    WorldTemplate::new(WorldConfig {
        gravity,
        terrain: TerrainConfig::preset(preset, 7),
        ..WorldConfig::default()
    })
    .expect("default config builds")
}

/// The robot in its default pose with its base `height` m above the terrain at the origin.
fn floating(world: &mut World, height: f32) -> RobotState {
    let mut s = world.default_state(0.0, 0.0, 0.0);
    s.base_position.z = world.ground().height_at(0.0, 0.0) + height;
    s
}

fn free_fall(gravity: Gravity) {
    let g = gravity.magnitude();
    let mut world = World::new(template(gravity, TerrainPreset::Flat));
    let s = floating(&mut world, 20.0);
    world.reset(&s);
    let z0 = world.center_of_mass().z;
    let dt = world.dt();
    let n = 200; // 1 s
    for _ in 0..n {
        world.step();
    }
    let t = n as f32 * dt;
    let mass = world.template().model.total_mass;
    let vz = world.linear_momentum().z / mass;
    assert!(
        (-vz / t - g).abs() <= 1e-3 * g,
        "COM acceleration {} m/s^2, expected {g}",
        -vz / t
    );
    // Semi-implicit Euler: z_n = z0 - g dt^2 n (n + 1) / 2, exactly.
    let expected = z0 - g * dt * dt * (n * (n + 1)) as f32 / 2.0;
    let z = world.center_of_mass().z;
    assert!(
        (z - expected).abs() < 1e-3 * (z0 - expected),
        "COM fell to {z}, expected {expected}"
    );
    assert!(world.foot_forces().iter().all(|f| *f == 0.0));
}

#[test]
fn base_falls_freely_at_lunar_gravity() {
    free_fall(Gravity::Moon);
}

#[test]
fn base_falls_freely_at_earth_gravity() {
    free_fall(Gravity::Earth);
}

/// Largest centre-of-mass excursion over 1 s of floating in zero gravity while
/// every joint tracks a 1 Hz, `amplitude` rad sinusoid (internal torques only).
fn floating_com_drift(dt: f32, amplitude: f32) -> f32 {
    let t = WorldTemplate::new(WorldConfig {
        dt,
        gravity: Gravity::Custom(0.0),
        terrain: TerrainConfig::preset(TerrainPreset::Flat, 0),
        ..WorldConfig::default()
    })
    .expect("builds");
    let mut world = World::new(t);
    let s = floating(&mut world, 5.0);
    world.reset(&s);
    let c0 = world.center_of_mass();
    let q0 = *world.q();
    let mut drift: f32 = 0.0;
    let mut peak_torque: f32 = 0.0;
    let n = (1.0 / dt).round() as usize;
    for k in 0..n {
        let phase = k as f32 * dt * std::f32::consts::TAU;
        let target: [f32; NUM_JOINTS] = std::array::from_fn(|j| {
            q0[j] + amplitude * ((phase + j as f32).sin() - (j as f32).sin())
        });
        world.set_targets(&target);
        world.step();
        drift = drift.max((world.center_of_mass() - c0).length());
        peak_torque = peak_torque.max(world.tau().iter().fold(0.0, |m, t| m.max(t.abs())));
    }
    assert!(peak_torque > 1.0, "the joints were not driven");
    drift
}

#[test]
fn zero_gravity_internal_torques_keep_the_centre_of_mass() {
    let drift = floating_com_drift(0.005, 0.25);
    assert!(drift < 1e-3, "centre of mass drifted {drift} m in 1 s");
    // What drift remains is the integrator's first-order error: it halves with dt.
    let finer = floating_com_drift(0.0025, 0.25);
    let ratio = finer / drift;
    eprintln!("COM drift {drift:e} m at 5 ms, {finer:e} m at 2.5 ms");
    assert!(
        (0.35..0.65).contains(&ratio),
        "drift {drift} m at 5 ms, {finer} m at 2.5 ms"
    );
}

#[test]
fn torques_are_clipped_and_limits_hold_when_driven_against() {
    let mut world = World::new(template(Gravity::Moon, TerrainPreset::Flat));
    let s = floating(&mut world, 3.0);
    world.reset(&s);
    let cfg = world.template().config.robot.clone();
    let model = world.template().model.clone();
    // Targets far beyond each limit, alternating sides every 0.5 s.
    // Overshoot while held against the limit (last 40 steps of each phase) and at impact.
    let mut held = [0.0f32; NUM_JOINTS];
    let mut peak = [0.0f32; NUM_JOINTS];
    let mut speed = [0.0f32; NUM_JOINTS];
    let dt = world.dt();
    for k in 0..400 {
        let side = (k / 100) % 2;
        let target: [f32; NUM_JOINTS] = std::array::from_fn(|j| {
            model.joints[j].limits[side] + if side == 0 { -2.0 } else { 2.0 }
        });
        world.set_targets(&target);
        world.step();
        for j in 0..NUM_JOINTS {
            let tau = world.tau()[j];
            assert!(
                tau.abs() <= cfg.effort_limit[j] * (1.0 + 1e-6),
                "{}: torque {tau} over its limit {}",
                JOINT_NAMES[j],
                cfg.effort_limit[j]
            );
            let [lo, hi] = model.joints[j].limits;
            let q = world.q()[j];
            let over = (lo - q).max(q - hi);
            peak[j] = peak[j].max(over);
            speed[j] = speed[j].max(world.qd()[j].abs());
            if k % 100 >= 60 {
                held[j] = held[j].max(over);
            }
        }
    }
    // Rapier enables a multibody limit only once the joint is past it, so a joint
    // crosses by up to one step of travel at impact, and a joint held at full
    // torque by about alpha*dt^2 per step before being pulled back (docs/PHYSICS.md).
    eprintln!("held {held:?}\npeak {peak:?}\nspeed {speed:?}");
    for j in 0..NUM_JOINTS {
        assert!(
            held[j] < 0.15,
            "{} held {} rad past its limit",
            JOINT_NAMES[j],
            held[j]
        );
        let one_step = speed[j] * dt;
        assert!(
            peak[j] <= 1.1 * one_step,
            "{} overshot its limit by {} rad at impact, more than one step of travel ({one_step} rad)",
            JOINT_NAMES[j],
            peak[j]
        );
        assert!(
            peak[j] > 0.0,
            "{} never reached its limit: the test did not drive it",
            JOINT_NAMES[j]
        );
    }
}

fn random_state(world: &mut World, rng: &mut ChaCha8Rng) -> RobotState {
    let model = world.template().model.clone();
    let mut s = world.default_state(
        rng.random_range(-2.0..2.0),
        rng.random_range(-2.0..2.0),
        0.0,
    );
    s.base_rotation = Rotation::from_euler(
        rapier3d::glamx::EulerRot::ZYX,
        rng.random_range(-3.0..3.0),
        rng.random_range(-0.3..0.3),
        rng.random_range(-0.3..0.3),
    );
    s.base_position.z += 1.0;
    for j in 0..NUM_JOINTS {
        let [lo, hi] = model.joints[j].limits;
        s.q[j] = rng.random_range(lo..hi);
        s.qd[j] = rng.random_range(-1.0..1.0);
    }
    s.base_linvel = Vector::new(0.1, -0.2, 0.05);
    s.base_angvel = Vector::new(0.0, 0.1, -0.3);
    s
}

#[test]
fn reset_is_exact_and_trajectories_are_deterministic() {
    let t = template(Gravity::Moon, TerrainPreset::Rough);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut a = World::new(t.clone());
    let s = random_state(&mut a, &mut rng);
    a.reset(&s);
    assert_eq!(a.q(), &s.q, "reset sets q exactly");
    assert_eq!(a.qd(), &s.qd, "reset sets q-dot exactly");
    assert_eq!(a.base_pose().translation, s.base_position);
    assert_eq!(a.base_pose().rotation, s.base_rotation);
    let run = |w: &mut World| -> Vec<f32> {
        let mut trace = Vec::new();
        for _ in 0..300 {
            w.step();
            trace.extend_from_slice(w.q());
            trace.extend_from_slice(&w.base_pose().translation.to_array());
            trace.extend_from_slice(w.foot_forces());
        }
        trace
    };
    let first = run(&mut a);
    // The same world, reset after it has run (contacts, caches, torques in flight).
    a.reset(&s);
    let again = run(&mut a);
    // A fresh world from the same template.
    let mut b = World::new(t);
    b.reset(&s);
    let fresh = run(&mut b);
    assert!(first == again, "reset world diverged from its first run");
    assert!(first == fresh, "fresh world diverged from the reset world");
}

/// Largest |grid height - parry ray-cast height| over `n` random points within
/// `half` m of the terrain's centre, and over the scan of a robot standing there.
fn scan_vs_ray_cast(preset: TerrainPreset, half: f32, n: usize) -> f64 {
    let ground = Ground::new(generate(&TerrainConfig::preset(preset, 11)));
    let pose = ground.pose();
    let shape = ground.shape().clone();
    // Rays tilted by ~1e-4 rad (exactly vertical rays on grid lines miss), started
    // 0.1 m above the surface; the hit point is formed in f64.
    let dir = Vector::new(1e-4, 0.7e-4, -1.0).normalize();
    let cast = |x: f32, y: f32| -> f64 {
        let origin = Vector::new(x, y, ground.height_at(x, y) + 0.1);
        let toi = shape
            .cast_ray(&pose, &Ray::new(origin, dir), 1.0, true)
            .expect("the ray hits the terrain") as f64;
        let hit = [0, 1, 2].map(|k| origin.to_array()[k] as f64 + dir.to_array()[k] as f64 * toi);
        (ground.height_at_f64(hit[0], hit[1]) - hit[2]).abs()
    };
    let ([x0, y0], [x1, y1]) = ground.grid().extent();
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut worst: f64 = 0.0;
    for _ in 0..n {
        let x = cx + rng.random_range(-half..half);
        let y = cy + rng.random_range(-half..half);
        worst = worst.max(cast(x, y));
    }
    let t = WorldTemplate::with_ground(
        WorldConfig::default(),
        ground.clone(),
        lunar_sim::config::DEFAULT_URDF,
    )
    .expect("builds");
    let mut world = World::new(t);
    let s = world.default_state(cx + 0.3 * half, cy - 0.2 * half, 0.6);
    world.reset(&s);
    let mut scan = [0.0; SCAN_POINTS];
    world.height_scan(&mut scan);
    for (h, [x, y]) in scan.iter().zip(world.scan_points()) {
        assert_eq!(*h, ground.height_at(x, y), "the scan reads the grid");
        worst = worst.max(cast(x, y));
    }
    worst
}

#[test]
fn height_scan_agrees_with_parry_ray_casts() {
    // Within 8 m of the centre, on steep crater walls and on rough terrain: 1e-6 m.
    let craters = scan_vs_ray_cast(TerrainPreset::Craters, 8.0, 3000);
    assert!(
        craters <= 1e-6,
        "grid and ray cast disagree by {craters} m on craters"
    );
    let rough = scan_vs_ray_cast(TerrainPreset::Rough, 8.0, 3000);
    assert!(
        rough <= 1e-6,
        "grid and ray cast disagree by {rough} m on rough terrain"
    );
    // The 80 m curriculum field: beyond ~16 m from the centre f32 coordinates
    // resolve only ~2 um, which bounds the ray cast itself.
    let field = scan_vs_ray_cast(TerrainPreset::Curriculum, 30.0, 3000);
    assert!(
        field <= 4e-6,
        "grid and ray cast disagree by {field} m on the curriculum field"
    );
    eprintln!("craters {craters:e} m, rough {rough:e} m, curriculum {field:e} m");
}

#[test]
fn scan_grid_follows_the_heading() {
    let mut world = World::new(template(Gravity::Moon, TerrainPreset::Flat));
    let s = world.default_state(0.5, 0.25, std::f32::consts::FRAC_PI_2);
    world.reset(&s);
    let pts = world.scan_points();
    // First point: 0.8 m behind and 0.5 m to the right of the base, rotated by 90°.
    let [x, y] = pts[0];
    let base = world.base_pose().translation;
    assert!(
        (x - (base.x + 0.5)).abs() < 1e-5 && (y - (base.y - 0.8)).abs() < 1e-5,
        "{x} {y}"
    );
}

#[test]
fn loaded_inertias_match_the_urdf() {
    // Guards against parry's mis-oriented tensors for (near-)repeated eigenvalues.
    let world = World::new(template(Gravity::Moon, TerrainPreset::Flat));
    let urdf = urdf_rs::read_from_string(lunar_sim::config::DEFAULT_URDF).expect("URDF parses");
    for link in &world.template().model.links {
        let rb = &world.physics().bodies[link.body];
        let mp = rb.mass_properties().local_mprops;
        let src = urdf
            .links
            .iter()
            .find(|l| l.name == link.name)
            .expect("link in URDF");
        let i = &src.inertial.inertia;
        let expected = [
            [i.ixx, i.ixy, i.ixz],
            [i.ixy, i.iyy, i.iyz],
            [i.ixz, i.iyz, i.izz],
        ];
        let got = mp.reconstruct_inertia_matrix();
        let scale = i.ixx.max(i.iyy).max(i.izz);
        for r in 0..3 {
            for c in 0..3 {
                let e = (got.col(c)[r] as f64 - expected[r][c]).abs() / scale;
                assert!(
                    e < 3e-4,
                    "{}: inertia[{r}][{c}] {} vs {}",
                    link.name,
                    got.col(c)[r],
                    expected[r][c]
                );
            }
        }
        assert!((mp.mass() as f64 - src.inertial.mass.value).abs() < 1e-6);
        let com = src.inertial.origin.xyz;
        assert!(
            (mp.local_com - Vector::new(com[0] as f32, com[1] as f32, com[2] as f32)).length()
                < 1e-7
        );
    }
}

#[test]
fn config_limits_match_the_urdf_and_bad_configs_are_rejected() {
    let cfg = WorldConfig::default();
    let urdf = urdf_rs::read_from_string(lunar_sim::config::DEFAULT_URDF).expect("URDF parses");
    for (j, name) in JOINT_NAMES.iter().enumerate() {
        let joint = urdf
            .joints
            .iter()
            .find(|x| x.name == *name)
            .expect("joint in URDF");
        assert!(
            (joint.limit.effort as f32 - cfg.robot.effort_limit[j]).abs() < 1e-6,
            "{name} effort"
        );
        assert!(
            (joint.limit.velocity as f32 - cfg.robot.velocity_limit[j]).abs() < 1e-5,
            "{name} velocity"
        );
        let q = cfg.robot.default_q[j] as f64;
        assert!(
            joint.limit.lower < q && q < joint.limit.upper,
            "{name}: default pose outside its range"
        );
    }
    assert!(WorldConfig::from_toml("dt = 0.005\ngravity = \"mars\"").is_ok());
    let err = WorldConfig::from_toml("dtt = 0.005").unwrap_err();
    assert!(err.contains("dtt"), "{err}");
    let err = WorldConfig::from_toml("dt = -1.0").unwrap_err();
    assert!(err.contains("dt"), "{err}");
    let err = WorldConfig::from_toml("gravity = { custom = -3.0 }").unwrap_err();
    assert!(err.contains("gravity"), "{err}");
}

#[test]
fn pool_stepping_in_parallel_equals_stepping_one_by_one() {
    let t = template(Gravity::Moon, TerrainPreset::Rough);
    let n = 6;
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut pool = WorldPool::new(&t, n);
    let states: Vec<RobotState> = (0..n)
        .map(|_| random_state(&mut pool.worlds_mut()[0], &mut rng))
        .collect();
    for (w, s) in pool.worlds_mut().iter_mut().zip(&states) {
        w.reset(s);
    }
    let mut singles: Vec<World> = states
        .iter()
        .map(|s| {
            let mut w = World::new(t.clone());
            w.reset(s);
            w
        })
        .collect();
    let targets: Vec<f32> = (0..n * NUM_JOINTS)
        .map(|_| rng.random_range(-0.5..0.5))
        .collect();
    let threads = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("pool");
    threads.install(|| pool.step(&targets, 50));
    for (i, w) in singles.iter_mut().enumerate() {
        w.set_targets(
            targets[i * NUM_JOINTS..(i + 1) * NUM_JOINTS]
                .try_into()
                .expect("18"),
        );
        for _ in 0..50 {
            w.step();
        }
        assert_eq!(w.q(), pool.worlds()[i].q(), "world {i} differs");
        assert_eq!(
            w.base_pose(),
            pool.worlds()[i].base_pose(),
            "world {i} differs"
        );
    }
}

#[test]
fn arm_ee_jacobian_matches_finite_differences_of_the_ee_pose() {
    let mut world = World::new(template(Gravity::Moon, TerrainPreset::Flat));
    let mut s = floating(&mut world, 0.6);
    s.base_rotation = Rotation::from_rotation_z(0.7) * Rotation::from_rotation_x(0.2);
    // A bent, turned arm, away from the default pose's symmetry.
    let bend = [0.4f32, -0.5, 0.6, 0.3, -0.4, 0.5];
    for (i, b) in bend.iter().enumerate() {
        s.q[12 + i] += b;
    }
    world.reset(&s);
    let jac = world.arm_ee_jacobian();
    let h = 1e-3f32;
    for i in 0..6 {
        let mut plus = s;
        let mut minus = s;
        plus.q[12 + i] += h;
        minus.q[12 + i] -= h;
        world.reset(&plus);
        let p = world.ee_pose();
        world.reset(&minus);
        let m = world.ee_pose();
        let linear = (p.translation - m.translation) / (2.0 * h);
        let angular = (p.rotation * m.rotation.inverse()).to_scaled_axis() / (2.0 * h);
        let numeric = linear.to_array().into_iter().chain(angular.to_array());
        for (row, n) in numeric.enumerate() {
            let a = jac[(row, i)];
            assert!(
                (a - n).abs() <= 5e-3 + 5e-3 * n.abs(),
                "arm joint {i}, row {row}: Jacobian {a} against finite difference {n}"
            );
        }
    }
    // The arm's first joint (waist) turns the EE about the base's z axis.
    let z = s.base_rotation * Vector::Z;
    let waist = Vector::new(jac[(3, 0)], jac[(4, 0)], jac[(5, 0)]);
    assert!(
        (waist - z).length() < 1e-4,
        "waist axis {waist:?} against {z:?}"
    );
}

#[test]
fn the_arm_search_finds_the_joints_of_a_reachable_ee_position() {
    let mut world = World::new(template(Gravity::Moon, TerrainPreset::Flat));
    let start = floating(&mut world, 0.5);
    // The EE's position with the arm's joints moved by known amounts, well inside their
    // ranges: the search from the start must find a pose within 1 mm of it.
    let mut moved = start;
    for (j, dq) in (12..NUM_JOINTS).zip([0.4, -0.3, 0.35, 0.2, -0.25, 0.3]) {
        moved.q[j] += dq;
    }
    world.reset(&moved);
    let goal = world.ee_pose().translation;
    let bounds = [[-3.0f32, 3.0]; NUM_JOINTS];
    let (q, cost) = world.arm_search(&start, &bounds, |ee| (ee.translation - goal).length());
    assert!(cost < 1e-3, "{} mm left", cost * 1e3);
    assert_eq!(q[..12], start.q[..12], "the legs are not searched");
    world.reset(&RobotState { q, ..start });
    assert!((world.ee_pose().translation - goal).length() == cost);
    // Bounds hold: with the waist pinned at its start, the search does not move it.
    let mut pinned = bounds;
    pinned[12] = [start.q[12], start.q[12]];
    let (q, _) = world.arm_search(&start, &pinned, |ee| (ee.translation - goal).length());
    assert_eq!(q[12], start.q[12]);
}

#[test]
fn calf_clearances_ahead_are_where_the_calves_then_are() {
    // No gravity, so the robot moves as one rigid body at the velocity it is given; a
    // descent at 1 m/s with a yaw at 2 rad/s, its joints held. What the clearance read
    // `h` s ahead predicts is compared with the clearance the simulation then reaches:
    // they differ by the arc the yaw draws and the joints' small give, under 2 mm here.
    let t = WorldTemplate::new(WorldConfig {
        gravity: Gravity::Custom(0.0),
        terrain: TerrainConfig::preset(TerrainPreset::Flat, 0),
        ..WorldConfig::default()
    })
    .expect("builds");
    let mut world = World::new(t);
    let mut s = floating(&mut world, 0.4);
    s.base_linvel = Vector::new(0.3, 0.0, -1.0);
    s.base_angvel = Vector::new(0.0, 0.0, 2.0);
    world.reset(&s);
    world.set_targets(&s.q);
    world.step();
    let h = 0.04;
    let steps = (h / world.dt()).round() as usize;
    let now = world.calf_clearances();
    let ahead = world.calf_clearances_within(h);
    for _ in 0..steps {
        world.step();
    }
    let then = world.calf_clearances();
    for leg in 0..4 {
        // 1 m/s down for 0.04 s: 4 cm lower.
        assert!(
            (now[leg] - ahead[leg] - 0.04).abs() < 2e-3,
            "leg {leg}: now {} ahead {}",
            now[leg],
            ahead[leg]
        );
        assert!(
            (ahead[leg] - then[leg]).abs() < 2e-3,
            "leg {leg}: predicted {} reached {}",
            ahead[leg],
            then[leg]
        );
    }
    // Rising, now is the lower of the two; at rest, ahead is now.
    for vz in [1.0, 0.0] {
        s.base_linvel = Vector::new(0.0, 0.0, vz);
        s.base_angvel = Vector::ZERO;
        world.reset(&s);
        world.step();
        assert_eq!(
            world.calf_clearances_within(h),
            world.calf_clearances(),
            "{vz} m/s"
        );
    }
}

#[test]
fn calf_clearances_match_parry_distances_over_flat_ground() {
    let t = template(Gravity::Moon, TerrainPreset::Flat);
    let mut world = World::new(t.clone());
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    // The flat terrain as a slab whose top is the terrain's height: parry's distance
    // from each calf's cylinders to it is the clearance, found by GJK, not by our formula
    // (to within GJK's tolerance: the largest gap, printed at the end, is 0.6 mm here).
    let top = world.ground().height_at(0.0, 0.0);
    let slab = Cuboid::new(Vector::new(50.0, 50.0, 1.0));
    let slab_pose = Pose::from_translation(Vector::new(0.0, 0.0, top - 1.0));
    let (mut compared, mut largest_gap) = (0, 0.0f32);
    for _ in 0..40 {
        let mut s = random_state(&mut world, &mut rng);
        s.base_position.z = top + rng.random_range(0.2..0.5);
        world.reset(&s);
        // One step, after which Rapier has placed the colliders itself: the cylinders' poses
        // below are its own, not composed the way calf_clearances composes them.
        world.step();
        let ours = world.calf_clearances();
        for (leg, handles) in t.model.calf_cylinders.iter().enumerate() {
            let gjk = handles
                .iter()
                .map(|h| {
                    let collider = &world.physics().colliders[*h];
                    let pose = collider.position();
                    rapier3d::parry::query::distance(pose, collider.shape(), &slab_pose, &slab)
                        .unwrap()
                        .distance
                })
                .fold(f32::INFINITY, f32::min);
            if gjk > 1e-3 {
                assert!(
                    (ours[leg] - gjk).abs() < 1e-3,
                    "leg {leg}: ours {} parry {gjk}",
                    ours[leg]
                );
                compared += 1;
                largest_gap = largest_gap.max((ours[leg] - gjk).abs());
            } else {
                assert!(ours[leg] < 1e-3, "leg {leg} touches: ours {}", ours[leg]);
            }
        }
    }
    assert!(compared > 100, "only {compared} calves clear of the ground");
    println!("{compared} calves compared, largest |ours - GJK| {largest_gap} m");
}
