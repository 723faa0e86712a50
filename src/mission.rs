//! The mission sequence: phases started by events, their actions, and the flight runner.

use crate::dynamics::{Burning, Environment, Forces, Point, Segment, State};
use crate::integrators::{self, Direction, Event, IntegrationError, Settings, Stop, System};
use crate::quantity::Quantity;
use crate::steering::Steering;
use crate::vehicle::{Aero, Vehicle};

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
    pub integrator: Settings,
    pub max_time_s: f64,
    /// Output sample spacing (s); `None` records every integrator step.
    pub output_interval_s: Option<f64>,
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
#[derive(Debug, Clone, Copy)]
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
    }
}

impl Flight {
    pub fn last(&self) -> Option<&Record> {
        self.records.last()
    }
}

/// Per-stage bookkeeping during a flight.
#[derive(Debug, Clone, Copy)]
struct StageState {
    attached: bool,
    burning: bool,
    throttle: f64,
    burn_time_s: f64,
    used_kg: f64,
}

/// Where a flight is: everything the runner carries from step to step besides its output.
#[derive(Debug, Clone)]
struct RunState {
    t: f64,
    x: State,
    stages: Vec<StageState>,
    masses_attached: Vec<bool>,
    steering: Steering,
    steering_start_s: f64,
    aero: AeroChoice,
    settings: Settings,
    phase: usize,
    phase_start_s: f64,
    steps_left: usize,
}

struct Runner<'m> {
    m: &'m Mission,
    s: RunState,
    flight: Flight,
    /// Filled when recording: the state just before each phase (after the first) starts.
    resumes: Option<Vec<Resume>>,
}

/// The flight's state just before a phase starts: a flight whose inputs differ only from that
/// phase on can resume here instead of flying again from launch, with the same bits.
#[derive(Debug, Clone)]
pub struct Resume {
    /// The phase about to start.
    pub phase: usize,
    state: RunState,
    records: usize,
    events: usize,
    peaks: Peaks,
}

/// Fly the mission from launch to its end.
pub fn fly(m: &Mission) -> Flight {
    let mut run = Runner::new(m, false);
    run.start_phase(0);
    run.fly();
    run.finish()
}

/// Fly from launch and keep a [`Resume`] point at the start of every phase after the first
/// (`resumes[k - 1]` is phase k's).
pub fn fly_recording(m: &Mission) -> (Flight, Vec<Resume>) {
    let mut run = Runner::new(m, true);
    run.start_phase(0);
    run.fly();
    let resumes = run.resumes.take().unwrap_or_default();
    (run.finish(), resumes)
}

/// Fly `m` from `from`, a resume point of `nominal`: a flight of a mission identical to `m`
/// before phase `from.phase` starts. Bit-identical to flying `m` from launch.
pub fn fly_resumed(m: &Mission, nominal: &Flight, from: &Resume) -> Flight {
    let mut run = Runner::new(m, false);
    run.s = from.state.clone();
    run.flight.records = nominal.records[..from.records].to_vec();
    run.flight.downrange_m = nominal.downrange_m[..from.records].to_vec();
    run.flight.events = nominal.events[..from.events].to_vec();
    run.flight.peaks = from.peaks;
    run.start_phase(from.phase);
    if !m.phases[from.phase].terminate {
        run.fly_phases();
    }
    run.finish()
}

