//! The mirror-averaged policy ½ (μ(o) + M_a μ(M_o o)): against two passes of the plain policy
//! worked by hand, its symmetry, its file round trip and its refusals.

use policy::io::{policy_to_safetensors, FileError, SafeTensors};
use policy::{ActorCritic, ActorCriticConfig, InferencePolicy, PolicyMirror, RunningNorm};
use policy::{SignedPermutation, Tensor};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const OBS: usize = 6;
const ACT: usize = 4;

/// A small policy whose normaliser has a mean and spread far from 0 and 1, and clips.
fn small_policy() -> (ActorCritic<f32>, RunningNorm) {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let cfg = ActorCriticConfig {
        obs_dim: OBS,
        action_dim: ACT,
        actor_hidden: vec![16, 8],
        critic_hidden: vec![8],
        init_std: 0.5,
    };
    let ac = ActorCritic::<f32>::new(cfg, &mut rng);
    let mut norm = RunningNorm::new(OBS, 2.0, 1e-2);
    let x: Vec<f32> = (0..OBS * 40)
        .map(|i| rng.random_range(-1.0..3.0) * (1 + i % 3) as f32)
        .collect();
    norm.update(&x);
    (ac, norm)
}

/// Observation entries 0 <-> 1 swap, 2 and 5 negate, 3 <-> 4 swap and negate; actions 0 <-> 2
/// swap, 3 negates.
fn maps() -> PolicyMirror {
    PolicyMirror {
        observation: SignedPermutation {
            source: vec![1, 0, 2, 4, 3, 5],
            sign: vec![1.0, 1.0, -1.0, -1.0, -1.0, -1.0],
        },
        action: SignedPermutation {
            source: vec![2, 1, 0, 3],
            sign: vec![1.0, 1.0, 1.0, -1.0],
        },
    }
}

fn observations(rows: usize) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    (0..rows * OBS)
        .map(|_| rng.random_range(-6.0..8.0))
        .collect()
}

fn mirrored(map: &SignedPermutation, x: &[f32], width: usize) -> Vec<f32> {
    let mut out = vec![0.0; x.len()];
    for (o, r) in out.chunks_mut(width).zip(x.chunks(width)) {
        map.apply(r, o);
    }
    out
}

fn close(a: &[f32], b: &[f32], what: &str) {
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() < 1e-5, "{what}: {a:?} against {b:?}");
    }
}

#[test]
fn it_averages_the_policy_with_its_mirror_image() {
    let (ac, norm) = small_policy();
    let rows = 5;
    let obs = observations(rows);
    let mut plain = InferencePolicy::new(ac.clone(), norm.clone(), rows);
    let direct = plain.act(&obs).to_vec();
    let reflected = plain
        .act(&mirrored(&maps().observation, &obs, OBS))
        .to_vec();
    let image = mirrored(&maps().action, &reflected, ACT);
    let by_hand: Vec<f32> = direct
        .iter()
        .zip(&image)
        .map(|(a, b)| 0.5 * (a + b))
        .collect();
    // The two passes differ, so the average is not the plain policy.
    assert!(direct
        .iter()
        .zip(&by_hand)
        .any(|(a, b)| (a - b).abs() > 1e-2));

    let mut averaged = InferencePolicy::new(ac, norm, rows)
        .with_mirror(maps())
        .unwrap();
    let got = averaged.act(&obs).to_vec();
    close(&got, &by_hand, "the averaged policy");
    // One row at a time gives the same.
    for r in 0..rows {
        let one = averaged.act(&obs[r * OBS..(r + 1) * OBS]).to_vec();
        close(&one, &by_hand[r * ACT..(r + 1) * ACT], "row by row");
    }
    // Symmetric by construction: π_s(M_o o) = M_a π_s(o).
    let of_reflection = averaged
        .act(&mirrored(&maps().observation, &obs, OBS))
        .to_vec();
    close(
        &of_reflection,
        &mirrored(&maps().action, &got, ACT),
        "the reflection's actions",
    );
}

