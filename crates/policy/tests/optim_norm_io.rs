//! Adam against a hand-computed step, grad-norm clipping, the running normaliser, the policy
//! file (round trip, atomic write, corrupt and mismatched files) and inference.

#![allow(clippy::needless_range_loop)]

use policy::io::{load_policy, policy_from_safetensors, save_policy, FileError, SafeTensors};
use policy::{
    clip_grad_norm, ActorCritic, ActorCriticConfig, Adam, AdamConfig, InferencePolicy, RunningNorm,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn adam_matches_hand_computed_steps() {
    // p = [1, -2], g = [0.5, -0.1], lr = 0.1, β = (0.9, 0.999), ε = 1e-8.
    let mut opt = Adam::<f64>::new(2, AdamConfig::default());
    let mut p = vec![1.0, -2.0];
    opt.step(&mut p, &[0.5, -0.1], 0.1);
    // Step 1: m = 0.1 g, v = 0.001 g², m̂ = g, v̂ = g², update = lr·g/(|g| + ε) ≈ lr·sign(g).
    let e1 = [
        1.0 - 0.1 * 0.5 / (0.5 + 1e-8),
        -2.0 + 0.1 * 0.1 / (0.1 + 1e-8),
    ];
    assert!(
        (p[0] - e1[0]).abs() < 1e-12 && (p[1] - e1[1]).abs() < 1e-12,
        "{p:?}"
    );
    // Step 2 with g = [0.2, 0.3]: worked out by hand.
    opt.step(&mut p, &[0.2, 0.3], 0.1);
    let m = [0.9 * 0.05 + 0.1 * 0.2, 0.9 * -0.01 + 0.1 * 0.3]; // [0.065, 0.021]
    let v: [f64; 2] = [
        0.999 * 0.00025 + 0.001 * 0.04,
        0.999 * 0.00001 + 0.001 * 0.09,
    ];
    let (bc1, bc2) = (1.0 - 0.9f64.powi(2), 1.0 - 0.999f64.powi(2));
    for i in 0..2 {
        let want = e1[i] - 0.1 / bc1 * m[i] / (v[i].sqrt() / bc2.sqrt() + 1e-8);
        assert!(
            (p[i] - want).abs() < 1e-12,
            "step 2 param {i}: {} vs {want}",
            p[i]
        );
    }
    assert!((opt.m[0] - 0.065).abs() < 1e-15 && (opt.m[1] - 0.021).abs() < 1e-15);
    // f32 gives the same to float precision.
    let mut o32 = Adam::<f32>::new(2, AdamConfig::default());
    let mut p32 = vec![1.0f32, -2.0];
    o32.step(&mut p32, &[0.5, -0.1], 0.1);
    o32.step(&mut p32, &[0.2, 0.3], 0.1);
    assert!((p32[0] as f64 - p[0]).abs() < 1e-6 && (p32[1] as f64 - p[1]).abs() < 1e-6);
}

#[test]
fn grad_norm_clipping() {
    let mut g = vec![3.0f32, 4.0];
    let n = clip_grad_norm(&mut g, 1.0);
    assert!((n - 5.0).abs() < 1e-9);
    let c = 1.0 / (5.0 + 1e-6);
    assert!((g[0] as f64 - 3.0 * c).abs() < 1e-6 && (g[1] as f64 - 4.0 * c).abs() < 1e-6);
    let mut small = vec![0.3f32, 0.4];
    clip_grad_norm(&mut small, 1.0);
    assert_eq!(small, vec![0.3, 0.4]);
}

#[test]
fn normaliser_merges_batches_like_one_pass() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let d = 3;
    let data: Vec<f32> = (0..300 * d)
        .map(|i| rng.random_range(-1.0..1.0) * (1 + i % d) as f32 + 2.0)
        .collect();
    let mut norm = RunningNorm::new(d, 5.0, 1e-2);
    for chunk in [&data[..7 * d], &data[7 * d..100 * d], &data[100 * d..]] {
        norm.update(chunk);
    }
    for j in 0..d {
        let col: Vec<f64> = data.iter().skip(j).step_by(d).map(|&v| v as f64).collect();
        let mean = col.iter().sum::<f64>() / col.len() as f64;
        let var = col.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / col.len() as f64;
        assert!((norm.mean()[j] - mean).abs() < 1e-9 && (norm.var()[j] - var).abs() < 1e-9);
    }
    assert_eq!(norm.count(), 300.0);
    let mut out = vec![0.0; d];
    norm.normalize(&[1000.0, 2.0, -1000.0], &mut out);
    assert_eq!((out[0], out[2]), (5.0, -5.0), "clipped");
    let want = ((2.0 - norm.mean()[1]) / (norm.var()[1].sqrt() + 1e-2)) as f32;
    assert!((out[1] - want).abs() < 1e-5);
}

