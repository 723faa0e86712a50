//! The shooting layer: a design vector in, a flown trajectory's objective and constraints out,
//! scaled to order one for the SQP. The design is applied as typed edits to a copy of the
//! mission ([`crate::design`]); nothing here reads files.

use super::formulation::{
    Bound, EventConstraint, Formulation, Objective, ObjectiveTarget, PathConstraint, PathKind,
    Settings, TerminalConstraint, DEFAULT_PATH_SAMPLE_S,
};
use super::nlp::{same_point, EvalError, Evaluation, Nlp};
use crate::design::{Law, Settled, Start, Target};
use crate::interp::Interp;
use crate::mission::{self, Flight, Keep, Mission, PathGrid, Status};
use crate::steering::TableVariable;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// A design flown as a nominal, and its recorded flight.
#[derive(Debug)]
struct Nominal {
    design: Vec<f64>,
    recorded: mission::Recorded,
}

#[derive(Debug)]
pub struct Shooting {
    /// The starting design on the problem's mission.
    pub start: Start,
    /// The last designs flown as nominals, newest last.
    nominals: Mutex<Vec<Arc<Nominal>>>,
    /// Some integration controls its error, so every flight replays the reference's steps.
    adaptive: bool,
    /// The discretization every flight of an adaptive mission replays: the nominal whose
    /// error control chose the steps (see [`Shooting::refresh`]).
    reference: Mutex<Option<Arc<Nominal>>>,
    /// Where the path limits are sampled, if not at every step.
    path_grid: Option<PathGrid>,
    /// The earth's reference radius, for altitudes (m).
    surface_m: f64,
    /// For each variable that is a value of a time-indexed steering table (on an adaptive
    /// mission, whose integrations end at the table's knots): the phase setting the law, and
    /// the time after its start before which the variable changes nothing.
    knot_start: Vec<Option<(usize, f64)>>,
    pub objective: Objective,
    pub terminal: Vec<TerminalConstraint>,
    pub event: Vec<EventConstraint>,
    pub path: Vec<PathConstraint>,
    pub phases: usize,
    objective_scale: f64,
    pub settings: Settings,
    /// The last design flown for output ahead of the run's end ([`Nlp::prepare_last_point`]).
    output_ahead: Mutex<Option<Output>>,
    /// The file's output interval (s), if it samples at one.
    output_interval_s: Option<f64>,
    /// Nominals flown so far that could sample beside every step ([`SAMPLED_NOMINALS`]).
    nominals_flown: AtomicUsize,
}

/// Where the optimum's flight for output came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputFlight {
    /// Flown after the SQP.
    After,
    /// Flown ahead, beside the derivatives at the optimum ([`Nlp::prepare_last_point`]).
    Ahead,
    /// Recorded with the optimum's nominal flight, which records every step
    /// ([`mission::fly_recording_sampled`]).
    Nominal,
}

/// A design flown with the file's own output sampling.
#[derive(Debug)]
struct Output {
    design: Vec<f64>,
    mission: Mission,
    flight: Flight,
}

/// The output flight's cost estimated as a whole flight's, beside [`Nlp::neighbour_cost`]'s
/// shares of one.
const OUTPUT_FLIGHT_COST: f64 = 1.0;

/// Largest error estimate of a replayed step, relative to the tolerance, before the steps are
/// chosen afresh (error control accepts up to 1).
const STEP_ERROR_LIMIT: f64 = 10.0;

/// Nominals that also record the file's output sampling, from the first: a run that ends
/// within them (a short one, where a flight counts) takes the flight for output from its last
/// nominal; a longer one pays this many samplings at most (a few hundredths to a quarter of a
/// flight each, the finer the output interval against the steps the more), not one a nominal.
const SAMPLED_NOMINALS: usize = 4;

/// Nominals kept: with spare threads a line search flies two trial points at once, and the
/// one accepted need not be the newest. Once a point is accepted only its own is kept
/// ([`Nlp::accepted`]), and the others' buffers go to the next flights.
const KEPT_NOMINALS: usize = 4;

/// What a shooting evaluation can report besides numbers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShootingError {
    #[error("the design cannot be applied: {0}")]
    Design(#[from] crate::design::DesignError),
    #[error("{0}")]
    Flight(String),
}

/// Sharpness of the path-limit aggregate, per unit of the constraint's scale: the aggregate lies
/// between the largest sample and that plus ln(samples near it) / rho.
const KS_RHO: f64 = 50.0;

/// Kreisselmeier-Steinhauser envelope of samples g with weights w,
/// max g + ln(sum w exp(rho (g - max g))) / rho (Kreisselmeier & Steinhauser 1979): smooth
/// where the largest sample changes, never below the largest of weight 1; -1 (inactive)
/// without samples.
fn ks_max(samples: impl Iterator<Item = (f64, f64)> + Clone, rho: f64) -> f64 {
    if samples.clone().any(|(g, _)| g.is_nan()) {
        return f64::NAN;
    }
    let top = samples
        .clone()
        .map(|(g, _)| g)
        .fold(f64::NEG_INFINITY, f64::max);
    if !top.is_finite() {
        return if samples.clone().next().is_none() {
            -1.0
        } else {
            top
        };
    }
    let sum: f64 = samples.map(|(g, w)| w * (rho * (g - top)).exp()).sum();
    top + sum.ln() / rho
}

