//! A node's leaf triangles, eight to a block in structure-of-arrays order,
//! so that the AVX2 traversal tests eight triangles with one pass of the
//! watertight test instead of one at a time.
//!
//! A CWBVH node's leaf children hold up to 24 consecutive primitives,
//! `primitive_base_idx + 0..24`, and the node test reports the hit ones as
//! bits 0..24 of its mask. Each node's primitives are copied, in that order,
//! into 1–3 blocks of their own (lane `l` of block `k` is primitive
//! `base + 8k + l`), so a block is 288 contiguous bytes and needs no gather.
//! Lanes without a triangle (padding, spheres, disks) hold NaN, which the test
//! rejects.
//!
//! The block test repeats [`intersect_triangle_sheared`]'s operations in its
//! order, lane by lane (the f64 edge functions, for lanes where an f32 one is
//! 0, four lanes at a time): every lane's result is bit for bit the scalar
//! test's
//! (`tests/node_test.rs`). It tests against the `t_max` at the start of the
//! block; the traversal then walks the accepted lanes in the scalar order and
//! repeats the two comparisons that depend on `t_max` against the current
//! one ([`LaneHit::within`]), so the closest hit is the scalar traversal's.
//!
//! [`intersect_triangle_sheared`]: crate::geometry::triangle::intersect_triangle_sheared

use crate::accel::node::WideNode;
use crate::geometry::primitive::Primitive;
use crate::geometry::triangle::ShearedRay;
use glam::Vec3;
use rayon::prelude::*;

pub const LANES: usize = 8;

/// Eight triangles: `v[corner][axis][lane]`.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub struct TriangleBlock {
    pub v: [[[f32; LANES]; 3]; 3],
}

impl TriangleBlock {
    /// Lane `lane`'s corners (NaN where it holds no triangle).
    pub fn triangle(&self, lane: usize) -> [Vec3; 3] {
        let c = |i: usize| Vec3::new(self.v[i][0][lane], self.v[i][1][lane], self.v[i][2][lane]);
        [c(0), c(1), c(2)]
    }

    const EMPTY: TriangleBlock = TriangleBlock {
        v: [[[f32::NAN; LANES]; 3]; 3],
    };
}

/// The leaf triangles of every node, in blocks.
#[derive(Clone, Debug, Default)]
pub struct LeafBlocks {
    pub blocks: Vec<TriangleBlock>,
    /// Per node: its first block (nodes without leaves: unused).
    pub first_block: Vec<u32>,
    /// Per node: which of its leaf primitives (bits as in the hit mask) are
    /// analytic (spheres and disks, tested one by one). Empty when the BVH
    /// holds none.
    pub analytic_bits: Vec<u32>,
}

