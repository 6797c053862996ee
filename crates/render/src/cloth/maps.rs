//! A bundle's maps and precompute data resolved at load into compact arrays: one record per
//! level-0 texel and side (the micro BSDF's parameters), one pair of visibility lobes per
//! texel, each side's visible-fraction table `F`, and per coarse level the prefiltered fiber
//! lobes of its blocks (module `prefilter`). A lookup at a hit is one index computation and
//! one read per array (see `docs/model.md`, sections 2 and 3).

use super::prefilter::{fiber_levels, FiberLevel};
use crate::math::floor_fast;
use clothc_bsdf::ClothParams;
use clothc_bundle::{Maps, SideMaps};
use clothc_precompute::{AgTable, Asg, Precomputed};
use glam::{Vec2, Vec3};
use std::collections::HashMap;
use std::f32::consts::{FRAC_PI_2, TAU};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};

/// One texel on one side: its frame and coverage, and which of the fabric's few yarn
/// appearances ([`Look`]) it wears. 32 bytes, aligned so that a lookup reads one cache line:
/// the texel read is the cache miss of a cloth hit (secondary rays land anywhere on the
/// tile), so the record holds only what varies per texel.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub(crate) struct Texel {
    pub(crate) tangent: Vec3,
    pub(crate) normal: Vec3,
    pub(crate) coverage: f32,
    /// Index into [`ClothMaps::looks`]; [`GAP`] where there is no yarn.
    pub(crate) look: u32,
}

/// [`Texel::look`] of a texel without yarn (`id = 0` or `coverage = 0`).
pub(crate) const GAP: u32 = u32::MAX;

/// The appearance parameters of a texel that do not vary across a yarn: stored once per
/// distinct value (compared bit for bit) and shared by every texel, level and side.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Look {
    sigma: f32,
    thickness: f32,
    w: f32,
    k_rs: Vec3,
    k_rd: Vec3,
    k_ts: Vec3,
    k_td: Vec3,
}

impl Look {
    fn of(p: &ClothParams) -> Look {
        Look {
            sigma: p.sigma,
            thickness: p.thickness,
            w: p.w,
            k_rs: p.k_rs,
            k_rd: p.k_rd,
            k_ts: p.k_ts,
            k_td: p.k_td,
        }
    }

    fn bits(&self) -> [u32; 15] {
        let [r0, r1, r2] = self.k_rs.to_array();
        let [d0, d1, d2] = self.k_rd.to_array();
        let [t0, t1, t2] = self.k_ts.to_array();
        let [e0, e1, e2] = self.k_td.to_array();
        [
            self.sigma,
            self.thickness,
            self.w,
            r0,
            r1,
            r2,
            d0,
            d1,
            d2,
            t0,
            t1,
            t2,
            e0,
            e1,
            e2,
        ]
        .map(f32::to_bits)
    }
}

impl Texel {
    /// The texel's [`ClothParams::sanitized`] parameters (exactly those of the maps), with
    /// `looks` the palette it indexes; `None` in a gap.
    #[inline]
    pub(crate) fn params(&self, looks: &[Look]) -> Option<ClothParams> {
        let l = looks.get(self.look as usize)?;
        Some(ClothParams {
            tangent: self.tangent,
            normal: self.normal,
            sigma: l.sigma,
            thickness: l.thickness,
            w: l.w,
            k_rs: l.k_rs,
            k_rd: l.k_rd,
            k_ts: l.k_ts,
            k_td: l.k_td,
            coverage: self.coverage,
        })
    }
}

fn v3(a: [f32; 3]) -> Vec3 {
    Vec3::from_array(a)
}

/// The palette of [`Look`]s being built, with the index of each value seen so far.
#[derive(Default)]
struct Palette {
    looks: Vec<Look>,
    index: HashMap<[u32; 15], u32>,
}

/// Texel `k`'s parameters as the maps hold them (not yet sanitised), and whether it is a gap
/// (`id = 0` or `coverage = 0`).
fn map_params(s: &SideMaps, k: usize) -> (ClothParams, bool) {
    let [sigma, thickness, w] = s.params[k];
    let p = ClothParams {
        tangent: v3(s.tangent[k]),
        normal: v3(s.normal[k]),
        sigma,
        thickness,
        w,
        k_rs: v3(s.k_rs[k]),
        k_rd: v3(s.k_rd[k]),
        k_ts: v3(s.k_ts[k]),
        k_td: v3(s.k_td[k]),
        coverage: s.coverage[k],
    };
    (p, s.id[k] == 0 || s.coverage[k] <= 0.0)
}

