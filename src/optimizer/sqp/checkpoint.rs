//! File checkpoints of the SQP solver: written atomically (a temporary file in
//! the same folder, synced, then renamed over the checkpoint), tagged with the
//! caller's key of the problem, resumed with the caller's iteration limit.

use std::fs;
use std::io::ErrorKind;
use std::path::PathBuf;

use argmin::core::checkpointing::{Checkpoint, CheckpointingFrequency};
use argmin::core::{Error, TerminationReason, TerminationStatus};
use argmin_checkpointing_file::FileCheckpoint;

use super::driver::Sqp;
use super::{CheckpointSettings, SqpError, SqpState};

pub(super) struct ResumableCheckpoint {
    directory: PathBuf,
    name: String,
    frequency: CheckpointingFrequency,
    key: u64,
    max_iters: u64,
}

impl ResumableCheckpoint {
    pub(super) fn new(settings: &CheckpointSettings, max_iters: u64) -> Self {
        ResumableCheckpoint {
            directory: settings.directory.clone(),
            name: settings.name.clone(),
            frequency: CheckpointingFrequency::Every(settings.every),
            key: settings.key,
            max_iters,
        }
    }

    fn file_name(&self) -> String {
        format!("{}.arg", self.name)
    }

    fn temp_name(&self) -> String {
        format!("{}.arg.tmp", self.name)
    }

    fn file(&self, name: String) -> FileCheckpoint {
        FileCheckpoint {
            frequency: self.frequency,
            directory: self.directory.clone(),
            filename: PathBuf::from(name),
        }
    }

    /// Removes the temporary file of a run killed while saving.
    pub(super) fn remove_stale_temp(&self) -> Result<(), SqpError> {
        let path = self.directory.join(self.temp_name());
        match fs::remove_file(&path) {
            Err(e) if e.kind() != ErrorKind::NotFound => Err(SqpError::Framework(format!(
                "cannot remove the stale checkpoint {}: {e}",
                path.display()
            ))),
            _ => Ok(()),
        }
    }
}

impl Checkpoint<Sqp, SqpState> for ResumableCheckpoint {
    fn save(&self, solver: &Sqp, state: &SqpState) -> Result<(), Error> {
        self.file(self.temp_name()).save(solver, state)?;
        let temp = self.directory.join(self.temp_name());
        fs::File::open(&temp)?.sync_all()?;
        fs::rename(&temp, self.directory.join(self.file_name()))?;
        Ok(())
    }

    fn load(&self) -> Result<Option<(Sqp, SqpState)>, Error> {
        let loaded: Option<(Sqp, SqpState)> = self.file(self.file_name()).load()?;
        let Some((solver, mut state)) = loaded else {
            return Ok(None);
        };
        let found = solver.checkpoint_key();
        if found != Some(self.key) {
            return Err(SqpError::ForeignCheckpoint {
                path: self.directory.join(self.file_name()),
                expected: self.key,
                found,
            }
            .into());
        }
        state.max_iters = self.max_iters;
        if state.termination_status
            == TerminationStatus::Terminated(TerminationReason::MaxItersReached)
        {
            state.termination_status = TerminationStatus::NotTerminated;
        }
        Ok(Some((solver, state)))
    }

    fn frequency(&self) -> CheckpointingFrequency {
        self.frequency
    }
}