impl LeafBlocks {
    /// `primitives` in BVH order (`CwBvh::primitive_indices` applied).
    pub fn build(nodes: &[WideNode], primitives: &[Primitive]) -> Self {
        let has_analytic = primitives.iter().any(|p| p.analytic_shape().is_some());
        // One past each node's last leaf primitive, relative to its base.
        let ends: Vec<u32> = nodes
            .iter()
            .map(|node| {
                (0..8)
                    .filter(|&c| !node.is_empty(c) && node.is_leaf(c))
                    .map(|c| {
                        let (start, count) = node.child_primitives(c);
                        start - node.primitive_base_idx + count
                    })
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        // Each node's blocks filled in parallel, in place: the vector is
        // sized up front (growing 70 MB by doubling copies it and faults its
        // pages in twice).
        let total: usize = ends.iter().map(|&e| (e as usize).div_ceil(LANES)).sum();
        // Filled on every core: the first touch of each page is a fault.
        let mut blocks = Vec::with_capacity(total);
        blocks.par_extend((0..total).into_par_iter().map(|_| TriangleBlock::EMPTY));
        let mut first_block = Vec::with_capacity(nodes.len());
        let mut parts = Vec::with_capacity(nodes.len());
        let mut rest = &mut blocks[..];
        for (node, &end) in nodes.iter().zip(&ends) {
            first_block.push((total - rest.len()) as u32);
            let (part, tail) =
                std::mem::take(&mut rest).split_at_mut((end as usize).div_ceil(LANES));
            parts.push((node.primitive_base_idx as usize, end as usize, part));
            rest = tail;
        }
        let analytic_bits: Vec<u32> = parts
            .into_par_iter()
            .map(|(base, end, part)| {
                let mut analytic = 0u32;
                for (k, block) in part.iter_mut().enumerate() {
                    for lane in 0..LANES {
                        let local = k * LANES + lane;
                        if local >= end {
                            break;
                        }
                        match primitives[base + local] {
                            Primitive::Triangle { p, .. } => {
                                for (corner, v) in p.iter().enumerate() {
                                    for axis in 0..3 {
                                        block.v[corner][axis][lane] = v[axis];
                                    }
                                }
                            }
                            Primitive::Sphere { .. } | Primitive::Disk { .. } => {
                                analytic |= 1 << local
                            }
                        }
                    }
                }
                analytic
            })
            .collect();
        LeafBlocks {
            blocks,
            first_block,
            analytic_bits: if has_analytic {
                analytic_bits
            } else {
                Vec::new()
            },
        }
    }

    pub fn bytes(&self) -> usize {
        self.blocks.len() * std::mem::size_of::<TriangleBlock>()
            + (self.first_block.len() + self.analytic_bits.len()) * 4
    }
}

/// What the block test keeps of an accepted lane: enough to repeat the
/// comparisons with a smaller `t_max`, and the hit.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LaneHit {
    pub t_scaled: f32,
    pub det: f32,
    pub t: f32,
    pub b: [f32; 3],
}

impl LaneHit {
    /// The scalar test's two `t_max` comparisons, against the current
    /// `t_max` (the block was tested against a larger or equal one, and
    /// both comparisons only reject more as `t_max` shrinks).
    #[inline(always)]
    pub fn within(&self, t_max: f32) -> bool {
        let tmd = t_max * self.det;
        !((self.det < 0.0 && self.t_scaled < tmd)
            || (self.det > 0.0 && self.t_scaled > tmd)
            || !(self.t < t_max))
    }
}

/// The lanes a block test accepted and their values.
#[derive(Clone, Copy, Debug, Default)]
pub struct BlockHits {
    pub t_scaled: [f32; LANES],
    pub det: [f32; LANES],
    pub t: [f32; LANES],
    pub b: [[f32; LANES]; 3],
}

impl BlockHits {
    pub fn lane(&self, lane: usize) -> LaneHit {
        LaneHit {
            t_scaled: self.t_scaled[lane],
            det: self.det[lane],
            t: self.t[lane],
            b: [self.b[0][lane], self.b[1][lane], self.b[2][lane]],
        }
    }
}

/// The watertight test on all eight lanes of `block` for `sr` in
/// (0, t_max): the accepted lanes as bits (only among `lanes`), their values
/// in `out` (written only when some lane is accepted).
///
/// # Safety
///
/// The CPU must have AVX2 (`NodeTest::Avx2.available()`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub fn intersect_block_avx2(
    block: &TriangleBlock,
    sr: &ShearedRay,
    t_max: f32,
    lanes: u32,
    out: &mut BlockHits,
) -> u32 {
    use crate::geometry::ray::gamma;
    use std::arch::x86_64::*;
    let [kx, ky, kz] = sr.axes();
    let o = sr.origin().to_array();
    let (ox, oy, oz) = (o[kx], o[ky], o[kz]);
    let sh = sr.shear();
    let s = _mm256_set1_ps;
    // SAFETY: `row` is an [f32; 8], 32 readable bytes; loadu needs no
    // alignment.
    let load = |row: &[f32; LANES]| unsafe { _mm256_loadu_ps(row.as_ptr()) };
    let (sx, sy, sz) = (s(sh.x), s(sh.y), s(sh.z));
    let mut x = [_mm256_setzero_ps(); 3];
    let mut y = [_mm256_setzero_ps(); 3];
    let mut z = [_mm256_setzero_ps(); 3];
    for c in 0..3 {
        let v = &block.v[c];
        z[c] = _mm256_sub_ps(load(&v[kz]), s(oz));
        x[c] = _mm256_add_ps(_mm256_sub_ps(load(&v[kx]), s(ox)), _mm256_mul_ps(sx, z[c]));
        y[c] = _mm256_add_ps(_mm256_sub_ps(load(&v[ky]), s(oy)), _mm256_mul_ps(sy, z[c]));
    }
    let zero = _mm256_setzero_ps();
    let lt = |a: __m256, b: __m256| _mm256_cmp_ps::<_CMP_LT_OQ>(a, b);
    let or = _mm256_or_ps;
    // The edge functions as the scalar test takes them: in f32, lanes with
    // both signs rejected, and in lanes where one of them is 0, all three
    // with one rounding each. Most blocks are rejected by the f32 signs
    // alone, and the f64 pass runs only when a lane still in play has a 0.
    let estimate = |a: __m256, b: __m256, c: __m256, d: __m256| {
        _mm256_sub_ps(_mm256_mul_ps(a, b), _mm256_mul_ps(c, d))
    };
    let f = [
        estimate(x[1], y[2], y[1], x[2]),
        estimate(x[2], y[0], y[2], x[0]),
        estimate(x[0], y[1], y[0], x[1]),
    ];
    let f_neg = or(or(lt(f[0], zero), lt(f[1], zero)), lt(f[2], zero));
    let f_pos = or(or(lt(zero, f[0]), lt(zero, f[1])), lt(zero, f[2]));
    let f_out = _mm256_and_ps(f_neg, f_pos);
    let f_reject = _mm256_movemask_ps(f_out) as u32;
    if !f_reject & lanes & 0xff == 0 {
        return 0;
    }
    let eq = |a: __m256| _mm256_cmp_ps::<_CMP_EQ_OQ>(a, zero);
    let zeros = or(or(eq(f[0]), eq(f[1])), eq(f[2]));
    let [e0, e1, e2] = if _mm256_movemask_ps(zeros) as u32 & !f_reject & lanes & 0xff == 0 {
        f
    } else {
        // a·b − c·d: the f32 products are exact in f64, one f64
        // subtraction, rounded to f32 (`difference_of_products`).
        let dop = |a: __m256, b: __m256, c: __m256, d: __m256| {
            let half = |a: __m256, b: __m256, c: __m256, d: __m256| {
                _mm256_cvtpd_ps(_mm256_sub_pd(
                    _mm256_mul_pd(
                        _mm256_cvtps_pd(_mm256_castps256_ps128(a)),
                        _mm256_cvtps_pd(_mm256_castps256_ps128(b)),
                    ),
                    _mm256_mul_pd(
                        _mm256_cvtps_pd(_mm256_castps256_ps128(c)),
                        _mm256_cvtps_pd(_mm256_castps256_ps128(d)),
                    ),
                ))
            };
            let hi = |v: __m256| _mm256_castps128_ps256(_mm256_extractf128_ps::<1>(v));
            let lo = half(a, b, c, d);
            let up = half(hi(a), hi(b), hi(c), hi(d));
            _mm256_insertf128_ps::<1>(_mm256_castps128_ps256(lo), up)
        };
        let exact = [
            dop(x[1], y[2], y[1], x[2]),
            dop(x[2], y[0], y[2], x[0]),
            dop(x[0], y[1], y[0], x[1]),
        ];
        [0, 1, 2].map(|i| _mm256_blendv_ps(f[i], exact[i], zeros))
    };
    let le = |a: __m256, b: __m256| _mm256_cmp_ps::<_CMP_LE_OQ>(a, b);
    let any_neg = or(or(lt(e0, zero), lt(e1, zero)), lt(e2, zero));
    let any_pos = or(or(lt(zero, e0), lt(zero, e1)), lt(zero, e2));
    // A lane the f32 signs put outside stays outside (as in the scalar
    // test, which rejects on them before any f64 pass).
    let mut reject = or(f_out, _mm256_and_ps(any_neg, any_pos));
    let det = _mm256_add_ps(_mm256_add_ps(e0, e1), e2);
    let abs_mask = s(f32::from_bits(0x7fff_ffff));
    let abs = |v: __m256| _mm256_and_ps(v, abs_mask);
    let finite = lt(abs(det), s(f32::INFINITY));
    reject = or(reject, _mm256_cmp_ps::<_CMP_EQ_OQ>(det, zero));
    reject = _mm256_or_ps(
        reject,
        _mm256_xor_ps(finite, _mm256_castsi256_ps(_mm256_set1_epi32(-1))),
    );
    // Blocks the estimates could not settle end here when the ray passes
    // outside every triangle after all.
    if !(_mm256_movemask_ps(reject) as u32) & lanes & 0xff == 0 {
        return 0;
    }
    for zc in &mut z {
        *zc = _mm256_mul_ps(*zc, sz);
    }
    let t_scaled = _mm256_add_ps(
        _mm256_add_ps(_mm256_mul_ps(e0, z[0]), _mm256_mul_ps(e1, z[1])),
        _mm256_mul_ps(e2, z[2]),
    );
    let tm = s(t_max);
    let tmd = _mm256_mul_ps(tm, det);
    let det_neg = lt(det, zero);
    let det_pos = lt(zero, det);
    reject = or(
        reject,
        _mm256_and_ps(det_neg, or(le(zero, t_scaled), lt(t_scaled, tmd))),
    );
    reject = or(
        reject,
        _mm256_and_ps(det_pos, or(le(t_scaled, zero), lt(tmd, t_scaled))),
    );
    let inv_det = _mm256_div_ps(s(1.0), det);
    let t = _mm256_mul_ps(t_scaled, inv_det);
    // !(t < t_max), NaN included.
    reject = or(reject, _mm256_cmp_ps::<_CMP_NLT_UQ>(t, tm));

    // pbrt-v4's bound on t's rounding error, as in the scalar test.
    let max3 =
        |a: __m256, b: __m256, c: __m256| _mm256_max_ps(_mm256_max_ps(abs(a), abs(b)), abs(c));
    let max_zt = max3(z[0], z[1], z[2]);
    let max_xt = max3(x[0], x[1], x[2]);
    let max_yt = max3(y[0], y[1], y[2]);
    let mul = _mm256_mul_ps;
    let add = _mm256_add_ps;
    let delta_z = mul(s(gamma(3)), max_zt);
    let delta_x = mul(s(gamma(5)), add(max_xt, max_zt));
    let delta_y = mul(s(gamma(5)), add(max_yt, max_zt));
    let delta_e = mul(
        s(2.0),
        add(
            add(mul(mul(s(gamma(2)), max_xt), max_yt), mul(delta_y, max_xt)),
            mul(delta_x, max_yt),
        ),
    );
    let max_e = max3(e0, e1, e2);
    let delta_t = mul(
        mul(
            s(3.0),
            add(
                add(mul(mul(s(gamma(3)), max_e), max_zt), mul(delta_e, max_zt)),
                mul(delta_z, max_e),
            ),
        ),
        abs(inv_det),
    );
    reject = or(reject, le(t, delta_t));
    let accepted = !(_mm256_movemask_ps(reject) as u32) & lanes & 0xff;
    if accepted != 0 {
        // SAFETY: every destination is an [f32; 8], 32 writable bytes;
        // storeu needs no alignment.
        unsafe {
            _mm256_storeu_ps(out.t_scaled.as_mut_ptr(), t_scaled);
            _mm256_storeu_ps(out.det.as_mut_ptr(), det);
            _mm256_storeu_ps(out.t.as_mut_ptr(), t);
            _mm256_storeu_ps(out.b[0].as_mut_ptr(), mul(e0, inv_det));
            _mm256_storeu_ps(out.b[1].as_mut_ptr(), mul(e1, inv_det));
            _mm256_storeu_ps(out.b[2].as_mut_ptr(), mul(e2, inv_det));
        }
    }
    accepted
}
