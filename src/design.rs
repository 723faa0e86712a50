//! A design: the numbers of a built [`Mission`] an optimizer may set, each a typed edit (which
//! stage, phase, table entry or event value), applied to a copy of the mission before it flies.
//! Nothing here knows of files: `problem::optimize` builds a [`Design`] from the `[optimize]`
//! section, `optimizer::shooting` applies it.

use crate::interp::{Interp, Table1};
use crate::mission::{self, Flight, Mission, Status, Trigger};
use crate::steering::{Steering, TableVariable};
use crate::vehicle::{Engine, ThrustCurve};
use std::f64::consts::FRAC_PI_2;

/// Why a design cannot be applied to its mission.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DesignError {
    #[error("{name} = {value} is not a finite number")]
    NotFinite { name: String, value: f64 },
    #[error("{name}: {reason}")]
    Unusable { name: String, reason: String },
    #[error("a designed steering law: {0}")]
    Table(#[from] crate::interp::TableError),
}

/// How fast a pitch-over turns: over a duration, or at a rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PitchRate {
    DurationS(f64),
    DegPerS(f64),
}

/// A steering law with parameters, in the file's units; [`Law::steering`] converts it exactly as
/// a file's own law is converted, so a designed law flies as the same law written in a file would.
#[derive(Debug, Clone, PartialEq)]
pub enum Law {
    PitchOver {
        angle_deg: f64,
        rate: PitchRate,
    },
    PitchTable {
        variable: TableVariable,
        knots: Vec<f64>,
        pitch_deg: Vec<f64>,
        interp: Interp,
    },
    AlphaTable {
        knots_s: Vec<f64>,
        alpha_deg: Vec<f64>,
        interp: Interp,
    },
    LinearTangent {
        pitch0_deg: f64,
        tan_rate_per_s: f64,
    },
    BilinearTangent {
        a: f64,
        b_per_s: f64,
        c: f64,
        d_per_s: f64,
    },
    InertialFixed {
        pitch_deg: f64,
    },
}

impl Law {
    /// The law in SI radians. Fails only on values no file would pass validation with.
    pub fn steering(&self) -> Result<Steering, DesignError> {
        let radians = |deg: &[f64]| deg.iter().map(|d| d.to_radians()).collect::<Vec<f64>>();
        Ok(match self {
            Law::PitchOver { angle_deg, rate } => {
                let angle = angle_deg.to_radians();
                Steering::PitchOver {
                    from_rad: FRAC_PI_2,
                    angle_rad: angle,
                    rate_rad_s: match rate {
                        PitchRate::DurationS(d) => angle.abs() / d,
                        PitchRate::DegPerS(r) => r.to_radians(),
                    },
                }
            }
            Law::PitchTable {
                variable,
                knots,
                pitch_deg,
                interp,
            } => Steering::PitchTable {
                variable: *variable,
                table: Table1::new(knots.clone(), radians(pitch_deg))?,
                interp: *interp,
            },
            Law::AlphaTable {
                knots_s,
                alpha_deg,
                interp,
            } => Steering::AlphaTable {
                table: Table1::new(knots_s.clone(), radians(alpha_deg))?,
                interp: *interp,
            },
            Law::LinearTangent {
                pitch0_deg,
                tan_rate_per_s,
            } => Steering::LinearTangent {
                tan0: pitch0_deg.to_radians().tan(),
                rate_per_s: *tan_rate_per_s,
            },
            Law::BilinearTangent {
                a,
                b_per_s,
                c,
                d_per_s,
            } => Steering::BilinearTangent {
                a: *a,
                b: *b_per_s,
                c: *c,
                d: *d_per_s,
            },
            Law::InertialFixed { pitch_deg } => Steering::InertialFixed {
                pitch_rad: pitch_deg.to_radians(),
            },
        })
    }

