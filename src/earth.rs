//! Earth models: shape (altitude), gravity and rotation.

/// Standard gravity (m/s^2), used for Isp and g loads.
pub const G0: f64 = 9.80665;

#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Sphere of the given radius.
    Spherical { radius_m: f64 },
    /// Oblate spheroid: altitude above the surface at the geocentric latitude.
    Oblate {
        equatorial_radius_m: f64,
        polar_radius_m: f64,
    },
    /// Flat earth with constant gravity; `radius_m` only converts downrange angle to distance.
    Flat { radius_m: f64, gravity_m_s2: f64 },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Earth {
    pub shape: Shape,
    pub mu_m3_s2: f64,
    pub rotation_rad_s: f64,
    /// Second zonal harmonic, referred to `reference_radius()`.
    pub j2: f64,
}

impl Earth {
    #[inline]
    pub fn is_flat(&self) -> bool {
        matches!(self.shape, Shape::Flat { .. })
    }

    /// Equatorial (or spherical) radius: the J2 reference radius.
    #[inline]
    pub fn reference_radius(&self) -> f64 {
        match self.shape {
            Shape::Spherical { radius_m } | Shape::Flat { radius_m, .. } => radius_m,
            Shape::Oblate {
                equatorial_radius_m,
                ..
            } => equatorial_radius_m,
        }
    }

    /// Surface radius at geocentric latitude `lat`.
    pub fn surface_radius(&self, lat: f64) -> f64 {
        self.surface_radius_from_sin(lat.sin())
    }

    /// Surface radius at the geocentric latitude whose sine is `sin_lat`.
    #[inline]
    pub fn surface_radius_from_sin(&self, sin_lat: f64) -> f64 {
        match self.shape {
            Shape::Spherical { radius_m } | Shape::Flat { radius_m, .. } => radius_m,
            Shape::Oblate {
                equatorial_radius_m: a,
                polar_radius_m: b,
            } => {
                // R = a / sqrt(1 + e^2/(1-e^2) sin^2(lat)), e^2 = 1 - (b/a)^2 (docs/physics.md §1).
                let e2 = 1.0 - (b / a).powi(2);
                a / (1.0 + e2 / (1.0 - e2) * sin_lat.powi(2)).sqrt()
            }
        }
    }

    /// Gravitational acceleration (radial up, north) at radius r and the geocentric latitude
    /// whose sine and cosine are `s`, `c`.
    #[inline]
    pub fn gravity(&self, r: f64, s: f64, c: f64) -> (f64, f64) {
        if let Shape::Flat { gravity_m_s2, .. } = self.shape {
            return (-gravity_m_s2, 0.0);
        }
        let g = self.mu_m3_s2 / (r * r);
        if self.j2 == 0.0 {
            return (-g, 0.0);
        }
        // Gradient of mu/r [1 - J2 (Re/r)^2 P2(sin lat)] (Vallado, eq. 8-21, radial and latitudinal parts).
        let k = self.j2 * (self.reference_radius() / r).powi(2);
        (
            -g * (1.0 - 1.5 * k * (3.0 * s * s - 1.0)),
            -3.0 * g * k * s * c,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn j2_on_equator_matches_nesc_local_gravity() {
        // NESC TM-2015-218675 Table 73 constants; README: 32.10653595 ft/s^2 at re + 30000 ft.
        let earth = Earth {
            shape: Shape::Oblate {
                equatorial_radius_m: 6378137.0,
                polar_radius_m: 6378137.0 * (1.0 - 1.0 / 298.257223563),
            },
            mu_m3_s2: 3.986004418e14,
            rotation_rad_s: 7.292115e-5,
            j2: 0.00108262982,
        };
        let (gr, gn) = earth.gravity(6378137.0 + 30000.0 * 0.3048, 0.0, 1.0);
        assert!((-gr / 0.3048 - 32.10653595).abs() < 1e-7);
        assert_eq!(gn, 0.0);
    }
}
