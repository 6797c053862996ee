//! The per-texel parameters of the model, their valid ranges, and how input from the maps
//! is made valid.
//!
//! | field | meaning | range |
//! | --- | --- | --- |
//! | `tangent` | fiber tangent `t` (any length; normalised) | non-zero |
//! | `normal` | ply normal `np` (any length; normalised) | non-zero |
//! | `sigma` | SGGX fiber roughness | `[1e-4, 1]` |
//! | `thickness` | optical thickness `T` of the slab | `[0, 1e6]` |
//! | `w` | diffuse blend weight | `[0, 1]` |
//! | `k_rs`, `k_rd`, `k_ts`, `k_td` | RGB albedos of the four lobes | `[0, ∞)` per channel |
//! | `coverage` | yarn fraction of the texel; `1 − coverage` is gap | `[0, 1]` |
//!
//! Two front doors:
//! - [`ClothParams::validate`] (used by [`crate::ClothBsdf::try_new`]) is for user input:
//!   it names the first bad parameter, its value and the allowed range.
//! - [`ClothParams::sanitized`] (used by [`crate::ClothBsdf::new`]) is for map data in the
//!   hot path: it never fails. Non-finite numbers become the default, numbers are clamped
//!   into range, a zero-length or non-finite `tangent` becomes `+x`, a zero-length `normal`
//!   becomes `ns = +z`. A tangent parallel to `ns` is valid (a fiber standing up).

use crate::sggx::SIGMA_MIN;
use crate::Spectrum;
use glam::Vec3;

/// Largest accepted optical thickness: `exp(−T Λ)` is already 0 in f32 far below it.
pub const THICKNESS_MAX: f32 = 1e6;

/// The parameters of one texel. `Default` is a mid-rough white fiber along `+x`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClothParams {
    /// Fiber tangent `t`.
    pub tangent: Vec3,
    /// Ply normal `np`.
    pub normal: Vec3,
    /// SGGX roughness.
    pub sigma: f32,
    /// Optical thickness `T`.
    pub thickness: f32,
    /// Diffuse blend weight `w`.
    pub w: f32,
    /// Specular reflection albedo.
    pub k_rs: Spectrum,
    /// Diffuse reflection albedo.
    pub k_rd: Spectrum,
    /// Specular transmission albedo.
    pub k_ts: Spectrum,
    /// Diffuse transmission albedo.
    pub k_td: Spectrum,
    /// Yarn coverage `c`; the gap fraction is `1 − c`.
    pub coverage: f32,
}

impl Default for ClothParams {
    fn default() -> Self {
        ClothParams {
            tangent: Vec3::X,
            normal: Vec3::Z,
            sigma: 0.3,
            thickness: 1.0,
            w: 0.5,
            k_rs: Spectrum::ONE,
            k_rd: Spectrum::ONE,
            k_ts: Spectrum::ONE,
            k_td: Spectrum::ONE,
            coverage: 1.0,
        }
    }
}

/// A parameter outside its range: names the parameter, the value and the range.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamError {
    /// The parameter's name as the CLI spells it (`sigma`, `thickness`, `k-rs`, …).
    pub name: &'static str,
    /// The offending value, formatted.
    pub value: String,
    /// The allowed range, formatted.
    pub range: &'static str,
}

impl std::fmt::Display for ParamError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "parameter `{}` = {} is out of range: must be {}",
            self.name, self.value, self.range
        )
    }
}

impl std::error::Error for ParamError {}

fn check(
    name: &'static str,
    v: f32,
    lo: f32,
    hi: f32,
    range: &'static str,
) -> Result<(), ParamError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(ParamError {
            name,
            value: format!("{v}"),
            range,
        })
    }
}

fn check_dir(name: &'static str, v: Vec3) -> Result<(), ParamError> {
    if v.is_finite() && v.length_squared() > 0.0 {
        Ok(())
    } else {
        Err(ParamError {
            name,
            value: format!("({}, {}, {})", v.x, v.y, v.z),
            range: "a finite non-zero vector",
        })
    }
}

fn check_k(name: &'static str, k: Spectrum) -> Result<(), ParamError> {
    if k.is_finite() && k.min_element() >= 0.0 {
        Ok(())
    } else {
        Err(ParamError {
            name,
            value: format!("({}, {}, {})", k.x, k.y, k.z),
            range: "finite and >= 0 in every channel",
        })
    }
}

fn clamp_or(v: f32, lo: f32, hi: f32, default: f32) -> f32 {
    if v.is_nan() {
        default
    } else {
        v.clamp(lo, hi)
    }
}

