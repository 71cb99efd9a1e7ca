//! Unit conversions against physical definitions and hand calculations.

mod common;
use circuitc_expr::{known_units, unit_factor, Dim, ErrorKind};
use common::*;

/// 1 mmHg in dyn/cm^2 as usually quoted, rounded to six figures (exactly 1333.22387415), so
/// conversions are checked against it to 5e-6.
const MMHG_DYN: f64 = 1333.22;
const ROUNDED: f64 = 5e-6;
const EXACT: f64 = 1e-12;

#[test]
fn spec_examples() {
    assert_quantity("103.4 dyn*s/cm^5", 103.4 / MMHG_DYN, Some(Dim::RESISTANCE), ROUNDED);
    assert_quantity("0.00061 ml/(dyn/cm^2)", 0.00061 * MMHG_DYN, Some(Dim::COMPLIANCE), ROUNDED);
    assert_quantity("5 cm^2", 5.0, Some(Dim::AREA), EXACT);
    assert_quantity("1.06 g/cm^3", 1.06 / MMHG_DYN, Some(Dim::DENSITY), ROUNDED);
    assert_quantity("800 ms", 0.8, Some(Dim::TIME), EXACT);
    assert_quantity("1 kPa", 1000.0 / 133.322, Some(Dim::PRESSURE), ROUNDED);
    assert_quantity("50 %", 0.5, Some(Dim::DIMENSIONLESS), EXACT);
    assert_quantity("0.8 mmHg/ml", 0.8, Some(Dim::ELASTANCE), EXACT);
}

#[test]
fn unit_with_or_without_space() {
    assert_quantity("800ms", 0.8, Some(Dim::TIME), EXACT);
    assert_quantity("5cm^2", 5.0, Some(Dim::AREA), EXACT);
    assert_quantity("50%", 0.5, Some(Dim::DIMENSIONLESS), EXACT);
    assert_quantity("2 dyn * s / cm^5", 2.0 / MMHG_DYN, Some(Dim::RESISTANCE), ROUNDED);
}

#[test]
fn time_units() {
    assert_quantity("1 min", 60.0, Some(Dim::TIME), EXACT);
    assert_quantity("2 s", 2.0, Some(Dim::TIME), EXACT);
    assert_quantity("5 Hz", 5.0, Some(Dim::RATE), EXACT);
    assert_quantity("0.5/s", 0.5, Some(Dim::RATE), EXACT);
    assert_quantity("3 s^-1", 3.0, Some(Dim::RATE), EXACT);
    assert_quantity("1/ms", 1000.0, Some(Dim::RATE), EXACT);
}

#[test]
fn lengths_areas_volumes() {
    assert_quantity("1 m", 100.0, Some(Dim::LENGTH), EXACT);
    assert_quantity("25 mm", 2.5, Some(Dim::LENGTH), EXACT);
    assert_quantity("1 m^2", 1e4, Some(Dim::AREA), EXACT);
    assert_quantity("1 m^3", 1e6, Some(Dim::VOLUME), EXACT);
    assert_quantity("1 cm^3", 1.0, Some(Dim::VOLUME), EXACT);
    assert_quantity("1 L", 1000.0, Some(Dim::VOLUME), EXACT);
    assert_quantity("1 l", 1000.0, Some(Dim::VOLUME), EXACT);
    assert_quantity("70 mL", 70.0, Some(Dim::VOLUME), EXACT);
    assert_quantity("5 L/min", 5000.0 / 60.0, Some(Dim::FLOW), EXACT);
}

#[test]
fn pressures() {
    // 760 mmHg is one standard atmosphere, 101325 Pa.
    assert_quantity("101325 Pa", 760.0, Some(Dim::PRESSURE), ROUNDED);
    assert_quantity("1 N/m^2", 1.0 / 133.322387415, Some(Dim::PRESSURE), EXACT);
    assert_quantity("10 dyn/cm^2", 1.0 / 133.322387415, Some(Dim::PRESSURE), EXACT);
    // 1 cmH2O = 0.735559 mmHg.
    assert_quantity("1 cmH2O", 0.735559, Some(Dim::PRESSURE), ROUNDED);
    assert_quantity("1 kg*m/s^2", 1e5 / MMHG_DYN, Some(Dim::FORCE), ROUNDED);
    assert_quantity("1 N", 1e5 / MMHG_DYN, Some(Dim::FORCE), ROUNDED);
}

#[test]
fn hydrostatics_gives_pressure() {
    // The conventional mmHg is the pressure of 1 mm of mercury (13.5951 g/cm^3) under standard
    // gravity (980.665 cm/s^2): the mass unit and the pressure unit must agree exactly.
    let q = eval("13.5951 g/cm^3 * 980.665 cm/s^2 * 1 mm");
    assert_eq!(q.dim, Some(Dim::PRESSURE));
    assert_rel(q.value, 1.0, 1e-12);
    // 10 cm of blood: rho g h = 1.06 * 980.665 * 10 dyn/cm^2.
    let q = eval("1.06 g/cm^3 * 980.665 cm/s^2 * 10 cm");
    assert_eq!(q.dim, Some(Dim::PRESSURE));
    assert_rel(q.value, 1.06 * 980.665 * 10.0 / MMHG_DYN, ROUNDED);
}

