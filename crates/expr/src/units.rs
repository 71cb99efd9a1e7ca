//! The table of known units: the one place that says what each unit name means.
//!
//! The grammar (`grammar/expr.pest`, rule `unit_name`) lists the same names, because a PEG cannot
//! consult this table while parsing; a test checks that the two lists agree.

use crate::dim::Dim;

/// One known unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnitDef {
    /// The name as written in expressions, e.g. `mmHg`.
    pub name: &'static str,
    /// The value of one of this unit in internal units (mmHg, ml, s, cm; mass in mmHg*cm*s^2).
    pub factor: f64,
    /// Its dimension.
    pub dim: Dim,
    /// One line for documentation.
    pub description: &'static str,
}

/// One mmHg in pascal. The conventional millimetre of mercury is defined as exactly
/// 13.5951 g/cm^3 * 9.80665 m/s^2 * 1 mm = 133.322387415 Pa (the 1333.22 dyn/cm^2 often quoted
/// is this value rounded).
pub const MMHG_IN_PA: f64 = 133.322387415;

/// One mmHg in dyn/cm^2 (1 Pa = 10 dyn/cm^2).
pub const MMHG_IN_DYN_PER_CM2: f64 = MMHG_IN_PA * 10.0;

/// One gram in internal mass units. The internal mass unit is mmHg*cm*s^2 (pressure times
/// length times time squared), and mmHg*cm*s^2 = 1333.22 dyn/cm^2 * cm * s^2 = 1333.22 g.
const GRAM: f64 = 1.0 / MMHG_IN_DYN_PER_CM2;
/// One dyn = g*cm/s^2 in internal units (mmHg*cm^2).
const DYN: f64 = GRAM;
/// One pascal in mmHg.
const PASCAL: f64 = 1.0 / MMHG_IN_PA;

const fn unit(name: &'static str, factor: f64, dim: Dim, description: &'static str) -> UnitDef {
    UnitDef { name, factor, dim, description }
}

static UNITS: &[UnitDef] = &[
    // time
    unit("s", 1.0, Dim::TIME, "second (internal unit of time)"),
    unit("ms", 1e-3, Dim::TIME, "millisecond"),
    unit("min", 60.0, Dim::TIME, "minute"),
    unit("Hz", 1.0, Dim::RATE, "hertz, 1/s"),
    // length, area, volume
    unit("cm", 1.0, Dim::LENGTH, "centimetre (internal unit of length)"),
    unit("mm", 0.1, Dim::LENGTH, "millimetre"),
    unit("m", 100.0, Dim::LENGTH, "metre"),
    unit("ml", 1.0, Dim::VOLUME, "millilitre, cm^3 (internal unit of volume)"),
    unit("mL", 1.0, Dim::VOLUME, "millilitre, cm^3 (same as ml)"),
    unit("l", 1000.0, Dim::VOLUME, "litre"),
    unit("L", 1000.0, Dim::VOLUME, "litre (same as l)"),
    // mass and force
    unit("g", GRAM, Dim::MASS, "gram (1 g = 1/1333.22 mmHg*cm*s^2)"),
    unit("kg", 1000.0 * GRAM, Dim::MASS, "kilogram"),
    unit("dyn", DYN, Dim::FORCE, "dyne, g*cm/s^2"),
    unit("N", 1e5 * DYN, Dim::FORCE, "newton, kg*m/s^2 = 1e5 dyn"),
    // pressure
    unit("mmHg", 1.0, Dim::PRESSURE, "millimetre of mercury, 133.322 Pa (internal unit of pressure)"),
    unit("Pa", PASCAL, Dim::PRESSURE, "pascal, N/m^2 = 10 dyn/cm^2"),
    unit("kPa", 1000.0 * PASCAL, Dim::PRESSURE, "kilopascal"),
    unit("cmH2O", 98.0665 * PASCAL, Dim::PRESSURE, "centimetre of water, 98.0665 Pa"),
    // dimensionless
    unit("%", 0.01, Dim::DIMENSIONLESS, "percent, 0.01"),
];

/// All known units, in a stable order suitable for documentation.
pub fn known_units() -> &'static [UnitDef] {
    UNITS
}

/// Look a unit up by its exact (case-sensitive) name.
pub fn find_unit(name: &str) -> Option<&'static UnitDef> {
    UNITS.iter().find(|u| u.name == name)
}