/// The weight in window `j` of `n` of a sample at share `s` of its phase (0 at the phase's first
/// sample, 1 at its last): 1 inside the window's share, falling linearly to 0 over a quarter of
/// a window beyond each edge. Every sample has weight 1 in some window, and a sample moving
/// between windows (the phase lengthening) changes their envelopes continuously.
fn window_weight(s: f64, j: usize, n: usize) -> f64 {
    let width = 1.0 / n as f64;
    let outside = (j as f64 * width - s).max(s - (j + 1) as f64 * width);
    (1.0 - outside.max(0.0) / (0.25 * width)).max(0.0)
}

/// The envelopes of a phase's samples (value, weight) at `times` over `n` windows, in order.
fn windowed_ks(samples: &[(f64, f64)], times: &[f64], n: usize) -> Vec<f64> {
    let (first, last) = match (times.first(), times.last()) {
        (Some(&a), Some(&b)) => (a, b),
        _ => return vec![ks_max(std::iter::empty(), KS_RHO); n],
    };
    let span = last - first;
    let shares: Vec<f64> = times
        .iter()
        .map(|&t| if span > 0.0 { (t - first) / span } else { 0.0 })
        .collect();
    let width = 1.0 / n as f64;
    (0..n)
        .map(|j| {
            // Only the samples near window j can weigh in it (the shares rise with time): the
            // others' weights are 0, left out by the filter as they would be.
            let near = shares.partition_point(|&s| s < (j as f64 - 0.5) * width)
                ..shares.partition_point(|&s| s <= (j as f64 + 1.5) * width);
            let window = samples[near.clone()]
                .iter()
                .zip(&shares[near])
                .map(move |(&(g, w), &s)| (g, w * window_weight(s, j, n)))
                .filter(|&(_, w)| w > 0.0);
            ks_max(window, KS_RHO)
        })
        .collect()
}

/// Per variable: for a value of a time-indexed table whose knots are not designed, the law's
/// phase and the knot before which the value changes nothing (the one before it, two before for
/// a monotone cubic, whose slopes reach one knot further; a polynomial's every value reaches the
/// whole table).
fn knot_starts(start: &Start) -> Vec<Option<(usize, f64)>> {
    let knots_designed = |law: usize| {
        start.variables.iter().any(|v| {
            matches!(v.target, Target::LawParam { law: l, key, .. } if l == law && key == "time_s")
        })
    };
    start
        .variables
        .iter()
        .map(|v| {
            let Target::LawParam { law, key, index } = v.target else {
                return None;
            };
            let designed = &start.laws[law];
            let (knots, interp) = match (&designed.law, key) {
                (
                    Law::PitchTable {
                        variable: TableVariable::ElapsedTime,
                        knots,
                        interp,
                        ..
                    },
                    "pitch_deg",
                ) => (knots, *interp),
                (
                    Law::AlphaTable {
                        knots_s, interp, ..
                    },
                    "alpha_deg",
                ) => (knots_s, *interp),
                _ => return None,
            };
            let reach = match interp {
                Interp::Linear => 1,
                Interp::MonotoneCubic => 2,
                Interp::Polynomial => return None,
            };
            let before = index.checked_sub(reach).filter(|_| !knots_designed(law))?;
            Some((designed.phase, knots[before]))
        })
        .collect()
}

/// The path limits' sampling grid, if they are not sampled at every step: with
/// `path_sample_s`, or on adaptive steps (which move from one design to the next).
fn path_grid(mission: &Mission, f: &Formulation) -> Option<PathGrid> {
    let step_s = match f.settings.path_sample_s {
        _ if f.path.is_empty() => return None,
        Some(dt) => dt,
        None if mission.adaptive() => DEFAULT_PATH_SAMPLE_S,
        None => return None,
    };
    let mut phases = vec![false; mission.phases.len()];
    for c in &f.path {
        for k in path_phases(c, phases.len()) {
            phases[k] = true;
        }
    }
    Some(PathGrid { step_s, phases })
}

/// The phases a path limit applies in.
fn path_phases(c: &PathConstraint, phases: usize) -> Vec<usize> {
    c.phases.clone().unwrap_or_else(|| (0..phases).collect())
}

impl Shooting {
    /// Settle the starting design on `mission` and fly it once (for the default objective scale).
    pub fn new(mission: &Mission, f: &Formulation) -> Result<Shooting, ShootingError> {
        Ok(Self::new_beside(mission, f, None::<fn(&Shooting)>)?.0)
    }

