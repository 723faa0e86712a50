//! `ascent batch` and `ascent merge`: many problems in parallel, one folder each, a summary table
//! (`summary.csv`, `summary.json`, `index.html`), comparison with a baseline run, resume after a
//! kill, warm starts from an earlier run's optima, and shards for running on several machines.
//!
//! Each problem's folder gets `batch.json` (its summary row, with a hash of the problem text)
//! written last and atomically: its presence means the problem finished, which `--resume` uses.

use ascent::optimizer::{self, sqp};
use ascent::output::{write_atomic, write_json};
use ascent::{problem, run};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::io::IsTerminal;
use std::path::{Component, Path, PathBuf};
use std::process::ExitCode;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The per-problem file that marks a finished problem (its summary row).
const ROW_FILE: &str = "batch.json";

/// One row of the batch summary.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Row {
    /// The problem's `name` (the file stem when the file cannot be read).
    pub problem: String,
    /// The problem file as found.
    pub file: String,
    /// The problem's result folder name, unique in the batch.
    pub folder: String,
    /// The result folder relative to the summary's own folder.
    pub path: String,
    /// `simulate` or `optimize`.
    pub mode: String,
    /// Flight status (simulate), optimizer status (optimize), `bad_input` or `error`.
    pub status: String,
    /// The flight completed (simulate) or the optimizer converged (optimize).
    pub ok: bool,
    pub payload_kg: Option<f64>,
    pub final_mass_kg: Option<f64>,
    pub max_constraint_violation: Option<f64>,
    pub iterations: Option<u64>,
    /// Not reproducible; left out of comparisons.
    pub wall_time_s: f64,
    pub error: String,
    /// What changed against the baseline; empty when nothing did or there is no baseline.
    pub regression: String,
    /// `applied`, `skipped: <why>`, or empty without `--warm-start`.
    pub warm_start: String,
    /// FNV-1a 64 of the problem text (and of the warm-start design, if one was applied).
    pub problem_sha: String,
}

/// `summary.json` of a batch or a merge.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BatchSummary {
    pub total: usize,
    pub ok: usize,
    pub failed: usize,
    pub regressed: usize,
    pub baseline: Option<String>,
    pub tolerance: f64,
    /// `K/N` for a shard.
    pub shard: Option<String>,
    pub problems: Vec<Row>,
}

pub struct BatchOptions {
    pub paths: Vec<PathBuf>,
    pub out: PathBuf,
    pub jobs: Option<usize>,
    pub quiet: bool,
    pub baseline: Option<PathBuf>,
    pub tolerance: f64,
    pub resume: bool,
    pub warm_start: Option<PathBuf>,
    pub shard: Option<(usize, usize)>,
}

pub struct MergeOptions {
    pub dirs: Vec<PathBuf>,
    pub out: PathBuf,
    pub quiet: bool,
    pub baseline: Option<PathBuf>,
    pub tolerance: f64,
}

/// Parse `K/N` (1 <= K <= N).
pub fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (k, n) = s
        .split_once('/')
        .ok_or_else(|| format!("shard '{s}' is not K/N"))?;
    let k: usize = k
        .trim()
        .parse()
        .map_err(|_| format!("shard '{s}': K is not a number"))?;
    let n: usize = n
        .trim()
        .parse()
        .map_err(|_| format!("shard '{s}': N is not a number"))?;
    if n == 0 || k == 0 || k > n {
        return Err(format!("shard '{s}': need 1 <= K <= N"));
    }
    Ok((k, n))
}

/// FNV-1a, 64 bit.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

fn bad_input(message: String) -> ExitCode {
    eprintln!("error: {message}");
    ExitCode::from(2)
}

/// Absolute, `.`/`..`-free form of a path (without touching the file system beyond the cwd).
fn absolute(p: &Path) -> PathBuf {
    let p = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            c => out.push(c),
        }
    }
    out
}

