//! Reading a results directory: every reader returns `Ok(None)` when its file is absent, and
//! an error naming the file when it exists but cannot be read. JSON is read loosely (missing
//! fields, `null` numbers) so partial or older outputs still plot.

use crate::PlotError;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Numeric columns of a CSV file (non-numeric cells read as NaN).
#[derive(Debug, Clone)]
pub(crate) struct Table {
    pub columns: Vec<String>,
    pub data: Vec<Vec<f64>>,
}

impl Table {
    /// Reads the columns of `path` that `keep` accepts (all when `keep` accepts everything).
    pub fn read(path: &Path, keep: &dyn Fn(&str) -> bool) -> Result<Option<Table>, PlotError> {
        if !path.is_file() {
            return Ok(None);
        }
        let parse = |message: String| PlotError::Parse { path: path.to_path_buf(), message };
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            .trim(csv::Trim::All)
            .flexible(true)
            .from_path(path)
            .map_err(|e| parse(e.to_string()))?;
        let header = reader.headers().map_err(|e| parse(e.to_string()))?.clone();
        let wanted: Vec<(usize, String)> =
            header.iter().enumerate().filter(|(_, name)| keep(name)).map(|(i, name)| (i, name.to_string())).collect();
        let mut data = vec![Vec::new(); wanted.len()];
        let mut record = csv::ByteRecord::new();
        while reader.read_byte_record(&mut record).map_err(|e| parse(e.to_string()))? {
            for (slot, (i, _)) in wanted.iter().enumerate() {
                let v =
                    record.get(*i).and_then(|b| std::str::from_utf8(b).ok()).and_then(|s| s.trim().parse::<f64>().ok()).unwrap_or(f64::NAN);
                data[slot].push(v);
            }
        }
        Ok(Some(Table { columns: wanted.into_iter().map(|(_, n)| n).collect(), data }))
    }

    pub fn get(&self, name: &str) -> Option<&[f64]> {
        self.columns.iter().position(|c| c == name).map(|i| self.data[i].as_slice())
    }

    pub fn time(&self) -> Option<&[f64]> {
        self.get("t").or_else(|| self.get("time"))
    }
}

/// Column names of a waveform CSV worth keeping for figures.
pub(crate) fn waveform_column(name: &str) -> bool {
    name == "t" || name == "time" || name.starts_with("P[") || name.ends_with(".V")
}

pub(crate) fn read_json(path: &Path) -> Result<Option<Value>, PlotError> {
    if !path.is_file() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(path).map_err(|source| PlotError::Io { path: path.to_path_buf(), source })?;
    serde_json::from_str(&text).map(Some).map_err(|e| PlotError::Parse { path: path.to_path_buf(), message: e.to_string() })
}

pub(crate) fn num(v: &Value) -> Option<f64> {
    v.as_f64().filter(|x| x.is_finite())
}

pub(crate) fn num_map(v: Option<&Value>) -> BTreeMap<String, f64> {
    v.and_then(Value::as_object).map(|m| m.iter().filter_map(|(k, v)| num(v).map(|x| (k.clone(), x))).collect()).unwrap_or_default()
}

fn nums(v: Option<&Value>) -> Vec<f64> {
    v.and_then(Value::as_array).map(|a| a.iter().map(|x| num(x).unwrap_or(f64::NAN)).collect()).unwrap_or_default()
}

/// A chamber and the CSV columns of its volume and pressure.
#[derive(Debug, Clone)]
pub(crate) struct Chamber {
    pub name: String,
    pub volume: Option<String>,
    pub pressure: Option<String>,
}

/// The model summary the CLI writes beside results (`model` in metrics.json / results.json).
#[derive(Debug, Clone, Default)]
pub(crate) struct ModelInfo {
    pub name: Option<String>,
    pub period: Option<f64>,
    pub chambers: Vec<Chamber>,
    /// Vessel name and pressure column (AO, PA, ...).
    pub vessels: Vec<(String, String)>,
    /// Role of a chamber or vessel by its name here (`LV` -> `left_ventricle`): the circuit
    /// declared or inferred them; names alone never give a role.
    pub roles: BTreeMap<String, String>,
}

