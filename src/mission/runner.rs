//! The flight runner: phase after phase, in segments integrated to their end (a time, a
//! burnout, a crossing that starts the next phase or fires a side event, or ground impact), with
//! the actions and the checks for a vehicle that stays on the ground (held on the pad until its
//! thrust exceeds its weight).

use super::{
    describe, AeroChoice, EventRecord, Flight, Keep, Mission, Peaks, Record, Resume, Status,
    Trigger, MAX_OUTPUT_ROWS,
};
use crate::dynamics::{Burning, Point, Segment, State};
use crate::integrators::{
    self, Direction, Event, IntegrationError, Method, Settings, Step, Steps, Stop, System,
};
use crate::quantity::Quantity;
use crate::steering::Steering;

/// Per-stage bookkeeping during a flight.
#[derive(Debug, Clone, Copy)]
pub(super) struct StageState {
    pub(super) attached: bool,
    pub(super) burning: bool,
    pub(super) throttle: f64,
    pub(super) burn_time_s: f64,
    pub(super) used_kg: f64,
}

/// Where a flight is: everything the runner carries from step to step besides its output.
#[derive(Debug, Clone)]
pub(super) struct RunState {
    pub(super) t: f64,
    pub(super) x: State,
    pub(super) stages: Vec<StageState>,
    pub(super) masses_attached: Vec<bool>,
    pub(super) steering: Steering,
    pub(super) steering_start_s: f64,
    pub(super) aero: AeroChoice,
    pub(super) settings: Settings,
    pub(super) phase: usize,
    pub(super) phase_start_s: f64,
    pub(super) steps_left: usize,
    /// Held on the pad with engines lit since this time (s): thrust has not yet exceeded weight.
    pub(super) held_since_s: Option<f64>,
    /// Which side events have fired.
    pub(super) side_fired: Vec<bool>,
    /// Integrations so far (the rail, pad holds, segments): the next one's index in a step log.
    pub(super) integrations: usize,
    /// The step error control proposed last (s), and the first step of the next integration
    /// when it goes on from a kink where the last one ended.
    pub(super) last_step_s: f64,
    pub(super) first_step_s: Option<f64>,
    /// Some sample so far climbed (Vr > 0).
    pub(super) climbed: bool,
}

/// What a flight does with its integrations' Dormand-Prince step grids.
pub(super) enum StepLog<'a> {
    /// Nothing: error control chooses them.
    Off,
    /// Error control chooses them, and they are kept, integration by integration.
    Record(Vec<Vec<f64>>),
    /// Integration k replays integration k's grid of this log (error control past the log's end).
    Replay(&'a [Vec<f64>]),
}

/// The step grid of one integration, from the flight's [`StepLog`].
pub(super) enum IntegrationSteps<'a> {
    Controlled,
    Record(Vec<f64>),
    Replay(&'a [f64]),
}

impl IntegrationSteps<'_> {
    /// The integrator's view of them.
    pub(super) fn steps(&mut self) -> Steps<'_> {
        match self {
            Self::Controlled => Steps::Controlled,
            Self::Record(sizes) => Steps::Record(sizes),
            Self::Replay(sizes) => Steps::Replay(sizes),
        }
    }
}

pub(super) struct Runner<'m> {
    pub(super) m: &'m Mission,
    pub(super) s: RunState,
    pub(super) flight: Flight,
    /// Filled when recording: the state just before each phase (after the first) starts.
    pub(super) resumes: Option<Vec<Resume>>,
    pub(super) log: StepLog<'m>,
    /// A segment's samples before they are recorded, when it samples at an interval or on a
    /// path grid (kept from segment to segment); a flight recording every step records it as
    /// it is taken.
    rows: Vec<Point>,
    /// Beside a flight recording every step, its records at an output interval.
    pub(super) output: Option<Sampling>,
    /// Which samples become records ([`Mission::keep`]; all, for a recording flight).
    keep: Keep,
    /// Samples taken so far, kept as records or not.
    taken: usize,
}

/// What a flight sampled at interval `dt` (`Mission::output_interval_s`) records, taken beside
/// a flight that records every step: the two take the same steps and events, so these are that
/// flight's records, downrange and peaks, taken in the order it takes them.
pub(super) struct Sampling {
    dt: f64,
    flight: Flight,
    rows: Vec<Point>,
    /// False once it outgrew [`MAX_OUTPUT_ROWS`], which fails a sampled flight.
    whole: bool,
}

