//! Attribution: which combination of the two resection mechanisms (resected fraction and
//! RV contractility loss) best explains a cohort's observed percent changes?
//!
//! On a two-parameter grid study, each point's percent changes are compared with the
//! cohort's: chi2 = sum over metrics of ((model - observed) / sd)^2. The best point
//! minimises chi2; the 95 % confidence region is every grid point with
//! chi2 - chi2_min <= 5.99 (chi-square with 2 degrees of freedom), the usual
//! likelihood-ratio region when the sd are the observations' standard errors.

use crate::study::StudyResult;
use circuitc_results::{Attribution, Axis, BestFit, Cohort as CohortResult, CohortFit, FitEntry, Named};
use circuitc_syntax::circuit::{check_unique_keys, expect_map, expect_scalar};
use circuitc_syntax::{Diagnostic, Spanned, Tree};

/// chi-square quantile, 2 degrees of freedom, 95 %: -2 ln(0.05).
pub const DELTA_CHI2_95: f64 = 5.991464547107979;

/// One metric's observed change in a cohort.
#[derive(Clone, Debug)]
pub struct Observation {
    /// The metric's name, as [`crate::Metrics`] names it (`RVEF`).
    pub metric: String,
    /// The observed percent change, 100 (after - before) / before, in percentage points.
    pub change_pct: f64,
    /// Its standard deviation (or standard error), in percentage points; weights the metric in chi2.
    pub sd: f64,
}

/// A group of patients whose observed changes are fitted together.
#[derive(Clone, Debug)]
pub struct Cohort {
    /// The cohort's key under `cohorts:`.
    pub name: String,
    /// The cohort's `description:` (its source, say).
    pub description: Option<String>,
    /// The observed changes, in the order written.
    pub observations: Vec<Observation>,
}

/// An `attribution:` study as read.
#[derive(Clone, Debug)]
pub struct AttributionSpec {
    /// The grid study whose points are fitted.
    pub grid: Spanned<String>,
    /// The cohorts, each fitted on its own.
    pub cohorts: Vec<Cohort>,
}

/// A percent change, in percentage points: `-12.2` is -12.2 points, and so is `-12.2 %`, which
/// the common number reader gives as the fraction -0.122.
fn num(s: &Spanned<String>) -> Result<f64, Diagnostic> {
    let q = circuitc_model::number::quantity(s)?;
    if q.dim.is_some_and(|d| !d.is_dimensionless()) {
        return Err(
            Diagnostic::at(&s.span, format!("`{}` is not a percent change", s.value)).label("expected a percent change such as -12.2")
        );
    }
    // Percent only as a trailing sign: `20 % + 5` would otherwise be read as 520 points.
    let percents = s.value.matches('%').count();
    match (percents, s.value.trim_end().ends_with('%')) {
        (0, _) => Ok(q.value),
        (1, true) => Ok(q.value * 100.0),
        _ => Err(Diagnostic::at(&s.span, format!("`{}` mixes `%` into an expression", s.value))
            .label("expected a percent change such as -12.2 or -12.2 %")),
    }
}

/// Read an `attribution:` mapping: `grid`, `cohorts` and optionally `default_sd` (percentage
/// points, for observations given without one; 5 when absent).
///
/// ```yaml
/// attribution:
///   grid: combined
///   default_sd: 5            # percentage points, for observations given without one
///   cohorts:
///     kowalewski_pnx: {description: "...", RVEDV: 20.8, RVESV: {change: 42.7, sd: 8}}
/// ```
pub fn spec_from_tree(tree: &Spanned<Tree>) -> Result<AttributionSpec, Diagnostic> {
    let fields = expect_map(tree, "`attribution`", "`grid`, `cohorts` and optionally `default_sd`")?;
    check_unique_keys(fields, "attribution setting")?;
    let get = |k: &str| fields.iter().find(|(key, _)| key.value == k).map(|(_, v)| v);
    let grid = expect_scalar(
        get("grid").ok_or_else(|| {
            Diagnostic::at(&tree.span, "attribution needs `grid: STUDY`").label("expected the name of a two-parameter grid study")
        })?,
        "`grid`",
    )?;
    let default_sd = match get("default_sd") {
        Some(v) => num(&expect_scalar(v, "`default_sd`")?)?,
        None => 5.0,
    };
    let cohorts_tree = get("cohorts").ok_or_else(|| {
        Diagnostic::at(&tree.span, "attribution needs `cohorts`").label("expected cohort names mapped to observed percent changes")
    })?;
    let mut cohorts = Vec::new();
    for (name, obs) in expect_map(cohorts_tree, "`cohorts`", "cohort names mapped to `{METRIC: change, ...}`")? {
        let mut c = Cohort { name: name.value.clone(), description: None, observations: Vec::new() };
        for (metric, v) in expect_map(obs, "a cohort", "metric names mapped to percent changes")? {
            if metric.value == "description" {
                c.description = Some(expect_scalar(v, "`description`")?.value);
                continue;
            }
            let (change, sd) = match &v.value {
                Tree::Scalar(_) => (num(&expect_scalar(v, "a change")?)?, default_sd),
                Tree::Map(m) => {
                    let field = |k: &str| m.iter().find(|(key, _)| key.value == k).map(|(_, v)| v);
                    let change = num(&expect_scalar(
                        field("change")
                            .ok_or_else(|| Diagnostic::at(&v.span, "missing `change`").label("expected `{change: .., sd: ..}`"))?,
                        "`change`",
                    )?)?;
                    let sd = match field("sd") {
                        Some(s) => num(&expect_scalar(s, "`sd`")?)?,
                        None => default_sd,
                    };
                    (change, sd)
                }
                _ => return Err(Diagnostic::at(&v.span, "bad observation").label("expected a percent change or `{change: .., sd: ..}`")),
            };
            if sd <= 0.0 {
                return Err(Diagnostic::at(&v.span, "an observation's sd must be positive").label("expected sd > 0 (percentage points)"));
            }
            c.observations.push(Observation { metric: metric.value.clone(), change_pct: change, sd });
        }
        if c.observations.is_empty() {
            return Err(
                Diagnostic::at(&name.span, format!("cohort `{}` has no observations", name.value)).label("expected e.g. `RVEF: -11.1`")
            );
        }
        cohorts.push(c);
    }
    Ok(AttributionSpec { grid, cohorts })
}