pub(crate) const CHAMBER_ROLES: [&str; 4] = ["left_ventricle", "right_ventricle", "left_atrium", "right_atrium"];
pub(crate) const VESSEL_ROLES: [&str; 2] = ["systemic_artery", "pulmonary_artery"];

fn rank(roles: &BTreeMap<String, String>, order: &[&str], name: &str) -> usize {
    roles.get(name).and_then(|r| order.iter().position(|o| o == r)).unwrap_or(order.len())
}

impl ModelInfo {
    pub fn from_json(v: Option<&Value>) -> ModelInfo {
        let Some(v) = v else {
            return ModelInfo::default();
        };
        let mut chambers: Vec<Chamber> = v
            .get("chambers")
            .and_then(Value::as_object)
            .map(|m| {
                m.iter()
                    .map(|(name, c)| Chamber {
                        name: name.clone(),
                        volume: c.get("volume").and_then(Value::as_str).map(String::from),
                        pressure: c.get("pressure").and_then(Value::as_str).map(String::from),
                    })
                    .collect()
            })
            .unwrap_or_default();
        let roles: BTreeMap<String, String> = v
            .get("roles")
            .and_then(Value::as_object)
            .map(|m| m.iter().filter_map(|(role, name)| name.as_str().map(|n| (n.to_string(), role.clone()))).collect())
            .unwrap_or_default();
        chambers.sort_by_key(|c| rank(&roles, &CHAMBER_ROLES, &c.name));
        let mut vessels: Vec<(String, String)> = v
            .get("pressures")
            .and_then(Value::as_object)
            .map(|m| m.iter().filter_map(|(k, c)| c.as_str().map(|c| (k.clone(), c.to_string()))).collect())
            .unwrap_or_default();
        vessels.sort_by_key(|(n, _)| rank(&roles, &VESSEL_ROLES, n));
        ModelInfo {
            name: v.get("name").and_then(Value::as_str).map(String::from),
            period: v.get("period").and_then(num),
            chambers,
            vessels,
            roles,
        }
    }

    /// Fills chambers and vessels from a waveform header (`LV.V`, `P[lv]`) when the model
    /// summary did not list them (in header order, without roles).
    pub fn complete_from(&mut self, table: &Table) {
        if !self.chambers.is_empty() || !self.vessels.is_empty() {
            return;
        }
        let mut used = Vec::new();
        for col in &table.columns {
            if let Some(name) = col.strip_suffix(".V") {
                let p = format!("P[{}]", name.to_ascii_lowercase());
                let pressure = table.columns.iter().find(|c| **c == p).cloned();
                if let Some(p) = &pressure {
                    used.push(p.clone());
                }
                self.chambers.push(Chamber { name: name.to_string(), volume: Some(col.clone()), pressure });
            }
        }
        for col in &table.columns {
            if let Some(inner) = col.strip_prefix("P[").and_then(|s| s.strip_suffix(']')) {
                if !used.contains(col) {
                    self.vessels.push((inner.to_ascii_uppercase(), col.clone()));
                }
            }
        }
    }

    /// The role of a chamber or vessel, by its name here.
    pub fn role(&self, name: &str) -> Option<&str> {
        self.roles.get(name).map(String::as_str)
    }

    /// The chamber that has a role.
    pub fn chamber_with_role(&self, role: &str) -> Option<&Chamber> {
        self.chambers.iter().find(|c| self.role(&c.name) == Some(role))
    }

    /// The chamber or vessel a metric is of (`LVEDV` -> `LV`, `mPAP` -> `PA`), by the names
    /// here and the metric suffixes of analysis/src/metrics.rs.
    pub fn metric_compartment(&self, metric: &str) -> Option<&str> {
        let chamber = self
            .chambers
            .iter()
            .map(|c| c.name.as_str())
            .find(|c| metric.strip_prefix(c).is_some_and(|rest| ["EDV", "ESV", "SV", "EF", "SP", "DP"].contains(&rest)));
        chamber.or_else(|| {
            self.vessels.iter().map(|v| v.0.as_str()).find(|v| {
                metric.strip_prefix(v).is_some_and(|rest| rest == "SP" || rest == "DP")
                    || metric.strip_prefix('m').and_then(|m| m.strip_prefix(v)) == Some("P")
            })
        })
    }

