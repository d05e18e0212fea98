//! `|x|^α` and `ln|x|` for the power-law dissipation (`docs/model.md`, "Dissipation laws"):
//! a branch-free, table-free evaluation that the compiler vectorises over a batch of beads
//! ([`Pow::pow_batch`], [`Pow::pow_ln_batch`]), with a scalar form for single values.
//!
//! `x^α = exp(α ln x)` with both halves in extra precision, so that the result stays within
//! 4 ulp of the correctly rounded power over the whole range (`x` from the smallest subnormal
//! to 1e300, α in (0, 5]; measured: 1 ulp):
//!
//! - `ln x = k ln2 + ln z` with `z ∈ [√½, √2)` taken from the bit pattern (subnormals scaled by
//!   2⁶⁴ first), `ln z = 2 atanh(f)`, `f = (z − 1)/(z + 1)`, as a double-double: `2f` with its
//!   division remainder, plus the odd series `2f³/3 + 2f⁵/5 + …` (Taylor to f²¹).
//! - `y = α ln x` as a double-double (exact products by fused multiply-adds).
//! - `exp y = 2ⁿ exp r`, Cody–Waite reduction `r = y − n ln2` (`|r| ≤ ln2/2`), Taylor to r¹³,
//!   both polynomials by Estrin's scheme, and the scale applied in two halves so that
//!   subnormal results round once.
//!
//! The kernel needs a fused multiply-add: on x86-64 it runs with AVX-512 (8 lanes) or AVX2 and
//! FMA (4 lanes) when the CPU has them (detected once per [`Pow`]; the same bits either way,
//! every operation being the same IEEE operation per lane), elsewhere when the target has FMA
//! (aarch64). Without FMA, and for α above [`FAST_ALPHA_MAX`], `|x|^α` is `(α ln|x|).exp()` by
//! the standard library (measured on x86-64: an SSE2 kernel with Dekker products instead of FMA
//! is 3× slower than the standard library; 2 lanes do not pay for twice the work). Measured on the benchmark scene's right-hand side (Xeon with AVX-512):
//! 11.6 ns per bead with the standard library's power, 10.1 with AVX2, 8.4 with AVX-512.
//! `x = 0` gives 0 (and ln = −∞); an infinite or NaN `x` gives itself.

/// Largest α of the fast path (beyond it, `(α ln|x|).exp()`: the results overflow or
/// underflow for all but `|x|` within a hair of 1).
pub const FAST_ALPHA_MAX: f64 = 1000.0;

const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000); // 32 significant bits
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76); // ln 2 − LN2_HI
const INV_LN2: f64 = std::f64::consts::LOG2_E;
/// Rounds to an integer when added and subtracted (1.5 · 2⁵², for |n| < 2⁵¹).
const SHIFT: f64 = 6_755_399_441_055_744.0;
const TWO64: f64 = 18_446_744_073_709_551_616.0;
const SQRT_HALF_BITS: u64 = 0x3fe6_a09e_667f_3bcd;
const ONE_BITS: u64 = 0x3ff0_0000_0000_0000;
const EXP_MASK: u64 = 0xfff0_0000_0000_0000;
/// `ln x` clamp of the exponential: below, the result is 0; above, infinite.
const Y_MIN: f64 = -748.5;
const Y_MAX: f64 = 710.5;
/// Bias of n (n ∈ [−1080, 1025] after the clamp) so that it stays non-negative.
const N_BIAS: u64 = 1080;

/// The odd series of `ln z = 2 atanh f`: `2/(2j + 1)` for j = 1..=10 (the next term is below
/// 1e-18 of ln z for |f| ≤ 3 − 2√2).
const LN_SERIES: [f64; 10] = [
    2.0 / 3.0,
    2.0 / 5.0,
    2.0 / 7.0,
    2.0 / 9.0,
    2.0 / 11.0,
    2.0 / 13.0,
    2.0 / 15.0,
    2.0 / 17.0,
    2.0 / 19.0,
    2.0 / 21.0,
];

/// `1/j!` for j = 2..=13.
const EXP_SERIES: [f64; 12] = [
    1.0 / 2.0,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5040.0,
    1.0 / 40320.0,
    1.0 / 362_880.0,
    1.0 / 3_628_800.0,
    1.0 / 39_916_800.0,
    1.0 / 479_001_600.0,
    1.0 / 6_227_020_800.0,
];

