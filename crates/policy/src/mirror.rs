//! A policy averaged with its mirror image: π_s(o) = ½ (π(o) + M_a π(M_o o)).
//!
//! Why: a robot and task that are left–right symmetric have a symmetric optimal policy, but a
//! learned one need not be, and on the lunar task the asymmetry showed as falls to one side
//! (TRAINING_LOG §29). Averaging a policy with its mirror image gives a policy that is
//! symmetric by construction, π_s(M_o o) = M_a π_s(o) whenever M_o and M_a are their own
//! inverses, at the cost of a second pass of the same network. The maps are plain signed
//! permutations: this crate knows which entries they move, not why.

use crate::io::{FileError, SafeTensors, Tensor, POLICY_FORMAT_VERSION};

/// A signed permutation of a vector's entries: `out[i] = sign[i] · in[source[i]]`.
#[derive(Clone, Debug, PartialEq)]
pub struct SignedPermutation {
    /// Which input entry each output entry takes.
    pub source: Vec<usize>,
    /// Its sign, ±1.
    pub sign: Vec<f32>,
}

impl SignedPermutation {
    /// Checks that it maps `len` entries onto `len` entries, each input used once, with
    /// signs ±1.
    pub fn validate(&self, len: usize, what: &str) -> Result<(), String> {
        let mut seen = vec![false; len];
        let ok = self.source.len() == len
            && self.sign.len() == len
            && self.sign.iter().all(|s| *s == 1.0 || *s == -1.0)
            && self
                .source
                .iter()
                .all(|&i| i < len && !std::mem::replace(&mut seen[i], true));
        if ok {
            Ok(())
        } else {
            Err(format!(
                "the {what} mirror is not a signed permutation of {len} entries"
            ))
        }
    }

    /// Whether applying it twice gives back the input, as a reflection must.
    pub fn is_involution(&self) -> bool {
        self.source
            .iter()
            .enumerate()
            .all(|(i, &s)| self.source.get(s) == Some(&i) && self.sign.get(s) == self.sign.get(i))
    }

    /// Writes the permuted `input` into `out` (both as long as the permutation).
    pub fn apply<T: crate::Real>(&self, input: &[T], out: &mut [T]) {
        for ((o, &s), &sign) in out.iter_mut().zip(&self.source).zip(&self.sign) {
            *o = T::from_f64(sign as f64) * input[s];
        }
    }

    /// Writes `scale · Mᵀ input` into `out`: the map's transpose, which takes a gradient
    /// with respect to the permuted vector back to the input's entries.
    pub fn apply_transposed<T: crate::Real>(&self, input: &[T], scale: T, out: &mut [T]) {
        for ((x, &s), &sign) in input.iter().zip(&self.source).zip(&self.sign) {
            out[s] = scale * T::from_f64(sign as f64) * *x;
        }
    }
}

/// Averages the action means `mu` (`rows × A`) with the reflections of `reflected`, the
/// means of the mirrored observations: `mu ← ½ (mu + M_a reflected)`, row by row.
pub fn average_with_mirror<T: crate::Real>(
    mu: &mut [T],
    reflected: &[T],
    action_mirror: &SignedPermutation,
) {
    let a = action_mirror.source.len();
    let half = T::from_f64(0.5);
    for (m, r) in mu.chunks_mut(a).zip(reflected.chunks(a)) {
        for ((x, &s), &sign) in m
            .iter_mut()
            .zip(&action_mirror.source)
            .zip(&action_mirror.sign)
        {
            *x = half * (*x + T::from_f64(sign as f64) * r[s]);
        }
    }
}

/// The reflections a mirror-averaged policy applies: to one raw observation row (before
/// normalisation) and to one action row.
#[derive(Clone, Debug, PartialEq)]
pub struct PolicyMirror {
    /// M_o, of one observation row.
    pub observation: SignedPermutation,
    /// M_a, of one action row.
    pub action: SignedPermutation,
}

/// Tensor names of the mirror in a policy file (F32, integer-valued sources and ±1 signs).
const MIRROR_TENSORS: [&str; 4] = [
    "mirror.observation.source",
    "mirror.observation.sign",
    "mirror.action.source",
    "mirror.action.sign",
];

impl PolicyMirror {
    /// Checks both maps against the network's widths, and that each is its own inverse.
    pub fn validate(&self, obs_dim: usize, action_dim: usize) -> Result<(), String> {
        for (map, len, what) in [
            (&self.observation, obs_dim, "observation"),
            (&self.action, action_dim, "action"),
        ] {
            map.validate(len, what)?;
            if !map.is_involution() {
                return Err(format!("the {what} mirror is not its own inverse"));
            }
        }
        Ok(())
    }

    /// Adds the mirror's tensors to a policy file, and marks it as format version 2
    /// ([`POLICY_FORMAT_VERSION`]) so that a build that cannot run the mirror refuses the
    /// file instead of running the policy without it.
    pub fn insert_into(&self, st: &mut SafeTensors) {
        st.metadata
            .insert("format_version".into(), POLICY_FORMAT_VERSION.to_string());
        for (map, [source, sign]) in [
            (&self.observation, [MIRROR_TENSORS[0], MIRROR_TENSORS[1]]),
            (&self.action, [MIRROR_TENSORS[2], MIRROR_TENSORS[3]]),
        ] {
            let index: Vec<f32> = map.source.iter().map(|&i| i as f32).collect();
            st.insert(source, Tensor::from_f32(&[index.len()], &index));
            st.insert(sign, Tensor::from_f32(&[map.sign.len()], &map.sign));
        }
    }

    /// The mirror stored in a policy file, if it holds one (all four tensors or none),
    /// validated against the network's widths.
    pub fn from_safetensors(
        st: &SafeTensors,
        obs_dim: usize,
        action_dim: usize,
    ) -> Result<Option<Self>, FileError> {
        let present = MIRROR_TENSORS
            .iter()
            .filter(|n| st.tensors.contains_key(**n))
            .count();
        if present == 0 {
            return Ok(None);
        }
        if present < MIRROR_TENSORS.len() {
            return Err(FileError::Corrupt(format!(
                "the file holds {present} of the mirror's {} tensors",
                MIRROR_TENSORS.len()
            )));
        }
        let map = |source: &str, sign: &str, len: usize| -> Result<_, FileError> {
            let index = st.get_f32(source, Some(&[len]))?;
            if index.iter().any(|i| *i < 0.0 || i.fract() != 0.0) {
                return Err(FileError::Corrupt(format!(
                    "`{source}` holds an entry that is not an index"
                )));
            }
            Ok(SignedPermutation {
                source: index.iter().map(|&i| i as usize).collect(),
                sign: st.get_f32(sign, Some(&[len]))?,
            })
        };
        let mirror = PolicyMirror {
            observation: map(MIRROR_TENSORS[0], MIRROR_TENSORS[1], obs_dim)?,
            action: map(MIRROR_TENSORS[2], MIRROR_TENSORS[3], action_dim)?,
        };
        mirror
            .validate(obs_dim, action_dim)
            .map_err(FileError::Corrupt)?;
        Ok(Some(mirror))
    }
}
