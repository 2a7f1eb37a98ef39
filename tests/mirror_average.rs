//! `mirror-average` on the committed policy: the file it writes runs as the policy averaged
//! with its mirror image under the task's mirror, ½ (π(o) + M_a π(M_o o)), worked here from
//! two passes of the plain policy; it is symmetric on the states the robot visits; and files
//! whose mirror is not their task's, or that are averaged already, are refused.

use std::path::{Path, PathBuf};

use lunar_cat::policy_file::{load_lunar_policy, mirror_averaged, task_mirror};
use lunar_sim::env::EnvPool;
use lunar_sim::task::ACTION_DIM;
use policy::io::SafeTensors;
use policy::SignedPermutation;

const COMMITTED: &str = "models/lunar-cpu/policy.safetensors";
const ROWS: usize = 8;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("mirror_average_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn mirrored(map: &SignedPermutation, x: &[f32]) -> Vec<f32> {
    let width = map.source.len();
    let mut out = vec![0.0; x.len()];
    for (o, r) in out.chunks_mut(width).zip(x.chunks(width)) {
        map.apply(r, o);
    }
    out
}

fn assert_close(a: &[f32], b: &[f32], what: &str) {
    let worst = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-4, "{what}: off by {worst}");
}

#[test]
fn the_averaged_file_runs_the_policy_with_its_mirror_image() {
    let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join(COMMITTED);
    let out = scratch("sym.safetensors");
    mirror_averaged(&committed, &out).unwrap();
    let (mut plain, task) = load_lunar_policy(&committed, ROWS).unwrap();
    let (mut averaged, task_again) = load_lunar_policy(&out, ROWS).unwrap();
    assert_eq!(task, task_again, "the task config travels with the policy");
    let mirror = task_mirror(&task);
    assert_eq!(averaged.mirror(), Some(&mirror));
    assert!(plain.mirror().is_none());

    // States the robot visits: some steps of the plain policy from a reset.
    let mut pool = EnvPool::new(task.clone(), ROWS, 3).unwrap();
    pool.reset();
    for _ in 0..20 {
        let actions = plain.act(pool.observations()).to_vec();
        pool.step(&actions).unwrap();
    }
    let obs = pool.observations().to_vec();
    let direct = plain.act(&obs).to_vec();
    let image = mirrored(
        &mirror.action,
        plain.act(&mirrored(&mirror.observation, &obs)),
    );
    let by_hand: Vec<f32> = direct
        .iter()
        .zip(&image)
        .map(|(a, b)| 0.5 * (a + b))
        .collect();
    let got = averaged.act(&obs).to_vec();
    assert_eq!(got.len(), ROWS * ACTION_DIM);
    assert_close(
        &got,
        &by_hand,
        "the averaged policy against two passes by hand",
    );
    // The committed policy is not symmetric, so the average is not the policy itself.
    let apart = direct
        .iter()
        .zip(&got)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max);
    assert!(apart > 1e-2, "the average is the policy itself ({apart})");
    // Symmetric by construction: acting on the reflected states gives the reflected actions.
    let of_reflection = averaged.act(&mirrored(&mirror.observation, &obs)).to_vec();
    assert_close(
        &of_reflection,
        &mirrored(&mirror.action, &got),
        "the reflection's actions",
    );

    // Averaging twice is refused: it would change nothing, so it is a mistake.
    let e = mirror_averaged(&out, &scratch("twice.safetensors")).unwrap_err();
    assert!(e.contains("already averaged"), "{e}");

    // A mirror that is a reflection but not the task's is refused at load.
    let mut st = SafeTensors::read(&out).unwrap();
    let mut wrong = mirror.clone();
    let last = ACTION_DIM - 1;
    wrong.action.sign[last] = -wrong.action.sign[last];
    wrong.insert_into(&mut st);
    let tampered = scratch("tampered.safetensors");
    st.write_atomic(&tampered).unwrap();
    let e = load_lunar_policy(&tampered, 1).unwrap_err();
    assert!(e.contains("not its task's left-right mirror"), "{e}");
    std::fs::remove_dir_all(out.parent().unwrap()).unwrap();
}
