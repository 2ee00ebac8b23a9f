//! The statistics of a mood study: the two-sided Mann-Whitney U test (E-Lumination's
//! evaluation, Figure 4), the Wilcoxon signed-rank test for the paired design, the
//! rank-biserial correlation, and Holm and Benjamini-Hochberg adjustments.
//!
//! Both tests follow scipy.stats (`mannwhitneyu`, `wilcoxon`) to the last digit: the same
//! statistic, the same rule for choosing between the exact and the normal approximation,
//! the same tie and continuity corrections. `docs/study.md` says when each test applies.

/// How the p-value of a Mann-Whitney U test is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// scipy's rule: exact when either sample has at most 8 values and there are no ties,
    /// otherwise the normal approximation.
    #[default]
    Auto,
    /// The exact null distribution of U (no ties assumed, as scipy's `method='exact'`).
    Exact,
    /// The normal approximation with the tie correction and the continuity correction.
    Asymptotic,
}

impl Method {
    /// The name written in the tables: `auto`, `exact` or `asymptotic`.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::Auto => "auto",
            Method::Exact => "exact",
            Method::Asymptotic => "asymptotic",
        }
    }
}

/// The result of a two-sided Mann-Whitney U test of `x` against `y`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MannWhitney {
    /// Size of the first sample, `x`.
    pub n1: usize,
    /// Size of the second sample, `y`.
    pub n2: usize,
    /// U of the first sample: the number of pairs (x_i, y_j) with x_i > y_j, ties counting
    /// one half (scipy's `statistic`).
    pub u1: f64,
    /// min(U1, n1·n2 − U1): the U of E-Lumination's Figure 4.
    pub u: f64,
    /// Two-sided p-value.
    pub p: f64,
    /// The method actually used (`Exact` or `Asymptotic`).
    pub method: Method,
    /// Rank-biserial correlation 2·U1/(n1·n2) − 1, in [−1, 1]: positive when `x` tends to
    /// be larger than `y`.
    pub rank_biserial: f64,
    /// Whether any value occurs more than once in the pooled sample.
    pub ties: bool,
}

/// Average ranks (1-based) of `values`, and the sizes of the groups of tied values.
fn average_ranks(values: &[f64]) -> (Vec<f64>, Vec<usize>) {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut ranks = vec![0.0; values.len()];
    let mut groups = Vec::new();
    let mut i = 0;
    while i < order.len() {
        let mut j = i + 1;
        while j < order.len() && values[order[j]] == values[order[i]] {
            j += 1;
        }
        // Positions i..j (0-based) share the mean of ranks i+1 ..= j.
        let rank = (i + 1 + j) as f64 / 2.0;
        for &k in &order[i..j] {
            ranks[k] = rank;
        }
        groups.push(j - i);
        i = j;
    }
    (ranks, groups)
}

/// The upper tail of the standard normal distribution, P(Z > z).
pub fn normal_sf(z: f64) -> f64 {
    0.5 * libm::erfc(z / std::f64::consts::SQRT_2)
}

/// Two-sided Mann-Whitney U test. `None` when either sample is empty or holds a
/// non-finite value.
pub fn mann_whitney_u(x: &[f64], y: &[f64], method: Method) -> Option<MannWhitney> {
    let (n1, n2) = (x.len(), y.len());
    if n1 == 0 || n2 == 0 || x.iter().chain(y).any(|v| !v.is_finite()) {
        return None;
    }
    let pooled: Vec<f64> = x.iter().chain(y).copied().collect();
    let (ranks, groups) = average_ranks(&pooled);
    let r1: f64 = ranks[..n1].iter().sum();
    let (f1, f2) = (n1 as f64, n2 as f64);
    let u1 = r1 - f1 * (f1 + 1.0) / 2.0;
    let u2 = f1 * f2 - u1;
    let big_u = u1.max(u2);
    let ties = groups.iter().any(|&t| t > 1);
    let used = match method {
        Method::Auto if n1 > 8 && n2 > 8 => Method::Asymptotic,
        Method::Auto if ties => Method::Asymptotic,
        Method::Auto => Method::Exact,
        m => m,
    };
    let p = match used {
        Method::Exact => 2.0 * u_upper_tail(n1, n2, big_u.floor() as usize),
        _ => {
            let n = f1 + f2;
            let tie_term: f64 = groups
                .iter()
                .map(|&t| {
                    let t = t as f64;
                    t * t * t - t
                })
                .sum();
            let s = (f1 * f2 / 12.0 * ((n + 1.0) - tie_term / (n * (n - 1.0)))).sqrt();
            let numerator = big_u - f1 * f2 / 2.0 - 0.5;
            if s > 0.0 {
                2.0 * normal_sf(numerator / s)
            } else {
                // Every value tied: no evidence of a difference.
                1.0
            }
        }
    };
    Some(MannWhitney {
        n1,
        n2,
        u1,
        u: u1.min(u2),
        p: p.clamp(0.0, 1.0),
        method: used,
        rank_biserial: 2.0 * u1 / (f1 * f2) - 1.0,
        ties,
    })
}

