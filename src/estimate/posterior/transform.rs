//! The sampler's coordinates (`docs/model.md` §15): each parameter's bounds removed by a log or
//! logit ([`Unbound`]), then the unbounded vector whitened by the Laplace approximation's
//! covariance, `u = û + L z` with `L Lᵀ` that covariance in u ([`Coordinates`]), so that NUTS
//! starts on a posterior close to a standard normal (its initial mass matrix is the Laplace
//! covariance). The density in z carries the log-Jacobian `log |dx/du|` of the bounds' maps
//! (the constant `log det L` is left out).

use nalgebra::{DMatrix, DVector};

/// How one parameter's bounds are removed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Unbound {
    /// No bounds: `x = u`.
    Identity,
    /// `x > lo`: `x = lo + e^u`.
    Lower(f64),
    /// `x < hi`: `x = hi − e^u`.
    Upper(f64),
    /// `lo < x < hi`: `x = lo + (hi − lo) / (1 + e^{−u})`.
    Both(f64, f64),
}

impl Unbound {
    /// The map of the bounds `(lo, hi)` (infinite: none).
    pub fn of((lo, hi): (f64, f64)) -> Self {
        match (lo.is_finite(), hi.is_finite()) {
            (false, false) => Unbound::Identity,
            (true, false) => Unbound::Lower(lo),
            (false, true) => Unbound::Upper(hi),
            (true, true) => Unbound::Both(lo, hi),
        }
    }

    /// `u` of a value strictly inside the bounds (a value on a bound is moved 1e-9 of the range,
    /// or 1e-9 of its magnitude, inside).
    pub fn to_free(self, x: f64) -> f64 {
        let inside = |d: f64, scale: f64| d.max(1e-9 * scale.max(1e-300));
        match self {
            Unbound::Identity => x,
            Unbound::Lower(lo) => inside(x - lo, x.abs().max(1.0)).ln(),
            Unbound::Upper(hi) => inside(hi - x, x.abs().max(1.0)).ln(),
            Unbound::Both(lo, hi) => {
                let w = hi - lo;
                let (a, b) = (inside(x - lo, w), inside(hi - x, w));
                (a / b).ln()
            }
        }
    }

    /// `(x, dx/du, log |dx/du|, d log|dx/du| / du)` at `u`.
    pub fn to_bounded(self, u: f64) -> (f64, f64, f64, f64) {
        match self {
            Unbound::Identity => (u, 1.0, 0.0, 0.0),
            Unbound::Lower(lo) => {
                let e = u.exp();
                (lo + e, e, u, 1.0)
            }
            Unbound::Upper(hi) => {
                let e = u.exp();
                (hi - e, -e, u, 1.0)
            }
            Unbound::Both(lo, hi) => {
                let w = hi - lo;
                // σ(u) and 1 − σ(u) without cancellation for large |u|.
                let (s, c) = if u >= 0.0 {
                    let e = (-u).exp();
                    (1.0 / (1.0 + e), e / (1.0 + e))
                } else {
                    let e = u.exp();
                    (e / (1.0 + e), 1.0 / (1.0 + e))
                };
                let x = if s <= 0.5 { lo + w * s } else { hi - w * c };
                let jac = w * s * c;
                (x, jac, w.ln() + s.ln() + c.ln(), c - s)
            }
        }
    }
}

/// The sampler's coordinates z of the parameter vector x (see the module docs).
#[derive(Debug, Clone)]
pub struct Coordinates {
    /// Each parameter's bounds' map.
    pub maps: Vec<Unbound>,
    /// û, the Laplace mode in u.
    pub centre: DVector<f64>,
    /// L, lower triangular, `L Lᵀ` the Laplace covariance in u.
    pub scale: DMatrix<f64>,
}

/// x at z, with the log-Jacobian of the bounds' maps and what turns a gradient in x into one
/// in z ([`Coordinates::gradient`]).
#[derive(Debug, Clone)]
pub struct Mapped {
    /// The parameter vector.
    pub x: DVector<f64>,
    /// `Σ log |dx_i/du_i|`.
    pub log_jacobian: f64,
    /// `dx_i/du_i`.
    pub dx_du: DVector<f64>,
    /// `∂ log |dx_i/du_i| / ∂u_i`.
    pub dlogjac_du: DVector<f64>,
}

