//! Problem files: the TOML schema, validation, and the build into a [`Mission`].
//!
//! Every dimensional key carries its unit in its name; angles in files are degrees.
//! The format is documented in `docs/problem-format.md`.

use crate::atmosphere::{Atmosphere, AtmosphereTable};
use crate::dynamics::{Environment, Plane, Wind};
use crate::earth::{Earth, Shape};
use crate::integrators::{Direction, Method, Settings};
use crate::interp::{Table1, Table2};
use crate::launch;
use crate::mission::{Actions, AeroChoice, Mission, Phase, Rail, Trigger};
use crate::quantity::Quantity;
use crate::steering::{Steering, TableVariable};
use crate::vehicle::{
    Aero, AeroModel, Coefficient, Engine, Jettisonable, Stage, ThrustCurve, Vehicle,
};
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
    pub integrator: IntegratorConfig,
    #[serde(default)]
    pub output: OutputConfig,
    /// Read by `ascent optimize` (see `optimizer::shooting`); ignored by `simulate`.
    pub optimize: Option<OptimizeConfig>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptimizeConfig {
    pub objective: ObjectiveConfig,
    pub variables: Vec<VariableConfig>,
    #[serde(default)]
    pub terminal: Vec<TerminalConfig>,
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
    pub while_q_above_pa: Option<f64>,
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
}

#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum EarthModel {
    Spherical,
    Wgs84,
    Flat,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EarthConfig {
    pub model: EarthModel,
    pub radius_m: Option<f64>,
    pub equatorial_radius_m: Option<f64>,
    pub polar_radius_m: Option<f64>,
    pub mu_m3_s2: Option<f64>,
    pub rotation_rad_s: Option<f64>,
    #[serde(default)]
    pub j2: f64,
    pub gravity_m_s2: Option<f64>,
}

