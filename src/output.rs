//! Result files: `summary.json` and `trajectory.csv`, written atomically; the folder name a
//! problem's results get; writes that stay inside their folder.

use crate::dynamics::Point;
use crate::mission::{Flight, Mission, Record};
use crate::optimizer::formulation::{PathConstraint, PathKind};
use crate::problem::{Problem, ProblemError};
use crate::quantity::Quantity;
use rayon::prelude::*;
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("cannot write {path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot encode {path}: {message}")]
    Encode { path: String, message: String },
}

/// Final state of a flight as written in `summary.json`.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FinalState {
    pub time_s: f64,
    pub altitude_m: f64,
    pub downrange_m: f64,
    pub ground_downrange_m: f64,
    pub speed_m_s: f64,
    pub flight_path_angle_deg: f64,
    pub mass_kg: f64,
    pub a_m: f64,
    pub e: f64,
    pub apogee_altitude_m: f64,
    pub perigee_altitude_m: f64,
    /// Inclination of the flight plane (deg) from the final point's latitude and local azimuth
    /// along it: cos i = cos(lat) sin(Az) (docs/physics.md §2).
    pub inclination_deg: f64,
    pub radius_m: f64,
    pub vr_m_s: f64,
    pub vv_m_s: f64,
}

/// Delta-v delivered (the integral of thrust / mass), in all and by phase.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct DeltaV {
    pub total_m_s: f64,
    /// The phases that delivered any, in flight order.
    pub burns: Vec<BurnOut>,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct BurnOut {
    pub phase: String,
    pub delta_v_m_s: f64,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct EventOut {
    pub name: String,
    pub time_s: f64,
}

/// A path limit of the problem and how the flight met it, over the written rows.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct LimitPeak {
    pub quantity: String,
    /// `max`, `max_abs` or `min`.
    pub kind: String,
    pub limit: f64,
    pub while_q_above_pa: Option<f64>,
    /// The phases it applies in; `None`: every phase.
    pub phases: Option<Vec<String>>,
    /// Where it applies in full, in words.
    pub applies: String,
    /// The largest value (|value| for `max_abs`, the smallest for `min`) among the rows where
    /// the limit applies in full (in its phases, with its gate open in full); `None` if none.
    pub peak: Option<f64>,
    pub peak_time_s: Option<f64>,
    /// The largest scaled value the optimizer keeps at or below 0, among the rows of its phases
    /// (the gate's ramp included); `None` if there are none.
    pub max_scaled: Option<f64>,
}

/// Each path limit's peak over the flight's rows, where it applies.
pub fn limit_peaks(m: &Mission, flight: &Flight, limits: &[PathConstraint]) -> Vec<LimitPeak> {
    let surface = m.env.earth.reference_radius();
    limits
        .iter()
        .map(|c| {
            let (mut peak, mut max_scaled): (Option<(f64, f64)>, Option<f64>) = (None, None);
            for r in flight.records.iter().filter(|r| c.in_phase(r.phase)) {
                let v = c.quantity.value(&r.point, surface);
                let q = r.point.f.q_pa;
                let g = c.scaled(v, q);
                if !g.is_nan() {
                    max_scaled = Some(max_scaled.map_or(g, |m| m.max(g)));
                }
                let v = if c.kind == PathKind::MaxAbs {
                    v.abs()
                } else {
                    v
                };
                let worse = |p: f64| {
                    if c.kind == PathKind::Min {
                        v < p
                    } else {
                        v > p
                    }
                };
                if c.gate_weight(q) >= 1.0 && !v.is_nan() && peak.is_none_or(|(p, _)| worse(p)) {
                    peak = Some((v, r.point.t));
                }
            }
            let phases = c.phases.as_ref().map(|ks| {
                ks.iter()
                    .map(|&k| m.phases.get(k).map_or("?".into(), |p| p.name.clone()))
                    .collect::<Vec<_>>()
            });
            let mut applies = match &phases {
                Some(p) => format!(
                    "in phase{} {}",
                    if p.len() == 1 { "" } else { "s" },
                    p.join(", ")
                ),
                None => "in every phase".into(),
            };
            if let Some(g) = c.while_q_above_pa {
                applies.push_str(&format!(
                    ", while q >= {} Pa (its gate, {g} Pa, open in full)",
                    (1.2 * g * 1e6).round() / 1e6
                ));
            }
            LimitPeak {
                quantity: c.quantity.name().to_string(),
                kind: match c.kind {
                    PathKind::Max => "max",
                    PathKind::MaxAbs => "max_abs",
                    PathKind::Min => "min",
                }
                .to_string(),
                limit: c.limit,
                while_q_above_pa: c.while_q_above_pa,
                phases,
                applies,
                peak: peak.map(|p| p.0),
                peak_time_s: peak.map(|p| p.1),
                max_scaled,
            }
        })
        .collect()
}

