//! Per-feature statistics exactly as LeRobot computes and stores them (`compute_stats.py`):
//! min, max, mean, std (population), count, and for v3.0 the quantiles q01 q10 q50 q90 q99.
//! Numeric features reduce over frames (shape (n)); image/video features reduce over frames,
//! height and width per channel, scaled to [0, 1], stored with shape (3, 1, 1), computed on
//! LeRobot's sample of frames (`sample_indices`) downsampled as `auto_downsample_height_width`.

use serde_json::{Value, json};

/// Quantile levels of LeRobot v3.0 (`DEFAULT_QUANTILES`).
pub const QUANTILES: [f64; 5] = [0.01, 0.10, 0.50, 0.90, 0.99];
/// Their stats keys.
pub const QUANTILE_KEYS: [&str; 5] = ["q01", "q10", "q50", "q90", "q99"];

/// Shape of a statistic.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum StatShape {
    /// (n).
    Vector,
    /// (3, 1, 1): per channel of an image.
    Image,
}

/// Statistics of one feature over some frames.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FeatureStats {
    /// Layout of the arrays.
    pub shape: StatShape,
    /// Per element (channel).
    pub min: Vec<f64>,
    /// Per element.
    pub max: Vec<f64>,
    /// Per element.
    pub mean: Vec<f64>,
    /// Per element (population standard deviation).
    pub std: Vec<f64>,
    /// Number of samples (frames).
    pub count: u64,
    /// Per quantile level of [`QUANTILES`], per element.
    pub quantiles: [Vec<f64>; 5],
}

/// Linear-interpolated quantile of sorted data (NumPy's default method).
fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    #[allow(clippy::cast_precision_loss)]
    let pos = q * (sorted.len() - 1) as f64;
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let lo = pos.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    #[allow(clippy::cast_precision_loss)]
    let frac = pos - lo as f64;
    sorted[lo] + (sorted[hi] - sorted[lo]) * frac
}

impl FeatureStats {
    /// Statistics of `rows` (frames) of `dim` values each, `data` row-major of shape (rows, dim).
    #[must_use]
    pub fn of_vectors(data: &[f64], dim: usize) -> Self {
        let n = if dim == 0 { 0 } else { data.len() / dim };
        let mut s = Self {
            shape: StatShape::Vector,
            min: vec![f64::INFINITY; dim],
            max: vec![f64::NEG_INFINITY; dim],
            mean: vec![0.0; dim],
            std: vec![0.0; dim],
            count: n as u64,
            quantiles: Default::default(),
        };
        let mut col = Vec::with_capacity(n);
        for d in 0..dim {
            col.clear();
            col.extend((0..n).map(|r| data[r * dim + d]));
            #[allow(clippy::cast_precision_loss)]
            let nf = n.max(1) as f64;
            let mean = col.iter().sum::<f64>() / nf;
            let var = col.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / nf;
            col.sort_by(f64::total_cmp);
            s.min[d] = col.first().copied().unwrap_or(0.0);
            s.max[d] = col.last().copied().unwrap_or(0.0);
            s.mean[d] = mean;
            s.std[d] = var.sqrt();
            for (k, q) in QUANTILES.iter().enumerate() {
                s.quantiles[k].push(quantile_sorted(&col, *q));
            }
        }
        s
    }