impl<'m> Runner<'m> {
    fn new(m: &'m Mission, record_resumes: bool) -> Runner<'m> {
        let first = &m.phases[0];
        Runner {
            m,
            s: RunState {
                t: 0.0,
                x: m.initial_state,
                stages: vec![
                    StageState {
                        attached: true,
                        burning: false,
                        throttle: 1.0,
                        burn_time_s: 0.0,
                        used_kg: 0.0,
                    };
                    m.vehicle.stages.len()
                ],
                masses_attached: vec![true; m.vehicle.jettisonables.len()],
                steering: first.steering.clone().unwrap_or(Steering::Vertical),
                steering_start_s: 0.0,
                aero: first.aero.unwrap_or(AeroChoice::Off),
                settings: first.integrator.unwrap_or(m.integrator),
                phase: 0,
                phase_start_s: 0.0,
                steps_left: m.integrator.max_steps,
            },
            flight: Flight {
                status: Status::Completed,
                reason: String::new(),
                records: Vec::new(),
                events: Vec::new(),
                downrange_m: Vec::new(),
                propellant_used_kg: 0.0,
                peaks: Peaks::default(),
            },
            resumes: record_resumes.then(Vec::new),
        }
    }

    fn finish(mut self) -> Flight {
        self.flight.propellant_used_kg = self.s.stages.iter().map(|s| s.used_kg).sum();
        self.flight
    }

    fn segment(&self) -> Segment<'_> {
        let m = self.m;
        let engines = m
            .vehicle
            .stages
            .iter()
            .zip(&self.s.stages)
            .filter(|(_, s)| s.burning)
            .map(|(stage, s)| Burning {
                engine: &stage.engine,
                throttle: s.throttle,
                t_start: self.s.t,
                burn_time_before_s: s.burn_time_s,
            })
            .collect();
        let aero = match self.s.aero {
            AeroChoice::Off => None,
            AeroChoice::Model(i) => Some(&m.aero[i]),
        };
        Segment::new(
            &m.env,
            aero,
            engines,
            &self.s.steering,
            self.s.steering_start_s,
        )
    }

    fn record(&mut self, p: Point) {
        let dr = match (self.flight.records.last(), self.flight.downrange_m.last()) {
            (Some(prev), Some(&d)) => {
                d + 0.5 * (prev.point.x.r_m + p.x.r_m) * (p.x.nu_rad - prev.point.x.nu_rad)
            }
            _ => 0.0,
        };
        self.flight.downrange_m.push(dr);
        self.flight.peaks.add(p.t, &p.x, &p.f);
        self.flight.records.push(Record {
            phase: self.s.phase,
            point: p,
        });
    }

    fn event(&mut self, name: String) {
        self.flight.events.push(EventRecord {
            name,
            time_s: self.s.t,
        });
    }

    /// Apply phase `i`'s actions and settings at the current time.
    fn start_phase(&mut self, i: usize) {
        if i > 0 {
            if let Some(resumes) = &mut self.resumes {
                resumes.push(Resume {
                    phase: i,
                    state: self.s.clone(),
                    records: self.flight.records.len(),
                    events: self.flight.events.len(),
                    peaks: self.flight.peaks,
                });
            }
        }
        let m = self.m;
        let phase = &m.phases[i];
        self.s.phase = i;
        self.s.phase_start_s = self.s.t;
        let a = &phase.actions;
        for &k in &a.jettison_stages {
            let stage = &m.vehicle.stages[k];
            let s = &mut self.s.stages[k];
            if s.attached {
                self.s.x.mass_kg -= stage.dry_mass_kg + (stage.propellant_mass_kg - s.used_kg);
                s.attached = false;
                s.burning = false;
            }
        }
        for &k in &a.jettison_masses {
            if std::mem::replace(&mut self.s.masses_attached[k], false) {
                self.s.x.mass_kg -= m.vehicle.jettisonables[k].mass_kg;
            }
        }
        for &k in &a.cutoff {
            self.s.stages[k].burning = false;
        }
        for &k in &a.ignite {
            let s = &mut self.s.stages[k];
            s.burning = s.attached && s.used_kg < m.vehicle.stages[k].propellant_mass_kg;
        }
        for &(k, throttle) in &a.throttle {
            self.s.stages[k].throttle = throttle;
        }
        if let Some(steering) = &phase.steering {
            self.s.steering = match steering {
                // A pitch-over starts from the pitch flown just before it.
                Steering::PitchOver {
                    angle_rad,
                    rate_rad_s,
                    ..
                } => Steering::PitchOver {
                    from_rad: self.segment().forces(self.s.t, &self.s.x).pitch_rad,
                    angle_rad: *angle_rad,
                    rate_rad_s: *rate_rad_s,
                },
                law => law.clone(),
            };
            self.s.steering_start_s = self.s.t;
        }
        if let Some(aero) = phase.aero {
            self.s.aero = aero;
        }
        if let Some(settings) = phase.integrator {
            self.s.settings = settings;
        }
        self.event(phase.name.clone());
        let p = self.segment().point(self.s.t, &self.s.x);
        self.record(p);
    }