    /// The role of the compartment a metric is of.
    pub fn metric_role(&self, metric: &str) -> Option<&str> {
        self.metric_compartment(metric).and_then(|c| self.role(c))
    }
}

/// A single circuit run: metrics.json.
#[derive(Debug, Clone)]
pub(crate) struct Run {
    pub metrics: BTreeMap<String, f64>,
    pub raw: Value,
    pub model: ModelInfo,
}

#[derive(Debug, Clone, PartialEq)]
pub(crate) enum StudyKind {
    Sweep,
    Grid,
    Scenario,
}

#[derive(Debug, Clone)]
pub(crate) struct StudyPoint {
    pub values: BTreeMap<String, f64>,
    pub metrics: BTreeMap<String, f64>,
    pub change_pct: BTreeMap<String, f64>,
    pub status: String,
    pub label: Option<String>,
    pub message: Option<String>,
}

impl StudyPoint {
    pub fn ok(&self) -> bool {
        self.status.is_empty() || self.status == "ok"
    }
}

#[derive(Debug, Clone)]
pub(crate) struct Study {
    pub name: String,
    pub parameters: Vec<String>,
    pub points: Vec<StudyPoint>,
    pub kind: StudyKind,
    /// Final-cycle waveform files by point index (1-D sweeps).
    pub waveforms: BTreeMap<usize, PathBuf>,
}

impl Study {
    /// The swept parameter's values in point order (sweeps only).
    pub fn sweep_values(&self) -> Vec<Option<f64>> {
        let p = self.parameters.first();
        self.points.iter().map(|pt| p.and_then(|p| pt.values.get(p).copied())).collect()
    }
}

/// A study run: results.json and its waveforms.
#[derive(Debug, Clone)]
pub(crate) struct StudyResults {
    pub model: ModelInfo,
    pub baseline: BTreeMap<String, f64>,
    pub studies: Vec<Study>,
}

#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Index {
    pub s1: f64,
    pub s1_conf: f64,
    pub st: f64,
    pub st_conf: f64,
}

pub(crate) type IndexTable = BTreeMap<String, BTreeMap<String, Index>>;

#[derive(Debug, Clone)]
pub(crate) struct Sobol {
    pub indices: IndexTable,
    pub convergence: Vec<(f64, IndexTable)>,
}

#[derive(Debug, Clone)]
pub(crate) struct Local {
    pub sigma: BTreeMap<String, BTreeMap<String, f64>>,
    pub top: Vec<(String, String, f64)>,
}

#[derive(Debug, Clone)]
pub(crate) struct Cohort {
    pub name: String,
    pub description: Option<String>,
    pub x_name: String,
    pub x: Vec<f64>,
    pub y_name: String,
    pub y: Vec<f64>,
    /// objective[row of y][column of x]
    pub objective: Vec<Vec<f64>>,
    pub best: Option<(f64, f64, Option<f64>)>,
    pub region: Vec<(f64, f64)>,
}

/// Everything found in a results directory.
#[derive(Debug, Clone, Default)]
pub(crate) struct Results {
    pub run: Option<Run>,
    pub final_cycle: Option<Table>,
    pub whole_run: Option<Table>,
    pub study: Option<StudyResults>,
    pub baseline_waves: Option<Table>,
    pub sobol: Option<Sobol>,
    pub local: Option<Local>,
    pub cohorts: Vec<Cohort>,
}

impl Results {
    pub fn is_empty(&self) -> bool {
        self.run.is_none()
            && self.final_cycle.is_none()
            && self.whole_run.is_none()
            && self.study.is_none()
            && self.baseline_waves.is_none()
            && self.sobol.is_none()
            && self.local.is_none()
            && self.cohorts.is_empty()
    }