    /// Statistics of images from per-channel 256-bin histograms of their (sampled, downsampled)
    /// pixels, over `frames` frames; values scaled to [0, 1]. Quantiles are exact on the 8-bit
    /// values (lower value at a bin boundary interpolated linearly like NumPy).
    #[must_use]
    pub fn of_image_histograms(hist: &[[u64; 256]; 3], frames: u64) -> Self {
        let mut s = Self {
            shape: StatShape::Image,
            min: vec![],
            max: vec![],
            mean: vec![],
            std: vec![],
            count: frames,
            quantiles: Default::default(),
        };
        for h in hist {
            let total: u64 = h.iter().sum();
            #[allow(clippy::cast_precision_loss)]
            let tf = total.max(1) as f64;
            let min = h.iter().position(|&c| c > 0).unwrap_or(0);
            let max = h.iter().rposition(|&c| c > 0).unwrap_or(0);
            #[allow(clippy::cast_precision_loss)]
            let mean = h
                .iter()
                .enumerate()
                .map(|(v, &c)| v as f64 * c as f64)
                .sum::<f64>()
                / tf;
            #[allow(clippy::cast_precision_loss)]
            let var = h
                .iter()
                .enumerate()
                .map(|(v, &c)| (v as f64 - mean).powi(2) * c as f64)
                .sum::<f64>()
                / tf;
            #[allow(clippy::cast_precision_loss)]
            {
                s.min.push(min as f64 / 255.0);
                s.max.push(max as f64 / 255.0);
            }
            s.mean.push(mean / 255.0);
            s.std.push(var.sqrt() / 255.0);
            for (k, q) in QUANTILES.iter().enumerate() {
                s.quantiles[k].push(hist_quantile(h, total, *q) / 255.0);
            }
        }
        s
    }

    /// LeRobot's `aggregate_stats` over episodes: min of mins, max of maxes, count-weighted
    /// means, pooled variance, count-weighted quantiles (as LeRobot v3 aggregates them).
    #[must_use]
    pub fn aggregate(all: &[&FeatureStats]) -> Option<Self> {
        let first = all.first()?;
        let dim = first.mean.len();
        let total: u64 = all.iter().map(|s| s.count).sum();
        #[allow(clippy::cast_precision_loss)]
        let tf = total.max(1) as f64;
        let mut out = Self {
            shape: first.shape,
            min: vec![f64::INFINITY; dim],
            max: vec![f64::NEG_INFINITY; dim],
            mean: vec![0.0; dim],
            std: vec![0.0; dim],
            count: total,
            quantiles: std::array::from_fn(|_| vec![0.0; dim]),
        };
        for s in all {
            #[allow(clippy::cast_precision_loss)]
            let w = s.count as f64 / tf;
            for d in 0..dim {
                out.min[d] = out.min[d].min(s.min[d]);
                out.max[d] = out.max[d].max(s.max[d]);
                out.mean[d] += w * s.mean[d];
                for k in 0..5 {
                    out.quantiles[k][d] += w * s.quantiles[k].get(d).copied().unwrap_or(0.0);
                }
            }
        }
        for d in 0..dim {
            let mut var = 0.0;
            for s in all {
                #[allow(clippy::cast_precision_loss)]
                let w = s.count as f64 / tf;
                var += w * (s.std[d].powi(2) + (s.mean[d] - out.mean[d]).powi(2));
            }
            out.std[d] = var.sqrt();
        }
        Some(out)
    }

    fn wrap(&self, v: &[f64]) -> Value {
        match self.shape {
            StatShape::Vector => json!(v),
            StatShape::Image => Value::Array(v.iter().map(|x| json!([[x]])).collect()),
        }
    }

    /// The JSON object LeRobot stores (`episodes_stats.jsonl`, `stats.json`).
    #[must_use]
    pub fn to_json(&self, with_quantiles: bool) -> Value {
        let mut m = serde_json::Map::new();
        m.insert("min".into(), self.wrap(&self.min));
        m.insert("max".into(), self.wrap(&self.max));
        m.insert("mean".into(), self.wrap(&self.mean));
        m.insert("std".into(), self.wrap(&self.std));
        m.insert("count".into(), json!([self.count]));
        if with_quantiles {
            for (k, key) in QUANTILE_KEYS.iter().enumerate() {
                m.insert((*key).into(), self.wrap(&self.quantiles[k]));
            }
        }
        Value::Object(m)
    }
}

