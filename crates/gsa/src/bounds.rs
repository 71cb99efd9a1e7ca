//! Parameter ranges and the map from the unit interval onto them.

use serde::{Deserialize, Serialize};

/// How a unit coordinate is spread over a parameter's range.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Scale {
    /// Uniform in `x`.
    #[default]
    Linear,
    /// Uniform in `ln(x)`: for parameters that span orders of magnitude (resistances,
    /// compliances), so each decade gets the same share of the samples.
    Log,
}

/// A parameter's range `[lower, upper]` and its scale.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    /// Lower end of the range.
    pub lower: f64,
    /// Upper end of the range.
    pub upper: f64,
    /// How samples spread over the range (linear unless given).
    #[serde(default)]
    pub scale: Scale,
}

impl Bounds {
    /// `[lower, upper]`, sampled uniformly.
    pub fn linear(lower: f64, upper: f64) -> Self {
        Bounds { lower, upper, scale: Scale::Linear }
    }

    /// `[lower, upper]`, sampled uniformly in `ln(x)` (both ends must be positive).
    pub fn log(lower: f64, upper: f64) -> Self {
        Bounds { lower, upper, scale: Scale::Log }
    }

    /// Map a unit coordinate `u` in `[0, 1]` onto the range.
    ///
    /// Linear: `u * (upper - lower) + lower`, the same operations in the same order as SALib's
    /// `scale_samples`, so designs agree with SALib's bit for bit. Log:
    /// `exp(ln lower + u (ln upper - ln lower))`, clamped to `[lower, upper]` because `exp(ln x)`
    /// may round one ulp outside the range and a sampled value must never leave its bounds.
    pub fn map(&self, u: f64) -> f64 {
        match self.scale {
            Scale::Linear => u * (self.upper - self.lower) + self.lower,
            Scale::Log => {
                let (a, b) = (self.lower.ln(), self.upper.ln());
                (u * (b - a) + a).exp().clamp(self.lower, self.upper)
            }
        }
    }

    /// Inverse of [`Bounds::map`]: the unit coordinate of `x` (not clamped).
    pub fn unmap(&self, x: f64) -> f64 {
        match self.scale {
            Scale::Linear => (x - self.lower) / (self.upper - self.lower),
            Scale::Log => {
                let (a, b) = (self.lower.ln(), self.upper.ln());
                (x.ln() - a) / (b - a)
            }
        }
    }

    /// `Ok` when both ends are finite, `lower < upper`, and both are positive on a log scale.
    pub fn validate(&self) -> Result<(), String> {
        if !self.lower.is_finite() || !self.upper.is_finite() {
            return Err(format!("bounds must be finite numbers (got lower = {}, upper = {})", self.lower, self.upper));
        }
        if self.lower >= self.upper {
            return Err(format!("lower bound {} must be less than upper bound {}", self.lower, self.upper));
        }
        if self.scale == Scale::Log && self.lower <= 0.0 {
            return Err(format!("log-scale bounds must be positive (got lower = {}, upper = {})", self.lower, self.upper));
        }
        Ok(())
    }
}
