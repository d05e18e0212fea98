//! Root finding on a bracket: the Illinois variant of regula falsi (Dowell & Jarratt, BIT 11,
//! 1971), used to locate events (contact switches) on a step's dense output.
//!
//! The caller supplies the function values at the bracket's ends, so the sign at the ends is
//! the caller's (e.g. the exact step end points rather than the dense output's rounding of
//! them); the function is evaluated only strictly inside the bracket. What is located is the
//! boundary between `f ≤ 0` and `f > 0`, as bisection on the sign would: a zero counts as the
//! non-positive side, so a function that leaves 0 at one end is located where it turns positive
//! (the secant step is then replaced by a bisection step).

/// Largest number of function evaluations.
const MAX_EVALS: usize = 200;

/// Where `f` changes between `f ≤ 0` and `f > 0` in `[a, b]`, given `fa = f(a)` and `fb = f(b)`
/// on either side: the midpoint of the final bracket, once it is shorter than `tol` or holds no
/// float inside.
pub fn illinois(
    mut f: impl FnMut(f64) -> f64,
    (mut a, mut b): (f64, f64),
    (mut fa, mut fb): (f64, f64),
    tol: f64,
) -> f64 {
    debug_assert!(a <= b && (fa > 0.0) != (fb > 0.0));
    // Which end the last iterate replaced: the Illinois rule halves the value kept at the
    // other end when the same end is replaced twice in a row.
    let mut replaced_b = None;
    // Bracket widths one to three iterations ago: a bracket that did not halve in three
    // iterations (a multiple root, or values at rounding level) gets a bisection step.
    let mut widths = [f64::INFINITY; 3];
    for _ in 0..MAX_EVALS {
        let width = b - a;
        if width <= tol {
            break;
        }
        let slow = width > 0.5 * widths[2];
        widths = [width, widths[0], widths[1]];
        let secant = (a * fb - b * fa) / (fb - fa);
        let x = if !slow && secant > a && secant < b {
            secant
        } else {
            0.5 * (a + b)
        };
        if x <= a || x >= b {
            break; // no float strictly inside the bracket
        }
        let fx = f(x);
        if (fx > 0.0) == (fb > 0.0) {
            (b, fb) = (x, fx);
            if replaced_b == Some(true) {
                fa *= 0.5;
            }
            replaced_b = Some(true);
        } else {
            (a, fa) = (x, fx);
            if replaced_b == Some(false) {
                fb *= 0.5;
            }
            replaced_b = Some(false);
        }
    }
    0.5 * (a + b)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn solve(f: impl Fn(f64) -> f64, a: f64, b: f64, tol: f64) -> (f64, usize) {
        let mut evals = 0;
        let x = illinois(
            |x| {
                evals += 1;
                f(x)
            },
            (a, b),
            (f(a), f(b)),
            tol,
        );
        (x, evals)
    }

    #[test]
    fn finds_known_roots_fast() {
        let (x, n) = solve(f64::cos, 1.0, 2.0, 1e-15);
        assert!((x - std::f64::consts::FRAC_PI_2).abs() < 1e-15, "{x}");
        assert!(n < 15, "{n} evaluations");
        let (x, n) = solve(|x| x * x * x - 2.0, 0.0, 2.0, 1e-15);
        assert!((x - 2f64.cbrt()).abs() < 2e-15, "{x}");
        assert!(n < 20, "{n} evaluations");
        // A decreasing function, one that leaves 0 at the bracket's start, a bracket of one
        // float.
        let (x, _) = solve(|x| 0.3 - x, 0.0, 1.0, 1e-15);
        assert!((x - 0.3).abs() < 1e-15);
        let (x, _) = solve(|x| x, 0.0, 1.0, 1e-15);
        assert!((0.0..1e-15).contains(&x), "{x}");
        // Zero on [0, 0.5], positive after: the boundary is where it turns positive.
        let (x, _) = solve(|x: f64| (x - 0.5).max(0.0), 0.0, 1.0, 1e-15);
        assert!((x - 0.5).abs() < 1e-15, "{x}");
        let b = 1.0 + f64::EPSILON;
        let (x, n) = solve(|x| x - 1.0 - 0.5 * f64::EPSILON, 1.0, b, 0.0);
        assert!(
            (1.0..=b).contains(&x) && n == 0,
            "{x} after {n} evaluations"
        );
    }

    /// A triple root (f' = 0 there), where regula falsi alone stalls, converges by the bisection
    /// safeguard.
    #[test]
    fn converges_at_a_multiple_root() {
        let (x, n) = solve(|x| (x - 0.3f64).powi(3), 0.0, 1.0, 1e-14);
        assert!((x - 0.3).abs() < 1e-13, "{x}");
        assert!(n <= MAX_EVALS);
    }
}