fn hist_quantile(h: &[u64; 256], total: u64, q: f64) -> f64 {
    if total == 0 {
        return 0.0;
    }
    // Position in the sorted sample, as NumPy's linear method.
    #[allow(clippy::cast_precision_loss)]
    let pos = q * (total - 1) as f64;
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let lo_i = pos.floor() as u64;
    let frac = pos - pos.floor();
    let value_at = |i: u64| {
        let mut acc = 0u64;
        for (v, &c) in h.iter().enumerate() {
            acc += c;
            if acc > i {
                #[allow(clippy::cast_precision_loss)]
                return v as f64;
            }
        }
        255.0
    };
    let lo = value_at(lo_i);
    let hi = value_at((lo_i + 1).min(total - 1));
    lo + (hi - lo) * frac
}

/// LeRobot's `estimate_num_samples` + `sample_indices`: which frames of an episode of `len`
/// frames are used for image statistics.
#[must_use]
pub fn sample_indices(len: usize) -> Vec<usize> {
    if len == 0 {
        return vec![];
    }
    let min_samples = 100usize.min(len);
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_precision_loss
    )]
    let pow = (len as f64).powf(0.75) as usize;
    let n = min_samples.max(pow.min(10_000));
    if n == 1 {
        return vec![0];
    }
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_precision_loss
    )]
    (0..n)
        .map(|i| (i as f64 * (len - 1) as f64 / (n - 1) as f64).round_ties_even() as usize)
        .collect()
}

/// LeRobot's `auto_downsample_height_width` stride for an image of `width` × `height`
/// (target 150 px, only when the larger side is ≥ 300 px).
#[must_use]
pub fn downsample_stride(width: u32, height: u32) -> usize {
    if width.max(height) < 300 {
        return 1;
    }
    let f = if width > height {
        width / 150
    } else {
        height / 150
    };
    f.max(1) as usize
}

/// Whether frame `k` is sampled for image statistics: every frame up to 100, then with a stride
/// growing as k^¼ — about (4/3)·n^¾ samples for n frames, close to LeRobot's `sample_indices`
/// (max(100, n^¾)) but decidable while streaming, before the episode's length is known.
#[must_use]
pub fn sampled_for_stats(k: usize) -> bool {
    if k < 100 {
        return true;
    }
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        clippy::cast_precision_loss
    )]
    let stride = ((k as f64).powf(0.25).floor() as usize).max(1);
    k.is_multiple_of(stride)
}

/// One camera's image statistics while its episode streams: 256-bin R, G, B histograms of the
/// frames added (the caller adds those [`sampled_for_stats`] picks), on LeRobot's downsampling
/// grid ([`downsample_stride`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ImageHistograms {
    /// Counts per channel and value.
    pub hist: Box<[[u64; 256]; 3]>,
    /// Frames added.
    pub frames: u64,
}

impl Default for ImageHistograms {
    fn default() -> Self {
        Self {
            hist: Box::new([[0; 256]; 3]),
            frames: 0,
        }
    }
}

impl ImageHistograms {
    /// Adds one RGB8 frame of `width` × `height` (shape (h, w, 3)).
    pub fn add(&mut self, rgb: &[u8], width: u32, height: u32) {
        add_to_histograms(
            &mut self.hist,
            rgb,
            width,
            height,
            downsample_stride(width, height),
        );
        self.frames += 1;
    }

    /// LeRobot's per-channel statistics of the frames added.
    #[must_use]
    pub fn stats(&self) -> FeatureStats {
        FeatureStats::of_image_histograms(&self.hist, self.frames)
    }
}

