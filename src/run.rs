//! One run of a problem, simulate or optimize, with its result files written to a folder.
//! The CLI and the batch runner both go through here.

use crate::mission::{self, Status};
use crate::optimizer::formulation::PathConstraint;
use crate::optimizer::{self, sqp, OptimizeError, Optimum, Options, OutputFlight};
use crate::output::{self, OutputError, Summary};
use crate::plots;
use crate::problem::Problem;
use std::path::Path;

/// What a run did, for the caller's exit code and for batch tables.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub summary: Summary,
    /// The flight completed (simulate) or the optimizer converged (optimize).
    pub success: bool,
}

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error(transparent)]
    Optimize(#[from] OptimizeError),
    #[error("{0}: the problem has no [optimize] section")]
    NothingToOptimize(String),
    /// The starting design does not fly; its flight is written.
    #[error("{0}")]
    StartFailed(String),
}

impl RunError {
    /// Bad input (exit code 2) rather than a failed run.
    pub fn is_bad_input(&self) -> bool {
        matches!(self, RunError::NothingToOptimize(_))
    }
}

/// Fly the problem and write `summary.json` and `trajectory.csv` into `dir`.
pub fn simulate(problem: &Problem, dir: &Path) -> Result<Outcome, RunError> {
    let m = &problem.mission;
    let flight = mission::fly(m);
    let mut summary = Summary::new(m, &flight);
    summary.path_limits = output::limit_peaks(m, &flight, limits(problem));
    let (csv, svgs) = flight_files(m, &flight, limits(problem));
    output::write_flight(dir, csv, &summary)?;
    crate::report::write(dir, &summary, &problem.config.description, &svgs)?;
    Ok(Outcome {
        summary,
        success: flight.status == Status::Completed,
    })
}

/// Whether an optimization keeps a checkpoint in `<dir>/checkpoint/` while it runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Checkpoint {
    Off,
    /// Checkpoint, discarding any left by an earlier run.
    Fresh,
    /// Checkpoint, continuing from one left by an interrupted run.
    Resume,
}

/// Optimize the problem (from design `start` when given, else the file's) and write
/// `summary.json` (with `optimization`), `trajectory.csv`, `history.csv` and `optimum.toml` into
/// `dir`. A checkpoint is removed once the results are written.
pub fn optimize(
    problem: &Problem,
    dir: &Path,
    start: Option<Vec<f64>>,
    progress: Option<sqp::ProgressFn>,
    checkpoint: Checkpoint,
) -> Result<(Outcome, Optimum), RunError> {
    let formulation = problem
        .formulation
        .as_ref()
        .ok_or_else(|| RunError::NothingToOptimize(problem.file.clone()))?;
    let checkpoint_dir = dir.join("checkpoint");
    let io = |source| OutputError::Io {
        path: checkpoint_dir.display().to_string(),
        source,
    };
    // A link there, or in it, would take the solver's files out of `dir`.
    if checkpoint != Checkpoint::Off {
        output::unlink_within(&checkpoint_dir)?;
    }
    if checkpoint == Checkpoint::Fresh && checkpoint_dir.exists() {
        std::fs::remove_dir_all(&checkpoint_dir).map_err(io)?;
    }
    let opt = match optimizer::optimize(
        &problem.mission,
        formulation,
        Options {
            start: start.clone(),
            progress,
            checkpoint_dir: (checkpoint != Checkpoint::Off).then_some(checkpoint_dir.as_path()),
            checkpoint_key: checkpoint_key(problem, start.as_deref()),
        },
    ) {
        Ok(opt) => opt,
        Err(e @ OptimizeError::Shooting(_)) => return Err(start_failed(problem, dir, start, e)),
        Err(e) => return Err(e.into()),
    };
    let mut summary = optimization_summary(&opt);
    summary.path_limits = output::limit_peaks(&opt.mission, &opt.flight, limits(problem));
    let physical = |v: f64| opt.shooting.physical_objective(v);
    let ((csv, mut svgs), history_svgs) = rayon::join(
        || flight_files(&opt.mission, &opt.flight, limits(problem)),
        || plots::history_svgs_in(&opt.result.history, &opt.objective_name(), &physical),
    );
    output::write_flight(dir, csv, &summary)?;
    output::write_atomic(
        &dir.join("history.csv"),
        &optimizer::history_csv(&opt.result.history),
    )?;
    svgs.extend(history_svgs);
    crate::report::write(dir, &summary, &problem.config.description, &svgs)?;
    let text = crate::problem::optimum_toml(problem, &opt.shooting.start, &opt.design).map_err(
        |message| OutputError::Encode {
            path: dir.join("optimum.toml").display().to_string(),
            message,
        },
    )?;
    output::write_atomic(&dir.join("optimum.toml"), text.as_bytes())?;
    if checkpoint != Checkpoint::Off && checkpoint_dir.exists() {
        std::fs::remove_dir_all(&checkpoint_dir).map_err(io)?;
    }
    let success = matches!(opt.result.status, sqp::SqpStatus::Converged);
    Ok((Outcome { summary, success }, opt))
}