fn unit_or(v: Vec3, default: Vec3) -> Vec3 {
    let len2 = v.length_squared();
    if len2.is_finite() && len2 > 1e-30 {
        v * len2.sqrt().recip()
    } else if v.is_finite() {
        // Tiny but non-zero: rescale first so the square does not underflow.
        let m = v.abs().max_element();
        if m > 0.0 {
            (v / m).normalize()
        } else {
            default
        }
    } else {
        default
    }
}

fn k_or_zero(k: Spectrum) -> Spectrum {
    let f = |x: f32| if x.is_finite() { x.max(0.0) } else { 0.0 };
    Spectrum::new(f(k.x), f(k.y), f(k.z))
}

impl ClothParams {
    /// Checks every range; the first violation is returned.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_dir("tangent", self.tangent)?;
        check_dir("normal", self.normal)?;
        check("sigma", self.sigma, SIGMA_MIN, 1.0, "in [1e-4, 1]")?;
        check(
            "thickness",
            self.thickness,
            0.0,
            THICKNESS_MAX,
            "in [0, 1e6]",
        )?;
        check("w", self.w, 0.0, 1.0, "in [0, 1]")?;
        check("coverage", self.coverage, 0.0, 1.0, "in [0, 1]")?;
        check_k("k-rs", self.k_rs)?;
        check_k("k-rd", self.k_rd)?;
        check_k("k-ts", self.k_ts)?;
        check_k("k-td", self.k_td)
    }

    /// A valid copy: unit directions, every number finite and in range (see module docs).
    pub fn sanitized(&self) -> ClothParams {
        let d = ClothParams::default();
        ClothParams {
            tangent: unit_or(self.tangent, Vec3::X),
            normal: unit_or(self.normal, Vec3::Z),
            sigma: clamp_or(self.sigma, SIGMA_MIN, 1.0, d.sigma),
            thickness: clamp_or(self.thickness, 0.0, THICKNESS_MAX, d.thickness),
            w: clamp_or(self.w, 0.0, 1.0, d.w),
            k_rs: k_or_zero(self.k_rs),
            k_rd: k_or_zero(self.k_rd),
            k_ts: k_or_zero(self.k_ts),
            k_td: k_or_zero(self.k_td),
            coverage: clamp_or(self.coverage, 0.0, 1.0, 1.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validate_names_parameter_value_and_range() {
        let p = ClothParams {
            sigma: 2.0,
            ..Default::default()
        };
        let e = p.validate().unwrap_err();
        assert_eq!(
            e.to_string(),
            "parameter `sigma` = 2 is out of range: must be in [1e-4, 1]"
        );
        let p = ClothParams {
            thickness: -1.0,
            ..Default::default()
        };
        assert_eq!(p.validate().unwrap_err().name, "thickness");
        let p = ClothParams {
            tangent: Vec3::ZERO,
            ..Default::default()
        };
        assert_eq!(p.validate().unwrap_err().name, "tangent");
        let p = ClothParams {
            k_td: Vec3::new(0.0, -1.0, 0.0),
            ..Default::default()
        };
        assert_eq!(p.validate().unwrap_err().name, "k-td");
        assert!(ClothParams::default().validate().is_ok());
    }

    #[test]
    fn sanitize_makes_anything_valid() {
        let nan = f32::NAN;
        let bad = ClothParams {
            tangent: Vec3::ZERO,
            normal: Vec3::new(nan, 0.0, 1.0),
            sigma: 0.0,
            thickness: f32::INFINITY,
            w: nan,
            k_rs: Vec3::new(-1.0, nan, f32::INFINITY),
            k_rd: Vec3::ONE,
            k_ts: Vec3::ONE,
            k_td: Vec3::ONE,
            coverage: 7.0,
        };
        let s = bad.sanitized();
        assert!(s.validate().is_ok(), "{s:?}");
        assert_eq!(s.tangent, Vec3::X);
        assert_eq!(s.normal, Vec3::Z);
        assert_eq!(s.sigma, SIGMA_MIN);
        assert_eq!(s.k_rs, Vec3::ZERO);
        // Tiny and unnormalised inputs keep their direction.
        let tiny = ClothParams {
            tangent: Vec3::new(1e-30, 1e-30, 0.0),
            ..Default::default()
        };
        let t = tiny.sanitized().tangent;
        assert!(
            (t - Vec3::new(1.0, 1.0, 0.0).normalize()).length() < 1e-6,
            "{t}"
        );
        let long = ClothParams {
            normal: Vec3::new(0.0, 3.0, 4.0),
            ..Default::default()
        };
        assert!((long.sanitized().normal - Vec3::new(0.0, 0.6, 0.8)).length() < 1e-6);
    }
}
