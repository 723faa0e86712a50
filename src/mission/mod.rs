//! The mission: its phases, the events that start them, the side events, their actions, and the
//! flight that results. The runner that flies it is in `runner`, the rail ride before free flight in `rail`.

mod buffers;
mod rail;
mod runner;

use std::sync::Arc;

use crate::dynamics::{Environment, Forces, Point, State};
use crate::integrators::{Direction, Method, Settings};
use crate::quantity::Quantity;
use crate::steering::Steering;
use crate::vehicle::{Aero, Vehicle};
pub use buffers::{recycle, recycle_sampled};
use runner::{RunState, Runner, StepLog};

/// What starts a phase.
#[derive(Debug, Clone, PartialEq)]
pub enum Trigger {
    /// Absolute flight time (s).
    Time(f64),
    /// Time since the previous phase started (s).
    Elapsed(f64),
    /// The named stage's propellant is exhausted.
    Burnout(usize),
    /// A quantity crosses a value in a direction (apogee passage is Vr falling through 0).
    Crossing {
        quantity: Quantity,
        value: f64,
        direction: Direction,
    },
    /// Whichever of these (none of them `AnyOf`) comes first.
    AnyOf(Vec<Trigger>),
}

impl Trigger {
    /// The conditions any one of which fires the trigger.
    pub fn alternatives(&self) -> &[Trigger] {
        match self {
            Trigger::AnyOf(all) => all,
            one => std::slice::from_ref(one),
        }
    }
}

/// A side event: its actions happen once, when its trigger first fires, whatever phase is
/// running; it starts no phase and changes no steering.
#[derive(Debug, Clone, PartialEq)]
pub struct SideEvent {
    pub name: String,
    /// Never `Elapsed`: a side event belongs to no phase.
    pub trigger: Trigger,
    pub actions: Actions,
}

/// What happens when a phase starts, in this order: jettison, cut-off, ignite, throttle.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Actions {
    pub jettison_stages: Vec<usize>,
    pub jettison_masses: Vec<usize>,
    pub cutoff: Vec<usize>,
    pub ignite: Vec<usize>,
    /// (stage, throttle); applies to stages burning after ignition.
    pub throttle: Vec<(usize, f64)>,
}

/// Aerodynamics in a phase: none (vacuum flight) or one of the mission's models.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AeroChoice {
    Off,
    Model(usize),
}

/// One phase. `None` settings carry over from the phase before.
#[derive(Debug, Clone, PartialEq)]
pub struct Phase {
    pub name: String,
    pub start: Trigger,
    pub actions: Actions,
    pub steering: Option<Steering>,
    pub aero: Option<AeroChoice>,
    pub integrator: Option<Settings>,
    /// The flight ends when this phase starts.
    pub terminate: bool,
    /// The phase fails with `time_limit` when the next one has not started this long after it.
    pub max_duration_s: Option<f64>,
}

/// A rail the vehicle rides before free flight (docs/physics.md §3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rail {
    pub length_m: f64,
    pub elevation_rad: f64,
    pub friction_coefficient: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    pub name: String,
    pub env: Environment,
    pub vehicle: Vehicle,
    pub aero: Vec<Aero>,
    /// Inertial state at t = 0 (for a rail launch, at the foot of the rail).
    pub initial_state: State,
    pub rail: Option<Rail>,
    /// Altitude at which the flight hits the ground (terrain height).
    pub impact_altitude_m: f64,
    pub phases: Vec<Phase>,
    pub side_events: Vec<SideEvent>,
    pub integrator: Settings,
    pub max_time_s: f64,
    /// Output sample spacing (s); `None` records every integrator step.
    pub output_interval_s: Option<f64>,
    /// Records for path limits instead (the output sampling then does not apply).
    pub path_grid: Option<PathGrid>,
    /// Adaptive integrations end at the steering's kinks in time (table knots), and a new one
    /// starts there: the flight can then be resumed at each ([`fly_near_from`]).
    pub split_at_kinks: bool,
    /// Which samples a flight keeps as records.
    pub keep: Keep,
}

/// Which of its samples (integrator steps, or the output or path sampling) a flight keeps as
/// records. Peaks, delta-v and downrange are taken at every sample either way.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Keep {
    #[default]
    All,
    /// The first and the last of each phase: all a design's final and phase-start values read
    /// (a flight flown only for them writes a few records instead of one a step). No path-grid
    /// weights ([`Flight::tapered`]) are kept, and where the equations of motion do not read the
    /// vehicle's latitude and azimuth its records carry the launch point's.
    Ends,
}