impl Palette {
    fn side_texels(&mut self, s: &SideMaps) -> Vec<Texel> {
        (0..s.len())
            .map(|k| {
                let (p, gap) = map_params(s, k);
                let p = p.sanitized();
                let look = if gap {
                    GAP
                } else {
                    let l = Look::of(&p);
                    let looks = &mut self.looks;
                    *self.index.entry(l.bits()).or_insert_with(|| {
                        looks.push(l);
                        (looks.len() - 1) as u32
                    })
                };
                Texel {
                    tangent: p.tangent,
                    normal: p.normal,
                    coverage: p.coverage,
                    look,
                }
            })
            .collect()
    }
}

/// The visible fraction `F(ω)` of one side, bilinear in `(θ, φ)` between cell centres.
#[derive(Clone, Debug)]
pub struct FTable {
    n_theta: usize,
    n_phi: usize,
    f: Vec<f32>,
}

impl FTable {
    fn new(t: &AgTable) -> FTable {
        FTable {
            n_theta: t.n_theta.max(1),
            n_phi: t.n_phi.max(1),
            f: t.f.clone(),
        }
    }

    /// `F ≡ 1`.
    fn one() -> FTable {
        FTable {
            n_theta: 1,
            n_phi: 1,
            f: vec![1.0],
        }
    }

    /// `F` for a unit direction `w` in the cloth frame on this table's side: `θ` is measured
    /// from the side's normal (`acos |w.z|`), `φ = atan2(w.y, w.x)`. Cell `(i, j)` holds the
    /// value at `θ_i = (i + ½) π / (2 n_θ)`, `φ_j = (j + ½) 2π / n_φ`; `θ` is clamped to the
    /// first and last centres, `φ` wraps.
    pub fn eval(&self, w: Vec3) -> f32 {
        let (nt, np) = (self.n_theta, self.n_phi);
        let theta = w.z.abs().min(1.0).acos();
        let x = (theta * nt as f32 / FRAC_PI_2 - 0.5).clamp(0.0, (nt - 1) as f32);
        let i0 = (x as usize).min(nt - 1);
        let i1 = (i0 + 1).min(nt - 1);
        let fx = x - i0 as f32;
        let mut phi = w.y.atan2(w.x);
        if phi < 0.0 {
            phi += TAU;
        }
        let y = phi * np as f32 / TAU - 0.5;
        let yf = floor_fast(y);
        let fy = y - yf;
        // y ∈ [−½, n_φ − ½], so ⌊y⌋ ∈ [−1, n_φ − 1]: wrap by comparison (an integer division
        // here was a sixth of the lookup). NaN casts to 0.
        let j0 = if yf < 0.0 {
            np - 1
        } else {
            (yf as usize).min(np - 1)
        };
        let j1 = if j0 + 1 == np { 0 } else { j0 + 1 };
        let at = |i: usize, j: usize| self.f[i * np + j];
        let a = at(i0, j0) + (at(i0, j1) - at(i0, j0)) * fy;
        let b = at(i1, j0) + (at(i1, j1) - at(i1, j0)) * fy;
        a + (b - a) * fx
    }
}

/// The shadowing data of a cloth: level 0's, which every level reads (`docs/model.md` 3).
#[derive(Debug)]
pub struct Shadowing {
    /// Per level-0 texel: the `[front, back]` visibility lobes.
    pub(crate) lobes: Vec<[Asg; 2]>,
    /// `[front, back]` visible-fraction tables.
    pub(crate) f: [FTable; 2],
    /// `[front, back]`: whether the precompute covers the side. A side it leaves out (of a
    /// cloth that lets no light through, which no ray was expected to reach) has zero lobes
    /// and `F ≡ 1`; a hit on it is shaded without shadowing ([`Shadowing::note_missing`]).
    pub(crate) has: [bool; 2],
    /// Hits on a side the precompute left out (reported once, counted for the summary).
    pub(crate) missing_hits: AtomicU64,
    /// `visibility: Exact`: the `[front, back]` exact horizons, texel-major (`azimuths` sines
    /// of elevation per texel), used instead of `lobes`; `f` is then the exact `F`.
    pub(crate) exact: Option<([Vec<f32>; 2], usize)>,
}

