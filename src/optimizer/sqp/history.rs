//! Per-iteration records, the argmin observer that reports them and the history CSV.

use std::fmt;

use argmin::core::observers::Observe;
use argmin::core::{ArgminError, Error, State, KV};
use serde::{Deserialize, Serialize};

use super::{ProgressFn, SqpState};

/// One progress record per iteration, describing the iterate `x_k` the iteration
/// started from, the QP solved there and the step taken from it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IterRecord {
    pub iteration: u64,
    pub objective: f64,
    pub max_violation: f64,
    /// Scaled KKT stationarity with the multipliers of the QP solved at `x_k`.
    pub kkt: f64,
    /// Scaled complementarity with the same multipliers (see
    /// [`SqpResult::complementarity`](super::SqpResult::complementarity)).
    pub complementarity: f64,
    /// Line-search step length taken from `x_k` (0 if the run stopped there).
    pub step: f64,
    /// l1 merit at `x_k` with the penalty used by this iteration.
    pub merit: f64,
    pub penalty: f64,
    /// The QP was the elastic one.
    pub elastic: bool,
    /// The step was the second-order-corrected full step.
    pub corrected: bool,
    /// Evaluations so far, finite differences included.
    pub evaluations: u64,
}

impl IterRecord {
    /// Column titles matching [`IterRecord`]'s `Display`.
    pub fn header() -> String {
        format!(
            "{:>5} {:>16} {:>10} {:>10} {:>10} {:>16} {:>10} {:>3} {:>7} {:>10}",
            "iter",
            "objective",
            "violation",
            "kkt",
            "step",
            "merit",
            "penalty",
            "qp",
            "evals",
            "compl"
        )
    }

    pub(super) fn to_kv(&self) -> KV {
        argmin::kv!(
            "objective" => self.objective;
            "max_violation" => self.max_violation;
            "kkt" => self.kkt;
            "complementarity" => self.complementarity;
            "step" => self.step;
            "merit" => self.merit;
            "penalty" => self.penalty;
            "elastic" => self.elastic;
            "corrected" => self.corrected;
            "evaluations" => self.evaluations;
        )
    }

    fn from_kv(iteration: u64, kv: &KV) -> Result<Self, Error> {
        let missing = |key: &str| ArgminError::NotInitialized {
            text: format!("SQP iteration record lacks {key}"),
        };
        let float = |key: &str| kv.get(key).and_then(|v| v.get_float()).ok_or(missing(key));
        let flag = |key: &str| kv.get(key).and_then(|v| v.get_bool()).ok_or(missing(key));
        Ok(IterRecord {
            iteration,
            objective: float("objective")?,
            max_violation: float("max_violation")?,
            kkt: float("kkt")?,
            complementarity: float("complementarity")?,
            step: float("step")?,
            merit: float("merit")?,
            penalty: float("penalty")?,
            elastic: flag("elastic")?,
            corrected: flag("corrected")?,
            evaluations: kv
                .get("evaluations")
                .and_then(|v| v.get_uint())
                .ok_or(missing("evaluations"))?,
        })
    }
}

impl fmt::Display for IterRecord {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{:>5} {:>16.9e} {:>10.3e} {:>10.3e} {:>10.3e} {:>16.9e} {:>10.3e} {:>3} {:>7} {:>10.3e}",
            self.iteration,
            self.objective,
            self.max_violation,
            self.kkt,
            self.step,
            self.merit,
            self.penalty,
            match (self.elastic, self.corrected) {
                (true, _) => "e",
                (false, true) => "c",
                (false, false) => "",
            },
            self.evaluations,
            self.complementarity
        )
    }
}

/// Argmin observer that passes each iteration's [`IterRecord`] to a callback.
pub struct ProgressObserver {
    callback: ProgressFn,
}

impl ProgressObserver {
    pub fn new(callback: ProgressFn) -> Self {
        ProgressObserver { callback }
    }
}

impl Observe<SqpState> for ProgressObserver {
    fn observe_iter(&mut self, state: &SqpState, kv: &KV) -> Result<(), Error> {
        (self.callback)(&IterRecord::from_kv(state.get_iter(), kv)?);
        Ok(())
    }
}

/// `history.csv`: one row per iteration; columns added later come last.
pub fn history_csv(history: &[IterRecord]) -> Vec<u8> {
    let mut out = String::from(
        "iteration,objective,max_violation,kkt_optimality,step,merit,penalty,elastic,evaluations,complementarity\n",
    );
    for r in history {
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{}\n",
            r.iteration,
            r.objective,
            r.max_violation,
            r.kkt,
            r.step,
            r.merit,
            r.penalty,
            r.elastic,
            r.evaluations,
            r.complementarity
        ));
    }
    out.into_bytes()
}