/// The contents of `summary.json` (the keys scripts rely on; see README).
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub problem: String,
    pub status: String,
    pub reason: String,
    #[serde(rename = "final")]
    pub final_state: FinalState,
    pub max_q_pa: f64,
    pub max_q_time_s: f64,
    /// Largest |alpha| while the air speed exceeds `mission::MIN_AIR_SPEED_FOR_ALPHA_M_S`.
    pub max_alpha_deg: f64,
    pub max_axial_accel_g: f64,
    pub events: Vec<EventOut>,
    pub delta_v: DeltaV,
    /// The problem's path limits and their peaks where they apply ([`limit_peaks`]).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub path_limits: Vec<LimitPeak>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub optimization: Option<serde_json::Value>,
}

/// Great-circle distance (m) from the launch site, which turns with the earth, to the sub-vehicle point.
pub fn ground_downrange_m(m: &Mission, p: &Point) -> f64 {
    let earth = &m.env.earth;
    let surface = earth.surface_radius_from_sin(p.f.geometry.sin_lat);
    if earth.is_flat() {
        return earth.reference_radius() * p.x.nu_rad;
    }
    let (r0, u) = launch_frame(m, p);
    let (sw, cw) = (earth.rotation_rad_s * p.t).sin_cos();
    let site = [cw * r0[0] - sw * r0[1], sw * r0[0] + cw * r0[1], r0[2]];
    let dot: f64 = (0..3).map(|i| u[i] * site[i]).sum();
    surface * dot.clamp(-1.0, 1.0).acos()
}

/// In the inertial frame of the launch (x through the launch site at t = 0, z north, y east):
/// the site's unit vector at t = 0 and the vehicle's.
fn launch_frame(m: &Mission, p: &Point) -> ([f64; 3], [f64; 3]) {
    let (lat0, az0) = (m.env.plane.lat0, m.env.plane.az0);
    // r0 = (cos lat0, 0, sin lat0), h0 = cos(Az0) north + sin(Az0) east.
    let r0 = [lat0.cos(), 0.0, lat0.sin()];
    let h0 = [-az0.cos() * lat0.sin(), az0.sin(), az0.cos() * lat0.cos()];
    let (sn, cn) = p.x.nu_rad.sin_cos();
    (r0, [0, 1, 2].map(|i| cn * r0[i] + sn * h0[i]))
}

/// Geocentric latitude and longitude east of the launch site (deg) of the sub-vehicle point, on
/// the turning earth; `None` on a flat earth.
pub fn ground_point_deg(m: &Mission, p: &Point) -> Option<(f64, f64)> {
    if m.env.earth.is_flat() {
        return None;
    }
    let (_, u) = launch_frame(m, p);
    // Into the earth-fixed frame: turned back by the earth's rotation since launch.
    let (sw, cw) = (m.env.earth.rotation_rad_s * p.t).sin_cos();
    let (x, y) = (cw * u[0] + sw * u[1], -sw * u[0] + cw * u[1]);
    let lat = u[2].clamp(-1.0, 1.0).asin().to_degrees();
    Some((lat, y.atan2(x).to_degrees()))
}

