//! Ply-level maps of one tile, for both cloth sides: the in-memory form of `maps.exr`.
//!
//! Pixel ↔ (u, v): texel `(i, j)` (column `i`, row `j`, row 0 at the top of the image, as EXR
//! and PNG store it) covers `u ∈ [i/N, (i+1)/N)` and `v ∈ [1 − (j+1)/N, 1 − j/N)`; its centre is
//! `u = (i + ½)/N`, `v = 1 − (j + ½)/N`. `u` runs along +x (weft direction), `v` along +y (warp
//! direction). Physical position in mm: `x = u · tile_mm[0]`, `y = v · tile_mm[1]`. Arrays are
//! row-major in that image order, index `j · N + i`.

/// The quantities stored per side, with their EXR channel names.
pub const QUANTITIES: &[(&str, &[&str])] = &[
    ("tangent", &["X", "Y", "Z"]),
    ("normal", &["X", "Y", "Z"]),
    ("height", &["Y"]),
    ("id", &["Y"]),
    ("ply", &["Y"]),
    ("coverage", &["Y"]),
    ("k_rs", &["R", "G", "B"]),
    ("k_rd", &["R", "G", "B"]),
    ("k_ts", &["R", "G", "B"]),
    ("k_td", &["R", "G", "B"]),
    ("params", &["sigma", "thickness", "w"]),
];

/// The two cloth sides.
pub const SIDES: [&str; 2] = ["front", "back"];

/// The maps of one side.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SideMaps {
    /// Fiber direction on the visible ply surface (unit, orthogonal to `normal`).
    pub tangent: Vec<[f32; 3]>,
    /// Ply surface normal, pointing out of this side (unit).
    pub normal: Vec<[f32; 3]>,
    /// Height of the visible surface in mm relative to the mid-plane (z, both sides).
    pub height: Vec<f32>,
    /// 0 in a gap, else 1 + yarn index in the manifest's yarn table.
    pub id: Vec<u32>,
    /// Ply index within the yarn.
    pub ply: Vec<u32>,
    /// Fraction of the texel covered by yarn.
    pub coverage: Vec<f32>,
    pub k_rs: Vec<[f32; 3]>,
    pub k_rd: Vec<[f32; 3]>,
    pub k_ts: Vec<[f32; 3]>,
    pub k_td: Vec<[f32; 3]>,
    /// `sigma`, optical `thickness`, `w`.
    pub params: Vec<[f32; 3]>,
}

impl SideMaps {
    /// Maps of `n` texels, all gap.
    pub fn new(n: usize) -> Self {
        let mut m = Self::zeroed(n);
        m.tangent.fill([1.0, 0.0, 0.0]);
        m.normal.fill([0.0, 0.0, 1.0]);
        m
    }

    /// Maps of `n` texels, every value zero. The memory is mapped lazily (a writer that fills
    /// every texel in parallel also faults the pages in, in parallel).
    pub fn zeroed(n: usize) -> Self {
        SideMaps {
            tangent: vec![[0.0; 3]; n],
            normal: vec![[0.0; 3]; n],
            height: vec![0.0; n],
            id: vec![0; n],
            ply: vec![0; n],
            coverage: vec![0.0; n],
            k_rs: vec![[0.0; 3]; n],
            k_rd: vec![[0.0; 3]; n],
            k_ts: vec![[0.0; 3]; n],
            k_td: vec![[0.0; 3]; n],
            params: vec![[0.0; 3]; n],
        }
    }

    /// The channels of a quantity as planar f32 arrays (ids as exact f32 for statistics).
    pub fn channels(&self, quantity: &str) -> Vec<Vec<f32>> {
        let v3 = |v: &Vec<[f32; 3]>| (0..3).map(|c| v.iter().map(|p| p[c]).collect()).collect();
        match quantity {
            "tangent" => v3(&self.tangent),
            "normal" => v3(&self.normal),
            "height" => vec![self.height.clone()],
            "id" => vec![self.id.iter().map(|&x| x as f32).collect()],
            "ply" => vec![self.ply.iter().map(|&x| x as f32).collect()],
            "coverage" => vec![self.coverage.clone()],
            "k_rs" => v3(&self.k_rs),
            "k_rd" => v3(&self.k_rd),
            "k_ts" => v3(&self.k_ts),
            "k_td" => v3(&self.k_td),
            "params" => v3(&self.params),
            _ => Vec::new(),
        }
    }

    pub fn len(&self) -> usize {
        self.height.len()
    }

    pub fn is_empty(&self) -> bool {
        self.height.is_empty()
    }
}

/// Both sides of a tile.
#[derive(Debug, Clone, PartialEq)]
pub struct Maps {
    /// Texels per tile side.
    pub resolution: u32,
    /// Physical tile size in mm (x, y).
    pub tile_mm: [f32; 2],
    pub front: SideMaps,
    pub back: SideMaps,
}

impl Maps {
    pub fn side(&self, name: &str) -> Option<&SideMaps> {
        match name {
            "front" => Some(&self.front),
            "back" => Some(&self.back),
            _ => None,
        }
    }

    pub fn side_mut(&mut self, name: &str) -> Option<&mut SideMaps> {
        match name {
            "front" => Some(&mut self.front),
            "back" => Some(&mut self.back),
            _ => None,
        }
    }
}

impl Maps {
    /// The coarsest mip level of `resolution`² maps: the number of halvings an even resolution
    /// allows (a power of two halves down to 1×1). The renderer filters every level from these
    /// maps and their one precompute (`docs/model.md`, section 3).
    pub fn max_level(resolution: u32) -> u32 {
        if resolution == 0 {
            0
        } else {
            resolution.trailing_zeros()
        }
    }
}
