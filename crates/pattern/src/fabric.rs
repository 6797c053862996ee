//! The intermediate form every pattern lowers to: a periodic set of 3D yarn centrelines with
//! elliptical cross-sections and ply structure. The rasteriser reads only this, so a new kind of
//! pattern (knits) only needs a new front end that produces a [`Fabric`].
//!
//! Units are millimetres and radians. The tile spans `[0, tile.x) × [0, tile.y)` in the cloth
//! plane (x = u, y = v); z is the front's outward normal and z = 0 the cloth mid-plane.

use glam::{DVec2, DVec3};

use crate::spec::{Appearance, Twist};

/// What a yarn is in its pattern.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum YarnKind {
    Warp,
    Weft,
}

impl YarnKind {
    pub fn name(self) -> &'static str {
        match self {
            YarnKind::Warp => "warp",
            YarnKind::Weft => "weft",
        }
    }
}

/// Ply and fiber structure of one yarn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlyStructure {
    /// Number of plies, 1 to 8.
    pub count: u8,
    /// Requested ply twist angle (radians) and direction.
    pub twist: f64,
    pub direction: Twist,
    /// Fiber twist angle about each ply's axis (radians) and direction.
    pub fiber_twist: f64,
    pub fiber_direction: Twist,
}

/// One yarn of the tile.
#[derive(Debug, Clone)]
pub struct YarnCurve {
    pub kind: YarnKind,
    /// Index of the thread within its set (warp j, pick i).
    pub thread: usize,
    /// Name of the yarn in the pattern (`warp`, `weft`, or an entry of `yarns`).
    pub yarn_name: String,
    /// Centreline polyline in mm. The curve is periodic: the last point equals the first plus
    /// `period`, and the yarn continues in the neighbouring tiles.
    pub points: Vec<DVec3>,
    pub period: DVec2,
    /// Half width (in the cloth plane) and half thickness (through it) in mm.
    pub half_width: f64,
    pub half_thickness: f64,
    pub plies: PlyStructure,
    pub appearance: Appearance,
    /// Rate of the ply phase along the arc length (radians per mm), chosen so that the ply
    /// pattern is periodic over the tile; see [`YarnCurve::finish`].
    pub ply_rate: f64,
    /// The ply twist angle that rate gives on the yarn's surface (radians).
    pub effective_ply_twist: f64,
}

impl YarnCurve {
    /// Arc length of the centreline over one period.
    pub fn length(&self) -> f64 {
        self.points.windows(2).map(|w| (w[1] - w[0]).length()).sum()
    }

    /// Sets the ply phase rate: the twist angle `α` on a yarn of half width `a` needs
    /// `dφ/ds = tan α / a`; the phase must advance by a multiple of `2π / N` over one period so
    /// that the tile wraps, so the rate is rounded to the nearest such value (at least one step
    /// when `α > 0`). The angle actually produced is kept in `effective_ply_twist`.
    pub fn finish(mut self) -> Self {
        let n = self.plies.count as f64;
        let len = self.length();
        let a = self.half_width;
        let want = self.plies.twist.tan() / a;
        let step = std::f64::consts::TAU / n;
        let steps = if self.plies.twist > 0.0 && self.plies.count > 1 {
            (want * len / step).round().max(1.0)
        } else {
            0.0
        };
        self.ply_rate = if len > 0.0 { steps * step / len } else { 0.0 };
        self.effective_ply_twist = (a * self.ply_rate).atan();
        self
    }
}

/// A whole tile.
#[derive(Debug, Clone)]
pub struct Fabric {
    /// Display name.
    pub name: String,
    /// Tile size in mm.
    pub tile: DVec2,
    pub yarns: Vec<YarnCurve>,
    /// The interlacement rows (top first) for the manifest, when the pattern is woven.
    pub interlacement_rows: Vec<String>,
}
