//! `[optimize]`: the design variables, objective, constraints and solver settings, resolved
//! against the built mission and validated at load like every other section.

use super::checks::{finite, invalid, positive, Invalid};
use super::keypath::{KeyPath, Part};
use super::ProblemConfig;
use crate::design::{Design, DesignedLaw, Target, Variable};
use crate::mission::{Mission, Trigger};
use crate::optimizer::fd::FdKind;
use crate::optimizer::formulation::{
    Bound, EventConstraint, Formulation, Objective, ObjectiveTarget, PathConstraint, PathKind,
    Settings, TerminalConstraint,
};
use crate::quantity::Quantity;
use serde::Deserialize;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptimizeConfig {
    pub objective: ObjectiveConfig,
    pub variables: Vec<VariableConfig>,
    #[serde(default)]
    pub terminal: Vec<TerminalConfig>,
    #[serde(default)]
    pub event: Vec<EventConfig>,
    #[serde(default)]
    pub path: Vec<PathConfig>,
    #[serde(default)]
    pub settings: OptimizerSettingsConfig,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectiveConfig {
    pub maximize: Option<String>,
    pub minimize: Option<String>,
    /// Divides the objective for the SQP (in its unit); default: its value at the start.
    pub scale: Option<f64>,
}

/// A number, or one number per element of a table variable.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum PerElement {
    All(f64),
    Each(Vec<f64>),
}

