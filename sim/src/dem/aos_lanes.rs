//! Transposes between the DEM's arrays of `Vector3`/`UnitQuaternion` (x y z x y z …) and the
//! lane arrays of its SIMD kernels (eight x, eight y, eight z), for AVX-512 ([`avx512`]) and
//! AVX2 ([`avx2`]): the same functions under the same names. Element by element the copy in and
//! out of a block of eight bodies cost more than the kernel itself (for duos, a fifth of the
//! whole step); in registers it is a few permutes per array. Pure data movement: the bits are
//! those of the element-by-element copy.

use super::simd::Simd;

/// Eight values, one per lane.
pub type Lanes = [f64; 8];

/// The lanes `f(0) … f(7)`: one operation over the eight lanes, written so the compiler
/// emits it as one vector instruction.
#[inline(always)]
pub fn lanes(f: impl Fn(usize) -> f64) -> Lanes {
    std::array::from_fn(f)
}

/// The test of a transposes module, the same for each ISA: inside `mod tests` of the module.
#[cfg(test)]
macro_rules! transposes_test {
    () => {
        use super::*;
        use nalgebra::Quaternion;

        #[test]
        fn transposes_move_every_value_to_its_lane_and_back() {
            if !available() {
                return;
            }
            let v: Vec<Vector3<f64>> = (0..20)
                .map(|n| Vector3::new(n as f64, 100.0 + n as f64, 200.0 + n as f64))
                .collect();
            // SAFETY: the CPU has the module's feature (checked above).
            unsafe {
                let l = load3(&v, 3);
                for (a, lanes) in l.iter().enumerate() {
                    for (n, x) in lanes.iter().enumerate() {
                        assert_eq!(*x, v[3 + n][a]);
                    }
                }
                let mut w = vec![Vector3::zeros(); 20];
                store3(&mut w, 3, &l);
                assert_eq!(&w[3..11], &v[3..11]);
                assert!(w[..3]
                    .iter()
                    .chain(&w[11..])
                    .all(|x| *x == Vector3::zeros()));
                let pairs = load3_pairs(&v, 2);
                for s in 0..2 {
                    for a in 0..3 {
                        for n in 0..8 {
                            assert_eq!(pairs[s][a][n], v[2 + 2 * n + s][a]);
                        }
                    }
                }
                let mut w = vec![Vector3::zeros(); 20];
                store3_pairs(&mut w, 2, &pairs);
                assert_eq!(&w[2..18], &v[2..18]);
                let q: Vec<UnitQuaternion<f64>> = (0..10)
                    .map(|n| {
                        let n = n as f64;
                        UnitQuaternion::new_unchecked(Quaternion::new(
                            n,
                            10.0 + n,
                            20.0 + n,
                            30.0 + n,
                        ))
                    })
                    .collect();
                let l = load_quat(&q, 1);
                for n in 0..8 {
                    let e = q[1 + n];
                    assert_eq!([l[0][n], l[1][n], l[2][n], l[3][n]], [e.w, e.i, e.j, e.k]);
                }
                let mut r = vec![UnitQuaternion::identity(); 10];
                store_quat(&mut r, 1, &l);
                assert_eq!(&r[1..9], &q[1..9]);
                assert_eq!(r[0], UnitQuaternion::identity());
                assert_eq!(r[9], UnitQuaternion::identity());
            }
        }
    };
}

/// The transposes this CPU runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// [`avx512`].
    Avx512,
    /// [`avx2`].
    Avx2,
}

/// The widest transposes this CPU runs — those of the width the lane kernels run at
/// ([`super::simd`]); `None`: element by element.
#[inline]
pub fn isa() -> Option<Isa> {
    match super::simd::simd_level() {
        Simd::Avx512 => Some(Isa::Avx512),
        Simd::Avx2 => Some(Isa::Avx2),
        Simd::Baseline => None,
    }
}

#[cfg(target_arch = "x86_64")]
pub mod avx512 {
    use super::Lanes;
    use nalgebra::{UnitQuaternion, Vector3};
    use std::arch::x86_64::*;