    fn stop(&mut self, status: Status, reason: String) {
        self.flight.status = status;
        self.flight.reason = reason;
    }

    fn waiting_for(&self) -> String {
        match self.m.phases.get(self.s.phase + 1) {
            Some(next) => format!(
                " in phase '{}' while waiting for phase '{}' ({})",
                self.m.phases[self.s.phase].name,
                next.name,
                describe(&next.start, self.m)
            ),
            None => format!(" in phase '{}'", self.m.phases[self.s.phase].name),
        }
    }

    fn fly(&mut self) {
        let m = self.m;
        if m.phases[0].terminate {
            return self.stop(Status::Completed, "the first phase ends the flight".into());
        }
        if let Some(rail) = m.rail {
            if let Err((status, reason)) = self.fly_rail(rail) {
                return self.stop(status, reason);
            }
        }
        self.fly_phases();
    }

    /// Fly phase after phase until the flight ends.
    fn fly_phases(&mut self) {
        let m = self.m;
        loop {
            let next = m.phases.get(self.s.phase + 1);
            // Time-like ends of this segment: time triggers, burnouts, the time limit.
            let mut t_end = m.max_time_s;
            let mut end_kind = EndKind::TimeLimit;
            match next.map(|p| &p.start) {
                Some(Trigger::Time(t)) if *t < t_end => {
                    (t_end, end_kind) = (t.max(self.s.t), EndKind::Next)
                }
                Some(Trigger::Elapsed(dt)) if self.s.phase_start_s + dt < t_end => {
                    (t_end, end_kind) = ((self.s.phase_start_s + dt).max(self.s.t), EndKind::Next)
                }
                Some(Trigger::Burnout(k)) if !self.s.stages[*k].burning => {
                    let s = &self.s.stages[*k];
                    if s.used_kg >= m.vehicle.stages[*k].propellant_mass_kg {
                        // Burned out already: the phase starts now.
                        (t_end, end_kind) = (self.s.t, EndKind::Next);
                    } else {
                        let reason = format!(
                            "stage '{}' is not burning, so its burnout can never happen{}",
                            m.vehicle.stages[*k].name,
                            self.waiting_for()
                        );
                        return self.stop(Status::EventUnreachable, reason);
                    }
                }
                _ => {}
            }
            if let Some(d) = m.phases[self.s.phase].max_duration_s {
                let t = self.s.phase_start_s + d;
                if t < t_end || (t == t_end && end_kind == EndKind::TimeLimit) {
                    (t_end, end_kind) = (t.max(self.s.t), EndKind::PhaseLimit(d));
                }
            }
            // Coasting toward a crossing: on a Kepler orbit every value the flight will ever take
            // comes within one period, so waiting longer is a flight that never gets there.
            let coasting = !self.s.stages.iter().any(|s| s.burning);
            if coasting && matches!(next.map(|p| &p.start), Some(Trigger::Crossing { .. })) {
                if let Some(period) = self.orbital_period() {
                    let t = self.s.t + COAST_PERIODS * period;
                    if t < t_end {
                        (t_end, end_kind) = (t, EndKind::Coast(period));
                    }
                }
            }
            for (k, s) in self.s.stages.iter().enumerate() {
                if !s.burning {
                    continue;
                }
                let stage = &m.vehicle.stages[k];
                let t_bo = self.s.t
                    + stage.engine.time_to_burnout(
                        s.burn_time_s,
                        s.used_kg,
                        stage.propellant_mass_kg,
                        s.throttle,
                    );
                if t_bo < t_end || (t_bo == t_end && end_kind == EndKind::TimeLimit) {
                    t_end = t_bo;
                    end_kind = EndKind::Burnout(k);
                }
            }
            if end_kind == EndKind::Next && t_end == self.s.t {
                self.advance();
                if self.flight.status != Status::Completed || self.m.phases[self.s.phase].terminate
                {
                    return;
                }
                continue;
            }
            match self.integrate_segment(t_end, next.map(|p| &p.start)) {
                Err((status, reason)) => return self.stop(status, reason),
                Ok(SegmentEnd::Impact) => {
                    let reason = format!(
                        "hit the ground at t = {:.3} s{}",
                        self.s.t,
                        self.waiting_for()
                    );
                    self.event("impact".into());
                    return self.stop(Status::GroundImpact, reason);
                }
                Ok(SegmentEnd::Trigger) => self.advance(),
                Ok(SegmentEnd::Time) => match end_kind {
                    EndKind::Next => self.advance(),
                    EndKind::Burnout(k) => {
                        self.burnout(k);
                        if matches!(next.map(|p| &p.start), Some(Trigger::Burnout(j)) if *j == k) {
                            self.advance();
                        }
                    }
                    EndKind::TimeLimit => {
                        let reason = format!(
                            "reached the time limit of {} s{}",
                            m.max_time_s,
                            self.waiting_for()
                        );
                        return self.stop(Status::TimeLimit, reason);
                    }
                    EndKind::PhaseLimit(d) => {
                        let reason = format!(
                            "the phase ran its max_duration_s of {d} s{}",
                            self.waiting_for()
                        );
                        return self.stop(Status::TimeLimit, reason);
                    }
                    EndKind::Coast(period) => {
                        let reason = format!(
                            "coasted {COAST_PERIODS} orbital periods ({:.1} s) without the event{}: on this orbit it never comes",
                            COAST_PERIODS * period,
                            self.waiting_for()
                        );
                        return self.stop(Status::EventUnreachable, reason);
                    }
                },
            }
            if self.flight.status != Status::Completed || self.m.phases[self.s.phase].terminate {
                return;
            }
        }
    }