    /// The law's parameters by their file key: `(key, values)`, one value for a scalar.
    pub fn params(&self) -> Vec<(&'static str, Vec<f64>)> {
        match self {
            Law::PitchOver { angle_deg, rate } => vec![
                ("angle_deg", vec![*angle_deg]),
                match rate {
                    PitchRate::DurationS(d) => ("duration_s", vec![*d]),
                    PitchRate::DegPerS(r) => ("rate_deg_s", vec![*r]),
                },
            ],
            Law::PitchTable {
                variable,
                knots,
                pitch_deg,
                ..
            } => vec![
                (table_key(*variable), knots.clone()),
                ("pitch_deg", pitch_deg.clone()),
            ],
            Law::AlphaTable {
                knots_s, alpha_deg, ..
            } => vec![
                ("time_s", knots_s.clone()),
                ("alpha_deg", alpha_deg.clone()),
            ],
            Law::LinearTangent {
                pitch0_deg,
                tan_rate_per_s,
            } => vec![
                ("pitch0_deg", vec![*pitch0_deg]),
                ("tan_rate_per_s", vec![*tan_rate_per_s]),
            ],
            Law::BilinearTangent {
                a,
                b_per_s,
                c,
                d_per_s,
            } => vec![
                ("a", vec![*a]),
                ("b_per_s", vec![*b_per_s]),
                ("c", vec![*c]),
                ("d_per_s", vec![*d_per_s]),
            ],
            Law::InertialFixed { pitch_deg } => vec![("pitch_deg", vec![*pitch_deg])],
        }
    }

    /// Whether parameter `key` is a table (a list in the file) rather than one number.
    pub fn is_table(&self, key: &str) -> bool {
        match self {
            Law::PitchTable { variable, .. } => key == "pitch_deg" || key == table_key(*variable),
            Law::AlphaTable { .. } => key == "alpha_deg" || key == "time_s",
            _ => false,
        }
    }

    /// A table law's values key and its number of knots (also when the values are left out).
    pub fn table_values(&self) -> Option<(&'static str, usize)> {
        match self {
            Law::PitchTable { knots, .. } => Some(("pitch_deg", knots.len())),
            Law::AlphaTable { knots_s, .. } => Some(("alpha_deg", knots_s.len())),
            _ => None,
        }
    }

    /// The value of parameter `key` (element `index` of a table).
    pub fn param(&self, key: &str, index: usize) -> Option<f64> {
        let (_, values) = self.params().into_iter().find(|(k, _)| *k == key)?;
        values.get(index).copied()
    }

    /// The parameter `key` (element `index` of a table), for an edit.
    pub fn param_mut(&mut self, key: &str, index: usize) -> Option<&mut f64> {
        fn scalar(v: &mut f64, index: usize) -> Option<&mut f64> {
            (index == 0).then_some(v)
        }
        match (self, key) {
            (Law::PitchOver { angle_deg, .. }, "angle_deg") => scalar(angle_deg, index),
            (
                Law::PitchOver {
                    rate: PitchRate::DurationS(d),
                    ..
                },
                "duration_s",
            ) => scalar(d, index),
            (
                Law::PitchOver {
                    rate: PitchRate::DegPerS(r),
                    ..
                },
                "rate_deg_s",
            ) => scalar(r, index),
            (Law::PitchTable { pitch_deg, .. }, "pitch_deg") => pitch_deg.get_mut(index),
            (
                Law::PitchTable {
                    variable, knots, ..
                },
                k,
            ) if k == table_key(*variable) => knots.get_mut(index),
            (Law::AlphaTable { alpha_deg, .. }, "alpha_deg") => alpha_deg.get_mut(index),
            (Law::AlphaTable { knots_s, .. }, "time_s") => knots_s.get_mut(index),
            (Law::LinearTangent { pitch0_deg, .. }, "pitch0_deg") => scalar(pitch0_deg, index),
            (Law::LinearTangent { tan_rate_per_s, .. }, "tan_rate_per_s") => {
                scalar(tan_rate_per_s, index)
            }
            (Law::BilinearTangent { a, .. }, "a") => scalar(a, index),
            (Law::BilinearTangent { b_per_s, .. }, "b_per_s") => scalar(b_per_s, index),
            (Law::BilinearTangent { c, .. }, "c") => scalar(c, index),
            (Law::BilinearTangent { d_per_s, .. }, "d_per_s") => scalar(d_per_s, index),
            (Law::InertialFixed { pitch_deg }, "pitch_deg") => scalar(pitch_deg, index),
            _ => None,
        }
    }
}