    /// Whether this CPU runs the functions below (the tests' check; the DEM asks
    /// [`super::isa`]).
    #[cfg(test)]
    pub fn available() -> bool {
        std::arch::is_x86_feature_detected!("avx512f")
    }

    #[inline(always)]
    fn idx(a: [i64; 8]) -> __m512i {
        // SAFETY: both are 64 plain bytes.
        unsafe { std::mem::transmute::<[i64; 8], __m512i>(a) }
    }

    /// Lane n of the result: lane i[n] of a (0–7) or of b (8–15).
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn p(a: __m512d, i: [i64; 8], b: __m512d) -> __m512d {
        _mm512_permutex2var_pd(a, idx(i), b)
    }

    #[inline]
    #[target_feature(enable = "avx512f")]
    fn to_lanes(v: __m512d) -> Lanes {
        let mut out = [0.0; 8];
        // SAFETY: `out` holds eight f64.
        unsafe { _mm512_storeu_pd(out.as_mut_ptr(), v) };
        out
    }

    #[inline]
    #[target_feature(enable = "avx512f")]
    fn from_lanes(l: &Lanes) -> __m512d {
        // SAFETY: `l` holds eight f64.
        unsafe { _mm512_loadu_pd(l.as_ptr()) }
    }

    /// Permute tables of a 3-way transpose: output m = p(p(u, first[m], v), second[m], w).
    struct Transpose3 {
        first: [[i64; 8]; 3],
        second: [[i64; 8]; 3],
    }

    /// (a, b, c) = 24 values x0 y0 z0 x1 … → (x, y, z) lanes. (0 marks a lane the second
    /// permute overwrites.)
    const DEINTERLEAVE: Transpose3 = Transpose3 {
        first: [
            [0, 3, 6, 9, 12, 15, 0, 0],
            [1, 4, 7, 10, 13, 0, 0, 0],
            [2, 5, 8, 11, 14, 0, 0, 0],
        ],
        second: [
            [0, 1, 2, 3, 4, 5, 10, 13],
            [0, 1, 2, 3, 4, 8, 11, 14],
            [0, 1, 2, 3, 4, 9, 12, 15],
        ],
    };

    /// The inverse: (x, y, z) lanes → (a, b, c).
    const INTERLEAVE: Transpose3 = Transpose3 {
        first: [
            [0, 8, 0, 1, 9, 0, 2, 10],
            [0, 3, 11, 0, 4, 12, 0, 5],
            [13, 0, 6, 14, 0, 7, 15, 0],
        ],
        second: [
            [0, 1, 8, 3, 4, 9, 6, 7],
            [10, 1, 2, 11, 4, 5, 12, 7],
            [0, 13, 2, 3, 14, 5, 6, 15],
        ],
    };

    #[inline]
    #[target_feature(enable = "avx512f")]
    fn transpose3(u: __m512d, v: __m512d, w: __m512d, t: &Transpose3) -> [__m512d; 3] {
        let out = |m: usize| p(p(u, t.first[m], v), t.second[m], w);
        [out(0), out(1), out(2)]
    }

    /// v[i..i + 8] as x, y, z lanes.
    ///
    /// # Safety
    /// Only on a CPU with AVX-512F ([`super::isa`] giving [`super::Isa::Avx512`]).
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub fn load3(v: &[Vector3<f64>], i: usize) -> [Lanes; 3] {
        let s = &v[i..i + 8];
        let p = s.as_ptr() as *const f64;
        // SAFETY: `s` is 8 contiguous Vector3<f64>, i.e. 24 f64 (nalgebra's storage is a
        // plain [f64; 3]).
        let (a, b, c) = unsafe {
            (
                _mm512_loadu_pd(p),
                _mm512_loadu_pd(p.add(8)),
                _mm512_loadu_pd(p.add(16)),
            )
        };
        let [x, y, z] = transpose3(a, b, c, &DEINTERLEAVE);
        [to_lanes(x), to_lanes(y), to_lanes(z)]
    }

