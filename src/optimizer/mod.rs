//! Optimization: the problem interface ([`nlp`]), finite-difference derivatives ([`fd`]),
//! an SQP solver run by argmin ([`sqp`]) and the trajectory shooting layer ([`shooting`]).
pub mod fd;
pub mod nlp;
pub mod shooting;
pub mod sqp;

use crate::mission::{self, Flight, Mission};
use crate::problem::{FiniteDifference, Problem};
use shooting::{Shooting, ShootingError};
use sqp::{IterRecord, ProgressFn, SqpResult, SqpSettings, SqpStatus};

/// An optimization's result: the SQP outcome and the optimum flown for output.
#[derive(Debug)]
pub struct Optimum {
    pub shooting: Shooting,
    pub result: SqpResult,
    /// Physical design variables at the final iterate.
    pub design: Vec<f64>,
    pub mission: Mission,
    pub flight: Flight,
    /// The problem file's value tree with the optimum design written in.
    pub problem_value: toml::Value,
    pub wall_time_s: f64,
}

#[derive(Debug, thiserror::Error)]
pub enum OptimizeError {
    #[error(transparent)]
    Shooting(#[from] ShootingError),
    #[error("optimizer: {0}")]
    Sqp(#[from] sqp::SqpError),
}

/// SQP settings from the problem's `[optimize.settings]`.
pub fn sqp_settings(s: &Shooting) -> SqpSettings {
    let cfg = &s.settings;
    let mut settings = SqpSettings::default();
    if let Some(n) = cfg.max_iterations {
        settings.max_iters = n;
    }
    if let Some(t) = cfg.optimality_tolerance {
        settings.opt_tol = t;
    }
    if let Some(t) = cfg.feasibility_tolerance {
        settings.feas_tol = t;
    }
    let n = s.variables.len();
    settings.fd = match cfg.finite_difference {
        FiniteDifference::Forward => fd::FdSettings::forward(),
        FiniteDifference::Central => fd::FdSettings::central(),
    };
    let step = cfg.fd_step.unwrap_or(match cfg.finite_difference {
        FiniteDifference::Forward => 1e-6,
        FiniteDifference::Central => 1e-4,
    });
    settings.fd.abs_steps = Some(vec![step; n]);
    settings
}

/// Optimize a problem with an `[optimize]` section.
pub fn optimize(problem: &Problem, progress: Option<ProgressFn>) -> Result<Optimum, OptimizeError> {
    optimize_checkpointed(problem, progress, None)
}

/// As [`optimize`], saving the solver after every iteration in `checkpoint_dir` and resuming
/// from a checkpoint already there.
pub fn optimize_checkpointed(
    problem: &Problem,
    progress: Option<ProgressFn>,
    checkpoint_dir: Option<&std::path::Path>,
) -> Result<Optimum, OptimizeError> {
    let start = std::time::Instant::now();
    let shooting = Shooting::new(problem)?;
    let mut settings = sqp_settings(&shooting);
    settings.checkpoint = checkpoint_dir.map(|d| sqp::CheckpointSettings {
        directory: d.to_path_buf(),
        name: "sqp".to_string(),
        every: 1,
        key: 0,
    });
    let y0 = shooting.scale(&shooting.initial());
    let result = sqp::solve(&shooting, &y0, &settings, progress)?;
    let design = shooting.unscale(&result.x);
    // Fly the final design with the file's own output sampling.
    let mission = shooting.mission(&design, problem.mission.output_interval_s.is_none())?;
    let flight = mission::fly(&mission);
    let problem_value = shooting.problem_value(&design);
    Ok(Optimum {
        shooting,
        result,
        design,
        mission,
        flight,
        problem_value,
        wall_time_s: start.elapsed().as_secs_f64(),
    })
}

/// Short machine name of an SQP status.
pub fn status_name(s: &SqpStatus) -> &'static str {
    s.name()
}

/// `history.csv`: one row per iteration.
pub fn history_csv(history: &[IterRecord]) -> Vec<u8> {
    sqp::history_csv(history)
}