    /// [`Shooting::new`], running `beside` alongside the start's flight when the objective's
    /// scale does not wait on that flight (given in the file, or a design value's), with what it
    /// returned; else after the start, without running it.
    pub fn new_beside<T: Send>(
        mission: &Mission,
        f: &Formulation,
        beside: Option<impl FnOnce(&Shooting) -> T + Send>,
    ) -> Result<(Shooting, Option<T>), ShootingError> {
        let start = f.design.start(mission)?;
        let mut shooting = Shooting {
            start,
            nominals: Mutex::new(Vec::new()),
            adaptive: mission.adaptive(),
            reference: Mutex::new(None),
            path_grid: path_grid(mission, f),
            surface_m: mission.env.earth.reference_radius(),
            knot_start: Vec::new(),
            objective: f.objective,
            terminal: f.terminal.clone(),
            event: f.event.clone(),
            path: f.path.clone(),
            phases: mission.phases.len(),
            objective_scale: 1.0,
            settings: f.settings,
            output_ahead: Mutex::new(None),
            output_interval_s: mission.output_interval_s,
            nominals_flown: AtomicUsize::new(0),
        };
        if shooting.adaptive {
            shooting.knot_start = knot_starts(&shooting.start);
        }
        // The start as the SQP evaluates it, scaled and back (not always x0 to the bit), so that
        // its first evaluation is the flight kept here.
        let x0 = shooting.unscale(&shooting.initial_scaled());
        let does_not_fly =
            |e| ShootingError::Flight(format!("the starting design does not fly: {e}"));
        if shooting.adaptive {
            shooting.discretize(&x0).map_err(does_not_fly)?;
        }
        let known = match f.objective.target {
            _ if f.objective.scale.is_some() => f.objective.scale,
            ObjectiveTarget::Design(i) => Some(x0[i].abs().max(1e-9)),
            _ => None,
        };
        if let (Some(scale), Some(beside)) = (known, beside) {
            shooting.objective_scale = scale;
            let (flown, t) = rayon::join(|| shooting.evaluate_physical(&x0), || beside(&shooting));
            flown.map_err(does_not_fly)?;
            return Ok((shooting, Some(t)));
        }
        let (f0, _, _) = shooting.evaluate_physical(&x0).map_err(does_not_fly)?;
        shooting.objective_scale = known.unwrap_or(f0.abs().max(1e-9));
        Ok((shooting, None))
    }

    pub fn initial(&self) -> Vec<f64> {
        self.start.initial()
    }

    /// The starting design as the SQP starts from it: scaled.
    pub fn initial_scaled(&self) -> Vec<f64> {
        self.scale(&self.initial())
    }

    /// The design variables, settled on the mission.
    pub fn variables(&self) -> &[Settled] {
        &self.start.variables
    }

    /// The objective in its own unit from the value the SQP sees (scaled, negated to maximize).
    pub fn physical_objective(&self, scaled: f64) -> f64 {
        let sign = if self.objective.maximize { -1.0 } else { 1.0 };
        sign * scaled * self.objective_scale
    }

    /// Design `x` flown with the file's own output sampling, and where that flight came from.
    pub fn fly_output(&self, x: &[f64]) -> Result<(Mission, Flight, OutputFlight), ShootingError> {
        if let Some(flight) = self.sampled_output(x) {
            return Ok((self.mission(x, false)?, flight, OutputFlight::Nominal));
        }
        let mut ahead = self.output_ahead.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(o) = ahead.take_if(|o| same_point(&o.design, x)) {
            return Ok((o.mission, o.flight, OutputFlight::Ahead));
        }
        drop(ahead);
        let (mission, flight) = self.flown_for_output(x)?;
        Ok((mission, flight, OutputFlight::After))
    }

    /// The output sampling recorded beside the kept nominal of `x`, if any: taken from it when
    /// nothing else holds that nominal (the run has ended), else a copy.
    fn sampled_output(&self, x: &[f64]) -> Option<Flight> {
        let mut kept = self.nominals.lock().unwrap_or_else(|e| e.into_inner());
        let n = kept.iter_mut().rev().find(|n| same_point(&n.design, x))?;
        match Arc::get_mut(n) {
            Some(n) => n.recorded.output.take(),
            None => n.recorded.output.clone(),
        }
    }

    /// The output interval the nominals sample beside every step, if they can: on fixed steps,
    /// where they record every step (without a path grid) on the steps the file's own flight
    /// takes. (An adaptive mission's nominals replay another design's steps.)
    fn sampled_beside(&self) -> Option<f64> {
        self.output_interval_s
            .filter(|_| !self.adaptive && self.path_grid.is_none())
    }

    /// Design `x` flown from launch with the file's own output sampling.
    fn flown_for_output(&self, x: &[f64]) -> Result<(Mission, Flight), ShootingError> {
        let mission = self.mission(x, false)?;
        let flight = mission::fly_sized(&mission, self.output_rows(&mission));
        Ok((mission, flight))
    }

    /// Buffer rows for flying mission `m` for output: as a nominal's when the file samples every
    /// step, else one per output interval over the newest nominal's flight, with its events, up
    /// to twice its records (finer sampling grows the buffers as it goes).
    fn output_rows(&self, m: &Mission) -> usize {
        match m.output_interval_s {
            Some(dt) => self.sampled_rows(dt),
            None => self.rows(),
        }
    }