    /// Writes x, y, z lanes to v[i..i + 8].
    ///
    /// # Safety
    /// Only on a CPU with AVX-512F ([`super::isa`] giving [`super::Isa::Avx512`]).
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub fn store3(v: &mut [Vector3<f64>], i: usize, l: &[Lanes; 3]) {
        let s = &mut v[i..i + 8];
        let p = s.as_mut_ptr() as *mut f64;
        let [x, y, z] = [0, 1, 2].map(|a| from_lanes(&l[a]));
        let [a, b, c] = transpose3(x, y, z, &INTERLEAVE);
        // SAFETY: as in `load3`.
        unsafe {
            _mm512_storeu_pd(p, a);
            _mm512_storeu_pd(p.add(8), b);
            _mm512_storeu_pd(p.add(16), c);
        }
    }

    /// v[k..k + 16] as two sets of lanes: the even vectors (first sphere of each of eight
    /// two-sphere bodies) and the odd ones (second sphere).
    ///
    /// # Safety
    /// Only on a CPU with AVX-512F ([`super::isa`] giving [`super::Isa::Avx512`]).
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub fn load3_pairs(v: &[Vector3<f64>], k: usize) -> [[Lanes; 3]; 2] {
        let (lo, hi) = (load3(v, k), load3(v, k + 8));
        let mut out = [[[0.0; 8]; 3]; 2];
        for a in 0..3 {
            let (l, h) = (from_lanes(&lo[a]), from_lanes(&hi[a]));
            out[0][a] = to_lanes(p(l, [0, 2, 4, 6, 8, 10, 12, 14], h));
            out[1][a] = to_lanes(p(l, [1, 3, 5, 7, 9, 11, 13, 15], h));
        }
        out
    }

    /// The inverse of [`load3_pairs`].
    ///
    /// # Safety
    /// Only on a CPU with AVX-512F ([`super::isa`] giving [`super::Isa::Avx512`]).
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub fn store3_pairs(v: &mut [Vector3<f64>], k: usize, l: &[[Lanes; 3]; 2]) {
        let (mut lo, mut hi) = ([[0.0; 8]; 3], [[0.0; 8]; 3]);
        for a in 0..3 {
            let (e, o) = (from_lanes(&l[0][a]), from_lanes(&l[1][a]));
            lo[a] = to_lanes(p(e, [0, 8, 1, 9, 2, 10, 3, 11], o));
            hi[a] = to_lanes(p(e, [4, 12, 5, 13, 6, 14, 7, 15], o));
        }
        store3(v, k, &lo);
        store3(v, k + 8, &hi);
    }

    /// q[i..i + 8] as (w, i, j, k) lanes.
    ///
    /// # Safety
    /// Only on a CPU with AVX-512F ([`super::isa`] giving [`super::Isa::Avx512`]).
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub fn load_quat(q: &[UnitQuaternion<f64>], i: usize) -> [Lanes; 4] {
        let s = &q[i..i + 8];
        let ptr = s.as_ptr() as *const f64;
        // SAFETY: 8 contiguous UnitQuaternion<f64>, each four f64 stored (i, j, k, w).
        let r = unsafe {
            [
                _mm512_loadu_pd(ptr),
                _mm512_loadu_pd(ptr.add(8)),
                _mm512_loadu_pd(ptr.add(16)),
                _mm512_loadu_pd(ptr.add(24)),
            ]
        };
        let mut out = [[0.0; 8]; 4];
        // Output order (w, i, j, k); stored order (i, j, k, w).
        for (o, m) in [3i64, 0, 1, 2].into_iter().enumerate() {
            let pick = [m, m + 4, 8 + m, 12 + m, 0, 0, 0, 0];
            let (ab, cd) = (p(r[0], pick, r[1]), p(r[2], pick, r[3]));
            out[o] = to_lanes(p(ab, [0, 1, 2, 3, 8, 9, 10, 11], cd));
        }
        out
    }