    fn advance(&mut self) {
        self.start_phase(self.s.phase + 1);
    }

    fn burnout(&mut self, k: usize) {
        let stage = &self.m.vehicle.stages[k];
        let s = &mut self.s.stages[k];
        s.burning = false;
        s.used_kg = stage.propellant_mass_kg;
        self.event(format!("burnout {}", stage.name));
    }

    /// Period (s) of the osculating orbit, when it is an ellipse.
    fn orbital_period(&self) -> Option<f64> {
        let mu = self.m.env.earth.mu_m3_s2;
        let x = &self.s.x;
        let a = crate::orbit::elements(mu, x.r_m, x.vr_m_s, x.vv_m_s).a_m;
        (a > 0.0 && a.is_finite()).then(|| 2.0 * std::f64::consts::PI * (a.powi(3) / mu).sqrt())
    }

    /// On or below the impact altitude, a vehicle that neither rises nor accelerates upward stays
    /// there: it has hit the ground (or never left the pad).
    fn grounded(&self, seg: &Segment) -> Option<(Status, String)> {
        let f = seg.forces(self.s.t, &self.s.x);
        if f.altitude_m > self.m.impact_altitude_m || self.s.x.vr_m_s > 0.0 {
            return None;
        }
        if seg.rhs(self.s.t, &self.s.x).vr_m_s > 0.0 {
            return None;
        }
        let below = format!(
            "at t = {:.3} s the vehicle is at {:.3} m, on or below its impact altitude {} m, and does not climb",
            self.s.t, f.altitude_m, self.m.impact_altitude_m
        );
        let on_pad = self.flight.records.iter().all(|r| r.point.x.vr_m_s <= 0.0);
        Some(if on_pad && f.thrust_n > 0.0 {
            (
                Status::NoLiftoff,
                format!(
                    "thrust {:.1} N does not lift the {:.1} kg vehicle off the ground ({below}){}",
                    f.thrust_n,
                    self.s.x.mass_kg,
                    self.waiting_for()
                ),
            )
        } else {
            (
                Status::GroundImpact,
                format!("{below}{}", self.waiting_for()),
            )
        })
    }