/// `x^α` for one exponent α.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pow {
    alpha: f64,
    /// Which evaluation runs: the vectorised kernel (and on which instruction set) or the
    /// standard library's.
    kernel: Kernel,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kernel {
    /// `(α ln x).exp()`.
    Std,
    /// The kernel, compiled for the target (which has FMA).
    Target,
    /// The kernel with AVX2 and FMA, detected at run time (x86-64).
    Avx2,
    /// The kernel with AVX-512 (8 lanes), detected at run time (x86-64).
    Avx512,
}

/// `Σ c_j x^j` for 10 coefficients by Estrin's scheme (pairs `c_2i + c_2i+1 x`, then pairs
/// of pairs with x², …): a dependency chain of 4 operations instead of Horner's 9, so that the
/// lanes' latencies overlap.
#[inline(always)]
fn estrin10(x: f64, c: &[f64; 10]) -> f64 {
    let (x2, p) = (x * x, |i: usize| c[i + 1].mul_add(x, c[i]));
    let x4 = x2 * x2;
    let (a, b) = (p(2).mul_add(x2, p(0)), p(6).mul_add(x2, p(4)));
    p(8).mul_add(x4 * x4, b.mul_add(x4, a))
}

/// [`estrin10`] for 12 coefficients.
#[inline(always)]
fn estrin12(x: f64, c: &[f64; 12]) -> f64 {
    let (x2, p) = (x * x, |i: usize| c[i + 1].mul_add(x, c[i]));
    let x4 = x2 * x2;
    let (a, b, d) = (
        p(2).mul_add(x2, p(0)),
        p(6).mul_add(x2, p(4)),
        p(10).mul_add(x2, p(8)),
    );
    d.mul_add(x4 * x4, b.mul_add(x4, a))
}

impl Pow {
    /// `|x|^α` on the fastest kernel the build or the CPU offers (the target's FMA, else
    /// AVX-512, else AVX2 with FMA), or the standard library's power without one and for α
    /// outside (0, [`FAST_ALPHA_MAX`]].
    pub fn new(alpha: f64) -> Self {
        let kernel = if !(alpha > 0.0 && alpha <= FAST_ALPHA_MAX) {
            Kernel::Std
        } else if cfg!(target_feature = "fma") {
            Kernel::Target
        } else if avx512() {
            Kernel::Avx512
        } else if avx2_fma() {
            Kernel::Avx2
        } else {
            Kernel::Std
        };
        Pow { alpha, kernel }
    }

    /// The exponent α.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// Whether batches run on the vectorised kernel (false: the standard library's
    /// `(α ln|x|).exp()`, on a CPU without FMA or for α outside (0, [`FAST_ALPHA_MAX`]]). The
    /// two agree within a few ulp, so simulations agree at the rounding level, not bitwise.
    pub fn is_vectorised(&self) -> bool {
        self.kernel != Kernel::Std
    }