    /// Writes (w, i, j, k) lanes to q[i..i + 8].
    ///
    /// # Safety
    /// Only on a CPU with AVX-512F ([`super::isa`] giving [`super::Isa::Avx512`]).
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub fn store_quat(q: &mut [UnitQuaternion<f64>], i: usize, l: &[Lanes; 4]) {
        let s = &mut q[i..i + 8];
        let ptr = s.as_mut_ptr() as *mut f64;
        let (w, qi, qj, qk) = (
            from_lanes(&l[0]),
            from_lanes(&l[1]),
            from_lanes(&l[2]),
            from_lanes(&l[3]),
        );
        let mut out = [_mm512_setzero_pd(); 4];
        for (h, pick) in [[0, 8, 1, 9, 2, 10, 3, 11], [4, 12, 5, 13, 6, 14, 7, 15]]
            .into_iter()
            .enumerate()
        {
            let (ij, kw) = (p(qi, pick, qj), p(qk, pick, w));
            out[2 * h] = p(ij, [0, 1, 8, 9, 2, 3, 10, 11], kw);
            out[2 * h + 1] = p(ij, [4, 5, 12, 13, 6, 7, 14, 15], kw);
        }
        // SAFETY: as in `load_quat`.
        unsafe {
            _mm512_storeu_pd(ptr, out[0]);
            _mm512_storeu_pd(ptr.add(8), out[1]);
            _mm512_storeu_pd(ptr.add(16), out[2]);
            _mm512_storeu_pd(ptr.add(24), out[3]);
        }
    }

    #[cfg(test)]
    mod tests {
        transposes_test!();
    }
}

#[cfg(target_arch = "x86_64")]
pub mod avx2 {
    //! The transposes of [`super::avx512`] in 256-bit registers: each eight lanes are two
    //! halves of four, and four `Vector3` (12 values) go through 3 registers.
    use super::Lanes;
    use nalgebra::{UnitQuaternion, Vector3};
    use std::arch::x86_64::*;