#[test]
fn the_mirror_survives_the_policy_file() {
    let (ac, norm) = small_policy();
    let obs = observations(3);
    let mut st = policy_to_safetensors(&ac, &norm);
    assert_eq!(st.metadata["format_version"], "1");
    maps().insert_into(&mut st);
    assert_eq!(st.metadata["format_version"], "2");
    let dir = std::env::temp_dir().join(format!("policy_mirror_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("p.safetensors");
    st.write_atomic(&path).unwrap();
    let mut loaded = InferencePolicy::load(&path, 3).unwrap();
    assert_eq!(loaded.mirror(), Some(&maps()));
    let mut direct = InferencePolicy::new(ac, norm, 3)
        .with_mirror(maps())
        .unwrap();
    assert_eq!(loaded.act(&obs).to_vec(), direct.act(&obs).to_vec());
    // A file without the mirror loads without one.
    let plain = dir.join("plain.safetensors");
    policy_to_safetensors(&small_policy().0, &small_policy().1)
        .write_atomic(&plain)
        .unwrap();
    assert_eq!(InferencePolicy::load(&plain, 3).unwrap().mirror(), None);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_mirrors_are_refused() {
    let (ac, norm) = small_policy();
    let plain = || InferencePolicy::new(ac.clone(), norm.clone(), 2);
    let mut cycle = maps();
    cycle.action.source = vec![1, 2, 0, 3]; // a 3-cycle: a permutation, not a reflection
    let e = plain().with_mirror(cycle).unwrap_err();
    assert!(e.contains("action mirror is not its own inverse"), "{e}");
    let mut short = maps();
    short.observation.source.pop();
    short.observation.sign.pop();
    let e = plain().with_mirror(short).unwrap_err();
    assert!(e.contains("not a signed permutation of 6"), "{e}");
    let mut signs = maps();
    signs.action.sign[1] = 0.5;
    assert!(plain().with_mirror(signs).is_err());

    let mut st = policy_to_safetensors(&ac, &norm);
    maps().insert_into(&mut st);
    let refused = |st: &SafeTensors| InferencePolicy::from_safetensors(st, 2).unwrap_err();
    let mut partial = st.clone();
    partial.tensors.remove("mirror.action.sign");
    let e = refused(&partial);
    assert!(
        matches!(e, FileError::Corrupt(_)) && e.to_string().contains("3 of the mirror's 4"),
        "{e}"
    );
    let mut fraction = st.clone();
    fraction.insert(
        "mirror.action.source",
        Tensor::from_f32(&[ACT], &[2.0, 1.5, 0.0, 3.0]),
    );
    assert!(refused(&fraction).to_string().contains("not an index"));
    let mut wide = st.clone();
    wide.insert("mirror.action.sign", Tensor::from_f32(&[5], &[1.0; 5]));
    assert!(refused(&wide).to_string().contains("shape"));
    let mut future = st.clone();
    future.metadata.insert("format_version".into(), "3".into());
    assert!(refused(&future).to_string().contains("format_version 3"));
}

#[test]
fn the_transpose_undoes_the_map() {
    // A signed permutation is orthogonal: Mᵀ M x = x, also for a 3-cycle, which is not its own
    // transpose; and ⟨M x, y⟩ = ⟨x, Mᵀ y⟩ by hand for x = (1, 2, 3), y = (4, 5, 6).
    let cycle = SignedPermutation {
        source: vec![1, 2, 0],
        sign: vec![1.0, -1.0, 1.0],
    };
    let x = [1.0f64, 2.0, 3.0];
    let mut mx = [0.0; 3];
    cycle.apply(&x, &mut mx);
    assert_eq!(mx, [2.0, -3.0, 1.0]);
    let mut back = [0.0; 3];
    cycle.apply_transposed(&mx, 1.0, &mut back);
    assert_eq!(back, x);
    let y = [4.0, 5.0, 6.0];
    let mut mty = [0.0; 3];
    cycle.apply_transposed(&y, 2.0, &mut mty);
    // Mᵀ y = (6, 4, −5); scaled by 2.
    assert_eq!(mty, [12.0, 8.0, -10.0]);
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();
    assert_eq!(2.0 * dot(&mx, &y), dot(&x, &mty));
}
