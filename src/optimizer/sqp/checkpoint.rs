//! File checkpoints of the SQP solver.

use argmin::core::checkpointing::{Checkpoint, CheckpointingFrequency};
use argmin::core::{Error, TerminationReason, TerminationStatus};
use argmin_checkpointing_file::FileCheckpoint;

use super::driver::Sqp;
use super::SqpState;

/// File checkpoint that, on resume, applies the caller's iteration limit.
pub(super) struct ResumableCheckpoint {
    pub(super) file: FileCheckpoint,
    pub(super) max_iters: u64,
}

impl Checkpoint<Sqp, SqpState> for ResumableCheckpoint {
    fn save(&self, solver: &Sqp, state: &SqpState) -> Result<(), Error> {
        self.file.save(solver, state)
    }

    fn load(&self) -> Result<Option<(Sqp, SqpState)>, Error> {
        let loaded: Option<(Sqp, SqpState)> = self.file.load()?;
        Ok(loaded.map(|(solver, mut state)| {
            state.max_iters = self.max_iters;
            if state.termination_status
                == TerminationStatus::Terminated(TerminationReason::MaxItersReached)
            {
                state.termination_status = TerminationStatus::NotTerminated;
            }
            (solver, state)
        }))
    }

    fn frequency(&self) -> CheckpointingFrequency {
        self.file.frequency
    }
}