/// Records on a grid of each segment's own time, whatever the integrator's steps: path limits
/// sampled so are the same function of the design on any steps (adaptive ones included).
#[derive(Debug, Clone, PartialEq)]
pub struct PathGrid {
    /// Spacing from each segment's start (s).
    pub step_s: f64,
    /// The phases sampled, by index; the others record only their segments' ends.
    pub phases: Vec<bool>,
}

/// How a flight ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// A terminating phase started.
    Completed,
    GroundImpact,
    TimeLimit,
    StepLimit,
    NonFinite,
    StepSizeTooSmall,
    /// A phase's start event can never happen.
    EventUnreachable,
    /// A crossing trigger's quantity jumped over its value instead of crossing it.
    EventMissed,
    /// A ground launch whose thrust never exceeds its weight.
    NoLiftoff,
}

impl Status {
    pub fn name(self) -> &'static str {
        match self {
            Status::Completed => "completed",
            Status::GroundImpact => "ground_impact",
            Status::TimeLimit => "time_limit",
            Status::StepLimit => "step_limit",
            Status::NonFinite => "non_finite",
            Status::StepSizeTooSmall => "step_size_too_small",
            Status::EventUnreachable => "event_unreachable",
            Status::EventMissed => "event_missed",
            Status::NoLiftoff => "no_liftoff",
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct EventRecord {
    pub name: String,
    pub time_s: f64,
}

/// One output row.
#[derive(Debug, Clone)]
pub struct Record {
    pub phase: usize,
    pub point: Point,
}

#[derive(Debug, Clone)]
pub struct Flight {
    pub status: Status,
    /// Why the flight ended, in words.
    pub reason: String,
    pub records: Vec<Record>,
    pub events: Vec<EventRecord>,
    /// Inertial downrange distance, x += (r_k + r_k+1)/2 (nu_k+1 - nu_k) (docs/physics.md §1).
    pub downrange_m: Vec<f64>,
    /// Propellant burned by all stages (kg).
    pub propellant_used_kg: f64,
    /// Peaks over every integrator step, whatever the output sampling.
    pub peaks: Peaks,
    /// The flight's delta-v (m/s, see [`Peaks::delta_v_m_s`]) when each phase started, by phase.
    pub phase_start_delta_v_m_s: Vec<f64>,
    /// The largest error estimate of an adaptive step it integrated, relative to the
    /// tolerance (error control keeps it at most 1; replayed steps may exceed it).
    pub step_error: f64,
    /// On a [`PathGrid`], each segment's last grid sample (by record index) closer than one
    /// spacing to the segment's end, with its distance from the end in spacings: a path limit
    /// weights it so, so that it enters and leaves the samples continuously as the end moves.
    pub tapered: Vec<(usize, f64)>,
}

/// Air speed (m/s) below which the angle of attack is not counted: it means nothing at rest
/// relative to the air (on the pad).
pub const MIN_AIR_SPEED_FOR_ALPHA_M_S: f64 = 1.0;

/// Largest loads of a flight.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Peaks {
    pub max_q_pa: f64,
    pub max_q_time_s: f64,
    pub max_alpha_deg: f64,
    pub max_axial_accel_g: f64,
    /// Delta-v delivered so far, the integral of thrust / mass over time (trapezoidal rule on
    /// the integrator's steps).
    pub delta_v_m_s: f64,
    /// Time and thrust acceleration at the last step added.
    last_thrust_accel: Option<(f64, f64)>,
}

impl Peaks {
    fn add(&mut self, t: f64, x: &State, f: &Forces) {
        if f.q_pa > self.max_q_pa {
            self.max_q_pa = f.q_pa;
            self.max_q_time_s = t;
        }
        if f.air_speed_m_s > MIN_AIR_SPEED_FOR_ALPHA_M_S {
            self.max_alpha_deg = self.max_alpha_deg.max(f.alpha_rad.to_degrees().abs());
        }
        self.max_axial_accel_g = self.max_axial_accel_g.max(f.axial_accel_g(x.mass_kg));
        let a = f.thrust_n / x.mass_kg;
        match self.last_thrust_accel {
            // Sampled rows re-added after their segment come earlier in time: skipped.
            Some((t0, _)) if t < t0 => {}
            Some((t0, a0)) => {
                self.delta_v_m_s += 0.5 * (a0 + a) * (t - t0);
                self.last_thrust_accel = Some((t, a));
            }
            None => self.last_thrust_accel = Some((t, a)),
        }
    }

