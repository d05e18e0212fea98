//! Convergence diagnostics of a set of chains, as Stan and ArviZ compute them (Vehtari,
//! Gelman, Simpson, Carpenter & Bürkner 2021, "Rank-normalization, folding, and localization"):
//! the rank-normalised split R̂ ([`rhat`]: the larger of the bulk's and the folded draws'), the
//! bulk and tail effective sample sizes ([`ess_bulk`], [`ess_tail`]; Geyer's initial monotone
//! sequence over the split chains' combined autocorrelation), and E-BFMI ([`e_bfmi`]).
//!
//! Usual thresholds ([`RHAT_MAX`], [`ESS_MIN_PER_CHAIN`], [`E_BFMI_MIN`]): R̂ ≤ 1.01, an ESS of at
//! least 100 per chain, E-BFMI ≥ 0.3.

/// R̂ above this warns.
pub const RHAT_MAX: f64 = 1.01;
/// A bulk or tail ESS below this many per chain warns.
pub const ESS_MIN_PER_CHAIN: f64 = 100.0;
/// A chain's E-BFMI below this warns.
pub const E_BFMI_MIN: f64 = 0.3;

/// Each chain cut in two halves (the first half of an odd length one shorter).
fn split(chains: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut out = Vec::with_capacity(2 * chains.len());
    for c in chains {
        let h = c.len() / 2;
        out.push(c[..h].to_vec());
        out.push(c[c.len() - h..].to_vec());
    }
    out
}

/// The inverse of the standard normal CDF (Acklam's rational approximation; relative error
/// below 1.2e-9, far below what ranks of a few thousand draws resolve).
pub fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let p = p.clamp(1e-300, 1.0 - 1e-16);
    if p < 0.02425 {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - 0.02425 {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        let q = (-2.0 * (1.0 - p).ln()).sqrt();
        -(((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    }
}

/// The standard normal CDF Φ(x) (through [`erfc`]).
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * erfc(-x / std::f64::consts::SQRT_2)
}

/// The complementary error function (Numerical Recipes' erfcc; relative error below 1.2e-7).
pub fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let r = t
        * (-z * z - 1.265_512_23
            + t * (1.000_023_68
                + t * (0.374_091_96
                    + t * (0.096_784_18
                        + t * (-0.186_288_06
                            + t * (0.278_868_07
                                + t * (-1.135_203_98
                                    + t * (1.488_515_87
                                        + t * (-0.822_152_23 + t * 0.170_872_77)))))))))
            .exp();
    if x >= 0.0 {
        r
    } else {
        2.0 - r
    }
}

/// The draws replaced by their normal scores `Φ⁻¹((rank − 3/8)/(S + 1/4))` over all chains
/// (ties share their average rank).
fn rank_normalise(chains: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let all: Vec<(f64, usize, usize)> = chains
        .iter()
        .enumerate()
        .flat_map(|(c, v)| v.iter().enumerate().map(move |(i, &x)| (x, c, i)))
        .collect();
    let mut order: Vec<usize> = (0..all.len()).collect();
    order.sort_by(|&a, &b| all[a].0.total_cmp(&all[b].0));
    let s = all.len() as f64;
    let mut out: Vec<Vec<f64>> = chains.iter().map(|c| vec![0.0; c.len()]).collect();
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && all[order[j + 1]].0 == all[order[i]].0 {
            j += 1;
        }
        let rank = (i + j) as f64 / 2.0 + 1.0;
        let z = normal_quantile((rank - 0.375) / (s + 0.25));
        for &k in &order[i..=j] {
            let (_, c, d) = all[k];
            out[c][d] = z;
        }
        i = j + 1;
    }
    out
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn variance(v: &[f64]) -> f64 {
    let m = mean(v);
    v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0)
}

/// The classic R̂ of chains of equal length (`sqrt(var⁺ / W)`), 1 when constant.
fn basic_rhat(chains: &[Vec<f64>]) -> f64 {
    let n = chains[0].len() as f64;
    let means: Vec<f64> = chains.iter().map(|c| mean(c)).collect();
    let w = mean(&chains.iter().map(|c| variance(c)).collect::<Vec<_>>());
    let b = n * variance(&means);
    if w <= 0.0 || !w.is_finite() {
        return if b > 0.0 { f64::INFINITY } else { 1.0 };
    }
    (((n - 1.0) / n * w + b / n) / w).sqrt()
}

