//! The intermediate form every pattern lowers to: a periodic set of 3D yarn centrelines with
//! elliptical cross-sections and ply structure. The rasteriser reads only this, so a new kind of
//! pattern (knits) only needs a new front end that produces a [`Fabric`].
//!
//! Units are millimetres and radians. The tile spans `[0, tile.x) × [0, tile.y)` in the cloth
//! plane (x = u, y = v); z is the front's outward normal and z = 0 the cloth mid-plane.

use glam::{DVec2, DVec3};

use crate::spec::{Appearance, Twist};

/// The most centreline points a tile may hold, after it is repeated for the ply twist and for
/// near-square texels ([`Fabric::twist_repeats`], [`Fabric::squared`]): the bound on the
/// compile's memory that does not grow with the resolution, checked before the tile is
/// repeated. The rasteriser keeps at most 256 bytes per point
/// ([`crate::raster::BYTES_PER_POINT`]), so at most 4 GiB here, beside the maps: twice what
/// the largest woven tile the readers accept (2¹⁸ crossings × 16 points × 2 sets) holds
/// before it is repeated. The compile also refuses a tile whose maps and points do not fit
/// in the machine's available memory.
pub const MAX_TILE_POINTS: usize = 1 << 24;

/// What a yarn is in its pattern.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum YarnKind {
    Warp,
    Weft,
    /// One row of a knit.
    Course,
}

