//! GAE with float terminations and the CaT manager against hand-computed values.

#![allow(clippy::needless_range_loop)]

use cat_rl::{compute_gae, curriculum_p, CatConfig, ConstraintManager, ConstraintSpec};

fn gae(
    rewards: &[f32],
    values: &[f32],
    dones: &[f32],
    last: &[f32],
    t: usize,
    n: usize,
) -> (Vec<f32>, Vec<f32>) {
    let (mut ret, mut adv) = (vec![0.0; t * n], vec![0.0; t * n]);
    compute_gae(
        rewards, values, dones, last, t, n, 0.5, 0.5, &mut ret, &mut adv,
    );
    (ret, adv)
}

fn close(a: &[f32], b: &[f32]) {
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() < 1e-6, "{a:?} vs {b:?}");
    }
}

#[test]
fn gae_standard_cut_and_float() {
    // γ = λ = 0.5, r = [1, 2, 3], V = [0.5, 1, 1.5], V_T = 2 (worked by hand, see docs).
    let (r, v, last) = ([1.0, 2.0, 3.0], [0.5, 1.0, 1.5], [2.0]);
    let (ret, adv) = gae(&r, &v, &[0.0, 0.0, 0.0], &last, 3, 1);
    close(&adv, &[1.59375, 2.375, 2.5]);
    close(&ret, &[2.09375, 3.375, 4.0]);
    // δ = 1 at t = 1 cuts bootstrap and trace.
    let (ret, adv) = gae(&r, &v, &[0.0, 1.0, 0.0], &last, 3, 1);
    close(&adv, &[1.25, 1.0, 2.5]);
    close(&ret, &[1.75, 2.0, 4.0]);
    // δ = 0.5 at t = 1 halves both.
    let (_, adv) = gae(&r, &v, &[0.0, 0.5, 0.0], &last, 3, 1);
    close(&adv, &[1.421875, 1.6875, 2.5]);
}

#[test]
fn gae_keeps_envs_separate_step_major() {
    // Two envs interleaved (row t*N + n): env 0 as above with δ=0.5 at t=1, env 1 all zeros
    // except a reward of 1 at t=2 and V_T = 0.
    let r = [1.0, 0.0, 2.0, 0.0, 3.0, 1.0];
    let v = [0.5, 0.0, 1.0, 0.0, 1.5, 0.0];
    let d = [0.0, 0.0, 0.5, 0.0, 0.0, 0.0];
    let (_, adv) = gae(&r, &v, &d, &[2.0, 0.0], 3, 2);
    close(&adv, &[1.421875, 0.0625, 1.6875, 0.25, 2.5, 1.0]);
}

fn specs() -> Vec<ConstraintSpec> {
    vec![
        ConstraintSpec::soft("a", 0.1, 0.5),
        ConstraintSpec::hard("h"),
    ]
}

#[test]
fn cat_manager_hand_values_with_running_max() {
    let mut m = ConstraintManager::new(specs(), CatConfig::default());
    m.set_progress(0, 100);
    let mut delta = [0.0f32; 2];
    // Batch 1 seeds c_max with its max (2.0): δ = 0.1·[2/2, 1/2].
    m.compute(&[2.0, 0.0, 1.0, 0.0], &mut delta);
    close(&delta, &[0.1, 0.05]);
    close(m.running_max(), &[2.0, 0.0]);
    // Batch 2: c_max,a = 0.95·2 + 0.05·4 = 2.1, c_max,h = 0.05·0.3; hard violation → δ = 1.
    m.compute(&[0.0, 0.3, 4.0, 0.0], &mut delta);
    close(m.running_max(), &[2.1, 0.015]);
    close(&delta, &[1.0, 0.1]);
    // Batch 3 at iteration 30 of 100: p_max,a = 0.1 + 0.4·(30/60) = 0.3;
    // c_max,a = 0.95·2.1 + 0.05·1.05 = 2.0475; δ = 0.3·1.05/2.0475.
    m.set_progress(30, 100);
    close(m.p_now(), &[0.3, 1.0]);
    m.compute(&[1.05, 0.0, 0.0, 0.0], &mut delta);
    close(m.running_max(), &[2.0475, 0.01425]);
    close(&delta, &[0.3 * 1.05 / 2.0475, 0.0]);
    let s = m.take_stats();
    assert!((s[0].violation_rate - 4.0 / 6.0).abs() < 1e-12);
    assert!((s[0].mean_p - (0.1 + 0.05 + 0.1 + 0.3 * 1.05 / 2.0475) / 6.0).abs() < 1e-6);
    assert!(
        (s[1].violation_rate - 1.0 / 6.0).abs() < 1e-12 && (s[1].mean_p - 1.0 / 6.0).abs() < 1e-12
    );
    assert_eq!(m.take_stats()[0].violation_rate, 0.0, "stats reset");
}