    /// Buffer rows for a flight sampled every `dt`, as [`Shooting::output_rows`].
    fn sampled_rows(&self, dt: f64) -> usize {
        let Some(n) = self.newest() else {
            return 0;
        };
        let flight = &n.recorded.flight;
        let span = match (flight.records.first(), flight.records.last()) {
            (Some(a), Some(b)) => b.point.t - a.point.t,
            _ => 0.0,
        };
        let samples = (span / dt).min(2.0 * flight.records.len() as f64);
        mission::expected_rows(samples as usize + flight.events.len())
    }

    /// The mission flown by design `x`; `for_limits` records what the path limits sample (each
    /// integrator step, or the path grid) instead of the file's output sampling.
    pub fn mission(&self, x: &[f64], for_limits: bool) -> Result<Mission, ShootingError> {
        let mut m = self.start.mission(x)?;
        if for_limits {
            m.output_interval_s = None;
            m.path_grid = self.path_grid.clone();
            m.split_at_kinks = self.adaptive;
        }
        Ok(m)
    }

    /// Design `x` flown from launch as a nominal, kept (with its resume points and step grids)
    /// for the perturbations of `x` that follow; the kept one if it is `x`.
    fn nominal(&self, x: &[f64]) -> Result<Arc<Nominal>, ShootingError> {
        if let Some(n) = self.kept(x) {
            return Ok(n);
        }
        let rows = self.rows();
        let m = self.mission(x, true)?;
        // Nominals flown at once count in the order they come, which changes where the output
        // flight comes from, never what it is.
        let sampled = self
            .sampled_beside()
            .filter(|_| self.nominals_flown.fetch_add(1, Ordering::Relaxed) < SAMPLED_NOMINALS);
        let recorded = match (self.reference(), sampled) {
            (Some(r), _) => mission::fly_replaying(&m, &r.recorded, rows),
            (None, Some(dt)) => mission::fly_recording_sampled(&m, rows, dt, self.sampled_rows(dt)),
            (None, None) => mission::fly_recording(&m, rows),
        };
        let n = Arc::new(Nominal {
            design: x.to_vec(),
            recorded,
        });
        // The list only ever holds finished flights, so a panic elsewhere leaves it usable.
        let mut kept = self.nominals.lock().unwrap_or_else(|e| e.into_inner());
        if kept.len() == KEPT_NOMINALS {
            release(kept.remove(0));
        }
        kept.push(n.clone());
        Ok(n)
    }

    /// Makes the steps error control chooses for design `x` those every flight replays (an
    /// adaptive mission's); the nominals flown on others are dropped. Nothing changes if they
    /// are `x`'s already.
    fn discretize(&self, x: &[f64]) -> Result<(), ShootingError> {
        let mut reference = self.reference.lock().unwrap_or_else(|e| e.into_inner());
        if reference.as_ref().is_some_and(|r| same_point(&r.design, x)) {
            return Ok(());
        }
        let m = self.mission(x, true)?;
        let n = Arc::new(Nominal {
            design: x.to_vec(),
            recorded: mission::fly_recording(&m, self.rows()),
        });
        check(&n.recorded.flight)?;
        if let Some(before) = reference.replace(n) {
            release(before);
        }
        let dropped = std::mem::take(&mut *self.nominals.lock().unwrap_or_else(|e| e.into_inner()));
        dropped.into_iter().for_each(release);
        Ok(())
    }

    /// Whether the steps replayed at design `x` (chosen at another) have outgrown the
    /// tolerance: a step's error estimate above [`STEP_ERROR_LIMIT`] times it. If so, the
    /// steps are chosen afresh at `x` ([`Shooting::discretize`]).
    pub fn refresh(&self, x: &[f64]) -> bool {
        if !self.adaptive {
            return false;
        }
        let Ok(n) = self.nominal(x) else {
            return false;
        };
        n.recorded.flight.step_error > STEP_ERROR_LIMIT && self.discretize(x).is_ok()
    }

    /// The kept nominal of design `x`, if any.
    fn kept(&self, x: &[f64]) -> Option<Arc<Nominal>> {
        let kept = self.nominals.lock().unwrap_or_else(|e| e.into_inner());
        kept.iter()
            .rev()
            .find(|n| same_point(&n.design, x))
            .cloned()
    }

    /// The reference an adaptive mission's flights replay, once chosen.
    fn reference(&self) -> Option<Arc<Nominal>> {
        let reference = self.reference.lock().unwrap_or_else(|e| e.into_inner());
        reference.clone()
    }

    /// Buffer rows for a flight: the newest nominal's records and a margin.
    fn rows(&self) -> usize {
        mission::expected_rows(self.newest().map_or(0, |n| n.recorded.flight.records.len()))
    }

    /// The nominal flown last.
    fn newest(&self) -> Option<Arc<Nominal>> {
        let kept = self.nominals.lock().unwrap_or_else(|e| e.into_inner());
        kept.last().cloned()
    }

