//! `[integrator]` (and a phase's `integrator`): method, step or tolerances, limits.

use super::checks::{invalid, positive, Invalid};
use crate::integrators::{Method, Settings};
use serde::Deserialize;

#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum MethodName {
    Rk4,
    Trapezoidal,
    DormandPrince,
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct IntegratorConfig {
    pub method: Option<MethodName>,
    pub step_s: Option<f64>,
    pub rel_tol: Option<f64>,
    pub abs_tol: Option<f64>,
    pub max_step_s: Option<f64>,
    pub event_tolerance_s: Option<f64>,
    pub max_steps: Option<usize>,
    pub max_time_s: Option<f64>,
}

/// Smallest fixed step accepted (s): below it a flight of minutes takes more steps than any
/// limit allows.
const MIN_STEP_S: f64 = 1e-6;

/// The flight's time limit when the file gives none (s).
const DEFAULT_MAX_TIME_S: f64 = 1.0e7;

/// The integrator a file gets when it names none: Dormand-Prince 5(4) with these relative and
/// absolute tolerances and largest step (s).
const DEFAULT_DORMAND_PRINCE: (f64, f64, f64) = (1e-10, 1e-10, 10.0);

impl IntegratorConfig {
    /// Settings of the whole flight, and its time limit.
    pub(crate) fn build_global(&self) -> Result<(Settings, f64), Invalid> {
        let defaults = Settings {
            method: Method::DormandPrince {
                rel_tol: DEFAULT_DORMAND_PRINCE.0,
                abs_tol: DEFAULT_DORMAND_PRINCE.1,
                max_step_s: DEFAULT_DORMAND_PRINCE.2,
            },
            max_steps: 5_000_000,
            event_time_tol_s: 1e-9,
            first_step_s: None,
        };
        let max_time = self.max_time()?;
        let settings = self.merge("integrator", &defaults, max_time)?;
        Ok((settings, max_time))
    }

    /// The flight's time limit (s), from the top-level [integrator].
    fn max_time(&self) -> Result<f64, Invalid> {
        positive(
            "integrator.max_time_s",
            self.max_time_s.unwrap_or(DEFAULT_MAX_TIME_S),
        )
    }

    /// A phase's settings: the global ones with this phase's keys replaced.
    pub(crate) fn build_override(
        &self,
        key: &str,
        global: &IntegratorConfig,
        base: &Settings,
    ) -> Result<Settings, Invalid> {
        if self.max_steps.is_some() || self.max_time_s.is_some() {
            return Err(invalid(
                key,
                "max_steps and max_time_s belong to the top-level [integrator]",
            ));
        }
        let merged = IntegratorConfig {
            method: self.method.or(global.method),
            step_s: self.step_s.or(global.step_s),
            rel_tol: self.rel_tol.or(global.rel_tol),
            abs_tol: self.abs_tol.or(global.abs_tol),
            max_step_s: self.max_step_s.or(global.max_step_s),
            event_tolerance_s: self.event_tolerance_s.or(global.event_tolerance_s),
            max_steps: None,
            max_time_s: None,
        };
        merged.merge(key, base, global.max_time()?)
    }

    fn merge(&self, key: &str, base: &Settings, max_time_s: f64) -> Result<Settings, Invalid> {
        let k = |f: &str| format!("{key}.{f}");
        let method = match self.method {
            Some(MethodName::Rk4) | Some(MethodName::Trapezoidal) => {
                let step = positive(
                    &k("step_s"),
                    self.step_s
                        .ok_or_else(|| invalid(key, "fixed-step methods need `step_s`"))?,
                )?;
                if step < MIN_STEP_S {
                    return Err(invalid(
                        k("step_s"),
                        format!("must be at least {MIN_STEP_S:e} s, got {step:e}"),
                    ));
                }
                // One step longer than the whole flight may last integrates nothing it flies.
                if step > max_time_s {
                    return Err(invalid(
                        k("step_s"),
                        format!(
                            "must not exceed the flight's time limit integrator.max_time_s = {max_time_s:e} s, got {step:e}"
                        ),
                    ));
                }
                if self.method == Some(MethodName::Rk4) {
                    Method::Rk4 { step_s: step }
                } else {
                    Method::Trapezoidal { step_s: step }
                }
            }
            Some(MethodName::DormandPrince) | None => {
                if self.step_s.is_some() {
                    return Err(invalid(
                        k("step_s"),
                        "step_s is for method = \"rk4\" or \"trapezoidal\"",
                    ));
                }
                let (r0, a0, m0) = match base.method {
                    Method::DormandPrince {
                        rel_tol,
                        abs_tol,
                        max_step_s,
                    } => (rel_tol, abs_tol, max_step_s),
                    _ => DEFAULT_DORMAND_PRINCE,
                };
                Method::DormandPrince {
                    rel_tol: positive(&k("rel_tol"), self.rel_tol.unwrap_or(r0))?,
                    abs_tol: positive(&k("abs_tol"), self.abs_tol.unwrap_or(a0))?,
                    max_step_s: positive(&k("max_step_s"), self.max_step_s.unwrap_or(m0))?,
                }
            }
        };
        Ok(Settings {
            method,
            max_steps: self.max_steps.unwrap_or(base.max_steps),
            event_time_tol_s: positive(
                &k("event_tolerance_s"),
                self.event_tolerance_s.unwrap_or(base.event_time_tol_s),
            )?,
            first_step_s: None,
        })
    }
}