/// P(U ≥ k) under the null hypothesis (no ties) for samples of sizes `n1` and `n2`.
///
/// The distribution comes from the recurrence on probabilities
/// p(m, n, u) = m/(m+n) · p(m−1, n, u−n) + n/(m+n) · p(m, n−1, u), which adds positive
/// numbers only (no cancellation), in O(n1 · n2 · n1·n2/2) operations on the lower half; the
/// upper tail comes from the symmetry p(u) = p(n1·n2 − u).
pub fn u_upper_tail(n1: usize, n2: usize, k: usize) -> f64 {
    let (m, n) = (n1.min(n2), n1.max(n2));
    let max_u = m * n;
    if k == 0 {
        return 1.0;
    }
    if k > max_u {
        return 0.0;
    }
    // P(U >= k) = P(U <= max_u - k) by symmetry; sum the lower side when it is the smaller.
    let (lower_limit, complement) = if k > max_u - k {
        (max_u - k, false)
    } else {
        // P(U >= k) = 1 - P(U <= k - 1)
        (k - 1, true)
    };
    let pmf = u_pmf_up_to(m, n, lower_limit);
    let cdf: f64 = pmf.iter().sum();
    if complement {
        1.0 - cdf
    } else {
        cdf
    }
}

/// P(U = u) for u in 0..=limit, samples of sizes m ≤ n.
fn u_pmf_up_to(m: usize, n: usize, limit: usize) -> Vec<f64> {
    // row[j] = distribution for (i, j) over u in 0..=limit, built for i = 0..=m.
    let len = limit + 1;
    // i = 0: U = 0 with probability 1, for every j.
    let mut prev: Vec<Vec<f64>> = (0..=n)
        .map(|_| {
            let mut v = vec![0.0; len];
            v[0] = 1.0;
            v
        })
        .collect();
    for i in 1..=m {
        let mut cur: Vec<Vec<f64>> = Vec::with_capacity(n + 1);
        // j = 0: U = 0 with probability 1.
        let mut first = vec![0.0; len];
        first[0] = 1.0;
        cur.push(first);
        for j in 1..=n {
            let total = (i + j) as f64;
            let (a, b) = (i as f64 / total, j as f64 / total);
            let mut v = vec![0.0; len];
            let from_i = &prev[j];
            let from_j = &cur[j - 1];
            for (u, slot) in v.iter_mut().enumerate() {
                let mut p = b * from_j[u];
                if u >= j {
                    p += a * from_i[u - j];
                }
                *slot = p;
            }
            cur.push(v);
        }
        prev = cur;
    }
    prev.swap_remove(n)
}

/// The result of a two-sided Wilcoxon signed-rank test of paired samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wilcoxon {
    /// Pairs given (zero differences included).
    pub pairs: usize,
    /// Pairs with a non-zero difference (the others are dropped: Wilcoxon's method).
    pub nonzero: usize,
    /// min(R+, R−): scipy's two-sided `statistic`.
    pub statistic: f64,
    /// R+: the sum of the ranks of the positive differences.
    pub r_plus: f64,
    /// Two-sided p-value.
    pub p: f64,
    /// `Exact` (the exact distribution of R+ given the ranks: the complete permutation
    /// test) or `Asymptotic` (normal approximation with the tie correction).
    pub method: Method,
}