fn small_policy() -> (ActorCritic<f32>, RunningNorm) {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let cfg = ActorCriticConfig {
        obs_dim: 5,
        action_dim: 3,
        actor_hidden: vec![16, 8],
        critic_hidden: vec![12],
        init_std: 0.5,
    };
    let ac = ActorCritic::<f32>::new(cfg, &mut rng);
    let mut norm = RunningNorm::new(5, 5.0, 1e-2);
    let x: Vec<f32> = (0..50).map(|_| rng.random_range(-3.0..3.0)).collect();
    norm.update(&x);
    (ac, norm)
}

#[test]
fn save_load_gives_identical_actions() {
    let dir = std::env::temp_dir().join(format!("policy_io_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("p.safetensors");
    let (ac, norm) = small_policy();
    save_policy(&path, &ac, &norm).unwrap();
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(
        leftovers.len(),
        1,
        "atomic write leaves no temp file: {leftovers:?}"
    );
    let (ac2, norm2) = load_policy(&path).unwrap();
    assert_eq!(ac.params, ac2.params);
    assert_eq!(norm, norm2);
    let obs: Vec<f32> = (0..5 * 7).map(|i| (i as f32 * 0.37).sin() * 4.0).collect();
    let mut p1 = InferencePolicy::new(ac, norm, 7);
    let mut p2 = InferencePolicy::load(&path, 7).unwrap();
    assert_eq!(p1.act(&obs).to_vec(), p2.act(&obs).to_vec());
    // Single-observation path equals the batched one.
    let batched = p1.act(&obs).to_vec();
    for r in 0..7 {
        let one = p2.act(&obs[r * 5..r * 5 + 5]).to_vec();
        for (a, b) in one.iter().zip(&batched[r * 3..r * 3 + 3]) {
            assert!((a - b).abs() < 1e-5);
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn corrupt_missing_and_mismatched_files_give_clear_errors() {
    let dir = std::env::temp_dir().join(format!("policy_bad_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (ac, norm) = small_policy();
    let good = policy::io::policy_to_safetensors(&ac, &norm).to_bytes();

    let missing = load_policy(&dir.join("nope.safetensors")).unwrap_err();
    assert!(
        matches!(missing, FileError::Io { .. }) && missing.to_string().contains("nope.safetensors")
    );

    let trunc = dir.join("trunc.safetensors");
    std::fs::write(&trunc, &good[..good.len() - 10]).unwrap();
    let e = load_policy(&trunc).unwrap_err();
    assert!(matches!(e, FileError::Corrupt(_)), "{e}");

    let garbage = dir.join("garbage.safetensors");
    std::fs::write(&garbage, b"definitely not a safetensors file").unwrap();
    assert!(matches!(
        load_policy(&garbage).unwrap_err(),
        FileError::Corrupt(_)
    ));

    // Valid file, other network shape.
    let st = SafeTensors::from_bytes(&good).unwrap();
    let other = ActorCriticConfig {
        obs_dim: 5,
        action_dim: 3,
        actor_hidden: vec![32],
        critic_hidden: vec![12],
        init_std: 0.5,
    };
    let e = policy_from_safetensors(&st, Some(&other)).unwrap_err();
    assert!(
        matches!(e, FileError::Mismatch(_)) && e.to_string().contains("differs"),
        "{e}"
    );

    // A tensor with the wrong shape.
    let mut st2 = st.clone();
    st2.insert("log_std", policy::Tensor::from_f32(&[4], &[0.0; 4]));
    let e = policy_from_safetensors(&st2, None).unwrap_err();
    assert!(
        e.to_string().contains("log_std") && e.to_string().contains("shape"),
        "{e}"
    );

    // Future format version.
    let mut st3 = st.clone();
    st3.metadata.insert("format_version".into(), "99".into());
    assert!(policy_from_safetensors(&st3, None)
        .unwrap_err()
        .to_string()
        .contains("format_version 99"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn inputs_inserted_with_zero_weights_leave_the_outputs_as_they_were() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let ac = small_policy().0.cast::<f64>();
    let (at, n) = (2, 3);
    let wide = ac.with_inputs_inserted(at, n);
    assert_eq!(wide.config().obs_dim, 8);
    assert_eq!(wide.log_std(), ac.log_std());
    // Adam's moments map like the parameters: the same function of the layout.
    assert_eq!(ac.widen_flat(&ac.params, at, n), wide.params);
    let rows = 4;
    let narrow: Vec<f64> = (0..rows * 5).map(|_| rng.random_range(-2.0..2.0)).collect();
    let mut widened = Vec::new();
    for row in narrow.chunks(5) {
        widened.extend_from_slice(&row[..at]);
        // Any values at all in the new inputs.
        widened.extend((0..n).map(|_| rng.random_range(-50.0..50.0)));
        widened.extend_from_slice(&row[at..]);
    }
    let (mut ws, mut wide_ws) = (ac.workspace(rows), wide.workspace(rows));
    let mu = ac.actor_forward(&narrow, rows, &mut ws).to_vec();
    let wide_mu = wide.actor_forward(&widened, rows, &mut wide_ws).to_vec();
    let v = ac.critic_forward(&narrow, rows, &mut ws).to_vec();
    let wide_v = wide.critic_forward(&widened, rows, &mut wide_ws).to_vec();
    for (a, b) in mu.iter().zip(&wide_mu).chain(v.iter().zip(&wide_v)) {
        assert!((a - b).abs() < 1e-12, "{a} against {b}");
    }
    // The new weights are zero and every old weight kept its input: the first layer's
    // row r, column c maps to column c, or c + n from `at` on.
    let (w, _) = wide.actor().layer_offsets(0);
    for r in 0..16 {
        for c in 0..8 {
            let got = wide.actor_params()[w + r * 8 + c];
            let want = match c {
                _ if c < at => ac.actor_params()[r * 5 + c],
                _ if c < at + n => 0.0,
                _ => ac.actor_params()[r * 5 + c - n],
            };
            assert_eq!(got, want, "row {r}, column {c}");
        }
    }
    // The normaliser: the new dimensions' statistics where the inputs went in.
    let norm = RunningNorm::from_parts(vec![1.0; 5], vec![4.0; 5], 1e6, 5.0, 1e-2);
    let wide_norm = norm.with_dims_inserted(at, &[7.0, 8.0, 9.0], &[0.25, 0.5, 1.0]);
    assert_eq!(wide_norm.mean(), &[1.0, 1.0, 7.0, 8.0, 9.0, 1.0, 1.0, 1.0]);
    assert_eq!(wide_norm.var(), &[4.0, 4.0, 0.25, 0.5, 1.0, 4.0, 4.0, 4.0]);
    assert_eq!(wide_norm.count(), 1e6);
}