#[derive(Debug, Clone, Copy, Deserialize, Default, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum AtmosphereModel {
    #[default]
    Us1976,
    Exponential,
    Table,
    Vacuum,
}

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct AtmosphereConfig {
    #[serde(default)]
    pub model: AtmosphereModel,
    pub density0_kg_m3: Option<f64>,
    pub scale_height_m: Option<f64>,
    pub speed_of_sound_m_s: Option<f64>,
    pub altitude_m: Option<Vec<f64>>,
    pub density_kg_m3: Option<Vec<f64>>,
    pub pressure_pa: Option<Vec<f64>>,
    pub temperature_k: Option<Vec<f64>>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WindConfig {
    pub altitude_m: Vec<f64>,
    pub speed_m_s: Vec<f64>,
    pub from_azimuth_deg: Vec<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum LaunchConfig {
    Ground {
        latitude_deg: f64,
        #[serde(default)]
        altitude_m: f64,
        #[serde(default = "due_east")]
        azimuth_deg: f64,
        #[serde(default)]
        speed_m_s: f64,
        #[serde(default = "vertical")]
        flight_path_angle_deg: f64,
        impact_altitude_m: Option<f64>,
    },
    Rail {
        latitude_deg: f64,
        #[serde(default)]
        altitude_m: f64,
        #[serde(default = "due_east")]
        azimuth_deg: f64,
        rail_length_m: f64,
        elevation_deg: f64,
        #[serde(default)]
        friction_coefficient: f64,
        impact_altitude_m: Option<f64>,
    },
    Air {
        #[serde(default)]
        latitude_deg: f64,
        altitude_m: f64,
        #[serde(default = "due_east")]
        azimuth_deg: f64,
        speed_m_s: f64,
        #[serde(default)]
        flight_path_angle_deg: f64,
        impact_altitude_m: Option<f64>,
    },
    Orbit {
        semi_major_axis_m: f64,
        eccentricity: f64,
        #[serde(default)]
        true_anomaly_deg: f64,
        #[serde(default)]
        latitude_deg: f64,
        #[serde(default = "due_east")]
        azimuth_deg: f64,
    },
}

fn due_east() -> f64 {
    90.0
}
fn vertical() -> f64 {
    90.0
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleConfig {
    #[serde(default)]
    pub payload_mass_kg: f64,
    #[serde(default)]
    pub stages: Vec<StageConfig>,
    #[serde(default)]
    pub jettison: Vec<MassConfig>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageConfig {
    pub name: String,
    pub dry_mass_kg: f64,
    pub propellant_mass_kg: f64,
    pub thrust_vac_n: Option<f64>,
    pub isp_vac_s: Option<f64>,
    #[serde(default)]
    pub exit_area_m2: f64,
    pub throttle_min: Option<f64>,
    pub throttle_max: Option<f64>,
    pub thrust_profile: Option<ThrustProfileConfig>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThrustProfileConfig {
    pub burn_time_s: Vec<f64>,
    pub thrust_vac_n: Vec<f64>,
    pub isp_vac_s: Option<Vec<f64>>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MassConfig {
    pub name: String,
    pub mass_kg: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AeroConfig {
    pub reference_area_m2: Option<f64>,
    pub cd: Option<CoefConfig>,
    pub cl: Option<CoefConfig>,
    pub ca: Option<CoefConfig>,
    pub cn: Option<CoefConfig>,
    pub cl_alpha_per_deg: Option<f64>,
    pub ballistic_coefficient_kg_m2: Option<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum CoefConfig {
    Value(f64),
    Table(CoefTable),
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoefTable {
    pub mach: Option<Vec<f64>>,
    pub alpha_deg: Option<Vec<f64>>,
    pub values: TableValues,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum TableValues {
    Row(Vec<f64>),
    Grid(Vec<Vec<f64>>),
}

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
}

#[derive(Debug, Clone, Copy, Deserialize, Default, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    #[default]
    Linear,
    Cubic,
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

#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    pub interval_s: Option<f64>,
}

/// A value that fails validation: the key (dotted path) and what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct Invalid {
    pub key: String,
    pub message: String,
}

fn invalid(key: impl Into<String>, message: impl Into<String>) -> Invalid {
    Invalid {
        key: key.into(),
        message: message.into(),
    }
}

/// Everything that can be wrong with a problem file.
#[derive(Debug, thiserror::Error)]
pub enum ProblemError {
    #[error("{file}: cannot read the file: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}{}: {}{message}", at(*.line, *.column), key.as_ref().map(|k| format!("key `{k}`: ")).unwrap_or_default())]
    Invalid {
        file: String,
        key: Option<String>,
        line: Option<usize>,
        column: Option<usize>,
        message: String,
    },
}

fn at(line: Option<usize>, column: Option<usize>) -> String {
    match (line, column) {
        (Some(l), Some(c)) => format!(":{l}:{c}"),
        (Some(l), None) => format!(":{l}"),
        _ => String::new(),
    }
}

/// A loaded, validated problem: its source, its value tree (for design edits) and its mission.
#[derive(Debug, Clone)]
pub struct Problem {
    pub file: String,
    pub source: String,
    pub value: toml::Value,
    pub config: ProblemConfig,
    pub mission: Mission,
}

/// Read, parse and validate a problem file.
pub fn load(path: &Path) -> Result<Problem, ProblemError> {
    let file = path.display().to_string();
    let source = std::fs::read_to_string(path).map_err(|source| ProblemError::Io {
        file: file.clone(),
        source,
    })?;
    parse(&source, &file)
}

/// Parse and validate problem text; `file` names it in errors.
/// An error at a place in the source, with the key when known.
fn located(
    source: &str,
    file: &str,
    span: Option<std::ops::Range<usize>>,
    key: Option<String>,
    message: String,
) -> ProblemError {
    let (line, column) = span
        .map(|s| line_column(source, s.start))
        .map_or((None, None), |(l, c)| (Some(l), Some(c)));
    ProblemError::Invalid {
        file: file.to_string(),
        key,
        line,
        column,
        message,
    }
}

/// A serde error in words a user can act on: the dotted key, its place, what is wrong.
fn deserialize_error(source: &str, file: &str, e: &toml::de::Error) -> ProblemError {
    let message = e.message().trim().to_string();
    let Some(span) = e.span() else {
        return located(source, file, None, None, message);
    };
    // Not TOML at all: there is no key to name, only the place.
    if toml::de::DeTable::parse(source).is_err() {
        return located(
            source,
            file,
            Some(span),
            None,
            format!("invalid TOML: {message}"),
        );
    }
    let quoted = |prefix: &str| {
        message
            .strip_prefix(prefix)
            .and_then(|m| m.split('`').next())
            .map(str::to_string)
    };
    let (unknown, missing) = (quoted("unknown field `"), quoted("missing field `"));
    let Some((mut key, mut span)) = key_at(source, span.start, unknown.as_deref()) else {
        return located(source, file, Some(span), None, message);
    };
    let mut message = message
        .replacen("unknown field", "unknown key", 1)
        .replace("expected f64", "expected a number");
    if let Some(field) = missing {
        key = format!("{key}.{field}");
        message = format!("missing required key `{field}`");
    }
    // serde's "data did not match any variant of untagged enum X" says nothing useful: explain.
    if let Some(name) = message
        .strip_prefix("data did not match any variant of untagged enum ")
        .map(str::to_string)
    {
        let lookup = |key: &str| -> Option<toml::Value> {
            let mut v: toml::Value = toml::from_str(source).ok()?;
            for seg in segments(key) {
                v = match seg {
                    Segment::Key(k) => v.get(k.as_str())?.clone(),
                    Segment::Index(i) => v.get(i)?.clone(),
                };
            }
            Some(v)
        };
        let values_help = "`values` must be a list of numbers (a table against mach or alpha_deg), \
                           or a list of rows of numbers (one row per mach value, one number per alpha_deg value)";
        message = match name.as_str() {
            "CoefConfig" => match lookup(&key) {
                Some(v @ toml::Value::Table(_)) => match CoefTable::deserialize(v) {
                    Err(inner) => {
                        let inner = inner.message().trim().to_string();
                        if let Some(field) = inner.strip_prefix("unknown field `").and_then(|m| m.split('`').next()) {
                            key = format!("{key}.{field}");
                            span = span_of(source, &key).unwrap_or(span);
                            inner.replacen("unknown field", "unknown key", 1)
                        } else if let Some(field) = inner.strip_prefix("missing field `").and_then(|m| m.split('`').next()) {
                            format!("a coefficient table is missing required key `{field}`")
                        } else if inner.contains("untagged enum TableValues") {
                            key = format!("{key}.values");
                            span = span_of(source, &key).unwrap_or(span);
                            values_help.to_string()
                        } else {
                            inner
                        }
                    }
                    Ok(_) => "must be a number or a coefficient table".to_string(),
                },
                other => format!(
                    "must be a number or a table {{ mach = [...], alpha_deg = [...], values = [...] }}, got {}",
                    other.map_or("nothing", |v| v.type_str())
                ),
            },
            "TableValues" => values_help.to_string(),
            "PerElement" => "must be a number, or a list of numbers (one per table element)".to_string(),
            _ => message,
        };
    }
    located(source, file, Some(span), Some(key), message)
}

pub fn parse(source: &str, file: &str) -> Result<Problem, ProblemError> {
    let config: ProblemConfig =
        toml::from_str(source).map_err(|e| deserialize_error(source, file, &e))?;
    let value: toml::Value = toml::from_str(source)
        .map_err(|e| located(source, file, e.span(), None, e.message().to_string()))?;
    let mission = config.build().map_err(|inv| {
        located(
            source,
            file,
            span_of(source, &inv.key),
            Some(inv.key),
            inv.message,
        )
    })?;
    Ok(Problem {
        file: file.to_string(),
        source: source.to_string(),
        value,
        config,
        mission,
    })
}

/// 1-based line and column of a byte offset.
fn line_column(source: &str, offset: usize) -> (usize, usize) {
    let before = &source[..offset.min(source.len())];
    let line = before.matches('\n').count() + 1;
    let column = before
        .rfind('\n')
        .map_or(before.len(), |i| before.len() - i - 1)
        + 1;
    (line, column)
}

/// Path segments of a dotted key such as `vehicle.stages[1].dry_mass_kg`.
fn segments(key: &str) -> Vec<Segment> {
    let mut out = Vec::new();
    for part in key.split('.') {
        let mut rest = part;
        if let Some(i) = rest.find('[') {
            out.push(Segment::Key(rest[..i].to_string()));
            rest = &rest[i..];
            while let Some(end) = rest.find(']') {
                if let Ok(n) = rest[1..end].parse() {
                    out.push(Segment::Index(n));
                }
                rest = &rest[end + 1..];
            }
        } else {
            out.push(Segment::Key(rest.to_string()));
        }
    }
    out
}

enum Segment {
    Key(String),
    Index(usize),
}

/// Source span of a dotted key's value, if the key is in the file.
fn span_of(source: &str, key: &str) -> Option<std::ops::Range<usize>> {
    use toml::de::{DeTable, DeValue};
    let root = DeTable::parse(source).ok()?;
    let mut span = root.span();
    let mut current: Option<&DeValue> = None;
    let mut table = Some(root.get_ref());
    for seg in segments(key) {
        let next = match (&seg, table, current) {
            (Segment::Key(k), Some(t), _) => t.get(k.as_str()),
            (Segment::Index(i), _, Some(DeValue::Array(a))) => a.get(*i),
            _ => None,
        };
        let Some(v) = next else { break };
        span = v.span();
        current = Some(v.get_ref());
        table = v.get_ref().as_table();
    }
    Some(span)
}

/// The dotted key at a byte offset: the innermost key or value whose span contains it, with that
/// span. Header tables (`[a.b]`, `[[a]]`) span only their header line, so every node is searched.
/// With `child`, that key inside the found table is returned instead (it names an unknown key).
fn key_at(
    source: &str,
    offset: usize,
    child: Option<&str>,
) -> Option<(String, std::ops::Range<usize>)> {
    use toml::de::{DeTable, DeValue};
    type Span = std::ops::Range<usize>;
    fn walk(v: &DeValue, path: &str, out: &mut Vec<(String, Span, Span)>) {
        match v {
            DeValue::Table(t) => {
                for (k, v) in t.iter() {
                    let p = if path.is_empty() {
                        k.get_ref().to_string()
                    } else {
                        format!("{path}.{}", k.get_ref())
                    };
                    out.push((p.clone(), k.span(), v.span()));
                    walk(v.get_ref(), &p, out);
                }
            }
            DeValue::Array(a) => {
                for (i, v) in a.iter().enumerate() {
                    let p = format!("{path}[{i}]");
                    out.push((p.clone(), v.span(), v.span()));
                    walk(v.get_ref(), &p, out);
                }
            }
            _ => {}
        }
    }
    let root = DeTable::parse(source).ok()?;
    let mut nodes = Vec::new();
    walk(&DeValue::Table(root.get_ref().clone()), "", &mut nodes);
    // Smallest span containing the offset; on a tie the deeper key (`[[a]]` is both `a` and `a[0]`).
    let (key, span) = nodes
        .iter()
        .flat_map(|(p, ks, vs)| [(p, ks), (p, vs)])
        .filter(|(_, s)| s.start <= offset && offset <= s.end)
        .min_by_key(|(p, s)| (s.end - s.start, usize::MAX - p.len()))
        .map(|(p, s)| (p.clone(), s.clone()))?;
    if let Some(c) = child {
        let want = format!("{key}.{c}");
        if let Some((p, ks, _)) = nodes.iter().find(|(p, ..)| *p == want) {
            return Some((p.clone(), ks.clone()));
        }
    }
    Some((key, span))
}

// ---------- validation helpers ----------

fn finite(key: &str, v: f64) -> Result<f64, Invalid> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(key, format!("must be a finite number, got {v}")))
    }
}

fn positive(key: &str, v: f64) -> Result<f64, Invalid> {
    if finite(key, v)? > 0.0 {
        Ok(v)
    } else {
        Err(invalid(key, format!("must be positive, got {v}")))
    }
}

fn non_negative(key: &str, v: f64) -> Result<f64, Invalid> {
    if finite(key, v)? >= 0.0 {
        Ok(v)
    } else {
        Err(invalid(key, format!("must not be negative, got {v}")))
    }
}

fn table(key_x: &str, key_y: &str, x: &[f64], y: &[f64]) -> Result<Table1, Invalid> {
    for (i, v) in x.iter().enumerate() {
        finite(&format!("{key_x}[{i}]"), *v)?;
    }
    for (i, v) in y.iter().enumerate() {
        finite(&format!("{key_y}[{i}]"), *v)?;
    }
    if x.len() != y.len() {
        return Err(invalid(
            key_y,
            format!(
                "has {} values but `{key_x}` has {} (tables must not be ragged)",
                y.len(),
                x.len()
            ),
        ));
    }
    Table1::new(x.to_vec(), y.to_vec()).map_err(|e| match e {
        crate::interp::TableError::NotIncreasing { index, .. } => invalid(
            format!("{key_x}[{index}]"),
            format!(
                "must be strictly increasing: element [{index}] is not greater than element [{}]",
                index - 1
            ),
        ),
        crate::interp::TableError::Empty { .. } => {
            invalid(key_x, "must not be empty: a table needs at least one point")
        }
        e => invalid(key_x, e.to_string()),
    })
}

impl ProblemConfig {
    /// Validate and convert to SI radians.
    pub fn build(&self) -> Result<Mission, Invalid> {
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
        let (plane, initial_state, rail, impact_altitude_m) =
            self.launch.build(&earth, vehicle.initial_mass())?;
        let env = Environment {
            earth,
            atmosphere,
            wind,
            plane,
        };
        let (integrator, max_time_s) = self.integrator.build_global()?;
        let phases = self.build_phases(&vehicle, &aero_names, &integrator)?;
        let output_interval_s = self
            .output
            .interval_s
            .map(|v| positive("output.interval_s", v))
            .transpose()?;
        Ok(Mission {
            name: self.name.clone(),
            env,
            vehicle,
            aero,
            initial_state,
            rail,
            impact_altitude_m,
            phases,
            integrator,
            max_time_s,
            output_interval_s,
        })
    }

    fn build_phases(
        &self,
        vehicle: &Vehicle,
        aero_names: &[&String],
        integrator: &Settings,
    ) -> Result<Vec<Phase>, Invalid> {
        if self.phases.is_empty() {
            return Err(invalid("phases", "at least one phase is needed"));
        }
        let stage_index = |key: &str, name: &str| {
            vehicle
                .stages
                .iter()
                .position(|s| s.name == name)
                .ok_or_else(|| invalid(key, format!("no stage named '{name}' in vehicle.stages")))
        };
        let mut phases = Vec::new();
        let mut names: Vec<&str> = Vec::new();
        for (i, p) in self.phases.iter().enumerate() {
            let k = format!("phases[{i}]");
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
            let mut actions = Actions::default();
            for (j, name) in p.jettison.iter().enumerate() {
                let key = format!("{k}.jettison[{j}]");
                if let Some(s) = vehicle.stages.iter().position(|s| &s.name == name) {
                    actions.jettison_stages.push(s);
                } else if let Some(m) = vehicle.jettisonables.iter().position(|m| &m.name == name) {
                    actions.jettison_masses.push(m);
                } else {
                    return Err(invalid(
                        key,
                        format!("'{name}' is neither a stage nor a vehicle.jettison mass"),
                    ));
                }
            }
            for (j, name) in p.cutoff.iter().enumerate() {
                actions
                    .cutoff
                    .push(stage_index(&format!("{k}.cutoff[{j}]"), name)?);
            }
            for (j, name) in p.ignite.iter().enumerate() {
                actions
                    .ignite
                    .push(stage_index(&format!("{k}.ignite[{j}]"), name)?);
            }
            for (name, &value) in p.throttle.iter().flatten() {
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
            let steering = p
                .steering
                .as_ref()
                .map(|s| {
                    // A table the optimizer designs may leave its values out (see optimizer::shooting).
                    let designed = |field: &str| {
                        self.optimize.as_ref().is_some_and(|o| {
                            o.variables.iter().any(|v| {
                                v.path == format!("phases.{}.steering.{field}", p.name)
                                    || v.path == format!("phases[{i}].steering.{field}")
                            })
                        })
                    };
                    s.build(&format!("{k}.steering"), &designed)
                })
                .transpose()?;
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
            });
        }
        Ok(phases)
    }
}

fn parse_trigger(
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
            return Err(invalid(key, "`quantity` needs a `value`"));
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
        return Ok(Trigger::Crossing {
            quantity,
            value,
            direction,
        });
    }
    let Some(&first) = keys.first() else {
        return Err(invalid(
            key,
            "empty start condition: give e.g. time_s, elapsed_s, burnout, apogee or a quantity",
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
        name => match Quantity::from_name(name) {
            Some(quantity) => one(Trigger::Crossing {
                quantity,
                value: number(name)?,
                direction,
            }),
            None => Err(invalid(
                format!("{key}.{name}"),
                format!("unknown start condition '{name}': use time_s, elapsed_s, burnout, apogee, quantity/value, or a quantity name such as altitude_m"),
            )),
        },
    }
}

impl EarthConfig {
    fn build(&self) -> Result<Earth, Invalid> {
        let mu_m3_s2 = positive("earth.mu_m3_s2", self.mu_m3_s2.unwrap_or(3.986004418e14))?;
        let j2 = finite("earth.j2", self.j2)?;
        let rotation = self
            .rotation_rad_s
            .map(|w| finite("earth.rotation_rad_s", w))
            .transpose()?;
        let forbid = |key: &str, v: Option<f64>, why: &str| match v {
            Some(_) => Err(invalid(format!("earth.{key}"), why.to_string())),
            None => Ok(()),
        };
        let shape = match self.model {
            EarthModel::Spherical => {
                forbid(
                    "equatorial_radius_m",
                    self.equatorial_radius_m,
                    "belongs to model = \"wgs84\"; use radius_m",
                )?;
                forbid(
                    "polar_radius_m",
                    self.polar_radius_m,
                    "belongs to model = \"wgs84\"; use radius_m",
                )?;
                forbid(
                    "gravity_m_s2",
                    self.gravity_m_s2,
                    "belongs to model = \"flat\"",
                )?;
                Shape::Spherical {
                    radius_m: positive(
                        "earth.radius_m",
                        self.radius_m
                            .ok_or_else(|| invalid("earth", "missing key `radius_m`"))?,
                    )?,
                }
            }
            EarthModel::Wgs84 => {
                forbid(
                    "radius_m",
                    self.radius_m,
                    "belongs to model = \"spherical\"; use equatorial_radius_m",
                )?;
                forbid(
                    "gravity_m_s2",
                    self.gravity_m_s2,
                    "belongs to model = \"flat\"",
                )?;
                // WGS-84: a = 6378137 m, 1/f = 298.257223563 (NIMA TR8350.2).
                let a = positive(
                    "earth.equatorial_radius_m",
                    self.equatorial_radius_m.unwrap_or(6_378_137.0),
                )?;
                let b = positive(
                    "earth.polar_radius_m",
                    self.polar_radius_m
                        .unwrap_or(6_378_137.0 * (1.0 - 1.0 / 298.257223563)),
                )?;
                if b > a {
                    return Err(invalid(
                        "earth.polar_radius_m",
                        "must not exceed equatorial_radius_m",
                    ));
                }
                Shape::Oblate {
                    equatorial_radius_m: a,
                    polar_radius_m: b,
                }
            }
            EarthModel::Flat => {
                if rotation.is_some_and(|w| w != 0.0) || j2 != 0.0 {
                    return Err(invalid("earth", "a flat earth neither rotates nor has J2"));
                }
                Shape::Flat {
                    radius_m: positive("earth.radius_m", self.radius_m.unwrap_or(6_378_137.0))?,
                    gravity_m_s2: positive(
                        "earth.gravity_m_s2",
                        self.gravity_m_s2.unwrap_or(crate::earth::G0),
                    )?,
                }
            }
        };
        let rotation_rad_s = match self.model {
            EarthModel::Flat => 0.0,
            // IERS mean rotation rate, as in NESC TM-2015-218675 Table 73.
            _ => rotation.unwrap_or(7.292115e-5),
        };
        Ok(Earth {
            shape,
            mu_m3_s2,
            rotation_rad_s,
            j2,
        })
    }
}

impl AtmosphereConfig {
    fn build(&self) -> Result<Atmosphere, Invalid> {
        let k = |s: &str| format!("atmosphere.{s}");
        let need = |name: &str, v: Option<f64>| {
            v.ok_or_else(|| invalid("atmosphere", format!("model needs `{name}`")))
        };
        match self.model {
            AtmosphereModel::Us1976 => Ok(Atmosphere::Us1976),
            AtmosphereModel::Vacuum => Ok(Atmosphere::Vacuum),
            AtmosphereModel::Exponential => Ok(Atmosphere::Exponential {
                density0_kg_m3: positive(
                    &k("density0_kg_m3"),
                    need("density0_kg_m3", self.density0_kg_m3)?,
                )?,
                scale_height_m: positive(
                    &k("scale_height_m"),
                    need("scale_height_m", self.scale_height_m)?,
                )?,
                speed_of_sound_m_s: positive(
                    &k("speed_of_sound_m_s"),
                    self.speed_of_sound_m_s.unwrap_or(340.294),
                )?,
            }),
            AtmosphereModel::Table => {
                let col = |name: &str, v: &Option<Vec<f64>>| -> Result<Vec<f64>, Invalid> {
                    let v = v.clone().ok_or_else(|| {
                        invalid("atmosphere", format!("model = \"table\" needs `{name}`"))
                    })?;
                    for (i, x) in v.iter().enumerate() {
                        finite(&format!("atmosphere.{name}[{i}]"), *x)?;
                    }
                    Ok(v)
                };
                let h = col("altitude_m", &self.altitude_m)?;
                let rho = col("density_kg_m3", &self.density_kg_m3)?;
                let p = col("pressure_pa", &self.pressure_pa)?;
                let t = col("temperature_k", &self.temperature_k)?;
                for (name, len) in [
                    ("density_kg_m3", rho.len()),
                    ("pressure_pa", p.len()),
                    ("temperature_k", t.len()),
                ] {
                    if len != h.len() {
                        return Err(invalid(
                            k(name),
                            format!("has {len} values but altitude_m has {}", h.len()),
                        ));
                    }
                }
                AtmosphereTable::new(h, rho, p, t)
                    .map(Atmosphere::Table)
                    .map_err(|e| invalid("atmosphere", e.to_string()))
            }
        }
    }
}

impl WindConfig {
    fn build(&self) -> Result<Wind, Invalid> {
        let az: Vec<f64> = self
            .from_azimuth_deg
            .iter()
            .map(|d| d.to_radians())
            .collect();
        Ok(Wind {
            speed_m_s: table(
                "wind.altitude_m",
                "wind.speed_m_s",
                &self.altitude_m,
                &self.speed_m_s,
            )?,
            from_azimuth_rad: table(
                "wind.altitude_m",
                "wind.from_azimuth_deg",
                &self.altitude_m,
                &az,
            )?,
        })
    }
}

impl LaunchConfig {
    /// Plane, initial state, rail and impact altitude.
    fn build(
        &self,
        earth: &Earth,
        mass_kg: f64,
    ) -> Result<(Plane, crate::dynamics::State, Option<Rail>, f64), Invalid> {
        let lat_az = |lat: f64, az: f64| -> Result<Plane, Invalid> {
            finite("launch.latitude_deg", lat)?;
            finite("launch.azimuth_deg", az)?;
            if lat.abs() > 90.0 {
                return Err(invalid(
                    "launch.latitude_deg",
                    format!("must be within [-90, 90], got {lat}"),
                ));
            }
            Ok(Plane {
                lat0: lat.to_radians(),
                az0: az.to_radians(),
            })
        };
        match *self {
            LaunchConfig::Ground {
                latitude_deg,
                altitude_m,
                azimuth_deg,
                speed_m_s,
                flight_path_angle_deg,
                impact_altitude_m,
            }
            | LaunchConfig::Air {
                latitude_deg,
                altitude_m,
                azimuth_deg,
                speed_m_s,
                flight_path_angle_deg,
                impact_altitude_m,
            } => {
                let plane = lat_az(latitude_deg, azimuth_deg)?;
                finite("launch.altitude_m", altitude_m)?;
                non_negative("launch.speed_m_s", speed_m_s)?;
                finite("launch.flight_path_angle_deg", flight_path_angle_deg)?;
                let ground = matches!(self, LaunchConfig::Ground { .. });
                let impact = impact_altitude_m.unwrap_or(if ground { altitude_m } else { 0.0 });
                let x = launch::earth_relative_state(
                    earth,
                    plane.lat0,
                    plane.az0,
                    altitude_m,
                    speed_m_s,
                    flight_path_angle_deg.to_radians(),
                    mass_kg,
                );
                Ok((plane, x, None, finite("launch.impact_altitude_m", impact)?))
            }
            LaunchConfig::Rail {
                latitude_deg,
                altitude_m,
                azimuth_deg,
                rail_length_m,
                elevation_deg,
                friction_coefficient,
                impact_altitude_m,
            } => {
                let plane = lat_az(latitude_deg, azimuth_deg)?;
                let rail = Rail {
                    length_m: positive("launch.rail_length_m", rail_length_m)?,
                    elevation_rad: positive("launch.elevation_deg", elevation_deg)?.to_radians(),
                    friction_coefficient: non_negative(
                        "launch.friction_coefficient",
                        friction_coefficient,
                    )?,
                };
                if elevation_deg > 90.0 {
                    return Err(invalid("launch.elevation_deg", "must be at most 90"));
                }
                let x = launch::earth_relative_state(
                    earth,
                    plane.lat0,
                    plane.az0,
                    finite("launch.altitude_m", altitude_m)?,
                    0.0,
                    0.0,
                    mass_kg,
                );
                Ok((
                    plane,
                    x,
                    Some(rail),
                    impact_altitude_m.unwrap_or(altitude_m),
                ))
            }
            LaunchConfig::Orbit {
                semi_major_axis_m,
                eccentricity,
                true_anomaly_deg,
                latitude_deg,
                azimuth_deg,
            } => {
                let plane = lat_az(latitude_deg, azimuth_deg)?;
                let a = positive("launch.semi_major_axis_m", semi_major_axis_m)?;
                if !(0.0..1.0).contains(&eccentricity) {
                    return Err(invalid(
                        "launch.eccentricity",
                        format!("must be in [0, 1) for an orbit start, got {eccentricity}"),
                    ));
                }
                let f = finite("launch.true_anomaly_deg", true_anomaly_deg)?.to_radians();
                Ok((
                    plane,
                    launch::orbit_state(earth, a, eccentricity, f, mass_kg),
                    None,
                    0.0,
                ))
            }
        }
    }
}

impl VehicleConfig {
    fn build(&self) -> Result<Vehicle, Invalid> {
        if self.stages.is_empty() && self.payload_mass_kg <= 0.0 {
            return Err(invalid(
                "vehicle.payload_mass_kg",
                format!(
                    "must be positive for a vehicle without stages, got {}",
                    self.payload_mass_kg
                ),
            ));
        }
        let mut stages = Vec::new();
        let mut names: Vec<&str> = Vec::new();
        for (i, s) in self.stages.iter().enumerate() {
            let k = |f: &str| format!("vehicle.stages[{i}].{f}");
            if names.contains(&s.name.as_str()) {
                return Err(invalid(
                    k("name"),
                    format!("stage name '{}' is used twice", s.name),
                ));
            }
            names.push(&s.name);
            let dry = positive(&k("dry_mass_kg"), s.dry_mass_kg)?;
            let prop = non_negative(&k("propellant_mass_kg"), s.propellant_mass_kg)?;
            let (thrust, isp) = match &s.thrust_profile {
                None => {
                    let t = s.thrust_vac_n.ok_or_else(|| {
                        invalid(
                            format!("vehicle.stages[{i}]"),
                            "missing key `thrust_vac_n` (or a thrust_profile)",
                        )
                    })?;
                    let isp = s.isp_vac_s.ok_or_else(|| {
                        invalid(format!("vehicle.stages[{i}]"), "missing key `isp_vac_s`")
                    })?;
                    (
                        ThrustCurve::Constant(positive(&k("thrust_vac_n"), t)?),
                        ThrustCurve::Constant(positive(&k("isp_vac_s"), isp)?),
                    )
                }
                Some(p) => {
                    if s.thrust_vac_n.is_some() {
                        return Err(invalid(
                            k("thrust_vac_n"),
                            "give either thrust_vac_n or thrust_profile, not both",
                        ));
                    }
                    let tk = k("thrust_profile.burn_time_s");
                    let thrust = table(
                        &tk,
                        &k("thrust_profile.thrust_vac_n"),
                        &p.burn_time_s,
                        &p.thrust_vac_n,
                    )?;
                    for (j, v) in p.thrust_vac_n.iter().enumerate() {
                        non_negative(&format!("{}[{j}]", k("thrust_profile.thrust_vac_n")), *v)?;
                    }
                    let isp = match (&p.isp_vac_s, s.isp_vac_s) {
                        (Some(_), Some(_)) => {
                            return Err(invalid(
                                k("isp_vac_s"),
                                "give isp_vac_s either in the stage or in thrust_profile",
                            ))
                        }
                        (Some(v), None) => {
                            for (j, x) in v.iter().enumerate() {
                                positive(&format!("{}[{j}]", k("thrust_profile.isp_vac_s")), *x)?;
                            }
                            ThrustCurve::Table(table(
                                &tk,
                                &k("thrust_profile.isp_vac_s"),
                                &p.burn_time_s,
                                v,
                            )?)
                        }
                        (None, Some(v)) => ThrustCurve::Constant(positive(&k("isp_vac_s"), v)?),
                        (None, None) => {
                            return Err(invalid(
                                format!("vehicle.stages[{i}]"),
                                "missing key `isp_vac_s`",
                            ))
                        }
                    };
                    if p.burn_time_s.first().is_some_and(|&t| t != 0.0) {
                        return Err(invalid(tk, "must start at 0"));
                    }
                    (ThrustCurve::Table(thrust), isp)
                }
            };
            let tmin = s.throttle_min.unwrap_or(1.0);
            let tmax = s.throttle_max.unwrap_or(1.0);
            positive(&k("throttle_min"), tmin)?;
            positive(&k("throttle_max"), tmax)?;
            if tmin > tmax {
                return Err(invalid(
                    k("throttle_min"),
                    format!("{tmin} exceeds throttle_max {tmax}"),
                ));
            }
            if s.thrust_profile.is_some() && (tmin != 1.0 || tmax != 1.0) {
                return Err(invalid(
                    k("throttle_min"),
                    "a stage with a thrust_profile cannot be throttled",
                ));
            }
            stages.push(Stage {
                name: s.name.clone(),
                dry_mass_kg: dry,
                propellant_mass_kg: prop,
                engine: Engine::new(
                    thrust,
                    isp,
                    non_negative(&k("exit_area_m2"), s.exit_area_m2)?,
                    tmin,
                    tmax,
                ),
            });
        }
        let mut jettisonables = Vec::new();
        for (i, j) in self.jettison.iter().enumerate() {
            if names.contains(&j.name.as_str()) {
                return Err(invalid(
                    format!("vehicle.jettison[{i}].name"),
                    format!("'{}' is already a name", j.name),
                ));
            }
            names.push(&j.name);
            jettisonables.push(Jettisonable {
                name: j.name.clone(),
                mass_kg: positive(&format!("vehicle.jettison[{i}].mass_kg"), j.mass_kg)?,
            });
        }
        Ok(Vehicle {
            stages,
            jettisonables,
            payload_mass_kg: non_negative("vehicle.payload_mass_kg", self.payload_mass_kg)?,
        })
    }
}

impl CoefConfig {
    fn build(&self, key: &str) -> Result<Coefficient, Invalid> {
        match self {
            CoefConfig::Value(v) => Ok(Coefficient::Constant(finite(key, *v)?)),
            CoefConfig::Table(t) => t.build(key),
        }
    }
}

impl CoefTable {
    fn build(&self, key: &str) -> Result<Coefficient, Invalid> {
        let vk = format!("{key}.values");
        let alpha_rad = self
            .alpha_deg
            .as_ref()
            .map(|a| a.iter().map(|d| d.to_radians()).collect::<Vec<_>>());
        match (&self.mach, &alpha_rad, &self.values) {
            (Some(mach), None, TableValues::Row(v)) => Ok(Coefficient::Mach(table(
                &format!("{key}.mach"),
                &vk,
                mach,
                v,
            )?)),
            (None, Some(alpha), TableValues::Row(v)) => {
                let t = table(&format!("{key}.alpha_deg"), &vk, alpha, v)?;
                let symmetric = alpha.first().is_some_and(|&a| a >= 0.0);
                Ok(Coefficient::MachAlpha {
                    table: Table2::new(vec![0.0], alpha.clone(), t.y().to_vec())
                        .map_err(|e| invalid(&vk, e.to_string()))?,
                    symmetric,
                })
            }
            (Some(mach), Some(alpha), TableValues::Grid(rows)) => {
                if rows.len() != mach.len() {
                    return Err(invalid(
                        &vk,
                        format!(
                            "has {} rows but `mach` has {} values",
                            rows.len(),
                            mach.len()
                        ),
                    ));
                }
                let mut z = Vec::new();
                for (i, row) in rows.iter().enumerate() {
                    if row.len() != alpha.len() {
                        return Err(invalid(
                            format!("{vk}[{i}]"),
                            format!(
                                "has {} values but `alpha_deg` has {} (ragged table)",
                                row.len(),
                                alpha.len()
                            ),
                        ));
                    }
                    for (j, v) in row.iter().enumerate() {
                        finite(&format!("{vk}[{i}][{j}]"), *v)?;
                    }
                    z.extend_from_slice(row);
                }
                let symmetric = alpha.first().is_some_and(|&a| a >= 0.0);
                Ok(Coefficient::MachAlpha {
                    table: Table2::new(mach.clone(), alpha.clone(), z).map_err(|e| match e {
                        crate::interp::TableError::NotIncreasing { what, index, .. } => {
                            let axis = if what == "x" { "mach" } else { "alpha_deg" };
                            invalid(
                                format!("{key}.{axis}[{index}]"),
                                format!("must be strictly increasing: element [{index}] is not greater than element [{}]", index - 1),
                            )
                        }
                        crate::interp::TableError::Empty { what } => {
                            invalid(format!("{key}.{}", if what == "x" { "mach" } else { "alpha_deg" }), "must not be empty")
                        }
                        crate::interp::TableError::NonFinite { what, index, .. } if what != "z" => invalid(
                            format!("{key}.{}[{index}]", if what == "x" { "mach" } else { "alpha_deg" }),
                            "must be a finite number",
                        ),
                        e => invalid(key, e.to_string()),
                    })?,
                    symmetric,
                })
            }
            (Some(_), Some(_), TableValues::Row(_)) => Err(invalid(
                vk,
                "a Mach x alpha table needs one row of values per Mach number",
            )),
            (_, _, TableValues::Grid(_)) => Err(invalid(
                vk,
                "a grid of values needs both `mach` and `alpha_deg`",
            )),
            (None, None, _) => Err(invalid(
                key,
                "a coefficient table needs `mach`, `alpha_deg` or both",
            )),
        }
    }
}

impl AeroConfig {
    fn build(&self, key: &str) -> Result<Aero, Invalid> {
        let k = |f: &str| format!("{key}.{f}");
        if let Some(beta) = self.ballistic_coefficient_kg_m2 {
            if self.cd.is_some() || self.ca.is_some() || self.cl.is_some() || self.cn.is_some() {
                return Err(invalid(
                    k("ballistic_coefficient_kg_m2"),
                    "a ballistic coefficient replaces cd/cl/ca/cn",
                ));
            }
            return Ok(Aero {
                reference_area_m2: self.reference_area_m2.unwrap_or(1.0),
                model: AeroModel::Ballistic {
                    beta_kg_m2: positive(&k("ballistic_coefficient_kg_m2"), beta)?,
                },
            });
        }
        let area = positive(
            &k("reference_area_m2"),
            self.reference_area_m2
                .ok_or_else(|| invalid(key, "missing key `reference_area_m2`"))?,
        )?;
        let lift = |cl: &Option<CoefConfig>, name: &str| -> Result<Coefficient, Invalid> {
            match (cl, self.cl_alpha_per_deg) {
                (Some(_), Some(_)) => Err(invalid(
                    k("cl_alpha_per_deg"),
                    format!("give either {name} or cl_alpha_per_deg"),
                )),
                (Some(c), None) => c.build(&k(name)),
                (None, Some(s)) => Ok(Coefficient::Slope(
                    finite(&k("cl_alpha_per_deg"), s)?.to_degrees(),
                )),
                (None, None) => Ok(Coefficient::Constant(0.0)),
            }
        };
        let model = match (&self.cd, &self.ca) {
            (Some(cd), None) => {
                if self.cn.is_some() {
                    return Err(invalid(k("cn"), "cn goes with ca; with cd use cl"));
                }
                AeroModel::DragLift {
                    cd: cd.build(&k("cd"))?,
                    cl: lift(&self.cl, "cl")?,
                }
            }
            (None, Some(ca)) => {
                if self.cl.is_some() {
                    return Err(invalid(k("cl"), "cl goes with cd; with ca use cn"));
                }
                AeroModel::AxialNormal {
                    ca: ca.build(&k("ca"))?,
                    cn: lift(&self.cn, "cn")?,
                }
            }
            (Some(_), Some(_)) => {
                return Err(invalid(
                    k("ca"),
                    "give either cd (with cl) or ca (with cn), not both",
                ))
            }
            (None, None) => {
                return Err(invalid(key, "needs cd, ca or ballistic_coefficient_kg_m2"))
            }
        };
        Ok(Aero {
            reference_area_m2: area,
            model,
        })
    }
}

impl SteeringConfig {
    /// `designed(field)`: that field is an optimizer variable, so it may be omitted; until the
    /// optimizer builds it, the phase flies a gravity turn.
    fn build(&self, key: &str, designed: &dyn Fn(&str) -> bool) -> Result<Steering, Invalid> {
        let k = |f: &str| format!("{key}.{f}");
        Ok(match self {
            SteeringConfig::Vertical {} => Steering::Vertical,
            SteeringConfig::GravityTurn {} => Steering::GravityTurn,
            SteeringConfig::Prograde {} => Steering::Prograde,
            SteeringConfig::Retrograde {} => Steering::Retrograde,
            SteeringConfig::PitchOver {
                angle_deg,
                duration_s,
                rate_deg_s,
            } => {
                let angle = finite(&k("angle_deg"), *angle_deg)?.to_radians();
                let rate = match (duration_s, rate_deg_s) {
                    (Some(d), None) => angle.abs() / positive(&k("duration_s"), *d)?,
                    (None, Some(r)) => positive(&k("rate_deg_s"), *r)?.to_radians(),
                    _ => {
                        return Err(invalid(
                            key,
                            "pitch_over needs exactly one of duration_s or rate_deg_s",
                        ))
                    }
                };
                Steering::PitchOver {
                    from_rad: std::f64::consts::FRAC_PI_2,
                    angle_rad: angle,
                    rate_rad_s: rate,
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
                let Some(pitch_deg) = pitch_deg else {
                    if designed("pitch_deg") && variable == TableVariable::ElapsedTime {
                        return Ok(Steering::GravityTurn);
                    }
                    return Err(invalid(
                        key,
                        "missing key `pitch_deg` (it may be left out only when it is an [optimize] variable of a time_s table)",
                    ));
                };
                let rad: Vec<f64> = pitch_deg.iter().map(|d| d.to_radians()).collect();
                Steering::PitchTable {
                    variable,
                    table: table(&k(name), &k("pitch_deg"), x, &rad)?,
                    cubic: *interpolation == Interpolation::Cubic,
                }
            }
            SteeringConfig::AlphaTable {
                time_s,
                alpha_deg,
                interpolation,
            } => {
                let Some(alpha_deg) = alpha_deg else {
                    if designed("alpha_deg") {
                        return Ok(Steering::GravityTurn);
                    }
                    return Err(invalid(
                        key,
                        "missing key `alpha_deg` (it may be left out only when it is an [optimize] variable)",
                    ));
                };
                let rad: Vec<f64> = alpha_deg.iter().map(|d| d.to_radians()).collect();
                Steering::AlphaTable {
                    table: table(&k("time_s"), &k("alpha_deg"), time_s, &rad)?,
                    cubic: *interpolation == Interpolation::Cubic,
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
                Steering::LinearTangent {
                    tan0: p0.to_radians().tan(),
                    rate_per_s: finite(&k("tan_rate_per_s"), *tan_rate_per_s)?,
                }
            }
            SteeringConfig::BilinearTangent {
                a,
                b_per_s,
                c,
                d_per_s,
            } => Steering::BilinearTangent {
                a: finite(&k("a"), *a)?,
                b: finite(&k("b_per_s"), *b_per_s)?,
                c: finite(&k("c"), *c)?,
                d: finite(&k("d_per_s"), *d_per_s)?,
            },
            SteeringConfig::InertialFixed { pitch_deg } => Steering::InertialFixed {
                pitch_rad: finite(&k("pitch_deg"), *pitch_deg)?.to_radians(),
            },
        })
    }
}

impl IntegratorConfig {
    /// Settings of the whole flight, and its time limit.
    fn build_global(&self) -> Result<(Settings, f64), Invalid> {
        let defaults = Settings {
            method: Method::DormandPrince {
                rel_tol: 1e-10,
                abs_tol: 1e-10,
                max_step_s: 10.0,
            },
            max_steps: 5_000_000,
            event_time_tol_s: 1e-9,
        };
        let settings = self.merge("integrator", &defaults)?;
        let max_time = positive("integrator.max_time_s", self.max_time_s.unwrap_or(1.0e7))?;
        Ok((settings, max_time))
    }

    /// A phase's settings: the global ones with this phase's keys replaced.
    fn build_override(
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
        merged.merge(key, base)
    }

    fn merge(&self, key: &str, base: &Settings) -> Result<Settings, Invalid> {
        let k = |f: &str| format!("{key}.{f}");
        let method = match self.method {
            Some(MethodName::Rk4) | Some(MethodName::Trapezoidal) => {
                let step = positive(
                    &k("step_s"),
                    self.step_s
                        .ok_or_else(|| invalid(key, "fixed-step methods need `step_s`"))?,
                )?;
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
                    _ => (1e-10, 1e-10, 10.0),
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
        })
    }
}
