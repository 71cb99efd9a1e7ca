//! The one reader of numbers in circuit and study settings: a constant expression of the
//! expression language, so units and `%` mean the same wherever a number is written (`20%`,
//! `20 %` and `0.2` are one value; `0.8 mmHg/ml` and `1.5 kPa` are in internal units).

use crate::netlist::expr_diagnostic;
use circuitc_expr::Quantity;
use circuitc_syntax::{Diagnostic, Spanned};

/// `text` as a constant: its value in internal units and its dimension. A mistake (`20%%%`, an
/// unknown unit, a name) is a diagnostic at the characters in question. The value is finite:
/// the expression language refuses infinite and NaN results.
pub fn quantity(text: &Spanned<String>) -> Result<Quantity, Diagnostic> {
    circuitc_expr::parse(&text.value).and_then(|e| e.eval(&mut |_| None)).map_err(|e| expr_diagnostic(&text.span, &e))
}

/// [`quantity`]'s value in internal units, whatever its dimension.
pub fn number(text: &Spanned<String>) -> Result<f64, Diagnostic> {
    quantity(text).map(|q| q.value)
}

#[cfg(test)]
mod tests {
    use super::*;
    use circuitc_expr::Dim;
    use circuitc_syntax::{SourceFile, Span};

    /// `text` as the value of `x: ` on line 1 of a file, so spans are columns of that line.
    fn read(text: &str) -> Result<Quantity, Diagnostic> {
        let file = SourceFile::new("n.yaml", format!("x: {text}\n"));
        quantity(&Spanned::new(text.to_string(), Span::new(&file, 3, 3 + text.len())))
    }

    #[test]
    fn percent_is_a_hundredth_with_or_without_a_space() {
        for text in ["20%", "20 %"] {
            let q = read(text).unwrap();
            assert!((q.value - 0.2).abs() < 1e-15, "{text}: {}", q.value);
            assert!(q.dim.is_none_or(|d| d.is_dimensionless()), "{text}");
        }
        assert_eq!(read("0.2").unwrap().value, 0.2);
    }

    #[test]
    fn repeated_percent_signs_are_a_located_error() {
        let d = read("20%%%").unwrap_err();
        let span = d.span.as_ref().expect("located");
        let (line, col) = span.line_col();
        assert_eq!(line, 1);
        // Somewhere among the `%` signs (columns 6 to 8 of `x: 20%%%`), not at the start.
        assert!((6..=8).contains(&col), "column {col}: {}", d.message);
    }

    #[test]
    fn numbers_with_units_are_in_internal_units() {
        // mmHg and ml are the internal units; 1 mmHg = 133.322387415 Pa by definition.
        let q = read("0.8 mmHg/ml").unwrap();
        assert_eq!(q.value, 0.8);
        assert_eq!(q.dim, Dim::PRESSURE.checked_div(Dim::VOLUME));
        let kpa = read("1.5 kPa").unwrap();
        assert!((kpa.value - 1500.0 / 133.322387415).abs() < 1e-12, "{}", kpa.value);
        assert_eq!(read("250 ms").unwrap().value, 0.25);
    }

    #[test]
    fn words_are_not_numbers() {
        let d = read("abc").unwrap_err();
        assert_eq!(d.span.as_ref().expect("located").line_col(), (1, 4));
    }
}
