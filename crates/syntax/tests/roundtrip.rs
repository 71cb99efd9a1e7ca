//! Property tests: random valid circuits survive YAML -> text -> YAML unchanged, formatting is
//! stable, and no input at all makes either front end panic.

use circuitc_syntax::dsl::parse_document;
use circuitc_syntax::write::{format_document, format_file};
use circuitc_syntax::{
    circuit_eq, parse_circuit_cir_with, parse_circuit_yaml, to_cir, to_yaml, CircuitAst, ElementAst, SourceFile, Span, Spanned, Tree,
};
use proptest::prelude::*;
use std::collections::HashSet;
use std::io;
use std::path::Path;
use std::sync::Arc;

fn no_files(_: &Path) -> io::Result<String> {
    Err(io::Error::new(io::ErrorKind::NotFound, "no includes here"))
}

// ---- generated circuits ----------------------------------------------------------------------

/// A syntax tree before it gets spans: what the generators make.
#[derive(Clone, Debug)]
enum G {
    Null,
    S(String),
    L(Vec<G>),
    M(Vec<(String, G)>),
}

/// An element: kind, name, fields.
type GElement = (String, String, Vec<(String, G)>);

#[derive(Clone, Debug)]
struct GCircuit {
    name: Option<String>,
    description: Option<String>,
    parameters: Vec<(String, String)>,
    nodes: Vec<String>,
    kinds: Vec<(String, G)>,
    elements: Vec<GElement>,
    simulation: Vec<(String, String)>,
    metrics: Vec<(String, G)>,
    transforms: Vec<G>,
}

/// Values as circuit files hold them, and text chosen to trip quoting rules in both formats.
fn scalar() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => prop::sample::select(vec![
            "0.8 mmHg/ml", "0.269*T", "1e-6", "-2^2", "min(a, b)", "10*sin(2*pi*t/T) + 5 ml/s",
            "5 cm^2", "RV.Emax * 50 %", "(Emax - Emin)/2", "2 /(mmHg*s)", "1.06 g/cm^3", "T",
            "la", "0", "+5", "01", ".5", "1.", "1E400", "-0",
        ]).prop_map(String::from),
        2 => prop::sample::select(vec![
            "null", "Null", "~", "", " ", " x", "x ", "a  b", "true", "True", "yes", "No", "on",
            "y", "0x10", "0o7", ".inf", "-.inf", ".nan", "1_000", "- x", "-", "---", "x: y",
            "a:b", "#x", "a #b", "a=b", "[x]", "{x}", "a, b", "'q'", "\"q\"", "it's", "a\nb",
            "\t", "\u{0}", "\u{85}", "\u{2028}", "\u{feff}x", "é", "µl", "init", "x init",
            "2 init y", "node", "->", "a -> b", "\\", "\\n", "((a)", "a)", "%", "*a", "&a", "!a",
            "|", ">", "@", "`", "?", "?x", "<<", "=",
        ]).prop_map(String::from),
        1 => "\\PC{0,12}",
        1 => "[ -~]{0,12}",
    ]
}

fn ident() -> impl Strategy<Value = String> {
    "[A-Za-z_][A-Za-z0-9_]{0,6}"
}

/// Names: mostly identifiers, sometimes anything (which both writers must quote).
fn name() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => ident(),
        1 => prop::sample::select(vec![
            "init", "null", "node", "param", "circuit", "study", "kind", "a-b", "x y", "",
            "1st", "é", "true", "a.b",
        ]).prop_map(String::from),
        1 => scalar(),
    ]
}

fn tree() -> impl Strategy<Value = G> {
    let leaf = prop_oneof![
        6 => scalar().prop_map(G::S),
        1 => Just(G::Null),
    ];
    leaf.prop_recursive(3, 16, 4, |inner| {
        prop_oneof![prop::collection::vec(inner.clone(), 0..4).prop_map(G::L), prop::collection::vec((name(), inner), 0..4).prop_map(G::M),]
    })
}

