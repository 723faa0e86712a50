//! `[[phases]]`: the flight sequence, each phase's start condition and actions.

use super::checks::{finite, invalid, non_negative, Invalid};
use super::integrator::IntegratorConfig;
use super::steering::SteeringConfig;
use super::ProblemConfig;
use crate::design::DesignedLaw;
use crate::integrators::{Direction, Settings};
use crate::mission::{Actions, AeroChoice, Phase, SideEvent, Trigger};
use crate::quantity::Quantity;
use crate::vehicle::Vehicle;
use serde::Deserialize;
use std::collections::BTreeMap;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhaseConfig {
    pub name: String,
    pub start: toml::Table,
    #[serde(default)]
    pub ignite: Vec<String>,
    #[serde(default)]
    pub cutoff: Vec<String>,
    #[serde(default)]
    pub jettison: Vec<String>,
    pub throttle: Option<BTreeMap<String, f64>>,
    pub steering: Option<SteeringConfig>,
    pub aero: Option<String>,
    pub integrator: Option<IntegratorConfig>,
    #[serde(default)]
    pub terminate: bool,
    /// The flight fails (`time_limit`) if the next phase has not started this long after this one.
    pub max_duration_s: Option<f64>,
}

/// `[[side_events]]`: actions that happen once, when their condition first holds, whatever
/// phase is running.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SideEventConfig {
    pub name: String,
    /// A start condition as a phase's, except `elapsed_s`.
    pub when: toml::Table,
    #[serde(default)]
    pub ignite: Vec<String>,
    #[serde(default)]
    pub cutoff: Vec<String>,
    #[serde(default)]
    pub jettison: Vec<String>,
    pub throttle: Option<BTreeMap<String, f64>>,
}

impl ProblemConfig {
    pub(crate) fn build_side_events(&self, vehicle: &Vehicle) -> Result<Vec<SideEvent>, Invalid> {
        let stage_index = |key: &str, name: &str| stage_index(vehicle, key, name);
        let mut events: Vec<SideEvent> = Vec::new();
        for (i, e) in self.side_events.iter().enumerate() {
            let k = format!("side_events[{i}]");
            if e.name.trim().is_empty() {
                return Err(invalid(format!("{k}.name"), "must not be empty"));
            }
            if events.iter().any(|o| o.name == e.name)
                || self.phases.iter().any(|p| p.name == e.name)
            {
                return Err(invalid(
                    format!("{k}.name"),
                    format!("'{}' is already the name of a phase or side event", e.name),
                ));
            }
            let when = format!("{k}.when");
            let trigger = parse_trigger(&when, &e.when, &stage_index)?;
            if trigger
                .alternatives()
                .iter()
                .any(|t| matches!(t, Trigger::Elapsed(_)))
            {
                return Err(invalid(
                    when,
                    "a side event belongs to no phase, so it has no elapsed_s: use time_s (flight time)",
                ));
            }
            let actions = build_actions(
                &k,
                (&e.jettison, &e.cutoff, &e.ignite, e.throttle.as_ref()),
                vehicle,
            )?;
            events.push(SideEvent {
                name: e.name.clone(),
                trigger,
                actions,
            });
        }
        Ok(events)
    }

