//! Running observation normaliser: `clip((x − μ) / (σ + ε), ±clip)` with μ, σ² tracked over all
//! observations seen, merged batch by batch (Chan et al.'s parallel form of Welford's update,
//! in `f64`, so millions of samples do not lose precision).

/// Running mean/variance per observation dimension, and the resulting normalisation.
#[derive(Clone, Debug)]
pub struct RunningNorm {
    dim: usize,
    mean: Vec<f64>,
    var: Vec<f64>,
    count: f64,
    clip: f32,
    eps: f32,
    mean32: Vec<f32>,
    inv_std32: Vec<f32>,
    bmean: Vec<f64>,
    bm2: Vec<f64>,
}

/// Equal statistics and settings (scratch buffers are ignored).
impl PartialEq for RunningNorm {
    fn eq(&self, o: &Self) -> bool {
        self.dim == o.dim
            && self.mean == o.mean
            && self.var == o.var
            && self.count == o.count
            && self.clip == o.clip
            && self.eps == o.eps
    }
}

impl RunningNorm {
    /// Fresh statistics (μ = 0, σ² = 1, count 0). `clip` bounds the output (5.0 by default in
    /// the trainer); `eps` is added to σ (rsl_rl's `EmpiricalNormalization` uses 1e-2).
    pub fn new(dim: usize, clip: f32, eps: f32) -> Self {
        RunningNorm {
            dim,
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
            count: 0.0,
            clip,
            eps,
            mean32: vec![0.0; dim],
            inv_std32: vec![1.0 / (1.0 + eps); dim],
            bmean: vec![0.0; dim],
            bm2: vec![0.0; dim],
        }
    }
    /// Rebuilds from stored statistics (a policy file).
    pub fn from_parts(mean: Vec<f64>, var: Vec<f64>, count: f64, clip: f32, eps: f32) -> Self {
        assert_eq!(mean.len(), var.len());
        let mut n = Self::new(mean.len(), clip, eps);
        n.mean = mean;
        n.var = var;
        n.count = count;
        n.refresh();
        n
    }
    /// Observation width.
    pub fn dim(&self) -> usize {
        self.dim
    }
    /// Running mean per dimension.
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }
    /// Running (population) variance per dimension.
    pub fn var(&self) -> &[f64] {
        &self.var
    }
    /// Number of observations merged so far.
    pub fn count(&self) -> f64 {
        self.count
    }
    /// Output clip bound.
    pub fn clip(&self) -> f32 {
        self.clip
    }
    /// ε added to σ.
    pub fn eps(&self) -> f32 {
        self.eps
    }

    fn refresh(&mut self) {
        for d in 0..self.dim {
            self.mean32[d] = self.mean[d] as f32;
            self.inv_std32[d] = 1.0 / (self.var[d].sqrt() as f32 + self.eps);
        }
    }

    /// Merges a batch of `x.len() / dim` observations into the statistics.
    pub fn update(&mut self, x: &[f32]) {
        let rows = x.len() / self.dim;
        if rows == 0 {
            return;
        }
        let nb = rows as f64;
        self.bmean.iter_mut().for_each(|v| *v = 0.0);
        self.bm2.iter_mut().for_each(|v| *v = 0.0);
        for row in x.chunks_exact(self.dim) {
            self.bmean
                .iter_mut()
                .zip(row)
                .for_each(|(m, &v)| *m += v as f64);
        }
        self.bmean.iter_mut().for_each(|m| *m /= nb);
        for row in x.chunks_exact(self.dim) {
            self.bm2
                .iter_mut()
                .zip(row)
                .zip(&self.bmean)
                .for_each(|((s, &v), &m)| {
                    let d = v as f64 - m;
                    *s += d * d;
                });
        }
        let n = self.count;
        let tot = n + nb;
        for d in 0..self.dim {
            let delta = self.bmean[d] - self.mean[d];
            let m2 = self.var[d] * n + self.bm2[d] + delta * delta * n * nb / tot;
            self.mean[d] += delta * nb / tot;
            self.var[d] = m2 / tot;
        }
        self.count = tot;
        self.refresh();
    }

    /// The same statistics with dimensions of mean `mean` and variance `var` inserted at
    /// index `at` (see [`crate::ActorCritic::with_inputs_inserted`]). The count stays: the
    /// new dimensions' statistics should come from observations of the policy being widened.
    ///
    /// # Panics
    /// If `mean` and `var` differ in length or `at` is beyond the width.
    pub fn with_dims_inserted(&self, at: usize, mean: &[f64], var: &[f64]) -> Self {
        assert_eq!(mean.len(), var.len(), "mean and var must be as long");
        assert!(
            at <= self.dim,
            "index {at} is beyond the width {}",
            self.dim
        );
        let splice = |old: &[f64], new: &[f64]| [&old[..at], new, &old[at..]].concat();
        Self::from_parts(
            splice(&self.mean, mean),
            splice(&self.var, var),
            self.count,
            self.clip,
            self.eps,
        )
    }

    /// Writes `clip((x − μ)/(σ + ε))` for every row of `x` into `out`.
    pub fn normalize(&self, x: &[f32], out: &mut [f32]) {
        let c = self.clip;
        for (o, i) in out.chunks_exact_mut(self.dim).zip(x.chunks_exact(self.dim)) {
            for d in 0..self.dim {
                o[d] = ((i[d] - self.mean32[d]) * self.inv_std32[d]).clamp(-c, c);
            }
        }
    }
}
