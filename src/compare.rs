//! Runs side by side: several run folders (each with the `summary.json` and `trajectory.csv`
//! that `simulate`, `optimize` and `batch` write) read back, their trajectories overlaid in one
//! set of plots and their summaries tabulated with each run's difference from the first, in
//! `report.html` and `compare.json`.

use crate::markup::escape;
use crate::output::{read_inside, write_atomic, write_json, OutputError};
use crate::plots::{self, Track, TRACK_COLUMNS};
use serde::Serialize;
use serde_json::Value;
use std::fmt::Write;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// A folder that is not a readable run (bad input).
    #[error("{dir}: not a run folder: {why}")]
    NotARun { dir: String, why: String },
    /// Bad arguments.
    #[error("{0}")]
    BadInput(String),
    #[error(transparent)]
    Output(#[from] OutputError),
}

impl CompareError {
    /// Bad input (exit code 2) rather than a failed write.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, CompareError::Output(_))
    }
}

/// One run read back.
#[derive(Debug, Clone)]
pub struct Run {
    pub label: String,
    pub dir: PathBuf,
    pub summary: Value,
    pub track: Track,
}

/// The problem name a summary gives.
fn problem_name(summary: &Value) -> &str {
    summary.get("problem").and_then(Value::as_str).unwrap_or("")
}

/// Read the run in `dir` under `label` (its files must lie in the folder: links are refused).
pub fn read_run(label: &str, dir: &Path) -> Result<Run, CompareError> {
    let not = |why: String| CompareError::NotARun {
        dir: dir.display().to_string(),
        why,
    };
    if !dir.is_dir() {
        return Err(not("no such folder".into()));
    }
    let text = |name: &str| {
        read_inside(&dir.join(name)).map_err(|e| not(format!("cannot read {name}: {e}")))
    };
    let summary: Value = serde_json::from_str(&text("summary.json")?)
        .map_err(|e| not(format!("summary.json is not JSON: {e}")))?;
    if summary.get("problem").and_then(Value::as_str).is_none()
        || !summary.get("final").is_some_and(Value::is_object)
    {
        return Err(not(
            "summary.json has no `problem` and `final`: not a run's summary (a batch's summary.json is in its problems' folders)".into(),
        ));
    }
    let csv_text = text("trajectory.csv")?;
    let mut reader = csv::Reader::from_reader(csv_text.as_bytes());
    let header = reader
        .headers()
        .map_err(|e| not(format!("trajectory.csv: {e}")))?
        .clone();
    let index: Vec<usize> = TRACK_COLUMNS
        .iter()
        .map(|&c| {
            header
                .iter()
                .position(|h| h == c)
                .ok_or_else(|| not(format!("trajectory.csv has no column {c}")))
        })
        .collect::<Result<_, _>>()?;
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); TRACK_COLUMNS.len()];
    for (line, record) in reader.records().enumerate() {
        let record = record.map_err(|e| not(format!("trajectory.csv: {e}")))?;
        for (col, &i) in columns.iter_mut().zip(&index) {
            let cell = record.get(i).unwrap_or("");
            let v: f64 = cell.trim().parse().map_err(|_| {
                not(format!(
                    "trajectory.csv line {}: {} = {cell:?} is not a number",
                    line + 2,
                    header.get(i).unwrap_or("")
                ))
            })?;
            col.push(v);
        }
    }
    Ok(Run {
        label: label.to_string(),
        dir: dir.to_path_buf(),
        summary,
        track: Track {
            label: label.to_string(),
            columns,
        },
    })
}

/// A cell of the difference table.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Cell {
    Number(Option<f64>),
    Text(Option<String>),
}

/// A row of the difference table: a key of `summary.json`, its value in each run and each
/// run's difference from the first (numbers: value - first; texts: `same` or `changed`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    pub key: String,
    pub label: String,
    pub unit: String,
    pub values: Vec<Cell>,
    pub deltas: Vec<Cell>,
}

