//! The pest parser, the input limits checked before it runs, and the translation of pest's
//! errors into plain words.

use pest::error::{ErrorVariant, InputLocation};
use pest::Parser;

use crate::error::{ErrorKind, ExprError, Span};
use crate::units::{find_unit, known_units};

#[derive(pest_derive::Parser)]
#[grammar = "../../grammar/expr.pest"]
pub(crate) struct ExprParser;

/// Longest source accepted, in bytes. Parameter values are short; anything this long is a
/// mistake or an attack, and the bound keeps parse and evaluation time trivially small.
pub const MAX_SOURCE_LEN: usize = 10_000;

/// Deepest nesting of parentheses accepted. Checked on the bytes before pest runs, because
/// pest's parser recurses once (through several rules) per parenthesis.
pub const MAX_NESTING: usize = 64;

/// Check the size and nesting limits; return the deepest nesting of parentheses.
pub(crate) fn check_limits(src: &str) -> Result<usize, ExprError> {
    if src.len() > MAX_SOURCE_LEN {
        return Err(ExprError::new(
            ErrorKind::TooComplex,
            0..src.len(),
            format!("expression is too long: {} bytes, at most {MAX_SOURCE_LEN} are allowed", src.len()),
        ));
    }
    let mut depth = 0usize;
    let mut deepest = 0usize;
    for (i, b) in src.bytes().enumerate() {
        match b {
            b'(' => {
                depth += 1;
                deepest = deepest.max(depth);
                if depth > MAX_NESTING {
                    return Err(ExprError::new(
                        ErrorKind::TooComplex,
                        i..i + 1,
                        format!(
                            "expression is nested too deeply: more than {MAX_NESTING} levels \
                             of parentheses"
                        ),
                    ));
                }
            }
            // Unbalanced closers are left for the parser to report.
            b')' => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    Ok(deepest)
}

pub(crate) fn parse_rule(rule: Rule, src: &str) -> Result<pest::iterators::Pair<'_, Rule>, ExprError> {
    let nesting = check_limits(src)?;
    // pest recurses through several rules per parenthesis, using up to about 16 KiB of stack
    // per level in unoptimised builds; make sure that much is there. (pest also checks the
    // stack itself and fails with "stack limit reached" rather than overflowing.)
    let needed = (nesting + 2) * 16 * 1024;
    let result = stacker::maybe_grow(needed, needed.max(1 << 20), || ExprParser::parse(rule, src));
    let mut pairs = result.map_err(|e| syntax_error(src, e))?;
    Ok(pairs.next().expect("a successful parse has its top pair"))
}

/// What the parser could have accepted, in the order the message lists them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Expected {
    Value,
    Operator,
    Close,
    CloseBracket,
    Quote,
    Comma,
    End,
    Unit,
    UnitPower,
}

impl Expected {
    fn words(self) -> &'static str {
        match self {
            Expected::Value => "a number, a name or `(`",
            Expected::Operator => "an operator",
            Expected::Close => "`)`",
            Expected::CloseBracket => "`]`",
            Expected::Quote => "a closing `\"`",
            Expected::Comma => "`,`",
            Expected::End => "the end of the expression",
            Expected::Unit => "a unit",
            Expected::UnitPower => "an integer exponent",
        }
    }
}

fn classify(rule: Rule) -> Option<Expected> {
    use Rule::*;
    Some(match rule {
        expr | product | factor | power | quantity | number | call | paren | bare_unit | name | ident | neg | kwarg | string | list => {
            Expected::Value
        }
        add_op | mul_op | pow_op => Expected::Operator,
        close => Expected::Close,
        close_bracket => Expected::CloseBracket,
        string_end => Expected::Quote,
        equals => Expected::Operator,
        comma => Expected::Comma,
        EOI => Expected::End,
        unit_tail | unit_expr | unit_factor | unit_name | unit_recip | unit_op | unit_one => Expected::Unit,
        unit_power => Expected::UnitPower,
        expr_main => Expected::Value,
        unit_main => Expected::Unit,
        _ => return None,
    })
}

