//! Optimization: what to optimize ([`formulation`]), the problem interface ([`nlp`]),
//! finite-difference derivatives ([`fd`]), the threads they run on ([`pool`]), an SQP solver
//! run by argmin ([`sqp`]) and the trajectory shooting layer ([`shooting`]). Nothing here reads
//! files: `run` hands in a built mission and formulation.
pub mod fd;
pub mod formulation;
pub mod nlp;
pub mod pool;
pub mod shooting;
pub mod sqp;

use crate::mission::{Flight, Mission};
use formulation::Formulation;
use nlp::Nlp;
pub use shooting::OutputFlight;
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
    pub wall_time_s: f64,
    /// Of the wall time: building the shooting problem (the start flown once) and flying the
    /// optimum for output (the SQP's share is `result.timing`).
    pub setup_s: f64,
    pub final_flight_s: f64,
    /// Where the optimum's flight for output came from: flown after the SQP, ahead (where a
    /// thread waited beside its derivatives) or with its nominal. For the last two,
    /// `final_flight_s` is only the time taken to pick it up.
    pub final_flight: OutputFlight,
}

#[derive(Debug, thiserror::Error)]
pub enum OptimizeError {
    #[error(transparent)]
    Shooting(#[from] ShootingError),
    #[error("optimizer: {0}")]
    Sqp(#[from] sqp::SqpError),
}

/// SQP settings from the formulation's settings.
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
    let n = s.variables().len();
    settings.fd = match cfg.finite_difference {
        fd::FdKind::Forward => fd::FdSettings::forward(),
        fd::FdKind::Central => fd::FdSettings::central(),
    };
    let step = cfg.fd_step.unwrap_or(match cfg.finite_difference {
        fd::FdKind::Forward => 1e-6,
        fd::FdKind::Central => 1e-4,
    });
    settings.fd.abs_steps = Some(vec![step; n]);
    settings
}

/// How to run an optimization besides its formulation.
#[derive(Default)]
pub struct Options<'a> {
    /// Start from this design (physical units, one value per variable) instead of the file's.
    pub start: Option<Vec<f64>>,
    pub progress: Option<ProgressFn>,
    /// Save the solver after every iteration here, resuming from a checkpoint already there.
    pub checkpoint_dir: Option<&'a std::path::Path>,
    /// Identifies the problem a checkpoint belongs to (e.g. a hash of its file): a checkpoint
    /// saved under another key is refused.
    pub checkpoint_key: u64,
}

/// `formulation` starting from design `start` (physical units, one value per variable, clamped
/// to the bounds as any start) instead of the file's, when given.
pub fn started_from(formulation: &Formulation, start: Option<&[f64]>) -> Formulation {
    let mut f = formulation.clone();
    for (v, &xi) in f.design.variables.iter_mut().zip(start.unwrap_or_default()) {
        v.initial = Some(xi);
    }
    f
}

/// Optimize `formulation` over `mission` (the problem as built, with the file's output sampling).
pub fn optimize(
    mission: &Mission,
    formulation: &Formulation,
    options: Options,
) -> Result<Optimum, OptimizeError> {
    let start = std::time::Instant::now();
    let f = started_from(formulation, options.start.as_deref());
    // Spare threads fly the start's first neighbours beside it.
    let spare = rayon::current_num_threads().saturating_sub(1);
    let neighbours = (spare > 0).then_some(|s: &Shooting| {
        let (lower, upper) = Nlp::bounds(s);
        fd::neighbours_ahead(
            s,
            &s.initial_scaled(),
            &lower,
            &upper,
            &sqp_settings(s).fd,
            spare,
        )
    });
    let (shooting, ahead) = Shooting::new_beside(mission, &f, neighbours)?;
    let setup_s = start.elapsed().as_secs_f64();
    let mut settings = sqp_settings(&shooting);
    settings.checkpoint = options.checkpoint_dir.map(|d| sqp::CheckpointSettings {
        directory: d.to_path_buf(),
        name: "sqp".to_string(),
        every: 1,
        key: options.checkpoint_key,
    });
    let y0 = shooting.initial_scaled();
    let ahead = ahead.unwrap_or_default();
    let result = sqp::solve_from(&shooting, &y0, &settings, options.progress, ahead)?;
    let design = shooting.unscale(&result.x);
    // The final design with the file's own output sampling: flown now, unless flown ahead or
    // recorded with its nominal.
    let flying = std::time::Instant::now();
    let (mission, flight, final_flight) = shooting.fly_output(&design)?;
    let final_flight_s = flying.elapsed().as_secs_f64();
    Ok(Optimum {
        shooting,
        result,
        design,
        mission,
        flight,
        wall_time_s: start.elapsed().as_secs_f64(),
        setup_s,
        final_flight_s,
        final_flight,
    })
}

impl Optimum {
    /// The objective at the optimum in its own unit (kg, s, ...), not scaled or negated.
    pub fn objective_value(&self) -> f64 {
        let surface = self.mission.env.earth.reference_radius();
        match (self.shooting.objective.target, self.flight.last()) {
            (formulation::ObjectiveTarget::Design(i), _) => self.design[i],
            (formulation::ObjectiveTarget::PropellantUsed, _) => self.flight.propellant_used_kg,
            (formulation::ObjectiveTarget::Final(q), Some(last)) => q.value(&last.point, surface),
            (formulation::ObjectiveTarget::Final(_), None) => f64::NAN,
        }
    }

    /// What the objective names, with its unit in the name (`final.mass_kg`).
    pub fn objective_name(&self) -> String {
        match self.shooting.objective.target {
            formulation::ObjectiveTarget::Design(i) => self.shooting.variables()[i].name.clone(),
            formulation::ObjectiveTarget::PropellantUsed => "propellant_used_kg".into(),
            formulation::ObjectiveTarget::Final(q) => format!("final.{}", q.name()),
        }
    }

    /// The payload: the designed payload mass, else the vehicle's (none without one).
    pub fn payload_kg(&self) -> Option<f64> {
        let designed = self
            .shooting
            .variables()
            .iter()
            .position(|v| v.target == crate::design::Target::PayloadMass);
        match designed {
            Some(i) => Some(self.design[i]),
            None => Some(self.mission.vehicle.payload_mass_kg).filter(|&m| m > 0.0),
        }
    }
}

/// Short machine name of an SQP status.
pub fn status_name(s: &SqpStatus) -> &'static str {
    s.name()
}

/// `history.csv`: one row per iteration.
pub fn history_csv(history: &[IterRecord]) -> Vec<u8> {
    sqp::history_csv(history)
}