/// The compared keys of `summary.json`: key, label, unit, numeric.
const KEYS: &[(&str, &str, &str, bool)] = &[
    ("status", "flight status", "", false),
    ("optimization.status", "optimizer status", "", false),
    ("optimization.payload_kg", "payload", "kg", true),
    ("optimization.objective_value", "objective", "", true),
    ("final.mass_kg", "final mass", "kg", true),
    ("final.time_s", "final time", "s", true),
    ("final.altitude_m", "final altitude", "m", true),
    ("final.speed_m_s", "final inertial speed", "m/s", true),
    (
        "final.flight_path_angle_deg",
        "final flight-path angle",
        "deg",
        true,
    ),
    ("final.a_m", "final semi-major axis", "m", true),
    ("final.e", "final eccentricity", "", true),
    (
        "final.apogee_altitude_m",
        "final apogee altitude",
        "m",
        true,
    ),
    (
        "final.perigee_altitude_m",
        "final perigee altitude",
        "m",
        true,
    ),
    ("final.inclination_deg", "final inclination", "deg", true),
    (
        "final.ground_downrange_m",
        "final ground downrange",
        "m",
        true,
    ),
    ("max_q_pa", "max dynamic pressure", "Pa", true),
    ("max_q_time_s", "time of max dynamic pressure", "s", true),
    (
        "max_alpha_deg",
        "max |angle of attack| (whole flight)",
        "deg",
        true,
    ),
    ("max_axial_accel_g", "max axial acceleration", "g", true),
    ("delta_v.total_m_s", "delta-v", "m/s", true),
    ("optimization.iterations", "optimizer iterations", "", true),
    (
        "optimization.max_constraint_violation",
        "max constraint violation",
        "scaled",
        true,
    ),
];

/// The value at a dotted key.
fn at<'a>(v: &'a Value, key: &str) -> Option<&'a Value> {
    key.split('.').try_fold(v, |v, k| v.get(k))
}

fn number_delta(values: &[Cell]) -> Vec<Cell> {
    let first = match values.first() {
        Some(Cell::Number(Some(a))) => Some(*a),
        _ => None,
    };
    values
        .iter()
        .enumerate()
        .map(|(i, v)| match (i, first, v) {
            (0, _, _) => Cell::Number(None),
            (_, Some(a), Cell::Number(Some(b))) if a.is_finite() && b.is_finite() => {
                Cell::Number(Some(b - a))
            }
            _ => Cell::Number(None),
        })
        .collect()
}

/// The difference table of the runs' summaries; a key no run has is left out.
pub fn table(runs: &[Run]) -> Vec<Row> {
    let mut rows = Vec::new();
    for &(key, label, unit, numeric) in KEYS {
        let raw: Vec<Option<&Value>> = runs.iter().map(|r| at(&r.summary, key)).collect();
        if raw.iter().all(|v| v.is_none_or(Value::is_null)) {
            continue;
        }
        let (values, deltas) = if numeric {
            let values: Vec<Cell> = raw
                .iter()
                .map(|v| Cell::Number(v.and_then(Value::as_f64)))
                .collect();
            let deltas = number_delta(&values);
            (values, deltas)
        } else {
            let values: Vec<Cell> = raw
                .iter()
                .map(|v| Cell::Text(v.and_then(Value::as_str).map(String::from)))
                .collect();
            let deltas = values
                .iter()
                .enumerate()
                .map(|(i, v)| {
                    Cell::Text(
                        (i > 0)
                            .then(|| if *v == values[0] { "same" } else { "changed" }.to_string()),
                    )
                })
                .collect();
            (values, deltas)
        };
        rows.push(Row {
            key: key.to_string(),
            label: label.to_string(),
            unit: unit.to_string(),
            values,
            deltas,
        });
    }
    // Each path limit's peak where it applies, matched by its quantity, kind, value and gate.
    let limit_key = |l: &Value| {
        format!(
            "{} {} {} {}",
            l.get("quantity").and_then(Value::as_str).unwrap_or("?"),
            l.get("kind").and_then(Value::as_str).unwrap_or("?"),
            l.get("limit").map(Value::to_string).unwrap_or_default(),
            l.get("while_q_above_pa")
                .map(Value::to_string)
                .unwrap_or_default()
        )
    };
    let mut seen: Vec<(String, &Value)> = Vec::new();
    for r in runs {
        for l in r
            .summary
            .get("path_limits")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
        {
            let k = limit_key(l);
            if !seen.iter().any(|s| s.0 == k) {
                seen.push((k, l));
            }
        }
    }
    for (i, (k, l)) in seen.iter().enumerate() {
        let values: Vec<Cell> = runs
            .iter()
            .map(|r| {
                let found = r
                    .summary
                    .get("path_limits")
                    .and_then(Value::as_array)
                    .and_then(|ls| ls.iter().find(|x| limit_key(x) == *k));
                Cell::Number(found.and_then(|x| x.get("peak")).and_then(Value::as_f64))
            })
            .collect();
        let q = l.get("quantity").and_then(Value::as_str).unwrap_or("?");
        let limit = l.get("limit").map(Value::to_string).unwrap_or_default();
        let text = match l.get("kind").and_then(Value::as_str) {
            Some("max_abs") => format!("|{q}| <= {limit}"),
            Some("min") => format!("{q} >= {limit}"),
            _ => format!("{q} <= {limit}"),
        };
        let applies = l.get("applies").and_then(Value::as_str).unwrap_or("");
        rows.push(Row {
            key: format!("path_limits[{i}].peak"),
            label: format!("peak where {text} applies ({applies})"),
            unit: match q.rsplit('_').next() {
                Some("pa") => "Pa".to_string(),
                Some(u) => u.to_string(),
                None => String::new(),
            },
            deltas: number_delta(&values),
            values,
        });
    }
    rows
}