    /// `(|x|^α, ln|x|)` for one lane: the whole computation without a branch.
    #[inline(always)]
    fn lane(&self, x: f64) -> (f64, f64) {
        let ax = x.abs();
        // ln: exponent and mantissa z ∈ [√½, √2) from the bits (subnormals scaled first).
        let sub = ax < f64::MIN_POSITIVE;
        let xs = if sub { ax * TWO64 } else { ax };
        let k_adj = if sub { 64.0 } else { 0.0 };
        let ix = xs.to_bits();
        let t = ix.wrapping_add(ONE_BITS - SQRT_HALF_BITS);
        let kb = t >> 52; // k + 1023, in [1, 2047] for a normal xs
        let z = f64::from_bits(ix.wrapping_sub(t & EXP_MASK).wrapping_add(ONE_BITS));
        let k =
            f64::from_bits(kb | 0x4330_0000_0000_0000) - (4_503_599_627_370_496.0 + 1023.0) - k_adj;
        // f = (z − 1)/(z + 1) as f + f_lo: z − 1 is exact, z + 1 = den + den_lo, and f_lo
        // holds the exact remainder of f (one division).
        let num = z - 1.0;
        let den = 1.0 + z;
        let den_lo = z - (den - 1.0);
        let inv = 1.0 / den;
        let f = num * inv;
        let f_lo = (f.mul_add(-den, num) - f * den_lo) * inv;
        let s = f * f;
        let tail = f * s * estrin10(s, &LN_SERIES);
        // ln x = k ln2 + 2f + (2 f_lo + tail), normalised to l_hi + l_lo.
        let a = k * LN2_HI;
        let b = 2.0 * f;
        let hi = a + b;
        let bb = hi - a;
        let err = (a - (hi - bb)) + (b - bb);
        let lo = err + (k * LN2_LO + (2.0 * f_lo + tail));
        let l_hi = hi + lo;
        let l_lo = lo - (l_hi - hi);
        // y = α ln x, a double-double.
        let y_hi = self.alpha * l_hi;
        let y_lo = self.alpha.mul_add(l_lo, self.alpha.mul_add(l_hi, -y_hi));
        // exp y = 2ⁿ exp r.
        let yc = y_hi.clamp(Y_MIN, Y_MAX);
        let kn = yc.mul_add(INV_LN2, SHIFT);
        let nf = kn - SHIFT;
        let r = ((-nf).mul_add(LN2_HI, yc) + (-nf).mul_add(LN2_LO, y_lo)).clamp(-1.0, 1.0);
        let er = r.mul_add(r.mul_add(estrin12(r, &EXP_SERIES), 1.0), 1.0);
        let nb = kn
            .to_bits()
            .wrapping_sub(SHIFT.to_bits())
            .wrapping_add(N_BIAS);
        let n1 = nb >> 1;
        let s1 = f64::from_bits((n1 + 1023 - N_BIAS / 2) << 52);
        let s2 = f64::from_bits((nb - n1 + 1023 - N_BIAS / 2) << 52);
        let pw = er * s1 * s2;
        // 0 → (0, −∞); ∞ and NaN → themselves.
        let finite = ax < f64::INFINITY;
        let pw = if ax == 0.0 {
            0.0
        } else if finite {
            pw
        } else {
            ax
        };
        let ln = if ax == 0.0 {
            f64::NEG_INFINITY
        } else if finite {
            l_hi
        } else {
            ax
        };
        (pw, ln)
    }

    /// `(|x|^α, ln|x|)` by the standard library, beyond the fast path's α.
    fn slow(&self, x: f64) -> (f64, f64) {
        let ln = x.abs().ln();
        let pw = if x == 0.0 {
            0.0
        } else {
            (self.alpha * ln).exp()
        };
        (pw, ln)
    }

    /// `|x|^α` (0 at x = 0).
    #[inline]
    pub fn pow(&self, x: f64) -> f64 {
        self.pow_ln(x).0
    }

    /// `(|x|^α, ln|x|)` (`(0, −∞)` at x = 0): the kernel where the target has FMA, else the
    /// standard library's (a lone kernel evaluation behind the run-time dispatch costs twice
    /// as much: measured 17 ns against 9), within a few ulp of the batches.
    #[inline]
    pub fn pow_ln(&self, x: f64) -> (f64, f64) {
        match self.kernel {
            Kernel::Target => self.lane(x),
            Kernel::Std | Kernel::Avx2 | Kernel::Avx512 => self.slow(x),
        }
    }

    /// `out[i] = |x[i]|^α` over `x`'s length (at most `out`'s).
    #[inline]
    pub fn pow_batch(&self, x: &[f64], out: &mut [f64]) {
        self.dispatch::<false>(x, out, &mut []);
    }

    /// `pw[i] = |x[i]|^α` and `ln[i] = ln|x[i]|` over `x`'s length (at most the outputs').
    #[inline]
    pub fn pow_ln_batch(&self, x: &[f64], pw: &mut [f64], ln: &mut [f64]) {
        self.dispatch::<true>(x, pw, ln);
    }