impl Summary {
    pub fn new(m: &Mission, flight: &Flight) -> Summary {
        let surface = m.env.earth.reference_radius();
        let peaks = flight.peaks;
        let final_state = match flight.last() {
            Some(last) => {
                let p = &last.point;
                let q = |q: Quantity| q.value(p, surface);
                FinalState {
                    time_s: p.t,
                    altitude_m: q(Quantity::Altitude),
                    downrange_m: *flight.downrange_m.last().unwrap_or(&0.0),
                    ground_downrange_m: ground_downrange_m(m, p),
                    speed_m_s: q(Quantity::Speed),
                    flight_path_angle_deg: q(Quantity::FlightPathAngle),
                    mass_kg: q(Quantity::Mass),
                    a_m: q(Quantity::SemiMajorAxis),
                    e: q(Quantity::Eccentricity),
                    apogee_altitude_m: q(Quantity::ApogeeAltitude),
                    perigee_altitude_m: q(Quantity::PerigeeAltitude),
                    inclination_deg: {
                        let g = &p.f.geometry;
                        (g.cos_lat * g.sin_az).clamp(-1.0, 1.0).acos().to_degrees()
                    },
                    radius_m: p.x.r_m,
                    vr_m_s: p.x.vr_m_s,
                    vv_m_s: p.x.vv_m_s,
                }
            }
            None => FinalState {
                time_s: 0.0,
                altitude_m: f64::NAN,
                downrange_m: 0.0,
                ground_downrange_m: 0.0,
                speed_m_s: f64::NAN,
                flight_path_angle_deg: f64::NAN,
                mass_kg: f64::NAN,
                a_m: f64::NAN,
                e: f64::NAN,
                apogee_altitude_m: f64::NAN,
                perigee_altitude_m: f64::NAN,
                inclination_deg: f64::NAN,
                radius_m: f64::NAN,
                vr_m_s: f64::NAN,
                vv_m_s: f64::NAN,
            },
        };
        let starts = &flight.phase_start_delta_v_m_s;
        let total = peaks.delta_v_m_s;
        let burns = starts
            .iter()
            .enumerate()
            .map(|(k, &dv0)| (k, starts.get(k + 1).copied().unwrap_or(total) - dv0))
            .filter(|&(_, dv)| dv > 0.0)
            .map(|(k, dv)| BurnOut {
                phase: m.phases[k].name.clone(),
                delta_v_m_s: dv,
            })
            .collect();
        let delta_v = DeltaV {
            total_m_s: total,
            burns,
        };
        Summary {
            problem: m.name.clone(),
            status: flight.status.name().to_string(),
            reason: flight.reason.clone(),
            final_state,
            max_q_pa: peaks.max_q_pa,
            max_q_time_s: peaks.max_q_time_s,
            max_alpha_deg: peaks.max_alpha_deg,
            max_axial_accel_g: peaks.max_axial_accel_g,
            events: flight
                .events
                .iter()
                .map(|e| EventOut {
                    name: e.name.clone(),
                    time_s: e.time_s,
                })
                .collect(),
            delta_v,
            path_limits: Vec::new(),
            optimization: None,
        }
    }
}

/// Columns of `trajectory.csv`, in order.
pub const TRAJECTORY_COLUMNS: &[&str] = &[
    "time_s",
    "phase",
    "altitude_m",
    "downrange_m",
    "vr_m_s",
    "vv_m_s",
    "speed_m_s",
    "air_speed_m_s",
    "flight_path_angle_deg",
    "pitch_deg",
    "alpha_deg",
    "mach",
    "q_pa",
    "mass_kg",
    "thrust_n",
    "drag_n",
    "lift_n",
    "a_m",
    "e",
    "apogee_altitude_m",
    "perigee_altitude_m",
    "ground_downrange_m",
    "air_flight_path_angle_deg",
    "axial_accel_g",
    "latitude_deg",
    "radius_m",
    "downrange_angle_deg",
    "true_anomaly_deg",
];