    /// Integrate to `t_end`, the next phase's crossing event, or ground impact.
    fn integrate_segment(
        &mut self,
        t_end: f64,
        trigger: Option<&Trigger>,
    ) -> Result<SegmentEnd, (Status, String)> {
        let m = self.m;
        let seg = self.segment();
        if let Some(stop) = self.grounded(&seg) {
            return Err(stop);
        }
        let surface = m.env.earth.reference_radius();
        let impact = |t: f64, x: &State| seg.forces(t, x).altitude_m - m.impact_altitude_m;
        let crossing = match trigger {
            Some(Trigger::Crossing {
                quantity,
                value,
                direction,
            }) => Some((*quantity, *value, *direction)),
            _ => None,
        };
        let mu = m.env.earth.mu_m3_s2;
        // Orbit elements are computed only for the quantities that need them. A quantity that
        // wraps (time to apogee, true anomaly) is measured from the trigger value within half a
        // wrap either side, so its jump lies half a wrap away from the crossing, where it is a
        // sign change against the trigger's (natural) direction (docs/problem-format.md).
        let trigger_g = |t: f64, x: &State| match crossing {
            Some((q, v, _)) => match q.local_value(t, x, &seg.forces(t, x)) {
                Some(value) => value - v,
                None => {
                    let p = seg.point(t, x);
                    let d = q.value(&p, surface) - v;
                    match q.wrap_range(&p.orbit, mu) {
                        Some(range) => crate::quantity::wrap_half(d, range),
                        None => d,
                    }
                }
            },
            None => 1.0,
        };
        let mut events = vec![Event {
            g: &impact,
            direction: Direction::Falling,
        }];
        if let Some((_, _, direction)) = crossing {
            events.push(Event {
                g: &trigger_g,
                direction,
            });
        }
        // A terminating phase that starts on the impact altitude itself (a planned end at
        // impact) wins the tie with the impact event: the integrator takes the lowest index.
        let next_terminates = m.phases.get(self.s.phase + 1).is_some_and(|p| p.terminate);
        let impact_index = if next_terminates && events.len() == 2 {
            events.swap(0, 1);
            1
        } else {
            0
        };
        let mut settings = self.s.settings;
        settings.max_steps = self.s.steps_left;
        let interval = m.output_interval_s;
        let mut rows: Vec<Point> = Vec::new();
        // Between output samples the peaks are still taken at every step.
        let mut peaks = self.flight.peaks;
        let max_rows = MAX_OUTPUT_ROWS.saturating_sub(self.flight.records.len());
        let mut next_sample = self.s.t;
        if let Some(dt) = interval {
            next_sample = (self.s.t / dt).floor() * dt + dt;
        }
        let mut last_step = None;
        let result = integrators::integrate(
            &seg,
            self.s.t,
            &self.s.x,
            t_end,
            &settings,
            &events,
            &mut |step| {
                last_step = Some(*step);
                match interval {
                    None => rows.push(seg.point(step.t1, &step.x1)),
                    Some(dt) => {
                        peaks.add(step.t1, &step.x1, &seg.forces(step.t1, &step.x1));
                        while next_sample < step.t1 && rows.len() < max_rows {
                            rows.push(seg.point(next_sample, &step.state_at(next_sample)));
                            next_sample += dt;
                        }
                    }
                }
            },
        );
        if rows.len() >= max_rows && interval.is_some() {
            self.flight.peaks = peaks;
            for p in rows {
                self.record(p);
            }
            return Err((
                Status::StepLimit,
                format!(
                    "more than {MAX_OUTPUT_ROWS} output rows (output.interval_s = {} s){}",
                    interval.unwrap_or_default(),
                    self.waiting_for()
                ),
            ));
        }
        let t0 = self.s.t;
        let outcome = match result {
            Ok(o) => o,
            Err(e) => {
                self.flight.peaks = peaks;
                for p in rows {
                    self.record(p);
                }
                let status = match &e {
                    IntegrationError::NonFinite { .. } | IntegrationError::InvalidSettings(_) => {
                        Status::NonFinite
                    }
                    IntegrationError::MaxSteps { .. } => Status::StepLimit,
                    IntegrationError::StepSizeTooSmall { .. } => Status::StepSizeTooSmall,
                };
                if let Some((t, x)) = e.last_good() {
                    self.s.t = t;
                    self.s.x = x;
                }
                return Err((status, format!("{e}{}", self.waiting_for())));
            }
        };
        // A trigger that fired where its function jumped through zero is a missed event.
        let missed = match (outcome.stop, last_step, crossing) {
            (Stop::Event { index }, Some(step), Some((q, v, _))) if index != impact_index => {
                let g = |t: f64| trigger_g(t, &step.state_at(t));
                jump_at(&g, outcome.t, settings.event_time_tol_s, v).map(|jump| {
                    format!(
                        "{} jumped across {v} at t = {:.6} s (a step of {jump:.6e} in the event function) instead of crossing it{}: the event is missed, not fired there",
                        q.name(),
                        outcome.t,
                        self.waiting_for()
                    )
                })
            }
            _ => None,
        };
        if interval.is_some() && rows.last().is_none_or(|p| p.t < outcome.t) {
            rows.push(seg.point(outcome.t, &outcome.x));
        }
        self.flight.peaks = peaks;
        for p in rows {
            self.record(p);
        }
        self.s.steps_left = self.s.steps_left.saturating_sub(outcome.steps);
        self.s.t = outcome.t;
        self.s.x = outcome.x;
        for (k, s) in self.s.stages.iter_mut().enumerate() {
            if s.burning {
                let engine = &m.vehicle.stages[k].engine;
                let tb1 = s.burn_time_s + (self.s.t - t0);
                s.used_kg += engine.propellant_burned(tb1, s.throttle)
                    - engine.propellant_burned(s.burn_time_s, s.throttle);
                s.burn_time_s = tb1;
            }
        }
        Ok(match outcome.stop {
            Stop::EndTime => SegmentEnd::Time,
            Stop::Event { index } if index == impact_index => SegmentEnd::Impact,
            Stop::Event { .. } => match missed {
                Some(reason) => return Err((Status::EventMissed, reason)),
                None => SegmentEnd::Trigger,
            },
        })
    }

