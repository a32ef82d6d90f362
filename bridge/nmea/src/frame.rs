//! WGS-84 latitude and longitude to the mission's local NED frame: exact through
//! earth-centred, earth-fixed coordinates, not a flat-earth scaling (docs/bridge.md).

/// WGS-84 semi-major axis, m, and flattening.
pub const WGS84_A: f64 = 6_378_137.0;
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;

/// A tangent plane at a mission origin (degrees, metres above the ellipsoid).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalFrame {
    pub lat0: f64,
    pub lon0: f64,
    pub h0: f64,
    origin: [f64; 3],
}

fn ecef(lat_deg: f64, lon_deg: f64, h: f64) -> [f64; 3] {
    let e2 = WGS84_F * (2.0 - WGS84_F);
    let (lat, lon) = (lat_deg.to_radians(), lon_deg.to_radians());
    let n = WGS84_A / (1.0 - e2 * lat.sin().powi(2)).sqrt();
    [
        (n + h) * lat.cos() * lon.cos(),
        (n + h) * lat.cos() * lon.sin(),
        (n * (1.0 - e2) + h) * lat.sin(),
    ]
}

impl LocalFrame {
    pub fn new(lat0: f64, lon0: f64, h0: f64) -> Self {
        Self {
            lat0,
            lon0,
            h0,
            origin: ecef(lat0, lon0, h0),
        }
    }

    /// North, east, down of a point, m.
    pub fn ned(&self, lat_deg: f64, lon_deg: f64, h: f64) -> [f64; 3] {
        let p = ecef(lat_deg, lon_deg, h);
        let d = [
            p[0] - self.origin[0],
            p[1] - self.origin[1],
            p[2] - self.origin[2],
        ];
        let (lat, lon) = (self.lat0.to_radians(), self.lon0.to_radians());
        let (sl, cl, so, co) = (lat.sin(), lat.cos(), lon.sin(), lon.cos());
        [
            -sl * co * d[0] - sl * so * d[1] + cl * d[2],
            -so * d[0] + co * d[1],
            -cl * co * d[0] - cl * so * d[1] - sl * d[2],
        ]
    }
}

impl LocalFrame {
    /// Latitude, longitude (degrees) and height of a point given in the frame: the
    /// inverse of [`Self::ned`], for a simulator that must speak NMEA.
    pub fn geodetic(&self, ned: [f64; 3]) -> (f64, f64, f64) {
        let (lat, lon) = (self.lat0.to_radians(), self.lon0.to_radians());
        let (sl, cl, so, co) = (lat.sin(), lat.cos(), lon.sin(), lon.cos());
        let [n, e, d] = ned;
        let p = [
            self.origin[0] - sl * co * n - so * e - cl * co * d,
            self.origin[1] - sl * so * n + co * e - cl * so * d,
            self.origin[2] + cl * n - sl * d,
        ];
        ecef_to_geodetic(p)
    }
}

/// Earth-centred, earth-fixed to latitude, longitude (degrees) and height, by fixed-point
/// iteration on the latitude (converges to below 1e-12 rad in a few steps near the
/// surface).
fn ecef_to_geodetic(p: [f64; 3]) -> (f64, f64, f64) {
    let e2 = WGS84_F * (2.0 - WGS84_F);
    let rho = p[0].hypot(p[1]);
    let lon = p[1].atan2(p[0]);
    let mut lat = p[2].atan2(rho * (1.0 - e2));
    let mut h = 0.0;
    for _ in 0..10 {
        let n = WGS84_A / (1.0 - e2 * lat.sin().powi(2)).sqrt();
        h = rho / lat.cos() - n;
        lat = p[2].atan2(rho * (1.0 - e2 * n / (n + h)));
    }
    (lat.to_degrees(), lon.to_degrees(), h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geodetic_inverts_ned_to_a_tenth_of_a_millimetre() {
        let frame = LocalFrame::new(63.43, 10.39, 12.0);
        for ned in [[0.0, 0.0, 0.0], [25.3, -11.7, 0.0], [-1300.0, 2400.0, -3.0]] {
            let (lat, lon, h) = frame.geodetic(ned);
            let back = frame.ned(lat, lon, h);
            for i in 0..3 {
                assert!((back[i] - ned[i]).abs() < 1e-4, "{ned:?} -> {back:?}");
            }
        }
    }

    /// Against the textbook radii of curvature at 45 deg: M = a (1 - e^2) / W^3 and
    /// N = a / W, W = sqrt(1 - e^2 sin^2 lat): one minute of arc of each.
    #[test]
    fn a_minute_of_latitude_and_of_longitude_at_45_degrees() {
        let e2 = WGS84_F * (2.0 - WGS84_F);
        let w = (1.0 - e2 * 0.5f64).sqrt();
        let (m, n) = (WGS84_A * (1.0 - e2) / w.powi(3), WGS84_A / w);
        let arc = (1.0f64 / 60.0).to_radians();
        let frame = LocalFrame::new(45.0, 10.0, 0.0);
        let north = frame.ned(45.0 + 1.0 / 60.0, 10.0, 0.0);
        assert!(
            (north[0] - m * arc).abs() < 0.01 && north[1].abs() < 1e-6,
            "{north:?}"
        );
        assert!((m * arc - 1852.20).abs() < 0.01, "M arc {}", m * arc);
        let east = frame.ned(45.0, 10.0 + 1.0 / 60.0, 0.0);
        let want = n * 45f64.to_radians().cos() * arc;
        assert!((east[1] - want).abs() < 0.01, "{east:?} vs {want}");
        // A parallel is not a great circle: it bends poleward off the tangent plane by
        // s^2 tan(lat) / 2N.
        assert!((east[0] - want * want / (2.0 * n)).abs() < 0.01, "{east:?}");
        assert!((want - 1314.11).abs() < 0.01, "N cos arc {want}");
        // The curvature drops a point 1.3 km away below the tangent plane: d = s^2 / 2R.
        assert!((east[2] - want * want / (2.0 * n)).abs() < 0.01, "{east:?}");
        assert_eq!(frame.ned(45.0, 10.0, 0.0), [0.0, 0.0, 0.0]);
    }
}