/// The trajectory as CSV text.
pub fn trajectory_csv(m: &Mission, flight: &Flight) -> Result<Vec<u8>, String> {
    /// A column: a named quantity of the point, or one the flight or the geometry gives.
    enum Column {
        Phase,
        Downrange,
        GroundDownrange,
        Latitude,
        Point(Quantity),
    }
    let columns = TRAJECTORY_COLUMNS
        .iter()
        .map(|&name| match name {
            "phase" => Ok(Column::Phase),
            "downrange_m" => Ok(Column::Downrange),
            "ground_downrange_m" => Ok(Column::GroundDownrange),
            "latitude_deg" => Ok(Column::Latitude),
            q => Quantity::from_name(q)
                .map(Column::Point)
                .ok_or_else(|| format!("no quantity for column {q}")),
        })
        .collect::<Result<Vec<_>, _>>()?;
    let surface = m.env.earth.reference_radius();
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(TRAJECTORY_COLUMNS)
        .map_err(|e| e.to_string())?;
    let mut csv = w.into_inner().map_err(|e| e.to_string())?;
    // Blocks of rows in parallel: a record's text does not depend on the others'.
    let rows: Vec<(&Record, &f64)> = flight.records.iter().zip(&flight.downrange_m).collect();
    let blocks = rows
        .par_chunks(CSV_BLOCK_ROWS)
        .map(|block| {
            let mut w = csv::Writer::from_writer(Vec::new());
            for &(rec, downrange) in block {
                let p = &rec.point;
                let row = columns.iter().map(|c| match c {
                    Column::Phase => m.phases[rec.phase].name.clone(),
                    Column::Downrange => number(*downrange),
                    Column::GroundDownrange => number(ground_downrange_m(m, p)),
                    Column::Latitude => number(p.f.geometry.lat().to_degrees()),
                    Column::Point(q) => number(q.value(p, surface)),
                });
                w.write_record(row).map_err(|e| e.to_string())?;
            }
            w.into_inner().map_err(|e| e.to_string())
        })
        .collect::<Result<Vec<_>, String>>()?;
    for b in blocks {
        csv.extend_from_slice(&b);
    }
    Ok(csv)
}

/// Rows of `trajectory.csv` formatted as one task.
const CSV_BLOCK_ROWS: usize = 256;

/// Shortest round-trip text of a number, in exponent form when very small or large.
fn number(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && a.is_finite() && !(1e-4..1e15).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Numbers the temporary files of this process.
static NEXT_TMP: AtomicU64 = AtomicU64::new(0);

/// Write `bytes` to `path` through a new temporary file in the same folder and a rename, which
/// replaces a link at `path` rather than following it.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let io = |source| OutputError::Io {
        path: path.display().to_string(),
        source,
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(io)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    // `create_new` fails on any existing entry, a link included: try the next number, a while.
    let mut tries = 0;
    let (tmp, mut f) = loop {
        let n = NEXT_TMP.fetch_add(1, Ordering::Relaxed);
        let tmp: PathBuf = dir.join(format!(".{name}.{}.{n}.tmp", std::process::id()));
        match std::fs::File::create_new(&tmp) {
            Ok(f) => break (tmp, f),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && tries < 100 => tries += 1,
            Err(e) => return Err(io(e)),
        }
    };
    let result = (|| {
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io)
}

/// Remove a symbolic link at `path` (never what it points to), so that a folder or file made
/// there next is made in place. Anything else at `path` is left alone.
pub fn unlink(path: &Path) -> Result<(), OutputError> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => {
            std::fs::remove_file(path).map_err(|source| OutputError::Io {
                path: path.display().to_string(),
                source,
            })
        }
        _ => Ok(()),
    }
}

/// [`unlink`] `dir` and every link directly inside it (for writers that open files in place).
pub fn unlink_within(dir: &Path) -> Result<(), OutputError> {
    unlink(dir)?;
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    for e in entries.flatten() {
        unlink(&e.path())?;
    }
    Ok(())
}

/// Read a file that must lie in its folder: a link is refused, not followed.
pub fn read_inside(path: &Path) -> std::io::Result<String> {
    if std::fs::symlink_metadata(path)?.file_type().is_symlink() {
        return Err(std::io::Error::other(
            "a symbolic link, not followed out of its folder",
        ));
    }
    std::fs::read_to_string(path)
}

/// Longest part of a folder name taken from a problem name.
pub const FOLDER_NAME_MAX: usize = 64;

/// FNV-1a, 64 bit.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The folder name for a problem name, the one rule of every command: ASCII letters, digits, `-`,
/// `_` and `.` are kept and anything else becomes `_`, as does a leading dot or a dot after a dot;
/// at most [`FOLDER_NAME_MAX`] characters. When that changed the name, `~` and 8 hex digits of a
/// hash of the whole name follow: `~` is never kept, so a changed name cannot meet a kept one, and
/// names differing only in what was replaced differ in the hash. `None` when no letter or digit
/// is left.
pub fn folder_name(name: &str) -> Option<String> {
    let mut s = String::with_capacity(name.len());
    for c in name.chars().take(FOLDER_NAME_MAX) {
        let dot_ok = !s.is_empty() && !s.ends_with('.');
        let keep = c.is_ascii_alphanumeric() || c == '-' || c == '_' || (c == '.' && dot_ok);
        s.push(if keep { c } else { '_' });
    }
    if !s.chars().any(|c| c.is_ascii_alphanumeric()) {
        return None;
    }
    if s != name {
        s.push_str(&format!("~{:08x}", fnv1a64(name.as_bytes()) as u32));
    }
    Some(s)
}