/// Adds an RGB8 image (shape (h, w, 3)) to per-channel histograms, every `stride`-th row and
/// column.
pub fn add_to_histograms(
    hist: &mut [[u64; 256]; 3],
    rgb: &[u8],
    width: u32,
    height: u32,
    stride: usize,
) {
    let (w, h) = (width as usize, height as usize);
    for y in (0..h).step_by(stride) {
        let row = &rgb[y * w * 3..(y + 1) * w * 3];
        for x in (0..w).step_by(stride) {
            let p = &row[x * 3..x * 3 + 3];
            hist[0][p[0] as usize] += 1;
            hist[1][p[1] as usize] += 1;
            hist[2][p[2] as usize] += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vector_stats_match_numpy_definitions() {
        // Two dims, five rows.
        let data = [1.0, 10.0, 2.0, 20.0, 3.0, 30.0, 4.0, 40.0, 10.0, 0.0];
        let s = FeatureStats::of_vectors(&data, 2);
        assert_eq!(s.count, 5);
        assert_eq!(s.min, vec![1.0, 0.0]);
        assert_eq!(s.max, vec![10.0, 40.0]);
        assert!((s.mean[0] - 4.0).abs() < 1e-12);
        // np.std([1,2,3,4,10]) = 3.1622776601683795
        assert!((s.std[0] - 3.162_277_660_168_379_5).abs() < 1e-12);
        // np.quantile([1,2,3,4,10], 0.9) = 7.6
        assert!((s.quantiles[3][0] - 7.6).abs() < 1e-12);
        assert!((s.quantiles[2][1] - 20.0).abs() < 1e-12);
    }

    #[test]
    fn aggregate_equals_stats_of_the_union() {
        let a = [1.0, 2.0, 3.0];
        let b = [10.0, 20.0, 30.0, 40.0];
        let all: Vec<f64> = a.iter().chain(&b).copied().collect();
        let sa = FeatureStats::of_vectors(&a, 1);
        let sb = FeatureStats::of_vectors(&b, 1);
        let agg = FeatureStats::aggregate(&[&sa, &sb]).unwrap();
        let direct = FeatureStats::of_vectors(&all, 1);
        assert_eq!(agg.count, 7);
        assert_eq!(agg.min, direct.min);
        assert_eq!(agg.max, direct.max);
        assert!((agg.mean[0] - direct.mean[0]).abs() < 1e-12);
        assert!((agg.std[0] - direct.std[0]).abs() < 1e-12);
    }

    #[test]
    fn image_histogram_stats_match_direct_computation() {
        let mut hist = [[0u64; 256]; 3];
        let img: Vec<u8> = (0..4 * 3 * 3).map(|i| (i * 7 % 256) as u8).collect();
        add_to_histograms(&mut hist, &img, 4, 3, 1);
        let s = FeatureStats::of_image_histograms(&hist, 1);
        for c in 0..3 {
            let mut v: Vec<f64> = img
                .iter()
                .skip(c)
                .step_by(3)
                .map(|&x| f64::from(x) / 255.0)
                .collect();
            let direct = FeatureStats::of_vectors(&v, 1);
            v.sort_by(f64::total_cmp);
            assert!((s.mean[c] - direct.mean[0]).abs() < 1e-12);
            assert!((s.std[c] - direct.std[0]).abs() < 1e-12);
            assert!((s.min[c] - v[0]).abs() < 1e-12);
            for k in 0..5 {
                assert!(
                    (s.quantiles[k][c] - direct.quantiles[k][0]).abs() < 1e-9,
                    "q{k} c{c}"
                );
            }
        }
        let j = s.to_json(true);
        assert_eq!(j["mean"].as_array().unwrap().len(), 3);
        assert!(j["mean"][0][0][0].is_number(), "shape (3, 1, 1)");
    }

    #[test]
    fn lerobot_sampling() {
        assert_eq!(sample_indices(5), vec![0, 1, 2, 3, 4]);
        let s = sample_indices(300);
        assert_eq!(s.len(), 100);
        assert_eq!((s[0], *s.last().unwrap()), (0, 299));
        assert_eq!(sample_indices(100_000).len(), 5623);
        assert_eq!(downsample_stride(640, 480), 4);
        assert_eq!(downsample_stride(64, 48), 1);
    }
}
