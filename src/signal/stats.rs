//! Small statistics shared by the fit, the scans and the figures: mean and sample standard
//! deviation, a least-squares slope, the vertex of a parabola through three points, a centred
//! moving average and the nearest sample of a sorted time axis.

/// Mean and sample standard deviation (divisor n − 1; NaN for fewer than two values).
pub fn mean_std(values: impl IntoIterator<Item = f64>) -> (f64, f64) {
    let v: Vec<f64> = values.into_iter().collect();
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let std = if v.len() > 1 {
        (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        f64::NAN
    };
    (mean, std)
}

/// Least-squares slope of y against x over the points (`None` for fewer than two points or
/// no spread in x).
pub fn slope(points: &[(f64, f64)]) -> Option<f64> {
    if points.len() < 2 {
        return None;
    }
    let n = points.len() as f64;
    let mx = points.iter().map(|p| p.0).sum::<f64>() / n;
    let my = points.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// Vertex `(x, y)` of the parabola through `(x0, y0), (x1, y1), (x2, y2)` (x strictly
/// increasing or decreasing), x clamped to `[min x, max x]`; `None` when the parabola does not
/// open upwards (no minimum).
pub fn parabola_vertex(x: [f64; 3], y: [f64; 3]) -> Option<(f64, f64)> {
    let d01 = (y[1] - y[0]) / (x[1] - x[0]);
    let d12 = (y[2] - y[1]) / (x[2] - x[1]);
    let curv = (d12 - d01) / (x[2] - x[0]);
    if curv > 0.0 {
        let v = 0.5 * (x[0] + x[1]) - d01 / (2.0 * curv);
        let v = v.clamp(x[0].min(x[2]), x[0].max(x[2]));
        Some((v, y[0] + d01 * (v - x[0]) + curv * (v - x[0]) * (v - x[1])))
    } else {
        None
    }
}

/// Centred moving average of `len` samples (shorter at the ends).
pub fn moving_average(y: &[f64], len: usize) -> Vec<f64> {
    let half = len / 2;
    let n = y.len();
    let mut prefix = Vec::with_capacity(n + 1);
    prefix.push(0.0);
    for &v in y {
        prefix.push(prefix.last().unwrap() + v);
    }
    (0..n)
        .map(|i| {
            let a = i.saturating_sub(half);
            let b = (i + half + 1).min(n);
            (prefix[b] - prefix[a]) / (b - a) as f64
        })
        .collect()
}

/// Index of the sample of the sorted axis `t` nearest `x` (the earlier one on a tie).
pub fn nearest(t: &[f64], x: f64) -> usize {
    match t.binary_search_by(|v| v.total_cmp(&x)) {
        Ok(i) => i,
        Err(0) => 0,
        Err(i) if i >= t.len() => t.len() - 1,
        Err(i) => {
            if x - t[i - 1] <= t[i] - x {
                i - 1
            } else {
                i
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_statistics() {
        let (m, s) = mean_std([1.0, 2.0, 3.0]);
        assert_eq!(m, 2.0);
        assert!((s - 1.0).abs() < 1e-15);
        assert!(mean_std([1.0]).1.is_nan());
        let line: Vec<(f64, f64)> = (0..5).map(|i| (i as f64, 3.0 * i as f64 - 1.0)).collect();
        assert!((slope(&line).unwrap() - 3.0).abs() < 1e-12);
        assert_eq!(slope(&line[..1]), None);
        // (x − 1.5)² through x = 0, 1, 3.
        let f = |x: f64| (x - 1.5) * (x - 1.5);
        let (v, y) = parabola_vertex([0.0, 1.0, 3.0], [f(0.0), f(1.0), f(3.0)]).unwrap();
        assert!((v - 1.5).abs() < 1e-12 && y.abs() < 1e-12);
        assert_eq!(parabola_vertex([0.0, 1.0, 2.0], [0.0, 1.0, 0.0]), None);
        assert_eq!(nearest(&[0.0, 1.0, 2.0], 1.4), 1);
        assert_eq!(nearest(&[0.0, 1.0, 2.0], 9.0), 2);
    }
}
