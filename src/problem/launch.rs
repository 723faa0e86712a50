//! `[launch]`: where and how the flight starts.

use super::checks::{finite, invalid, non_negative, positive, Invalid};
use crate::dynamics::{Plane, State};
use crate::earth::{Earth, Shape};
use crate::launch;
use crate::mission::Rail;
use serde::Deserialize;

/// Lowest launch altitude accepted (m): the deepest ocean floor is at about -11 km.
const LOWEST_SITE_M: f64 = -11_000.0;

fn site_altitude(h: f64) -> Result<f64, Invalid> {
    match finite("launch.altitude_m", h)? {
        h if h < LOWEST_SITE_M => Err(invalid(
            "launch.altitude_m",
            format!("{h} m is below the deepest point of the earth's surface ({LOWEST_SITE_M} m)"),
        )),
        h => Ok(h),
    }
}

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
        azimuth_deg: Option<f64>,
        inclination_deg: Option<f64>,
        heading: Option<String>,
        target_speed_m_s: Option<f64>,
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
        azimuth_deg: Option<f64>,
        inclination_deg: Option<f64>,
        heading: Option<String>,
        target_speed_m_s: Option<f64>,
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
        azimuth_deg: Option<f64>,
        inclination_deg: Option<f64>,
        heading: Option<String>,
        target_speed_m_s: Option<f64>,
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
        azimuth_deg: Option<f64>,
        inclination_deg: Option<f64>,
        heading: Option<String>,
        target_speed_m_s: Option<f64>,
    },
}

/// How the flight plane is aimed: an azimuth, or an inclination and a heading.
struct Aim<'a> {
    latitude_deg: f64,
    azimuth_deg: Option<f64>,
    inclination_deg: Option<f64>,
    heading: Option<&'a str>,
    target_speed_m_s: Option<f64>,
}

/// The circular speed at this altitude is the default target speed of `inclination_deg`.
pub const DEFAULT_TARGET_ALTITUDE_M: f64 = 200e3;
fn vertical() -> f64 {
    90.0
}

impl LaunchConfig {
    fn aim(&self) -> Aim<'_> {
        match self {
            LaunchConfig::Ground {
                latitude_deg,
                azimuth_deg,
                inclination_deg,
                heading,
                target_speed_m_s,
                ..
            }
            | LaunchConfig::Rail {
                latitude_deg,
                azimuth_deg,
                inclination_deg,
                heading,
                target_speed_m_s,
                ..
            }
            | LaunchConfig::Air {
                latitude_deg,
                azimuth_deg,
                inclination_deg,
                heading,
                target_speed_m_s,
                ..
            }
            | LaunchConfig::Orbit {
                latitude_deg,
                azimuth_deg,
                inclination_deg,
                heading,
                target_speed_m_s,
                ..
            } => Aim {
                latitude_deg: *latitude_deg,
                azimuth_deg: *azimuth_deg,
                inclination_deg: *inclination_deg,
                heading: heading.as_deref(),
                target_speed_m_s: *target_speed_m_s,
            },
        }
    }

    /// The flight plane: the launch latitude and the plane's (inertial) azimuth, given directly
    /// (`azimuth_deg`, default 90: due east) or from `inclination_deg` and `heading`.
    fn plane(&self, earth: &Earth) -> Result<Plane, Invalid> {
        let aim = self.aim();
        let lat = finite("launch.latitude_deg", aim.latitude_deg)?;
        if lat.abs() > 90.0 {
            return Err(invalid(
                "launch.latitude_deg",
                format!("must be within [-90, 90], got {lat}"),
            ));
        }
        let lat0 = lat.to_radians();
        let Some(inc) = aim.inclination_deg else {
            for (key, given) in [
                ("heading", aim.heading.is_some()),
                ("target_speed_m_s", aim.target_speed_m_s.is_some()),
            ] {
                if given {
                    return Err(invalid(
                        format!("launch.{key}"),
                        "goes with launch.inclination_deg, which is not given",
                    ));
                }
            }
            let az = finite("launch.azimuth_deg", aim.azimuth_deg.unwrap_or(90.0))?;
            return Ok(Plane {
                lat0,
                az0: az.to_radians(),
            });
        };
        if aim.azimuth_deg.is_some() {
            return Err(invalid(
                "launch.azimuth_deg",
                "give either azimuth_deg or inclination_deg, not both",
            ));
        }
        let inc = finite("launch.inclination_deg", inc)?;
        let southbound = match aim.heading {
            None | Some("northbound") => false,
            Some("southbound") => true,
            Some(other) => {
                return Err(invalid(
                    "launch.heading",
                    format!("'{other}' is not one of northbound, southbound"),
                ))
            }
        };
        let target = match aim.target_speed_m_s {
            Some(v) => positive("launch.target_speed_m_s", v)?,
            None => {
                (earth.mu_m3_s2 / (earth.reference_radius() + DEFAULT_TARGET_ALTITUDE_M)).sqrt()
            }
        };
        let site_speed = earth.rotation_rad_s * earth.surface_radius(lat0) * lat0.cos();
        let (az0, _) = launch::launch_azimuths(
            lat0,
            inc.to_radians(),
            southbound,
            target,
            site_speed,
        )
        .ok_or_else(|| {
            invalid(
                "launch.inclination_deg",
                format!(
                    "an inclination of {inc} deg cannot be reached from latitude {lat} deg: it must lie within [{0}, {1}] deg (|latitude| to 180 - |latitude|)",
                    lat.abs(),
                    180.0 - lat.abs()
                ),
            )
        })?;
        Ok(Plane { lat0, az0 })
    }

    pub(crate) fn build(&self, earth: &Earth, mass_kg: f64) -> Result<LaunchStart, Invalid> {
        let plane = self.plane(earth)?;
        match *self {
            LaunchConfig::Ground {
                altitude_m,
                speed_m_s,
                flight_path_angle_deg,
                impact_altitude_m,
                ..
            }
            | LaunchConfig::Air {
                altitude_m,
                speed_m_s,
                flight_path_angle_deg,
                impact_altitude_m,
                ..
            } => {
                site_altitude(altitude_m)?;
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
                altitude_m,
                rail_length_m,
                elevation_deg,
                friction_coefficient,
                impact_altitude_m,
                ..
            } => {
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
                    site_altitude(altitude_m)?,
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
                ..
            } => {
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
                            "the orbit starts inside the earth: radius {:.1} m at true anomaly {true_anomaly_deg} deg is not above the surface radius {surface:.1} m ({})",
                            state.r_m,
                            surface_keys(earth)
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

/// The keys the earth's surface radius comes from, for messages.
fn surface_keys(earth: &Earth) -> &'static str {
    match earth.shape {
        Shape::Oblate { .. } => "from `earth.equatorial_radius_m` and `earth.polar_radius_m`",
        Shape::Spherical { .. } | Shape::Flat { .. } => "from `earth.radius_m`",
    }
}