/// Two-sided Wilcoxon signed-rank test of `x[i] − y[i]`, following scipy's `wilcoxon`
/// with its defaults (`zero_method='wilcox'`, no continuity correction, `method='auto'`):
/// the exact distribution when there are no ties and no zero differences; the complete
/// permutation distribution of R+ (all 2^n sign flips, computed exactly) when there are and
/// at most 13 pairs; otherwise the normal approximation with the tie correction. `None`
/// for unequal lengths, no pairs or non-finite values.
pub fn wilcoxon(x: &[f64], y: &[f64]) -> Option<Wilcoxon> {
    if x.len() != y.len() || x.is_empty() {
        return None;
    }
    let d: Vec<f64> = x.iter().zip(y).map(|(a, b)| a - b).collect();
    if d.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let nonzero: Vec<f64> = d.iter().copied().filter(|v| *v != 0.0).collect();
    let zeros = d.len() - nonzero.len();
    let abs: Vec<f64> = nonzero.iter().map(|v| v.abs()).collect();
    let (ranks, groups) = average_ranks(&abs);
    let r_plus: f64 = nonzero
        .iter()
        .zip(&ranks)
        .filter(|(v, _)| **v > 0.0)
        .map(|(_, r)| r)
        .sum();
    let r_minus: f64 = nonzero
        .iter()
        .zip(&ranks)
        .filter(|(v, _)| **v < 0.0)
        .map(|(_, r)| r)
        .sum();
    let ties = groups.iter().any(|&t| t > 1);
    let count = nonzero.len();
    let exact = (!ties && zeros == 0) || d.len() <= 13;
    let p = if count == 0 {
        1.0
    } else if exact {
        // Ranks are multiples of 1/2: work on doubled ranks, integers.
        let doubled: Vec<usize> = ranks.iter().map(|r| (r * 2.0).round() as usize).collect();
        let observed = (r_plus * 2.0).round() as usize;
        let dist = signed_rank_distribution(&doubled);
        let below: f64 = dist[..=observed].iter().sum();
        let above: f64 = dist[observed..].iter().sum();
        2.0 * below.min(above)
    } else {
        let c = count as f64;
        let mean = c * (c + 1.0) / 4.0;
        let tie_term: f64 = groups
            .iter()
            .map(|&t| {
                let t = t as f64;
                t * t * t - t
            })
            .sum();
        let se = ((c * (c + 1.0) * (2.0 * c + 1.0) - tie_term / 2.0) / 24.0).sqrt();
        let z = (r_plus - mean) / se;
        2.0 * normal_sf(z.abs())
    };
    Some(Wilcoxon {
        pairs: d.len(),
        nonzero: count,
        statistic: r_plus.min(r_minus),
        r_plus,
        p: p.clamp(0.0, 1.0),
        method: if exact {
            Method::Exact
        } else {
            Method::Asymptotic
        },
    })
}

/// The distribution of the sum of a random subset of `weights` (each in or out with
/// probability 1/2): index = sum.
fn signed_rank_distribution(weights: &[usize]) -> Vec<f64> {
    let total: usize = weights.iter().sum();
    let mut dist = vec![0.0; total + 1];
    dist[0] = 1.0;
    let mut reach = 0;
    for &w in weights {
        for s in (0..=reach).rev() {
            let p = dist[s] * 0.5;
            dist[s] = p;
            dist[s + w] += p;
        }
        reach += w;
    }
    dist
}

/// Holm's step-down adjustment of `p` (family-wise error), in the input order.
pub fn holm(p: &[f64]) -> Vec<f64> {
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut adjusted = vec![0.0; m];
    let mut running: f64 = 0.0;
    for (rank, &i) in order.iter().enumerate() {
        running = running.max(((m - rank) as f64 * p[i]).min(1.0));
        adjusted[i] = running;
    }
    adjusted
}

/// Benjamini-Hochberg's step-up adjustment of `p` (false discovery rate), in the input
/// order.
pub fn benjamini_hochberg(p: &[f64]) -> Vec<f64> {
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut adjusted = vec![0.0; m];
    let mut running: f64 = 1.0;
    for (rank, &i) in order.iter().enumerate().rev() {
        running = running.min((m as f64 / (rank + 1) as f64 * p[i]).min(1.0));
        adjusted[i] = running;
    }
    adjusted
}

#[cfg(test)]
mod tests {
    use super::*;

    /// P(U ≥ k) by enumerating every split of the pooled ranks (small samples only).
    fn brute_upper_tail(n1: usize, n2: usize, k: usize) -> f64 {
        let n = n1 + n2;
        let (mut hits, mut total) = (0u64, 0u64);
        for mask in 0u32..(1 << n) {
            if mask.count_ones() as usize != n1 {
                continue;
            }
            // U of the first sample = sum of its ranks - n1(n1+1)/2.
            let r: usize = (0..n).filter(|b| mask & (1 << b) != 0).map(|b| b + 1).sum();
            let u = r - n1 * (n1 + 1) / 2;
            total += 1;
            if u >= k {
                hits += 1;
            }
        }
        hits as f64 / total as f64
    }