/// File key of a pitch table's independent variable.
pub fn table_key(v: TableVariable) -> &'static str {
    match v {
        TableVariable::ElapsedTime => "time_s",
        TableVariable::Altitude => "altitude_m",
        TableVariable::Speed => "speed_m_s",
    }
}

/// Which number of the mission a design variable sets.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    PayloadMass,
    DryMass {
        stage: usize,
    },
    PropellantMass {
        stage: usize,
    },
    /// Constant vacuum thrust of a stage's engine.
    ThrustVac {
        stage: usize,
    },
    /// Constant vacuum Isp of a stage's engine.
    IspVac {
        stage: usize,
    },
    JettisonMass {
        index: usize,
    },
    /// The value of a phase's start condition (time, elapsed time or crossing value).
    StartValue {
        phase: usize,
    },
    /// A throttle setting a phase applies (`entry` indexes the phase's throttle actions).
    Throttle {
        phase: usize,
        entry: usize,
    },
    /// A parameter of the designed steering law `law` (an index into [`Design::laws`]).
    LawParam {
        law: usize,
        key: &'static str,
        index: usize,
    },
}

/// One scalar design variable.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// The path as the user wrote it, with `[i]` for an element of a table.
    pub name: String,
    /// The same place in the file, with phases and stages by index (for writing the optimum).
    pub key: String,
    pub target: Target,
    pub lower: f64,
    pub upper: f64,
    /// Given in the file; default `upper - lower` (or `max(|initial|, 1)` for a fixed variable).
    pub scale: Option<f64>,
    /// Given in the file (`initial`), else the file's value; `None` for a value left out.
    pub initial: Option<f64>,
    /// The first phase whose flight this variable changes: a phase's start condition is watched
    /// from the phase before; anything outside the phases changes the whole flight.
    pub first_phase: usize,
}

/// A phase's steering law that variables edit.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignedLaw {
    pub phase: usize,
    pub law: Law,
    /// The file left the table's values out: the start is built (see [`Design::start`]).
    pub values_left_out: bool,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct Design {
    pub variables: Vec<Variable>,
    pub laws: Vec<DesignedLaw>,
}