/// The rank-normalised split R̂ of one parameter's chains: the larger of the rank-normalised
/// draws' and the rank-normalised folded draws' `|x − median|` (NaN with fewer than 4 draws a
/// chain).
pub fn rhat(chains: &[Vec<f64>]) -> f64 {
    if chains.is_empty() || chains.iter().any(|c| c.len() < 4) {
        return f64::NAN;
    }
    let s = split(chains);
    let bulk = basic_rhat(&rank_normalise(&s));
    let med = quantile(&chains.concat(), 0.5);
    let folded: Vec<Vec<f64>> = s
        .iter()
        .map(|c| c.iter().map(|x| (x - med).abs()).collect())
        .collect();
    let tail = basic_rhat(&rank_normalise(&folded));
    bulk.max(tail)
}

/// The effective sample size of chains of equal length: Stan's estimator as ArviZ writes it
/// (the combined autocorrelation `ρ_t = 1 − (W − mean autocovariance_t)/var⁺`, summed while
/// Geyer's pairs `ρ_2k + ρ_2k+1` stay positive, the pairs made monotone, τ at least
/// `1/log10(M n)`).
fn ess_raw(chains: &[Vec<f64>]) -> f64 {
    let m = chains.len();
    let n = chains[0].len();
    if n < 4 {
        return f64::NAN;
    }
    let acov: Vec<Vec<f64>> = chains.iter().map(|c| autocovariance(c)).collect();
    let means: Vec<f64> = chains.iter().map(|c| mean(c)).collect();
    let nf = n as f64;
    let mean_var = acov.iter().map(|a| a[0]).sum::<f64>() / m as f64 * nf / (nf - 1.0);
    let mut var_plus = mean_var * (nf - 1.0) / nf;
    if m > 1 {
        var_plus += variance(&means);
    }
    let total = (m * n) as f64;
    if var_plus <= 0.0 || !var_plus.is_finite() {
        return total;
    }
    let rho =
        |t: usize| 1.0 - (mean_var - acov.iter().map(|a| a[t]).sum::<f64>() / m as f64) / var_plus;
    let mut r = vec![0.0; n];
    r[0] = 1.0;
    let (mut even, mut odd) = (1.0, rho(1));
    r[1] = odd;
    // Geyer's initial positive sequence.
    let mut t = 1;
    while t + 3 < n && even + odd > 0.0 {
        even = rho(t + 1);
        odd = rho(t + 2);
        if even + odd >= 0.0 {
            r[t + 1] = even;
            r[t + 2] = odd;
        }
        t += 2;
    }
    let max_t = t - 2;
    if even > 0.0 {
        r[max_t + 1] = even;
    }
    // Geyer's initial monotone sequence.
    let mut t = 1;
    while t + 2 <= max_t {
        if r[t + 1] + r[t + 2] > r[t - 1] + r[t] {
            r[t + 1] = (r[t - 1] + r[t]) / 2.0;
            r[t + 2] = r[t + 1];
        }
        t += 2;
    }
    let tau = -1.0 + 2.0 * r[..=max_t].iter().sum::<f64>() + r[max_t + 1];
    total / tau.max(1.0 / total.log10())
}

/// Autocovariances (divided by n) of one chain at lags 0…n−1.
fn autocovariance(c: &[f64]) -> Vec<f64> {
    let n = c.len();
    let m = mean(c);
    let d: Vec<f64> = c.iter().map(|x| x - m).collect();
    (0..n)
        .map(|t| {
            d[..n - t]
                .iter()
                .zip(&d[t..])
                .map(|(a, b)| a * b)
                .sum::<f64>()
                / n as f64
        })
        .collect()
}

/// The bulk ESS of one parameter's chains: the ESS of the rank-normalised split chains.
pub fn ess_bulk(chains: &[Vec<f64>]) -> f64 {
    if chains.is_empty() || chains.iter().any(|c| c.len() < 4) {
        return f64::NAN;
    }
    ess_raw(&rank_normalise(&split(chains)))
}

/// The tail ESS: the smaller of the ESS of the indicators `x ≤ q05` and `x ≤ q95` (split
/// chains).
pub fn ess_tail(chains: &[Vec<f64>]) -> f64 {
    if chains.is_empty() || chains.iter().any(|c| c.len() < 4) {
        return f64::NAN;
    }
    let all = chains.concat();
    let s = split(chains);
    [0.05, 0.95]
        .iter()
        .map(|&p| {
            let q = quantile(&all, p);
            let ind: Vec<Vec<f64>> = s
                .iter()
                .map(|c| c.iter().map(|&x| f64::from(u8::from(x <= q))).collect())
                .collect();
            ess_raw(&ind)
        })
        .fold(f64::INFINITY, f64::min)
}