/// A single path component that [`folder_name`] (with a batch's `-<suffix>`es) could have made.
pub fn is_folder_name(s: &str) -> bool {
    !s.is_empty()
        && !s.starts_with('.')
        && !s.contains("..")
        && s.len() <= 255
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_.~".contains(c))
}

/// The result folder name of a problem, by [`folder_name`]; a name that gives none is an error at
/// the `name` key.
pub fn problem_folder(problem: &Problem) -> Result<String, ProblemError> {
    folder_name(&problem.mission.name).ok_or_else(|| {
        problem.error_at(
            "name",
            format!(
                "{:?} has no ASCII letter or digit to name its results folder by",
                problem.mission.name
            ),
        )
    })
}

/// Write `summary.json` and a flight's `trajectory.csv` ([`trajectory_csv`]) into `dir`.
pub fn write_flight(
    dir: &Path,
    csv: Result<Vec<u8>, String>,
    summary: &Summary,
) -> Result<(), OutputError> {
    let csv_path = dir.join("trajectory.csv");
    let csv = csv.map_err(|message| OutputError::Encode {
        path: csv_path.display().to_string(),
        message,
    })?;
    write_atomic(&csv_path, &csv)?;
    write_json(&dir.join("summary.json"), summary)
}

pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), OutputError> {
    let mut json = serde_json::to_vec_pretty(value).map_err(|e| OutputError::Encode {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    json.push(b'\n');
    write_atomic(path, &json)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a64_reference_values() {
        // Published FNV-1a 64 test vectors (the FNV reference page / draft-eastlake-fnv):
        // "" -> cbf29ce484222325, "a" -> af63dc4c8601ec8c, "foobar" -> 85944171f73967e8.
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x85944171f73967e8);
    }

    #[test]
    fn folder_names() {
        assert_eq!(
            folder_name("minotaur_v_mto").as_deref(),
            Some("minotaur_v_mto")
        );
        assert_eq!(folder_name("v1.2-b").as_deref(), Some("v1.2-b"));
        let escaped = folder_name("../../../tmp/sec_escape").unwrap();
        // Stable across versions: the example in docs/problem-format.md.
        assert_eq!(escaped, "_._.__.__tmp_sec_escape~bffbd1b7");
        assert!(is_folder_name(&escaped));
        assert_ne!(folder_name("a/b"), folder_name("a\\b"));
        assert_ne!(folder_name("a/b").as_deref(), Some("a_b"));
        assert_eq!(
            folder_name(&"x".repeat(300)).unwrap().len(),
            FOLDER_NAME_MAX + 9
        );
        for bad in ["", "..", "/", "\u{0}", "\u{706b}\u{7bad}"] {
            assert_eq!(folder_name(bad), None, "{bad:?}");
        }
        for bad in ["", ".", "..", "../x", "a/b", "a\\b", ".hidden", "a\nb"] {
            assert!(!is_folder_name(bad), "{bad:?}");
        }
    }

    #[test]
    fn temporary_files_never_follow_a_link() {
        let tmp = tempfile::tempdir().unwrap();
        let (dir, outside) = (tmp.path().join("d"), tmp.path().join("outside"));
        std::fs::create_dir(&dir).unwrap();
        std::fs::write(&outside, "keep").unwrap();
        // Links at the next temporary names of this process, and at the file itself.
        let next = NEXT_TMP.load(Ordering::Relaxed);
        for n in next..next + 8 {
            let tmp_name = format!(".f.{}.{n}.tmp", std::process::id());
            std::os::unix::fs::symlink(&outside, dir.join(tmp_name)).unwrap();
        }
        std::os::unix::fs::symlink(&outside, dir.join("f")).unwrap();
        write_atomic(&dir.join("f"), b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&outside).unwrap(), "keep");
        assert!(std::fs::symlink_metadata(dir.join("f")).unwrap().is_file());
        assert_eq!(std::fs::read_to_string(dir.join("f")).unwrap(), "new");
        assert!(read_inside(&dir.join(format!(".f.{}.{next}.tmp", std::process::id()))).is_err());
    }
}
