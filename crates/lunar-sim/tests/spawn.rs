//! The spawn: how far the links other than the feet are from the terrain
//! (`World::body_clearance`), checked over flat ground against the calf clearance
//! (exact there) and a known depth, and the spawn search (`World::spawn_state`) that
//! keeps them `robot.spawn_clearance` off it without touching clear spawns.

use lunar_sim::config::{RobotConfig, WorldConfig};
use lunar_sim::ground::Ground;
use lunar_sim::terrain::{HeightGrid, Terrain};
use lunar_sim::world::{World, WorldTemplate, SPAWN_SEARCH_RADIUS};

/// A world on flat ground at z = 0, 4 m square around the origin.
fn flat_world() -> World {
    let ground = Ground::new(Terrain {
        grid: HeightGrid::flat(161, 161, 0.025, [-2.0, -2.0]),
        tiles: Vec::new(),
    });
    let template = WorldTemplate::with_ground(
        WorldConfig::default(),
        ground,
        lunar_sim::config::DEFAULT_URDF,
    )
    .expect("builds");
    World::new(template)
}

/// Spawn points where the task draws them: around each of the first 16 tiles'
/// centres, a 2 m square 0.2 m apart, headings varied, as (x m, y m, yaw rad).
fn spawn_points(world: &World) -> Vec<(f32, f32, f32)> {
    let tiles = &world.ground().terrain().tiles;
    assert!(!tiles.is_empty(), "the default terrain has spawn tiles");
    let mut points = Vec::new();
    for tile in tiles.iter().take(16) {
        for i in 0..10 {
            for j in 0..10 {
                let x = tile.center[0] - 1.0 + 0.2 * i as f32;
                let y = tile.center[1] - 1.0 + 0.2 * j as f32;
                points.push((x, y, 0.37 * (points.len() % 17) as f32));
            }
        }
    }
    points
}

/// The name of link `link` (index into `RobotModel::links`).
fn link_name(world: &World, link: usize) -> &str {
    world.template().model.link_names()[link]
}

#[test]
fn body_clearance_over_flat_ground_is_the_calf_clearance_and_goes_negative_by_the_depth() {
    let mut world = flat_world();
    let mut s = world.default_state(0.0, 0.0, 0.3);
    world.reset(&s);
    let (clearance, link) = world.body_clearance(1.0);
    // Standing, a calf is the link nearest the ground, and over flat ground the calf
    // clearance is exact (its rim's lowest point over the plane).
    assert!(
        link_name(&world, link).ends_with("_calf"),
        "nearest link {}",
        link_name(&world, link)
    );
    let calves = world.calf_clearances();
    let lowest_calf = calves.iter().copied().fold(f32::INFINITY, f32::min);
    assert!(
        (clearance - lowest_calf).abs() < 1e-4,
        "body clearance {clearance} m, lowest calf {lowest_calf} m"
    );
    assert!(clearance > 0.02, "a standing calf is clear: {clearance} m");
    // Lowered 5 mm past touching, that calf is 5 mm in the ground. (Deeper, the depth
    // is not the sinking: a triangle has no inside, and parry may push the calf out
    // through its underside.)
    s.base_position.z -= clearance + 0.005;
    world.reset(&s);
    let (sunk, sunk_link) = world.body_clearance(1.0);
    // (FL and FR, or RL and RR, stand level with each other: either may read lowest.)
    assert!(link_name(&world, sunk_link).ends_with("_calf"));
    assert!((sunk + 0.005).abs() < 1e-4, "5 mm deep read {sunk} m");
    // Sunk 2 m, the robot is wholly under the surface and touches no triangle, yet in.
    s.base_position.z -= 2.0;
    world.reset(&s);
    let (buried, _) = world.body_clearance(1.0);
    assert!(buried < -1.0, "2 m under the ground read {buried} m");
    // Nothing within a range shorter than the clearance reads as infinitely far.
    let standing = world.default_state(0.0, 0.0, 0.3);
    world.reset(&standing);
    assert_eq!(world.body_clearance(0.5 * clearance).0, f32::INFINITY);
}

#[test]
fn spawn_moves_only_a_spawn_too_close_to_the_terrain_and_moves_it_clear() {
    let mut world = World::new(WorldTemplate::new(WorldConfig::default()).expect("builds"));
    let need = world.template().config.robot.spawn_clearance;
    assert!(
        need > 0.0,
        "the default spawn keeps the links off the terrain"
    );
    let mut close = 0;
    let mut clear = 0;
    for (x, y, yaw) in spawn_points(&world) {
        let drawn = world.default_state(x, y, yaw);
        world.reset(&drawn);
        let (at_drawn, _) = world.body_clearance(need);
        let spawned = world.spawn_state(x, y, yaw);
        let pose = world.base_pose();
        assert!(
            pose.translation == spawned.base_position && pose.rotation == spawned.base_rotation,
            "the world is left in the spawn"
        );
        if at_drawn >= need {
            clear += 1;
            assert_eq!(spawned, drawn, "a clear spawn is the drawn one");
            continue;
        }
        close += 1;
        let (at_spawn, link) = world.body_clearance(need);
        assert!(
            at_spawn >= need,
            "({x}, {y}) moved to a spawn with {} only {at_spawn} m clear",
            link_name(&world, link)
        );
        let moved = spawned.base_position - drawn.base_position;
        assert!(
            (moved.x * moved.x + moved.y * moved.y).sqrt() <= SPAWN_SEARCH_RADIUS + 1e-5,
            "moved by {moved:?}"
        );
        assert_eq!(
            spawned.base_rotation, drawn.base_rotation,
            "the heading is kept"
        );
    }
    assert!(
        close > 0 && clear > close,
        "the grid holds spawns both ways: {close} close, {clear} clear"
    );
}

#[test]
fn spawn_clearance_zero_keeps_the_drawn_point_and_bad_values_are_refused() {
    let need = RobotConfig::default().spawn_clearance;
    let mut config = WorldConfig::default();
    config.robot.spawn_clearance = 0.0;
    let mut world = World::new(WorldTemplate::new(config).expect("builds"));
    let mut close = 0;
    for (x, y, yaw) in spawn_points(&world) {
        let drawn = world.default_state(x, y, yaw);
        world.reset(&drawn);
        if world.body_clearance(need).0 < need {
            close += 1;
            assert_eq!(
                world.spawn_state(x, y, yaw),
                drawn,
                "off, the spawn is the drawn one"
            );
        }
    }
    assert!(close > 0, "the grid holds spawns the default would move");
    for bad in [-0.01, 0.25, f32::NAN] {
        let robot = RobotConfig {
            spawn_clearance: bad,
            ..RobotConfig::default()
        };
        assert!(robot.validate().is_err(), "spawn_clearance {bad} accepted");
    }
}
