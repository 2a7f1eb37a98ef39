//! Checkpoints: exact resume, policy round trip, clear errors, and the NaN guard.

#![allow(clippy::needless_range_loop)]

use cat_rl::toy::PointMass;
use cat_rl::{IterationMetrics, Runner, RunnerError, Timing, TrainConfig};
use policy::io::load_policy;
use std::path::{Path, PathBuf};

fn cfg(seed: u64) -> TrainConfig {
    TrainConfig {
        seed,
        num_steps_per_env: 16,
        max_iterations: 20,
        actor_hidden: vec![32, 16],
        critic_hidden: vec![32],
        checkpoint_path: None,
        ..TrainConfig::default()
    }
}

/// The message of the error that `Runner::new` gives for `cfg` (it must refuse it).
fn config_error(cfg: TrainConfig) -> String {
    Runner::new(PointMass::new(16, true), cfg)
        .err()
        .expect("the runner accepted a bad config")
        .to_string()
}

/// A runner on `env` resumed from the checkpoint at `ck`.
fn resumed(env: PointMass, cfg: TrainConfig, ck: &Path) -> Runner<PointMass> {
    let mut r = Runner::new(env, cfg).unwrap();
    r.load_checkpoint(ck).unwrap();
    r
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("catrl_{name}_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn strip(mut m: IterationMetrics) -> IterationMetrics {
    m.timing = Timing::default();
    m
}

#[test]
fn resume_reproduces_the_uninterrupted_run() {
    let dir = tmpdir("resume");
    let ck = dir.join("ck.safetensors");
    let mut a = Runner::new(PointMass::new(16, true), cfg(3)).unwrap();
    let full: Vec<_> = (0..6).map(|_| strip(a.step_iteration().unwrap())).collect();

    let mut b = Runner::new(PointMass::new(16, true), cfg(3)).unwrap();
    for m in &full[..3] {
        assert_eq!(
            &strip(b.step_iteration().unwrap()),
            m,
            "same seed, same run"
        );
    }
    b.save_checkpoint(&ck).unwrap();
    // A runner built from another seed, then restored: continues exactly like run `a`.
    let mut c = resumed(PointMass::new(16, true), cfg(99), &ck);
    assert_eq!(c.iteration(), 3);
    for m in &full[3..] {
        assert_eq!(&strip(c.step_iteration().unwrap()), m);
    }
    assert_eq!(a.ac.params, c.ac.params);

    // The checkpoint is also a policy file: same weights and normaliser.
    let (ac, norm) = load_policy(&ck).unwrap();
    assert_eq!(ac.params, b.ac.params);
    assert_eq!(norm, b.norm);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_checkpoints_give_clear_errors() {
    let dir = tmpdir("bad");
    let ck = dir.join("ck.safetensors");
    let mut r = Runner::new(PointMass::new(16, true), cfg(4)).unwrap();
    r.step_iteration().unwrap();
    r.save_checkpoint(&ck).unwrap();

    let e = r
        .load_checkpoint(&dir.join("missing.safetensors"))
        .unwrap_err();
    assert!(
        matches!(e, RunnerError::File(_)) && e.to_string().contains("missing.safetensors"),
        "{e}"
    );

    let bytes = std::fs::read(&ck).unwrap();
    let cut = dir.join("cut.safetensors");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let e = r.load_checkpoint(&cut).unwrap_err();
    assert!(e.to_string().contains("corrupt"), "{e}");

    let other_net = TrainConfig {
        actor_hidden: vec![8],
        ..cfg(4)
    };
    let mut r2 = Runner::new(PointMass::new(16, true), other_net).unwrap();
    let e = r2.load_checkpoint(&ck).unwrap_err();
    assert!(
        matches!(e, RunnerError::Mismatch(_)) && e.to_string().contains("network config"),
        "{e}"
    );

    let mut r4 = Runner::new(PointMass::new(16, false), cfg(4)).unwrap();
    assert!(r4
        .load_checkpoint(&ck)
        .unwrap_err()
        .to_string()
        .contains("constraint"));

    let pol = dir.join("policy.safetensors");
    r.save_policy(&pol).unwrap();
    assert!(r
        .load_checkpoint(&pol)
        .unwrap_err()
        .to_string()
        .contains("not a training checkpoint"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_resume_may_change_the_number_of_envs() {
    let dir = tmpdir("envs");
    let ck = dir.join("ck.safetensors");
    let mut r = Runner::new(PointMass::new(16, true), cfg(5)).unwrap();
    for _ in 0..2 {
        r.step_iteration().unwrap();
    }
    r.save_checkpoint(&ck).unwrap();
    // Twice the envs: the policy and the iteration carry over, and it trains on.
    let mut wide = resumed(PointMass::new(32, true), cfg(6), &ck);
    assert_eq!(wide.iteration(), 2);
    assert_eq!(wide.ac.params, r.ac.params);
    assert_eq!(wide.norm, r.norm);
    let m = wide.step_iteration().unwrap();
    assert_eq!(m.iteration, 2);
    assert_eq!(
        m.total_env_steps,
        2 * 16 * 16 + 32 * 16,
        "a step of 32 envs"
    );
    assert!(m.mean_reward.is_finite());
    // The same envs as the checkpoint: still the exact resume (env state restored).
    let mut same = resumed(PointMass::new(16, true), cfg(6), &ck);
    assert_eq!(
        strip(same.step_iteration().unwrap()),
        strip(r.step_iteration().unwrap())
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn stagger_episodes_spreads_the_endings_of_episodes_the_runner_starts_together() {
    // 32-step episodes, 16-step iterations. Started together, no episode ends in the first
    // iteration and every one ends in the second; staggered (clocks uniform below 32), about
    // half end in each.
    let staggered = |seed| TrainConfig {
        stagger_episodes: true,
        ..cfg(seed)
    };
    let endings = |r: &mut Runner<PointMass>| -> Vec<usize> {
        (0..2)
            .map(|_| r.step_iteration().unwrap().episodes)
            .collect()
    };
    let mut together = Runner::new(PointMass::new(64, true), cfg(7)).unwrap();
    assert_eq!(endings(&mut together), [0, 64]);
    let mut apart = Runner::new(PointMass::new(64, true), staggered(7)).unwrap();
    let e = endings(&mut apart);
    assert!(e.iter().all(|k| (20..=44).contains(k)), "{e:?} of 64");

    // A resume that resets the envs (another number of them) staggers them again…
    let dir = tmpdir("stagger");
    let ck = dir.join("ck.safetensors");
    together.save_checkpoint(&ck).unwrap();
    let mut reset = resumed(PointMass::new(32, true), cfg(8), &ck);
    assert_eq!(
        reset.step_iteration().unwrap().episodes,
        0,
        "started together"
    );
    let mut reset = resumed(PointMass::new(32, true), staggered(8), &ck);
    let k = reset.step_iteration().unwrap().episodes;
    assert!((8..=24).contains(&k), "{k} of 32");
    // …and one that restores them continues them as they were.
    let mut restored = resumed(PointMass::new(64, true), staggered(8), &ck);
    let mut plain = resumed(PointMass::new(64, true), cfg(8), &ck);
    assert_eq!(
        strip(restored.step_iteration().unwrap()),
        strip(plain.step_iteration().unwrap())
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_resume_may_change_p_max_but_not_what_is_constrained() {
    let dir = tmpdir("pmax");
    let ck = dir.join("ck.safetensors");
    // Curriculum fraction 0: p is at p_max from the first iteration.
    let at = |p_max: Option<f32>| {
        let mut c = cfg(5);
        c.cat.curriculum_fraction = 0.0;
        if let Some(p) = p_max {
            c.cat.p_max.insert("speed".into(), p);
        }
        c
    };
    let mut a = Runner::new(PointMass::new(16, true), at(None)).unwrap();
    assert_eq!(
        a.step_iteration().unwrap().constraints[0].p_max_now,
        0.9f32 as f64
    );
    a.save_checkpoint(&ck).unwrap();

    let mut b = resumed(PointMass::new(16, true), at(Some(0.4)), &ck);
    assert_eq!(b.iteration(), 1);
    let m = b.step_iteration().unwrap();
    assert_eq!(m.constraints[0].p_max_now, 0.4f32 as f64);
    // The new p_max is what the next checkpoint keeps.
    b.save_checkpoint(&ck).unwrap();
    let mut c = resumed(PointMass::new(16, true), at(Some(0.4)), &ck);
    assert_eq!(
        c.step_iteration().unwrap().constraints[0].p_max_now,
        0.4f32 as f64
    );

    // The toy without its speed constraint is another constraint list, p_max or not.
    let mut d = Runner::new(PointMass::new(16, false), cfg(5)).unwrap();
    let e = d.load_checkpoint(&ck).unwrap_err();
    assert!(e.to_string().contains("constraint list differs"), "{e}");

    // The other way, a constraint added after the saved ones (none here), is a resume, and
    // the added constraint is measured from its first iteration on (that its first batch
    // seeds its maximum is checked by hand in gae_cat.rs).
    let unconstrained = dir.join("unconstrained.safetensors");
    d.step_iteration().unwrap();
    d.save_checkpoint(&unconstrained).unwrap();
    let mut f = resumed(PointMass::new(16, true), at(None), &unconstrained);
    assert_eq!(f.iteration(), 1);
    let m = f.step_iteration().unwrap();
    assert!(m.constraints[0].running_max > 0.0, "{m:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn nan_stops_cleanly_and_keeps_the_last_good_checkpoint() {
    let dir = tmpdir("nan");
    let ck = dir.join("ck.safetensors");
    let mut env = PointMass::new(16, false);
    env.nan_at_step = Some(3 * 16 + 5); // during iteration 3
    let c = TrainConfig {
        checkpoint_every: 1,
        checkpoint_path: Some(ck.clone()),
        ..cfg(5)
    };
    let mut r = Runner::new(env, c).unwrap();
    let mut seen = 0;
    let e = r
        .train(10, |_| {
            seen += 1;
            true
        })
        .unwrap_err();
    assert_eq!(seen, 3);
    assert!(
        matches!(e, RunnerError::NonFinite { iteration: 3, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("last checkpoint is kept"));
    assert!(r.ac.params_finite(), "the bad update was not applied");
    let fresh = resumed(PointMass::new(16, false), cfg(5), &ck);
    assert_eq!(fresh.iteration(), 3);
    assert!(fresh.ac.params_finite());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_config_is_rejected() {
    let e = Runner::new(
        PointMass::new(3, false),
        TrainConfig {
            num_steps_per_env: 5,
            ..cfg(1)
        },
    )
    .err()
    .unwrap();
    assert!(e.to_string().contains("minibatches"), "{e}");
    let e = Runner::new(
        PointMass::new(16, false),
        TrainConfig {
            init_std: 0.0,
            ..cfg(1)
        },
    )
    .err()
    .unwrap();
    assert!(matches!(e, RunnerError::Config(_)));
}

#[test]
fn train_config_defaults_are_the_papers_and_fill_missing_fields() {
    let c: TrainConfig =
        serde_json::from_str(r#"{"seed": 7, "ppo": {"entropy_coef": 0.01}}"#).unwrap();
    assert_eq!(c.seed, 7);
    assert_eq!(c.ppo.entropy_coef, 0.01);
    assert_eq!(c.ppo.clip_param, 0.2);
    assert_eq!((c.ppo.num_learning_epochs, c.ppo.num_mini_batches), (5, 4));
    assert_eq!(
        (c.ppo.gamma, c.ppo.lam, c.ppo.desired_kl),
        (0.99, 0.95, 0.01)
    );
    assert_eq!((c.num_steps_per_env, c.max_iterations), (24, 10_000));
    assert_eq!(c.actor_hidden, vec![512, 256, 128]);
    assert_eq!((c.cat.tau, c.cat.curriculum_fraction), (0.95, 0.6));
    let back: TrainConfig = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
    assert_eq!(back, c);
}

#[test]
fn max_std_bounds_the_action_noise_from_the_first_rollout() {
    // One bound per action: the first action is held at σ 0.25, the second bound (2.0)
    // is above σ₀ = 1 and leaves it alone.
    let mut r = Runner::new(
        PointMass::new(16, false),
        TrainConfig {
            max_std: vec![0.25, 2.0],
            ..cfg(3)
        },
    )
    .unwrap();
    r.step_iteration().unwrap();
    assert_eq!(r.storage().log_std, vec![0.25f64.ln() as f32, 0.0]);
    for _ in 0..3 {
        r.step_iteration().unwrap();
        assert!(r.ac.log_std()[0] <= 0.25f64.ln() as f32);
    }
    // A second dimension left free has moved away from σ₀ under the updates.
    assert_ne!(r.ac.log_std()[1], 0.0);
    // One bound for every action.
    let mut r = Runner::new(
        PointMass::new(16, false),
        TrainConfig {
            max_std: vec![0.5],
            ..cfg(3)
        },
    )
    .unwrap();
    r.step_iteration().unwrap();
    assert_eq!(r.storage().log_std, vec![0.5f64.ln() as f32; 2]);
    // Wrong length or a bound ≤ 0: a clear config error.
    for bad in [vec![0.5, 0.5, 0.5], vec![0.0]] {
        let e = config_error(TrainConfig {
            max_std: bad,
            ..cfg(3)
        });
        assert!(e.contains("max_std"), "{e}");
    }
}

#[test]
fn max_std_ramp_lowers_the_bound_geometrically_over_its_iterations() {
    // The first action's bound goes from 1 to 0.25 over iterations 1..=3: by hand 1, 1,
    // √(1 · 0.25) = 0.5, 0.25, then stays; the second's stays at 8.
    let c = TrainConfig {
        init_std: 4.0,
        max_std: vec![1.0, 8.0],
        max_std_final: vec![0.25, 8.0],
        max_std_ramp: [1, 3],
        ..cfg(3)
    };
    let by_hand = [1.0, 1.0, 0.5, 0.25, 0.25, 0.25];
    for (it, want) in by_hand.iter().enumerate() {
        assert!((c.std_bound(0, it) - want).abs() < 1e-12, "iteration {it}");
        assert!((c.std_bound(1, it) - 8.0).abs() < 1e-12);
    }
    // Each rollout's σ is within the bound, and on it where the bound has just fallen
    // (σ₀ = 4 is above every bound; an update moves σ by far less than a factor of 2).
    let mut r = Runner::new(PointMass::new(16, false), c.clone()).unwrap();
    for (it, &want) in by_hand.iter().enumerate() {
        r.step_iteration().unwrap();
        let got = r.storage().log_std[0].exp() as f64;
        assert!(
            got <= want * (1.0 + 1e-6),
            "iteration {it}: σ {got} over {want}"
        );
        if it == 0 || want < by_hand[it - 1] {
            assert!(
                (got - want).abs() < 1e-6,
                "iteration {it}: σ {got}, bound {want}"
            );
        }
    }
    // Bad schedules are clear config errors.
    for (bad, word) in [
        (
            TrainConfig {
                max_std_final: vec![0.5],
                ..c.clone()
            },
            "max_std_final",
        ),
        (
            TrainConfig {
                max_std_final: vec![0.0, 1.0],
                ..c.clone()
            },
            "max_std_final",
        ),
        (
            TrainConfig {
                max_std_ramp: [3, 3],
                ..c.clone()
            },
            "max_std_ramp",
        ),
    ] {
        let e = config_error(bad);
        assert!(e.contains(word), "{e}");
    }
}

#[test]
fn frozen_actions_keep_their_sigma_and_leave_the_rollouts_log_prob() {
    let mut c = cfg(3);
    c.ppo.frozen_actions = vec![1];
    let mut r = Runner::new(PointMass::new(16, false), c).unwrap();
    let ls1 = r.ac.log_std()[1];
    for _ in 0..3 {
        r.step_iteration().unwrap();
    }
    // From a fresh optimiser its σ never moves (its gradient is 0); the other's does.
    assert_eq!(r.ac.log_std()[1], ls1);
    assert_ne!(r.ac.log_std()[0], 0.0);
    // The stored log-probabilities are of action 0 alone.
    let st = r.storage();
    for k in 0..8 {
        let (act, mu) = (&st.actions[2 * k..2 * k + 2], &st.mu[2 * k..2 * k + 2]);
        let want = policy::gaussian_log_prob_except(act, mu, &st.log_std, &[1]);
        assert_eq!(st.log_probs[k], want);
        assert_ne!(
            st.log_probs[k],
            policy::gaussian_log_prob(act, mu, &st.log_std)
        );
    }
    let mut bad = cfg(3);
    bad.ppo.frozen_actions = vec![2];
    let e = config_error(bad);
    assert!(
        e.contains("frozen_actions") && e.contains("action 2"),
        "{e}"
    );
}

#[test]
fn reward_scale_scales_what_ppo_sees_and_not_the_logged_reward() {
    // 16 steps of 32-step episodes: no time-out in the first rollout, so every stored
    // reward is the scaled one (a power of two keeps the f32 product exact).
    let run = |reward_scale: f64| {
        let mut r = Runner::new(
            PointMass::new(16, true),
            TrainConfig {
                reward_scale,
                ..cfg(3)
            },
        )
        .unwrap();
        let m = r.step_iteration().unwrap();
        (r.storage().rewards.clone(), m.mean_reward)
    };
    let (plain, plain_logged) = run(1.0);
    let (scaled, scaled_logged) = run(0.25);
    assert!(plain.iter().any(|&x| x > 0.0));
    let quarter: Vec<f32> = plain.iter().map(|x| 0.25 * x).collect();
    assert_eq!(scaled, quarter);
    assert_eq!(scaled_logged, plain_logged);
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = config_error(TrainConfig {
            reward_scale: bad,
            ..cfg(3)
        });
        assert!(e.contains("reward_scale"), "{e}");
    }
}

#[test]
fn a_widened_checkpoint_holds_the_widened_policy_and_keeps_the_rest() {
    use cat_rl::widen_checkpoint_inputs;
    use policy::io::{policy_from_safetensors, SafeTensors};
    let dir = tmpdir("widen");
    let ck = dir.join("ck.safetensors");
    let mut runner = Runner::new(PointMass::new(16, true), cfg(4)).unwrap();
    for _ in 0..3 {
        runner.step_iteration().unwrap();
    }
    runner.save_checkpoint(&ck).unwrap();
    let st = SafeTensors::read(&ck).unwrap();
    let wide = widen_checkpoint_inputs(&st, 4, &[0.5, -1.0], &[2.0, 3.0]).unwrap();
    let (ac, _) = policy_from_safetensors(&st, None).unwrap();
    let (wac, wnorm) = policy_from_safetensors(&wide, None).unwrap();
    assert_eq!(wac.config().obs_dim, 6);
    assert_eq!(wac.params, ac.with_inputs_inserted(4, 2).params);
    assert_eq!(&wnorm.mean()[4..], &[0.5, -1.0]);
    assert_eq!(&wnorm.var()[4..], &[2.0, 3.0]);
    // Adam's moments: zero at the new weights, the rest where their parameters went.
    for name in ["optim.adam_m", "optim.adam_v"] {
        let old = st.get_f32(name, None).unwrap();
        let new = wide.get_f32(name, None).unwrap();
        assert_eq!(new, ac.widen_flat(&old, 4, 2), "{name}");
        assert!(old.iter().any(|m| *m != 0.0), "{name} was trained");
    }
    // Everything else is the checkpoint's.
    for (name, t) in &st.tensors {
        let widened = name.ends_with(".0.weight")
            || name.starts_with("optim.adam")
            || name.starts_with("obs_norm.");
        if !widened {
            assert_eq!(Some(t), wide.tensors.get(name), "{name}");
        }
    }
    assert_eq!(
        st.meta("checkpoint").unwrap(),
        wide.meta("checkpoint").unwrap()
    );
    let e = widen_checkpoint_inputs(&st, 5, &[0.0], &[1.0])
        .err()
        .unwrap();
    assert!(e.to_string().contains("at 5 into 4"), "{e}");
    let e = widen_checkpoint_inputs(&st, 4, &[0.0], &[]).err().unwrap();
    assert!(e.to_string().contains("cannot insert"), "{e}");
}
