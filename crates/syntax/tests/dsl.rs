//! The compact text language: what it means, where its spans point, includes, limits, and the
//! writers and formatter for both formats.

use circuitc_syntax::dsl::{parse_document, MAX_DEPTH, MAX_ELEMENTS, MAX_INCLUDE_DEPTH, MAX_LINE_BYTES, MAX_PAREN_DEPTH};
use circuitc_syntax::write::{format_document, format_file};
use circuitc_syntax::{
    circuit_eq, parse_circuit_cir_with, parse_circuit_file, parse_circuit_yaml, to_cir, to_yaml, CircuitAst, Diagnostic, SourceFile, Tree,
};
use std::collections::HashMap;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::Arc;

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(rel)
}

fn read(rel: &str) -> Arc<SourceFile> {
    let path = repo(rel);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{rel}: {e}"));
    SourceFile::new(path.display().to_string(), text)
}

fn no_files(p: &Path) -> io::Result<String> {
    Err(io::Error::new(io::ErrorKind::NotFound, format!("no file {}", p.display())))
}

fn cir(text: &str) -> Result<CircuitAst, Diagnostic> {
    parse_circuit_cir_with(&SourceFile::new("test.cir", text), &mut no_files)
}

fn ok(text: &str) -> CircuitAst {
    cir(text).unwrap_or_else(|d| panic!("{}", d.render()))
}

fn err(text: &str) -> Diagnostic {
    match cir(text) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(d) => d,
    }
}

fn scalar(t: &Tree) -> &str {
    match t {
        Tree::Scalar(s) => s,
        other => panic!("not a scalar: {other:?}"),
    }
}

/// Fields of element `i` as (key, value text) pairs, `init` as `init.KEY`.
fn fields(ast: &CircuitAst, i: usize) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for (k, v) in &ast.elements[i].fields {
        match &v.value {
            Tree::Map(m) if k.value == "init" => {
                for (sk, sv) in m {
                    out.push((format!("init.{}", sk.value), scalar(&sv.value).to_string()));
                }
            }
            other => out.push((k.value.clone(), scalar(other).to_string())),
        }
    }
    out
}

fn pairs(list: &[(&str, &str)]) -> Vec<(String, String)> {
    list.iter().map(|(a, b)| (a.to_string(), b.to_string())).collect()
}

// ---- the seed circuit ------------------------------------------------------------------------

#[test]
fn heart_lung_cir_and_yaml_are_the_same_circuit() {
    let yaml = parse_circuit_yaml(&read("models/heart_lung.yaml")).unwrap();
    let text = parse_circuit_file(&read("models/heart_lung.cir")).unwrap_or_else(|d| {
        panic!("{}", d.render());
    });
    assert!(circuit_eq(&yaml, &text), "{yaml:#?}\n---\n{text:#?}");
    assert_eq!(text.elements.len(), 10);
}

#[test]
fn heart_lung_cir_is_formatted() {
    let file = read("models/heart_lung.cir");
    assert_eq!(format_file(&file).unwrap(), file.text);
}

#[test]
fn heart_lung_converts_both_ways() {
    let yaml = parse_circuit_yaml(&read("models/heart_lung.yaml")).unwrap();
    let as_cir = to_cir(&yaml);
    let back = parse_circuit_cir_with(&SourceFile::new("x.cir", as_cir.clone()), &mut no_files)
        .unwrap_or_else(|d| panic!("{}\n{as_cir}", d.render()));
    assert!(circuit_eq(&yaml, &back));
    let as_yaml = to_yaml(&back);
    let again = parse_circuit_yaml(&SourceFile::new("x.yaml", as_yaml.clone())).unwrap_or_else(|d| panic!("{}\n{as_yaml}", d.render()));
    assert!(circuit_eq(&yaml, &again));
    // Comments travel with the entries they belong to.
    assert!(as_cir.contains("param T = 0.8 s  # cardiac period (75 beats per minute)"));
    assert!(as_cir.starts_with("# The heart/lung circuit"));
}

// ---- what the text means ---------------------------------------------------------------------