    #[test]
    fn exact_tail_matches_enumeration() {
        for (n1, n2) in [(1, 1), (2, 3), (3, 5), (4, 4), (5, 7), (6, 3)] {
            for k in 0..=n1 * n2 + 1 {
                let (a, b) = (u_upper_tail(n1, n2, k), brute_upper_tail(n1, n2, k));
                assert!((a - b).abs() < 1e-12, "{n1}x{n2} k={k}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn u_counts_pairs_and_swapping_the_samples_mirrors_it() {
        let x = [3.0, 5.0, 9.0];
        let y = [1.0, 5.0, 7.0, 8.0];
        // Pairs with x > y: 3>1; 5>1, 5=5 (half); 9>all four: 1 + 1.5 + 4 = 6.5.
        let r = mann_whitney_u(&x, &y, Method::Asymptotic).unwrap();
        assert_eq!(r.u1, 6.5);
        assert_eq!(r.u, 5.5);
        let s = mann_whitney_u(&y, &x, Method::Asymptotic).unwrap();
        assert_eq!(s.u1, 12.0 - 6.5);
        assert!((r.p - s.p).abs() < 1e-15);
        assert!((r.rank_biserial + s.rank_biserial).abs() < 1e-15);
        assert!(r.ties);
    }

    #[test]
    fn separated_samples_give_the_smallest_exact_p() {
        let x = [10.0, 11.0, 12.0, 13.0];
        let y = [1.0, 2.0, 3.0, 4.0];
        let r = mann_whitney_u(&x, &y, Method::Auto).unwrap();
        assert_eq!(r.method, Method::Exact);
        assert_eq!(r.u1, 16.0);
        assert_eq!(r.u, 0.0);
        // One split in C(8,4) = 70 is this extreme, on each side.
        assert!((r.p - 2.0 / 70.0).abs() < 1e-15, "{}", r.p);
        assert_eq!(r.rank_biserial, 1.0);
    }

    #[test]
    fn exact_for_fifty_and_fifty_is_a_probability_and_symmetric() {
        let total: f64 = u_pmf_up_to(50, 50, 2500).iter().sum();
        assert!((total - 1.0).abs() < 1e-12, "{total}");
        let lo = u_upper_tail(50, 50, 0);
        assert_eq!(lo, 1.0);
        // Symmetry about n1·n2/2 = 1250: P(U ≥ 1251) = P(U ≤ 1249), so the two tails
        // below add up to one.
        let both = u_upper_tail(50, 50, 1250) + u_upper_tail(50, 50, 1251);
        assert!((both - 1.0).abs() < 1e-12, "{both}");
        // P(U ≥ 1250) = (1 + P(U = 1250)) / 2.
        let centre = u_pmf_up_to(50, 50, 1250)[1250];
        assert!((u_upper_tail(50, 50, 1250) - (1.0 + centre) / 2.0).abs() < 1e-12);
    }

    #[test]
    fn all_tied_samples_have_p_one() {
        let r = mann_whitney_u(&[3.0; 10], &[3.0; 12], Method::Auto).unwrap();
        assert_eq!(r.p, 1.0);
        assert_eq!(r.u1, 60.0);
    }

    #[test]
    fn bad_samples_are_refused() {
        assert!(mann_whitney_u(&[], &[1.0], Method::Auto).is_none());
        assert!(mann_whitney_u(&[f64::NAN], &[1.0], Method::Auto).is_none());
        assert!(wilcoxon(&[1.0, 2.0], &[1.0]).is_none());
    }

    #[test]
    fn wilcoxon_exact_on_distinct_differences() {
        // d = 1, 2, 3, 4, 5 (all positive): R+ = 15, the most extreme of 2^5 outcomes.
        let x = [2.0, 4.0, 6.0, 8.0, 10.0];
        let y = [1.0, 2.0, 3.0, 4.0, 5.0];
        let w = wilcoxon(&x, &y).unwrap();
        assert_eq!(w.r_plus, 15.0);
        assert_eq!(w.statistic, 0.0);
        assert!((w.p - 2.0 / 32.0).abs() < 1e-15, "{}", w.p);
        assert_eq!(w.method, Method::Exact);
    }

    #[test]
    fn adjustments_match_hand_computed_values() {
        let p = [0.01, 0.04, 0.03, 0.20];
        let h = holm(&p);
        // Sorted 0.01, 0.03, 0.04, 0.20 → 0.04, 0.09, 0.09 (monotone), 0.20.
        let want = [0.04, 0.09, 0.09, 0.20];
        for (a, b) in h.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{h:?}");
        }
        let bh = benjamini_hochberg(&p);
        // m/rank·p: 0.04, 0.06, 0.0533, 0.20 → step-up minimum from the top.
        let want = [0.04, 0.053333333333333, 0.053333333333333, 0.20];
        for (a, b) in bh.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{bh:?}");
        }
    }

    #[test]
    fn normal_tail_known_values() {
        assert!((normal_sf(0.0) - 0.5).abs() < 1e-16);
        assert!((normal_sf(1.959963984540054) - 0.025).abs() < 1e-15);
        // Far tail keeps its relative accuracy (no 1 - cdf cancellation).
        let t = normal_sf(10.0);
        assert!((t / 7.619853024160527e-24 - 1.0).abs() < 1e-12, "{t}");
    }
}
