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