/// A design ready to fly: the base mission with the starting laws in place and each variable's
/// bounds, scale and starting value settled.
#[derive(Debug, Clone)]
pub struct Start {
    pub base: Mission,
    pub variables: Vec<Settled>,
    pub laws: Vec<DesignedLaw>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Settled {
    pub name: String,
    pub key: String,
    pub target: Target,
    pub lower: f64,
    pub upper: f64,
    pub scale: f64,
    pub initial: f64,
    pub first_phase: usize,
}

impl Design {
    /// Settle the starting design on `mission` (the problem as built). A table whose values were
    /// left out starts at alpha = 0, or at the pitch of the gravity turn the phase flies meanwhile,
    /// read at the table's knots (see [`built_start`]). Starting values are clamped to the bounds.
    pub fn start(&self, mission: &Mission) -> Result<Start, DesignError> {
        let laws = if self.laws.iter().any(|l| l.values_left_out) {
            // The least upper bound of a law's designed alpha values (deg).
            let alpha_upper = |law: usize| {
                self.variables
                    .iter()
                    .filter(|v| {
                        matches!(&v.target, Target::LawParam { law: l, key, .. }
                            if *l == law && *key == "alpha_deg")
                    })
                    .map(|v| v.upper)
                    .fold(f64::INFINITY, f64::min)
            };
            built_start(mission, &self.laws, alpha_upper)?
        } else {
            self.laws.clone()
        };
        let base = with_laws(mission, &laws)?;
        let variables = self
            .variables
            .iter()
            .map(|v| {
                let file = match (&v.initial, &v.target) {
                    (Some(x), _) => *x,
                    (None, Target::LawParam { law, key, index }) => laws[*law]
                        .law
                        .param(key, *index)
                        .ok_or_else(|| unusable(&v.name, "no such parameter of its law"))?,
                    (None, _) => return Err(unusable(&v.name, "no starting value")),
                };
                let initial = file.clamp(v.lower, v.upper);
                let scale = v.scale.unwrap_or(if v.upper > v.lower {
                    v.upper - v.lower
                } else {
                    initial.abs().max(1.0)
                });
                Ok(Settled {
                    name: v.name.clone(),
                    key: v.key.clone(),
                    target: v.target.clone(),
                    lower: v.lower,
                    upper: v.upper,
                    scale,
                    initial,
                    first_phase: v.first_phase,
                })
            })
            .collect::<Result<_, DesignError>>()?;
        Ok(Start {
            base,
            variables,
            laws,
        })
    }
}

/// The engine `e` with other thrust and Isp curves (its burn table rebuilt).
fn with_curves(e: &Engine, thrust: ThrustCurve, isp: ThrustCurve) -> Engine {
    Engine::new(thrust, isp, e.exit_area_m2, e.throttle_min, e.throttle_max)
}

fn unusable(name: &str, reason: &str) -> DesignError {
    DesignError::Unusable {
        name: name.to_string(),
        reason: reason.to_string(),
    }
}

/// `mission` with the designed laws in place.
fn with_laws<'a>(
    mission: &Mission,
    laws: impl IntoIterator<Item = &'a DesignedLaw>,
) -> Result<Mission, DesignError> {
    let mut m = mission.clone();
    for l in laws {
        m.phases[l.phase].steering = Some(l.law.steering()?);
    }
    Ok(m)
}

/// Most bisections of a built start's ramp.
const RAMP_BISECTIONS: usize = 40;

/// The largest angle of attack (deg) of an air launch's built pull-up.
const MAX_PULL_UP_DEG: f64 = 20.0;