    /// The phases, and the laws of those whose steering has parameters (for the design).
    pub(crate) fn build_phases(
        &self,
        vehicle: &Vehicle,
        aero_names: &[&String],
        integrator: &Settings,
    ) -> Result<(Vec<Phase>, Vec<DesignedLaw>), Invalid> {
        if self.phases.is_empty() {
            return Err(invalid("phases", "at least one phase is needed"));
        }
        let stage_index = |key: &str, name: &str| stage_index(vehicle, key, name);
        let mut phases = Vec::new();
        let mut laws = Vec::new();
        let mut names: Vec<&str> = Vec::new();
        for (i, p) in self.phases.iter().enumerate() {
            let k = format!("phases[{i}]");
            if p.name.trim().is_empty() {
                return Err(invalid(format!("{k}.name"), "must not be empty"));
            }
            if names.contains(&p.name.as_str()) {
                return Err(invalid(
                    format!("{k}.name"),
                    format!("phase name '{}' is used twice", p.name),
                ));
            }
            names.push(&p.name);
            let start = parse_trigger(&format!("{k}.start"), &p.start, &stage_index)?;
            if i == 0 && start != Trigger::Time(0.0) {
                return Err(invalid(
                    format!("{k}.start"),
                    "the first phase must start at launch: start = { time_s = 0.0 }",
                ));
            }
            let actions = build_actions(
                &k,
                (&p.jettison, &p.cutoff, &p.ignite, p.throttle.as_ref()),
                vehicle,
            )?;
            // A table the optimizer designs may leave its values out (see `design::Design::start`).
            let designed = |field: &str| {
                self.optimize.as_ref().is_some_and(|o| {
                    o.variables.iter().any(|v| {
                        super::optimize::designed_field(self, &v.path)
                            .is_some_and(|(phase, f)| phase == i && f == field)
                    })
                })
            };
            let built = p
                .steering
                .as_ref()
                .map(|s| s.build(&format!("{k}.steering"), &designed))
                .transpose()?;
            let steering = built.map(|b| {
                if let Some(law) = b.law {
                    laws.push(DesignedLaw {
                        phase: i,
                        law,
                        values_left_out: b.values_left_out,
                    });
                }
                b.steering
            });
            if i == 0 && steering.is_none() {
                return Err(invalid(
                    format!("{k}.steering"),
                    "the first phase needs a steering law",
                ));
            }
            let aero = match p.aero.as_deref() {
                None => None,
                Some("none") => Some(AeroChoice::Off),
                Some(name) => Some(AeroChoice::Model(
                    aero_names
                        .iter()
                        .position(|n| n.as_str() == name)
                        .ok_or_else(|| {
                            invalid(
                                format!("{k}.aero"),
                                format!("no aero model named '{name}' (and not \"none\")"),
                            )
                        })?,
                )),
            };
            let aero = if i == 0 && aero.is_none() {
                Some(if aero_names.is_empty() {
                    AeroChoice::Off
                } else {
                    AeroChoice::Model(0)
                })
            } else {
                aero
            };
            let integrator = p
                .integrator
                .as_ref()
                .map(|c| c.build_override(&format!("{k}.integrator"), &self.integrator, integrator))
                .transpose()?;
            phases.push(Phase {
                name: p.name.clone(),
                start,
                actions,
                steering,
                aero,
                integrator,
                terminate: p.terminate,
                max_duration_s: p
                    .max_duration_s
                    .map(|d| super::checks::positive(&format!("{k}.max_duration_s"), d))
                    .transpose()?,
            });
        }
        Ok((phases, laws))
    }
}

