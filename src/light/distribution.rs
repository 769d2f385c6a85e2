//! A discrete distribution sampled by inverting its CDF.

#[derive(Clone, Debug, PartialEq)]
pub struct Distribution1D {
    /// cdf[i] = Σ_{j<i} w_j / Σ w, with cdf[n] = 1.
    cdf: Vec<f64>,
    total: f64,
}

impl Distribution1D {
    /// `None` if there is nothing to sample (no positive, finite weight).
    pub fn new(weights: &[f64]) -> Option<Self> {
        let mut cdf = Vec::with_capacity(weights.len() + 1);
        let mut acc = 0.0;
        cdf.push(0.0);
        for &w in weights {
            if w.is_finite() && w > 0.0 {
                acc += w;
            }
            cdf.push(acc);
        }
        if !(acc > 0.0) || !acc.is_finite() {
            return None;
        }
        for c in &mut cdf {
            *c /= acc;
        }
        Some(Distribution1D { cdf, total: acc })
    }

    pub fn len(&self) -> usize {
        self.cdf.len() - 1
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn total(&self) -> f64 {
        self.total
    }

    /// Probability of index `i`.
    pub fn pmf(&self, i: usize) -> f32 {
        (self.cdf[i + 1] - self.cdf[i]) as f32
    }

    /// An index with probability `pmf(i)`, and that probability.
    pub fn sample(&self, u: f32) -> (usize, f32) {
        let u = u as f64;
        // First i with cdf[i+1] > u, skipping zero-weight entries.
        let i = self.cdf[1..]
            .partition_point(|&c| c <= u)
            .min(self.len() - 1);
        (i, self.pmf(i))
    }

    /// Like `sample`, and also `u` rescaled to [0, 1) within the chosen
    /// interval, a fresh uniform number for further use.
    pub fn sample_remapped(&self, u: f32) -> (usize, f32, f32) {
        let (i, pmf) = self.sample(u);
        let lo = self.cdf[i];
        let width = self.cdf[i + 1] - lo;
        let r = ((u as f64 - lo) / width).clamp(0.0, 1.0 - f64::EPSILON);
        (i, pmf, (r as f32).min(1.0 - f32::EPSILON / 2.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_in_proportion() {
        let d = Distribution1D::new(&[1.0, 0.0, 3.0]).unwrap();
        assert_eq!(d.sample(0.0).0, 0);
        assert_eq!(d.sample(0.24).0, 0);
        assert_eq!(d.sample(0.26).0, 2);
        assert_eq!(d.sample(0.999_999).0, 2);
        assert!((d.pmf(2) - 0.75).abs() < 1e-7);
        assert_eq!(d.pmf(1), 0.0);
        assert!(Distribution1D::new(&[0.0, f64::NAN]).is_none());
    }
}