fn unique_by<T: Clone>(items: Vec<T>, key: impl Fn(&T) -> String) -> Vec<T> {
    let mut seen = HashSet::new();
    items.into_iter().filter(|i| seen.insert(key(i))).collect()
}

fn fields() -> impl Strategy<Value = Vec<(String, G)>> {
    let ports = prop_oneof![
        Just(vec![]),
        name().prop_map(|n| vec![("node".to_string(), G::S(n))]),
        (name(), name()).prop_map(|(a, b)| vec![("from".to_string(), G::S(a)), ("to".to_string(), G::S(b))]),
    ];
    let init = prop_oneof![Just(vec![]), prop::collection::vec((name(), tree()), 0..3).prop_map(|m| vec![("init".to_string(), G::M(m))]),];
    (ports, prop::collection::vec((name(), tree()), 0..5), init).prop_map(|(p, f, i)| {
        let all: Vec<(String, G)> = p.into_iter().chain(f).chain(i).collect();
        // YAML keeps `kind` for itself; every other key once.
        unique_by(all, |(k, _)| k.clone()).into_iter().filter(|(k, _)| k != "kind").collect()
    })
}

fn circuit() -> impl Strategy<Value = GCircuit> {
    (
        prop::option::of(name()),
        prop::option::of(scalar()),
        prop::collection::vec((name(), scalar()), 0..4),
        prop::collection::vec(name(), 0..5),
        prop::collection::vec((name(), prop::collection::vec((name(), tree()), 0..4)), 0..3),
        prop::collection::vec(
            (
                prop_oneof![
                    4 => prop::sample::select(vec!["chamber", "valve", "rcr", "resistor"])
                        .prop_map(String::from),
                    1 => name(),
                ],
                name(),
                fields(),
            ),
            0..5,
        ),
        prop::collection::vec((name(), scalar()), 0..3),
        prop::collection::vec((name(), tree()), 0..3),
        prop::collection::vec(tree(), 0..3),
    )
        .prop_map(|(name, description, parameters, nodes, kinds, elements, simulation, metrics, transforms)| GCircuit {
            name,
            description,
            parameters: unique_by(parameters, |p| p.0.clone()),
            nodes: unique_by(nodes, |n| n.clone()),
            // A kind's definition is a mapping (the only shape a `kind` statement can write).
            kinds: unique_by(kinds, |k| k.0.clone()).into_iter().map(|(k, body)| (k, G::M(unique_by(body, |e| e.0.clone())))).collect(),
            elements: unique_by(elements, |e| e.1.clone()),
            simulation: unique_by(simulation, |s| s.0.clone()),
            metrics: unique_by(metrics, |m| m.0.clone()),
            transforms,
        })
}

fn build(g: &GCircuit) -> CircuitAst {
    let file = SourceFile::new("<generated>", "");
    let sp = Span::new(&file, 0, 0);
    let s = |t: &str| Spanned::new(t.to_string(), sp.clone());
    fn tree(g: &G, sp: &Span) -> Spanned<Tree> {
        let t = match g {
            G::Null => Tree::Null,
            G::S(s) => Tree::Scalar(s.clone()),
            G::L(items) => Tree::List(items.iter().map(|i| tree(i, sp)).collect()),
            G::M(entries) => Tree::Map(entries.iter().map(|(k, v)| (Spanned::new(k.clone(), sp.clone()), tree(v, sp))).collect()),
        };
        Spanned::new(t, sp.clone())
    }
    CircuitAst {
        file: file.clone(),
        name: g.name.as_deref().map(s),
        description: g.description.as_deref().map(s),
        parameters: g.parameters.iter().map(|(k, v)| (s(k), s(v))).collect(),
        nodes: g.nodes.iter().map(|n| s(n)).collect(),
        kinds: g.kinds.iter().map(|(k, body)| (s(k), tree(body, &sp))).collect(),
        elements: g
            .elements
            .iter()
            .map(|(kind, n, fields)| ElementAst {
                name: s(n),
                kind: s(kind),
                fields: fields.iter().map(|(k, v)| (s(k), tree(v, &sp))).collect(),
                span: sp.clone(),
            })
            .collect(),
        simulation: g.simulation.iter().map(|(k, v)| (s(k), s(v))).collect(),
        metrics: g.metrics.iter().map(|(k, v)| (s(k), tree(v, &sp))).collect(),
        transforms: g.transforms.iter().map(|t| tree(t, &sp)).collect(),
        roles: Vec::new(),
    }
}