    /// Where on nominal `n`'s flight variables `changed` first change anything, if they are all
    /// table values of one law ([`knot_starts`]): the law's phase and the time.
    fn first_change(&self, n: &Nominal, changed: &[usize]) -> Option<(usize, f64)> {
        let mut first: Option<(usize, f64)> = None;
        for &i in changed {
            let (phase, after) = (*self.knot_start.get(i)?)?;
            if first.is_some_and(|(p, _)| p != phase) {
                return None;
            }
            // The law's time counts from its phase's start.
            let start = n
                .recorded
                .flight
                .records
                .iter()
                .find(|r| r.phase == phase)?;
            let t = start.point.t + after;
            first = Some((phase, first.map_or(t, |(_, s)| s.min(t))));
        }
        first
    }

    /// Whether a perturbation of variable `i` flies from launch on fixed steps, needing
    /// nothing of its base's flight.
    fn alone(&self, i: usize) -> bool {
        !self.adaptive && self.start.variables[i].first_phase == 0
    }

    /// Fly design `x` from launch (on an adaptive mission, on the reference's steps).
    pub fn fly(&self, x: &[f64]) -> Result<(Mission, Flight), ShootingError> {
        let flight = completed(self.flown(x, None, Keep::All)?)?.flight().clone();
        Ok((self.mission(x, true)?, flight))
    }

    /// Fly design `x`, a perturbation of design `base`, on `base`'s discretization
    /// ([`mission::fly_near`]): resumed from `base`'s flight where the first changed variable
    /// takes effect, on its Dormand-Prince steps.
    pub fn fly_perturbed(
        &self,
        x: &[f64],
        base: &[f64],
    ) -> Result<(Mission, Flight), ShootingError> {
        let flight = completed(self.flown(x, Some(base), Keep::All)?)?
            .flight()
            .clone();
        Ok((self.mission(x, true)?, flight))
    }

    /// Design `x` flown as a nominal, or as a perturbation of design `base` if given.
    fn flown(&self, x: &[f64], base: Option<&[f64]>, keep: Keep) -> Result<Flown, ShootingError> {
        let Some(base) = base else {
            return Ok(Flown::Nominal(self.nominal(x)?));
        };
        let changed: Vec<usize> = (0..x.len())
            .filter(|&i| x[i].to_bits() != base[i].to_bits())
            .collect();
        if changed.is_empty() {
            return Ok(Flown::Nominal(self.nominal(base)?));
        }
        let mut m = self.mission(x, true)?;
        m.keep = keep;
        if self.kept(base).is_none() {
            // The base's nominal is not flown (yet: this is flown beside it). From launch (on
            // an adaptive mission, on the reference's grid) the perturbation is the flight
            // resumed from it, to the bit.
            if !self.adaptive {
                return Ok(Flown::Own(mission::fly_sized(&m, self.rows())));
            }
            if let Some(r) = self.reference() {
                return Ok(Flown::Own(mission::fly_near(&m, &r.recorded, 0)));
            }
        }
        if changed.iter().all(|&i| self.alone(i)) {
            return Ok(Flown::Own(mission::fly_sized(&m, self.rows())));
        }
        let n = self.nominal(base)?;
        if let Some((phase, t)) = self.first_change(&n, &changed) {
            return Ok(Flown::Own(mission::fly_near_from(
                &m,
                &n.recorded,
                phase,
                t,
            )));
        }
        let phase = changed
            .iter()
            .map(|&i| self.start.variables[i].first_phase)
            .min()
            .expect("a variable changed");
        Ok(Flown::Own(mission::fly_near(&m, &n.recorded, phase)))
    }

    /// Unscaled objective value, equality and inequality constraints (scaled to order one).
    pub fn evaluate_physical(&self, x: &[f64]) -> Result<(f64, Vec<f64>, Vec<f64>), ShootingError> {
        self.values(x, completed(self.flown(x, None, Keep::All)?)?.flight())
    }

    /// [`Shooting::evaluate_physical`] of `x`, a perturbation of `base`
    /// ([`Shooting::fly_perturbed`]).
    pub fn evaluate_physical_perturbed(
        &self,
        x: &[f64],
        base: &[f64],
    ) -> Result<(f64, Vec<f64>, Vec<f64>), ShootingError> {
        // Without path limits the values read only the first and the last record of a phase.
        let keep = if self.path.is_empty() {
            Keep::Ends
        } else {
            Keep::All
        };
        let flown = completed(self.flown(x, Some(base), keep)?)?;
        let values = self.values(x, flown.flight());
        flown.recycle();
        values
    }