/// `to` relative to the folder `from`, with `/` separators.
fn relative(from: &Path, to: &Path) -> String {
    let (from, to) = (absolute(from), absolute(to));
    let f: Vec<_> = from.components().collect();
    let t: Vec<_> = to.components().collect();
    let common = f.iter().zip(&t).take_while(|(a, b)| a == b).count();
    let mut parts: Vec<String> = vec!["..".into(); f.len() - common];
    parts.extend(
        t[common..]
            .iter()
            .map(|c| c.as_os_str().to_string_lossy().into_owned()),
    );
    if parts.is_empty() {
        ".".into()
    } else {
        parts.join("/")
    }
}

/// Problem files: files as given, folders searched recursively for `*.toml`; sorted, no repeats.
/// Folders in `exclude` (the batch's own output and inputs) are not searched.
fn discover(paths: &[PathBuf], exclude: &[PathBuf]) -> Result<Vec<PathBuf>, String> {
    fn walk(dir: &Path, exclude: &[PathBuf], out: &mut Vec<PathBuf>) -> Result<(), String> {
        if exclude.contains(&absolute(dir)) {
            return Ok(());
        }
        let entries =
            std::fs::read_dir(dir).map_err(|e| format!("{}: cannot read: {e}", dir.display()))?;
        for entry in entries {
            let entry = entry.map_err(|e| format!("{}: {e}", dir.display()))?;
            let p = entry.path();
            if p.is_dir() {
                walk(&p, exclude, out)?;
            } else if p.extension().is_some_and(|e| e == "toml") {
                out.push(p);
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            walk(p, exclude, &mut out)?;
        } else if p.is_file() {
            out.push(p.clone());
        } else {
            return Err(format!("{}: no such file or folder", p.display()));
        }
    }
    out.sort();
    out.dedup();
    Ok(out)
}

/// A name usable as a folder name.
fn sanitize(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() || s.chars().all(|c| c == '.') {
        "problem".into()
    } else {
        s
    }
}

/// Unique folder names, in list order: a shared name gets `-<file stem>`, then `-2`, `-3`...
fn unique_folders(names: &[String], stems: &[String]) -> Vec<String> {
    let mut count: HashMap<&str, usize> = HashMap::new();
    for n in names {
        *count.entry(n.as_str()).or_default() += 1;
    }
    let first: Vec<String> = names
        .iter()
        .zip(stems)
        .map(|(n, s)| {
            if count[n.as_str()] > 1 {
                format!("{n}-{s}")
            } else {
                n.clone()
            }
        })
        .collect();
    let mut taken: HashMap<String, usize> = HashMap::new();
    for f in &first {
        *taken.entry(f.clone()).or_default() += 1;
    }
    let mut used: std::collections::HashSet<String> = std::collections::HashSet::new();
    first
        .into_iter()
        .map(|f| {
            if taken[&f] == 1 && used.insert(f.clone()) {
                return f;
            }
            let mut k = 2;
            loop {
                let c = format!("{f}-{k}");
                if !taken.contains_key(&c) && used.insert(c.clone()) {
                    return c;
                }
                k += 1;
            }
        })
        .collect()
}

/// A problem of the batch, read and parsed.
struct Item {
    index: usize,
    file: PathBuf,
    text: Result<String, String>,
    parsed: Result<problem::Problem, String>,
    name: String,
    folder: String,
}

fn prepare(files: &[PathBuf]) -> Vec<Item> {
    let mut items: Vec<Item> = files
        .par_iter()
        .enumerate()
        .map(|(index, file)| {
            let text = std::fs::read_to_string(file)
                .map_err(|e| format!("{}: cannot read the file: {e}", file.display()));
            let parsed = match &text {
                Ok(t) => problem::parse(t, &file.display().to_string()).map_err(|e| e.to_string()),
                Err(e) => Err(e.clone()),
            };
            let stem = file
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let name = match (&parsed, &text) {
                (Ok(p), _) => p.mission.name.clone(),
                // A bad file: its `name` if the TOML can be read, else the file stem.
                (Err(_), Ok(t)) => toml::from_str::<toml::Table>(t)
                    .ok()
                    .and_then(|v| v.get("name").and_then(|n| n.as_str()).map(String::from))
                    .unwrap_or(stem),
                (Err(_), Err(_)) => stem,
            };
            Item {
                index,
                file: file.clone(),
                text,
                parsed,
                name,
                folder: String::new(),
            }
        })
        .collect();
    let names: Vec<String> = items.iter().map(|i| sanitize(&i.name)).collect();
    let stems: Vec<String> = items
        .iter()
        .map(|i| sanitize(&i.file.file_stem().unwrap_or_default().to_string_lossy()))
        .collect();
    for (item, folder) in items.iter_mut().zip(unique_folders(&names, &stems)) {
        item.folder = folder;
    }
    items
}

/// Progress display: bars on a terminal, log lines otherwise, nothing when quiet.
struct Progress {
    bars: Option<(MultiProgress, ProgressBar)>,
    plain: bool,
    total: usize,
    done: Mutex<(usize, usize)>,
}

impl Progress {
    fn new(total: usize, quiet: bool) -> Progress {
        let terminal = !quiet && std::io::stderr().is_terminal();
        let bars = terminal.then(|| {
            let mp = MultiProgress::with_draw_target(ProgressDrawTarget::stderr());
            let bar = mp.add(ProgressBar::new(total as u64));
            bar.set_style(
                ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} {msg}")
                    .unwrap()
                    .progress_chars("=> "),
            );
            bar.set_message("failures: 0");
            bar.enable_steady_tick(Duration::from_millis(200));
            (mp, bar)
        });
        Progress {
            bars,
            plain: !quiet && !terminal,
            total,
            done: Mutex::new((0, 0)),
        }
    }

    /// A live line for one running problem.
    fn start(&self, name: &str, mode: &str) -> Option<ProgressBar> {
        let (mp, main) = self.bars.as_ref()?;
        let line = mp.insert_before(main, ProgressBar::new_spinner());
        line.set_style(ProgressStyle::with_template("  {spinner} {prefix}: {msg}").unwrap());
        line.set_prefix(name.to_string());
        line.set_message(format!("{mode}..."));
        line.enable_steady_tick(Duration::from_millis(120));
        Some(line)
    }

    fn finish(&self, line: Option<ProgressBar>, row: &Row, reused: bool) {
        let (done, failed) = {
            let mut d = self.done.lock().unwrap();
            d.0 += 1;
            if !row.ok {
                d.1 += 1;
            }
            *d
        };
        if let Some(line) = line {
            line.finish_and_clear();
        }
        if let Some((_, main)) = &self.bars {
            main.inc(1);
            main.set_message(format!("failures: {failed}"));
        } else if self.plain {
            eprintln!(
                "[{done}/{}] {}: {} ({}{}, {:.2} s)",
                self.total,
                row.folder,
                row.status,
                row.mode,
                if reused { ", reused" } else { "" },
                row.wall_time_s
            );
        }
    }

    fn end(&self) {
        if let Some((_, main)) = &self.bars {
            main.finish_and_clear();
        }
    }
}

