//! `[launch]`: where and how the flight starts.

use super::checks::{finite, invalid, non_negative, positive, Invalid};
use crate::dynamics::{Plane, State};
use crate::earth::Earth;
use crate::launch;
use crate::mission::Rail;
use serde::Deserialize;

/// The start a `[launch]` section gives: the flight plane, the inertial state at t = 0, the rail
/// (if any) and the altitude at which the flight hits the ground.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LaunchStart {
    pub plane: Plane,
    pub state: State,
    pub rail: Option<Rail>,
    pub impact_altitude_m: f64,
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

impl LaunchConfig {
    pub(crate) fn build(&self, earth: &Earth, mass_kg: f64) -> Result<LaunchStart, Invalid> {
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
                Ok(LaunchStart {
                    plane,
                    state: x,
                    rail: None,
                    impact_altitude_m: finite("launch.impact_altitude_m", impact)?,
                })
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
                Ok(LaunchStart {
                    plane,
                    state: x,
                    rail: Some(rail),
                    impact_altitude_m: impact_altitude_m.unwrap_or(altitude_m),
                })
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
                let state = launch::orbit_state(earth, a, eccentricity, f, mass_kg);
                let surface = earth.surface_radius(plane.lat0);
                if state.r_m <= surface {
                    return Err(invalid(
                        "launch.semi_major_axis_m",
                        format!(
                            "the orbit starts inside the earth: radius {:.1} m at true anomaly {true_anomaly_deg} deg is not above the surface radius {surface:.1} m",
                            state.r_m
                        ),
                    ));
                }
                Ok(LaunchStart {
                    plane,
                    state,
                    rail: None,
                    impact_altitude_m: 0.0,
                })
            }
        }
    }
}