impl Coordinates {
    /// The coordinates centred on `mode` (x) with covariance `cov` (x; its Cholesky factor after
    /// the bounds' maps, or, when that fails, its diagonal) for parameters with `bounds`.
    pub fn new(mode: &DVector<f64>, cov: &DMatrix<f64>, bounds: &[(f64, f64)]) -> Self {
        let maps: Vec<Unbound> = bounds.iter().map(|&b| Unbound::of(b)).collect();
        let centre = DVector::from_iterator(
            mode.len(),
            maps.iter().zip(mode.iter()).map(|(m, &x)| m.to_free(x)),
        );
        // du/dx at the mode.
        let du_dx: Vec<f64> = maps
            .iter()
            .zip(centre.iter())
            .map(|(m, &u)| 1.0 / m.to_bounded(u).1)
            .collect();
        let n = mode.len();
        let cov_u = DMatrix::from_fn(n, n, |i, j| du_dx[i] * cov[(i, j)] * du_dx[j]);
        let scale = match cov_u.clone().cholesky() {
            Some(c) if cov_u.iter().all(|v| v.is_finite()) => c.l(),
            _ => DMatrix::from_fn(n, n, |i, j| {
                let v = cov_u[(i, i)];
                if i == j && v.is_finite() && v > 0.0 {
                    v.sqrt()
                } else if i == j {
                    1.0
                } else {
                    0.0
                }
            }),
        };
        Coordinates {
            maps,
            centre,
            scale,
        }
    }

    /// Number of parameters.
    pub fn len(&self) -> usize {
        self.maps.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.maps.is_empty()
    }

    /// x at z.
    pub fn map(&self, z: &[f64]) -> Mapped {
        let u = &self.centre + &self.scale * DVector::from_column_slice(z);
        let n = self.len();
        let mut out = Mapped {
            x: DVector::zeros(n),
            log_jacobian: 0.0,
            dx_du: DVector::zeros(n),
            dlogjac_du: DVector::zeros(n),
        };
        for (i, m) in self.maps.iter().enumerate() {
            let (x, j, lj, dlj) = m.to_bounded(u[i]);
            out.x[i] = x;
            out.dx_du[i] = j;
            out.log_jacobian += lj;
            out.dlogjac_du[i] = dlj;
        }
        out
    }

    /// z of x (x strictly inside its bounds).
    pub fn z_of(&self, x: &DVector<f64>) -> DVector<f64> {
        let u = DVector::from_iterator(
            x.len(),
            self.maps.iter().zip(x.iter()).map(|(m, &x)| m.to_free(x)),
        );
        self.scale
            .solve_lower_triangular(&(u - &self.centre))
            .unwrap_or_else(|| DVector::zeros(x.len()))
    }

    /// `∂/∂z` of `log p(x(z)) + log|dx/du|`, from `∂ log p/∂x` at `m`.
    pub fn gradient(&self, m: &Mapped, dlogp_dx: &DVector<f64>) -> DVector<f64> {
        let g_u = dlogp_dx.component_mul(&m.dx_du) + &m.dlogjac_du;
        self.scale.tr_mul(&g_u)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_maps_invert_and_their_derivatives_match_differences() {
        for m in [
            Unbound::Identity,
            Unbound::Lower(0.5),
            Unbound::Upper(-1e-6),
            Unbound::Both(0.5, 3.0),
        ] {
            for u in [-3.0, -0.4, 0.0, 0.7, 2.5] {
                let (x, j, lj, dlj) = m.to_bounded(u);
                assert!((m.to_free(x) - u).abs() < 1e-9, "{m:?} {u}");
                let h = 1e-6;
                let fd = (m.to_bounded(u + h).0 - m.to_bounded(u - h).0) / (2.0 * h);
                assert!((fd - j).abs() < 1e-6 * j.abs().max(1.0), "{m:?} {u}");
                assert!((lj - j.abs().ln()).abs() < 1e-12);
                let fdl = (m.to_bounded(u + h).2 - m.to_bounded(u - h).2) / (2.0 * h);
                assert!((fdl - dlj).abs() < 1e-6, "{m:?} {u}");
            }
        }
    }

    #[test]
    fn the_whitened_gradient_is_the_chain_rule() {
        let mode = DVector::from_vec(vec![1.8, -5.0, 0.2]);
        let cov = DMatrix::from_row_slice(
            3,
            3,
            &[0.01, -0.004, 0.0, -0.004, 0.04, 0.001, 0.0, 0.001, 0.09],
        );
        let c = Coordinates::new(
            &mode,
            &cov,
            &[
                (0.5, 3.0),
                (-50.0, -1e-6),
                (f64::NEG_INFINITY, f64::INFINITY),
            ],
        );
        // log p(x) = −½ Σ x², so ∂/∂x = −x.
        let f = |z: &[f64]| {
            let m = c.map(z);
            -0.5 * m.x.norm_squared() + m.log_jacobian
        };
        let z = [0.3, -0.7, 1.1];
        let m = c.map(&z);
        let g = c.gradient(&m, &(-&m.x));
        for i in 0..3 {
            let h = 1e-6;
            let (mut a, mut b) = (z, z);
            a[i] += h;
            b[i] -= h;
            let fd = (f(&a) - f(&b)) / (2.0 * h);
            assert!(
                (fd - g[i]).abs() < 1e-6 * fd.abs().max(1.0),
                "{i}: {fd} vs {}",
                g[i]
            );
        }
        let back = c.z_of(&m.x);
        assert!((back - DVector::from_column_slice(&z)).amax() < 1e-8);
    }
}
