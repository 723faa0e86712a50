//! Result files: `summary.json` and `trajectory.csv`, written atomically.

use crate::dynamics::Point;
use crate::mission::{Flight, Mission};
use crate::quantity::Quantity;
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};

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
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct EventOut {
    pub name: String,
    pub time_s: f64,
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
    let (lat0, az0) = (m.env.plane.lat0, m.env.plane.az0);
    // Launch frame: r0 = (cos lat0, 0, sin lat0), h0 = cos(Az0) north + sin(Az0) east.
    let r0 = [lat0.cos(), 0.0, lat0.sin()];
    let h0 = [-az0.cos() * lat0.sin(), az0.sin(), az0.cos() * lat0.cos()];
    let (sn, cn) = p.x.nu_rad.sin_cos();
    let u: Vec<f64> = (0..3).map(|i| cn * r0[i] + sn * h0[i]).collect();
    let (sw, cw) = (earth.rotation_rad_s * p.t).sin_cos();
    let site = [cw * r0[0] - sw * r0[1], sw * r0[0] + cw * r0[1], r0[2]];
    let dot: f64 = (0..3).map(|i| u[i] * site[i]).sum();
    surface * dot.clamp(-1.0, 1.0).acos()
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
            },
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
    for (rec, downrange) in flight.records.iter().zip(&flight.downrange_m) {
        let p = &rec.point;
        let row = columns.iter().map(|c| match c {
            Column::Phase => m.phases[rec.phase].name.clone(),
            Column::Downrange => number(*downrange),
            Column::GroundDownrange => number(ground_downrange_m(m, p)),
            Column::Latitude => number(p.f.geometry.lat.to_degrees()),
            Column::Point(q) => number(q.value(p, surface)),
        });
        w.write_record(row).map_err(|e| e.to_string())?;
    }
    w.into_inner().map_err(|e| e.to_string())
}

/// Shortest round-trip text of a number, in exponent form when very small or large.
fn number(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && a.is_finite() && !(1e-4..1e15).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Write `bytes` to `path` through a temporary file in the same folder and a rename.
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
    let tmp: PathBuf = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io)
}

/// Write `summary.json` and `trajectory.csv` of a flight into `dir`.
pub fn write_flight(
    dir: &Path,
    m: &Mission,
    flight: &Flight,
    summary: &Summary,
) -> Result<(), OutputError> {
    let csv_path = dir.join("trajectory.csv");
    let csv = trajectory_csv(m, flight).map_err(|message| OutputError::Encode {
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