fn read_yaml(text: &str) -> CircuitAst {
    parse_circuit_yaml(&SourceFile::new("g.yaml", text)).unwrap_or_else(|d| panic!("{}\n--- written ---\n{text}", d.render()))
}

fn read_cir(text: &str) -> CircuitAst {
    parse_circuit_cir_with(&SourceFile::new("g.cir", text), &mut no_files)
        .unwrap_or_else(|d| panic!("{}\n--- written ---\n{text}", d.render()))
}

/// An empty circuit reads as "the file is empty" in both formats; give it something.
fn nonempty(mut g: GCircuit) -> GCircuit {
    if g.name.is_none()
        && g.description.is_none()
        && g.parameters.is_empty()
        && g.nodes.is_empty()
        && g.kinds.is_empty()
        && g.elements.is_empty()
        && g.simulation.is_empty()
        && g.metrics.is_empty()
        && g.transforms.is_empty()
    {
        g.nodes.push("n".into());
    }
    g
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    /// YAML -> AST -> .cir -> AST -> YAML -> AST: the same circuit all the way, and each
    /// writer's output is already formatted.
    #[test]
    fn yaml_text_yaml_is_the_same_circuit(g in circuit()) {
        let ast = build(&nonempty(g));
        let yaml = to_yaml(&ast);
        let a1 = read_yaml(&yaml);
        prop_assert!(circuit_eq(&ast, &a1), "YAML changed the circuit:\n{yaml}");
        let text = to_cir(&a1);
        let a2 = read_cir(&text);
        prop_assert!(circuit_eq(&a1, &a2), "text changed the circuit:\n{text}\n{a2:#?}");
        let yaml2 = to_yaml(&a2);
        let a3 = read_yaml(&yaml2);
        prop_assert!(circuit_eq(&a1, &a3), "YAML again changed the circuit:\n{yaml2}");
        // Formatting what the writers wrote changes nothing.
        prop_assert_eq!(&format_file(&SourceFile::new("g.yaml", yaml.clone())).unwrap(), &yaml);
        prop_assert_eq!(&format_file(&SourceFile::new("g.cir", text.clone())).unwrap(), &text);
    }
}

// ---- arbitrary input -------------------------------------------------------------------------

/// Text made of the language's own tokens, so that random input gets deep into the grammar.
fn token_soup() -> impl Strategy<Value = String> {
    let token = prop_oneof![
        prop::sample::select(vec![
            "circuit",
            "description",
            "param",
            "node",
            "nodes",
            "simulation",
            "metrics",
            "transform",
            "include",
            "study",
            "init",
            "null",
            "chamber",
            "valve",
            "LV",
            "la",
            "->",
            "=",
            "[",
            "]",
            "{",
            "}",
            ",",
            "\"",
            "\\",
            "#",
            " ",
            "  ",
            "\t",
            "\n",
            "\n ",
            "\r\n",
            "0.8 mmHg/ml",
            "T",
            "(",
            ")",
            "\"x\"",
            "\\u{41}",
            "\\u{d800}",
            "é",
            ":",
            "- ",
            "kind:",
            "elements:",
            "nodes: [",
            "parameters:\n  ",
            "&a",
            "*a",
            "'",
        ])
        .prop_map(String::from),
        "[ -~]{1,3}",
        "\\PC{1,2}",
    ];
    prop::collection::vec(token, 0..60).prop_map(|v| v.concat())
}