impl Sampling {
    /// The sampled flight, with what it shares with `every_step` (its end, events, propellant),
    /// if it followed that whole flight to its completion.
    pub(super) fn finish(mut self, every_step: &Flight) -> Option<Flight> {
        super::buffers::give_points(std::mem::take(&mut self.rows));
        if !self.whole || every_step.status != Status::Completed {
            super::buffers::recycle_sampled(self.flight);
            return None;
        }
        let f = &mut self.flight;
        f.status = every_step.status;
        f.reason.clone_from(&every_step.reason);
        f.events.clone_from(&every_step.events);
        f.propellant_used_kg = every_step.propellant_used_kg;
        f.step_error = every_step.step_error;
        Some(self.flight)
    }
}

impl<'m> Runner<'m> {
    /// A runner at launch; a recording one keeps resume points and step grids. Its buffers
    /// hold `rows` records before they grow.
    pub(super) fn new(m: &'m Mission, log: StepLog<'m>, rows: usize) -> Runner<'m> {
        let record = matches!(log, StepLog::Record(_));
        let keep = if record { Keep::All } else { m.keep };
        let (records, downrange_m) = match keep {
            Keep::All => super::buffers::records(rows),
            // Two a phase: fresh, small buffers (a spare's megabytes would go untouched).
            Keep::Ends => {
                let rows = 2 * m.phases.len() + 1;
                (Vec::with_capacity(rows), Vec::with_capacity(rows))
            }
        };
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
                held_since_s: None,
                side_fired: vec![false; m.side_events.len()],
                integrations: 0,
                last_step_s: 0.0,
                first_step_s: None,
                climbed: false,
            },
            flight: launched(records, downrange_m),
            resumes: record.then(Vec::new),
            log,
            rows: super::buffers::points(rows),
            output: None,
            keep,
            taken: 0,
        }
    }

    /// Records the flight also as sampled at `dt` ([`Sampling`]), in buffers for `rows`. Only
    /// a flight that records every step (no output interval, no path grid) can.
    pub(super) fn sample_also(&mut self, dt: f64, rows: usize) {
        debug_assert!(self.m.output_interval_s.is_none() && self.m.path_grid.is_none());
        let (records, downrange_m) = super::buffers::sampled(rows);
        self.output = Some(Sampling {
            dt,
            flight: launched(records, downrange_m),
            rows: super::buffers::points(0),
            whole: true,
        });
    }

    /// The step grid of the next integration, which this counts.
    pub(super) fn next_steps(&mut self) -> IntegrationSteps<'m> {
        let k = self.s.integrations;
        self.s.integrations += 1;
        match &self.log {
            StepLog::Off => IntegrationSteps::Controlled,
            StepLog::Record(_) => IntegrationSteps::Record(Vec::new()),
            StepLog::Replay(log) => match log.get(k) {
                Some(sizes) => IntegrationSteps::Replay(sizes),
                None => IntegrationSteps::Controlled,
            },
        }
    }

    /// Keeps a recording integration's step grid (integrations run one after another, so the
    /// k-th kept is integration k).
    pub(super) fn keep_steps(&mut self, steps: IntegrationSteps<'_>) {
        if let (StepLog::Record(log), IntegrationSteps::Record(sizes)) = (&mut self.log, steps) {
            log.push(sizes);
        }
    }

    pub(super) fn finish(mut self) -> Flight {
        super::buffers::give_points(std::mem::take(&mut self.rows));
        self.flight.propellant_used_kg = self.s.stages.iter().map(|s| s.used_kg).sum();
        if let (Status::Completed, Some(t0)) = (self.flight.status, self.s.held_since_s) {
            self.flight.status = Status::NoLiftoff;
            self.flight.reason = format!(
                "the flight ended at t = {:.3} s still on the pad: the thrust has not exceeded the weight since t = {t0:.3} s ({:.1} kg of propellant burned there)",
                self.s.t, self.flight.propellant_used_kg
            );
        }
        self.flight
    }

    pub(super) fn segment(&self) -> Segment<'_> {
        segment(self.m, &self.s, self.keep)
    }

    pub(super) fn record(&mut self, p: Point) {
        if let Some(o) = &mut self.output {
            record(&mut o.flight, self.s.phase, p.clone(), Keep::All);
        }
        self.s.climbed |= p.x.vr_m_s > 0.0;
        record(&mut self.flight, self.s.phase, p, self.keep);
        self.taken += 1;
    }

    pub(super) fn event(&mut self, name: String) {
        self.flight.events.push(EventRecord {
            name,
            time_s: self.s.t,
        });
    }

    /// Keeps a resume point here (when recording): before phase `phase` starts, or at a kink
    /// inside it.
    fn keep_resume(&mut self, phase: usize, kink: bool) {
        if let Some(resumes) = &mut self.resumes {
            resumes.push(Resume {
                phase,
                kink,
                state: self.s.clone(),
                records: self.taken,
                events: self.flight.events.len(),
                peaks: self.flight.peaks,
            });
        }
    }

    /// Takes up `nominal`'s flight at its resume point `from`.
    pub(super) fn restore(&mut self, nominal: &Flight, from: &Resume) {
        self.s = from.state.clone();
        let (records, downrange) = (
            &nominal.records[..from.records],
            &nominal.downrange_m[..from.records],
        );
        match self.keep {
            Keep::All => {
                self.flight.records.extend_from_slice(records);
                self.flight.downrange_m.extend_from_slice(downrange);
            }
            // The records that flight would keep: each phase's first and last.
            Keep::Ends => {
                for (i, r) in records.iter().enumerate() {
                    let first = i == 0 || records[i - 1].phase != r.phase;
                    let last = records.get(i + 1).is_none_or(|n| n.phase != r.phase);
                    if first || last {
                        self.flight.records.push(r.clone());
                        self.flight.downrange_m.push(downrange[i]);
                    }
                }
            }
        }
        self.taken = from.records;
        self.flight.events = nominal.events[..from.events].to_vec();
        self.flight.peaks = from.peaks;
        if self.keep == Keep::All {
            self.flight.tapered = nominal
                .tapered
                .iter()
                .copied()
                .filter(|&(i, _)| i < from.records)
                .collect();
        }
        let started = from.phase + usize::from(from.kink);
        self.flight.phase_start_delta_v_m_s = nominal.phase_start_delta_v_m_s[..started].to_vec();
    }

    /// Apply phase `i`'s actions and settings at the current time.
    pub(super) fn start_phase(&mut self, i: usize) {
        if i > 0 {
            self.keep_resume(i, false);
        }
        let m = self.m;
        let phase = &m.phases[i];
        self.s.phase = i;
        self.s.phase_start_s = self.s.t;
        self.apply(&phase.actions);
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
        self.flight
            .phase_start_delta_v_m_s
            .push(self.flight.peaks.delta_v_m_s);
        if let Some(o) = &mut self.output {
            let f = &mut o.flight;
            f.phase_start_delta_v_m_s.push(f.peaks.delta_v_m_s);
        }
        let p = self.segment().point(self.s.t, &self.s.x);
        self.record(p);
    }

    /// A phase's or side event's actions, in order: jettison, cut-off, ignite, throttle.
    fn apply(&mut self, a: &crate::mission::Actions) {
        let m = self.m;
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
    }

    pub(super) fn stop(&mut self, status: Status, reason: String) {
        self.flight.status = status;
        self.flight.reason = reason;
    }

    pub(super) fn waiting_for(&self) -> String {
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

    pub(super) fn fly(&mut self) {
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

    /// Fly phase after phase until the flight ends, firing side events on the way.
    pub(super) fn fly_phases(&mut self) {
        let m = self.m;
        loop {
            let next = m.phases.get(self.s.phase + 1);
            // What this segment waits for: the next phase's start, then the side events not yet
            // fired, in file order (at the same instant the first listed goes first).
            let mut watch: Vec<(Source, &Trigger)> = Vec::new();
            if let Some(p) = next {
                watch.extend(p.start.alternatives().iter().map(|t| (Source::Phase, t)));
            }
            for (i, e) in m.side_events.iter().enumerate() {
                if !self.s.side_fired[i] {
                    watch.extend(
                        e.trigger
                            .alternatives()
                            .iter()
                            .map(|t| (Source::Side(i), t)),
                    );
                }
            }
            // Time-like ends of this segment: time triggers, burnouts, the time limit.
            let mut t_end = m.max_time_s;
            let mut end_kind = EndKind::TimeLimit;
            let mut phase_can_start = next.is_none();
            for &(source, trigger) in &watch {
                let at = match trigger {
                    Trigger::Time(t) => Some(t.max(self.s.t)),
                    Trigger::Elapsed(dt) => Some((self.s.phase_start_s + dt).max(self.s.t)),
                    Trigger::Burnout(k) if !self.s.stages[*k].burning => {
                        let s = &self.s.stages[*k];
                        // Burned out already: it fires now; else it can never come.
                        (s.used_kg >= m.vehicle.stages[*k].propellant_mass_kg).then_some(self.s.t)
                    }
                    _ => None,
                };
                let can_come = at.is_some()
                    || !matches!(trigger, Trigger::Burnout(k) if !self.s.stages[*k].burning);
                if source == Source::Phase && can_come {
                    phase_can_start = true;
                }
                if let Some(at) = at.filter(|&at| at < t_end) {
                    (t_end, end_kind) = (at, EndKind::Next(source));
                }
            }
            if !phase_can_start {
                let stages: Vec<&str> = watch
                    .iter()
                    .filter_map(|(source, t)| match (source, t) {
                        (Source::Phase, Trigger::Burnout(k)) => {
                            Some(m.vehicle.stages[*k].name.as_str())
                        }
                        _ => None,
                    })
                    .collect();
                let reason = format!(
                    "stage '{}' is not burning, so its burnout can never happen{}",
                    stages.join("', '"),
                    self.waiting_for()
                );
                return self.stop(Status::EventUnreachable, reason);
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
            // (Time and the integrated downrange angle grow without bound: no period limits them.)
            let periodic = next.is_some_and(|p| {
                p.start.alternatives().iter().all(|t| {
                    matches!(t, Trigger::Crossing { quantity, .. }
                        if !matches!(quantity, Quantity::Time | Quantity::DownrangeAngle))
                })
            });
            if coasting && periodic {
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
            // An adaptive integration ends at the next kink of the steering, to resume there.
            if m.split_at_kinks && matches!(self.s.settings.method, Method::DormandPrince { .. }) {
                let kinks = self
                    .s
                    .steering
                    .kinks_between(self.s.steering_start_s, self.s.t, t_end);
                if let Some(&kink) = kinks.first() {
                    (t_end, end_kind) = (kink, EndKind::Kink);
                }
            }
            if let EndKind::Next(source) = end_kind {
                if t_end == self.s.t {
                    if self.fire(source) {
                        return;
                    }
                    continue;
                }
            }
            let crossings: Vec<Crossing> = watch
                .iter()
                .filter_map(|&(source, t)| match t {
                    Trigger::Crossing {
                        quantity,
                        value,
                        direction,
                    } => Some(Crossing {
                        source,
                        quantity: *quantity,
                        value: *value,
                        direction: *direction,
                    }),
                    _ => None,
                })
                .collect();
            match self.integrate_segment(t_end, &crossings) {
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
                Ok(SegmentEnd::Trigger(source)) => {
                    if self.fire(source) {
                        return;
                    }
                    continue;
                }
                Ok(SegmentEnd::Time) => match end_kind {
                    EndKind::Next(source) => {
                        if self.fire(source) {
                            return;
                        }
                        continue;
                    }
                    EndKind::Burnout(k) => {
                        self.burnout(k);
                        let starts_next = next
                            .is_some_and(|p| p.start.alternatives().contains(&Trigger::Burnout(k)));
                        if starts_next {
                            self.advance();
                        }
                    }
                    EndKind::Kink => {
                        self.s.first_step_s = Some(self.s.last_step_s);
                        self.keep_resume(self.s.phase, true);
                        continue;
                    }
                    EndKind::TimeLimit => {
                        let reason = format!(
                            "reached the time limit of {} s{}{}",
                            m.max_time_s,
                            self.held_note(),
                            self.waiting_for()
                        );
                        return self.stop(Status::TimeLimit, reason);
                    }
                    EndKind::PhaseLimit(d) => {
                        let reason = format!(
                            "the phase ran its max_duration_s of {d} s{}{}",
                            self.held_note(),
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

    /// Start the next phase or fire a side event; true when the flight has ended.
    fn fire(&mut self, source: Source) -> bool {
        match source {
            Source::Phase => self.advance(),
            Source::Side(i) => {
                self.s.side_fired[i] = true;
                let e = &self.m.side_events[i];
                self.apply(&e.actions);
                self.event(e.name.clone());
                let p = self.segment().point(self.s.t, &self.s.x);
                self.record(p);
            }
        }
        self.flight.status != Status::Completed || self.m.phases[self.s.phase].terminate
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
        crate::orbit::period(mu, crate::orbit::shape(mu, x.r_m, x.vr_m_s, x.vv_m_s).a_m)
    }

    /// On or below the impact altitude, a vehicle that neither rises nor accelerates upward stays
    /// there: on the pad with engines lit it is held down until the thrust exceeds the weight;
    /// otherwise it has hit the ground, or its engines stopped before it ever lifted off.
    fn grounded(&self, seg: &Segment) -> Ground {
        let f = seg.forces(self.s.t, &self.s.x);
        if f.altitude_m > self.m.impact_altitude_m || self.s.x.vr_m_s > 0.0 {
            return Ground::Free;
        }
        if seg.rhs(self.s.t, &self.s.x).vr_m_s > 0.0 {
            return Ground::Free;
        }
        // On the pad: at rest on the turning earth (Vv = omega r cos i), never having climbed.
        let env = &self.m.env;
        let x = &self.s.x;
        let pad_speed = env.earth.rotation_rad_s * x.r_m * env.plane.cos_inclination();
        let at_rest = x.vr_m_s == 0.0 && (x.vv_m_s - pad_speed).abs() <= 1e-6;
        let on_pad = at_rest && !self.s.climbed;
        if on_pad && f.thrust_n > 0.0 {
            return Ground::Hold;
        }
        let below = format!(
            "at t = {:.3} s the vehicle is at {:.3} m, on or below its impact altitude {} m, and does not climb",
            self.s.t, f.altitude_m, self.m.impact_altitude_m
        );
        Ground::Stop(match self.s.held_since_s {
            Some(t0) => (
                Status::NoLiftoff,
                format!(
                    "the engines stopped at t = {:.3} s with the vehicle still on the pad: the thrust never exceeded the {:.1} kg vehicle's weight after ignition at t = {t0:.3} s{}",
                    self.s.t,
                    self.s.x.mass_kg,
                    self.waiting_for()
                ),
            ),
            None => (Status::GroundImpact, format!("{below}{}", self.waiting_for())),
        })
    }

    /// ", the vehicle held on the pad since ignition at t0 (its thrust never above its
    /// weight)", while it is; else nothing.
    fn held_note(&self) -> String {
        self.s.held_since_s.map_or_else(String::new, |t0| {
            format!(
                ", the {:.1} kg vehicle held on the pad since ignition at t = {t0:.3} s (its thrust never above its weight)",
                self.s.x.mass_kg
            )
        })
    }

    /// Hold the vehicle on the pad, burning propellant, until its thrust exceeds its weight
    /// (the vertical acceleration turns positive) or `t_end`. Only the mass and the pad's
    /// motion with the earth change. True when it lifted off.
    fn hold_on_pad(&mut self, t_end: f64) -> Result<bool, (Status, String)> {
        let mut steps = self.next_steps();
        let (t0, x0) = (self.s.t, self.s.x);
        let seg = self.segment();
        // The pad moves with the earth along the flight plane; over an oblate earth the surface
        // under it rises and falls with latitude, and the held vehicle with it: its altitude is
        // kept, and its speed is the pad's at its radius, omega r cos i (on a sphere, x0's radius
        // and speed to the bit).
        let earth = &self.m.env.earth;
        let surface = |nu: f64| earth.surface_radius_from_sin(seg.frame().geometry(nu).sin_lat);
        let surface0 = surface(x0.nu_rad);
        let held = |y: &[f64; 2]| {
            let r_m = x0.r_m + (surface(y[1]) - surface0);
            State {
                r_m,
                vr_m_s: 0.0,
                vv_m_s: x0.vv_m_s * (r_m / x0.r_m),
                mass_kg: y[0],
                nu_rad: y[1],
            }
        };
        let rhs = |t: f64, y: &[f64; 2]| {
            let d = seg.rhs(t, &held(y));
            [d.mass_kg, d.nu_rad]
        };
        let climb = |t: f64, y: &[f64; 2]| seg.rhs(t, &held(y)).vr_m_s;
        let events = [Event {
            g: &climb,
            direction: Direction::Rising,
            from_zero: false,
        }];
        let mut settings = self.s.settings;
        settings.max_steps = self.s.steps_left;
        let out = integrators::integrate_steps(
            &rhs,
            t0,
            &[x0.mass_kg, x0.nu_rad],
            t_end,
            &settings,
            steps.steps(),
            &seg.breaks(t0, t_end),
            &events,
            &mut |_| {},
        );
        let out = match out {
            Ok(out) => out,
            Err(e) => {
                let reason = format!("held on the pad: {e}{}", self.waiting_for());
                return Err((failure_status(&e), reason));
            }
        };
        let x1 = held(&out.x);
        let p = seg.point(out.t, &x1);
        drop(seg);
        self.keep_steps(steps);
        self.s.held_since_s.get_or_insert(t0);
        self.s.steps_left = self.s.steps_left.saturating_sub(out.steps);
        self.flight.step_error = self.flight.step_error.max(out.error);
        self.s.t = out.t;
        self.s.x = x1;
        self.burn_stages(t0);
        let lifted = matches!(out.stop, Stop::Event { .. });
        if lifted {
            self.s.held_since_s = None;
            self.event("liftoff".into());
        }
        self.record(p);
        Ok(lifted)
    }

    /// Propellant bookkeeping of the burning stages from `t0` to now.
    fn burn_stages(&mut self, t0: f64) {
        let dt = self.s.t - t0;
        for (k, s) in self.s.stages.iter_mut().enumerate() {
            if s.burning {
                let engine = &self.m.vehicle.stages[k].engine;
                let tb1 = s.burn_time_s + dt;
                s.used_kg += engine.propellant_burned(tb1, s.throttle)
                    - engine.propellant_burned(s.burn_time_s, s.throttle);
                s.burn_time_s = tb1;
            }
        }
    }

    /// Integrate to `t_end`, the first of the `crossings`, or ground impact.
    fn integrate_segment(
        &mut self,
        t_end: f64,
        crossings: &[Crossing],
    ) -> Result<SegmentEnd, (Status, String)> {
        let m = self.m;
        let (t0, x0) = (self.s.t, self.s.x);
        let f0 = self.segment().forces(t0, &x0);
        self.flight.peaks.restart_thrust(t0, &x0, &f0);
        if let Some(o) = &mut self.output {
            o.flight.peaks.restart_thrust(t0, &x0, &f0);
        }
        let ground = self.grounded(&self.segment());
        match ground {
            Ground::Free => {}
            Ground::Stop(stop) => return Err(stop),
            Ground::Hold => {
                if !self.hold_on_pad(t_end)? {
                    return Ok(SegmentEnd::Time);
                }
            }
        }
        let mut steps = self.next_steps();
        let first_step = self.s.first_step_s.take();
        let mut rows = std::mem::take(&mut self.rows);
        // (After a hold on the pad, the segment's engines are timed from the lift-off.)
        let seg = segment(m, &self.s, self.keep);
        let surface = m.env.earth.reference_radius();
        let impact =
            |t: f64, x: &State| seg.with_forces(t, x, |f| f.altitude_m) - m.impact_altitude_m;
        let mu = m.env.earth.mu_m3_s2;
        // Orbit elements are computed only for the quantities that need them. A quantity that
        // wraps (time to apogee, true anomaly) is measured from the trigger value within half a
        // wrap either side, so its jump lies half a wrap away from the crossing, where it is a
        // sign change against the trigger's (natural) direction (docs/problem-format.md).
        let seg_ref = &seg;
        let crossing_g = |c: &Crossing| {
            let (q, v) = (c.quantity, c.value);
            move |t: f64, x: &State| match seg_ref.with_forces(t, x, |f| q.local_value(t, x, f)) {
                Some(value) => value - v,
                None => {
                    // An orbit element: of the state alone.
                    let p = seg_ref.eom_point(t, x);
                    let d = q.value(&p, surface) - v;
                    match q.wrap_range(&p, mu) {
                        Some(range) => crate::quantity::wrap_half(d, range),
                        None => d,
                    }
                }
            }
        };
        let gs: Vec<_> = crossings.iter().map(crossing_g).collect();
        // Events in order (the integrator takes the lowest index of a tie): impact, then the
        // crossings as listed; a terminating phase that starts on the impact altitude itself (a
        // planned end at impact) wins the tie with the impact event, so its crossings go first.
        let next_terminates = m.phases.get(self.s.phase + 1).is_some_and(|p| p.terminate);
        let mut order: Vec<Option<usize>> = Vec::new();
        let phase_crossings = crossings
            .iter()
            .take_while(|c| c.source == Source::Phase)
            .count();
        if next_terminates {
            order.extend((0..phase_crossings).map(Some));
            order.push(None);
        } else {
            order.push(None);
            order.extend((0..phase_crossings).map(Some));
        }
        order.extend((phase_crossings..crossings.len()).map(Some));
        let events: Vec<Event<'_, State>> = order
            .iter()
            .map(|o| match o {
                None => Event {
                    g: &impact as &dyn Fn(f64, &State) -> f64,
                    direction: Direction::Falling,
                    from_zero: true,
                },
                Some(j) => Event {
                    g: &gs[*j] as &dyn Fn(f64, &State) -> f64,
                    direction: crossings[*j].direction,
                    from_zero: false,
                },
            })
            .collect();
        let mut settings = self.s.settings;
        settings.first_step_s = first_step;
        settings.max_steps = self.s.steps_left;
        // Samples every `interval` (and at the segment's end), or at every step: the path grid's
        // at t0 + k dt from the segment's start t0, the output's at multiples of dt.
        let t0 = self.s.t;
        let (interval, grid) = match (&m.path_grid, m.output_interval_s) {
            (Some(g), _) if g.phases.get(self.s.phase) == Some(&true) => (Some(g.step_s), true),
            (Some(_), _) => (Some(f64::INFINITY), true),
            (None, Some(dt)) => (Some(dt), false),
            (None, None) => (None, false),
        };
        let mut sampler = interval.map(|dt| Sampler::new(dt, grid, t0));
        rows.clear();
        let max_rows = MAX_OUTPUT_ROWS.saturating_sub(self.taken);
        let mut last_step = None;
        // Every step is recorded as it is taken; samples wait for the segment's end, and between
        // them the peaks are still taken at every step. A sampling beside every step does as
        // that flight would.
        let (phase, keep) = (self.s.phase, self.keep);
        let (mut taken, mut climbed) = (0, false);
        let flight = &mut self.flight;
        let mut output = self.output.as_mut().filter(|o| o.whole);
        let output_rows = output.as_ref().map_or(0, |o| {
            MAX_OUTPUT_ROWS.saturating_sub(o.flight.records.len())
        });
        let mut output_sampler = output.as_ref().map(|o| Sampler::new(o.dt, false, t0));
        if let Some(o) = output.as_mut() {
            o.rows.clear();
        }
        let result = integrators::integrate_steps(
            &seg,
            self.s.t,
            &self.s.x,
            t_end,
            &settings,
            steps.steps(),
            &seg.breaks(self.s.t, t_end),
            &events,
            &mut |step| {
                last_step = Some(*step);
                match sampler.as_mut() {
                    None => {
                        if taken < max_rows {
                            climbed |= step.x1.vr_m_s > 0.0;
                            record(flight, phase, seg.point(step.t1, &step.x1), keep);
                            taken += 1;
                        }
                        if let (Some(o), Some(beside)) = (output.as_mut(), output_sampler.as_mut())
                        {
                            let f = &mut o.flight;
                            beside.step(&seg, step, &mut f.peaks, &mut o.rows, output_rows);
                        }
                    }
                    Some(sampler) => {
                        sampler.step(&seg, step, &mut flight.peaks, &mut rows, max_rows)
                    }
                }
            },
        );
        self.taken += taken;
        if rows.len().max(taken) >= max_rows {
            for p in rows {
                self.record(p);
            }
            return Err((
                Status::StepLimit,
                format!(
                    "more than {MAX_OUTPUT_ROWS} output rows ({}){}",
                    match interval {
                        Some(dt) => format!("output.interval_s = {dt} s"),
                        None => "one per integrator step".into(),
                    },
                    self.waiting_for()
                ),
            ));
        }
        let outcome = match result {
            Ok(o) => o,
            Err(e) => {
                for p in rows {
                    self.record(p);
                }
                let status = failure_status(&e);
                if let Some((t, x)) = e.last_good() {
                    self.s.t = t;
                    self.s.x = x;
                }
                return Err((status, format!("{e}{}", self.waiting_for())));
            }
        };
        // A trigger that fired where its function jumped through zero is a missed event.
        let fired = match outcome.stop {
            Stop::Event { index } => order[index],
            Stop::EndTime => None,
        };
        let missed = match (fired, last_step) {
            (Some(j), Some(step)) => {
                let v = crossings[j].value;
                let g = |t: f64| gs[j](t, &step.state_at(t));
                jump_at(&g, outcome.t, settings.event_time_tol_s, v).map(|jump| {
                    format!(
                        "{} jumped across {v} at t = {:.6} s (a step of {jump:.6e} in the event function) instead of crossing it{}: the event is missed, not fired there",
                        crossings[j].quantity.name(),
                        outcome.t,
                        self.waiting_for()
                    )
                })
            }
            _ => None,
        };
        let tapered = match (grid && keep == Keep::All, interval, rows.last()) {
            (true, Some(dt), Some(last)) if outcome.t - last.t < dt => {
                Some((self.taken + rows.len() - 1, (outcome.t - last.t) / dt))
            }
            _ => None,
        };
        if interval.is_some() {
            close_samples(&mut rows, &seg, outcome.t, &outcome.x);
        }
        if let Some(o) = self.output.as_mut().filter(|o| o.whole) {
            // As a sampled flight: too many rows fail it; else the segment's end closes them.
            o.whole = o.rows.len() < output_rows;
            if o.whole {
                close_samples(&mut o.rows, &seg, outcome.t, &outcome.x);
            }
            for p in o.rows.drain(..) {
                record(&mut o.flight, phase, p, Keep::All);
            }
        }
        self.s.climbed |= climbed;
        self.keep_steps(steps);
        self.flight.tapered.extend(tapered);
        for p in rows.drain(..) {
            self.record(p);
        }
        self.rows = rows;
        self.s.steps_left = self.s.steps_left.saturating_sub(outcome.steps);
        self.s.last_step_s = outcome.next_step;
        self.flight.step_error = self.flight.step_error.max(outcome.error);
        self.s.t = outcome.t;
        self.s.x = outcome.x;
        self.burn_stages(t0);
        Ok(match (outcome.stop, fired) {
            (Stop::EndTime, _) => SegmentEnd::Time,
            (Stop::Event { .. }, None) => SegmentEnd::Impact,
            (Stop::Event { .. }, Some(j)) => match missed {
                Some(reason) => return Err((Status::EventMissed, reason)),
                None => SegmentEnd::Trigger(crossings[j].source),
            },
        })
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

/// Who waits for a trigger: the next phase, or side event `i`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Source {
    Phase,
    Side(usize),
}

/// A crossing the segment watches for.
struct Crossing {
    source: Source,
    quantity: Quantity,
    value: f64,
    direction: Direction,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum EndKind {
    /// A time trigger, or a burnout that has happened.
    Next(Source),
    Burnout(usize),
    TimeLimit,
    /// The phase's `max_duration_s`.
    PhaseLimit(f64),
    /// A kink of the steering ([`crate::mission::Mission::split_at_kinks`]).
    Kink,
    /// A coast's limit, from the orbital period (s).
    Coast(f64),
}

/// How long a coast may wait for a crossing, in orbital periods.
const COAST_PERIODS: f64 = 1.05;

fn failure_status<X>(e: &IntegrationError<X>) -> Status {
    match e {
        IntegrationError::NonFinite { .. } | IntegrationError::InvalidSettings(_) => {
            Status::NonFinite
        }
        IntegrationError::MaxSteps { .. } => Status::StepLimit,
        IntegrationError::StepSizeTooSmall { .. } => Status::StepSizeTooSmall,
    }
}

/// A vehicle on or below its impact altitude at the start of a segment.
enum Ground {
    /// Above it, or climbing.
    Free,
    /// On the pad with engines lit, thrust not above weight: held down.
    Hold,
    Stop((Status, String)),
}

enum SegmentEnd {
    Time,
    Trigger(Source),
    Impact,
}

/// The segment flown from state `s` of mission `m`: its burning engines, aerodynamics and
/// steering; a flight keeping its ends is flown only for its values.
fn segment<'a>(m: &'a Mission, s: &'a RunState, keep: Keep) -> Segment<'a> {
    let engines = m
        .vehicle
        .stages
        .iter()
        .zip(&s.stages)
        .filter(|(_, st)| st.burning)
        .map(|(stage, st)| Burning {
            engine: &stage.engine,
            throttle: st.throttle,
            t_start: s.t,
            burn_time_before_s: st.burn_time_s,
        })
        .collect();
    let aero = match s.aero {
        AeroChoice::Off => None,
        AeroChoice::Model(i) => Some(&m.aero[i]),
    };
    let seg = Segment::new(&m.env, aero, engines, &s.steering, s.steering_start_s);
    match keep {
        Keep::All => seg,
        Keep::Ends => seg.for_values(),
    }
}

/// Samples a segment at an interval: every `dt` from its start `t0` on a path grid, else at the
/// multiples of `dt`.
struct Sampler {
    dt: f64,
    grid: bool,
    t0: f64,
    next: f64,
    samples: f64,
}

impl Sampler {
    fn new(dt: f64, grid: bool, t0: f64) -> Sampler {
        let next = if grid {
            t0 + dt
        } else {
            (t0 / dt).floor() * dt + dt
        };
        Sampler {
            dt,
            grid,
            t0,
            next,
            samples: 1.0,
        }
    }

    /// What a sampled flight does at each step: the peaks at its end, and the samples before
    /// its end into `rows` (up to `limit` of them).
    fn step(
        &mut self,
        seg: &Segment,
        step: &Step<State>,
        peaks: &mut Peaks,
        rows: &mut Vec<Point>,
        limit: usize,
    ) {
        seg.with_forces(step.t1, &step.x1, |f| peaks.add(step.t1, &step.x1, f));
        while self.next < step.t1 && rows.len() < limit {
            rows.push(seg.point(self.next, &step.state_at(self.next)));
            if self.grid {
                self.samples += 1.0;
                self.next = self.t0 + self.samples * self.dt;
            } else {
                self.next += self.dt;
            }
        }
    }
}

/// A segment's samples closed at its end (t, x), unless the last is there.
fn close_samples(rows: &mut Vec<Point>, seg: &Segment, t: f64, x: &State) {
    if rows.last().is_none_or(|p| p.t < t) {
        rows.push(seg.point(t, x));
    }
}

/// A flight at launch, recording into `records` and `downrange_m`.
fn launched(records: Vec<Record>, downrange_m: Vec<f64>) -> Flight {
    Flight {
        status: Status::Completed,
        reason: String::new(),
        records,
        events: Vec::new(),
        downrange_m,
        propellant_used_kg: 0.0,
        peaks: Peaks::default(),
        phase_start_delta_v_m_s: Vec::new(),
        step_error: 0.0,
        tapered: Vec::new(),
    }
}

/// Records point `p` of phase `phase` in `flight`, with its downrange distance and peaks; under
/// [`Keep::Ends`] in place of the last record when that is neither its phase's first nor of
/// another phase.
fn record(flight: &mut Flight, phase: usize, p: Point, keep: Keep) {
    let dr = match (flight.records.last(), flight.downrange_m.last()) {
        (Some(prev), Some(&d)) => {
            d + 0.5 * (prev.point.x.r_m + p.x.r_m) * (p.x.nu_rad - prev.point.x.nu_rad)
        }
        _ => 0.0,
    };
    flight.peaks.add(p.t, &p.x, &p.f);
    let r = Record { phase, point: p };
    let n = flight.records.len();
    if keep == Keep::Ends
        && n >= 2
        && flight.records[n - 1].phase == phase
        && flight.records[n - 2].phase == phase
    {
        flight.records[n - 1] = r;
        flight.downrange_m[n - 1] = dr;
    } else {
        flight.records.push(r);
        flight.downrange_m.push(dr);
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