#[test]
fn vessel_formulas_give_element_dimensions() {
    // Poiseuille: R = 8 mu l / (pi r^4), blood viscosity 0.04 P (dyn*s/cm^2), l = 10 cm,
    // r = 0.5 cm: R = 3.2 / (pi * 0.0625) dyn*s/cm^5.
    let q = eval("8 * 0.04 dyn*s/cm^2 * 10 cm / (pi * (0.5 cm)^4)");
    assert_eq!(q.dim, Some(Dim::RESISTANCE));
    assert_rel(q.value, 3.2 / (std::f64::consts::PI * 0.0625) / MMHG_DYN, ROUNDED);
    // Inertance L = rho l / A.
    let q = eval("1.06 g/cm^3 * 10 cm / 5 cm^2");
    assert_eq!(q.dim, Some(Dim::INERTANCE));
    assert_rel(q.value, 1.06 * 10.0 / 5.0 / MMHG_DYN, ROUNDED);
    // Flow = volume / time, compliance = volume / pressure.
    assert_eq!(eval("70 ml / 800 ms").dim, Some(Dim::FLOW));
    assert_eq!(eval("1 ml / 1 mmHg").dim, Some(Dim::COMPLIANCE));
    assert_eq!(eval("1 mmHg / 1 ml").dim, Some(Dim::ELASTANCE));
    assert_eq!(eval("1 mmHg*s/ml").dim, Some(Dim::RESISTANCE));
    assert_eq!(eval("1 mmHg*s^2/ml").dim, Some(Dim::INERTANCE));
    assert_eq!(eval("1 /(mmHg*s)").dim, Some(Dim::VALVE_RATE));
}

#[test]
fn unit_factor_api() {
    let (f, d) = unit_factor("mmHg").unwrap();
    assert_eq!((f, d), (1.0, Dim::PRESSURE));
    let (f, d) = unit_factor("dyn*s/cm^5").unwrap();
    assert_eq!(d, Dim::RESISTANCE);
    assert_rel(f, 1.0 / MMHG_DYN, ROUNDED);
    // Converting an internal value for output: 1 mmHg*s/ml is 1333.22 dyn*s/cm^5.
    assert_rel(1.0 / f, MMHG_DYN, ROUNDED);
    assert_eq!(unit_factor("1/(mmHg*s)").unwrap(), (1.0, Dim::VALVE_RATE));
    assert_eq!(unit_factor("1/s").unwrap(), (1.0, Dim::RATE));
    assert_eq!(unit_factor(" ml / s ").unwrap(), (1.0, Dim::FLOW));
    assert_eq!(unit_factor("L/min").unwrap().1, Dim::FLOW);
    let e = unit_factor("furlong").unwrap_err();
    assert_eq!(e.kind, ErrorKind::UnknownUnit);
    assert_eq!(e.span, 0..7);
    let e = unit_factor("mmHg/fortnight").unwrap_err();
    assert_eq!(e.kind, ErrorKind::UnknownUnit);
    assert_eq!(e.span, 5..14);
    let e = unit_factor("mmHg/").unwrap_err();
    assert_eq!(e.kind, ErrorKind::Syntax);
    assert_eq!(e.span, 5..5);
    assert_eq!(e.expected.as_deref(), Some("a unit"));
    assert!(unit_factor("2 mmHg").is_err());
}

#[test]
fn every_known_unit_parses_to_its_table_entry() {
    for u in known_units() {
        let (f, d) = unit_factor(u.name).unwrap_or_else(|e| panic!("{}: {e}", u.name));
        assert_eq!((f, d), (u.factor, u.dim), "{}", u.name);
        let q = eval(&format!("2 {}", u.name));
        assert_eq!(q.dim, Some(u.dim), "{}", u.name);
        assert_rel(q.value, 2.0 * u.factor, EXACT);
        assert!(!u.description.is_empty());
    }
}

#[test]
fn dim_display_is_in_internal_units() {
    let cases = [
        (Dim::DIMENSIONLESS, "1"),
        (Dim::TIME, "s"),
        (Dim::LENGTH, "cm"),
        (Dim::AREA, "cm^2"),
        (Dim::VOLUME, "ml"),
        (Dim::PRESSURE, "mmHg"),
        (Dim::FLOW, "ml/s"),
        (Dim::RESISTANCE, "mmHg*s/ml"),
        (Dim::COMPLIANCE, "ml/mmHg"),
        (Dim::ELASTANCE, "mmHg/ml"),
        (Dim::INERTANCE, "mmHg*s^2/ml"),
        (Dim::DENSITY, "mmHg*s^2/cm^2"),
        (Dim::RATE, "1/s"),
        (Dim::VALVE_RATE, "1/(mmHg*s)"),
    ];
    for (d, s) in cases {
        assert_eq!(d.to_string(), s);
        // The printed form is itself a unit with factor 1: it names the internal unit.
        if s != "1" {
            assert_eq!(unit_factor(s).unwrap(), (1.0, d), "{s}");
        }
    }
    assert_eq!(Dim::PRESSURE.name(), Some("pressure"));
    assert_eq!(Dim::RESISTANCE.name(), Some("resistance"));
    assert_eq!(Dim::COMPLIANCE.name(), Some("compliance"));
    assert_eq!(Dim::new(2, 0, 0).name(), None);
}

#[test]
fn every_dim_display_round_trips() {
    for mass in -2..=2 {
        for length in -5..=5 {
            for time in -3..=3 {
                let d = Dim::new(mass, length, time);
                if d.is_dimensionless() {
                    continue;
                }
                let s = d.to_string();
                let (f, back) = unit_factor(&s).unwrap_or_else(|e| panic!("{d:?} -> {s}: {e}"));
                assert_eq!(back, d, "{s}");
                assert_rel(f, 1.0, EXACT);
            }
        }
    }
}
