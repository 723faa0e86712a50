//! Problem files: the TOML schema, its validation, and the build into a [`Mission`] and, for an
//! `[optimize]` section, a typed [`Formulation`]. One module per section of the file, each with
//! its serde struct beside its build; `keypath` is the one grammar for dotted paths, `errors`
//! places messages in the source, `checks` holds the shared checks. Every dimensional key carries
//! its unit in its name; angles in files are degrees. The format is `docs/problem-format.md`.

mod checks;
mod environment;
mod errors;
mod integrator;
pub mod keypath;
mod launch;
mod optimize;
mod optimum;
mod phases;
mod steering;
mod tables;
mod vehicle;

pub use checks::Invalid;
pub use environment::{AtmosphereConfig, AtmosphereModel, EarthConfig, EarthModel, WindConfig};
pub use errors::{CsvPlace, ProblemError};
pub use integrator::{IntegratorConfig, MethodName};
pub use launch::LaunchConfig;
pub use optimize::{
    FiniteDifference, ObjectiveConfig, OptimizeConfig, OptimizerSettingsConfig, PathConfig,
    PerElement, TerminalConfig, VariableConfig,
};
pub use optimum::optimum_toml;
pub use phases::{PhaseConfig, SideEventConfig};
pub use steering::{Interpolation, SteeringConfig};
pub use tables::CsvTable;
pub use vehicle::{
    AeroConfig, CoefConfig, CoefTable, MassConfig, StageConfig, TableValues, ThrustProfileConfig,
    VehicleConfig,
};

use crate::design::DesignedLaw;
use crate::dynamics::Environment;
use crate::mission::{Keep, Mission};
use crate::optimizer::formulation::Formulation;
use checks::{invalid, positive};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProblemConfig {
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub earth: EarthConfig,
    #[serde(default)]
    pub atmosphere: AtmosphereConfig,
    pub wind: Option<WindConfig>,
    pub launch: LaunchConfig,
    pub vehicle: VehicleConfig,
    #[serde(default)]
    pub aero: BTreeMap<String, AeroConfig>,
    pub phases: Vec<PhaseConfig>,
    #[serde(default)]
    pub side_events: Vec<SideEventConfig>,
    #[serde(default)]
    pub integrator: IntegratorConfig,
    #[serde(default)]
    pub output: OutputConfig,
    /// Read by `ascent optimize`; validated at load, ignored by `simulate`.
    pub optimize: Option<OptimizeConfig>,
}

/// Finest output sampling a file may ask for (s).
const MIN_OUTPUT_INTERVAL_S: f64 = 1e-3;

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    pub interval_s: Option<f64>,
}

/// A loaded, validated problem: its source, the tables it read from CSV files, its schema values,
/// its mission and, when it has an `[optimize]` section, what to optimize.
#[derive(Debug, Clone)]
pub struct Problem {
    pub file: String,
    pub source: String,
    pub tables: Vec<CsvTable>,
    pub config: ProblemConfig,
    pub mission: Mission,
    pub formulation: Option<Formulation>,
}

impl Problem {
    /// An error about `key` of this problem's file, placed at its line and column.
    pub fn error_at(&self, key: &str, message: impl Into<String>) -> ProblemError {
        let inv = Invalid {
            key: key.into(),
            message: message.into(),
        };
        tables::place(&self.source, &self.file, &self.tables, inv)
    }

    /// Everything the problem was read from: its text, then each CSV table's key, path and text
    /// (just the text when it reads none), for hashes that must change when any input does.
    pub fn inputs(&self) -> Vec<u8> {
        let mut bytes = self.source.as_bytes().to_vec();
        for t in &self.tables {
            for part in [
                "\0csv\0",
                &t.key.to_string(),
                "\0",
                &t.path.display().to_string(),
                "\0",
                &t.text,
            ] {
                bytes.extend_from_slice(part.as_bytes());
            }
        }
        bytes
    }
}

