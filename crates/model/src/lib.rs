//! The model layer of circuitc: what elements exist (the registry), what a circuit is (the
//! netlist, with values as expressions with units), and transforms of netlists.

pub mod builder;
pub mod elements;
pub mod netlist;
pub mod primitive;
pub mod registry;
pub mod transform;

pub use builder::{element, CircuitBuilder};
pub use netlist::{Element, Netlist, Resolved, ResolvedElement, Setting, SimulationSettings, Value};
pub use primitive::{ChamberLaw, FlowLaw, ResistiveLaw, Primitive, PrimitiveKind, GROUND};
pub use registry::{ElementKind, KINDS};
pub use transform::Transform;
