//! Roles: what a chamber or node is in the circulation (left ventricle, pulmonary artery,
//! ...). Roles, never element names, decide metric names (`LVEDV` is the end-diastolic volume
//! of whichever chamber is the left ventricle), the cardiac output, and where the figures put
//! each waveform. A circuit declares them (`roles: {left_ventricle: LV, systemic_artery: ao}`)
//! or they are inferred from its structure ([`infer`]).

use circuitc_syntax::{Diagnostic, Spanned};

/// What a chamber or node is in the circulation; chamber roles name chambers, artery roles
/// name nodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Role {
    /// The systemic ventricle: its stroke volume gives the cardiac output by default.
    LeftVentricle,
    /// The pulmonary ventricle.
    RightVentricle,
    /// The chamber that fills the left ventricle.
    LeftAtrium,
    /// The chamber that fills the right ventricle.
    RightAtrium,
    /// The node the left ventricle ejects into (the aorta).
    SystemicArtery,
    /// The node the right ventricle ejects into.
    PulmonaryArtery,
}

impl Role {
    /// Every role, the four chamber roles first.
    pub const ALL: [Role; 6] =
        [Role::LeftVentricle, Role::RightVentricle, Role::LeftAtrium, Role::RightAtrium, Role::SystemicArtery, Role::PulmonaryArtery];

    /// The name written in circuit files and results (`left_ventricle`).
    pub fn name(self) -> &'static str {
        match self {
            Role::LeftVentricle => "left_ventricle",
            Role::RightVentricle => "right_ventricle",
            Role::LeftAtrium => "left_atrium",
            Role::RightAtrium => "right_atrium",
            Role::SystemicArtery => "systemic_artery",
            Role::PulmonaryArtery => "pulmonary_artery",
        }
    }

    /// The prefix of the role's metrics (`LV` of `LVEDV`, `PA` of `mPAP`).
    pub fn prefix(self) -> &'static str {
        match self {
            Role::LeftVentricle => "LV",
            Role::RightVentricle => "RV",
            Role::LeftAtrium => "LA",
            Role::RightAtrium => "RA",
            Role::SystemicArtery => "AO",
            Role::PulmonaryArtery => "PA",
        }
    }

    /// Whether the role names a chamber (else a node).
    pub fn is_chamber(self) -> bool {
        !matches!(self, Role::SystemicArtery | Role::PulmonaryArtery)
    }

    /// The role written as `name` in a circuit file (`left_ventricle`), if any.
    pub fn from_name(name: &str) -> Option<Role> {
        Role::ALL.into_iter().find(|r| r.name() == name)
    }
}

/// The roles of a circuit: each role held by at most one chamber (by element name) or node.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Roles {
    /// Each role held, with its holder: a chamber's element name or a node's name.
    pub assigned: Vec<(Role, String)>,
    /// Declared in the file (`roles:`) rather than inferred.
    pub declared: bool,
}

impl Roles {
    /// The chamber or node that holds `role`, if any.
    pub fn holder(&self, role: Role) -> Option<&str> {
        self.assigned.iter().find(|(r, _)| *r == role).map(|(_, n)| n.as_str())
    }

    /// The role of a chamber (by element name) or of a node.
    pub fn role_of(&self, name: &str, chamber: bool) -> Option<Role> {
        self.assigned.iter().find(|(r, n)| n == name && r.is_chamber() == chamber).map(|(r, _)| *r)
    }

    /// Metric prefix of a chamber: its role's (`LV`), else its element name.
    pub fn chamber_prefix(&self, element: &str) -> String {
        self.role_of(element, true).map_or_else(|| element.to_string(), |r| r.prefix().to_string())
    }

    /// Metric prefix of a node: its role's (`AO`), else its name in capitals (`pa` -> `PA`).
    pub fn node_prefix(&self, node: &str) -> String {
        self.role_of(node, false).map_or_else(|| node.to_uppercase(), |r| r.prefix().to_string())
    }
}

/// What inference needs to know of one element.
pub struct ElementShape<'a> {
    /// The element's name.
    pub name: &'a str,
    /// Whether its kind is a heart chamber.
    pub chamber: bool,
    /// The chamber's node, or a branch's (from, to).
    pub node: Option<&'a str>,
    /// A branch's (from, to) nodes.
    pub branch: Option<(&'a str, &'a str)>,
    /// The chamber's end-systolic elastance, if it could be evaluated.
    pub emax: Option<f64>,
}