    #[inline(always)]
    fn dispatch<const LN: bool>(&self, x: &[f64], pw: &mut [f64], ln: &mut [f64]) {
        match self.kernel {
            Kernel::Std => {
                for (i, &xi) in x.iter().enumerate() {
                    let (p, l) = self.slow(xi);
                    pw[i] = p;
                    if LN {
                        ln[i] = l;
                    }
                }
            }
            Kernel::Target => self.batch::<LN>(x, pw, ln),
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the CPU has AVX2 and FMA (`Kernel::Avx2` is chosen only then).
            Kernel::Avx2 => unsafe { self.batch_avx2::<LN>(x, pw, ln) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the CPU has AVX-512F (`Kernel::Avx512` is chosen only then).
            Kernel::Avx512 => unsafe { self.batch_avx512::<LN>(x, pw, ln) },
            #[cfg(not(target_arch = "x86_64"))]
            Kernel::Avx2 | Kernel::Avx512 => unreachable!(),
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn batch_avx2<const LN: bool>(&self, x: &[f64], pw: &mut [f64], ln: &mut [f64]) {
        self.batch::<LN>(x, pw, ln);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx2,fma")]
    unsafe fn batch_avx512<const LN: bool>(&self, x: &[f64], pw: &mut [f64], ln: &mut [f64]) {
        self.batch::<LN>(x, pw, ln);
    }

    #[inline(always)]
    fn batch<const LN: bool>(&self, x: &[f64], pw: &mut [f64], ln: &mut [f64]) {
        let pw = &mut pw[..x.len()];
        if LN {
            let ln = &mut ln[..x.len()];
            for ((&xi, p), l) in x.iter().zip(pw.iter_mut()).zip(ln.iter_mut()) {
                (*p, *l) = self.lane(xi);
            }
        } else {
            for (&xi, p) in x.iter().zip(pw.iter_mut()) {
                *p = self.lane(xi).0;
            }
        }
    }
}

/// Whether the CPU has AVX-512F, AVX2 and FMA (x86-64, detected at run time).
fn avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f") && avx2_fma()
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether the CPU has AVX2 and FMA (x86-64, detected at run time).
fn avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Distance in units in the last place between two non-negative doubles (through their
    /// bit patterns, which order them; subnormals included).
    fn ulps(a: f64, b: f64) -> u64 {
        assert!(a >= 0.0 && b >= 0.0, "{a} {b}");
        a.to_bits().abs_diff(b.to_bits())
    }

    /// The batches (with and without ln; the scalar too where it is the kernel) against `powf`,
    /// within 4 ulp, and `ln`
    /// against `f64::ln` within 2 ulp (through their magnitudes). (Without FMA the power is
    /// the standard library's `(α ln x).exp()` itself: nothing to check.)
    fn check(x: f64, alpha: f64) {
        let pw = Pow::new(alpha);
        if pw.kernel == Kernel::Std {
            return;
        }
        let want = x.abs().powf(alpha);
        let (mut b, mut bl, mut b2) = ([0.0; 3], [0.0; 3], [0.0; 3]);
        let xs = [x, -x, 0.0];
        pw.pow_ln_batch(&xs, &mut b, &mut bl);
        pw.pow_batch(&xs, &mut b2);
        let (got, ln) = (b[0], bl[0]);
        assert!(
            ulps(got, want) <= 4,
            "{x:e}^{alpha}: {got:e} vs {want:e} ({} ulp)",
            ulps(got, want)
        );
        let want_ln = x.abs().ln();
        if want_ln.is_finite() && want_ln != 0.0 {
            let d = ulps(ln.abs(), want_ln.abs());
            assert!(
                d <= 2 && ln.signum() == want_ln.signum(),
                "ln {x:e}: {ln} vs {want_ln}"
            );
        }
        assert_eq!(b[1].to_bits(), got.to_bits(), "batch −{x:e}^{alpha}");
        assert_eq!(b2[..2], b[..2]);
        assert_eq!((b[2], b2[2], bl[2]), (0.0, 0.0, f64::NEG_INFINITY));
        if pw.kernel == Kernel::Target {
            assert_eq!(pw.pow_ln(x), (got, ln), "scalar {x:e}^{alpha}");
        }
    }

    #[test]
    fn edge_values() {
        let tiny = f64::from_bits(1);
        let xs = [
            tiny,
            2.0 * tiny,
            3.0 * tiny,
            f64::MIN_POSITIVE,
            f64::MIN_POSITIVE * (1.0 - f64::EPSILON),
            f64::MIN_POSITIVE * (1.0 + f64::EPSILON),
            1e-300,
            1e-200,
            1e-20,
            1e-8,
            0.5,
            std::f64::consts::FRAC_1_SQRT_2,
            f64::from_bits(SQRT_HALF_BITS - 1),
            f64::from_bits(SQRT_HALF_BITS + 1),
            1.0 - f64::EPSILON,
            1.0,
            1.0 + f64::EPSILON,
            std::f64::consts::SQRT_2,
            2.0,
            std::f64::consts::E,
            10.0,
            1e20,
            1e100,
            1e300,
        ];
        let alphas = [
            1e-12, 1e-3, 0.3, 0.5, 0.999, 1.0, 1.5, 1.74, 2.0, 2.5, 3.0, 4.99, 5.0,
        ];
        for &x in &xs {
            for &a in &alphas {
                check(x, a);
            }
        }
    }

    /// The AVX2 and AVX-512 batches give the same bits (where the CPU has both).
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn instruction_sets_agree() {
        if !avx512() {
            return;
        }
        let x: Vec<f64> = (0..1000)
            .map(|i| (i as f64 * 0.731).sin() * 1e-3 * i as f64)
            .collect();
        for alpha in [0.5, 1.74, 3.3] {
            let p = Pow::new(alpha);
            let (mut a, mut b) = (vec![0.0; x.len()], vec![0.0; x.len()]);
            let (mut la, mut lb) = (vec![0.0; x.len()], vec![0.0; x.len()]);
            // SAFETY: the CPU has both (checked above).
            unsafe {
                p.batch_avx2::<true>(&x, &mut a, &mut la);
                p.batch_avx512::<true>(&x, &mut b, &mut lb);
            }
            assert!(a.iter().zip(&b).all(|(a, b)| a.to_bits() == b.to_bits()));
            assert!(la.iter().zip(&lb).all(|(a, b)| a.to_bits() == b.to_bits()));
        }
    }

    #[test]
    fn non_finite_and_zero() {
        for a in [0.5, 1.74, 5.0, 1e6] {
            let p = Pow::new(a);
            assert_eq!(p.pow(0.0), 0.0);
            assert_eq!(p.pow(-0.0), 0.0);
            assert_eq!(p.pow(f64::INFINITY), f64::INFINITY);
            assert_eq!(p.pow(f64::NEG_INFINITY), f64::INFINITY);
            assert!(p.pow(f64::NAN).is_nan());
            let (mut out, mut ln) = ([0.0; 2], [0.0; 2]);
            p.pow_ln_batch(&[f64::NAN, f64::INFINITY], &mut out, &mut ln);
            assert!(out[0].is_nan() && ln[0].is_nan());
            assert_eq!((out[1], ln[1]), (f64::INFINITY, f64::INFINITY));
            // Finite inputs never give NaN, whatever α.
            for x in [f64::MAX, 1e-310, 1.0, 0.9999999] {
                let y = p.pow(x);
                assert!(!y.is_nan(), "{x}^{a}");
                assert_eq!(y.is_finite(), x.powf(a).is_finite(), "{x}^{a}");
            }
        }
    }

    /// Results overflow and underflow where `powf`'s do (within 4 ulp of the boundary).
    #[test]
    fn overflow_and_underflow() {
        for a in [2.0, 3.0, 5.0] {
            for x in [1e300, 1e200, 1e150, 1e-65, 1e-100, 1e-150, 1e-160, 1e-200] {
                check(x, a);
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]

        /// Random magnitudes, log-uniform from the smallest subnormal to 1e300.
        #[test]
        fn matches_powf(e in -1074.0f64..996.6, frac in 0.0f64..1.0, alpha in 1e-6f64..5.0) {
            check((e * std::f64::consts::LN_2).exp() * (1.0 + frac), alpha);
        }

        /// The range a simulation meets: relative rates from 1e-12 to 10 mm/ms, the fit's α.
        #[test]
        fn matches_powf_in_the_chain(x in 1e-12f64..10.0, alpha in 0.2f64..5.0) {
            check(x, alpha);
        }

        /// Random bit patterns of positive doubles (subnormals included).
        #[test]
        fn matches_powf_on_bit_patterns(bits in 1u64..0x7fe0_0000_0000_0000, alpha in 0.01f64..5.0) {
            let x = f64::from_bits(bits);
            if x <= 1e300 {
                check(x, alpha);
            }
        }
    }
}