pub(crate) fn parse_trigger(
    key: &str,
    t: &toml::Table,
    stage_index: &dyn Fn(&str, &str) -> Result<usize, Invalid>,
) -> Result<Trigger, Invalid> {
    let number = |name: &str| -> Result<f64, Invalid> {
        let k = format!("{key}.{name}");
        match &t[name] {
            toml::Value::Float(v) => finite(&k, *v),
            toml::Value::Integer(v) => Ok(*v as f64),
            other => Err(invalid(
                k,
                format!("must be a number, got {}", other.type_str()),
            )),
        }
    };
    if let Some(any) = t.get("any_of") {
        if t.len() != 1 {
            return Err(invalid(
                key,
                "`any_of` must be the only key of its condition",
            ));
        }
        let k = format!("{key}.any_of");
        let toml::Value::Array(items) = any else {
            return Err(invalid(
                k,
                "must be a list of conditions, e.g. [{ altitude_m = 1.1e5 }, { time_s = 200.0 }]",
            ));
        };
        if items.len() < 2 {
            return Err(invalid(k, "needs at least two conditions"));
        }
        let mut all = Vec::new();
        for (j, item) in items.iter().enumerate() {
            let kj = format!("{k}[{j}]");
            let toml::Value::Table(c) = item else {
                return Err(invalid(
                    kj,
                    "must be a condition table such as { time_s = 200.0 }",
                ));
            };
            if c.contains_key("any_of") {
                return Err(invalid(kj, "any_of cannot be nested"));
            }
            all.push(parse_trigger(&kj, c, stage_index)?);
        }
        return Ok(Trigger::AnyOf(all));
    }
    let explicit_direction = t.contains_key("direction");
    let direction = match t.get("direction") {
        None => Direction::Either,
        Some(toml::Value::String(s)) => match s.as_str() {
            "rising" => Direction::Rising,
            "falling" => Direction::Falling,
            "either" => Direction::Either,
            _ => {
                return Err(invalid(
                    format!("{key}.direction"),
                    format!("'{s}' is not one of rising, falling, either"),
                ))
            }
        },
        Some(_) => {
            return Err(invalid(
                format!("{key}.direction"),
                "must be a string: rising, falling or either",
            ))
        }
    };
    let keys: Vec<&str> = t
        .keys()
        .map(|k| k.as_str())
        .filter(|k| *k != "direction")
        .collect();
    let one = |trigger: Trigger| {
        if keys.len() == 1 {
            Ok(trigger)
        } else {
            Err(invalid(
                key,
                format!(
                    "give exactly one start condition, found: {}",
                    keys.join(", ")
                ),
            ))
        }
    };
    if t.contains_key("quantity") {
        let Some(toml::Value::String(name)) = t.get("quantity") else {
            return Err(invalid(
                format!("{key}.quantity"),
                "must be a quantity name",
            ));
        };
        let quantity = Quantity::from_name(name).ok_or_else(|| {
            invalid(
                format!("{key}.quantity"),
                format!("unknown quantity '{name}'"),
            )
        })?;
        if !t.contains_key("value") {
            // A misspelt `value` is named where it is written.
            let misspelt = keys
                .iter()
                .find(|k| **k != "quantity" && strsim::levenshtein(k, "value") <= 2);
            return Err(match misspelt {
                Some(k) => invalid(
                    format!("{key}.{k}"),
                    format!("unknown key `{k}`; did you mean `value`, which `quantity` needs?"),
                ),
                None => invalid(key, "`quantity` needs a `value`"),
            });
        }
        if keys.len() != 2 {
            return Err(invalid(
                key,
                format!(
                    "give `quantity`, `value` and optionally `direction`; found: {}",
                    keys.join(", ")
                ),
            ));
        }
        let value = number("value")?;
        let direction = wrapping_direction(key, quantity, direction, explicit_direction)?;
        return Ok(Trigger::Crossing {
            quantity,
            value,
            direction,
        });
    }
    let Some(&first) = keys.first() else {
        return Err(invalid(
            key,
            "empty start condition: give e.g. time_s, elapsed_s, burnout, apogee, perigee or a quantity",
        ));
    };
    match first {
        "time_s" => one(Trigger::Time(non_negative(&format!("{key}.time_s"), number("time_s")?)?)),
        "elapsed_s" => one(Trigger::Elapsed(non_negative(&format!("{key}.elapsed_s"), number("elapsed_s")?)?)),
        "burnout" => match &t["burnout"] {
            toml::Value::String(s) => one(Trigger::Burnout(stage_index(&format!("{key}.burnout"), s)?)),
            _ => Err(invalid(format!("{key}.burnout"), "must name a stage")),
        },
        "apogee" => match &t["apogee"] {
            toml::Value::Boolean(true) => one(Trigger::Crossing {
                quantity: Quantity::Vr,
                value: 0.0,
                direction: Direction::Falling,
            }),
            _ => Err(invalid(format!("{key}.apogee"), "write apogee = true")),
        },
        "perigee" => match &t["perigee"] {
            toml::Value::Boolean(true) => one(Trigger::Crossing {
                quantity: Quantity::Vr,
                value: 0.0,
                direction: Direction::Rising,
            }),
            _ => Err(invalid(format!("{key}.perigee"), "write perigee = true")),
        },
        name => match Quantity::from_name(name) {
            Some(quantity) => one(Trigger::Crossing {
                quantity,
                value: number(name)?,
                direction: wrapping_direction(key, quantity, direction, explicit_direction)?,
            }),
            None => Err(invalid(
                format!("{key}.{name}"),
                format!("unknown start condition '{name}': use time_s, elapsed_s, burnout, apogee, perigee, quantity/value, or a quantity name such as altitude_m"),
            )),
        },
    }
}

