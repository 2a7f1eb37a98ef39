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
