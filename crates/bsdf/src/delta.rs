//! Delta transmission: light that crosses the texel without scattering.
//!
//! A fraction `1 − c` of the texel is gap (`c` = yarn coverage), and the yarn slab lets the
//! fraction `exp(−T Λ(wo))` through unscattered, so along `wi = −wo` the texel transmits
//!
//! ```text
//! tau(wo) = (1 − c) + c exp(−T Λ(wo))
//! ```
//!
//! uncoloured (no interaction means no albedo). As a BSDF this is
//! `tau δ(wi + wo) / |wi·ns|`; it has no value at any direction, so `eval` and `pdf`
//! leave it out and `sample` returns it as a discrete choice (see [`crate::mixture`]).
//! `Λ` is even, so `exp(−T Λ(wo)) = exp(−T Λ(wi))`: the delta lobe is reciprocal.
//!
//! The direction dependence of gaps at the meso scale (a gap closes at grazing angles) is
//! the meso model's business; here `c` is a per-texel constant.

/// `tau = (1 − c) + c exp(−T Λo)`, in `[0, 1]`.
#[inline]
pub fn transmittance(coverage: f32, thickness: f32, lambda_o: f32) -> f32 {
    (1.0 - coverage) + coverage * crate::fastmath::exp(-thickness * lambda_o)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits() {
        assert_eq!(transmittance(0.0, 5.0, 2.0), 1.0);
        assert_eq!(transmittance(1.0, 0.0, 2.0), 1.0);
        assert_eq!(transmittance(1.0, 1e3, 1e12), 0.0);
        let t = transmittance(0.75, 0.5, 2.0) as f64;
        assert!((t - (0.25 + 0.75 * (-1.0f64).exp())).abs() < 1e-7);
    }
}