#[test]
fn restored_maxima_cover_the_saved_constraints_and_the_added_ones_are_seeded_by_their_first_batch()
{
    let mut m = ConstraintManager::new(specs(), CatConfig::default());
    m.set_progress(0, 100);
    // A checkpoint that knew only "a", with c_max 2.0.
    m.set_running_max(&[2.0], true);
    assert!(
        !m.is_initialized(),
        "the added constraint is not seeded yet"
    );
    close(m.running_max(), &[2.0, 0.0]);
    let mut delta = [0.0f32; 2];
    // "a" goes on from 2.0: 0.95·2 + 0.05·1 = 1.95; "h" is seeded with the batch's 0.3, as
    // in a fresh run's first batch, not 0.05·0.3 from a maximum of 0.
    m.compute(&[1.0, 0.3, 0.5, 0.0], &mut delta);
    close(m.running_max(), &[1.95, 0.3]);
    close(&delta, &[1.0, 0.1 * 0.5 / 1.95]);
    assert!(m.is_initialized());
    // Restoring every constraint's maximum leaves none to seed.
    m.set_running_max(&[2.0, 1.0], true);
    m.compute(&[0.0, 0.5, 0.0, 0.0], &mut delta);
    close(m.running_max(), &[1.9, 0.975]);
}

#[test]
fn cat_disabled_keeps_only_hard_terminations() {
    let cfg = CatConfig {
        enabled: false,
        ..CatConfig::default()
    };
    let mut m = ConstraintManager::new(specs(), cfg);
    let mut delta = [0.0f32; 2];
    m.compute(&[2.0, 0.0, 1.0, 0.5], &mut delta);
    close(&delta, &[0.0, 1.0]);
    close(m.penalties(), &[0.0, 0.0]);
    assert!(m.take_stats()[0].mean_p > 0.0, "soft p still logged");
}

#[test]
fn penalty_baseline_by_hand() {
    let cfg = CatConfig {
        enabled: false,
        penalty_weight: 2.0,
        ..CatConfig::default()
    };
    let mut m = ConstraintManager::new(specs(), cfg);
    m.set_progress(0, 100);
    let mut delta = [0.0f32; 2];
    // c_max,a = 2: env 0 pays 2·0.1·(2/2), env 1 pays 2·0.1·(1/2); env 1's hard violation
    // still terminates and adds no penalty.
    m.compute(&[2.0, 0.0, 1.0, 0.5], &mut delta);
    close(&delta, &[0.0, 1.0]);
    close(m.penalties(), &[0.2, 0.1]);
    // With CaT on, the weight is ignored: δ carries the constraint.
    let mut on = ConstraintManager::new(
        specs(),
        CatConfig {
            penalty_weight: 2.0,
            ..CatConfig::default()
        },
    );
    on.compute(&[2.0, 0.0, 1.0, 0.5], &mut delta);
    close(&delta, &[0.1, 1.0]);
    close(on.penalties(), &[0.0, 0.0]);
}

#[test]
fn soft_constraints_listed_as_penalties_tax_while_the_others_terminate() {
    // Three constraints: soft "a" (CaT), soft "b" (a penalty), hard "h".
    let specs = vec![
        ConstraintSpec::soft("a", 0.1, 0.9),
        ConstraintSpec::soft("b", 0.2, 0.9),
        ConstraintSpec::hard("h"),
    ];
    let cfg = CatConfig {
        penalty_weight: 3.0,
        as_penalties: vec!["b".into()],
        ..CatConfig::default()
    };
    cfg.validate(&specs).unwrap();
    let mut m = ConstraintManager::new(specs, cfg);
    m.set_progress(0, 100);
    let mut delta = [0.0f32; 3];
    // c_max = (2, 4, 1). Env 0: δ = 0.1·(1/2) from "a", penalty 3·0.2·(4/4) from "b".
    // Env 1: only "b" violated: δ = 0, penalty 3·0.2·(1/4). Env 2: "a" at its max and the
    // hard one: δ = 1, no penalty.
    m.compute(&[1.0, 4.0, 0.0, 0.0, 1.0, 0.0, 2.0, 0.0, 1.0], &mut delta);
    close(&delta, &[0.05, 0.0, 1.0]);
    close(m.penalties(), &[0.6, 0.15, 0.0]);
}