    /// Whether this CPU runs the functions below (the tests' check; the DEM asks
    /// [`super::isa`]).
    #[cfg(test)]
    pub fn available() -> bool {
        std::arch::is_x86_feature_detected!("avx2")
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    fn to_lanes(lo: __m256d, hi: __m256d) -> Lanes {
        let mut out = [0.0; 8];
        // SAFETY: `out` holds eight f64.
        unsafe {
            _mm256_storeu_pd(out.as_mut_ptr(), lo);
            _mm256_storeu_pd(out.as_mut_ptr().add(4), hi);
        }
        out
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    fn from_lanes(l: &Lanes) -> [__m256d; 2] {
        // SAFETY: `l` holds eight f64.
        unsafe {
            [
                _mm256_loadu_pd(l.as_ptr()),
                _mm256_loadu_pd(l.as_ptr().add(4)),
            ]
        }
    }

    /// x0 y0 z0 x1 | y1 z1 x2 y2 | z2 x3 y3 z3 → x, y, z of the four.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn deinterleave4(a: __m256d, b: __m256d, c: __m256d) -> [__m256d; 3] {
        let m1 = _mm256_blend_pd(a, b, 0b1100); // x0 y0 x2 y2
        let m2 = _mm256_permute2f128_pd(a, c, 0x21); // z0 x1 z2 x3
        let m3 = _mm256_blend_pd(b, c, 0b1100); // y1 z1 y3 z3
        [
            _mm256_shuffle_pd(m1, m2, 0b1010),
            _mm256_shuffle_pd(m1, m3, 0b0101),
            _mm256_shuffle_pd(m2, m3, 0b1010),
        ]
    }

    /// The inverse of [`deinterleave4`].
    #[inline]
    #[target_feature(enable = "avx2")]
    fn interleave4(x: __m256d, y: __m256d, z: __m256d) -> [__m256d; 3] {
        let m1 = _mm256_shuffle_pd(x, y, 0b0000); // x0 y0 x2 y2
        let m2 = _mm256_shuffle_pd(z, x, 0b1010); // z0 x1 z2 x3
        let m3 = _mm256_shuffle_pd(y, z, 0b1111); // y1 z1 y3 z3
        [
            _mm256_permute2f128_pd(m1, m2, 0x20),
            _mm256_blend_pd(m3, m1, 0b1100),
            _mm256_permute2f128_pd(m2, m3, 0x31),
        ]
    }

    /// v[i..i + 8] as x, y, z lanes.
    ///
    /// # Safety
    /// Only on a CPU with AVX2 ([`super::isa`] giving [`super::Isa::Avx2`]).
    #[inline]
    #[target_feature(enable = "avx2")]
    pub fn load3(v: &[Vector3<f64>], i: usize) -> [Lanes; 3] {
        let s = &v[i..i + 8];
        let p = s.as_ptr() as *const f64;
        // SAFETY: `s` is 8 contiguous Vector3<f64>, i.e. 24 f64 (nalgebra's storage is a
        // plain [f64; 3]).
        let r: [__m256d; 6] = std::array::from_fn(|n| unsafe { _mm256_loadu_pd(p.add(4 * n)) });
        let lo = deinterleave4(r[0], r[1], r[2]);
        let hi = deinterleave4(r[3], r[4], r[5]);
        std::array::from_fn(|a| to_lanes(lo[a], hi[a]))
    }

    /// Writes x, y, z lanes to v[i..i + 8].
    ///
    /// # Safety
    /// Only on a CPU with AVX2 ([`super::isa`] giving [`super::Isa::Avx2`]).
    #[inline]
    #[target_feature(enable = "avx2")]
    pub fn store3(v: &mut [Vector3<f64>], i: usize, l: &[Lanes; 3]) {
        let s = &mut v[i..i + 8];
        let p = s.as_mut_ptr() as *mut f64;
        let [x, y, z] = [0, 1, 2].map(|a| from_lanes(&l[a]));
        let lo = interleave4(x[0], y[0], z[0]);
        let hi = interleave4(x[1], y[1], z[1]);
        // SAFETY: as in `load3`.
        unsafe {
            _mm256_storeu_pd(p, lo[0]);
            _mm256_storeu_pd(p.add(4), lo[1]);
            _mm256_storeu_pd(p.add(8), lo[2]);
            _mm256_storeu_pd(p.add(12), hi[0]);
            _mm256_storeu_pd(p.add(16), hi[1]);
            _mm256_storeu_pd(p.add(20), hi[2]);
        }
    }

    /// v[k..k + 16] as two sets of lanes: the even vectors (first sphere of each of eight
    /// two-sphere bodies) and the odd ones (second sphere).
    ///
    /// # Safety
    /// Only on a CPU with AVX2 ([`super::isa`] giving [`super::Isa::Avx2`]).
    #[inline]
    #[target_feature(enable = "avx2")]
    pub fn load3_pairs(v: &[Vector3<f64>], k: usize) -> [[Lanes; 3]; 2] {
        let (lo, hi) = (load3(v, k), load3(v, k + 8));
        let mut out = [[[0.0; 8]; 3]; 2];
        for a in 0..3 {
            // Four vectors [v0 v1 v2 v3], [v4 … v7] → [v0 v2 v4 v6] and [v1 v3 v5 v7].
            let split = |l: &Lanes| {
                let [u, w] = from_lanes(l);
                (
                    _mm256_permute4x64_pd(_mm256_unpacklo_pd(u, w), 0xD8),
                    _mm256_permute4x64_pd(_mm256_unpackhi_pd(u, w), 0xD8),
                )
            };
            let ((e0, o0), (e1, o1)) = (split(&lo[a]), split(&hi[a]));
            out[0][a] = to_lanes(e0, e1);
            out[1][a] = to_lanes(o0, o1);
        }
        out
    }

    /// The inverse of [`load3_pairs`].
    ///
    /// # Safety
    /// Only on a CPU with AVX2 ([`super::isa`] giving [`super::Isa::Avx2`]).
    #[inline]
    #[target_feature(enable = "avx2")]
    pub fn store3_pairs(v: &mut [Vector3<f64>], k: usize, l: &[[Lanes; 3]; 2]) {
        let (mut lo, mut hi) = ([[0.0; 8]; 3], [[0.0; 8]; 3]);
        for a in 0..3 {
            let ([e0, e1], [o0, o1]) = (from_lanes(&l[0][a]), from_lanes(&l[1][a]));
            // Four even and four odd → [e0 o0 e1 o1], [e2 o2 e3 o3].
            let merge = |e: __m256d, o: __m256d| {
                let (ep, op) = (
                    _mm256_permute4x64_pd(e, 0xD8),
                    _mm256_permute4x64_pd(o, 0xD8),
                );
                to_lanes(_mm256_unpacklo_pd(ep, op), _mm256_unpackhi_pd(ep, op))
            };
            lo[a] = merge(e0, o0);
            hi[a] = merge(e1, o1);
        }
        store3(v, k, &lo);
        store3(v, k + 8, &hi);
    }

    /// q[i..i + 8] as (w, i, j, k) lanes.
    ///
    /// # Safety
    /// Only on a CPU with AVX2 ([`super::isa`] giving [`super::Isa::Avx2`]).
    #[inline]
    #[target_feature(enable = "avx2")]
    pub fn load_quat(q: &[UnitQuaternion<f64>], i: usize) -> [Lanes; 4] {
        let s = &q[i..i + 8];
        let ptr = s.as_ptr() as *const f64;
        // Four quaternions stored (i, j, k, w) → their w, i, j, k.
        let four = |n0: usize| {
            // SAFETY: 8 contiguous UnitQuaternion<f64>, each four f64 stored (i, j, k, w).
            let r: [__m256d; 4] =
                std::array::from_fn(|n| unsafe { _mm256_loadu_pd(ptr.add(4 * (n0 + n))) });
            let (t0, t1) = (
                _mm256_unpacklo_pd(r[0], r[1]),
                _mm256_unpackhi_pd(r[0], r[1]),
            );
            let (t2, t3) = (
                _mm256_unpacklo_pd(r[2], r[3]),
                _mm256_unpackhi_pd(r[2], r[3]),
            );
            [
                _mm256_permute2f128_pd(t1, t3, 0x31),
                _mm256_permute2f128_pd(t0, t2, 0x20),
                _mm256_permute2f128_pd(t1, t3, 0x20),
                _mm256_permute2f128_pd(t0, t2, 0x31),
            ]
        };
        let (lo, hi) = (four(0), four(4));
        std::array::from_fn(|c| to_lanes(lo[c], hi[c]))
    }

    /// Writes (w, i, j, k) lanes to q[i..i + 8].
    ///
    /// # Safety
    /// Only on a CPU with AVX2 ([`super::isa`] giving [`super::Isa::Avx2`]).
    #[inline]
    #[target_feature(enable = "avx2")]
    pub fn store_quat(q: &mut [UnitQuaternion<f64>], i: usize, l: &[Lanes; 4]) {
        let s = &mut q[i..i + 8];
        let ptr = s.as_mut_ptr() as *mut f64;
        let [w, qi, qj, qk] = [0, 1, 2, 3].map(|c| from_lanes(&l[c]));
        for h in 0..2 {
            let (t0, t2) = (
                _mm256_permute2f128_pd(qi[h], qk[h], 0x20),
                _mm256_permute2f128_pd(qi[h], qk[h], 0x31),
            );
            let (t1, t3) = (
                _mm256_permute2f128_pd(qj[h], w[h], 0x20),
                _mm256_permute2f128_pd(qj[h], w[h], 0x31),
            );
            let rows = [
                _mm256_unpacklo_pd(t0, t1),
                _mm256_unpackhi_pd(t0, t1),
                _mm256_unpacklo_pd(t2, t3),
                _mm256_unpackhi_pd(t2, t3),
            ];
            // SAFETY: as in `load_quat`.
            unsafe {
                let at = ptr.add(16 * h);
                _mm256_storeu_pd(at, rows[0]);
                _mm256_storeu_pd(at.add(4), rows[1]);
                _mm256_storeu_pd(at.add(8), rows[2]);
                _mm256_storeu_pd(at.add(12), rows[3]);
            }
        }
    }

    #[cfg(test)]
    mod tests {
        transposes_test!();
    }
}
