//! `[phases.steering]`: the steering law of a phase.

use super::checks::{finite, invalid, positive, table, Invalid};
use crate::design::{Law, PitchRate};
use crate::interp::Interp;
use crate::steering::{Steering, TableVariable};
use serde::Deserialize;

#[derive(Debug, Clone, Copy, Deserialize, Default, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    #[default]
    Linear,
    /// Monotone piecewise cubic (PCHIP).
    Cubic,
    /// One polynomial through every knot, of degree one less than their number.
    Polynomial,
}

/// More knots than this make the polynomial through them oscillate between them (Runge).
const MAX_POLYNOMIAL_KNOTS: usize = 8;

impl Interpolation {
    /// The reading of the table it names, checked against the table's knots at `key`.
    fn interp(self, key: &str, knots: usize) -> Result<Interp, Invalid> {
        Ok(match self {
            Interpolation::Linear => Interp::Linear,
            Interpolation::Cubic => Interp::MonotoneCubic,
            Interpolation::Polynomial if knots > MAX_POLYNOMIAL_KNOTS => {
                return Err(invalid(
                    key,
                    format!(
                        "a polynomial through {knots} knots oscillates between them; use at most \
                         {MAX_POLYNOMIAL_KNOTS}, or `linear` or `cubic` interpolation"
                    ),
                ))
            }
            Interpolation::Polynomial => Interp::Polynomial,
        })
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "law", rename_all = "snake_case", deny_unknown_fields)]
pub enum SteeringConfig {
    Vertical {},
    PitchOver {
        angle_deg: f64,
        duration_s: Option<f64>,
        rate_deg_s: Option<f64>,
    },
    GravityTurn {},
    PitchTable {
        time_s: Option<Vec<f64>>,
        altitude_m: Option<Vec<f64>>,
        speed_m_s: Option<Vec<f64>>,
        /// Omitted when the table is a design variable: the optimizer builds a starting table.
        pitch_deg: Option<Vec<f64>>,
        #[serde(default)]
        interpolation: Interpolation,
    },
    AlphaTable {
        time_s: Vec<f64>,
        /// Omitted when the table is a design variable: the optimizer starts from zero.
        alpha_deg: Option<Vec<f64>>,
        #[serde(default)]
        interpolation: Interpolation,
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
    Prograde {},
    Retrograde {},
}

/// A phase's law as built: the steering it flies, and the law in file units when it has
/// parameters an optimizer can design.
pub(crate) struct BuiltLaw {
    pub steering: Steering,
    pub law: Option<Law>,
    /// The table's values were left out (allowed only when designed); the phase flies a gravity
    /// turn until the optimizer builds its start.
    pub values_left_out: bool,
}

impl SteeringConfig {
    /// `designed(field)`: that field is an optimizer variable, so it may be left out.
    pub(crate) fn build(
        &self,
        key: &str,
        designed: &dyn Fn(&str) -> bool,
    ) -> Result<BuiltLaw, Invalid> {
        let k = |f: &str| format!("{key}.{f}");
        let fixed = |steering| BuiltLaw {
            steering,
            law: None,
            values_left_out: false,
        };
        let law = match self {
            SteeringConfig::Vertical {} => return Ok(fixed(Steering::Vertical)),
            SteeringConfig::GravityTurn {} => return Ok(fixed(Steering::GravityTurn)),
            SteeringConfig::Prograde {} => return Ok(fixed(Steering::Prograde)),
            SteeringConfig::Retrograde {} => return Ok(fixed(Steering::Retrograde)),
            SteeringConfig::PitchOver {
                angle_deg,
                duration_s,
                rate_deg_s,
            } => {
                finite(&k("angle_deg"), *angle_deg)?;
                let rate = match (duration_s, rate_deg_s) {
                    (Some(d), None) => PitchRate::DurationS(positive(&k("duration_s"), *d)?),
                    (None, Some(r)) => PitchRate::DegPerS(positive(&k("rate_deg_s"), *r)?),
                    _ => {
                        return Err(invalid(
                            key,
                            "pitch_over needs exactly one of duration_s or rate_deg_s",
                        ))
                    }
                };
                Law::PitchOver {
                    angle_deg: *angle_deg,
                    rate,
                }
            }
            SteeringConfig::PitchTable {
                time_s,
                altitude_m,
                speed_m_s,
                pitch_deg,
                interpolation,
            } => {
                let given: Vec<(&str, &Vec<f64>, TableVariable)> = [
                    ("time_s", time_s, TableVariable::ElapsedTime),
                    ("altitude_m", altitude_m, TableVariable::Altitude),
                    ("speed_m_s", speed_m_s, TableVariable::Speed),
                ]
                .into_iter()
                .filter_map(|(n, v, var)| v.as_ref().map(|v| (n, v, var)))
                .collect();
                let [(name, x, variable)] = given[..] else {
                    return Err(invalid(
                        key,
                        "pitch_table needs exactly one of time_s, altitude_m, speed_m_s",
                    ));
                };
                let interp = interpolation.interp(&k("interpolation"), x.len())?;
                let Some(pitch_deg) = pitch_deg else {
                    if designed("pitch_deg") && variable == TableVariable::ElapsedTime {
                        table(&k(name), &k(name), x, x)?;
                        return Ok(BuiltLaw {
                            steering: Steering::GravityTurn,
                            law: Some(Law::PitchTable {
                                variable,
                                knots: x.clone(),
                                pitch_deg: Vec::new(),
                                interp,
                            }),
                            values_left_out: true,
                        });
                    }
                    return Err(invalid(
                        key,
                        "missing key `pitch_deg` (it may be left out only when it is an [optimize] variable of a time_s table)",
                    ));
                };
                let rad: Vec<f64> = pitch_deg.iter().map(|d| d.to_radians()).collect();
                table(&k(name), &k("pitch_deg"), x, &rad)?;
                Law::PitchTable {
                    variable,
                    knots: x.clone(),
                    pitch_deg: pitch_deg.clone(),
                    interp,
                }
            }
            SteeringConfig::AlphaTable {
                time_s,
                alpha_deg,
                interpolation,
            } => {
                let interp = interpolation.interp(&k("interpolation"), time_s.len())?;
                let Some(alpha_deg) = alpha_deg else {
                    if designed("alpha_deg") {
                        table(&k("time_s"), &k("time_s"), time_s, time_s)?;
                        return Ok(BuiltLaw {
                            steering: Steering::GravityTurn,
                            law: Some(Law::AlphaTable {
                                knots_s: time_s.clone(),
                                alpha_deg: Vec::new(),
                                interp,
                            }),
                            values_left_out: true,
                        });
                    }
                    return Err(invalid(
                        key,
                        "missing key `alpha_deg` (it may be left out only when it is an [optimize] variable)",
                    ));
                };
                let rad: Vec<f64> = alpha_deg.iter().map(|d| d.to_radians()).collect();
                table(&k("time_s"), &k("alpha_deg"), time_s, &rad)?;
                Law::AlphaTable {
                    knots_s: time_s.clone(),
                    alpha_deg: alpha_deg.clone(),
                    interp,
                }
            }
            SteeringConfig::LinearTangent {
                pitch0_deg,
                tan_rate_per_s,
            } => {
                let p0 = finite(&k("pitch0_deg"), *pitch0_deg)?;
                if p0.abs() >= 90.0 {
                    return Err(invalid(
                        k("pitch0_deg"),
                        "must be strictly between -90 and 90",
                    ));
                }
                Law::LinearTangent {
                    pitch0_deg: p0,
                    tan_rate_per_s: finite(&k("tan_rate_per_s"), *tan_rate_per_s)?,
                }
            }
            SteeringConfig::BilinearTangent {
                a,
                b_per_s,
                c,
                d_per_s,
            } => Law::BilinearTangent {
                a: finite(&k("a"), *a)?,
                b_per_s: finite(&k("b_per_s"), *b_per_s)?,
                c: finite(&k("c"), *c)?,
                d_per_s: finite(&k("d_per_s"), *d_per_s)?,
            },
            SteeringConfig::InertialFixed { pitch_deg } => Law::InertialFixed {
                pitch_deg: finite(&k("pitch_deg"), *pitch_deg)?,
            },
        };
        Ok(BuiltLaw {
            steering: law.steering().map_err(|e| invalid(key, e.to_string()))?,
            law: Some(law),
            values_left_out: false,
        })
    }
}