/// The p-quantile of `v` (linear interpolation between order statistics, as numpy's default).
pub fn quantile(v: &[f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let h = (s.len() - 1) as f64 * p.clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(s.len() - 1);
    s[lo] + (h - lo as f64) * (s[hi] - s[lo])
}

/// A chain's E-BFMI: `Σ (E_n − E_{n−1})² / Σ (E_n − Ē)²` of its energies (Stan's and ArviZ's
/// `bfmi`; NaN with fewer than 2).
pub fn e_bfmi(energy: &[f64]) -> f64 {
    if energy.len() < 2 {
        return f64::NAN;
    }
    let m = mean(energy);
    let num: f64 = energy.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum();
    let den: f64 = energy.iter().map(|e| (e - m).powi(2)).sum();
    num / den
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_distr::StandardNormal;

    fn ar1(rng: &mut impl Rng, n: usize, phi: f64, shift: f64) -> Vec<f64> {
        let mut x = 0.0;
        (0..n)
            .map(|_| {
                let e: f64 = rng.sample(StandardNormal);
                x = phi * x + (1.0 - phi * phi).sqrt() * e;
                x + shift
            })
            .collect()
    }

    #[test]
    fn the_normal_quantile_inverts_the_cdf() {
        for p in [1e-10, 1e-4, 0.01, 0.025, 0.3, 0.5, 0.8, 0.975, 0.999_999] {
            let x = normal_quantile(p);
            let back = 0.5 * erfc(-x / std::f64::consts::SQRT_2);
            assert!(
                (back - p).abs() <= 1e-6 * p.min(1.0 - p),
                "{p}: {x} → {back}"
            );
        }
        assert!((normal_quantile(0.975) - 1.959_963_984_540_054).abs() < 1e-6);
    }

    #[test]
    fn independent_draws_have_rhat_one_and_ess_their_number() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        // 4 chains × 1000 iid draws: ESS ≈ 4000, its sampling sd ≈ 4000 · sqrt(2/1000)·… well
        // within ±15 %; R̂ − 1 ~ 1/n.
        let chains: Vec<Vec<f64>> = (0..4).map(|_| ar1(&mut rng, 1000, 0.0, 0.0)).collect();
        let r = rhat(&chains);
        assert!(r < 1.01, "R̂ {r}");
        let (b, t) = (ess_bulk(&chains), ess_tail(&chains));
        assert!((b / 4000.0 - 1.0).abs() < 0.15, "bulk {b}");
        assert!((t / 4000.0 - 1.0).abs() < 0.2, "tail {t}");
    }

    #[test]
    fn correlated_draws_have_the_ar1_ess_and_shifted_chains_fail_rhat() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        // AR(1) φ = 0.8: ESS = N (1 − φ)/(1 + φ) = 4000/9 ≈ 444.
        let chains: Vec<Vec<f64>> = (0..4).map(|_| ar1(&mut rng, 1000, 0.8, 0.0)).collect();
        let b = ess_bulk(&chains);
        assert!((b / 444.4 - 1.0).abs() < 0.25, "bulk {b}");
        let shifted: Vec<Vec<f64>> = (0..4)
            .map(|c| ar1(&mut rng, 1000, 0.0, if c == 0 { 1.0 } else { 0.0 }))
            .collect();
        assert!(rhat(&shifted) > 1.05, "{}", rhat(&shifted));
        // A chain with a wider spread fails the folded part.
        let mut wide: Vec<Vec<f64>> = (0..4).map(|_| ar1(&mut rng, 1000, 0.0, 0.0)).collect();
        wide[0].iter_mut().for_each(|x| *x *= 3.0);
        assert!(rhat(&wide) > 1.05, "{}", rhat(&wide));
    }

    #[test]
    fn e_bfmi_of_independent_energies_is_two_and_of_a_random_walk_small() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(9);
        let iid = ar1(&mut rng, 4000, 0.0, 0.0);
        assert!((e_bfmi(&iid) - 2.0).abs() < 0.15, "{}", e_bfmi(&iid));
        let slow = ar1(&mut rng, 4000, 0.95, 0.0);
        assert!(e_bfmi(&slow) < 0.3, "{}", e_bfmi(&slow));
        assert!((quantile(&[1.0, 2.0, 3.0, 4.0], 0.5) - 2.5).abs() < 1e-15);
    }
}
