//! Initial conditions: earth-relative launch states and orbit starts.

use crate::dynamics::State;
use crate::earth::Earth;
use crate::orbit;

/// Inertial state from an earth-relative speed and flight-path angle at a site (docs/physics.md §3):
/// Vr = V sin g, Vv = V cos g + omega r cos(lat) sin(Az) (the in-plane part of the earth's rotation).
pub fn earth_relative_state(
    earth: &Earth,
    latitude_rad: f64,
    azimuth_rad: f64,
    altitude_m: f64,
    speed_m_s: f64,
    flight_path_angle_rad: f64,
    mass_kg: f64,
) -> State {
    let r = earth.surface_radius(latitude_rad) + altitude_m;
    let boost = earth.rotation_rad_s * r * latitude_rad.cos() * azimuth_rad.sin();
    let (s, c) = flight_path_angle_rad.sin_cos();
    State {
        vr_m_s: speed_m_s * s,
        vv_m_s: speed_m_s * c + boost,
        r_m: r,
        nu_rad: 0.0,
        mass_kg,
    }
}

/// Launch azimuths (rad, clockwise from north) for an orbit of inclination `inclination_rad`
/// from a site at `latitude_rad` (Vallado, "Fundamentals of Astrodynamics", launch azimuth):
/// the inertial azimuth sin(beta_i) = cos(i) / cos(lat), northbound in [-90, 90] deg or
/// southbound 180 - beta_i; and the earth-relative azimuth that gives it at the orbital speed
/// `target_speed_m_s` over a surface moving east at `site_speed_m_s` (omega r cos lat):
/// tan(beta_rot) = (v sin beta_i - v_site) / (v cos beta_i). `None` when the inclination cannot
/// be reached from this latitude: i < |lat| or i > 180 - |lat|.
pub fn launch_azimuths(
    latitude_rad: f64,
    inclination_rad: f64,
    southbound: bool,
    target_speed_m_s: f64,
    site_speed_m_s: f64,
) -> Option<(f64, f64)> {
    let cos_lat = latitude_rad.cos();
    let lat = latitude_rad.abs();
    if inclination_rad < lat || inclination_rad > std::f64::consts::PI - lat {
        return None;
    }
    let s = if cos_lat > 1e-15 {
        (inclination_rad.cos() / cos_lat).clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let north = s.asin();
    let beta_i = if southbound {
        std::f64::consts::PI - north
    } else {
        north
    };
    let (sb, cb) = beta_i.sin_cos();
    let beta_rot = (target_speed_m_s * sb - site_speed_m_s).atan2(target_speed_m_s * cb);
    Some((beta_i, beta_rot))
}

/// Inclination (rad, in [0, pi]) of the flight plane through latitude `lat` at local azimuth
/// `az`: cos i = cos(lat) sin(az), the same anywhere along the plane's great circle.
pub fn inclination(lat: f64, az: f64) -> f64 {
    (lat.cos() * az.sin()).clamp(-1.0, 1.0).acos()
}

/// State on the orbit (a, e) at true anomaly f; downrange is measured from here.
pub fn orbit_state(earth: &Earth, a_m: f64, e: f64, true_anomaly_rad: f64, mass_kg: f64) -> State {
    let (r, vr, vv) = orbit::state_from_elements(earth.mu_m3_s2, a_m, e, true_anomaly_rad);
    State {
        vr_m_s: vr,
        vv_m_s: vv,
        r_m: r,
        nu_rad: 0.0,
        mass_kg,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::earth::Shape;

    #[test]
    fn green_river_launch_matches_seed_000_appendix_2() {
        // Seed 000 (lecture slides "Launch Dynamics II", docs/physics.md §8) app. 2:
        // a 6378.13649 km, b 6356.7515 km, omega 7.292115e-5, mu 3.986e5 km^3/s^2;
        // 38 deg N, 1.21 km, 15 m/s at 85 deg above the horizontal, thrown due east.
        let earth = Earth {
            shape: Shape::Oblate {
                equatorial_radius_m: 6_378_136.49,
                polar_radius_m: 6_356_751.5,
            },
            mu_m3_s2: 3.986e14,
            rotation_rad_s: 7.292115e-5,
            j2: 0.0,
        };
        let lat = 38f64.to_radians();
        assert!((earth.surface_radius(lat) / 1e3 - 6370.01).abs() < 0.005);
        let x = earth_relative_state(
            &earth,
            lat,
            90f64.to_radians(),
            1210.0,
            15.0,
            85f64.to_radians(),
            1.0,
        );
        let v_earth = x.vv_m_s - 15.0 * 85f64.to_radians().cos();
        assert!((v_earth - 366.11).abs() < 0.005);
        let gamma = x.vr_m_s.atan2(x.vv_m_s).to_degrees();
        assert!((gamma - 2.329).abs() < 0.0005);
        let el = orbit::elements(earth.mu_m3_s2, x.r_m, x.vr_m_s, x.vv_m_s);
        // The seed rounds its inputs to 5 digits (14.942, 367.42 m/s), so a and e agree to about that.
        assert!((el.a_m / 1e3 - 3189.056).abs() < 0.05);
        assert!((el.e - 0.9978422).abs() < 2e-6);
        assert!((el.true_anomaly_rad.to_degrees() - 179.995).abs() < 0.0005);
    }
}