impl YarnKind {
    pub fn name(self) -> &'static str {
        match self {
            YarnKind::Warp => "warp",
            YarnKind::Weft => "weft",
            YarnKind::Course => "course",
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
    /// Per-segment colour (`k_rd` and `k_td`) overriding `appearance`, for colourwork: one entry
    /// per segment (`points.len() − 1`), or empty.
    pub segment_colors: Vec<crate::spec::Rgb>,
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
    /// when `α > 0`). The angle actually produced is kept in `effective_ply_twist`. The ply
    /// geometry then wraps with the tile; the ply *labels* wrap only when the tile holds whole
    /// turns, otherwise they shift by a constant at the yarn's seam (a relabelling of identical
    /// plies, invisible in every other map).
    pub fn finish(mut self) -> Self {
        let len = self.length();
        let a = self.half_width;
        self.effective_ply_twist = realised_twist(self.plies.twist, self.plies.count, a, len);
        self.ply_rate = self.effective_ply_twist.tan() / a;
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
    /// For the manifest, top row first: a woven tile's interlacement (`X` = warp up), or a knit
    /// tile's stitches as seen on the front (`K`, `P`; cables show as their knit stitches).
    pub interlacement_rows: Vec<String>,
}

impl Fabric {
    /// The same fabric over `nx × ny` repeats of its tile, as one tile.
    pub fn repeated(&self, nx: usize, ny: usize) -> Fabric {
        let (nx, ny) = (nx.max(1), ny.max(1));
        let tile = DVec2::new(self.tile.x * nx as f64, self.tile.y * ny as f64);
        let mut yarns = Vec::new();
        for y in &self.yarns {
            // A yarn that runs along an axis is lengthened over that axis's repeats and copied
            // over the other's.
            let along_x = y.period.x != 0.0;
            let (len_n, copy_n) = if along_x { (nx, ny) } else { (ny, nx) };
            for c in 0..copy_n {
                let offset = if along_x {
                    DVec3::new(0.0, c as f64 * self.tile.y, 0.0)
                } else {
                    DVec3::new(c as f64 * self.tile.x, 0.0, 0.0)
                };
                let mut pts = Vec::with_capacity(y.points.len() * len_n);
                let mut colors = Vec::with_capacity(y.segment_colors.len() * len_n);
                for l in 0..len_n {
                    let shift = y.period.extend(0.0) * l as f64 + offset;
                    let body = &y.points[..y.points.len() - 1];
                    pts.extend(body.iter().map(|p| *p + shift));
                    colors.extend_from_slice(&y.segment_colors);
                }
                pts.push(y.points[0] + offset + y.period.extend(0.0) * len_n as f64);
                let mut yc = y.clone();
                yc.points = pts;
                yc.segment_colors = colors;
                yc.period = y.period * len_n as f64;
                // Copies are new threads of their set, numbered after the original ones.
                let set = self.yarns.iter().filter(|o| o.kind == y.kind).count();
                yc.thread = y.thread + c * set;
                // The ply phase rate stays: it already wraps over one tile, so over several.
                yarns.push(yc);
            }
        }
        // Rows are listed top first: the tile's rows repeat down the list, each row along itself.
        let mut rows = Vec::with_capacity(self.interlacement_rows.len() * ny);
        for _ in 0..ny {
            rows.extend(self.interlacement_rows.iter().map(|r| r.repeat(nx)));
        }
        Fabric {
            name: self.name.clone(),
            tile,
            yarns,
            interlacement_rows: rows,
        }
    }

    /// The repeats along the shorter side that make texels close to square: the sides' ratio,
    /// rounded, within 1 to 16.
    pub fn square_repeats(&self) -> usize {
        square_repeats_of(self.tile)
    }

    /// Repeats the tile along its shorter side so that texels are close to square: `k` repeats
    /// where the sides' ratio rounds to `k ≥ 2` (at most 16, [`Fabric::square_repeats`]).
    pub fn squared(self) -> Fabric {
        let k = self.square_repeats();
        if k < 2 {
            return self;
        }
        if self.tile.x > self.tile.y {
            self.repeated(1, k)
        } else {
            self.repeated(k, 1)
        }
    }

    /// The centreline points of all yarns.
    pub fn points(&self) -> usize {
        self.yarns.iter().map(|y| y.points.len()).sum()
    }
}

/// [`Fabric::square_repeats`] of a tile of size `tile` (mm).
pub fn square_repeats_of(tile: DVec2) -> usize {
    let ratio = tile.x.max(tile.y) / tile.x.min(tile.y);
    if ratio.is_finite() {
        (ratio.round() as usize).clamp(1, 16)
    } else {
        1
    }
}

/// The ply twist a yarn of half width `a` and period length `len` realises for a requested
/// twist (radians): the phase must advance by whole ply steps (`2π / N`) per period.
pub fn realised_twist(twist: f64, plies: u8, a: f64, len: f64) -> f64 {
    if plies <= 1 || twist <= 0.0 || len <= 0.0 {
        return 0.0;
    }
    let step = std::f64::consts::TAU / plies as f64;
    let steps = (twist.tan() / a * len / step).round().max(1.0);
    (a * steps * step / len).atan()
}

impl Fabric {
    /// The smallest repeat `(nx, ny)` of the tile (at most 16 tiles) over which every yarn's
    /// realised ply twist is within 1.5° of the requested one, or the closest one when none is.
    /// (A tighter bound can need many repeats, and each costs texels per thread.)
    pub fn twist_repeats(&self) -> (usize, usize) {
        self.twist_repeats_within(16)
    }

    /// [`Fabric::twist_repeats`] with at most `max` repeats in all (`nx · ny ≤ max`, at least 1).
    pub fn twist_repeats_within(&self, max: usize) -> (usize, usize) {
        let err = |nx: usize, ny: usize| {
            self.yarns
                .iter()
                .filter(|y| y.plies.count > 1 && y.plies.twist > 0.0)
                .map(|y| {
                    let n = if y.period.x != 0.0 { nx } else { ny } as f64;
                    let got =
                        realised_twist(y.plies.twist, y.plies.count, y.half_width, y.length() * n);
                    (got - y.plies.twist).abs()
                })
                .fold(0.0, f64::max)
        };
        let mut best: Option<((usize, usize), f64)> = None;
        for cost in 1..=max.clamp(1, 16) {
            for nx in 1..=cost {
                if cost % nx != 0 {
                    continue;
                }
                let ny = cost / nx;
                let e = err(nx, ny);
                if e <= 1.5f64.to_radians() {
                    return (nx, ny);
                }
                if best.is_none_or(|b| e < b.1 - 1e-12) {
                    best = Some(((nx, ny), e));
                }
            }
        }
        best.map_or((1, 1), |b| b.0)
    }

    /// Recomputes every yarn's ply phase rate for its (possibly lengthened) period.
    pub fn refinished(self) -> Fabric {
        Fabric {
            yarns: self.yarns.into_iter().map(YarnCurve::finish).collect(),
            ..self
        }
    }
}