/// On a thread with a main thread's stack (8 MiB), where the command line parses: test
/// threads get only 2 MiB, which the YAML reader's recursion can exhaust below its depth limit.
fn check_no_panic(text: &str) {
    let text = text.to_string();
    let result = std::thread::Builder::new().stack_size(8 << 20).spawn(move || check_no_panic_here(&text)).expect("spawn").join();
    if let Err(e) = result {
        std::panic::resume_unwind(e);
    }
}

/// Write `.cir` and read it back; `false` when the text is too long for the format's lines.
fn cir_roundtrip(ast: &CircuitAst) -> bool {
    let text = to_cir(ast);
    if !circuitc_syntax::write::cir_fits(&text) {
        return false;
    }
    let again = read_cir(&text);
    assert!(circuit_eq(ast, &again), "{text}");
    true
}

fn check_no_panic_here(text: &str) {
    let cir = SourceFile::new("soup.cir", text);
    match parse_circuit_cir_with(&cir, &mut no_files) {
        Ok(ast) => {
            // Whatever parses also writes and reads back.
            cir_roundtrip(&ast);
        }
        Err(d) => {
            let _ = d.render();
        }
    }
    if let Ok(doc) = parse_document(&cir) {
        // The formatter never changes what a document says.
        let out = format_document(&doc);
        if circuitc_syntax::write::cir_fits(&out) {
            let again =
                parse_document(&SourceFile::new("soup.cir", out.clone())).unwrap_or_else(|d| panic!("{}\n{text:?}\n{out}", d.render()));
            assert_eq!(doc.statements, again.statements, "{text:?}\n{out}");
        }
    }
    let yaml = SourceFile::new("soup.yaml", text);
    match parse_circuit_yaml(&yaml) {
        Ok(ast) => {
            let again = read_yaml(&to_yaml(&ast));
            assert!(circuit_eq(&ast, &again), "{text:?}");
            if !ast.is_empty() {
                cir_roundtrip(&ast);
            }
        }
        Err(d) => {
            let _ = d.render();
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, ..ProptestConfig::default() })]

    #[test]
    fn token_soup_never_panics(text in token_soup()) {
        check_no_panic(&text);
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
        check_no_panic(&String::from_utf8_lossy(&bytes));
    }
}

#[test]
fn render_survives_odd_spans() {
    // Spans at the very end, inside a multi-byte character, over line breaks.
    let file: Arc<SourceFile> = SourceFile::new("odd.cir", "é\r\nx\n");
    for (a, b) in [(0, 0), (1, 1), (0, 7), (2, 3), (7, 7), (6, 100)] {
        let d = circuitc_syntax::Diagnostic::at(&Span::new(&file, a, b), "m").label("l");
        let _ = d.render();
    }
}

/// Found by the property test above: a `"` inside a plain scalar (`A{"`) was taken for the
/// start of a quoted scalar running onto the next line, so that line's `#` inside quotes
/// became a comment and formatting duplicated it.
#[test]
fn a_quote_inside_a_plain_scalar_opens_no_string() {
    let yaml = "parameters:\n  A: A{\"\n  Aa: \"a #b\"\n";
    assert_eq!(format_file(&SourceFile::new("g.yaml", yaml.to_string())).unwrap(), yaml);
    // Quoted keys and values of a flow map still hide their `#`; the comment after it is one.
    let flow =
        std::sync::Arc::new(SourceFile::new("g.yaml", "a: {\"k #1\":\"v #2\", 'x #3': [\"y #4\"]}  # c\nb: A{\"  # d\n".to_string()));
    let found: Vec<&str> = circuitc_syntax::read::yaml_comments(&flow).iter().map(|s| &flow.text[s.start..s.end]).collect();
    assert_eq!(found, ["# c", "# d"]);
}