impl Shadowing {
    /// Counts a hit on a side without data, and warns at the first.
    pub(crate) fn note_missing(&self, back: bool, name: &str) {
        if self.missing_hits.fetch_add(1, Ordering::Relaxed) == 0 {
            eprintln!(
                "warning: cloth {name:?}: a ray hit the {} side, which the precompute left out \
                 (it was not expected to be seen); shading it without shadowing (precompute \
                 both sides to avoid this)",
                if back { "back" } else { "front" }
            );
        }
    }

    /// Hits so far on a side the precompute left out.
    pub fn missing_side_hits(&self) -> u64 {
        self.missing_hits.load(Ordering::Relaxed)
    }
}

/// The lobe of a side without data: `V ≡ 0`. It is read only for light leaving through that
/// side from a hit on the other, which maps that let no light through weigh by zero.
const NO_LIGHT: Asg = Asg {
    z: [0.0, 0.0, 1.0],
    x: [1.0, 0.0, 0.0],
    lambda1: 0.0,
    lambda2: 0.0,
    amplitude: 0.0,
};

impl super::Cloth {
    /// Whether any texel, on either side, after the overrides, lets light through: a gap or
    /// partial coverage (straight-through light), a transmitting lobe (`k_ts` or `k_td` > 0),
    /// or yarn thin enough for light to go straight through it (`e^{−T σ} > 0`, which bounds
    /// `e^{−T Λ(ω)}` as `Λ ≥ σ`). Coarse levels change only the fiber lobes (`σ̄ ≥ σ`), so
    /// level 0 decides.
    pub fn lets_light_through(&self) -> bool {
        self.maps.front.iter().chain(&self.maps.back).any(|t| {
            let Some(mut p) = t.params(&self.maps.looks) else {
                return true;
            };
            self.overrides.apply(&mut p);
            let p = p.sanitized();
            p.coverage < 1.0
                || p.k_ts.max_element() > 0.0
                || p.k_td.max_element() > 0.0
                || (-p.thickness * p.sigma).exp() > 0.0
        })
    }
}

/// One mip level: `resolution²` blocks of `2^L × 2^L` level-0 texels per side, each with
/// the prefiltered fiber lobes of its groups (module `prefilter`; none at level 0).
#[derive(Debug)]
pub struct Level {
    pub resolution: u32,
    /// `[front, back]`.
    pub(crate) fibers: [FiberLevel; 2],
}

/// `(i, j)` (column, row; row 0 at the top) of the texel of an `n × n` grid under tile
/// coordinates `st`, wrapped into the tile: `i = ⌊s n⌋`, `j = n − 1 − ⌊t n⌋`.
#[inline]
pub(crate) fn texel_ij(n: u32, st: Vec2) -> (u32, u32) {
    let n = n.max(1);
    let cell = |x: f32| {
        let f = x - floor_fast(x);
        // NaN casts to 0; f = 1 - ulp rounds to n: clamp.
        ((f * n as f32) as u32).min(n - 1)
    };
    (cell(st.x), n - 1 - cell(st.y))
}

impl Level {
    /// The texel index (row-major, row 0 at the top) of this level under tile coordinates
    /// `st`, wrapped into the tile: `i = ⌊s N⌋`, `j = N − 1 − ⌊t N⌋`.
    pub fn texel_index(&self, st: Vec2) -> usize {
        let (i, j) = texel_ij(self.resolution, st);
        (j * self.resolution.max(1) + i) as usize
    }

    /// Groups of prefiltered lobes held (both sides) and their bytes.
    pub fn fiber_groups(&self) -> (usize, usize) {
        let [f, b] = &self.fibers;
        (f.groups() + b.groups(), f.bytes() + b.bytes())
    }
}