#[test]
fn as_penalties_names_only_soft_constraints_once() {
    let specs = specs();
    let with = |names: &[&str]| CatConfig {
        as_penalties: names.iter().map(|s| s.to_string()).collect(),
        ..CatConfig::default()
    };
    assert!(with(&[]).validate(&specs).is_ok());
    assert!(with(&[&specs[0].name]).validate(&specs).is_ok());
    let unknown = with(&["nope"]).validate(&specs).unwrap_err();
    assert!(
        unknown.contains("no constraint named \"nope\""),
        "{unknown}"
    );
    let hard = with(&[&specs[1].name]).validate(&specs).unwrap_err();
    assert!(hard.contains("hard constraint"), "{hard}");
    let twice = with(&[&specs[0].name, &specs[0].name])
        .validate(&specs)
        .unwrap_err();
    assert!(twice.contains("twice"), "{twice}");
}

#[test]
fn p_max_overrides_name_soft_constraints_within_their_range() {
    let specs = specs();
    let with = |pairs: &[(&str, f32)]| CatConfig {
        p_max: pairs.iter().map(|&(n, p)| (n.to_string(), p)).collect(),
        ..CatConfig::default()
    };
    assert!(with(&[]).validate(&specs).is_ok());
    // "a" has p_min 0.1: its maximum may be anything in [0.1, 1].
    for p in [0.1, 0.9, 1.0] {
        assert!(with(&[("a", p)]).validate(&specs).is_ok(), "{p}");
    }
    for p in [0.05, 1.5, f32::NAN] {
        let e = with(&[("a", p)]).validate(&specs).unwrap_err();
        assert!(e.contains("must be in [p_min = 0.1, 1]"), "{e}");
    }
    let unknown = with(&[("nope", 0.5)]).validate(&specs).unwrap_err();
    assert!(
        unknown.contains("cat.p_max: no constraint named \"nope\""),
        "{unknown}"
    );
    let hard = with(&[("h", 0.5)]).validate(&specs).unwrap_err();
    assert!(hard.contains("hard constraint"), "{hard}");

    // Applied, only "a"'s maximum changes; the curriculum then rises from 0.1 to 0.9.
    let applied = with(&[("a", 0.9)]).apply_p_max(specs.clone());
    assert_eq!(applied[0], ConstraintSpec::soft("a", 0.1, 0.9));
    assert_eq!(applied[1], specs[1]);
    assert!((curriculum_p(&applied[0], 300, 1000, 0.6) - 0.5).abs() < 1e-6);
    // With c = c_max / 2 after the curriculum, p = 0.9 / 2 (0.5 / 2 without the override).
    let mut m = ConstraintManager::new(applied, CatConfig::default());
    m.set_progress(1000, 1000);
    let mut delta = [0.0f32; 2];
    m.compute(&[2.0, 0.0, 1.0, 0.0], &mut delta);
    close(&delta, &[0.9, 0.45]);
}

#[test]
fn curriculum_schedule_values() {
    let s = ConstraintSpec::soft("c", 0.05, 0.9);
    let p = |it| curriculum_p(&s, it, 1000, 0.6);
    assert!((p(0) - 0.05).abs() < 1e-7);
    assert!((p(300) - 0.475).abs() < 1e-6);
    assert!((p(600) - 0.9).abs() < 1e-7);
    assert!((p(999) - 0.9).abs() < 1e-7);
    assert_eq!(curriculum_p(&ConstraintSpec::hard("h"), 0, 1000, 0.6), 1.0);
}

#[test]
fn rollout_keeps_a_float_done_per_step() {
    use cat_rl::toy::PointMass;
    use cat_rl::{Runner, TrainConfig};
    let cfg = TrainConfig {
        num_steps_per_env: 16,
        actor_hidden: vec![8],
        critic_hidden: vec![8],
        ..TrainConfig::default()
    };
    let mut r = Runner::new(PointMass::new(8, true), cfg).unwrap();
    r.step_iteration().unwrap();
    let st = r.storage();
    let env0: Vec<f32> = (0..16).map(|t| st.dones[t * 8]).collect();
    let fractional = st.dones.iter().filter(|&&d| d > 0.0 && d < 1.0).count();
    assert!(fractional > 0, "CaT δ stored as float: {env0:?}");
    let mut distinct = env0.clone();
    distinct.sort_by(f32::total_cmp);
    distinct.dedup();
    assert!(
        distinct.len() > 3,
        "a δ per step, not one per rollout: {env0:?}"
    );
    assert!(
        st.rewards.iter().all(|&x| x >= 0.0),
        "CaT rewards clipped at 0"
    );
}
