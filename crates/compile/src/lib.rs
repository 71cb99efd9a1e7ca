//! The circuit compiler: netlist primitives -> graph -> checked structure -> an ODE system
//! with its state vector, right-hand side and exact Jacobian.

#![warn(missing_docs)]

pub mod graph;
pub mod system;

pub use graph::{to_dot, CircuitGraph};
pub use system::{compile_netlist, ClosedPiece, System};
