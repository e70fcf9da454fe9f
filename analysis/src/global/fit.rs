//! Least-squares fits with the chi^2 of Eq. B1:
//! chi^2 = sum_i [(y_i - f(x_i, a)) / sigma_i]^2.
//!
//! Linear models are solved in closed form; nonlinear ones with argmin's
//! Gauss-Newton method with a backtracking (Armijo) line search. Parameter
//! covariances are (J^T W J)^-1, multiplied by chi^2_red when that exceeds 1
//! (the data scatter more than their error bars say, so the formal errors
//! would be too small); a fit consistent with its errors keeps the formal
//! covariance.

use argmin::core::{Executor, Jacobian, Operator, State};
use argmin::solver::gaussnewton::GaussNewtonLS;
use argmin::solver::linesearch::BacktrackingLineSearch;
use argmin::solver::linesearch::condition::ArmijoCondition;
use nalgebra::{DMatrix, DVector};

use crate::error::{Error, Result};

/// The factor that multiplies a formal covariance: max(1, chi^2_red).
pub fn error_scale(chi2_red: f64) -> f64 {
    if chi2_red.is_finite() {
        chi2_red.max(1.0)
    } else {
        1.0
    }
}

/// A straight-line fit y = a + b x.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineFit {
    /// Intercept a.
    pub intercept: f64,
    /// Slope b.
    pub slope: f64,
    /// Error of the slope (scaled by [`error_scale`]).
    pub slope_err: f64,
    /// chi^2 per degree of freedom (NaN with two points).
    pub chi2_red: f64,
    /// Number of points.
    pub n: usize,
}

/// Weighted least-squares straight line through `(x, y ± sigma)`.
pub fn line(x: &[f64], y: &[f64], sigma: &[f64]) -> Result<LineFit> {
    let n = x.len();
    if n < 2 {
        return Err(Error::Diagnostic(format!(
            "a straight-line fit needs at least 2 points, got {n}"
        )));
    }
    let (mut s, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..n {
        let w = 1.0 / (sigma[i] * sigma[i]);
        s += w;
        sx += w * x[i];
        sy += w * y[i];
        sxx += w * x[i] * x[i];
        sxy += w * x[i] * y[i];
    }
    let det = s * sxx - sx * sx;
    if !(det > 0.0 && det.is_finite()) {
        return Err(Error::Diagnostic(
            "straight-line fit: the points do not determine a slope".into(),
        ));
    }
    let slope = (s * sxy - sx * sy) / det;
    let intercept = (sxx * sy - sx * sxy) / det;
    let chi2: f64 = (0..n)
        .map(|i| ((y[i] - intercept - slope * x[i]) / sigma[i]).powi(2))
        .sum();
    let chi2_red = if n > 2 {
        chi2 / (n - 2) as f64
    } else {
        f64::NAN
    };
    Ok(LineFit {
        intercept,
        slope,
        slope_err: (s / det * error_scale(chi2_red)).sqrt(),
        chi2_red,
        n,
    })
}

/// A fit of y = a g(x), linear in its one parameter a.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScaleFit {
    /// The parameter a.
    pub a: f64,
    /// Its error (scaled by [`error_scale`]).
    pub a_err: f64,
    /// chi^2 per degree of freedom (NaN with one point).
    pub chi2_red: f64,
}

/// Closed-form weighted least squares of `y ± sigma` against `a g`:
/// a = sum(w g y) / sum(w g^2), var(a) = 1 / sum(w g^2), w = 1/sigma^2.
pub fn scale(g: &[f64], y: &[f64], sigma: &[f64]) -> Result<ScaleFit> {
    let n = g.len();
    let (mut sgy, mut sgg) = (0.0, 0.0);
    for i in 0..n {
        let w = 1.0 / (sigma[i] * sigma[i]);
        sgy += w * g[i] * y[i];
        sgg += w * g[i] * g[i];
    }
    if !(sgg > 0.0 && sgg.is_finite()) {
        return Err(Error::Diagnostic(
            "the model vanishes at every point: nothing to fit".into(),
        ));
    }
    let a = sgy / sgg;
    let chi2: f64 = (0..n).map(|i| ((y[i] - a * g[i]) / sigma[i]).powi(2)).sum();
    let chi2_red = if n > 1 {
        chi2 / (n - 1) as f64
    } else {
        f64::NAN
    };
    Ok(ScaleFit {
        a,
        a_err: (error_scale(chi2_red) / sgg).sqrt(),
        chi2_red,
    })
}

/// A model f(x; p) returning its value and its gradient with respect to p.
pub type Model<'a> = &'a (dyn Fn(&[f64], f64) -> (f64, Vec<f64>) + Sync);

/// A nonlinear fit: parameters and their covariance.
#[derive(Clone, Debug, PartialEq)]
pub struct NonlinearFit {
    /// Best-fit parameters.
    pub params: Vec<f64>,
    /// Covariance of the parameters (scaled by [`error_scale`]).
    pub cov: DMatrix<f64>,
    /// chi^2 per degree of freedom.
    pub chi2_red: f64,
}