/// Live-line callback for an optimization.
fn optimizer_progress(line: &Option<ProgressBar>) -> Option<sqp::ProgressFn> {
    let line = line.clone()?;
    Some(Arc::new(move |r: &sqp::IterRecord| {
        line.set_message(format!(
            "iteration {} objective {:.9e} violation {:.2e}",
            r.iteration, r.objective, r.max_violation
        ))
    }))
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// The vehicle's payload mass: the optimum's when the payload is designed, else the file's (none
/// when the file does not give one).
fn payload(p: &problem::Problem, optimum: Option<&[f64]>) -> Option<f64> {
    let designed = p.formulation.as_ref().and_then(|f| {
        f.design
            .variables
            .iter()
            .position(|v| v.target == ascent::design::Target::PayloadMass)
    });
    if let (Some(i), Some(x)) = (designed, optimum) {
        return x.get(i).copied();
    }
    let value: toml::Value = toml::from_str(&p.source).ok()?;
    problem::keypath::KeyPath::parse("vehicle.payload_mass_kg")?
        .lookup(&value)
        .and_then(problem::keypath::number)
}

/// Start the optimization from an earlier run's optimum (its `optimization.design`), when it has
/// the same design variables. Returns the starting design and the design by name, or why not.
fn warm_start(
    p: &problem::Problem,
    dir: &Path,
) -> Result<(Vec<f64>, BTreeMap<String, f64>), String> {
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path).map_err(|_| "no earlier summary.json".to_string())?;
    let json: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let design = json
        .get("optimization")
        .and_then(|o| o.get("design"))
        .and_then(|d| d.as_object())
        .ok_or("the earlier summary has no optimization.design")?;
    let f = p.formulation.as_ref().ok_or("the problem has no [optimize] section")?;
    let names: Vec<&str> = f.design.variables.iter().map(|v| v.name.as_str()).collect();
    if names.len() != design.len() || names.iter().any(|n| !design.contains_key(*n)) {
        return Err("the design variables differ".into());
    }
    let x: Vec<f64> = names
        .iter()
        .map(|n| {
            design[*n]
                .as_f64()
                .filter(|v| v.is_finite())
                .ok_or(format!("design value {n} is not a number"))
        })
        .collect::<Result<_, _>>()?;
    let applied = names.iter().map(|n| n.to_string()).zip(x.iter().copied()).collect();
    Ok((x, applied))
}