/// The laws with their left-out tables filled. Each flies a gravity turn in a placeholder flight
/// that gives its starting values (see [`fill_start`]), with two exceptions, where that flight
/// would not fly:
/// * where the first left-out pitch table steers a vehicle at rest on the ground, a gravity turn
///   would rise vertically for ever: the table starts as a ramp from 90 deg down to 0 at a time
///   T, level after;
/// * where the gravity-turn flight falls back to the ground and an alpha table is left out (an
///   air launch, falling after the drop), the first such table starts as a pull-up: alpha falls
///   linearly from alpha0 at its first knot to 0 at its last, alpha0 at most
///   [`MAX_PULL_UP_DEG`] and the variables' upper bound.
///
/// T or alpha0 is bisected between a ramp that lets the vehicle fall back to the ground and one
/// that never reaches the mission's end, until the mission flies to its end.
fn built_start(
    mission: &Mission,
    laws: &[DesignedLaw],
    alpha_upper_deg: impl Fn(usize) -> f64,
) -> Result<Vec<DesignedLaw>, DesignError> {
    // The left-out tables filled from the flight of `mission` with the laws `given` in place
    // (and gravity turns in the other left-out phases), and the mission's flight with them.
    let filled = |given: &[DesignedLaw]| -> Result<(Vec<DesignedLaw>, Flight), DesignError> {
        let placeholder = with_laws(mission, given.iter().filter(|l| !l.values_left_out))?;
        let flight = mission::fly(&placeholder);
        let mut laws = given.to_vec();
        for l in laws.iter_mut().filter(|l| l.values_left_out) {
            fill_start(l, &flight);
        }
        Ok((laws, flight))
    };
    let (plain, flight) = filled(laws)?;
    let left_out = |pitch: bool| {
        laws.iter().position(|l| {
            l.values_left_out
                && match l.law {
                    Law::PitchTable { .. } => pitch,
                    Law::AlphaTable { .. } => !pitch,
                    _ => false,
                }
        })
    };
    let at_rest = |i: usize| {
        flight
            .records
            .iter()
            .find(|r| r.phase == laws[i].phase)
            .is_some_and(|r| {
                r.point.f.air_speed_m_s < mission::MIN_AIR_SPEED_FOR_ALPHA_M_S
                    && r.point.f.altitude_m <= mission.impact_altitude_m + 1.0
            })
    };
    // Law i's table with `values(knot)`, the other left-out tables filled around it, if the
    // mission then flies to its end; else whether it fell back to the ground.
    let tried = |i: usize,
                 values: &dyn Fn(f64) -> f64|
     -> Result<Result<Vec<DesignedLaw>, bool>, DesignError> {
        let mut given = laws.to_vec();
        match &mut given[i].law {
            Law::PitchTable {
                knots, pitch_deg, ..
            } => *pitch_deg = knots.iter().map(|&k| values(k)).collect(),
            Law::AlphaTable {
                knots_s, alpha_deg, ..
            } => *alpha_deg = knots_s.iter().map(|&k| values(k)).collect(),
            _ => {}
        }
        given[i].values_left_out = false;
        let (mut laws, _) = filled(&given)?;
        Ok(match mission::fly(&with_laws(mission, &laws)?).status {
            Status::Completed => {
                laws[i].values_left_out = true;
                Ok(laws)
            }
            status => Err(status == Status::GroundImpact),
        })
    };
    let span = |i: usize| match &laws[i].law {
        Law::PitchTable { knots, .. } => knots.last().copied().unwrap_or(0.0).max(1e-9),
        Law::AlphaTable { knots_s, .. } => knots_s.last().copied().unwrap_or(0.0).max(1e-9),
        _ => 1.0,
    };
    // Bisect s in (lo, hi) with law i's table `shape(s, knot)`: falling back to the ground calls
    // for a larger s.
    let bisect = |i: usize, (mut lo, mut hi): (f64, f64), shape: &dyn Fn(f64, f64) -> f64| {
        for _ in 0..RAMP_BISECTIONS {
            let s = 0.5 * (lo + hi);
            match tried(i, &|k| shape(s, k))? {
                Ok(laws) => return Ok(Some(laws)),
                Err(true) => lo = s,
                Err(false) => hi = s,
            }
        }
        Ok::<_, DesignError>(None)
    };
    if let Some(i) = left_out(true).filter(|&i| at_rest(i)) {
        let ramp = |t_ramp: f64, k: f64| 90.0 * (1.0 - k / t_ramp).max(0.0);
        if let Some(laws) = bisect(i, (0.0, 2.0 * span(i)), &ramp)? {
            return Ok(laws);
        }
    } else if let Some(i) = left_out(false).filter(|_| flight.status == Status::GroundImpact) {
        let top = MAX_PULL_UP_DEG.min(alpha_upper_deg(i));
        let pull_up = |alpha0: f64, k: f64| alpha0 * (1.0 - k / span(i));
        if top > 0.0 {
            if let Some(laws) = bisect(i, (0.0, top), &pull_up)? {
                return Ok(laws);
            }
        }
    }
    Ok(plain)
}