    /// The objective and constraints of design `x` from its flight.
    fn values(
        &self,
        x: &[f64],
        flight: &Flight,
    ) -> Result<(f64, Vec<f64>, Vec<f64>), ShootingError> {
        let surface = self.surface_m;
        let last = flight
            .last()
            .ok_or_else(|| ShootingError::Flight("the flight has no points".into()))?;
        let objective = match self.objective.target {
            ObjectiveTarget::Final(q) => q.value(&last.point, surface),
            ObjectiveTarget::PropellantUsed => flight.propellant_used_kg,
            ObjectiveTarget::Design(i) => x[i],
        };
        let (mut eq, mut ineq) = (Vec::new(), Vec::new());
        let mut bounded = |v: f64, bound: Bound, scale: f64| match bound {
            Bound::Equals(t) => eq.push((v - t) / scale),
            Bound::Min(t) => ineq.push((t - v) / scale),
            Bound::Max(t) => ineq.push((v - t) / scale),
        };
        for c in &self.terminal {
            bounded(c.quantity.value(&last.point, surface), c.bound, c.scale);
        }
        for c in &self.event {
            // The point recorded as the phase starts (its actions applied).
            let at = flight
                .records
                .iter()
                .find(|r| r.phase == c.phase)
                .ok_or_else(|| {
                    ShootingError::Flight(format!("the flight never reached phase {}", c.phase))
                })?;
            bounded(c.quantity.value(&at.point, surface), c.bound, c.scale);
        }
        let mut weights = vec![1.0; flight.records.len()];
        for &(i, w) in &flight.tapered {
            weights[i] = w;
        }
        for c in &self.path {
            let mut samples: Vec<Vec<(f64, f64)>> = vec![Vec::new(); self.phases];
            let mut times: Vec<Vec<f64>> = vec![Vec::new(); self.phases];
            for (r, &w) in flight.records.iter().zip(&weights) {
                let v = c.quantity.value(&r.point, surface);
                samples[r.phase].push((c.scaled(v, r.point.f.q_pa), w));
                if c.windows > 1 {
                    times[r.phase].push(r.point.t);
                }
            }
            for k in path_phases(c, self.phases) {
                if c.windows == 1 {
                    ineq.push(ks_max(samples[k].iter().copied(), KS_RHO));
                } else {
                    ineq.extend(windowed_ks(&samples[k], &times[k], c.windows));
                }
            }
        }
        Ok((objective, eq, ineq))
    }

    /// Names of the equality and the inequality constraints, in evaluation order.
    pub fn constraint_names(&self, phase_names: &[String]) -> (Vec<String>, Vec<String>) {
        let (mut eq, mut ineq) = (Vec::new(), Vec::new());
        let mut named = |what: String, bound: Bound| match bound {
            Bound::Equals(v) => eq.push(format!("{what} = {v}")),
            Bound::Min(v) => ineq.push(format!("{what} >= {v}")),
            Bound::Max(v) => ineq.push(format!("{what} <= {v}")),
        };
        for c in &self.terminal {
            named(format!("final {}", c.quantity.name()), c.bound);
        }
        for c in &self.event {
            let phase = phase_names.get(c.phase).map_or("?", String::as_str);
            named(
                format!("{} at the start of '{phase}'", c.quantity.name()),
                c.bound,
            );
        }
        for c in &self.path {
            let q = c.quantity.name();
            let gate = c
                .while_q_above_pa
                .map(|g| format!(" while q_pa > {g}"))
                .unwrap_or_default();
            for k in path_phases(c, self.phases) {
                let phase = phase_names.get(k).map_or("?", String::as_str);
                let limit = match c.kind {
                    PathKind::Max => format!("{q} <= {}", c.limit),
                    PathKind::MaxAbs => format!("|{q}| <= {}", c.limit),
                    PathKind::Min => format!("{q} >= {}", c.limit),
                };
                if c.windows == 1 {
                    ineq.push(format!("{limit} in phase '{phase}'{gate}"));
                } else {
                    for j in 1..=c.windows {
                        ineq.push(format!(
                            "{limit} in phase '{phase}'{gate}, window {j} of {}",
                            c.windows
                        ));
                    }
                }
            }
        }
        (eq, ineq)
    }

    /// Physical design from scaled variables.
    pub fn unscale(&self, y: &[f64]) -> Vec<f64> {
        y.iter()
            .zip(&self.start.variables)
            .map(|(y, v)| y * v.scale)
            .collect()
    }

    pub fn scale(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(&self.start.variables)
            .map(|(x, v)| x / v.scale)
            .collect()
    }

    /// The evaluation the SQP sees from the physical values.
    fn scaled(
        &self,
        values: Result<(f64, Vec<f64>, Vec<f64>), ShootingError>,
    ) -> Result<Evaluation, EvalError> {
        let (f, eq, ineq) = values.map_err(|e| EvalError::Failed(e.to_string()))?;
        let sign = if self.objective.maximize { -1.0 } else { 1.0 };
        Ok(Evaluation {
            objective: sign * f / self.objective_scale,
            eq,
            ineq,
        })
    }
}

/// The flight, if it completed.
fn completed(flown: Flown) -> Result<Flown, ShootingError> {
    check(flown.flight())?;
    Ok(flown)
}

/// Whether the flight completed.
fn check(flight: &Flight) -> Result<(), ShootingError> {
    if flight.status != Status::Completed {
        return Err(ShootingError::Flight(format!(
            "flight {}: {}",
            flight.status.name(),
            flight.reason
        )));
    }
    Ok(())
}