impl PerElement {
    pub fn get(&self, i: usize) -> Option<f64> {
        match self {
            PerElement::All(v) => Some(*v),
            PerElement::Each(v) => v.get(i).copied(),
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariableConfig {
    pub path: String,
    pub lower: PerElement,
    pub upper: PerElement,
    pub scale: Option<PerElement>,
    pub initial: Option<PerElement>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TerminalConfig {
    pub quantity: String,
    pub equals: Option<f64>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub scale: Option<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathConfig {
    pub quantity: String,
    pub max: Option<f64>,
    pub max_abs: Option<f64>,
    pub min: Option<f64>,
    pub while_q_above_pa: Option<f64>,
    pub scale: Option<f64>,
    /// The phases the limit applies in (by name); default every phase.
    pub phases: Option<Vec<String>>,
    /// Envelopes per phase, each over its share of the phase; default 1.
    pub windows: Option<usize>,
}

/// A bound on a quantity at the start of a phase.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EventConfig {
    pub phase: String,
    pub quantity: String,
    pub equals: Option<f64>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub scale: Option<f64>,
}

#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum FiniteDifference {
    #[default]
    Forward,
    Central,
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct OptimizerSettingsConfig {
    pub max_iterations: Option<u64>,
    pub optimality_tolerance: Option<f64>,
    pub feasibility_tolerance: Option<f64>,
    #[serde(default)]
    pub finite_difference: FiniteDifference,
    /// Finite-difference step on the scaled variables (dimensionless).
    pub fd_step: Option<f64>,
    /// Spacing of the path limits' samples from each segment's start (s).
    pub path_sample_s: Option<f64>,
}

/// Finest path-limit sampling: a million samples per 1000 s.
const MIN_PATH_SAMPLE_S: f64 = 1e-3;

/// Most envelopes of one path limit per phase (each is a row of every QP).
const MAX_PATH_WINDOWS: usize = 64;

/// The designable keys, for messages about a path that is not one.
const DESIGNABLE: &str =
    "vehicle.payload_mass_kg, vehicle.stages.<stage>.{dry_mass_kg, propellant_mass_kg, \
thrust_vac_n, isp_vac_s}, vehicle.jettison.<mass>.mass_kg, phases.<phase>.start.<its value key>, \
phases.<phase>.throttle.<stage>, phases.<phase>.steering.<parameter of its law>";

fn quantity_names() -> String {
    Quantity::ALL
        .iter()
        .map(|q| q.name())
        .collect::<Vec<_>>()
        .join(", ")
}

fn quantity(key: &str, name: &str) -> Result<Quantity, Invalid> {
    Quantity::from_name(name).ok_or_else(|| {
        invalid(
            key,
            format!(
                "unknown quantity '{name}'; the quantities are: {}",
                quantity_names()
            ),
        )
    })
}

/// An element of a table selected by index or by `name`.
fn select(sel: &Part, names: &[&str], what: &str, key: &str) -> Result<usize, Invalid> {
    let found = match sel {
        Part::Index(i) => (*i < names.len()).then_some(*i),
        Part::Key(k) => names.iter().position(|n| n == k),
    };
    found.ok_or_else(|| {
        let given = match sel {
            Part::Index(i) => format!("[{i}]"),
            Part::Key(k) => format!("'{k}'"),
        };
        invalid(
            key,
            format!("no {what} {given}; the {what}s are: {}", names.join(", ")),
        )
    })
}

/// The phase and steering field a variable path designs, if it names a steering field.
pub(crate) fn designed_field(cfg: &ProblemConfig, path: &str) -> Option<(usize, String)> {
    let p = KeyPath::parse(path)?;
    match p.parts() {
        [Part::Key(ph), sel, Part::Key(st), Part::Key(field), ..]
            if ph == "phases" && st == "steering" =>
        {
            let names: Vec<&str> = cfg.phases.iter().map(|p| p.name.as_str()).collect();
            let k = select(sel, &names, "phase", "").ok()?;
            Some((k, field.clone()))
        }
        _ => None,
    }
}

/// A resolved variable path: what it sets, where it lives in the file, the file's values (one per
/// element; `None` for values left out) and whether it is a table.
struct Resolved {
    targets: Vec<Target>,
    keys: Vec<String>,
    values: Vec<Option<f64>>,
    table: bool,
    first_phase: usize,
}

fn scalar(target: Target, key: String, value: f64, first_phase: usize) -> Resolved {
    Resolved {
        targets: vec![target],
        keys: vec![key],
        values: vec![Some(value)],
        table: false,
        first_phase,
    }
}

fn resolve(
    cfg: &ProblemConfig,
    m: &Mission,
    laws: &[DesignedLaw],
    designed: &mut Vec<DesignedLaw>,
    path: &str,
    key: &str,
) -> Result<Resolved, Invalid> {
    let p = KeyPath::parse(path).ok_or_else(|| {
        invalid(
            key,
            format!("'{path}' is not a key path (e.g. phases.kick.steering.angle_deg)"),
        )
    })?;
    let not_designable = || {
        invalid(
            key,
            format!(
                "'{path}' is not a number the optimizer can set; designable keys: {DESIGNABLE}"
            ),
        )
    };
    let stage_names: Vec<&str> = m.vehicle.stages.iter().map(|s| s.name.as_str()).collect();
    let phase_names: Vec<&str> = m.phases.iter().map(|p| p.name.as_str()).collect();
    match p.parts() {
        [Part::Key(v), Part::Key(f)] if v == "vehicle" && f == "payload_mass_kg" => Ok(scalar(
            Target::PayloadMass,
            "vehicle.payload_mass_kg".into(),
            m.vehicle.payload_mass_kg,
            0,
        )),
        [Part::Key(v), Part::Key(st), sel, Part::Key(f)] if v == "vehicle" && st == "stages" => {
            let s = select(sel, &stage_names, "stage", key)?;
            let sc = &cfg.vehicle.stages[s];
            let (target, value) = match f.as_str() {
                "dry_mass_kg" => (Target::DryMass { stage: s }, sc.dry_mass_kg),
                "propellant_mass_kg" => {
                    (Target::PropellantMass { stage: s }, sc.propellant_mass_kg)
                }
                "thrust_vac_n" if sc.thrust_profile.is_none() => (
                    Target::ThrustVac { stage: s },
                    sc.thrust_vac_n.ok_or_else(not_designable)?,
                ),
                "isp_vac_s" => (
                    Target::IspVac { stage: s },
                    sc.isp_vac_s.ok_or_else(not_designable)?,
                ),
                _ => return Err(not_designable()),
            };
            Ok(scalar(target, format!("vehicle.stages[{s}].{f}"), value, 0))
        }
        [Part::Key(v), Part::Key(j), sel, Part::Key(f)]
            if v == "vehicle" && j == "jettison" && f == "mass_kg" =>
        {
            let names: Vec<&str> = m
                .vehicle
                .jettisonables
                .iter()
                .map(|j| j.name.as_str())
                .collect();
            let i = select(sel, &names, "jettison mass", key)?;
            Ok(scalar(
                Target::JettisonMass { index: i },
                format!("vehicle.jettison[{i}].mass_kg"),
                m.vehicle.jettisonables[i].mass_kg,
                0,
            ))
        }
        [Part::Key(ph), sel, Part::Key(s), Part::Key(f)] if ph == "phases" && s == "start" => {
            let k = select(sel, &phase_names, "phase", key)?;
            let start = &cfg.phases[k].start;
            let value_key = match &m.phases[k].start {
                Trigger::Time(_) => "time_s",
                Trigger::Elapsed(_) => "elapsed_s",
                Trigger::Crossing { .. } if start.contains_key("value") => "value",
                Trigger::Crossing { quantity, .. } if start.contains_key(quantity.name()) => {
                    quantity.name()
                }
                _ => "",
            };
            if f != value_key {
                return Err(invalid(
                    key,
                    if value_key.is_empty() {
                        format!(
                            "phase '{}' starts on an event without a value to design",
                            phase_names[k]
                        )
                    } else {
                        format!("phase '{}' starts on `{value_key}`; design `phases.{}.start.{value_key}`", phase_names[k], phase_names[k])
                    },
                ));
            }
            let value = match &m.phases[k].start {
                Trigger::Time(t) | Trigger::Elapsed(t) => *t,
                Trigger::Crossing { value, .. } => *value,
                Trigger::Burnout(_) | Trigger::AnyOf(_) => {
                    unreachable!("a burnout or any_of has no value key")
                }
            };
            Ok(scalar(
                Target::StartValue { phase: k },
                format!("phases[{k}].start.{f}"),
                value,
                k.saturating_sub(1),
            ))
        }
        [Part::Key(ph), sel, Part::Key(t), Part::Key(stage)]
            if ph == "phases" && t == "throttle" =>
        {
            let k = select(sel, &phase_names, "phase", key)?;
            let s = select(&Part::Key(stage.clone()), &stage_names, "stage", key)?;
            let entry = m.phases[k]
                .actions
                .throttle
                .iter()
                .position(|(st, _)| *st == s)
                .ok_or_else(|| {
                    invalid(
                        key,
                        format!(
                            "phase '{}' sets no throttle for stage '{stage}'",
                            phase_names[k]
                        ),
                    )
                })?;
            Ok(scalar(
                Target::Throttle { phase: k, entry },
                format!("phases[{k}].throttle.{stage}"),
                m.phases[k].actions.throttle[entry].1,
                k,
            ))
        }
        [Part::Key(ph), sel, Part::Key(s), Part::Key(f), rest @ ..]
            if ph == "phases" && s == "steering" =>
        {
            let k = select(sel, &phase_names, "phase", key)?;
            let Some(DesignedLaw {
                law,
                values_left_out: law_left_out,
                ..
            }) = laws.iter().find(|l| l.phase == k)
            else {
                return Err(invalid(
                    key,
                    format!(
                        "phase '{}' has no steering law with parameters to design",
                        phase_names[k]
                    ),
                ));
            };
            let params = law.params();
            let Some((pkey, values)) = params.iter().find(|(n, _)| n == f) else {
                let names: Vec<&str> = params.iter().map(|(n, _)| *n).collect();
                return Err(invalid(
                    key,
                    format!("the steering law of phase '{}' has no parameter `{f}`; its parameters are: {}", phase_names[k], names.join(", ")),
                ));
            };
            let table = law.is_table(pkey);
            let (left_out, len) = match law.table_values() {
                Some((values_key, knots)) if *law_left_out && values_key == *pkey => (true, knots),
                _ => (false, values.len()),
            };
            let elements: Vec<usize> = match rest {
                [] if table => (0..len).collect(),
                [] => vec![0],
                [Part::Index(j)] if table && *j < len => vec![*j],
                _ => {
                    return Err(invalid(
                        key,
                        format!("'{path}' is not an element of `{pkey}` ({len} values)"),
                    ))
                }
            };
            let law_index = match designed.iter().position(|d| d.phase == k) {
                Some(i) => i,
                None => {
                    designed.push(DesignedLaw {
                        phase: k,
                        law: law.clone(),
                        values_left_out: *law_left_out,
                    });
                    designed.len() - 1
                }
            };
            let element_key = |j: usize| {
                if table {
                    format!("phases[{k}].steering.{pkey}[{j}]")
                } else {
                    format!("phases[{k}].steering.{pkey}")
                }
            };
            Ok(Resolved {
                targets: elements
                    .iter()
                    .map(|&j| Target::LawParam {
                        law: law_index,
                        key: pkey,
                        index: j,
                    })
                    .collect(),
                keys: elements.iter().map(|&j| element_key(j)).collect(),
                values: elements
                    .iter()
                    .map(|&j| {
                        if left_out {
                            None
                        } else {
                            values.get(j).copied()
                        }
                    })
                    .collect(),
                table: table && rest.is_empty(),
                first_phase: k,
            })
        }
        _ => Err(not_designable()),
    }
}

/// `equals`, or `min` and/or `max`, each with its scale (default `max(|target|, 1)`).
fn bounds(
    key: &str,
    equals: Option<f64>,
    min: Option<f64>,
    max: Option<f64>,
    scale: Option<f64>,
) -> Result<Vec<(Bound, f64)>, Invalid> {
    let given: Vec<(Bound, &str)> = [
        equals.map(|v| (Bound::Equals(v), "equals")),
        min.map(|v| (Bound::Min(v), "min")),
        max.map(|v| (Bound::Max(v), "max")),
    ]
    .into_iter()
    .flatten()
    .collect();
    if given.is_empty() || (equals.is_some() && given.len() > 1) {
        return Err(invalid(key, "give equals, or min and/or max"));
    }
    given
        .into_iter()
        .map(|(b, name)| {
            let target = match b {
                Bound::Equals(v) | Bound::Min(v) | Bound::Max(v) => v,
            };
            finite(&format!("{key}.{name}"), target)?;
            let scale = match scale {
                Some(s) => positive(&format!("{key}.scale"), s)?,
                None => target.abs().max(1.0),
            };
            Ok((b, scale))
        })
        .collect()
}

impl OptimizeConfig {
    /// Resolve and validate against the built mission; `laws` are the phases' laws with
    /// parameters.
    pub(crate) fn build(
        &self,
        cfg: &ProblemConfig,
        m: &Mission,
        laws: &[DesignedLaw],
    ) -> Result<Formulation, Invalid> {
        let mut design = Design::default();
        for (i, v) in self.variables.iter().enumerate() {
            let key = format!("optimize.variables[{i}]");
            let r = resolve(
                cfg,
                m,
                laws,
                &mut design.laws,
                &v.path,
                &format!("{key}.path"),
            )?;
            for (j, ((target, file_key), value)) in
                r.targets.into_iter().zip(r.keys).zip(r.values).enumerate()
            {
                let get = |what: &str, p: &PerElement| -> Result<f64, Invalid> {
                    let k = match p {
                        PerElement::All(_) => format!("{key}.{what}"),
                        PerElement::Each(_) => format!("{key}.{what}[{j}]"),
                    };
                    let x = p.get(j).ok_or_else(|| {
                        invalid(
                            format!("{key}.{what}"),
                            format!("has no entry for element {j}"),
                        )
                    })?;
                    finite(&k, x)
                };
                let lower = get("lower", &v.lower)?;
                let upper = get("upper", &v.upper)?;
                if lower > upper {
                    return Err(invalid(
                        format!("{key}.lower"),
                        format!("{lower} exceeds upper {upper}"),
                    ));
                }
                let scale = v
                    .scale
                    .as_ref()
                    .map(|s| get("scale", s).and_then(|x| positive(&format!("{key}.scale"), x)))
                    .transpose()?;
                let initial = v.initial.as_ref().map(|p| get("initial", p)).transpose()?;
                if let Target::Throttle { phase, entry } = &target {
                    let e = &m.vehicle.stages[m.phases[*phase].actions.throttle[*entry].0].engine;
                    if lower < e.throttle_min || upper > e.throttle_max {
                        return Err(invalid(
                            format!("{key}.lower"),
                            format!(
                                "the bounds [{lower}, {upper}] leave the stage's throttle range [{}, {}]",
                                e.throttle_min, e.throttle_max
                            ),
                        ));
                    }
                }
                design.variables.push(Variable {
                    name: if r.table {
                        format!("{}[{j}]", v.path)
                    } else {
                        v.path.clone()
                    },
                    key: file_key,
                    target,
                    lower,
                    upper,
                    scale,
                    initial: initial.or(value),
                    first_phase: r.first_phase,
                });
            }
        }
        if design.variables.is_empty() {
            return Err(invalid(
                "optimize.variables",
                "at least one design variable is needed",
            ));
        }
        let objective = self.objective.build(&design)?;
        let mut terminal = Vec::new();
        for (i, t) in self.terminal.iter().enumerate() {
            let key = format!("optimize.terminal[{i}]");
            let q = quantity(&format!("{key}.quantity"), &t.quantity)?;
            for (bound, scale) in bounds(&key, t.equals, t.min, t.max, t.scale)? {
                terminal.push(TerminalConstraint {
                    quantity: q,
                    bound,
                    scale,
                });
            }
        }
        let phase_names: Vec<&str> = m.phases.iter().map(|p| p.name.as_str()).collect();
        let phase = |key: &str, name: &str| {
            select(&Part::Key(name.to_string()), &phase_names, "phase", key)
        };
        let mut event = Vec::new();
        for (i, e) in self.event.iter().enumerate() {
            let key = format!("optimize.event[{i}]");
            let k = phase(&format!("{key}.phase"), &e.phase)?;
            let q = quantity(&format!("{key}.quantity"), &e.quantity)?;
            for (bound, scale) in bounds(&key, e.equals, e.min, e.max, e.scale)? {
                event.push(EventConstraint {
                    phase: k,
                    quantity: q,
                    bound,
                    scale,
                });
            }
        }
        let mut path = Vec::new();
        for (i, p) in self.path.iter().enumerate() {
            let key = format!("optimize.path[{i}]");
            let (limit, kind, name) = match (p.max, p.max_abs, p.min) {
                (Some(m), None, None) => (m, PathKind::Max, "max"),
                (None, Some(m), None) => (m, PathKind::MaxAbs, "max_abs"),
                (None, None, Some(m)) => (m, PathKind::Min, "min"),
                _ => return Err(invalid(key, "give exactly one of max, max_abs or min")),
            };
            finite(&format!("{key}.{name}"), limit)?;
            let scale = match p.scale {
                Some(s) => positive(&format!("{key}.scale"), s)?,
                None => limit.abs().max(1e-9),
            };
            let phases = p
                .phases
                .as_ref()
                .map(|names| {
                    names
                        .iter()
                        .enumerate()
                        .map(|(j, n)| phase(&format!("{key}.phases[{j}]"), n))
                        .collect::<Result<Vec<usize>, Invalid>>()
                })
                .transpose()?;
            path.push(PathConstraint {
                quantity: quantity(&format!("{key}.quantity"), &p.quantity)?,
                limit,
                kind,
                while_q_above_pa: p
                    .while_q_above_pa
                    .map(|q| positive(&format!("{key}.while_q_above_pa"), q))
                    .transpose()?,
                scale,
                phases,
                windows: match p.windows {
                    None => 1,
                    Some(w) if (1..=MAX_PATH_WINDOWS).contains(&w) => w,
                    Some(_) => {
                        return Err(invalid(
                            format!("{key}.windows"),
                            format!("must be 1 to {MAX_PATH_WINDOWS}"),
                        ))
                    }
                },
            });
        }
        Ok(Formulation {
            design,
            objective,
            terminal,
            event,
            path,
            settings: self.settings.build()?,
        })
    }
}

impl ObjectiveConfig {
    fn build(&self, design: &Design) -> Result<Objective, Invalid> {
        let key = "optimize.objective";
        let (t, maximize) = match (&self.maximize, &self.minimize) {
            (Some(t), None) => (t, true),
            (None, Some(t)) => (t, false),
            _ => return Err(invalid(key, "give exactly one of maximize or minimize")),
        };
        let which = if maximize { "maximize" } else { "minimize" };
        let target = if t == "propellant_used_kg" {
            ObjectiveTarget::PropellantUsed
        } else if let Some(q) = t.strip_prefix("final.") {
            ObjectiveTarget::Final(quantity(&format!("{key}.{which}"), q)?)
        } else if let Some(i) = design.variables.iter().position(|v| &v.name == t) {
            ObjectiveTarget::Design(i)
        } else {
            let names: Vec<&str> = design.variables.iter().map(|v| v.name.as_str()).collect();
            return Err(invalid(
                format!("{key}.{which}"),
                format!(
                    "'{t}' is neither final.<quantity>, propellant_used_kg nor a design variable ({})",
                    names.join(", ")
                ),
            ));
        };
        let scale = self
            .scale
            .map(|s| positive(&format!("{key}.scale"), s))
            .transpose()?;
        Ok(Objective {
            target,
            maximize,
            scale,
        })
    }
}

impl OptimizerSettingsConfig {
    fn build(&self) -> Result<Settings, Invalid> {
        let k = |f: &str| format!("optimize.settings.{f}");
        let tolerance = |f: &str, v: Option<f64>| v.map(|x| positive(&k(f), x)).transpose();
        if self.max_iterations == Some(0) {
            return Err(invalid(k("max_iterations"), "must be at least 1"));
        }
        let fd_step = tolerance("fd_step", self.fd_step)?;
        if let Some(h) = fd_step.filter(|&h| h >= 1.0) {
            return Err(invalid(
                k("fd_step"),
                format!("must be below 1 (it is a step on the scaled variables), got {h}"),
            ));
        }
        let path_sample_s = self
            .path_sample_s
            .map(|v| match positive(&k("path_sample_s"), v)? {
                v if v < MIN_PATH_SAMPLE_S => Err(invalid(
                    k("path_sample_s"),
                    format!("must be at least {MIN_PATH_SAMPLE_S} s, got {v:e}"),
                )),
                v => Ok(v),
            })
            .transpose()?;
        Ok(Settings {
            path_sample_s,
            max_iterations: self.max_iterations,
            optimality_tolerance: tolerance("optimality_tolerance", self.optimality_tolerance)?,
            feasibility_tolerance: tolerance("feasibility_tolerance", self.feasibility_tolerance)?,
            finite_difference: match self.finite_difference {
                FiniteDifference::Forward => FdKind::Forward,
                FiniteDifference::Central => FdKind::Central,
            },
            fd_step,
        })
    }
}