#[test]
fn values_end_at_the_next_key() {
    let ast = ok("resistor R a -> b  R=0.8 mmHg*s/ml  L = 2 *T  name=min(a, b) + 1\n");
    assert_eq!(fields(&ast, 0), pairs(&[("from", "a"), ("to", "b"), ("R", "0.8 mmHg*s/ml"), ("L", "2 *T"), ("name", "min(a, b) + 1"),]));
}

#[test]
fn init_starts_the_initial_values() {
    let ast = ok("chamber LV lv Emax=3 mmHg/ml init V=135 ml  P = 2\n");
    assert_eq!(fields(&ast, 0), pairs(&[("node", "lv"), ("Emax", "3 mmHg/ml"), ("init.V", "135 ml"), ("init.P", "2"),]));
    // `init=` is an ordinary setting named `init`; the word inside a value is just a word.
    let ast = ok("chamber LV lv init={V=1} x=2*init\n");
    assert_eq!(ast.elements[0].fields[1].0.value, "init");
    assert!(matches!(ast.elements[0].fields[1].1.value, Tree::Map(_)));
    assert_eq!(scalar(&ast.elements[0].fields[2].1.value), "2*init");
}

#[test]
fn indented_lines_continue_the_statement() {
    let ast =
        ok("# c\nchamber LV lv  Emax=3 mmHg/ml   # active\n\n    # a comment line between\n\tEmin=0.08 mmHg/ml\n    init V=1\nnode lv\n");
    assert_eq!(fields(&ast, 0), pairs(&[("node", "lv"), ("Emax", "3 mmHg/ml"), ("Emin", "0.08 mmHg/ml"), ("init.V", "1"),]));
    assert_eq!(ast.nodes.len(), 1);
}