/// The lists of stage and mass names a phase or side event acts on.
type ActionLists<'a> = (
    &'a [String],
    &'a [String],
    &'a [String],
    Option<&'a BTreeMap<String, f64>>,
);

/// The actions under key `k`: jettison, cutoff, ignite and throttle, by name.
fn build_actions(k: &str, lists: ActionLists<'_>, vehicle: &Vehicle) -> Result<Actions, Invalid> {
    let (jettison, cutoff, ignite, throttle) = lists;
    let stage_index = |key: &str, name: &str| stage_index(vehicle, key, name);
    let mut actions = Actions::default();
    for (j, name) in jettison.iter().enumerate() {
        let key = format!("{k}.jettison[{j}]");
        if let Some(s) = vehicle.stages.iter().position(|s| &s.name == name) {
            actions.jettison_stages.push(s);
        } else if let Some(m) = vehicle.jettisonables.iter().position(|m| &m.name == name) {
            actions.jettison_masses.push(m);
        } else {
            let masses: Vec<&str> = vehicle
                .jettisonables
                .iter()
                .map(|m| m.name.as_str())
                .collect();
            return Err(invalid(
                key,
                format!(
                    "'{name}' is neither a stage nor a vehicle.jettison mass (the stages are: {}; the masses: {})",
                    stage_names(vehicle),
                    if masses.is_empty() { "none".to_string() } else { masses.join(", ") }
                ),
            ));
        }
    }
    for (j, name) in cutoff.iter().enumerate() {
        actions
            .cutoff
            .push(stage_index(&format!("{k}.cutoff[{j}]"), name)?);
    }
    for (j, name) in ignite.iter().enumerate() {
        actions
            .ignite
            .push(stage_index(&format!("{k}.ignite[{j}]"), name)?);
    }
    for (name, &value) in throttle.into_iter().flatten() {
        let key = format!("{k}.throttle.{name}");
        let s = stage_index(&key, name)?;
        let e = &vehicle.stages[s].engine;
        if !(value >= e.throttle_min && value <= e.throttle_max) {
            return Err(invalid(
                key,
                format!(
                    "{value} is outside the stage's throttle range [{}, {}]",
                    e.throttle_min, e.throttle_max
                ),
            ));
        }
        actions.throttle.push((s, value));
    }
    Ok(actions)
}

fn stage_index(vehicle: &Vehicle, key: &str, name: &str) -> Result<usize, Invalid> {
    vehicle
        .stages
        .iter()
        .position(|s| s.name == name)
        .ok_or_else(|| {
            invalid(
                key,
                format!(
                    "no stage named '{name}' in vehicle.stages (they are: {})",
                    stage_names(vehicle)
                ),
            )
        })
}

fn stage_names(vehicle: &Vehicle) -> String {
    let names: Vec<&str> = vehicle.stages.iter().map(|s| s.name.as_str()).collect();
    names.join(", ")
}

/// A quantity that wraps (time to apogee, true anomaly) is a crossing trigger only in the
/// direction it moves on a Kepler orbit, which is also its default: its jump is a sign change the
/// other way, half a wrap from the trigger value (`mission`), so it never fires the phase.
fn wrapping_direction(
    key: &str,
    quantity: Quantity,
    direction: Direction,
    explicit: bool,
) -> Result<Direction, Invalid> {
    let Some(natural) = quantity.natural_direction() else {
        return Ok(direction);
    };
    if !explicit || direction == natural {
        return Ok(natural);
    }
    let (name, word) = match natural {
        Direction::Falling => ("falling", "falls"),
        _ => ("rising", "rises"),
    };
    let (jump, instead) = match quantity {
        Quantity::TimeToApogee => (
            "jumps from 0 to a full period at every apogee",
            "use direction = \"falling\" (the default), `apogee = true` for the apogee itself, or `elapsed_s` for a fixed coast",
        ),
        _ => (
            "jumps from 180 to -180 at every apogee",
            "use direction = \"rising\" (the default), `apogee = true` / `perigee = true` for the apsides, or `elapsed_s` for a fixed coast",
        ),
    };
    Err(invalid(
        format!("{key}.direction"),
        format!(
            "{} {jump} and only {word} in between on a coast, so it can start a phase only {name}: {instead}",
            quantity.name()
        ),
    ))
}
