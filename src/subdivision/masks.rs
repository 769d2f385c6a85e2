//! The weights: Loop's and Warren's β, and the limit masks that come from
//! the left eigenvectors of the subdivision matrix around a vertex.

use crate::settings::BetaRule;
use std::f64::consts::PI;

/// The neighbour weight of an interior vertex with `k` neighbours.
pub fn beta(k: usize, rule: BetaRule) -> f64 {
    let k = k.max(2) as f64;
    match rule {
        BetaRule::Loop => {
            let c = 0.375 + 0.25 * (2.0 * PI / k).cos();
            (0.625 - c * c) / k
        }
        BetaRule::Warren => {
            if k > 3.0 {
                3.0 / (8.0 * k)
            } else {
                3.0 / 16.0
            }
        }
    }
}

/// Eigenvalue of the tangent pair at an interior vertex of valence `k`:
/// `3/8 + cos(2π/k)/4`, whatever β (β only enters the symmetric mode).
pub fn subdominant(k: usize) -> f64 {
    0.375 + 0.25 * (2.0 * PI / k as f64).cos()
}

/// Limit weight of each neighbour of an interior vertex: the left
/// eigenvector of eigenvalue 1 is `(1 − kω, ω, …, ω)`.
pub fn limit_omega(k: usize, beta: f64) -> f64 {
    1.0 / (k as f64 + 3.0 / (8.0 * beta))
}

/// Weights of the tangent across a boundary (or one side of a crease) at
/// a vertex with `m ≥ 2` triangles on that side, spokes `p_0 … p_m` with
/// `p_0`, `p_m` on the sharp edges: `t = c·v + e·(p_0 + p_m) +
/// Σ sin(iπ/m)·p_i`. It is the left eigenvector, for the eigenvalue
/// `3/8 + cos(π/m)/4`, of the matrix that maps the sector's ring to the
/// next level under the rules used here (vertex ⅛ ¾ ⅛, sharp edges ½ ½,
/// others 3/8 3/8 1/8 1/8): the ring's interior rows form the tridiagonal
/// (1/8, 3/8, 1/8), whose first sine mode fixes the interior weights, and
/// the centre's and ends' columns then give `c` and `e`.
pub struct Across {
    pub center: f64,
    pub ends: f64,
    pub lambda: f64,
}

pub fn across(m: usize) -> Across {
    debug_assert!(m >= 2);
    let th = PI / m as f64;
    let (s, c) = th.sin_cos();
    let lambda = 0.375 + 0.25 * c;
    // Σ_{i=1}^{m-1} sin(iθ) = cot(θ/2).
    let sum = 1.0 / (0.5 * th).tan();
    let center = (8.0 * s + 3.0 * (2.0 * c - 1.0) * sum) / (4.0 * c * c - 8.0 * c - 5.0);
    let ends = (lambda - 0.75) * center - 0.375 * sum;
    Across {
        center,
        ends,
        lambda,
    }
}

/// Cosine and sine of `2πi/k` for i < k, tabulated for small k.
pub struct Trig {
    /// Row k starts at k(k − 1)/2.
    table: Vec<(f64, f64)>,
}

const TABLED: usize = 33;

impl Default for Trig {
    fn default() -> Trig {
        Trig::new()
    }
}

impl Trig {
    pub fn new() -> Trig {
        let mut table = Vec::with_capacity(TABLED * TABLED / 2);
        for k in 0..TABLED {
            for i in 0..k {
                let (s, c) = (2.0 * PI * i as f64 / k as f64).sin_cos();
                table.push((c, s));
            }
        }
        Trig { table }
    }