/// The maps of a bundle in the form the material reads them: level 0's texels and, when
/// precompute data were supplied, their visibility lobes and the `F` tables; and every coarser
/// mip level the resolution allows (each halving needs an even resolution, down to 1 × 1) as
/// prefiltered fiber lobes.
#[derive(Debug)]
pub struct ClothMaps {
    /// The fabric's display name (from the manifest).
    pub name: String,
    /// `N`, texels per tile side at level 0.
    pub resolution: u32,
    /// Physical tile size in mm along u and v.
    pub tile_mm: [f32; 2],
    /// Level-0 texels of each side.
    pub(crate) front: Vec<Texel>,
    pub(crate) back: Vec<Texel>,
    /// Level `L` has `N / 2^L` blocks per side (level 0: the texels themselves).
    pub levels: Vec<Level>,
    /// The distinct yarn appearances the texels index ([`Texel`]).
    pub(crate) looks: Vec<Look>,
    /// `None` when no precompute was supplied for the bundle.
    pub shadowing: Option<Shadowing>,
    /// The compiled bundle's directory (empty for maps built in memory).
    pub bundle: PathBuf,
    /// The precompute bundle supplied (`None`: no shadowing data).
    pub precompute: Option<PathBuf>,
}

impl ClothMaps {
    /// Converts the maps of a (validated) bundle, with every mip level and no shadowing data.
    pub fn new(name: &str, maps: &Maps) -> ClothMaps {
        let mut palette = Palette::default();
        let front = palette.side_texels(&maps.front);
        let back = palette.side_texels(&maps.back);
        let n = maps.resolution;
        let count = Maps::max_level(n) as usize + 1;
        let (ff, fb) = rayon::join(
            || fiber_levels(&front, n as usize, count),
            || fiber_levels(&back, n as usize, count),
        );
        let mut levels = vec![Level {
            resolution: n,
            fibers: Default::default(),
        }];
        for (l, (f, b)) in ff.into_iter().zip(fb).enumerate() {
            levels.push(Level {
                resolution: n >> (l + 1),
                fibers: [f, b],
            });
        }
        ClothMaps {
            name: name.to_owned(),
            resolution: n,
            tile_mm: maps.tile_mm,
            front,
            back,
            levels,
            looks: palette.looks,
            shadowing: None,
            bundle: PathBuf::new(),
            precompute: None,
        }
    }

    /// As [`ClothMaps::new`], with the (level-0) precompute data `pre`. Fails when they hold
    /// another resolution than the maps.
    pub fn with_precompute(
        name: &str,
        maps: &Maps,
        pre: &Precomputed,
    ) -> Result<ClothMaps, String> {
        Self::with_precompute_vis(name, maps, pre, false)
    }

    /// As [`ClothMaps::with_precompute`]; with `exact`, visibility is the precompute's exact
    /// horizons and `F` its exact table (`clothc precompute --exact`; fails without them).
    pub fn with_precompute_vis(
        name: &str,
        maps: &Maps,
        pre: &Precomputed,
        exact: bool,
    ) -> Result<ClothMaps, String> {
        if pre.resolution != maps.resolution {
            return Err(format!(
                "the precompute holds {0}×{0} texels, but the maps have {1}×{1} (precompute \
                 level 0 of these very maps)",
                pre.resolution, maps.resolution
            ));
        }
        let mut cm = ClothMaps::new(name, maps);
        let has = [pre.front.is_some(), pre.back.is_some()];
        let n = maps.resolution as usize;
        let lobe = |s: &Option<clothc_precompute::SidePre>, k: usize| {
            s.as_ref().map_or(NO_LIGHT, |s| s.asg[k])
        };
        let lobes = (0..n * n)
            .map(|k| [lobe(&pre.front, k), lobe(&pre.back, k)])
            .collect();
        let exact_data = if exact {
            if !pre.settings.exact {
                return Err(
                    "it holds no exact horizons, which `visibility: Exact` reads: \
                            precompute with `clothc precompute --exact`"
                        .into(),
                );
            }
            let az = pre.settings.azimuths;
            // A side left out sees nothing (as its zero lobe): horizons of 1.
            let side = |s: &Option<clothc_precompute::SidePre>| {
                s.as_ref()
                    .and_then(|s| s.horizons.as_ref())
                    .map_or_else(|| vec![1.0; n * n * az], |h| h.sin_elev.clone())
            };
            Some(([side(&pre.front), side(&pre.back)], az))
        } else {
            None
        };
        let table = |s: &Option<clothc_precompute::SidePre>| {
            s.as_ref()
                .map_or_else(FTable::one, |s| match (&s.ag_exact, exact) {
                    (Some(t), true) => FTable::new(t),
                    _ => FTable::new(&s.ag),
                })
        };
        cm.shadowing = Some(Shadowing {
            lobes,
            f: [table(&pre.front), table(&pre.back)],
            has,
            missing_hits: AtomicU64::new(0),
            exact: exact_data,
        });
        Ok(cm)
    }

