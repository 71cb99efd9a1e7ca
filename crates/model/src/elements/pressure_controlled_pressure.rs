//! Pressure-controlled pressure source (SPICE's E element): a pressure difference that
//! follows another pair of nodes, e.g. an intramyocardial pressure driven by the ventricle.

use crate::primitive::{Primitive, PrimitiveKind};
use crate::registry::{Constraint, ElementKind, Expansion, ParamSpec};
use circuitc_expr::Dim;

/// The `pressure_controlled_pressure` kind: P_from - P_to = gain x another node pair's
/// pressure difference.
pub static KIND: ElementKind = ElementKind {
    name: "pressure_controlled_pressure",
    summary: "pressure difference from -> to equal to gain x the pressure difference sense_from -> sense_to",
    equations: "P_from - P_to = gain (P_sense_from - P_sense_to)   (the branch's own flow is whatever flow balance needs)",
    ports: &["from", "to", "sense_from", "sense_to"],
    params: &[ParamSpec::new("gain", Dim::DIMENSIONLESS, Constraint::Any, "pressure gain")],
    states: &[],
    references: &[],
    optional_ports: &[],
    expand,
    merge_parallel: None,
    user: None,
};

fn expand(e: &Expansion) -> Vec<Primitive> {
    e.single(PrimitiveKind::PressureControlledPressure {
        from: e.port(0),
        to: e.port(1),
        gain: e.value("gain"),
        ctrl_from: e.port(2),
        ctrl_to: e.port(3),
    })
}