/// Run one problem into `out/<folder>/` and return its row (or the row of an earlier finished run
/// when resuming and the problem is unchanged).
fn run_one(item: &Item, opts: &BatchOptions, progress: &Progress) -> (Row, bool) {
    let dir = opts.out.join(&item.folder);
    let mode = match &item.parsed {
        Ok(p) if p.formulation.is_some() => "optimize",
        _ => "simulate",
    };
    let mut row = Row {
        problem: item.name.clone(),
        file: item.file.display().to_string(),
        folder: item.folder.clone(),
        path: item.folder.clone(),
        mode: mode.into(),
        status: String::new(),
        ok: false,
        payload_kg: None,
        final_mass_kg: None,
        max_constraint_violation: None,
        iterations: None,
        wall_time_s: 0.0,
        error: String::new(),
        regression: String::new(),
        warm_start: String::new(),
        problem_sha: String::new(),
    };
    let (text, parsed) = match (&item.text, &item.parsed) {
        (Ok(t), Ok(p)) => (t, p),
        (_, Err(e)) => {
            row.status = "bad_input".into();
            row.error = e.clone();
            if let Ok(t) = &item.text {
                row.problem_sha = format!("{:016x}", fnv1a64(t.as_bytes()));
            }
            progress.finish(None, &row, false);
            return (row, false);
        }
        (Err(e), _) => unreachable!("{e}"),
    };
    // Warm start (before the hash: the starting design is part of what was run).
    let mut hashed = text.clone();
    let mut warm = None;
    if let (Some(wdir), "optimize") = (&opts.warm_start, mode) {
        match warm_start(parsed, &wdir.join(&item.folder)) {
            Ok((x, design)) => {
                hashed.push_str("\0warm-start\0");
                hashed.push_str(&serde_json::to_string(&design).unwrap_or_default());
                row.warm_start = "applied".into();
                warm = Some(x);
            }
            Err(why) => row.warm_start = format!("skipped: {why}"),
        }
    }
    row.problem_sha = format!("{:016x}", fnv1a64(hashed.as_bytes()));
    let row_path = dir.join(ROW_FILE);
    if opts.resume {
        let earlier: Option<Row> = std::fs::read_to_string(&row_path)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
        if let Some(mut earlier) = earlier {
            if earlier.problem_sha == row.problem_sha
                && earlier.file == row.file
                && dir.join("summary.json").is_file()
            {
                earlier.path = item.folder.clone();
                earlier.regression.clear();
                progress.finish(None, &earlier, true);
                return (earlier, true);
            }
        }
    }
    // Whatever was there is no longer a finished result; temporary files of a killed run go too.
    let _ = std::fs::remove_file(&row_path);
    if let Ok(entries) = std::fs::read_dir(&dir) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') && name.ends_with(".tmp") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    let problem = parsed;
    let line = progress.start(&item.folder, mode);
    let start = Instant::now();
    if mode == "optimize" {
        // A killed optimization resumes from its checkpoint under --resume.
        let checkpoint = if opts.resume {
            run::Checkpoint::Resume
        } else {
            run::Checkpoint::Fresh
        };
        match run::optimize(problem, &dir, warm, optimizer_progress(&line), checkpoint) {
            Ok((outcome, opt)) => {
                let r = &opt.result;
                row.status = optimizer::status_name(&r.status).into();
                row.ok = outcome.success;
                row.payload_kg = payload(problem, Some(&opt.design));
                row.final_mass_kg = finite(outcome.summary.final_state.mass_kg);
                row.max_constraint_violation = finite(r.max_violation);
                row.iterations = Some(r.iterations);
                if !outcome.success {
                    row.error = r.message.clone();
                }
            }
            Err(e) => {
                row.status = if e.is_bad_input() {
                    "bad_input"
                } else {
                    "error"
                }
                .into();
                row.error = e.to_string();
            }
        }
    } else {
        match run::simulate(problem, &dir) {
            Ok(outcome) => {
                let s = &outcome.summary;
                row.status = s.status.clone();
                row.ok = outcome.success;
                row.payload_kg = payload(problem, None);
                row.final_mass_kg = finite(s.final_state.mass_kg);
                if !outcome.success {
                    row.error = s.reason.clone();
                }
            }
            Err(e) => {
                row.status = "error".into();
                row.error = e.to_string();
            }
        }
    }
    row.wall_time_s = start.elapsed().as_secs_f64();
    if row.status != "bad_input" {
        if let Err(e) = write_json(&row_path, &row) {
            row.status = "error".into();
            row.ok = false;
            row.error = e.to_string();
        }
    }
    progress.finish(line, &row, false);
    (row, false)
}