    /// The model summary from whichever results file has one.
    pub fn model(&self) -> ModelInfo {
        let mut m = match (&self.run, &self.study) {
            (Some(r), _) if !r.model.chambers.is_empty() => r.model.clone(),
            (_, Some(s)) => s.model.clone(),
            (Some(r), None) => r.model.clone(),
            (None, None) => ModelInfo::default(),
        };
        for t in [&self.final_cycle, &self.baseline_waves, &self.whole_run].into_iter().flatten() {
            m.complete_from(t);
        }
        m
    }

    pub fn load(dir: &Path) -> Result<Results, PlotError> {
        let mut r = Results::default();
        if let Some(v) = read_json(&dir.join("metrics.json"))? {
            r.run = Some(Run { metrics: num_map(v.get("metrics")), model: ModelInfo::from_json(v.get("model")), raw: v });
        }
        r.final_cycle = Table::read(&dir.join("waveforms.csv"), &waveform_column)?;
        r.whole_run = Table::read(&dir.join("waveforms_run.csv"), &waveform_column)?;
        r.baseline_waves = Table::read(&dir.join("waveforms/baseline.csv"), &waveform_column)?;
        if let Some(v) = read_json(&dir.join("results.json"))? {
            r.study = Some(read_study(dir, v)?);
        }
        if let Some(v) = read_json(&dir.join("sobol/indices.json"))? {
            r.sobol = Some(Sobol {
                indices: index_table(v.get("indices")),
                convergence: v
                    .get("convergence")
                    .and_then(Value::as_array)
                    .map(|a| {
                        a.iter()
                            .filter_map(|step| {
                                let n = step.get("base_samples").and_then(num)?;
                                Some((n, index_table(step.get("indices"))))
                            })
                            .collect()
                    })
                    .unwrap_or_default(),
            });
        }
        if let Some(v) = read_json(&dir.join("local/sensitivity.json"))? {
            let sigma = v
                .get("sigma")
                .and_then(Value::as_object)
                .map(|m| m.iter().map(|(metric, row)| (metric.clone(), num_map(Some(row)))).collect())
                .unwrap_or_default();
            let top = v
                .get("top")
                .and_then(Value::as_array)
                .map(|a| {
                    a.iter()
                        .filter_map(|e| {
                            Some((
                                e.get("metric")?.as_str()?.to_string(),
                                e.get("parameter")?.as_str()?.to_string(),
                                e.get("sigma").and_then(num)?,
                            ))
                        })
                        .collect()
                })
                .unwrap_or_default();
            r.local = Some(Local { sigma, top });
        }
        if let Some(v) = read_json(&dir.join("attribution/attribution.json"))? {
            r.cohorts.extend(cohorts(&v));
        }
        // Attribution studies inside results.json (`studies.<name>.attribution`), unless the
        // same cohorts came from attribution/attribution.json.
        if r.cohorts.is_empty() {
            if let Some(v) = read_json(&dir.join("results.json"))? {
                if let Some(m) = v.get("studies").and_then(Value::as_object) {
                    for s in m.values() {
                        if let Some(a) = s.get("attribution") {
                            r.cohorts.extend(cohorts(a));
                        }
                    }
                }
            }
        }
        Ok(r)
    }
}

/// The cohorts of an attribution result (`{"cohorts": {name: {x, y, objective, best, region}}}`);
/// cohorts without a grid (an `error` entry) are left out.
fn cohorts(v: &Value) -> Vec<Cohort> {
    let mut out = Vec::new();
    let Some(m) = v.get("cohorts").and_then(Value::as_object) else {
        return out;
    };
    for (name, c) in m {
        let axis = |k: &str| {
            let a = c.get(k);
            (a.and_then(|a| a.get("name")).and_then(Value::as_str).unwrap_or(k).to_string(), nums(a.and_then(|a| a.get("values"))))
        };
        let (x_name, x) = axis("x");
        let (y_name, y) = axis("y");
        if x.is_empty() || y.is_empty() {
            continue;
        }
        let objective =
            c.get("objective").and_then(Value::as_array).map(|rows| rows.iter().map(|row| nums(Some(row))).collect()).unwrap_or_default();
        let best =
            c.get("best").and_then(|b| Some((b.get("x").and_then(num)?, b.get("y").and_then(num)?, b.get("objective").and_then(num))));
        let region = c
            .get("region")
            .and_then(Value::as_array)
            .map(|a| {
                a.iter()
                    .filter_map(|p| {
                        let p = p.as_array()?;
                        Some((num(p.first()?)?, num(p.get(1)?)?))
                    })
                    .collect()
            })
            .unwrap_or_default();
        out.push(Cohort {
            name: name.clone(),
            description: c.get("description").and_then(Value::as_str).map(String::from),
            x_name,
            x,
            y_name,
            y,
            objective,
            best,
            region,
        });
    }
    out
}

