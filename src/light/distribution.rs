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
    #[inline]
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
    #[inline]
    pub fn sample_remapped(&self, u: f32) -> (usize, f32, f32) {
        // One entry (a scene's only light): certain, and u is already
        // uniform within it.
        if self.cdf.len() == 2 {
            return (0, 1.0, u);
        }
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

    #[test]
    fn remapped_numbers_are_uniform_within_the_chosen_entry() {
        // u on a fine grid: each entry's remapped numbers fill [0, 1)
        // evenly (mean 1/2, from below 1/100 to above 99/100), in order.
        let d = Distribution1D::new(&[1.0, 0.0, 3.0]).unwrap();
        let n = 100_000;
        let mut seen: Vec<Vec<f32>> = vec![Vec::new(); 3];
        for k in 0..n {
            let u = (k as f32 + 0.5) / n as f32;
            let (i, pmf, r) = d.sample_remapped(u);
            assert_eq!(pmf, d.pmf(i));
            assert!((0.0..1.0).contains(&r), "u {u} -> {r}");
            seen[i].push(r);
        }
        assert!(seen[1].is_empty(), "a zero-weight entry is never chosen");
        for (i, rs) in seen.iter().enumerate().filter(|(i, _)| *i != 1) {
            assert!(
                rs.windows(2).all(|w| w[0] <= w[1]),
                "entry {i}: not monotone"
            );
            let mean = rs.iter().map(|&r| r as f64).sum::<f64>() / rs.len() as f64;
            assert!((mean - 0.5).abs() < 1e-3, "entry {i}: mean {mean}");
            assert!(rs[0] < 0.01 && *rs.last().unwrap() > 0.99, "entry {i}");
        }
        // One entry: certain, and u passes through unchanged.
        let one = Distribution1D::new(&[2.5]).unwrap();
        for u in [0.0, 0.3, 0.999_999_9] {
            assert_eq!(one.sample_remapped(u), (0, 1.0, u));
        }
    }
}