/// Read a batch `summary.json` (a file, or the folder holding it).
fn read_summary(path: &Path) -> Result<(PathBuf, BatchSummary), String> {
    let file = if path.is_dir() {
        path.join("summary.json")
    } else {
        path.to_path_buf()
    };
    let text = std::fs::read_to_string(&file)
        .map_err(|e| format!("{}: cannot read: {e}", file.display()))?;
    let s: BatchSummary = serde_json::from_str(&text)
        .map_err(|e| format!("{}: not a batch summary: {e}", file.display()))?;
    let dir = file.parent().unwrap_or(Path::new(".")).to_path_buf();
    Ok((dir, s))
}

/// Relative change beyond `tol` (NaN/None count as values of their own).
fn changed(a: Option<f64>, b: Option<f64>, tol: f64) -> bool {
    match (a, b) {
        (Some(a), Some(b)) => {
            let scale = a.abs().max(b.abs());
            scale > 0.0 && (a - b).abs() > tol * scale
        }
        (None, None) => false,
        _ => true,
    }
}

fn show(x: Option<f64>) -> String {
    x.map_or("none".into(), |v| format!("{v}"))
}

/// Fill each row's `regression` against the baseline rows (matched by folder); print what
/// regressed. Returns the number of regressed rows.
fn compare(rows: &mut [Row], baseline: &[Row], tol: f64, quiet: bool) -> usize {
    let old: HashMap<&str, &Row> = baseline.iter().map(|r| (r.folder.as_str(), r)).collect();
    let mut regressed = 0;
    for row in rows.iter_mut() {
        row.regression.clear();
        let Some(b) = old.get(row.folder.as_str()) else {
            if !quiet {
                println!("new: {} (not in the baseline)", row.folder);
            }
            continue;
        };
        let mut what = Vec::new();
        if b.ok && !row.ok {
            what.push(format!("new failure ({})", row.status));
        }
        if b.status != row.status {
            what.push(format!("status {} -> {}", b.status, row.status));
        }
        if changed(row.payload_kg, b.payload_kg, tol) {
            what.push(format!(
                "payload_kg {} -> {}",
                show(b.payload_kg),
                show(row.payload_kg)
            ));
        }
        if changed(row.final_mass_kg, b.final_mass_kg, tol) {
            what.push(format!(
                "final_mass_kg {} -> {}",
                show(b.final_mass_kg),
                show(row.final_mass_kg)
            ));
        }
        if !what.is_empty() {
            regressed += 1;
            row.regression = what.join("; ");
            println!("REGRESSION {}: {}", row.folder, row.regression);
        }
    }
    let now: std::collections::HashSet<&str> = rows.iter().map(|r| r.folder.as_str()).collect();
    for b in baseline {
        if !now.contains(b.folder.as_str()) && !quiet {
            println!("missing: {} (in the baseline, not in this run)", b.folder);
        }
    }
    regressed
}