/// Starting values of a table left out of the file (see [`Design::start`]).
fn fill_start(l: &mut DesignedLaw, placeholder: &Flight) {
    match &mut l.law {
        Law::AlphaTable {
            knots_s, alpha_deg, ..
        } => *alpha_deg = vec![0.0; knots_s.len()],
        Law::PitchTable {
            knots, pitch_deg, ..
        } => {
            let rows: Vec<(f64, f64)> = placeholder
                .records
                .iter()
                .filter(|r| r.phase == l.phase)
                .map(|r| (r.point.t, r.point.f.pitch_rad.to_degrees()))
                .collect();
            *pitch_deg = match rows
                .first()
                .filter(|_| placeholder.status == Status::Completed)
            {
                Some(&(t0, _)) => knots.iter().map(|&tau| pitch_at(&rows, t0 + tau)).collect(),
                None => {
                    let span = knots.last().copied().unwrap_or(1.0).max(1e-9);
                    knots.iter().map(|&tau| 90.0 * (1.0 - tau / span)).collect()
                }
            };
        }
        _ => {}
    }
}

/// Linear interpolation in (time, pitch) rows, held at the ends.
fn pitch_at(rows: &[(f64, f64)], t: f64) -> f64 {
    let i = rows.partition_point(|r| r.0 <= t);
    match (i.checked_sub(1).map(|j| rows[j]), rows.get(i)) {
        (Some((ta, pa)), Some(&(tb, pb))) if tb > ta => pa + (pb - pa) * (t - ta) / (tb - ta),
        (Some((_, pa)), _) => pa,
        (None, Some(&(_, pb))) => pb,
        (None, None) => 0.0,
    }
}

impl Start {
    pub fn initial(&self) -> Vec<f64> {
        self.variables.iter().map(|v| v.initial).collect()
    }

    /// The designed laws with design `x` in place.
    pub fn laws_at(&self, x: &[f64]) -> Vec<DesignedLaw> {
        let mut laws = self.laws.clone();
        for (v, &xi) in self.variables.iter().zip(x) {
            if let Target::LawParam { law, key, index } = &v.target {
                if let Some(p) = laws[*law].law.param_mut(key, *index) {
                    *p = xi;
                }
            }
        }
        laws
    }

    /// A copy of the base mission with design `x` applied.
    pub fn mission(&self, x: &[f64]) -> Result<Mission, DesignError> {
        let mut m = self.base.clone();
        for (v, &xi) in self.variables.iter().zip(x) {
            if !xi.is_finite() {
                return Err(DesignError::NotFinite {
                    name: v.name.clone(),
                    value: xi,
                });
            }
            let stages = &mut m.vehicle.stages;
            match v.target {
                Target::PayloadMass => m.vehicle.payload_mass_kg = xi,
                Target::DryMass { stage } => stages[stage].dry_mass_kg = xi,
                Target::PropellantMass { stage } => stages[stage].propellant_mass_kg = xi,
                Target::ThrustVac { stage } => {
                    let e = &stages[stage].engine;
                    stages[stage].engine =
                        with_curves(e, ThrustCurve::Constant(xi), e.isp_vac_s.clone());
                }
                Target::IspVac { stage } => {
                    let e = &stages[stage].engine;
                    stages[stage].engine =
                        with_curves(e, e.thrust_vac_n.clone(), ThrustCurve::Constant(xi));
                }
                Target::JettisonMass { index } => m.vehicle.jettisonables[index].mass_kg = xi,
                Target::StartValue { phase } => match &mut m.phases[phase].start {
                    Trigger::Time(t) | Trigger::Elapsed(t) => *t = xi,
                    Trigger::Crossing { value, .. } => *value = xi,
                    Trigger::Burnout(_) => return Err(unusable(&v.name, "a burnout has no value")),
                    Trigger::AnyOf(_) => {
                        return Err(unusable(&v.name, "an any_of start has no single value"))
                    }
                },
                Target::Throttle { phase, entry } => m.phases[phase].actions.throttle[entry].1 = xi,
                Target::LawParam { .. } => {}
            }
        }
        // The lift-off mass as the problem builds it, from the (possibly edited) vehicle.
        m.initial_state.mass_kg = m.vehicle.initial_mass();
        for l in self.laws_at(x) {
            m.phases[l.phase].steering = Some(l.law.steering()?);
        }
        Ok(m)
    }
}