impl NonlinearFit {
    /// The error of parameter `k`.
    pub fn err(&self, k: usize) -> f64 {
        self.cov[(k, k)].sqrt()
    }
}

struct Residuals<'a> {
    model: Model<'a>,
    x: &'a [f64],
    y: &'a [f64],
    sigma: &'a [f64],
}

impl Operator for Residuals<'_> {
    type Param = DVector<f64>;
    type Output = DVector<f64>;

    fn apply(&self, p: &DVector<f64>) -> std::result::Result<DVector<f64>, argmin::core::Error> {
        Ok(DVector::from_iterator(
            self.x.len(),
            (0..self.x.len())
                .map(|i| ((self.model)(p.as_slice(), self.x[i]).0 - self.y[i]) / self.sigma[i]),
        ))
    }
}

impl Jacobian for Residuals<'_> {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;

    fn jacobian(&self, p: &DVector<f64>) -> std::result::Result<DMatrix<f64>, argmin::core::Error> {
        let mut j = DMatrix::zeros(self.x.len(), p.len());
        for i in 0..self.x.len() {
            let (_, grad) = (self.model)(p.as_slice(), self.x[i]);
            for (k, g) in grad.iter().enumerate() {
                j[(i, k)] = g / self.sigma[i];
            }
        }
        Ok(j)
    }
}

/// Fits `model` to `(x, y ± sigma)` from the starting point `p0` by
/// Gauss-Newton with a backtracking line search (argmin).
pub fn gauss_newton(
    model: Model<'_>,
    x: &[f64],
    y: &[f64],
    sigma: &[f64],
    p0: &[f64],
) -> Result<NonlinearFit> {
    let np = p0.len();
    if x.len() <= np {
        return Err(Error::Diagnostic(format!(
            "a fit of {np} parameters needs more than {np} points, got {}",
            x.len()
        )));
    }
    let problem = Residuals { model, x, y, sigma };
    let fail = |e: argmin::core::Error| Error::Diagnostic(format!("fit failed: {e}"));
    let ls = BacktrackingLineSearch::new(ArmijoCondition::new(1e-4).map_err(fail)?);
    let solver = GaussNewtonLS::new(ls);
    let res = Executor::new(problem, solver)
        .configure(|s| s.param(DVector::from_column_slice(p0)).max_iters(100))
        .run()
        .map_err(fail)?;
    let best = res
        .state()
        .get_best_param()
        .cloned()
        .ok_or_else(|| Error::Diagnostic("fit failed: no parameters".into()))?;
    let problem = Residuals { model, x, y, sigma };
    let r = problem.apply(&best).map_err(fail)?;
    let j = problem.jacobian(&best).map_err(fail)?;
    let chi2 = r.norm_squared();
    let chi2_red = chi2 / (x.len() - np) as f64;
    let cov = (j.transpose() * &j)
        .try_inverse()
        .ok_or_else(|| Error::Diagnostic("fit failed: singular normal matrix".into()))?
        * error_scale(chi2_red);
    if !best.iter().all(|v| v.is_finite()) {
        return Err(Error::Diagnostic(
            "fit failed: non-finite parameters".into(),
        ));
    }
    Ok(NonlinearFit {
        params: best.as_slice().to_vec(),
        cov,
        chi2_red,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_recovers_an_exact_line() {
        let x = [0.0, 1.0, 2.0, 3.0];
        let y: Vec<f64> = x.iter().map(|v| 1.0 - 2.0 * v).collect();
        let f = line(&x, &y, &[0.1; 4]).unwrap();
        assert!((f.slope + 2.0).abs() < 1e-12 && (f.intercept - 1.0).abs() < 1e-12);
        // Formal error of the slope for unit spacing: sigma / sqrt(sum (x - xbar)^2).
        assert!((f.slope_err - 0.1 / 5f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn gauss_newton_fits_a_gaussian_in_ln_h() {
        let model = |p: &[f64], z: f64| {
            let h = p[1].exp();
            let f = p[0].exp() * (-0.5 * z * z / (h * h)).exp();
            (f, vec![f, f * z * z / (h * h)])
        };
        let z: Vec<f64> = (0..41).map(|i| -2.0 + 0.1 * i as f64).collect();
        let y: Vec<f64> = z
            .iter()
            .map(|&v| model(&[2f64.ln(), 0.7f64.ln()], v).0)
            .collect();
        let s = vec![0.01; z.len()];
        let f = gauss_newton(&model, &z, &y, &s, &[0.0, 0.0]).unwrap();
        assert!((f.params[1].exp() - 0.7).abs() < 1e-8, "{:?}", f.params);
        assert!((f.params[0].exp() - 2.0).abs() < 1e-8);
    }
}
