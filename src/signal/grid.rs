//! The sampling grid the simulation is recorded on and the interpolation back to the
//! recorded times: every k-th recorded time near the comparison windows ([`node_grid`]), a
//! 4-point Lagrange stencil per recorded sample ([`lagrange_stencil`]) and its time derivative
//! ([`lagrange_derivative`], for the trigger offset's Jacobian column), and trapezoid weights
//! ([`trapezoid_weights`]). See the objective's module docs for why and how finely.

/// Every k-th recorded time (on the global grid of indices) within two steps of a window, and
/// the last recorded time where a window reaches it: where the simulation is recorded.
pub fn node_grid(t: &[f64], ranges: &[std::ops::Range<usize>], k: usize) -> (Vec<usize>, Vec<f64>) {
    let mut is_node = vec![false; t.len()];
    for r in ranges {
        let a = r.start.saturating_sub(2 * k) / k * k;
        let b = (r.end - 1 + 2 * k).min(t.len() - 1);
        let mut i = a;
        while i <= b {
            is_node[i] = true;
            i += k;
        }
        if r.end - 1 + 2 * k > t.len() - 1 {
            is_node[t.len() - 1] = true;
        }
    }
    let nodes: Vec<usize> = (0..t.len()).filter(|&i| is_node[i]).collect();
    let times = nodes.iter().map(|&i| t[i]).collect();
    (nodes, times)
}

/// The 4-point Lagrange stencil that interpolates values at the recorded times `nodes`
/// (indices, with times `node_t`) to recorded sample `i` at time `t`: the first of four
/// consecutive node positions (two on each side where there are) and the weights.
pub fn lagrange_stencil(nodes: &[usize], node_t: &[f64], i: usize, t: f64) -> (usize, [f64; 4]) {
    let p = nodes.partition_point(|&n| n <= i).saturating_sub(1);
    if nodes[p] == i {
        // A node itself: exact.
        let first = p.saturating_sub(1).min(nodes.len().saturating_sub(4));
        let mut w = [0.0; 4];
        w[p - first] = 1.0;
        return (first, w);
    }
    let first = p.saturating_sub(1).min(nodes.len() - 4);
    let ts = &node_t[first..first + 4];
    let mut w = [0.0; 4];
    for a in 0..4 {
        let mut v = 1.0;
        for b in 0..4 {
            if a != b {
                v *= (t - ts[b]) / (ts[a] - ts[b]);
            }
        }
        w[a] = v;
    }
    (first, w)
}

/// The derivative `d/dt` at `t` of the Lagrange basis on the four nodes `ts`.
pub fn lagrange_derivative(ts: &[f64], t: f64) -> [f64; 4] {
    let mut w = [0.0; 4];
    for a in 0..4 {
        let mut sum = 0.0;
        for b in 0..4 {
            if b == a {
                continue;
            }
            let mut prod = 1.0 / (ts[a] - ts[b]);
            for c in 0..4 {
                if c != a && c != b {
                    prod *= (t - ts[c]) / (ts[a] - ts[c]);
                }
            }
            sum += prod;
        }
        w[a] = sum;
    }
    w
}

/// Trapezoid weights of samples at times `t` (half the distance between each sample's
/// neighbours; half a step at the ends): they sum to `t[n−1] − t[0]`.
pub fn trapezoid_weights(t: &[f64]) -> Vec<f64> {
    let n = t.len();
    (0..n)
        .map(|k| {
            let a = if k > 0 { t[k - 1] } else { t[k] };
            let b = if k + 1 < n { t[k + 1] } else { t[k] };
            0.5 * (b - a)
        })
        .collect()
}

/// Per node of a node grid (times `ts`, strictly increasing): the first node and the weights of
/// the time derivative of the 4-point Lagrange interpolant at that node, using only nodes of
/// its contiguous run (a gap is a spacing over 1.5× the median). Runs of 2 or 3 nodes get a
/// one-step difference, a lone node a zero derivative. Weights beyond the grid's end are 0.
pub fn node_derivative_stencils(ts: &[f64]) -> Vec<(usize, [f64; 4])> {
    let n = ts.len();
    if n < 2 {
        return vec![(0, [0.0; 4]); n];
    }
    let mut d: Vec<f64> = ts.windows(2).map(|w| w[1] - w[0]).collect();
    d.sort_by(f64::total_cmp);
    let gap = 1.5 * d[d.len() / 2];
    // Run boundaries.
    let mut start = vec![0; n];
    for i in 1..n {
        start[i] = if ts[i] - ts[i - 1] > gap {
            i
        } else {
            start[i - 1]
        };
    }
    let mut end = vec![n; n];
    for i in (0..n - 1).rev() {
        end[i] = if ts[i + 1] - ts[i] > gap {
            i + 1
        } else {
            end[i + 1]
        };
    }
    (0..n)
        .map(|i| {
            let (a, b) = (start[i], end[i]);
            let len = b - a;
            if len >= 4 {
                let first = i.saturating_sub(1).clamp(a, b - 4);
                (first, lagrange_derivative(&ts[first..first + 4], ts[i]))
            } else if len >= 2 {
                let first = if i + 1 < b { i } else { i - 1 };
                let h = ts[first + 1] - ts[first];
                (first, [-1.0 / h, 1.0 / h, 0.0, 0.0])
            } else {
                (i, [0.0; 4])
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The node derivative is exact for cubics within a run and never reaches across a gap.
    #[test]
    fn node_derivatives_stay_in_their_run() {
        let mut ts: Vec<f64> = (0..10).map(|i| i as f64 * 0.4).collect();
        ts.extend((0..6).map(|i| 20.0 + i as f64 * 0.4));
        let f = |t: f64| 2.0 + t - 0.5 * t * t + 0.1 * t * t * t;
        let df = |t: f64| 1.0 - t + 0.3 * t * t;
        let st = node_derivative_stencils(&ts);
        for (i, (first, w)) in st.iter().enumerate() {
            let v: f64 = (0..4)
                .filter(|j| first + j < ts.len())
                .map(|j| w[j] * f(ts[first + j]))
                .sum();
            assert!((v - df(ts[i])).abs() < 1e-9, "{i}: {v} vs {}", df(ts[i]));
            let run_of = |k: usize| usize::from(ts[k] >= 20.0);
            for (j, wj) in w.iter().enumerate() {
                if *wj != 0.0 {
                    assert_eq!(run_of(first + j), run_of(i));
                }
            }
        }
    }
}
