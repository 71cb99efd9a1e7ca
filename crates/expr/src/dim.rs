//! Physical dimensions and quantities.
//!
//! circuitc computes in one internal unit system: pressure in mmHg, volume in ml, time in s,
//! hence length in cm and mass in mmHg*cm*s^2 (= 1333.22 g). A [`Dim`] is a vector of exponents
//! of mass, length and time; the internal unit of a dimension is the matching product of those
//! base units, so a value with a `Dim` is always a number in internal units.

use std::fmt;

use serde::{Deserialize, Serialize};

/// Exponents of mass, length and time.
///
/// Mass rather than pressure is a base so that the textbook unit definitions (dyn = g*cm/s^2,
/// Pa = N/m^2) carry over unchanged; [`Display`](fmt::Display) translates back to the
/// circuit-friendly mmHg/ml/s form.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct Dim {
    /// Exponent of mass.
    pub mass: i8,
    /// Exponent of length.
    pub length: i8,
    /// Exponent of time.
    pub time: i8,
}

const fn dim(mass: i8, length: i8, time: i8) -> Dim {
    Dim { mass, length, time }
}

impl Dim {
    /// A pure number (all exponents zero).
    pub const DIMENSIONLESS: Dim = dim(0, 0, 0);
    /// s
    pub const TIME: Dim = dim(0, 0, 1);
    /// cm
    pub const LENGTH: Dim = dim(0, 1, 0);
    /// cm^2
    pub const AREA: Dim = dim(0, 2, 0);
    /// ml
    pub const VOLUME: Dim = dim(0, 3, 0);
    /// mmHg (force per area: mass / (length * time^2))
    pub const PRESSURE: Dim = dim(1, -1, -2);
    /// ml/s
    pub const FLOW: Dim = dim(0, 3, -1);
    /// mmHg*s/ml
    pub const RESISTANCE: Dim = dim(1, -4, -1);
    /// ml/mmHg
    pub const COMPLIANCE: Dim = dim(-1, 4, 2);
    /// mmHg/ml
    pub const ELASTANCE: Dim = dim(1, -4, -2);
    /// mmHg*s^2/ml
    pub const INERTANCE: Dim = dim(1, -4, 0);
    /// mass per volume, e.g. g/cm^3; internally mmHg*s^2/cm^2
    pub const DENSITY: Dim = dim(1, -3, 0);
    /// 1/s
    pub const RATE: Dim = dim(0, 0, -1);
    /// 1/(mmHg*s), e.g. the opening and closing rate coefficients of a Mynard valve
    pub const VALVE_RATE: Dim = dim(-1, 1, 1);
    /// mass: mmHg*cm*s^2 internally (= 1333.22 g)
    pub const MASS: Dim = dim(1, 0, 0);
    /// force: dyn, N; internally mmHg*cm^2
    pub const FORCE: Dim = dim(1, 1, -2);

    /// The named dimensions, for [`Dim::name`] and for error messages.
    const NAMED: &'static [(Dim, &'static str)] = &[
        (Dim::DIMENSIONLESS, "dimensionless"),
        (Dim::TIME, "time"),
        (Dim::LENGTH, "length"),
        (Dim::AREA, "area"),
        (Dim::VOLUME, "volume"),
        (Dim::PRESSURE, "pressure"),
        (Dim::FLOW, "flow"),
        (Dim::RESISTANCE, "resistance"),
        (Dim::COMPLIANCE, "compliance"),
        (Dim::ELASTANCE, "elastance"),
        (Dim::INERTANCE, "inertance"),
        (Dim::DENSITY, "density"),
        (Dim::RATE, "rate"),
        (Dim::VALVE_RATE, "valve rate"),
        (Dim::MASS, "mass"),
        (Dim::FORCE, "force"),
    ];

    /// The dimension mass^mass length^length time^time.
    pub const fn new(mass: i8, length: i8, time: i8) -> Dim {
        dim(mass, length, time)
    }

    /// The everyday name of this dimension ("pressure", "resistance", ...), if it has one.
    pub fn name(&self) -> Option<&'static str> {
        Dim::NAMED.iter().find(|(d, _)| d == self).map(|(_, name)| *name)
    }

    /// Whether all exponents are zero.
    pub fn is_dimensionless(&self) -> bool {
        *self == Dim::DIMENSIONLESS
    }

    /// Product of quantities: exponents add. `None` if an exponent leaves the i8 range.
    pub fn checked_mul(self, other: Dim) -> Option<Dim> {
        Some(dim(self.mass.checked_add(other.mass)?, self.length.checked_add(other.length)?, self.time.checked_add(other.time)?))
    }

    /// Quotient of quantities: exponents subtract. `None` if an exponent leaves the i8 range.
    pub fn checked_div(self, other: Dim) -> Option<Dim> {
        Some(dim(self.mass.checked_sub(other.mass)?, self.length.checked_sub(other.length)?, self.time.checked_sub(other.time)?))
    }

    /// Integer power. `None` if an exponent leaves the i8 range.
    pub fn checked_powi(self, n: i32) -> Option<Dim> {
        let scale = |e: i8| -> Option<i8> { i8::try_from(i32::from(e).checked_mul(n)?).ok() };
        Some(dim(scale(self.mass)?, scale(self.length)?, scale(self.time)?))
    }

    /// Power with a real exponent: every exponent times `p` must be an integer (so `cm^2` may be
    /// raised to 0.5 but `cm` may not).
    pub fn checked_powf(self, p: f64) -> Option<Dim> {
        let scale = |e: i8| -> Option<i8> {
            let x = f64::from(e) * p;
            let r = x.round();
            // A tolerance so that (cm^3)^(1/3) works although 1/3 is not exact in binary.
            if (x - r).abs() > 1e-9 || r.abs() > 127.0 {
                None
            } else {
                Some(r as i8)
            }
        };
        Some(dim(scale(self.mass)?, scale(self.length)?, scale(self.time)?))
    }
}