/// The shortest text that reads back to the same number.
fn exact(v: f64) -> String {
    format!("{v:?}")
}

/// A number for the table: about ten significant digits, trailing zeros dropped; exponent form
/// when very small or large.
fn shown(v: f64, signed: bool) -> String {
    let a = v.abs();
    let s = if a != 0.0 && !(1e-3..1e9).contains(&a) {
        format!("{v:.6e}")
    } else {
        // About ten significant digits, at most eight decimals.
        let decimals = if a >= 1.0 {
            (9 - a.log10().floor() as i64).clamp(0, 8) as usize
        } else {
            8
        };
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    if signed && v > 0.0 {
        format!("+{s}")
    } else {
        s
    }
}

/// The `compare.json` contents.
#[derive(Serialize)]
struct CompareJson<'a> {
    runs: Vec<RunJson<'a>>,
    rows: &'a [Row],
}

#[derive(Serialize)]
struct RunJson<'a> {
    label: &'a str,
    folder: String,
    problem: &'a str,
}

const STYLE: &str = "body{font-family:sans-serif;margin:2em auto;max-width:1100px;color:#222}\
table{border-collapse:collapse;margin:0.5em 0 1.5em}\
th,td{border:1px solid #bbb;padding:3px 10px;text-align:left}\
td.n{text-align:right;font-variant-numeric:tabular-nums}td.d{color:#555}\
td.changed{color:#a01818;font-weight:bold}th{background:#eee}\
figure{margin:1em 0}svg{max-width:100%;height:auto}figcaption{color:#555;font-size:90%}\
.pair{display:flex;flex-wrap:wrap;gap:1em}.pair figure{flex:1 1 440px;margin:0.5em 0}";

