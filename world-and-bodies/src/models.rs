//! The robots' fixed properties (thesis §6.1, Table 6.1): each body's drive, size, speed and
//! acceleration limits, camera height and odometry noise, and the PTU's joint limits, slew rates
//! and field of view — what the HAL controls to and the simulator simulates, the same numbers for
//! both.

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Drive {
    /// Forward speed and turning only (vy is ignored).
    Differential,
    /// Forward, sideways and turning.
    Omni,
}

/// A body's fixed properties.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyModel {
    pub name: &'static str,
    pub drive: Drive,
    /// Half the width [m]: the bumper's disc.
    pub radius: f64,
    pub max_v: f64,
    pub max_w: f64,
    /// Linear [m/s²] and angular [rad/s²] acceleration limits.
    pub acc_v: f64,
    pub acc_w: f64,
    /// Height of the camera's optical centre [m].
    pub camera_height: f64,
    /// Stationary standard deviation of the odometry error: position [m], heading [rad].
    pub odometry_sigma: (f64, f64),
    /// The drive stops when no velocity command arrives for this long [s].
    pub watchdog_s: f64,
}

impl BodyModel {
    /// Rolloottori: about 0.42 m wide, differential drive (Table 6.1).
    pub fn rolloottori() -> Self {
        Self {
            name: "rolloottori",
            drive: Drive::Differential,
            radius: 0.21,
            max_v: 0.6,
            max_w: 1.6,
            acc_v: 1.0,
            acc_w: 4.0,
            camera_height: 1.15,
            odometry_sigma: (0.01, 0.005),
            watchdog_s: 1.0,
        }
    }

    /// MARY: omni-directional base.
    pub fn mary() -> Self {
        Self {
            name: "mary",
            drive: Drive::Omni,
            radius: 0.28,
            max_v: 0.5,
            max_w: 1.2,
            acc_v: 0.8,
            acc_w: 3.0,
            camera_height: 1.35,
            odometry_sigma: (0.01, 0.005),
            watchdog_s: 1.0,
        }
    }

    pub fn by_name(name: &str) -> Option<Self> {
        match name {
            "rolloottori" => Some(Self::rolloottori()),
            "mary" => Some(Self::mary()),
            _ => None,
        }
    }
}

/// Joint limits and rates of the PTU.
#[derive(Debug, Clone, PartialEq)]
pub struct PtuModel {
    pub pan: (f64, f64),
    pub tilt: (f64, f64),
    pub zoom: (f64, f64),
    /// Slew rates [rad/s, rad/s, zoom steps/s].
    pub rates: [f64; 3],
    /// Horizontal field of view at zoom 1 [rad]; it narrows as 1/zoom.
    pub hfov_wide: f64,
}

impl Default for PtuModel {
    fn default() -> Self {
        Self {
            pan: (-100f64.to_radians(), 100f64.to_radians()),
            tilt: (-25f64.to_radians(), 25f64.to_radians()),
            zoom: (1.0, 10.0),
            rates: [80f64.to_radians(), 50f64.to_radians(), 3.0],
            hfov_wide: 48.8f64.to_radians(),
        }
    }
}

impl PtuModel {
    /// Clamps (pan, tilt, zoom) into the joints' ranges.
    pub fn clamp(&self, j: [f64; 3]) -> [f64; 3] {
        [
            j[0].clamp(self.pan.0, self.pan.1),
            j[1].clamp(self.tilt.0, self.tilt.1),
            j[2].clamp(self.zoom.0, self.zoom.1),
        ]
    }

    pub fn hfov(&self, zoom: f64) -> f64 {
        self.hfov_wide / zoom.max(1.0)
    }
}

/// An angle in (−π, π].
pub fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let r = a.rem_euclid(t);
    if r > std::f64::consts::PI { r - t } else { r }
}