    /// The thrust acceleration jumps at `t` (an engine cut off or lit between two steps): the
    /// delta-v integral restarts from the new value there.
    fn restart_thrust(&mut self, t: f64, x: &State, f: &Forces) {
        if self.last_thrust_accel.is_none_or(|(t0, _)| t >= t0) {
            self.last_thrust_accel = Some((t, f.thrust_n / x.mass_kg));
        }
    }
}

impl Flight {
    pub fn last(&self) -> Option<&Record> {
        self.records.last()
    }
}

/// The flight's state just before a phase starts, or at a kink inside one (see
/// [`Mission::split_at_kinks`]): a flight whose inputs differ only from there on can resume here
/// instead of flying again from launch.
#[derive(Debug, Clone)]
struct Resume {
    /// The phase about to start, or (at a kink) the phase in flight.
    phase: usize,
    /// At a kink inside `phase` rather than at its start.
    kink: bool,
    state: RunState,
    records: usize,
    events: usize,
    peaks: Peaks,
}

/// A flight from launch with what the flights of nearby designs reuse: its state at the start
/// of every phase after the first, and the step grid of each of its integrations.
#[derive(Debug, Clone)]
pub struct Recorded {
    pub flight: Flight,
    resumes: Vec<Resume>,
    /// Dormand-Prince's step grids (`integrators::Steps`), integration by integration (empty
    /// for fixed steps).
    steps: Arc<Vec<Vec<f64>>>,
    /// The same flight as sampled at an output interval ([`fly_recording_sampled`]), if asked
    /// for and the flight completed.
    pub output: Option<Flight>,
}

impl Recorded {
    /// The share of the flight's records from phase `phase`'s start on (1 for the first phase,
    /// or one never reached): what a flight resumed there flies again.
    pub fn share_from(&self, phase: usize) -> f64 {
        let total = self.flight.records.len();
        match self.resumes.iter().find(|r| r.phase == phase && !r.kink) {
            Some(r) => total.saturating_sub(r.records) as f64 / total.max(1) as f64,
            None => 1.0,
        }
    }
}

impl Mission {
    /// Whether some integration of the mission controls its error (Dormand-Prince): an
    /// optimization's flights of it then step on one recorded grid ([`fly_replaying`],
    /// [`fly_near`]).
    pub fn adaptive(&self) -> bool {
        std::iter::once(&self.integrator)
            .chain(self.phases.iter().filter_map(|p| p.integrator.as_ref()))
            .any(|s| matches!(s.method, Method::DormandPrince { .. }))
    }
}

/// Fly the mission from launch to its end.
pub fn fly(m: &Mission) -> Flight {
    fly_sized(m, 0)
}

/// [`fly`] with buffers for `rows` records (see [`expected_rows`]).
pub fn fly_sized(m: &Mission, rows: usize) -> Flight {
    let mut run = Runner::new(m, StepLog::Off, rows);
    run.start_phase(0);
    run.fly();
    run.finish()
}

/// Fly from launch, recording (see [`Recorded`]). `rows`: the records expected, if known (a
/// similar flight's, see [`expected_rows`]), so that the buffers are sized once.
pub fn fly_recording(m: &Mission, rows: usize) -> Recorded {
    recording(Runner::new(m, StepLog::Record(Vec::new()), rows))
}

/// [`fly_recording`] of a mission that records every step (no output interval, no path grid),
/// which also records the flight as the same mission with `output.interval_s = dt` flies it, to
/// the bit ([`Recorded::output`], buffers for `output_rows`): the flight for output without
/// flying it again.
pub fn fly_recording_sampled(m: &Mission, rows: usize, dt: f64, output_rows: usize) -> Recorded {
    let mut run = Runner::new(m, StepLog::Record(Vec::new()), rows);
    run.sample_also(dt, output_rows);
    recording(run)
}

fn recording(mut run: Runner<'_>) -> Recorded {
    run.start_phase(0);
    run.fly();
    let resumes = run.resumes.take().unwrap_or_default();
    let steps = match std::mem::replace(&mut run.log, StepLog::Off) {
        StepLog::Record(steps) => steps,
        _ => Vec::new(),
    };
    let sampled = run.output.take();
    let flight = run.finish();
    Recorded {
        output: sampled.and_then(|o| o.finish(&flight)),
        flight,
        resumes,
        steps: Arc::new(steps),
    }
}

/// Fly from launch on `near`'s discretization (its Dormand-Prince steps replayed, integration
/// by integration, as [`fly_near`] does), recording resume points: a flight whose own
/// perturbations then replay the same steps. `m` identical to `near`'s mission flies `near`'s
/// flight, to round-off (the grid's points are offsets from each integration's start).
pub fn fly_replaying(m: &Mission, near: &Recorded, rows: usize) -> Recorded {
    let mut run = Runner::new(m, StepLog::Replay(&near.steps), rows);
    run.resumes = Some(Vec::new());
    run.start_phase(0);
    run.fly();
    let resumes = run.resumes.take().unwrap_or_default();
    Recorded {
        flight: run.finish(),
        resumes,
        steps: near.steps.clone(),
        output: None,
    }
}

/// Fly `m`, a mission identical to `near`'s before phase `phase` starts, on `near`'s
/// discretization: resumed from `near` at that phase's start (from launch for the first phase,
/// or one `near` never reached), each Dormand-Prince integration replaying the step grid of
/// `near`'s integration of the same rank (and controlling its error past `near`'s last).
/// Bit-identical to the same from launch, and `m` identical to `near`'s mission flies `near`'s
/// flight (to the bit if `near` was flown on the grid itself, [`fly_replaying`]).
pub fn fly_near(m: &Mission, near: &Recorded, phase: usize) -> Flight {
    let rows = expected_rows(near.flight.records.len());
    let mut run = Runner::new(m, StepLog::Replay(&near.steps), rows);
    let Some(from) = near.resumes.iter().find(|r| r.phase == phase && !r.kink) else {
        run.start_phase(0);
        run.fly();
        return run.finish();
    };
    run.restore(&near.flight, from);
    run.start_phase(from.phase);
    if !m.phases[from.phase].terminate {
        run.fly_phases();
    }
    run.finish()
}

/// [`fly_near`] for a mission that differs from `near`'s only in the steering law phase `phase`
/// sets, and only from time `t` on (a table's values past a knot): resumed at the last of
/// `near`'s resume points at or before `t`, from that phase's start on (at a kink, where `near`
/// split its integrations, [`Mission::split_at_kinks`]), with the law in flight taken from `m`.
pub fn fly_near_from(m: &Mission, near: &Recorded, phase: usize, t: f64) -> Flight {
    let from = near
        .resumes
        .iter()
        .rev()
        .find(|r| r.phase >= phase && r.state.t <= t);
    let Some(from) = from else {
        return fly_near(m, near, phase);
    };
    let rows = expected_rows(near.flight.records.len());
    let mut run = Runner::new(m, StepLog::Replay(&near.steps), rows);
    run.restore(&near.flight, from);
    // The law in flight there, as `m` sets it (a pitch-over's start is the flight's).
    let current = if from.kink {
        from.phase
    } else {
        from.phase - 1
    };
    let law = m.phases[..=current]
        .iter()
        .rev()
        .find_map(|p| p.steering.as_ref());
    if let Some(law) = law.filter(|l| !matches!(l, Steering::PitchOver { .. })) {
        run.s.steering = law.clone();
    }
    if from.kink {
        run.fly_phases();
    } else {
        run.start_phase(from.phase);
        if !m.phases[from.phase].terminate {
            run.fly_phases();
        }
    }
    run.finish()
}

/// Buffer rows for a flight like one of `rows` records: a little more, as designs differ.
pub fn expected_rows(rows: usize) -> usize {
    rows + rows / 8 + 16
}

/// Most rows a flight sampled at `output.interval_s` may write.
pub const MAX_OUTPUT_ROWS: usize = 1_000_000;

/// A trigger in words, for status messages.
pub fn describe(t: &Trigger, m: &Mission) -> String {
    match t {
        Trigger::Time(t) => format!("time_s = {t}"),
        Trigger::Elapsed(dt) => format!("elapsed_s = {dt}"),
        Trigger::Burnout(k) => format!("burnout of stage '{}'", m.vehicle.stages[*k].name),
        Trigger::Crossing {
            quantity,
            value,
            direction,
        } => format!(
            "{} crossing {value} {}",
            quantity.name(),
            match direction {
                Direction::Rising => "rising",
                Direction::Falling => "falling",
                Direction::Either => "in either direction",
            }
        ),
        Trigger::AnyOf(all) => {
            let each: Vec<String> = all.iter().map(|t| describe(t, m)).collect();
            format!("whichever comes first of: {}", each.join("; "))
        }
    }
}