/// The page: the runs, the difference table, the overlays.
pub fn html(runs: &[Run], rows: &[Row], svgs: &[(String, String)]) -> String {
    let mut o = String::new();
    let _ = write!(
        o,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>ascent compare</title>\n<style>{STYLE}</style>\n</head>\n<body>\n\
         <h1>{} runs side by side</h1>\n<table>\n<tr><th>run</th><th>problem</th><th>folder</th></tr>\n",
        runs.len()
    );
    for r in runs {
        let _ = writeln!(
            o,
            "<tr><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(&r.label),
            escape(problem_name(&r.summary)),
            escape(&r.dir.display().to_string())
        );
    }
    o.push_str("</table>\n<h2>Differences</h2>\n<p>Each run's value, and its difference from the first run (value minus first).</p>\n<table>\n<tr><th>quantity</th><th>unit</th>");
    for (i, r) in runs.iter().enumerate() {
        let _ = write!(o, "<th>{}</th>", escape(&r.label));
        if i > 0 {
            let _ = write!(o, "<th>&Delta; {}</th>", escape(&r.label));
        }
    }
    o.push_str("</tr>\n");
    for row in rows {
        let key = escape(&row.key);
        let _ = write!(
            o,
            "<tr><td>{}</td><td>{}</td>",
            escape(&row.label),
            escape(&row.unit)
        );
        for (i, (v, d)) in row.values.iter().zip(&row.deltas).enumerate() {
            match v {
                Cell::Number(Some(x)) => {
                    let _ = write!(
                        o,
                        "<td class=\"n\" data-key=\"{key}\" data-run=\"{i}\" data-value=\"{}\">{}</td>",
                        exact(*x),
                        escape(&shown(*x, false))
                    );
                }
                Cell::Number(None) | Cell::Text(None) => o.push_str("<td>n/a</td>"),
                Cell::Text(Some(t)) => {
                    let _ = write!(o, "<td>{}</td>", escape(t));
                }
            }
            if i == 0 {
                continue;
            }
            match d {
                Cell::Number(Some(x)) => {
                    let _ = write!(
                        o,
                        "<td class=\"n d{}\" data-key=\"{key}\" data-run=\"{i}\" data-delta=\"{}\">{}</td>",
                        if *x != 0.0 { " changed" } else { "" },
                        exact(*x),
                        escape(&shown(*x, true))
                    );
                }
                Cell::Text(Some(t)) => {
                    let _ = write!(
                        o,
                        "<td class=\"d{}\">{}</td>",
                        if t == "changed" { " changed" } else { "" },
                        escape(t)
                    );
                }
                _ => o.push_str("<td class=\"d\"></td>"),
            }
        }
        o.push_str("</tr>\n");
    }
    o.push_str("</table>\n<h2>Trajectories</h2>\n");
    crate::report::figures(&mut o, svgs);
    o.push_str("</body>\n</html>\n");
    o
}

/// Labels for run folders: their problem names, with the folder where two share one.
pub fn labels(summaries: &[(&Path, &Value)]) -> Vec<String> {
    summaries
        .iter()
        .map(|(dir, s)| {
            let name = problem_name(s);
            let shared = summaries
                .iter()
                .filter(|(_, o)| problem_name(o) == name)
                .count()
                > 1;
            if shared || name.is_empty() {
                format!("{name} ({})", dir.display())
            } else {
                name.to_string()
            }
        })
        .collect()
}

/// Write the overlays (`<stem>.svg`), `compare.json` and `report.html` of `runs` into `out`.
pub fn write(out: &Path, runs: &[Run]) -> Result<Vec<Row>, CompareError> {
    let rows = table(runs);
    let tracks: Vec<Track> = runs.iter().map(|r| r.track.clone()).collect();
    let svgs = plots::overlay_svgs(&tracks);
    crate::report::write_svgs(out, &svgs)?;
    write_json(
        &out.join("compare.json"),
        &CompareJson {
            runs: runs
                .iter()
                .map(|r| RunJson {
                    label: &r.label,
                    folder: r.dir.display().to_string(),
                    problem: problem_name(&r.summary),
                })
                .collect(),
            rows: &rows,
        },
    )?;
    write_atomic(
        &out.join("report.html"),
        html(runs, &rows, &svgs).as_bytes(),
    )?;
    Ok(rows)
}

/// `ascent compare`: read the run folders, labelled by their problem names, and write their
/// comparison into `out`, which must not be one of them (its report would be overwritten).
pub fn compare_dirs(dirs: &[PathBuf], out: &Path) -> Result<Vec<Row>, CompareError> {
    if dirs.len() < 2 {
        return Err(CompareError::BadInput(
            "compare needs at least two run folders".into(),
        ));
    }
    let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if let Some(d) = dirs.iter().find(|d| same(d, out)) {
        return Err(CompareError::BadInput(format!(
            "--out {} is the run folder {}: its report would be overwritten",
            out.display(),
            d.display()
        )));
    }
    let first: Vec<Run> = dirs
        .iter()
        .map(|d| read_run("", d))
        .collect::<Result<_, _>>()?;
    let pairs: Vec<(&Path, &Value)> = first
        .iter()
        .map(|r| (r.dir.as_path(), &r.summary))
        .collect();
    let names = labels(&pairs);
    let runs: Vec<Run> = first
        .into_iter()
        .zip(names)
        .map(|(mut r, l)| {
            r.track.label = l.clone();
            r.label = l;
            r
        })
        .collect();
    write(out, &runs)
}