/// A flight of the shooting's own, or a kept nominal's (one at a time, so never boxed).
#[allow(clippy::large_enum_variant)]
enum Flown {
    Own(Flight),
    Nominal(Arc<Nominal>),
}

impl Flown {
    fn flight(&self) -> &Flight {
        match self {
            Flown::Own(f) => f,
            Flown::Nominal(n) => &n.recorded.flight,
        }
    }

    /// Hands an own flight's buffers to the next flights ([`mission::recycle`]).
    fn recycle(self) {
        if let Flown::Own(f) = self {
            mission::recycle(f);
        }
    }
}

/// Hands a nominal's buffers to the next flights once nothing else holds it.
fn release(n: Arc<Nominal>) {
    if let Ok(n) = Arc::try_unwrap(n) {
        mission::recycle(n.recorded.flight);
        if let Some(output) = n.recorded.output {
            mission::recycle_sampled(output);
        }
    }
}

impl Nlp for Shooting {
    fn num_vars(&self) -> usize {
        self.start.variables.len()
    }

    fn num_eq(&self) -> usize {
        let equalities = |b: &Bound| matches!(b, Bound::Equals(_));
        self.terminal
            .iter()
            .filter(|c| equalities(&c.bound))
            .count()
            + self.event.iter().filter(|c| equalities(&c.bound)).count()
    }

