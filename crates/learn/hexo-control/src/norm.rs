//! Running observation normalisation (rsl_rl's `EmpiricalNormalization`): `x̂ = (x − μ) / (σ + ε)`
//! with `μ`, `σ²` the running mean and population variance of every observation seen in
//! training.
//!
//! The statistics are kept mirror-symmetric (each batch is added together with its mirror
//! image), so that normalising commutes with the mirror map the PPO update applies to stored,
//! normalised observations. They are saved in the checkpoint as `{prefix}.mean` and
//! `{prefix}.std` (the divisor `σ + ε`) and, for deployment, folded into the actor's first layer
//! ([`crate::runtime::Mlp::fold_input_normalisation`]), so the runtime and the ONNX export run
//! the raw observation.

use crate::checkpoint::NamedTensor;
use crate::mirror::MirrorMap;

/// ε added to σ (rsl_rl's default).
pub const EPS: f64 = 1e-2;

/// Running mean and variance of an observation vector.
#[derive(Clone, Debug, PartialEq)]
pub struct RunningNorm {
    /// Samples seen.
    pub count: f64,
    /// Mean; shape (dim).
    pub mean: Vec<f64>,
    /// Population variance; shape (dim).
    pub var: Vec<f64>,
}

impl RunningNorm {
    /// Identity statistics (mean 0, variance 1) for `dim` values.
    #[must_use]
    pub fn new(dim: usize) -> Self {
        Self {
            count: 0.0,
            mean: vec![0.0; dim],
            var: vec![1.0; dim],
        }
    }

    /// Width.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Adds a row-major batch `[n, dim]` and, with `mirror`, its mirror image (Chan's parallel
    /// update of mean and variance).
    #[allow(clippy::cast_precision_loss)]
    pub fn update(&mut self, batch: &[f32], mirror: Option<&MirrorMap>) {
        let d = self.dim();
        if d == 0 || batch.len() < d {
            return;
        }
        let rows = batch.len() / d;
        let mut sum = vec![0.0f64; d];
        let mut sq = vec![0.0f64; d];
        let mut add = |row: &[f32]| {
            for j in 0..d {
                let v = f64::from(row[j]);
                sum[j] += v;
                sq[j] += v * v;
            }
        };
        let mut mirrored = vec![0.0f32; d];
        let mut n = 0.0;
        for row in batch.chunks_exact(d) {
            add(row);
            n += 1.0;
            if let Some(m) = mirror {
                m.apply_into(row, &mut mirrored);
                add(&mirrored);
                n += 1.0;
            }
        }
        debug_assert!(rows > 0);
        let total = self.count + n;
        for j in 0..d {
            let bm = sum[j] / n;
            let bv = (sq[j] / n - bm * bm).max(0.0);
            let delta = bm - self.mean[j];
            let m2 = self.var[j] * self.count + bv * n + delta * delta * self.count * n / total;
            self.mean[j] += delta * n / total;
            self.var[j] = m2 / total;
        }
        self.count = total;
    }

    /// The divisor `σ + ε` per value.
    #[must_use]
    pub fn std(&self) -> Vec<f64> {
        self.var.iter().map(|v| v.sqrt() + EPS).collect()
    }

    /// Normalises a row-major batch in place.
    #[allow(clippy::cast_possible_truncation)]
    pub fn normalise(&self, batch: &mut [f32]) {
        let d = self.dim();
        let std = self.std();
        for row in batch.chunks_exact_mut(d) {
            for j in 0..d {
                row[j] = ((f64::from(row[j]) - self.mean[j]) / std[j]) as f32;
            }
        }
    }

    /// Checkpoint tensors `{prefix}.mean`, `{prefix}.std`, `{prefix}.var`, `{prefix}.count`.
    #[must_use]
    #[allow(clippy::cast_possible_truncation)]
    pub fn to_tensors(&self, prefix: &str) -> Vec<NamedTensor> {
        let t = |name: &str, data: Vec<f32>| NamedTensor {
            name: format!("{prefix}.{name}"),
            shape: vec![data.len()],
            data,
        };
        vec![
            t("mean", self.mean.iter().map(|v| *v as f32).collect()),
            t("std", self.std().iter().map(|v| *v as f32).collect()),
            t("var", self.var.iter().map(|v| *v as f32).collect()),
            t("count", vec![self.count as f32]),
        ]
    }

    /// Reads the tensors of [`RunningNorm::to_tensors`]; `None` when absent or mis-shaped.
    #[must_use]
    pub fn from_tensors(tensors: &[NamedTensor], prefix: &str) -> Option<Self> {
        let get = |n: &str| tensors.iter().find(|t| t.name == format!("{prefix}.{n}"));
        let mean = get("mean")?;
        let var = get("var")?;
        let count = get("count")?;
        (mean.data.len() == var.data.len() && !count.data.is_empty()).then(|| Self {
            count: f64::from(count.data[0]),
            mean: mean.data.iter().map(|v| f64::from(*v)).collect(),
            var: var.data.iter().map(|v| f64::from(*v)).collect(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn running_statistics_equal_the_batch_statistics() {
        let mut n = RunningNorm::new(2);
        let data: Vec<f32> = (0..200)
            .flat_map(|i| [i as f32 * 0.1, (i % 7) as f32 - 2.0])
            .collect();
        n.update(&data[..100], None);
        n.update(&data[100..], None);
        let col = |j: usize| data.iter().skip(j).step_by(2).map(|v| f64::from(*v));
        for j in 0..2 {
            let m = col(j).sum::<f64>() / 200.0;
            let v = col(j).map(|x| (x - m).powi(2)).sum::<f64>() / 200.0;
            assert!(
                (n.mean[j] - m).abs() < 1e-6 && (n.var[j] - v).abs() < 1e-4,
                "{j}"
            );
        }
        let mut x = data[..2].to_vec();
        n.normalise(&mut x);
        assert!((f64::from(x[0]) - (0.0 - n.mean[0]) / n.std()[0]).abs() < 1e-6);
        let back = RunningNorm::from_tensors(&n.to_tensors("obs_norm"), "obs_norm").unwrap();
        assert!((back.mean[1] - n.mean[1]).abs() < 1e-6 && back.count == n.count);
    }

    #[test]
    fn mirrored_updates_keep_the_statistics_symmetric() {
        // Two values that swap under the mirror, one that flips sign.
        let m = MirrorMap {
            perm: vec![1, 0, 2],
            sign: vec![1.0, 1.0, -1.0],
        };
        let mut n = RunningNorm::new(3);
        n.update(&[1.0, 5.0, 2.0, 3.0, -1.0, 4.0], Some(&m));
        assert!((n.mean[0] - n.mean[1]).abs() < 1e-12 && n.mean[2].abs() < 1e-12);
        assert!((n.var[0] - n.var[1]).abs() < 1e-12);
        // Normalising commutes with the mirror.
        let x = [0.3f32, -1.2, 0.7];
        let mut a = x.to_vec();
        n.normalise(&mut a);
        let mut ma = vec![0.0; 3];
        m.apply_into(&a, &mut ma);
        let mut mx = vec![0.0; 3];
        m.apply_into(&x, &mut mx);
        n.normalise(&mut mx);
        for (p, q) in ma.iter().zip(&mx) {
            assert!((p - q).abs() < 1e-6);
        }
    }
}