    #[inline]
    pub fn cos_sin(&self, i: usize, k: usize) -> (f64, f64) {
        if k < TABLED {
            self.table[k * (k - 1) / 2 + i]
        } else {
            let (s, c) = (2.0 * PI * i as f64 / k as f64).sin_cos();
            (c, s)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loop_beta_known_values() {
        assert!((beta(6, BetaRule::Loop) - 1.0 / 16.0).abs() < 1e-15);
        assert!((beta(3, BetaRule::Loop) - 3.0 / 16.0).abs() < 1e-15);
        assert!((beta(6, BetaRule::Warren) - 1.0 / 16.0).abs() < 1e-15);
        assert!((beta(3, BetaRule::Warren) - 3.0 / 16.0).abs() < 1e-15);
        assert!((beta(5, BetaRule::Warren) - 3.0 / 40.0).abs() < 1e-15);
    }

    #[test]
    fn regular_interior_limit_mask() {
        // The box spline's limit mask at a regular vertex: 1/2, 1/12 each.
        let w = limit_omega(6, beta(6, BetaRule::Loop));
        assert!((w - 1.0 / 12.0).abs() < 1e-15);
        assert!((1.0 - 6.0 * w - 0.5).abs() < 1e-15);
    }

    /// The across weights are a left eigenvector of the sector's ring
    /// matrix, written out here from the rules.
    #[test]
    fn across_is_a_left_eigenvector() {
        for m in 2..=12 {
            // Order: centre, p_0 … p_m.
            let n = m + 2;
            let mut s = vec![vec![0.0; n]; n];
            s[0][0] = 0.75;
            s[0][1] = 0.125;
            s[0][m + 1] = 0.125;
            s[1][0] = 0.5;
            s[1][1] = 0.5;
            s[m + 1][0] = 0.5;
            s[m + 1][m + 1] = 0.5;
            for i in 1..m {
                let r = i + 1;
                s[r][0] = 0.375;
                s[r][r] = 0.375;
                s[r][r - 1] = 0.125;
                s[r][r + 1] = 0.125;
            }
            let a = across(m);
            let mut l = vec![0.0; n];
            l[0] = a.center;
            l[1] = a.ends;
            l[m + 1] = a.ends;
            for i in 1..m {
                l[i + 1] = (i as f64 * PI / m as f64).sin();
            }
            for j in 0..n {
                let ls: f64 = (0..n).map(|i| l[i] * s[i][j]).sum();
                assert!(
                    (ls - a.lambda * l[j]).abs() < 1e-12,
                    "m = {m}, column {j}: {ls} vs {}",
                    a.lambda * l[j]
                );
            }
            assert!(l.iter().sum::<f64>().abs() < 1e-12);

            // pbrt's `loopsubdiv` (after Hoppe et al.) uses, for the
            // tangent across, p_1 − v for m = 2, 2p_1 + 2p_2 − p_0 − p_3 − 2v
            // for m = 3 (both this vector up to scale), and from m = 4 on
            // sinθ·(p_0 + p_m) + Σ (2cosθ − 2)·sin(iθ)·p_i with no centre
            // weight, which is not an eigenvector of these rules.
            let th = PI / m as f64;
            let mut q = vec![0.0; n];
            match m {
                2 => q[..4].copy_from_slice(&[-1.0, 0.0, 1.0, 0.0]),
                3 => q[..5].copy_from_slice(&[-2.0, -1.0, 2.0, 2.0, -1.0]),
                _ => {
                    q[1] = th.sin();
                    q[m + 1] = th.sin();
                    for i in 1..m {
                        q[i + 1] = (2.0 * th.cos() - 2.0) * (i as f64 * th).sin();
                    }
                }
            }
            let qs: Vec<f64> = (0..n)
                .map(|j| (0..n).map(|i| q[i] * s[i][j]).sum())
                .collect();
            let mu = qs.iter().zip(&q).map(|(a, b)| a * b).sum::<f64>()
                / q.iter().map(|x| x * x).sum::<f64>();
            let off = qs
                .iter()
                .zip(&q)
                .map(|(a, b)| (a - mu * b).abs())
                .fold(0.0, f64::max);
            let dot = l.iter().zip(&q).map(|(a, b)| a * b).sum::<f64>();
            let cos = dot.abs()
                / (l.iter().map(|x| x * x).sum::<f64>() * q.iter().map(|x| x * x).sum::<f64>())
                    .sqrt();
            if m <= 3 {
                assert!(off < 1e-12 && (cos - 1.0).abs() < 1e-12, "m = {m}");
            } else {
                assert!(off > 1e-3 && cos < 0.999, "m = {m}: {off} {cos}");
            }
        }
    }
}
