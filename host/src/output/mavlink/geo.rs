//! The geodetic origin that turns the room's metres into the latitude, longitude and altitude of
//! the global-position messages (WGS-84).

use super::*;

/// WGS-84 semi-major axis, m.
pub(super) const WGS84_A_M: f64 = 6_378_137.0;
/// WGS-84 flattening.
const WGS84_F: f64 = 1.0 / 298.257_223_563;

/// Where the NED world origin lies on the WGS-84 ellipsoid: what turns the local positions into
/// the latitude / longitude of `ADSB_VEHICLE` and `GLOBAL_POSITION_INT` ([`TrackMapping`]).
/// Set it to the autopilot's EKF origin (indoors: the origin set from the ground station before
/// arming) so that both agree where a track is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeoOrigin {
    /// Latitude, degrees north, −89.9 … 89.9 (the local plane needs a non-zero east scale).
    pub lat_deg: f64,
    /// Longitude, degrees east, −180 … 180.
    pub lon_deg: f64,
    /// Altitude of the origin above mean sea level, m (as the autopilot's origin has it).
    pub alt_m: f64,
}

impl GeoOrigin {
    /// A checked origin: finite, latitude within ±89.9°, longitude within ±180°.
    pub fn new(lat_deg: f64, lon_deg: f64, alt_m: f64) -> anyhow::Result<Self> {
        if !(lat_deg.is_finite() && lon_deg.is_finite() && alt_m.is_finite()) {
            bail!("geodetic origin {lat_deg},{lon_deg},{alt_m}: not finite");
        }
        if lat_deg.abs() > 89.9 {
            bail!("geodetic origin latitude {lat_deg}: outside -89.9 … 89.9 degrees");
        }
        if lon_deg.abs() > 180.0 {
            bail!("geodetic origin longitude {lon_deg}: outside -180 … 180 degrees");
        }
        Ok(Self {
            lat_deg,
            lon_deg,
            alt_m,
        })
    }

    /// Parse `LAT,LON,ALT` (degrees, degrees, m AMSL).
    pub fn parse(s: &str) -> anyhow::Result<Self> {
        let v: Vec<&str> = s.split(',').map(str::trim).collect();
        let [lat, lon, alt] = v[..] else {
            bail!("geodetic origin {s:?}: expected LAT,LON,ALT");
        };
        let num = |name: &str, t: &str| -> anyhow::Result<f64> {
            t.parse()
                .map_err(|_| anyhow!("geodetic origin {s:?}: {name} {t:?} is not a number"))
        };
        Self::new(
            num("latitude", lat)?,
            num("longitude", lon)?,
            num("altitude", alt)?,
        )
    }

    /// A NED offset from the origin (m) as `[latitude °, longitude °, altitude m AMSL]`, on the
    /// plane tangent at the origin with the ellipsoid's meridian and prime-vertical radii of
    /// curvature there (longitude wrapped to −180 … 180).
    pub fn geodetic(&self, ned: [f64; 3]) -> [f64; 3] {
        let e2 = WGS84_F * (2.0 - WGS84_F);
        let (s, c) = self.lat_deg.to_radians().sin_cos();
        let w = (1.0 - e2 * s * s).sqrt();
        let meridian = WGS84_A_M * (1.0 - e2) / (w * w * w) + self.alt_m;
        let prime_vertical = WGS84_A_M / w + self.alt_m;
        let lat = self.lat_deg + (ned[0] / meridian).to_degrees();
        let mut lon = self.lon_deg + (ned[1] / (prime_vertical * c)).to_degrees();
        if lon >= 180.0 {
            lon -= 360.0;
        } else if lon < -180.0 {
            lon += 360.0;
        }
        [lat, lon, self.alt_m - ned[2]]
    }
}

impl fmt::Display for GeoOrigin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{},{},{}", self.lat_deg, self.lon_deg, self.alt_m)
    }
}