/// A checkpoint belongs to one problem (its text and tables) started from one design.
fn checkpoint_key(problem: &Problem, start: Option<&[f64]>) -> u64 {
    let mut bytes = problem.inputs();
    for x in start.unwrap_or_default() {
        bytes.extend_from_slice(&x.to_bits().to_le_bytes());
    }
    output::fnv1a64(&bytes)
}

/// The starting design does not fly: write what it flew (summary with the failure, trajectory,
/// plots) and say why.
fn start_failed(
    problem: &Problem,
    dir: &Path,
    start: Option<Vec<f64>>,
    e: OptimizeError,
) -> RunError {
    let message = e.to_string();
    let Some(f) = &problem.formulation else {
        return e.into();
    };
    let f = optimizer::started_from(f, start.as_deref());
    let flown = f
        .design
        .start(&problem.mission)
        .and_then(|s| s.mission(&s.initial()));
    let m = match flown {
        Ok(m) => m,
        Err(_) => problem.mission.clone(),
    };
    let flight = mission::fly(&m);
    let mut summary = Summary::new(&m, &flight);
    summary.path_limits = output::limit_peaks(&m, &flight, limits(problem));
    summary.optimization = Some(serde_json::json!({
        "status": "evaluation_failed",
        "message": message,
        "iterations": 0,
    }));
    let (csv, svgs) = flight_files(&m, &flight, limits(problem));
    let written = output::write_flight(dir, csv, &summary)
        .and_then(|_| crate::report::write(dir, &summary, &problem.config.description, &svgs));
    match written {
        Ok(()) => RunError::StartFailed(message),
        Err(w) => w.into(),
    }
}

/// Plots: (file stem, SVG text).
type Svgs = Vec<(String, String)>;

/// A flight's `trajectory.csv` text and its plots, made side by side.
fn flight_files(
    m: &mission::Mission,
    flight: &mission::Flight,
    limits: &[PathConstraint],
) -> (Result<Vec<u8>, String>, Svgs) {
    rayon::join(
        || output::trajectory_csv(m, flight),
        || plots::flight_svgs(m, flight, limits),
    )
}

/// The path limits of the problem's `[optimize]` section, drawn on the plots.
fn limits(problem: &Problem) -> &[PathConstraint] {
    problem.formulation.as_ref().map_or(&[], |f| &f.path)
}

/// The simulate summary of the optimum plus the `optimization` block.
pub fn optimization_summary(opt: &Optimum) -> Summary {
    let m = &opt.mission;
    let r = &opt.result;
    let mut summary = Summary::new(m, &opt.flight);
    let design: serde_json::Map<String, serde_json::Value> = opt
        .shooting
        .variables()
        .iter()
        .zip(&opt.design)
        .map(|(v, x)| (v.name.clone(), serde_json::json!(x)))
        .collect();
    let phase_names: Vec<String> = m.phases.iter().map(|p| p.name.clone()).collect();
    let (eq_names, ineq_names) = opt.shooting.constraint_names(&phase_names);
    let constraints: Vec<serde_json::Value> = eq_names
        .iter()
        .zip(&r.eq)
        .map(|(n, v)| serde_json::json!({"name": n, "kind": "equality", "scaled_value": v, "active": true}))
        .chain(ineq_names.iter().zip(&r.ineq).map(|(n, v)| {
            serde_json::json!({"name": n, "kind": "inequality", "scaled_value": v, "active": *v > -1e-4})
        }))
        .collect();
    summary.optimization = Some(serde_json::json!({
        "status": optimizer::status_name(&r.status),
        "message": r.message,
        "iterations": r.iterations,
        "objective": r.objective,
        "objective_name": opt.objective_name(),
        "objective_value": opt.objective_value(),
        "payload_kg": opt.payload_kg(),
        "kkt_optimality": r.kkt_optimality,
        "complementarity": r.complementarity,
        "max_constraint_violation": r.max_violation,
        "function_evaluations": r.evaluations,
        "wall_time_s": opt.wall_time_s,
        "timing": timing_json(opt),
        "design": design,
        "constraints": constraints,
    }));
    summary
}

/// Where an optimization's wall time went; `other_s` is the rest (the SQP's own arithmetic, its
/// records and checkpoints).
fn timing_json(opt: &optimizer::Optimum) -> serde_json::Value {
    let t = &opt.result.timing;
    let parts = [
        opt.setup_s,
        t.evaluations_s,
        t.derivatives_s,
        t.qp_s,
        opt.final_flight_s,
    ];
    serde_json::json!({
        "setup_s": opt.setup_s,
        "evaluations_s": t.evaluations_s,
        "derivatives_s": t.derivatives_s,
        "qp_s": t.qp_s,
        "final_flight_s": opt.final_flight_s,
        "final_flight_ahead": opt.final_flight == OutputFlight::Ahead,
        "final_flight_from_nominal": opt.final_flight == OutputFlight::Nominal,
        "other_s": (opt.wall_time_s - parts.iter().sum::<f64>()).max(0.0),
    })
}
