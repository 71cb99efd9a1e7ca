//! Local (one-at-a-time) sensitivity: the normalised derivative `sigma = (dy/y) / (dx/x)`.
//!
//! With `x+ = x (1 + h)` and `x- = x (1 - h)`, `dx/x = h`. For `y = x^p`, the forward
//! difference gives `((1 + h)^p - 1) / h = p + p (p - 1) h / 2 + O(h^2)` and the central one
//! `((1 + h)^p - (1 - h)^p) / (2h) = p + p (p - 1) (p - 2) h^2 / 6 + O(h^4)`.

/// Forward (one-sided) difference: `((y+ - y0) / y0) / h`, with `y+` evaluated at
/// `x (1 + rel_step)`. The paper's choice (h = +1 %). NaN when `y0` or `rel_step` is zero,
/// where a relative change is undefined.
pub fn local_sensitivity_forward(y0: f64, y_plus: f64, rel_step: f64) -> f64 {
    if y0 == 0.0 || rel_step == 0.0 {
        return f64::NAN;
    }
    ((y_plus - y0) / y0) / rel_step
}

/// Central difference: `((y+ - y-) / (2 y0)) / h`, with `y±` at `x (1 ± rel_step)`;
/// error `O(h^2)` instead of `O(h)`. NaN when `y0` or `rel_step` is zero.
pub fn local_sensitivity_central(y0: f64, y_minus: f64, y_plus: f64, rel_step: f64) -> f64 {
    if y0 == 0.0 || rel_step == 0.0 {
        return f64::NAN;
    }
    ((y_plus - y_minus) / (2.0 * y0)) / rel_step
}