/// Roles from the circuit's structure, for a circuit that declares none:
///
/// - a chamber whose outflow (a branch `from` its node) reaches a node without a chamber is a
///   ventricle, and that node is its artery; a chamber whose every outflow goes straight into
///   another chamber's node is an atrium, of the ventricle it fills;
/// - one ventricle is the left ventricle; of two, the one with the larger `Emax` is (the
///   systemic ventricle pumps against about ten times the resistance, and every published
///   parameter set has it several times stiffer in systole); more than two get no roles;
/// - the left ventricle's artery is the systemic artery, the right's the pulmonary artery
///   (when a ventricle has exactly one); an atrium filling exactly one ventricle is that side's.
///
/// A circuit this does not fit declares its roles instead.
pub fn infer(elements: &[ElementShape]) -> Roles {
    let chamber_at = |node: &str| elements.iter().find(|e| e.chamber && e.node == Some(node));
    let outflows = |node: &str| -> Vec<&str> {
        let mut v: Vec<&str> =
            elements.iter().filter_map(|e| e.branch).filter(|(from, to)| *from == node && *to != crate::GROUND).map(|(_, to)| to).collect();
        v.sort_unstable();
        v.dedup();
        v
    };
    let mut ventricles: Vec<(&ElementShape, Vec<&str>)> = Vec::new();
    let mut atria: Vec<(&ElementShape, Vec<&str>)> = Vec::new();
    for c in elements.iter().filter(|e| e.chamber) {
        let Some(node) = c.node else { continue };
        let out = outflows(node);
        let arteries: Vec<&str> = out.iter().copied().filter(|n| chamber_at(n).is_none()).collect();
        if !arteries.is_empty() {
            ventricles.push((c, arteries));
        } else if !out.is_empty() {
            let fills: Vec<&str> = out.iter().filter_map(|n| chamber_at(n)).map(|e| e.name).collect();
            atria.push((c, fills));
        }
    }
    let mut assigned = Vec::new();
    let sides: Vec<(Role, Role, Role, &(&ElementShape, Vec<&str>))> = match ventricles.as_slice() {
        [one] => vec![(Role::LeftVentricle, Role::SystemicArtery, Role::LeftAtrium, one)],
        [a, b] => {
            let (left, right) = match (a.0.emax, b.0.emax) {
                (Some(x), Some(y)) if y > x => (b, a),
                (Some(x), Some(y)) if x > y => (a, b),
                // Equal or unknown stiffness: nothing to tell the sides apart by.
                _ => return Roles::default(),
            };
            vec![
                (Role::LeftVentricle, Role::SystemicArtery, Role::LeftAtrium, left),
                (Role::RightVentricle, Role::PulmonaryArtery, Role::RightAtrium, right),
            ]
        }
        _ => return Roles::default(),
    };
    for (ventricle, artery, atrium, (chamber, arteries)) in sides {
        assigned.push((ventricle, chamber.name.to_string()));
        if let [a] = arteries.as_slice() {
            assigned.push((artery, a.to_string()));
        }
        let filling: Vec<&str> = atria.iter().filter(|(_, fills)| fills.as_slice() == [chamber.name]).map(|(a, _)| a.name).collect();
        if let [a] = filling.as_slice() {
            assigned.push((atrium, a.to_string()));
        }
    }
    assigned.sort();
    Roles { assigned, declared: false }
}

/// Check a `roles:` section: known role names, each naming a chamber (chamber roles) or a
/// declared node (artery roles), no role or holder given twice.
pub fn declared(entries: &[(Spanned<String>, Spanned<String>)], chambers: &[&str], nodes: &[&str]) -> Result<Roles, Diagnostic> {
    let mut assigned: Vec<(Role, String)> = Vec::new();
    for (key, value) in entries {
        let Some(role) = Role::from_name(&key.value) else {
            return Err(Diagnostic::at(&key.span, format!("unknown role `{}`", key.value))
                .label(format!("expected one of: {}", Role::ALL.map(Role::name).join(", ")))
                .suggest(&key.value, Role::ALL.into_iter().map(Role::name)));
        };
        let (names, what) = if role.is_chamber() { (chambers, "chamber") } else { (nodes, "node") };
        if !names.contains(&value.value.as_str()) {
            return Err(Diagnostic::at(&value.span, format!("`{}` is not a {what} of this circuit", value.value))
                .label(format!("expected the name of the {what} that is the {}", role.name().replace('_', " ")))
                .suggest(&value.value, names.iter().copied()));
        }
        if let Some((other, _)) = assigned.iter().find(|(r, n)| *n == value.value && r.is_chamber() == role.is_chamber()) {
            return Err(Diagnostic::at(&value.span, format!("`{}` already has the role `{}`", value.value, other.name()))
                .label("expected each chamber and node to have at most one role"));
        }
        assigned.push((role, value.value.clone()));
    }
    assigned.sort();
    Ok(Roles { assigned, declared: true })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chamber<'a>(name: &'a str, node: &'a str, emax: f64) -> ElementShape<'a> {
        ElementShape { name, chamber: true, node: Some(node), branch: None, emax: Some(emax) }
    }

    fn branch<'a>(name: &'a str, from: &'a str, to: &'a str) -> ElementShape<'a> {
        ElementShape { name, chamber: false, node: None, branch: Some((from, to)), emax: None }
    }

    #[test]
    fn one_ventricle_is_the_left_one_and_its_artery_systemic() {
        // atrium -> ventricle -> artery -> (Windkessel) -> ground
        let shapes =
            [chamber("A", "a", 0.2), chamber("V", "v", 2.0), branch("M", "a", "v"), branch("AV", "v", "art"), branch("W", "art", "ground")];
        let r = infer(&shapes);
        assert_eq!(
            r.assigned,
            [(Role::LeftVentricle, "V".to_string()), (Role::LeftAtrium, "A".to_string()), (Role::SystemicArtery, "art".to_string())]
        );
        assert_eq!(r.chamber_prefix("V"), "LV");
        assert_eq!(r.node_prefix("art"), "AO");
        assert_eq!(r.node_prefix("other"), "OTHER");
    }

    #[test]
    fn ventricles_that_cannot_be_told_apart_get_no_roles() {
        let two = |e1, e2| [chamber("X", "x", e1), chamber("Y", "y", e2), branch("a", "x", "p"), branch("b", "y", "q")];
        assert!(infer(&two(1.0, 1.0)).assigned.is_empty());
        let r = infer(&two(0.5, 2.5));
        assert_eq!(r.holder(Role::LeftVentricle), Some("Y"));
        assert_eq!(r.holder(Role::PulmonaryArtery), Some("p"));
        let three = [
            chamber("X", "x", 1.0),
            chamber("Y", "y", 2.0),
            chamber("Z", "z", 3.0),
            branch("a", "x", "p"),
            branch("b", "y", "q"),
            branch("c", "z", "r"),
        ];
        assert!(infer(&three).assigned.is_empty());
    }
}
