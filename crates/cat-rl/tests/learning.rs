//! Learning tests on the toy point mass (cat_rl::toy::PointMass): PPO reaches the goal; with a
//! speed constraint, CaT drives the violation rate down, below unconstrained training.

#![allow(clippy::needless_range_loop)]

use cat_rl::toy::PointMass;
use cat_rl::{CatConfig, IterationMetrics, Runner, TrainConfig};

fn cfg(iterations: usize, seed: u64) -> TrainConfig {
    TrainConfig {
        seed,
        num_steps_per_env: 32,
        max_iterations: iterations,
        actor_hidden: vec![64, 64],
        critic_hidden: vec![64, 64],
        checkpoint_path: None,
        ..TrainConfig::default()
    }
}

fn run(env: PointMass, c: TrainConfig) -> Vec<IterationMetrics> {
    let n = c.max_iterations;
    let mut r = Runner::new(env, c).unwrap();
    let mut out = Vec::new();
    r.train(n, |m| {
        out.push(m.clone());
        true
    })
    .unwrap();
    out
}

fn mean_return(ms: &[IterationMetrics]) -> f64 {
    let v: Vec<f64> = ms.iter().filter_map(|m| m.mean_episode_return).collect();
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn ppo_solves_point_mass_reaching() {
    let ms = run(PointMass::new(64, false), cfg(40, 1));
    for m in &ms {
        eprintln!(
            "it {:3} ret {:?} std {:.3} lr {:.2e} kl {:.4} vloss {:.4} dist {:?}",
            m.iteration,
            m.mean_episode_return,
            m.action_std,
            m.learning_rate,
            m.kl,
            m.value_loss,
            m.env_info
        );
    }
    let first = mean_return(&ms[..3]);
    let last = mean_return(&ms[ms.len() - 5..]);
    eprintln!("return first {first:.2} last {last:.2}");
    // A random policy earns ~8 of a possible 32; reaching and staying at the goal earns > 22.
    assert!(last > 20.0, "final return {last:.2}");
    let dist = ms.last().unwrap().env_info[0].1;
    assert!(dist < 0.15, "final distance {dist:.3} m");
}

#[test]
fn cat_reduces_constraint_violations() {
    let iters = 40;
    let with = run(PointMass::new(64, true), cfg(iters, 2));
    let without = run(
        PointMass::new(64, true),
        TrainConfig {
            cat: CatConfig {
                enabled: false,
                ..CatConfig::default()
            },
            ..cfg(iters, 2)
        },
    );
    let rate = |ms: &[IterationMetrics]| {
        ms.iter()
            .map(|m| m.constraints[0].violation_rate)
            .sum::<f64>()
            / ms.len() as f64
    };
    for (a, b) in with.iter().zip(&without) {
        eprintln!(
            "it {:3} CaT rate {:.3} p {:.3} ret {:?} | plain rate {:.3} ret {:?}",
            a.iteration,
            a.constraints[0].violation_rate,
            a.constraints[0].mean_p,
            a.mean_episode_return,
            b.constraints[0].violation_rate,
            b.mean_episode_return
        );
    }
    let (early, late) = (rate(&with[..3]), rate(&with[iters - 5..]));
    let plain_late = rate(&without[iters - 5..]);
    eprintln!("CaT early {early:.3} late {late:.3}; plain late {plain_late:.3}");
    assert!(
        late < 0.5 * early,
        "CaT lowers the violation rate over training"
    );
    assert!(
        late < 0.5 * plain_late,
        "CaT is below unconstrained training"
    );
    // And the constrained policy still learns the task (more slowly: at ≤ 0.5 m/s).
    let dist =
        |ms: &[IterationMetrics]| ms.iter().map(|m| m.env_info[0].1).sum::<f64>() / ms.len() as f64;
    let (d0, d1) = (dist(&with[..3]), dist(&with[iters - 5..]));
    eprintln!("CaT final distance {d0:.3} -> {d1:.3} m");
    // Slower than unconstrained (noise must stay under 0.5 m/s too), but clearly closer.
    assert!(
        d1 < 0.8 * d0,
        "constrained policy still reaches: final distance {d0:.3} -> {d1:.3} m"
    );
}

/// Mean ‖μ(M s) − M μ(s)‖² of `r`'s actor over observations of the point mass's square
/// (M: y → −y), normalised as the runner normalises them.
fn asymmetry(r: &Runner<PointMass>) -> f64 {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let rows = 256;
    let raw: Vec<f32> = (0..rows * 4).map(|_| rng.random_range(-1.0..1.0)).collect();
    let reflect = |o: &[f32]| -> Vec<f32> {
        o.chunks(4)
            .flat_map(|o| [o[0], -o[1], o[2], -o[3]])
            .collect()
    };
    let mut ws = r.ac.workspace(rows);
    let mut normalised = vec![0.0; raw.len()];
    r.norm.normalize(&raw, &mut normalised);
    let mu = r.ac.actor_forward(&normalised, rows, &mut ws).to_vec();
    r.norm.normalize(&reflect(&raw), &mut normalised);
    let mu_m = r.ac.actor_forward(&normalised, rows, &mut ws).to_vec();
    let sum: f32 = mu
        .chunks(2)
        .zip(mu_m.chunks(2))
        .map(|(a, b)| (b[0] - a[0]).powi(2) + (b[1] + a[1]).powi(2))
        .sum();
    sum as f64 / rows as f64
}

#[test]
fn the_symmetry_loss_makes_the_policy_its_own_mirror_image() {
    let train = |symmetry_coef: f64| {
        let mut c = cfg(15, 4);
        c.ppo.symmetry_coef = symmetry_coef;
        let mut r = Runner::new(PointMass::new(32, false), c).unwrap();
        r.train(15, |_| true).unwrap();
        asymmetry(&r)
    };
    let (without, with) = (train(0.0), train(1.0));
    eprintln!("asymmetry: {without} without the loss, {with} with it");
    assert!(
        with < 0.2 * without,
        "asymmetry {with} with the loss against {without} without"
    );
    let mut env = PointMass::new(8, false);
    env.has_mirror = false;
    let mut c = cfg(1, 4);
    c.ppo.symmetry_coef = 0.5;
    let err = Runner::new(env, c)
        .err()
        .expect("no mirror, no symmetry loss");
    assert!(
        err.to_string().contains("needs an env with a mirror"),
        "{err}"
    );
}

#[test]
fn the_mirror_averaged_actor_learns_and_its_policy_file_runs_what_it_trained() {
    use cat_rl::VecEnv;
    use policy::{InferencePolicy, PolicyMirror};
    let mut c = cfg(40, 1);
    c.ppo.mirror_averaged_actor = true;
    let env = PointMass::new(64, false);
    let maps = env.mirror().expect("the point mass has a mirror");
    let maps = PolicyMirror {
        observation: maps.observation,
        action: maps.action,
    };
    let mut r = Runner::new(env, c).unwrap();
    let mut ms = Vec::new();
    r.train(40, |m| {
        ms.push(m.clone());
        true
    })
    .unwrap();
    // As well as the plain actor does in `ppo_solves_point_mass_reaching`.
    let last = mean_return(&ms[ms.len() - 5..]);
    let dist = ms.last().unwrap().env_info[0].1;
    eprintln!("mirror-averaged actor: final return {last:.2}, distance {dist:.3} m");
    assert!(
        last > 20.0 && dist < 0.15,
        "return {last:.2}, distance {dist:.3}"
    );

    // Its policy file carries the mirror and acts as ½ (μ(s) + M_a μ(M_o s)) on the
    // normalised observations, as the rollout acted.
    let path = std::env::temp_dir().join(format!("averaged_actor_{}.st", std::process::id()));
    r.save_policy(&path).unwrap();
    let mut deployed = InferencePolicy::load(&path, 16).unwrap();
    std::fs::remove_file(&path).unwrap();
    assert_eq!(deployed.mirror(), Some(&maps));
    let raw: Vec<f32> = (0..16 * 4).map(|i| (i as f32 * 0.71).sin()).collect();
    let mut reflected_raw = vec![0.0; raw.len()];
    for (m, o) in reflected_raw.chunks_mut(4).zip(raw.chunks(4)) {
        maps.observation.apply(o, m);
    }
    let mut ws = r.ac.workspace(16);
    let mut n = vec![0.0; raw.len()];
    r.norm.normalize(&raw, &mut n);
    let mut want = r.ac.actor_forward(&n, 16, &mut ws).to_vec();
    r.norm.normalize(&reflected_raw, &mut n);
    let reflected = r.ac.actor_forward(&n, 16, &mut ws).to_vec();
    policy::average_with_mirror(&mut want, &reflected, &maps.action);
    for (a, b) in deployed.act(&raw).iter().zip(&want) {
        assert!((a - b).abs() < 1e-5, "{a} against {b}");
    }

    // With the weights all but frozen (a learning rate of 1e-12), the rollout's means are the averaged
    // actor's on the stored observations and their mirror images.
    let mut c = cfg(1, 2);
    c.ppo.mirror_averaged_actor = true;
    c.ppo.schedule = cat_rl::LrSchedule::Fixed;
    c.ppo.learning_rate = 1e-12;
    let mut r = Runner::new(PointMass::new(8, false), c).unwrap();
    r.step_iteration().unwrap();
    let st = r.storage();
    let rows = st.batch_size();
    let mut ws = r.ac.workspace(rows);
    let mut want = r.ac.actor_forward(&st.obs, rows, &mut ws).to_vec();
    let reflected = r.ac.actor_forward(&st.obs_mirrored, rows, &mut ws).to_vec();
    policy::average_with_mirror(&mut want, &reflected, &maps.action);
    for (a, b) in st.mu.iter().zip(&want) {
        assert!((a - b).abs() < 1e-5, "rollout mean {a} against {b}");
    }

    // With the symmetry loss as well, it is the pull between the two passes, and it is logged.
    let mut c = cfg(1, 2);
    c.ppo.mirror_averaged_actor = true;
    c.ppo.symmetry_coef = 0.1;
    let mut r = Runner::new(PointMass::new(8, false), c).unwrap();
    let log = r.step_iteration().unwrap();
    assert!(
        log.symmetry_loss > 0.0 && log.symmetry_loss.is_finite(),
        "{log:?}"
    );
}