/// Shortest round-trip text, in exponent form when very small or large.
fn csv_number(x: Option<f64>) -> String {
    x.map_or(String::new(), |v| {
        if v != 0.0 && !(1e-4..1e15).contains(&v.abs()) {
            format!("{v:e}")
        } else {
            format!("{v}")
        }
    })
}

fn summary_csv(rows: &[Row]) -> Result<Vec<u8>, String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let e = |e: csv::Error| e.to_string();
    w.write_record([
        "problem",
        "file",
        "folder",
        "path",
        "mode",
        "status",
        "ok",
        "payload_kg",
        "final_mass_kg",
        "max_constraint_violation",
        "iterations",
        "wall_time_s",
        "error",
        "regression",
        "warm_start",
        "problem_sha",
    ])
    .map_err(e)?;
    for r in rows {
        w.write_record([
            r.problem.clone(),
            r.file.clone(),
            r.folder.clone(),
            r.path.clone(),
            r.mode.clone(),
            r.status.clone(),
            r.ok.to_string(),
            csv_number(r.payload_kg),
            csv_number(r.final_mass_kg),
            csv_number(r.max_constraint_violation),
            r.iterations.map_or(String::new(), |i| i.to_string()),
            format!("{:.3}", r.wall_time_s),
            r.error.clone(),
            r.regression.clone(),
            r.warm_start.clone(),
            r.problem_sha.clone(),
        ])
        .map_err(e)?;
    }
    w.into_inner().map_err(|e| e.to_string())
}

fn url_escape(s: &str) -> String {
    s.bytes()
        .map(|b| {
            if b.is_ascii_alphanumeric() || b"-._~/".contains(&b) {
                (b as char).to_string()
            } else {
                format!("%{b:02X}")
            }
        })
        .collect()
}