#[test]
fn statements_and_their_yaml_meaning() {
    let ast = ok(r#"
circuit "my circuit" "says \"hi\"\n"
params a = 1  b=2 s
nodes x y
node z
simulation period=T rtol=1e-6
metrics pressures=[x, y]  extra={k=[1, {j=2}], e=null, s="null"}
transform resect element=PV  fraction=0.5
transform [a, b]
transform "text"
transform null
"node" weird "init" Q="a # b"
"#);
    assert_eq!(ast.name.as_ref().unwrap().value, "my circuit");
    assert_eq!(ast.description.as_ref().unwrap().value, "says \"hi\"\n");
    let params: Vec<(&str, &str)> = ast.parameters.iter().map(|(k, v)| (k.value.as_str(), v.value.as_str())).collect();
    assert_eq!(params, [("a", "1"), ("b", "2 s")]);
    let nodes: Vec<&str> = ast.nodes.iter().map(|n| n.value.as_str()).collect();
    assert_eq!(nodes, ["x", "y", "z"]);
    assert_eq!(ast.simulation.len(), 2);
    let extra = &ast.metrics[1].1.value;
    let Tree::Map(m) = extra else { panic!("{extra:?}") };
    assert_eq!(m[1].1.value, Tree::Null);
    assert_eq!(m[2].1.value, Tree::Scalar("null".into()));
    let Tree::Map(t) = &ast.transforms[0].value else { panic!() };
    assert_eq!(t[0].0.value, "resect");
    assert!(matches!(&t[0].1.value, Tree::Map(f) if f.len() == 2));
    assert!(matches!(&ast.transforms[1].value, Tree::List(l) if l.len() == 2));
    assert_eq!(ast.transforms[2].value, Tree::Scalar("text".into()));
    assert_eq!(ast.transforms[3].value, Tree::Null);
    let el = &ast.elements[0];
    assert_eq!(el.kind.value, "node");
    assert_eq!(fields(&ast, 0), pairs(&[("node", "init"), ("Q", "a # b")]));
}

#[test]
fn lists_and_maps_may_span_lines() {
    let ast = ok("metrics pressures=[\n  pa,   # pulmonary artery\n  ao,\n]  cardiac_output=LV\n");
    let Tree::List(l) = &ast.metrics[0].1.value else { panic!() };
    assert_eq!(l.len(), 2);
    assert_eq!(ast.metrics[1].0.value, "cardiac_output");
}

#[test]
fn roles_read_the_same_from_both_formats_and_write_back() {
    let c = ok("node lv ao\nroles left_ventricle=Lv  systemic_artery=ao\n");
    let roles: Vec<(&str, &str)> = c.roles.iter().map(|(k, v)| (k.value.as_str(), v.value.as_str())).collect();
    assert_eq!(roles, [("left_ventricle", "Lv"), ("systemic_artery", "ao")]);
    let y = parse_circuit_yaml(&SourceFile::new("t.yaml", "nodes: [lv, ao]\nroles: {left_ventricle: Lv, systemic_artery: ao}\n")).unwrap();
    assert!(circuit_eq(&c, &y));
    for text in [to_yaml(&c), to_cir(&y)] {
        let back = if text.contains("roles:") { parse_circuit_yaml(&SourceFile::new("t.yaml", text.as_str())).unwrap() } else { ok(&text) };
        assert!(circuit_eq(&c, &back), "{text}");
    }
    let d = err("roles left_ventricle=A left_ventricle=B\n");
    assert!(d.message.contains("duplicate role"), "{}", d.message);
}

// ---- spans -----------------------------------------------------------------------------------

#[test]
fn spans_point_into_the_cir_file() {
    let file = read("models/heart_lung.cir");
    let ast = parse_circuit_file(&file).unwrap();
    let lv = ast.elements.iter().find(|e| e.name.value == "LV").unwrap();
    let lc = |s: &circuitc_syntax::Span| s.line_col();
    let line = file.text[..lv.name.span.start].matches('\n').count() + 1;
    assert_eq!(lc(&lv.name.span), (line, 9));
    assert_eq!(lc(&lv.kind.span), (line, 1));
    // The positional node is the field `node`, spanned at the node's name.
    let (k, v) = &lv.fields[0];
    assert_eq!((k.value.as_str(), k.span.text(), v.span.text()), ("node", "lv", "lv"));
    let emax = lv.field("Emax").unwrap();
    assert_eq!(emax.span.text(), "3 mmHg/ml");
    assert_eq!(lc(&emax.span), (line, 21));
    // A value on the continuation line, and the `init` section.
    let m2 = lv.field("m2").unwrap();
    assert_eq!(lc(&m2.span), (line + 1, 8));
    let (ik, iv) = lv.fields.last().unwrap();
    assert_eq!((ik.value.as_str(), ik.span.text()), ("init", "init"));
    assert!(iv.span.text().starts_with("init V=135 ml"));
    // The element spans its whole statement, continuation included.
    assert!(lv.span.text().starts_with("chamber LV lv"));
    assert!(lv.span.text().ends_with("init V=135 ml"));
}

#[test]
fn quoted_values_are_spanned_inside_the_quotes() {
    let ast = ok("resistor R a -> b R=\"0.8 + 1\"\n");
    let r = ast.elements[0].field("R").unwrap();
    assert_eq!(r.span.text(), "0.8 + 1");
}

// ---- includes --------------------------------------------------------------------------------

/// An in-memory file system for includes.
fn with_files(files: &[(&str, &str)]) -> impl FnMut(&Path) -> io::Result<String> {
    let map: HashMap<PathBuf, String> = files.iter().map(|(p, t)| (PathBuf::from(p), t.to_string())).collect();
    move |p: &Path| {
        // Fold `.` and `..` as the file system would.
        let mut key = PathBuf::new();
        for c in p.components() {
            match c {
                std::path::Component::CurDir => {}
                std::path::Component::ParentDir => {
                    key.pop();
                }
                c => key.push(c),
            }
        }
        map.get(&key).cloned().ok_or_else(|| io::Error::new(io::ErrorKind::NotFound, "not found"))
    }
}

#[test]
fn includes_are_relative_and_keep_their_spans() {
    let mut load = with_files(&[
        ("mem/lib/heart.cir", "circuit ignored\nparam E = 3\nnode lv\ninclude \"../shared/valves.cir\"\n"),
        ("mem/shared/valves.cir", "valve MV la -> lv  Kvo=1\n"),
        ("mem/lib/extra.yaml", "nodes: [la]\nelements:\n  R: {kind: resistor, from: la, to: lv}\n"),
    ]);
    let main =
        SourceFile::new("mem/main.cir", "circuit main\nparam T = 1\ninclude \"lib/heart.cir\"\ninclude \"lib/extra.yaml\"\nnode ao\n");
    let ast = parse_circuit_cir_with(&main, &mut load).unwrap_or_else(|d| panic!("{}", d.render()));
    assert_eq!(ast.name.unwrap().value, "main");
    let nodes: Vec<&str> = ast.nodes.iter().map(|n| n.value.as_str()).collect();
    assert_eq!(nodes, ["lv", "la", "ao"]);
    let params: Vec<&str> = ast.parameters.iter().map(|p| p.0.value.as_str()).collect();
    assert_eq!(params, ["T", "E"]);
    let mv = &ast.elements[0];
    assert_eq!(mv.name.span.file.name, "mem/lib/../shared/valves.cir");
    assert_eq!(mv.name.span.line_col(), (1, 7));
    assert_eq!(ast.elements[1].name.span.file.name, "mem/lib/extra.yaml");
    // Errors point into the file that has them.
    let mut load = with_files(&[("mem/bad.cir", "node a\nnode a b = 1\n")]);
    let main = SourceFile::new("mem/main.cir", "include \"bad.cir\"\n");
    let d = parse_circuit_cir_with(&main, &mut load).unwrap_err();
    let span = d.span.unwrap();
    assert_eq!((span.file.name.as_str(), span.line_col()), ("mem/bad.cir", (2, 10)));
}

#[test]
fn duplicates_across_files_name_both_places() {
    let mut load = with_files(&[("m/lib.cir", "param T = 2\n")]);
    let main = SourceFile::new("m/main.cir", "param T = 1\ninclude \"lib.cir\"\n");
    let d = parse_circuit_cir_with(&main, &mut load).unwrap_err();
    assert!(d.message.contains("duplicate parameter `T`"));
    assert_eq!(d.span.unwrap().file.name, "m/lib.cir");
    assert_eq!(d.related[0].0.file.name, "m/main.cir");
}

#[test]
fn include_cycles_twice_and_missing_files_are_errors() {
    let mut load = with_files(&[("c/a.cir", "include \"b.cir\"\n"), ("c/b.cir", "include \"./a.cir\"\n"), ("c/leaf.cir", "node x\n")]);
    let main = SourceFile::new("c/a.cir", "include \"b.cir\"\n");
    let d = parse_circuit_cir_with(&main, &mut load).unwrap_err();
    assert!(d.message.contains("include cycle"), "{}", d.render());
    assert!(d.render().contains("c/a.cir -> c/b.cir -> c/./a.cir"), "{}", d.render());

    let main = SourceFile::new("c/main.cir", "include \"leaf.cir\"\ninclude \"leaf.cir\"\n");
    let d = parse_circuit_cir_with(&main, &mut load).unwrap_err();
    assert!(d.message.contains("is included twice"), "{}", d.render());
    assert_eq!(d.span.unwrap().line_col(), (2, 10));

    let main = SourceFile::new("c/main.cir", "include \"nope.cir\"\n");
    let d = parse_circuit_cir_with(&main, &mut load).unwrap_err();
    assert!(d.message.contains("cannot read included file `c/nope.cir`"), "{}", d.render());
}

#[test]
fn include_depth_is_limited() {
    let names: Vec<String> = (0..=MAX_INCLUDE_DEPTH + 1).map(|i| format!("d/f{i}.cir")).collect();
    let texts: Vec<String> = (0..=MAX_INCLUDE_DEPTH + 1).map(|i| format!("node n{i}\ninclude \"f{}.cir\"\n", i + 1)).collect();
    let files: Vec<(&str, &str)> = names.iter().zip(&texts).map(|(n, t)| (n.as_str(), t.as_str())).collect();
    let mut load = with_files(&files);
    let main = SourceFile::new("d/f0.cir", texts[0].clone());
    let d = parse_circuit_cir_with(&main, &mut load).unwrap_err();
    assert!(d.message.contains("includes nested deeper than"), "{}", d.render());
}

// ---- limits ----------------------------------------------------------------------------------

#[test]
fn hostile_input_is_refused_with_a_located_error() {
    let long = format!("param x = {}\n", "1+".repeat(MAX_LINE_BYTES));
    assert!(err(&long).message.contains("is longer than"));

    let deep = format!("metrics x={}{}\n", "[".repeat(MAX_DEPTH + 1), "]".repeat(MAX_DEPTH + 1));
    let d = err(&deep);
    assert!(d.message.contains("brackets nested deeper"), "{}", d.render());
    assert_eq!(d.span.unwrap().line_col(), (1, 11 + MAX_DEPTH));

    let parens = format!("param x = {}1{}\n", "(".repeat(MAX_PAREN_DEPTH + 1), ")".repeat(MAX_PAREN_DEPTH + 1));
    assert!(err(&parens).message.contains("parentheses nested deeper"));

    // As deep as allowed still parses (and does not overflow the stack).
    let ok_deep = format!(
        "metrics x={}1{}\nparam y = [{}1{}]\n",
        "[{a=".repeat(MAX_DEPTH / 2),
        "}]".repeat(MAX_DEPTH / 2),
        "(".repeat(MAX_PAREN_DEPTH - 1),
        ")".repeat(MAX_PAREN_DEPTH - 1)
    );
    let d = cir(&ok_deep).unwrap_err();
    assert!(d.message.contains("is a list"), "{}", d.render());

    let big = "#".repeat(circuitc_syntax::dsl::MAX_FILE_BYTES + 1);
    assert!(err(&big).message.contains("larger than"));

    let mut many = String::with_capacity(20 * (MAX_ELEMENTS + 1));
    for i in 0..=MAX_ELEMENTS {
        many.push_str(&format!("r R{i} a -> b\n"));
    }
    let d = err(&many);
    assert!(d.message.contains("more than 100000 elements"), "{}", d.render());
    assert_eq!(d.span.unwrap().line_col(), (MAX_ELEMENTS + 1, 3));
}

// ---- diagnostics -----------------------------------------------------------------------------

#[test]
fn syntax_errors_say_what_was_expected_and_where() {
    let d = err("param T = 0.8 s\nsimulaton period=T\n");
    let text = d.render();
    assert!(text.contains("--> test.cir:2:11"), "{text}");
    assert!(text.contains("expected the element's name, found `period`"), "{text}");
    assert!(text.contains("did you mean the statement `simulation`?"), "{text}");
    assert!(text.contains("2 | simulaton period=T\n  |           ^^^^^^"), "{text}");

    let d = err("valve MV la -> lv leff: 1.25 cm\n");
    assert!(d.render().contains("settings are written `key=value`"));
}

// ---- the writers and the formatter -----------------------------------------------------------

#[test]
fn fmt_keeps_comments_blank_lines_and_includes() {
    let text = "# header\n\n  # indented comment\nparam   T=0.8   s # period\nparams a=1 b = 2\n\n\n\nnode a   b\ninclude   \"x.cir\"\nchamber LV lv Emax=3\n  V0=1 init V=2 # end\nr   R a->b\n# tail\n";
    let doc = parse_document(&SourceFile::new("f.cir", text)).unwrap();
    let out = format_document(&doc);
    assert_eq!(
        out,
        "# header\n\n# indented comment\nparam T = 0.8   s  # period\nparam a = 1  b = 2\n\nnode a b\ninclude \"x.cir\"\nchamber LV lv  Emax=3  V0=1  init V=2  # end\nr       R a -> b\n# tail\n"
    );
    let again = format_document(&parse_document(&SourceFile::new("f.cir", out.clone())).unwrap());
    assert_eq!(again, out);
}

#[test]
fn awkward_names_and_values_are_quoted() {
    use circuitc_syntax::{ElementAst, Span, Spanned};
    let file = SourceFile::new("<gen>", "");
    let sp = || Span::new(&file, 0, 0);
    let s = |t: &str| Spanned::new(t.to_string(), sp());
    let t = |v: Tree| Spanned::new(v, sp());
    let sc = |v: &str| t(Tree::Scalar(v.to_string()));
    let ast = CircuitAst {
        file: file.clone(),
        name: Some(s("a b")),
        description: Some(s("x: y, [z] # not a comment")),
        parameters: vec![(s("p"), s("null")), (s("q-r"), s("1 # 2")), (s("n"), s("0x10"))],
        nodes: vec![s("init"), s("x y")],
        kinds: vec![],
        elements: vec![ElementAst {
            name: s("e-1"),
            kind: s("node"),
            fields: vec![
                (s("node"), sc("init")),
                (s("v"), sc("a\nb")),
                (s("w"), sc("two  spaces")),
                (s("z"), sc("yes")),
                (s("init"), t(Tree::Map(vec![(s("V"), sc("1 ml")), (s("x y"), t(Tree::Null))]))),
            ],
            span: sp(),
        }],
        simulation: vec![(s("rtol"), s(".inf"))],
        metrics: vec![(s("m"), t(Tree::List(vec![sc("a, b"), sc(""), sc("min(a, b)")])))],
        transforms: vec![t(Tree::Map(vec![(s("null"), t(Tree::Map(vec![])))])), sc("resect"), t(Tree::Null)],
        roles: vec![(s("left_ventricle"), s("LV"))],
    };
    let c = to_cir(&ast);
    let back =
        parse_circuit_cir_with(&SourceFile::new("g.cir", c.clone()), &mut no_files).unwrap_or_else(|d| panic!("{}\n{c}", d.render()));
    assert!(circuit_eq(&ast, &back), "{c}\n{back:#?}");
    let y = to_yaml(&ast);
    let back = parse_circuit_yaml(&SourceFile::new("g.yaml", y.clone())).unwrap_or_else(|d| panic!("{}\n{y}", d.render()));
    assert!(circuit_eq(&ast, &back), "{y}\n{back:#?}");
    assert!(c.contains("\"node\" \"e-1\" \"init\""), "{c}");
    assert!(y.contains("description: \"x: y, [z] # not a comment\""), "{y}");
}

#[test]
fn yaml_fmt_is_stable_and_keeps_comments() {
    let file = read("models/heart_lung.yaml");
    let once = format_file(&file).unwrap();
    let twice = format_file(&SourceFile::new("x.yaml", once.clone())).unwrap();
    assert_eq!(once, twice);
    assert!(once.contains("  T: 0.8 s  # cardiac period (75 beats per minute)"));
    let original = parse_circuit_yaml(&file).unwrap();
    let formatted = parse_circuit_yaml(&SourceFile::new("x.yaml", once)).unwrap();
    assert!(circuit_eq(&original, &formatted));
}

#[test]
fn checked_writers_refuse_what_they_cannot_write() {
    use circuitc_syntax::read::Format;
    use circuitc_syntax::write::{format_checked, write_checked};
    let yaml = parse_circuit_yaml(&read("models/heart_lung.yaml")).unwrap();
    let text = write_checked(&yaml, Format::Cir, "out.cir").unwrap();
    assert_eq!(text, to_cir(&yaml));
    assert!(write_checked(&yaml, Format::Yaml, "out.yaml").is_ok());
    // An empty circuit has no `.cir` form (an empty file is refused as a mistake).
    let empty = parse_circuit_yaml(&SourceFile::new("e.yaml", "{}\n")).unwrap();
    let d = write_checked(&empty, Format::Cir, "e.cir").unwrap_err();
    assert!(d.message.contains("the circuit is empty"));
    assert_eq!(write_checked(&empty, Format::Yaml, "e.yaml").unwrap(), "{}\n");
    assert_eq!(Format::of_output("x.txt"), None);
    assert_eq!(Format::of_output("x.YML"), Some(Format::Yaml));
    // Formatting a broken file is the file's own error.
    let d = format_checked(&SourceFile::new("b.cir", "param T\n")).unwrap_err();
    assert!(d.message.contains("expected `=`"));
    let f = SourceFile::new("ok.cir", "node   a\n");
    assert_eq!(format_checked(&f).unwrap(), "node a\n");
}

/// Found by the `dsl` fuzz target: an element name longer than YAML's 1024-character limit on
/// implicit keys made the YAML writer write what its reader refuses.
#[test]
fn long_names_are_written_as_explicit_yaml_keys() {
    let long = format!("\"{}\"", "x\\u{0}".repeat(300));
    let text = format!("node a\nk {long} a  {long}=1  init {long}=2\nmetrics {long}={{{long}=1}}\ntransform {{{long}={{}}}}\n");
    let ast = ok(&text);
    let yaml = to_yaml(&ast);
    let back = parse_circuit_yaml(&SourceFile::new("l.yaml", yaml.clone())).unwrap_or_else(|d| panic!("{}\n{yaml}", d.render()));
    assert!(circuit_eq(&ast, &back));
    assert!(yaml.contains("\n  ? \"x\\u0000"), "{yaml}");
    // Too long for one `.cir` line: `write_checked` refuses rather than writing a broken file.
    let huge = "v".repeat(circuitc_syntax::dsl::MAX_LINE_BYTES);
    let yaml = format!("nodes: [a]\nelements:\n  R: {{kind: r, x: \"{huge}\"}}\n");
    let ast = parse_circuit_yaml(&SourceFile::new("h.yaml", yaml)).unwrap();
    let d = circuitc_syntax::write::write_checked(&ast, circuitc_syntax::Format::Cir, "h.cir").unwrap_err();
    assert!(d.message.contains("too long"), "{}", d.render());
}

/// Nesting is counted as YAML counts it, so every circuit the text format reads can be written
/// as YAML (which refuses more than 32 levels below the top of the file).
#[test]
fn nesting_is_limited_as_in_yaml() {
    let nested = |n: usize| format!("{}1{}", "[".repeat(n), "]".repeat(n));
    // metrics values sit at level 2: 30 brackets put the innermost value at level 32.
    let ast = ok(&format!("metrics m={}\n", nested(30)));
    let yaml = to_yaml(&ast);
    let back = parse_circuit_yaml(&SourceFile::new("n.yaml", yaml.clone())).unwrap_or_else(|d| panic!("{}\n{yaml}", d.render()));
    assert!(circuit_eq(&ast, &back));
    let d = err(&format!("metrics m={}\n", nested(31)));
    assert!(d.message.contains("nesting deeper than 32 levels"), "{}", d.render());
    // Element fields sit one level deeper.
    let d = err(&format!("r R a -> b  x={}\n", nested(30)));
    assert!(d.message.contains("nesting deeper than 32 levels"), "{}", d.render());
    assert!(cir(&format!("r R a -> b  x={}\n", nested(29))).is_ok());
}

// ---- study statements ------------------------------------------------------------------------

fn studies_of_yaml(text: &str) -> Vec<(circuitc_syntax::Spanned<String>, circuitc_syntax::Spanned<Tree>)> {
    let tree = circuitc_syntax::parse_yaml(&SourceFile::new("s.yaml", text)).unwrap_or_else(|d| panic!("{}", d.render()));
    let Tree::Map(top) = tree.value else { panic!("not a mapping") };
    let (_, studies) = top.into_iter().find(|(k, _)| k.value == "studies").expect("studies");
    match studies.value {
        Tree::Map(m) => m,
        other => panic!("studies is {other:?}"),
    }
}

const STUDY_CIR: &str = "node a\n\
study afterload \"Resection, 20 segments\" transforms=[{resect=pulmonary, segments=20}]\n    \
sweep={pulmonary.alpha={from=0, to=0.5, step=0.05}}\n\
study contractility sweep={RV.Emax={from=100 %, to=50 %, step=-1 %, relative=true}}\n\
study quoted sweep={\"odd key\"={values=[1, 2]}}  local={parameters=[RV.Emax, T], step=1 %}\n";

const STUDY_YAML: &str = "studies:\n  afterload:\n    description: Resection, 20 segments\n    \
transforms: [{resect: pulmonary, segments: 20}]\n    sweep: {pulmonary.alpha: {from: 0, to: 0.5, step: 0.05}}\n  \
contractility:\n    sweep: {RV.Emax: {from: 100 %, to: 50 %, step: -1 %, relative: true}}\n  \
quoted:\n    sweep: {odd key: {values: [1, 2]}}\n    local: {parameters: [RV.Emax, T], step: 1 %}\n";

#[test]
fn study_statements_read_as_the_yaml_studies_mapping() {
    let file = SourceFile::new("s.cir", STUDY_CIR);
    let c = circuitc_syntax::parse_cir_file_with(&file, &mut no_files).unwrap_or_else(|d| panic!("{}", d.render()));
    // Compared as trees (spans aside): the YAML reader is the independent source.
    assert_eq!(c.studies, studies_of_yaml(STUDY_YAML));
    // Spans point into the .cir file: the dotted key of the first sweep is on line 3.
    let Tree::Map(body) = &c.studies[0].1.value else { panic!() };
    let (_, sweep) = body.iter().find(|(k, _)| k.value == "sweep").unwrap();
    let Tree::Map(sweep) = &sweep.value else { panic!() };
    assert_eq!(sweep[0].0.span.line_col(), (3, 12));
    assert_eq!(c.studies[1].0.span.line_col(), (4, 7));
    // The circuit reader refuses a study file, pointing at its first study.
    let d = cir(STUDY_CIR).unwrap_err();
    assert!(d.message.contains("it is a study file, not a circuit"), "{}", d.render());
    assert_eq!(d.span.unwrap().line_col(), (2, 7));
}

#[test]
fn study_files_convert_both_ways_and_format_stably() {
    // A scenarios mapping too long for one line is written one entry per line.
    let scenarios: Vec<String> = (0..8).map(|i| format!("lobe_{i}_resected={{pulmonary.resection=lobe_{i}}}")).collect();
    let text = format!("{STUDY_CIR}study anatomical transforms=[{{resect=pulmonary}}] scenarios={{{}}}\n", scenarios.join(", "));
    let file = SourceFile::new("s.cir", text.as_str());
    let c = circuitc_syntax::parse_cir_file_with(&file, &mut no_files).unwrap_or_else(|d| panic!("{}", d.render()));
    let yaml = circuitc_syntax::write::write_study_checked(&c.circuit, &c.studies, circuitc_syntax::Format::Yaml, "s.yaml")
        .unwrap_or_else(|d| panic!("{}", d.render()));
    assert!(yaml.contains("studies:\n  afterload:\n    description: Resection, 20 segments\n"), "{yaml}");
    let y = circuitc_syntax::parse_study_parts(&SourceFile::new("s.yaml", yaml.as_str())).unwrap().unwrap();
    assert_eq!(y.1, c.studies);
    let back = circuitc_syntax::write::write_study_checked(&y.0, &y.1, circuitc_syntax::Format::Cir, "back.cir")
        .unwrap_or_else(|d| panic!("{}", d.render()));
    assert!(back.lines().all(|l| l.chars().count() <= 100), "{back}");
    assert!(back.contains("    scenarios={\n        lobe_0_resected={pulmonary.resection=lobe_0},\n"), "{back}");
    // Formatting the written .cir changes nothing; formatting the hand-written one is stable.
    let doc = parse_document(&SourceFile::new("back.cir", back.as_str())).unwrap();
    assert_eq!(format_document(&doc), back);
    let once = format_file(&file).unwrap();
    assert_eq!(format_file(&SourceFile::new("s.cir", once.as_str())).unwrap(), once);
}

#[test]
fn bad_study_lines_are_located() {
    let d = err("node a\nstudy\n");
    assert_eq!(d.span.as_ref().unwrap().line_col(), (2, 6));
    assert!(d.render().contains("expected the study's name"), "{}", d.render());
    let d = err("node a\nstudy s sweep={T: 1}\n");
    assert_eq!(d.span.as_ref().unwrap().line_col(), (2, 17));
    // A second quoted text is read as a key (keys may be quoted), which needs its `=`.
    let d = err("node a\nstudy s \"x\" \"y\"\n");
    assert_eq!(d.span.as_ref().unwrap().line_col(), (2, 16));
    assert!(d.render().contains("expected `=`"), "{}", d.render());
    // Dotted keys are for braces; a study field is a plain name.
    let d = err("node a\nstudy s RV.Emax=1\n");
    assert_eq!(d.span.as_ref().unwrap().line_col(), (2, 11));
    assert!(d.render().contains("found `.`"), "{}", d.render());
}