    /// The level-0 texel index under tile coordinates `st` (see [`Level::texel_index`]).
    pub fn texel_index(&self, st: Vec2) -> usize {
        self.levels[0].texel_index(st)
    }

    /// Whether shadowing data were supplied.
    pub fn has_shadowing(&self) -> bool {
        self.shadowing.is_some()
    }

    /// `[front, back]`: the sides the shadowing data cover (none without them).
    pub fn shadowed_sides(&self) -> [bool; 2] {
        self.shadowing.as_ref().map_or([false; 2], |s| s.has)
    }

    /// Hits so far on a side the precompute left out.
    pub fn missing_side_hits(&self) -> u64 {
        self.shadowing.as_ref().map_or(0, |s| s.missing_side_hits())
    }

    /// Bytes the material holds at render time: `(level-0 texels and lobes, coarse levels)`.
    pub fn bytes(&self) -> (usize, usize) {
        let texels = (self.front.len() + self.back.len()) * std::mem::size_of::<Texel>();
        let lobes = self
            .shadowing
            .as_ref()
            .map_or(0, |s| s.lobes.len() * std::mem::size_of::<[Asg; 2]>());
        let coarse = self.levels.iter().map(|l| l.fiber_groups().1).sum();
        (texels + lobes, coarse)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two yarns (two appearances) with a per-texel frame and coverage, and gaps: every texel
    /// reads back its maps' sanitised parameters bit for bit, the palette holds each distinct
    /// appearance once, and every coarse level has a lobe for each yarn texel's group.
    #[test]
    fn texels_read_back_their_maps_exactly() {
        let n = 8u32;
        let len = (n * n) as usize;
        let side = |flip: f32| {
            let mut s = SideMaps::new(len);
            for k in 0..len {
                let a = k as f32 * 0.37;
                s.tangent[k] = [a.cos(), a.sin(), 0.1 * flip];
                s.normal[k] = [0.05 * a.sin(), 0.0, flip];
                s.coverage[k] = 0.5 + (k % 5) as f32 * 0.1;
                s.id[k] = if k % 7 == 3 { 0 } else { 1 + (k / 32) as u32 };
                let yarn = k / 32;
                s.k_rs[k] = [0.1 + 0.2 * yarn as f32, 0.2, 0.3];
                s.k_rd[k] = [0.4, 0.5 - 0.1 * yarn as f32, 0.6];
                s.k_ts[k] = [0.05; 3];
                s.k_td[k] = [0.2, 0.1, 0.3 * yarn as f32];
                s.params[k] = [0.2 + 0.1 * yarn as f32, 2.0, 0.7];
            }
            s
        };
        let maps = Maps {
            resolution: n,
            tile_mm: [2.0, 2.0],
            front: side(1.0),
            back: side(-1.0),
        };
        let cm = ClothMaps::new("t", &maps);
        assert_eq!(cm.levels.len(), 4);
        for (side, (texels, s)) in [(&cm.front, &maps.front), (&cm.back, &maps.back)]
            .into_iter()
            .enumerate()
        {
            for (k, t) in texels.iter().enumerate() {
                let (want, gap) = map_params(s, k);
                let want = want.sanitized();
                match t.params(&cm.looks) {
                    None => assert!(gap, "texel {k}: a gap where there is yarn"),
                    Some(got) => {
                        assert!(!gap, "texel {k}: yarn in a gap");
                        assert_eq!(format!("{got:?}"), format!("{want:?}"), "texel {k}");
                        let (i, j) = (k as u32 % n, k as u32 / n);
                        for (l, lv) in cm.levels.iter().enumerate().skip(1) {
                            let b = ((j >> l) * lv.resolution + (i >> l)) as usize;
                            let key = super::super::prefilter::group_key(t.look, t.tangent);
                            assert!(lv.fibers[side].find(b, key).is_some(), "level {l} {k}");
                        }
                    }
                }
            }
        }
        let mut bits: Vec<_> = cm.looks.iter().map(Look::bits).collect();
        let count = bits.len();
        bits.sort_unstable();
        bits.dedup();
        assert_eq!(bits.len(), count, "each appearance once");
        assert!(std::mem::size_of::<Texel>() == 32 && std::mem::align_of::<Texel>() == 32);
    }
}