fn index_html(out: &Path, s: &BatchSummary) -> String {
    let mut h = String::from(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>ascent batch</title>\n<style>\n\
         body { font-family: sans-serif; margin: 2em; }\n\
         table { border-collapse: collapse; }\n\
         th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; }\n\
         th { background: #eee; }\n td.num { text-align: right; font-family: monospace; }\n\
         tr.fail td.status { background: #f8d0d0; }\n tr.ok td.status { background: #d4f0d4; }\n\
         td.regression { color: #a00; }\n</style>\n</head>\n<body>\n<h1>ascent batch</h1>\n",
    );
    h.push_str(&format!(
        "<p>{} problems: {} ok, {} failed, {} regressed{}{}.</p>\n",
        s.total,
        s.ok,
        s.failed,
        s.regressed,
        s.baseline
            .as_ref()
            .map(|b| format!(
                " (baseline {}, relative tolerance {})",
                ascent::report::escape(b),
                s.tolerance
            ))
            .unwrap_or_default(),
        s.shard
            .as_ref()
            .map(|k| format!("; shard {k}"))
            .unwrap_or_default()
    ));
    h.push_str(
        "<table>\n<tr><th>problem</th><th>mode</th><th>status</th><th>payload (kg)</th>\
         <th>final mass (kg)</th><th>max violation</th><th>iterations</th><th>wall time (s)</th>\
         <th>regression</th><th>error</th><th>file</th></tr>\n",
    );
    for r in &s.problems {
        let folder = out.join(&r.path);
        let link = if folder.join("report.html").is_file() {
            Some(format!("{}/report.html", r.path))
        } else if folder.join("summary.json").is_file() {
            Some(format!("{}/summary.json", r.path))
        } else {
            None
        };
        let name = match &link {
            Some(l) => format!(
                "<a href=\"{}\">{}</a> (<a href=\"{}/\">files</a>)",
                ascent::report::escape(&url_escape(l)),
                ascent::report::escape(&r.folder),
                ascent::report::escape(&url_escape(&r.path))
            ),
            None => ascent::report::escape(&r.folder),
        };
        let num = |x: Option<f64>, p: usize| x.map_or(String::new(), |v| format!("{v:.p$}"));
        h.push_str(&format!(
            "<tr class=\"{}\"><td>{}</td><td>{}</td><td class=\"status\">{}</td>\
             <td class=\"num\">{}</td><td class=\"num\">{}</td><td class=\"num\">{}</td>\
             <td class=\"num\">{}</td><td class=\"num\">{:.2}</td><td class=\"regression\">{}</td>\
             <td>{}</td><td>{}</td></tr>\n",
            if r.ok { "ok" } else { "fail" },
            name,
            r.mode,
            ascent::report::escape(&r.status),
            num(r.payload_kg, 3),
            num(r.final_mass_kg, 3),
            r.max_constraint_violation
                .map_or(String::new(), |v| format!("{v:.2e}")),
            r.iterations.map_or(String::new(), |i| i.to_string()),
            r.wall_time_s,
            ascent::report::escape(&r.regression),
            ascent::report::escape(&r.error),
            ascent::report::escape(&r.file)
        ));
    }
    h.push_str("</table>\n</body>\n</html>\n");
    h
}

/// Counts, baseline comparison, the three summary files, the printed table; the exit code.
fn finish(
    out: &Path,
    mut rows: Vec<Row>,
    baseline: Option<(&Path, &BatchSummary)>,
    tolerance: f64,
    shard: Option<String>,
    quiet: bool,
) -> ExitCode {
    let regressed = match baseline {
        Some((_, b)) => compare(&mut rows, &b.problems, tolerance, quiet),
        None => rows.iter().filter(|r| !r.regression.is_empty()).count(),
    };
    let ok = rows.iter().filter(|r| r.ok).count();
    let summary = BatchSummary {
        total: rows.len(),
        ok,
        failed: rows.len() - ok,
        regressed,
        baseline: baseline.map(|(p, _)| p.display().to_string()),
        tolerance,
        shard,
        problems: rows,
    };
    let written = (|| -> Result<(), String> {
        write_atomic(&out.join("summary.csv"), &summary_csv(&summary.problems)?)
            .map_err(|e| e.to_string())?;
        write_json(&out.join("summary.json"), &summary).map_err(|e| e.to_string())?;
        write_atomic(
            &out.join("index.html"),
            index_html(out, &summary).as_bytes(),
        )
        .map_err(|e| e.to_string())
    })();
    for r in &summary.problems {
        println!(
            "{:<20} {:<8} {} {}",
            r.status,
            r.mode,
            r.folder,
            if r.error.is_empty() {
                String::new()
            } else {
                format!("({})", r.error.lines().next().unwrap_or(""))
            }
        );
    }
    println!(
        "batch: {} problems, {} ok, {} failed, {} regressed -> {}",
        summary.total,
        summary.ok,
        summary.failed,
        summary.regressed,
        out.join("index.html").display()
    );
    if let Err(e) = written {
        eprintln!("error: {e}");
        return ExitCode::from(1);
    }
    if summary.failed > 0 || summary.regressed > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    }
}

/// `ascent batch`.
pub fn batch(opts: BatchOptions) -> ExitCode {
    if !opts.tolerance.is_finite() || opts.tolerance < 0.0 {
        return bad_input(format!("--tolerance {} must be >= 0", opts.tolerance));
    }
    let baseline = match &opts.baseline {
        Some(b) => match read_summary(b) {
            Ok((_, s)) => Some(s),
            Err(e) => return bad_input(e),
        },
        None => None,
    };
    if let Some(w) = &opts.warm_start {
        if !w.is_dir() {
            return bad_input(format!("--warm-start {}: no such folder", w.display()));
        }
    }
    let exclude: Vec<PathBuf> = std::iter::once(&opts.out)
        .chain(&opts.baseline)
        .chain(&opts.warm_start)
        .map(|p| absolute(p))
        .collect();
    let files = match discover(&opts.paths, &exclude) {
        Ok(f) if f.is_empty() => return bad_input("no problem files found".into()),
        Ok(f) => f,
        Err(e) => return bad_input(e),
    };
    let pool = match rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs.unwrap_or(0))
        .build()
    {
        Ok(p) => p,
        Err(e) => return bad_input(format!("cannot start the worker threads: {e}")),
    };
    let rows: Vec<(Row, bool)> = pool.install(|| {
        // Folder names come from the whole sorted list, so every shard names alike.
        let mut items = prepare(&files);
        if let Some((k, n)) = opts.shard {
            items.retain(|i| i.index % n == k - 1);
        }
        let progress = Progress::new(items.len(), opts.quiet);
        let rows = items
            .par_iter()
            .map(|item| run_one(item, &opts, &progress))
            .collect();
        progress.end();
        rows
    });
    let reused = rows.iter().filter(|r| r.1).count();
    if opts.resume {
        println!("resume: {reused} reused, {} run", rows.len() - reused);
    }
    let rows: Vec<Row> = rows.into_iter().map(|r| r.0).collect();
    let shard = opts.shard.map(|(k, n)| format!("{k}/{n}"));
    finish(
        &opts.out,
        rows,
        opts.baseline.as_deref().zip(baseline.as_ref()),
        opts.tolerance,
        shard,
        opts.quiet,
    )
}