    fn num_ineq(&self) -> usize {
        let path: usize = self
            .path
            .iter()
            .map(|c| path_phases(c, self.phases).len() * c.windows)
            .sum();
        self.terminal.len() + self.event.len() - self.num_eq() + path
    }

    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (
            self.start
                .variables
                .iter()
                .map(|v| v.lower / v.scale)
                .collect(),
            self.start
                .variables
                .iter()
                .map(|v| v.upper / v.scale)
                .collect(),
        )
    }

    fn evaluate(&self, y: &[f64]) -> Result<Evaluation, EvalError> {
        self.scaled(self.evaluate_physical(&self.unscale(y)))
    }

    fn evaluate_perturbed(&self, y: &[f64], base: &[f64]) -> Result<Evaluation, EvalError> {
        self.scaled(self.evaluate_physical_perturbed(&self.unscale(y), &self.unscale(base)))
    }

    fn accepted(&self, y: &[f64]) {
        let x = self.unscale(y);
        let others: Vec<Arc<Nominal>> = {
            let mut kept = self.nominals.lock().unwrap_or_else(|e| e.into_inner());
            let (own, others) = std::mem::take(&mut *kept)
                .into_iter()
                .partition(|n| same_point(&n.design, &x));
            *kept = own;
            others
        };
        others.into_iter().for_each(release);
    }

    fn refresh(&self, y: &[f64]) -> bool {
        Shooting::refresh(self, &self.unscale(y))
    }

    fn last_point_cost(&self) -> Option<f64> {
        // The point whose derivatives are formed is the newest nominal's (the one accepted): if
        // it sampled beside every step, the output flight comes with it.
        let sampled = self.newest().is_some_and(|n| n.recorded.output.is_some());
        (!sampled).then_some(OUTPUT_FLIGHT_COST)
    }

    fn prepare_last_point(&self, y: &[f64]) {
        let design = self.unscale(y);
        let flown = |o: &Option<Output>| o.as_ref().is_some_and(|o| same_point(&o.design, &design));
        if flown(&self.output_ahead.lock().unwrap_or_else(|e| e.into_inner())) {
            return;
        }
        // A design without a mission has its error reported when flown for output.
        if let Ok((mission, flight)) = self.flown_for_output(&design) {
            let mut ahead = self.output_ahead.lock().unwrap_or_else(|e| e.into_inner());
            let before = ahead.replace(Output {
                design,
                mission,
                flight,
            });
            if let Some(o) = before {
                mission::recycle(o.flight);
            }
        }
    }

    fn discretize_at(&self, y: &[f64]) {
        // A design that does not fly keeps the steps there are.
        let _ = self.discretize(&self.unscale(y));
    }

    /// The share of the newest nominal's flight from where variable `index` first changes it:
    /// the knot before it for a table value resumed there, else its first phase's start.
    fn neighbour_cost(&self, index: usize) -> f64 {
        let Some(n) = self.newest() else {
            return 1.0;
        };
        if let Some((_, t)) = self.first_change(&n, &[index]) {
            let records = &n.recorded.flight.records;
            let after = records.iter().filter(|r| r.point.t > t).count();
            return after as f64 / records.len().max(1) as f64;
        }
        n.recorded
            .share_from(self.start.variables[index].first_phase)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A phase's samples every 0.5 s over 60 s: a smooth hump peaking at `peak_s`.
    fn hump(peak_s: f64, end_s: f64) -> (Vec<(f64, f64)>, Vec<f64>) {
        let times: Vec<f64> = (0..)
            .map(|k| 0.5 * k as f64)
            .take_while(|&t| t < end_s)
            .chain([end_s])
            .collect();
        let g = times
            .iter()
            .map(|t| (-((t - peak_s) / 8.0).powi(2)).exp() - 1.0)
            .map(|g| (g, 1.0))
            .collect();
        (g, times)
    }

    #[test]
    fn the_start_the_sqp_evaluates_first_is_the_flight_kept_at_setup() {
        // orbit_transfer's 107.0685 s over its scale of 100 s comes back 1 ulp off: the start
        // was flown a second time.
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/problems/templates/orbit_transfer.toml"
        );
        let p = crate::problem::load(std::path::Path::new(path)).expect("the template loads");
        let s = Shooting::new(&p.mission, p.formulation.as_ref().expect("[optimize]")).unwrap();
        let round_trip = s.unscale(&s.initial_scaled());
        assert!(
            !same_point(&round_trip, &s.initial()),
            "the file still shows the round-off"
        );
        let kept = || s.nominals.lock().unwrap().len();
        assert_eq!(kept(), 1);
        Nlp::evaluate(&s, &s.initial_scaled()).expect("the start flies");
        assert_eq!(kept(), 1, "flown once");
    }

    #[test]
    fn every_sample_is_whole_in_one_window_and_shares_fade_over_a_quarter_window() {
        for n in [2, 3, 8, 16] {
            for k in 0..=1000 {
                let s = k as f64 / 1000.0;
                let whole = (0..n).filter(|&j| window_weight(s, j, n) == 1.0).count();
                assert!(whole >= 1, "share {s} in no window of {n}");
            }
            let w = 1.0 / n as f64;
            // Half a margin beyond window 0's end: weight 1/2; a whole margin beyond: 0.
            assert!((window_weight(w + 0.125 * w, 0, n) - 0.5).abs() < 1e-12);
            assert!(window_weight(w + 0.25 * w, 0, n).abs() < 1e-12);
        }
    }

    #[test]
    fn windowed_envelopes_bound_the_largest_sample_more_tightly_than_one() {
        // KS over N samples exceeds their maximum by at most ln(N) / rho (Kreisselmeier &
        // Steinhauser): over fewer samples per window the bound is tighter.
        let (samples, times) = hump(31.0, 60.0);
        let top = samples.iter().map(|s| s.0).fold(f64::MIN, f64::max);
        let one = ks_max(samples.iter().copied(), KS_RHO);
        let eight = windowed_ks(&samples, &times, 8);
        let worst = eight.iter().copied().fold(f64::MIN, f64::max);
        let n = samples.len() as f64;
        assert!(one >= top && one - top <= n.ln() / KS_RHO);
        // The window holding the peak has 60 s / 8 * 1.5 / 0.5 s = 22.5 samples at most.
        assert!(worst >= top && worst - top <= 23.0_f64.ln() / KS_RHO);
        assert!(worst < one, "{worst} !< {one}");
    }

    #[test]
    fn windowed_envelopes_lie_between_the_phase_envelope_and_their_largest_sample() {
        // A window sums a subset of the phase's terms at weights at most theirs.
        for peak in [0.0, 7.3, 31.0, 59.9] {
            let (samples, times) = hump(peak, 60.2);
            let one = ks_max(samples.iter().copied(), KS_RHO);
            for n in [2, 5, 16] {
                let windows = windowed_ks(&samples, &times, n);
                for (j, &e) in windows.iter().enumerate() {
                    assert!(e <= one + 1e-15, "window {j} of {n}: {e} > {one}");
                    let largest = samples
                        .iter()
                        .zip(&times)
                        .filter(|&(_, &t)| window_weight((t - times[0]) / 60.2, j, n) == 1.0)
                        .map(|(s, _)| s.0)
                        .fold(f64::MIN, f64::max);
                    assert!(e >= largest - 1e-15, "window {j} of {n}: {e} < {largest}");
                }
            }
        }
    }

    #[test]
    fn windowed_envelopes_move_continuously_with_the_phase_length() {
        // Lengthening the phase moves every window's edges across the fixed samples: the
        // envelopes change by an amount of the order of the change, not by a jump.
        let (a, ta) = hump(30.0, 60.01);
        let (b, tb) = hump(30.0, 60.01 + 1e-7);
        let (ea, eb) = (windowed_ks(&a, &ta, 16), windowed_ks(&b, &tb, 16));
        for (j, (x, y)) in ea.iter().zip(&eb).enumerate() {
            assert!((x - y).abs() < 1e-5, "window {j}: {x} -> {y}");
        }
        // Scanning the length over most of a sample spacing (short of the next sample, whose
        // appearance the flight's end taper smooths) never jumps either: a sample fading out of
        // a window moves its envelope by ln(w) / rho, steeply near w = 0 but continuously, far
        // below the ln(2) / rho = 0.014 of a sample appearing whole.
        let mut last = windowed_ks(&a, &ta, 16);
        for k in 1..=480 {
            let (c, tc) = hump(30.0, 60.01 + 0.001 * k as f64);
            let e = windowed_ks(&c, &tc, 16);
            let jump = e
                .iter()
                .zip(&last)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            assert!(
                jump < 1e-3,
                "length {} s: jump {jump}",
                60.01 + 0.001 * k as f64
            );
            last = e;
        }
    }
}
