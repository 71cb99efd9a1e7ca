//! JSON has no NaN: serde_json writes a non-finite float as `null` (an undefined index, a
//! failed point's metric). These read `null` back as NaN, for `#[serde(deserialize_with)]`.

use crate::Named;
use serde::{Deserialize, Deserializer};

/// A float, `null` read as NaN.
pub fn f64<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// An optional float that is present when written: `null` is `Some(NaN)` (absent is `None`,
/// with `#[serde(default)]`).
pub fn some_f64<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    Ok(Some(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN)))
}

/// Named floats, `null` values read as NaN.
pub fn named<'de, D: Deserializer<'de>>(d: D) -> Result<Named<f64>, D::Error> {
    let m = Named::<Option<f64>>::deserialize(d)?;
    Ok(m.0.into_iter().map(|(k, v)| (k, v.unwrap_or(f64::NAN))).collect())
}

/// Named rows of named floats, `null` values read as NaN.
pub fn named2<'de, D: Deserializer<'de>>(d: D) -> Result<Named<Named<f64>>, D::Error> {
    let m = Named::<Named<Option<f64>>>::deserialize(d)?;
    Ok(m.0.into_iter().map(|(k, row)| (k, row.0.into_iter().map(|(p, v)| (p, v.unwrap_or(f64::NAN))).collect())).collect())
}