/// `ascent merge`: join shards' summaries into one, linking to the shards' problem folders.
pub fn merge(opts: MergeOptions) -> ExitCode {
    let baseline = match &opts.baseline {
        Some(b) => match read_summary(b) {
            Ok((_, s)) => Some(s),
            Err(e) => return bad_input(e),
        },
        None => None,
    };
    let mut rows: Vec<Row> = Vec::new();
    let mut tolerance = opts.tolerance;
    for d in &opts.dirs {
        let (dir, s) = match read_summary(d) {
            Ok(x) => x,
            Err(e) => return bad_input(e),
        };
        if opts.baseline.is_none() && s.baseline.is_some() {
            tolerance = s.tolerance;
        }
        let prefix = relative(&opts.out, &dir);
        for mut r in s.problems {
            r.path = if prefix == "." {
                r.path
            } else {
                format!("{prefix}/{}", r.path)
            };
            rows.push(r);
        }
    }
    rows.sort_by(|a, b| (&a.file, &a.folder).cmp(&(&b.file, &b.folder)));
    let before = rows.len();
    rows.dedup_by(|a, b| a.folder == b.folder && a.file == b.file);
    if rows.len() < before {
        eprintln!(
            "warning: {} problems appear in more than one summary; kept the first",
            before - rows.len()
        );
    }
    if let Err(e) = std::fs::create_dir_all(&opts.out) {
        return bad_input(format!("{}: {e}", opts.out.display()));
    }
    finish(
        &opts.out,
        rows,
        opts.baseline.as_deref().zip(baseline.as_ref()),
        tolerance,
        None,
        opts.quiet,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a64_reference_values() {
        // Published FNV-1a 64 test vectors (the FNV reference page / draft-eastlake-fnv):
        // "" -> cbf29ce484222325, "a" -> af63dc4c8601ec8c, "foobar" -> 85944171f73967e8.
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x85944171f73967e8);
    }

    #[test]
    fn shared_names_get_unique_folders() {
        let names: Vec<String> = ["a", "b", "a", "a"].iter().map(|s| s.to_string()).collect();
        let stems: Vec<String> = ["x", "y", "z", "z"].iter().map(|s| s.to_string()).collect();
        assert_eq!(
            unique_folders(&names, &stems),
            ["a-x", "b", "a-z-2", "a-z-3"]
        );
    }

    #[test]
    fn relative_paths() {
        assert_eq!(relative(Path::new("/r/m"), Path::new("/r/s1")), "../s1");
        assert_eq!(relative(Path::new("/r"), Path::new("/r")), ".");
        assert_eq!(relative(Path::new("/r"), Path::new("/r/a/b")), "a/b");
    }

    #[test]
    fn shards() {
        assert_eq!(parse_shard("2/3"), Ok((2, 3)));
        assert!(parse_shard("0/3").is_err());
        assert!(parse_shard("4/3").is_err());
        assert!(parse_shard("x").is_err());
    }
}
