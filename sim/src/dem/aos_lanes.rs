//! AVX-512 transposes between the DEM's arrays of `Vector3`/`UnitQuaternion` (x y z x y z …)
//! and the lane arrays of its SIMD kernels (eight x, eight y, eight z). Element by element the
//! copy in and out of a block of eight bodies cost more than the kernel itself (for duos, a
//! fifth of the whole step); in registers it is a few permutes per array. Pure data movement:
//! the bits are those of the element-by-element copy.

#[cfg(target_arch = "x86_64")]
pub use avx512::*;

/// Eight values, one per lane.
pub type Lanes = [f64; 8];

/// The lanes `f(0) … f(7)`: one operation over the eight lanes, written so the compiler
/// emits it as one vector instruction.
#[inline(always)]
pub fn lanes(f: impl Fn(usize) -> f64) -> Lanes {
    std::array::from_fn(f)
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::Lanes;
    use nalgebra::{UnitQuaternion, Vector3};
    use std::arch::x86_64::*;

    /// Whether this CPU runs the functions below.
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
    /// Only on a CPU with AVX-512F ([`available`]).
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
    /// Only on a CPU with AVX-512F ([`available`]).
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
    /// Only on a CPU with AVX-512F ([`available`]).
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
    /// Only on a CPU with AVX-512F ([`available`]).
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
    /// Only on a CPU with AVX-512F ([`available`]).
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
    /// Only on a CPU with AVX-512F ([`available`]).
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
            // SAFETY: the CPU has AVX-512F (checked above).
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
    }
}