/// Read, parse and validate a problem file; its CSV tables are read from its folder.
pub fn load(path: &Path) -> Result<Problem, ProblemError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| ProblemError::Io {
        file: file.clone(),
        source,
    })?;
    let source = std::str::from_utf8(&bytes).map_err(|e| errors::not_utf8(&bytes, &file, &e))?;
    parse_in(source, &file, path.parent().unwrap_or(Path::new("")))
}

/// Parse and validate problem text; `file` names it in errors. A table given as a CSV file is
/// refused: there is no folder to find it in (see [`parse_in`]).
pub fn parse(source: &str, file: &str) -> Result<Problem, ProblemError> {
    parse_from(source, file, None)
}

/// Parse and validate the text of a problem file that lies in `dir`, where its CSV tables are.
pub fn parse_in(source: &str, file: &str, dir: &Path) -> Result<Problem, ProblemError> {
    parse_from(source, file, Some(dir))
}

fn parse_from(source: &str, file: &str, dir: Option<&Path>) -> Result<Problem, ProblemError> {
    let toml_error = |e: toml::de::Error| errors::deserialize_error(source, file, &e);
    let mut root = toml::de::DeTable::parse(source).map_err(toml_error)?;
    let tables = tables::read_all(root.get_ref(), source, file, dir)?;
    let numbers = tables::numbers(&tables);
    tables::insert(root.get_mut(), &numbers, &tables, source, file)?;
    let config =
        ProblemConfig::deserialize(toml::de::Deserializer::from(root)).map_err(toml_error)?;
    let place = |inv| tables::place(source, file, &tables, inv);
    let (mission, laws) = config.build().map_err(place)?;
    let formulation = config
        .optimize
        .as_ref()
        .map(|o| o.build(&config, &mission, &laws))
        .transpose()
        .map_err(place)?;
    Ok(Problem {
        file: file.to_string(),
        source: source.to_string(),
        tables,
        config,
        mission,
        formulation,
    })
}

impl ProblemConfig {
    /// Validate and convert to SI radians: the mission, and the phases' laws that have
    /// parameters (for the design).
    pub fn build(&self) -> Result<(Mission, Vec<DesignedLaw>), Invalid> {
        if self.name.trim().is_empty() {
            return Err(invalid("name", "must not be empty"));
        }
        let earth = self.earth.build()?;
        let atmosphere = self.atmosphere.build()?;
        let wind = self.wind.as_ref().map(|w| w.build()).transpose()?;
        let vehicle = self.vehicle.build()?;
        let mut aero_names: Vec<&String> = Vec::new();
        let mut aero = Vec::new();
        for (name, a) in &self.aero {
            aero.push(a.build(&format!("aero.{name}"))?);
            aero_names.push(name);
        }
        let start = self.launch.build(&earth, vehicle.initial_mass())?;
        let env = Environment {
            earth,
            atmosphere,
            wind,
            plane: start.plane,
        };
        let (integrator, max_time_s) = self.integrator.build_global()?;
        let (phases, laws) = self.build_phases(&vehicle, &aero_names, &integrator)?;
        let output_interval_s = self
            .output
            .interval_s
            .map(|v| match positive("output.interval_s", v)? {
                v if v < MIN_OUTPUT_INTERVAL_S => Err(invalid(
                    "output.interval_s",
                    format!("must be at least {MIN_OUTPUT_INTERVAL_S:e} s (leave it out to write every step), got {v:e}"),
                )),
                v => Ok(v),
            })
            .transpose()?;
        let mission = Mission {
            side_events: self.build_side_events(&vehicle)?,
            name: self.name.clone(),
            env,
            vehicle,
            aero,
            initial_state: start.state,
            rail: start.rail,
            impact_altitude_m: start.impact_altitude_m,
            phases,
            integrator,
            max_time_s,
            output_interval_s,
            path_grid: None,
            split_at_kinks: false,
            keep: Keep::All,
        };
        Ok((mission, laws))
    }
}