/// Fit every cohort on the grid's points: the attribution as `results.json` holds it.
pub fn attribute(spec: &AttributionSpec, grid: &StudyResult) -> Attribution {
    let (px, py) = (&grid.parameters[0], &grid.parameters[1]);
    let coord = |p: &crate::study::PointResult, k: &str| p.values.get(k).and_then(|v| v.as_f64()).unwrap_or(f64::NAN);
    let mut xs: Vec<f64> = grid.points.iter().map(|p| coord(p, px)).collect();
    let mut ys: Vec<f64> = grid.points.iter().map(|p| coord(p, py)).collect();
    for v in [&mut xs, &mut ys] {
        v.sort_by(f64::total_cmp);
        v.dedup();
    }
    let mut cohorts = Vec::new();
    for c in &spec.cohorts {
        let chi2: Vec<Option<f64>> = grid
            .points
            .iter()
            .map(|p| {
                if p.status != "ok" {
                    return None;
                }
                let mut sum = 0.0;
                for o in &c.observations {
                    let model = p.change_pct.get(&o.metric)?;
                    sum += ((model - o.change_pct) / o.sd).powi(2);
                }
                Some(sum)
            })
            .collect();
        let best = chi2.iter().enumerate().filter_map(|(i, v)| v.map(|v| (i, v))).min_by(|a, b| a.1.total_cmp(&b.1));
        let Some((bi, bmin)) = best else {
            cohorts.push((c.name.clone(), CohortResult::Error { error: "no grid point has all the cohort's metrics".into() }));
            continue;
        };
        let objective: Vec<Vec<Option<f64>>> = ys
            .iter()
            .map(|&y| {
                xs.iter().map(|&x| grid.points.iter().position(|p| coord(p, px) == x && coord(p, py) == y).and_then(|i| chi2[i])).collect()
            })
            .collect();
        let region: Vec<[f64; 2]> = grid
            .points
            .iter()
            .zip(&chi2)
            .filter(|(_, c)| c.is_some_and(|c| c - bmin <= DELTA_CHI2_95))
            .map(|(p, _)| [coord(p, px), coord(p, py)])
            .collect();
        let range = |i: usize| {
            let vals: Vec<f64> = region.iter().map(|r| r[i]).collect();
            [vals.iter().cloned().fold(f64::INFINITY, f64::min), vals.iter().cloned().fold(f64::NEG_INFINITY, f64::max)]
        };
        let bp = &grid.points[bi];
        let fit = c
            .observations
            .iter()
            .map(|o| (o.metric.clone(), FitEntry { observed: o.change_pct, sd: o.sd, model: bp.change_pct.get(&o.metric) }))
            .collect();
        let on_edge = region.iter().any(|r| r[0] == xs[0] || r[0] == xs[xs.len() - 1] || r[1] == ys[0] || r[1] == ys[ys.len() - 1]);
        let fit = CohortFit {
            description: c.description.clone(),
            x: Axis { name: px.clone(), values: xs.clone() },
            y: Axis { name: py.clone(), values: ys.clone() },
            objective,
            best: BestFit { x: coord(bp, px), y: coord(bp, py), objective: bmin },
            region_range: Named(vec![(px.clone(), range(0)), (py.clone(), range(1))]),
            region,
            fit,
            on_edge,
        };
        cohorts.push((c.name.clone(), CohortResult::Fit(Box::new(fit))));
    }
    // By name, as the files before the schema held them (a JSON object's keys, sorted).
    cohorts.sort_by(|a, b| a.0.cmp(&b.0));
    Attribution { grid: spec.grid.value.clone(), delta_chi2: DELTA_CHI2_95, cohorts: Named(cohorts) }
}

#[cfg(test)]
mod number_tests {
    use super::num;
    use circuitc_syntax::{SourceFile, Span, Spanned};

    fn read(text: &str) -> Result<f64, circuitc_syntax::Diagnostic> {
        let file = SourceFile::new("a.yaml", format!("RVEF: {text}\n"));
        num(&Spanned::new(text.to_string(), Span::new(&file, 6, 6 + text.len())))
    }

    #[test]
    fn a_change_with_or_without_percent_is_in_percentage_points() {
        for text in ["20", "20%", "20 %"] {
            assert!((read(text).unwrap() - 20.0).abs() < 1e-12, "{text}");
        }
        assert_eq!(read("-12.2").unwrap(), -12.2);
    }

    #[test]
    fn repeated_percent_signs_and_units_are_located_errors() {
        let d = read("20%%%").unwrap_err();
        assert_eq!(d.span.expect("located").line_col().0, 1);
        let d = read("5 mmHg").unwrap_err();
        assert_eq!(d.span.expect("located").line_col(), (1, 7));
    }

    #[test]
    fn a_percent_sign_inside_an_expression_is_refused() {
        assert!(read("20 % + 5").is_err());
        assert!((read("10 + 10").unwrap() - 20.0).abs() < 1e-12);
    }
}