    /// Ride the rail, dV/dt = T/m - D/m - g (sin g_rail + Cf cos g_rail), then hand over
    /// (docs/physics.md §3).
    fn fly_rail(&mut self, rail: Rail) -> Result<(), (Status, String)> {
        let m = self.m;
        let seg = self.segment();
        let env = &m.env;
        let x0 = self.s.x;
        let (s_el, c_el) = rail.elevation_rad.sin_cos();
        let geo = seg.frame().geometry(x0.nu_rad);
        let h0 = env.altitude(x0.r_m, &geo);
        let g = -env.earth.gravity(x0.r_m, geo.sin_lat, geo.cos_lat).0;
        // Rail state: [speed along the rail, distance along it, mass].
        let rhs = |t: f64, y: &[f64; 3]| -> [f64; 3] {
            let h = h0 + y[1] * s_el;
            let air = env.atmosphere.at(h);
            let q = 0.5 * air.density_kg_m3 * y[0] * y[0];
            let mach = y[0] / air.speed_of_sound_m_s.max(1e-9);
            let drag = seg.aero.map_or(0.0, |a| a.forces(q, mach, 0.0, y[2]).0);
            let (mut thrust, mut mdot) = (0.0, 0.0);
            for b in &seg.engines {
                thrust += b.engine.thrust(b.burn_time(t), b.throttle, air.pressure_pa);
                mdot += b.engine.mass_flow(b.burn_time(t)) * b.throttle;
            }
            let accel = (thrust - drag) / y[2] - g * (s_el + rail.friction_coefficient * c_el);
            // Held on the rail until thrust overcomes gravity and friction.
            let accel = if y[0] <= 0.0 { accel.max(0.0) } else { accel };
            [accel, y[0], -mdot]
        };
        let end = |_: f64, y: &[f64; 3]| y[1] - rail.length_m;
        let events = [Event {
            g: &end,
            direction: Direction::Rising,
        }];
        let out = integrators::integrate(
            &rhs,
            0.0,
            &[0.0, 0.0, x0.mass_kg],
            m.max_time_s,
            &self.s.settings,
            &events,
            &mut |_| {},
        )
        .map_err(|e| (Status::NonFinite, format!("on the rail: {e}")))?;
        if !matches!(out.stop, Stop::Event { .. }) {
            return Err((
                Status::TimeLimit,
                format!(
                    "the vehicle did not leave the rail within {} s",
                    m.max_time_s
                ),
            ));
        }
        let [v, _, mass] = out.x;
        let r = x0.r_m + rail.length_m * s_el;
        // Rail exit state (docs/physics.md §3): Vr = V sin g, Vv = V cos g, nu = l cos g / r.
        let nu = if env.earth.is_flat() {
            rail.length_m * c_el / env.earth.reference_radius()
        } else {
            rail.length_m * c_el / r
        };
        self.s.x = State {
            vr_m_s: v * s_el,
            vv_m_s: v * c_el + env.earth.rotation_rad_s * r * env.plane.cos_inclination(),
            r_m: r,
            nu_rad: x0.nu_rad + nu,
            mass_kg: mass,
        };
        let dt = out.t;
        self.s.t = dt;
        for (k, s) in self.s.stages.iter_mut().enumerate() {
            if s.burning {
                let engine = &m.vehicle.stages[k].engine;
                s.used_kg += engine.propellant_burned(dt, s.throttle);
                s.burn_time_s = dt;
            }
        }
        self.event("rail_exit".into());
        let p = self.segment().point(self.s.t, &self.s.x);
        self.record(p);
        Ok(())
    }
}