impl fmt::Display for Dim {
    /// The internal unit of this dimension, in the form a circuit modeller would write it:
    /// `mmHg`, `ml/s`, `mmHg*s/ml`, `ml/mmHg`, `1/(mmHg*s)`, `cm^2`, `mmHg*s^2/cm^2`; `1` when
    /// dimensionless.
    ///
    /// Mass appears as a power of mmHg (which carries mass^1 length^-1 time^-2); the remaining
    /// length is written in ml when it is a multiple of three and in cm otherwise.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = i32::from(self.mass);
        let len = i32::from(self.length) + p;
        let time = i32::from(self.time) + 2 * p;
        let (len_unit, len_exp) = if len % 3 == 0 { ("ml", len / 3) } else { ("cm", len) };
        let factors = [("mmHg", p), (len_unit, len_exp), ("s", time)];
        let write_group = |f: &mut fmt::Formatter<'_>, group: &[(&str, i32)]| -> fmt::Result {
            for (i, (unit, e)) in group.iter().enumerate() {
                if i > 0 {
                    f.write_str("*")?;
                }
                if *e == 1 {
                    write!(f, "{unit}")?;
                } else {
                    write!(f, "{unit}^{e}")?;
                }
            }
            Ok(())
        };
        let num: Vec<(&str, i32)> = factors.iter().copied().filter(|(_, e)| *e > 0).collect();
        let den: Vec<(&str, i32)> = factors.iter().filter(|(_, e)| *e < 0).map(|(u, e)| (*u, -e)).collect();
        if num.is_empty() {
            f.write_str("1")?;
        } else {
            write_group(f, &num)?;
        }
        match den.len() {
            0 => Ok(()),
            1 => {
                f.write_str("/")?;
                write_group(f, &den)
            }
            _ => {
                f.write_str("/(")?;
                write_group(f, &den)?;
                f.write_str(")")
            }
        }
    }
}

/// A value in internal units with its dimension, if it has one.
///
/// `dim: None` marks a bare number written without a unit (or computed only from such numbers,
/// `pi` and dimensionless functions): it is taken in the internal unit of whatever dimension is
/// expected where it is used, so `R: 0.8` means 0.8 mmHg*s/ml. `Some(Dim::DIMENSIONLESS)` is a
/// number that is known to be dimensionless, such as `50 %` or `t/T`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quantity {
    /// The value in internal units (mmHg, ml, s and what follows from them).
    pub value: f64,
    /// The dimension; `None` for a bare number.
    pub dim: Option<Dim>,
}

impl Quantity {
    /// A value in internal units with the given dimension (or `None`: a bare number).
    pub const fn new(value: f64, dim: Option<Dim>) -> Quantity {
        Quantity { value, dim }
    }

    /// A bare number, without a unit.
    pub const fn unitless(value: f64) -> Quantity {
        Quantity { value, dim: None }
    }

    /// A value in the internal unit of `dim`.
    pub const fn with_dim(value: f64, dim: Dim) -> Quantity {
        Quantity { value, dim: Some(dim) }
    }

    /// Whether this quantity can be used where `expected` is wanted: bare numbers fit anywhere.
    pub fn fits(&self, expected: Dim) -> bool {
        self.dim.is_none_or(|d| d == expected)
    }
}

impl fmt::Display for Quantity {
    /// `0.8 s`, `5 ml/s`, `2/s`; a bare number or a dimensionless one prints without a unit.
    /// The form parses back as the same quantity.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.dim {
            Some(d) if !d.is_dimensionless() => {
                let unit = d.to_string();
                match unit.strip_prefix("1/") {
                    Some(per) => write!(f, "{}/{per}", self.value),
                    None => write!(f, "{} {unit}", self.value),
                }
            }
            _ => write!(f, "{}", self.value),
        }
    }
}

/// How a dimension reads in an error message: "pressure (mmHg)", or "mmHg*cm^3" when it has no
/// name, or "a bare number" for `None`.
pub(crate) fn describe(dim: Option<Dim>) -> String {
    match dim {
        None => "a bare number".to_string(),
        Some(d) if d.is_dimensionless() => "dimensionless".to_string(),
        Some(d) => match d.name() {
            Some(name) => format!("{name} ({d})"),
            None => format!("{d}"),
        },
    }
}
