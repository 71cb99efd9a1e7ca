//! `circuitc elements`: the catalog, generated from the registry.

use circuitc_model::registry::{Constraint, KINDS};

pub fn render() -> String {
    let mut out = String::from("circuitc element catalog (internal units: pressure mmHg, volume ml, time s)\n");
    for k in KINDS {
        let ports: Vec<String> =
            k.ports.iter().map(|p| if k.optional_ports.iter().any(|o| o.port == *p) { format!("[{p}]") } else { p.to_string() }).collect();
        out.push_str(&format!("\n{}  ({})\n  {}\n", k.name, ports.join(", "), k.summary));
        for line in k.equations.lines() {
            out.push_str(&format!("    {}\n", line.trim()));
        }
        if !k.params.is_empty() {
            out.push_str("  parameters:\n");
            for p in k.params {
                let default = p.default.map_or_else(|| "required".to_string(), |d| format!("default {d}"));
                let constraint = match p.constraint {
                    Constraint::Any => "",
                    Constraint::Positive => ", > 0",
                    Constraint::NonNegative => ", >= 0",
                    Constraint::Fraction => ", in [0, 1]",
                    Constraint::PositiveFraction => ", in (0, 1]",
                };
                let tv = if p.time_varying { ", may depend on t" } else { "" };
                out.push_str(&format!("    {:<11} {:<12} {} ({default}{constraint}{tv})\n", p.name, p.dim.to_string(), p.doc));
            }
        }
        if !k.states.is_empty() {
            out.push_str("  states:\n");
            for s in k.states {
                out.push_str(&format!(
                    "    {:<11} {:<12} {} (initial value default {})\n",
                    s.name,
                    s.dim.to_string(),
                    s.doc,
                    s.default_init
                ));
            }
        }
        for r in k.references {
            out.push_str(&format!("  references:\n    {:<11} {:<12} {}\n", r.name, "element", r.doc));
        }
    }
    out.push_str("\nunits accepted after a number: ");
    out.push_str(&circuitc_expr::known_units().iter().map(|u| u.name).collect::<Vec<_>>().join(" "));
    out.push('\n');
    out
}