/// The jump of `g` at its located root `t` (within `tol` of it), or `None` where `g` crosses
/// zero continuously. Symmetric differences over two widths, d1 and d1/16, both far wider than
/// the root's bracket: a continuous g gives a difference 16 times smaller over the narrower
/// one (its slope times the width), a jump the same difference (the jump) over both.
pub(crate) fn jump_at(g: &dyn Fn(f64) -> f64, t: f64, tol: f64, value: f64) -> Option<f64> {
    let d1 = (256.0 * tol).max(1e-7 * t.abs().max(1.0));
    let d2 = d1 / 16.0;
    let (a1, b1) = (g(t - d1), g(t + d1));
    let (a2, b2) = (g(t - d2), g(t + d2));
    let (w1, w2) = ((b1 - a1).abs(), (b2 - a2).abs());
    // Differences at the rounding level of g say nothing either way.
    let noise = 1e-10 * (value.abs() + a1.abs() + b1.abs());
    (w2 > 0.5 * w1 && w2 > noise && a2.is_finite() && b2.is_finite()).then_some(b2 - a2)
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum EndKind {
    Next,
    Burnout(usize),
    TimeLimit,
    /// The phase's `max_duration_s`.
    PhaseLimit(f64),
    /// A coast's limit, from the orbital period (s).
    Coast(f64),
}

/// Most rows a flight sampled at `output.interval_s` may write.
pub const MAX_OUTPUT_ROWS: usize = 1_000_000;

/// How long a coast may wait for a crossing, in orbital periods.
const COAST_PERIODS: f64 = 1.05;

enum SegmentEnd {
    Time,
    Trigger,
    Impact,
}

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
    }
}

#[cfg(test)]
mod tests {
    use super::jump_at;

    #[test]
    fn jump_at_tells_a_jump_from_a_steep_crossing() {
        // A smooth crossing, however steep, and a step of 5 located within 1e-9 s of it.
        assert_eq!(jump_at(&|t: f64| 1e6 * (t - 10.0), 10.0, 1e-9, 0.0), None);
        assert_eq!(
            jump_at(&|t: f64| (t - 10.0).sin(), 10.0 + 4e-10, 1e-9, 0.0),
            None
        );
        let step = |t: f64| if t < 10.0 { -2.0 } else { 3.0 };
        assert_eq!(jump_at(&step, 10.0 + 4e-10, 1e-9, 100.0), Some(5.0));
    }
}