fn index_table(v: Option<&Value>) -> IndexTable {
    let mut out = IndexTable::new();
    let Some(m) = v.and_then(Value::as_object) else {
        return out;
    };
    for (metric, params) in m {
        let Some(params) = params.as_object() else {
            continue;
        };
        let row = out.entry(metric.clone()).or_default();
        for (param, ix) in params {
            let g = |k: &str| ix.get(k).and_then(num).unwrap_or(f64::NAN);
            row.insert(param.clone(), Index { s1: g("S1"), s1_conf: g("S1_conf"), st: g("ST"), st_conf: g("ST_conf") });
        }
    }
    out
}

fn read_study(dir: &Path, v: Value) -> Result<StudyResults, PlotError> {
    let mut studies = Vec::new();
    if let Some(m) = v.get("studies").and_then(Value::as_object) {
        for (name, s) in m {
            let parameters: Vec<String> = s
                .get("parameters")
                .and_then(Value::as_array)
                .map(|a| a.iter().filter_map(|p| p.as_str().map(String::from)).collect())
                .unwrap_or_default();
            let points: Vec<StudyPoint> = s
                .get("points")
                .and_then(Value::as_array)
                .map(|a| {
                    a.iter()
                        .map(|p| StudyPoint {
                            values: num_map(p.get("values")),
                            metrics: num_map(p.get("metrics")),
                            change_pct: num_map(p.get("change_pct")),
                            status: p.get("status").and_then(Value::as_str).unwrap_or("ok").to_string(),
                            label: p.get("label").and_then(Value::as_str).map(String::from),
                            message: p.get("message").and_then(Value::as_str).map(String::from),
                        })
                        .collect()
                })
                .unwrap_or_default();
            let scenario = s.get("labels").is_some() || points.iter().any(|p| p.label.is_some());
            let kind = if scenario {
                StudyKind::Scenario
            } else if parameters.len() == 1 {
                StudyKind::Sweep
            } else {
                StudyKind::Grid
            };
            // Scenario labels may also come as a list beside the points.
            let mut points = points;
            if let Some(labels) = s.get("labels").and_then(Value::as_array) {
                for (p, l) in points.iter_mut().zip(labels) {
                    if p.label.is_none() {
                        p.label = l.as_str().map(String::from);
                    }
                }
            }
            let waveforms = waveform_files(&dir.join("waveforms").join(name))?;
            studies.push(Study { name: name.clone(), parameters, points, kind, waveforms });
        }
    }
    Ok(StudyResults {
        model: ModelInfo::from_json(v.get("model")),
        baseline: num_map(v.get("baseline").and_then(|b| b.get("metrics"))),
        studies,
    })
}

fn waveform_files(dir: &Path) -> Result<BTreeMap<usize, PathBuf>, PlotError> {
    let mut out = BTreeMap::new();
    if !dir.is_dir() {
        return Ok(out);
    }
    let entries = std::fs::read_dir(dir).map_err(|source| PlotError::Io { path: dir.to_path_buf(), source })?;
    for e in entries.flatten() {
        let path = e.path();
        if path.extension().and_then(|x| x.to_str()) != Some("csv") {
            continue;
        }
        if let Some(k) = path.file_stem().and_then(|s| s.to_str()).and_then(|s| s.parse::<usize>().ok()) {
            out.insert(k, path);
        }
    }
    Ok(out)
}