/// Join phrases as "a, b or c".
fn join_or(words: &[&str]) -> String {
    match words {
        [] => String::new(),
        [one] => one.to_string(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

fn is_ident_start(c: char) -> bool {
    c.is_ascii_alphabetic() || c == '_'
}

/// Whether `before` ends in a number literal (ignoring trailing whitespace).
fn after_number(before: &str) -> bool {
    let before = before.trim_end();
    let token_start = before
        .char_indices()
        .rev()
        .find(|&(_, c)| !(c.is_ascii_alphanumeric() || c == '_' || c == '.'))
        .map_or(0, |(i, c)| i + c.len_utf8());
    before[token_start..].starts_with(|c: char| c.is_ascii_digit() || c == '.')
}

fn syntax_error(src: &str, e: pest::error::Error<Rule>) -> ExprError {
    let pos = match e.location {
        InputLocation::Pos(p) => p,
        InputLocation::Span((s, _)) => s,
    };
    let positives = match &e.variant {
        ErrorVariant::ParsingError { positives, .. } => positives.clone(),
        // pest's own limits (call or stack limit) end up here.
        ErrorVariant::CustomError { message } => {
            return ExprError::new(ErrorKind::TooComplex, pos..pos, format!("expression is too complex to parse ({message})"));
        }
    };
    let mut expected: Vec<Expected> = positives.into_iter().filter_map(classify).collect();
    expected.sort();
    expected.dedup();
    // A unit is possible after every number, so pest always lists it there; it is only worth
    // saying when nothing else would do (`5 cm^`, or a unit expression on its own).
    let unit_only = expected.iter().all(|x| matches!(x, Expected::Unit | Expected::UnitPower));
    if !unit_only {
        expected.retain(|x| !matches!(x, Expected::Unit | Expected::UnitPower));
    }
    if expected.is_empty() {
        expected.push(Expected::Value);
    }
    let words: Vec<&str> = expected.iter().map(|x| x.words()).collect();
    let expected_text = join_or(&words);

    let rest = &src[pos..];
    let (span, found): (Span, String) = match rest.chars().next() {
        None => (pos..pos, "end of input".to_string()),
        Some(c) if is_ident_start(c) => {
            let len = rest.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(rest.len());
            (pos..pos + len, format!("`{}`", &rest[..len]))
        }
        Some(c) => (pos..pos + c.len_utf8(), format!("`{c}`")),
    };

    // An identifier where a unit could have been is most likely a unit that does not exist
    // (`5 mmhg`) or, after a number, a multiplication written without `*` (`2 T`); say so.
    let word = &src[span.clone()];
    let is_word = word.starts_with(is_ident_start);
    let known_unit = find_unit(word).is_some();
    let just_after_digit = src[..pos].ends_with(|c: char| c.is_ascii_digit() || c == '.');
    if is_word && !known_unit {
        let known: Vec<&str> = known_units().iter().map(|u| u.name).collect();
        let known = known.join(", ");
        let unknown_unit = |message: String| ExprError {
            span: span.clone(),
            message,
            expected: Some(expected_text.clone()),
            kind: ErrorKind::UnknownUnit,
        };
        if unit_only {
            return unknown_unit(format!("unknown unit `{word}` (known units: {known})"));
        }
        if (word == "e" || word == "E") && just_after_digit {
            return ExprError {
                span,
                message: "incomplete number: an exponent needs digits, as in `1e-6`".to_string(),
                expected: Some("digits".to_string()),
                kind: ErrorKind::Syntax,
            };
        }
        if after_number(&src[..pos]) && expected.contains(&Expected::End) {
            return unknown_unit(format!(
                "unknown unit `{word}` after a number (known units: {known}); to multiply by a \
                 parameter, write `*`"
            ));
        }
    }

    ExprError { span, message: format!("expected {expected_text}, found {found}"), expected: Some(expected_text), kind: ErrorKind::Syntax }
}
