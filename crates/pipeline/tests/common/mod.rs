//! Inputs shared by the pipeline tests.

/// A tiny plain weave compiled at 32², fast enough for end-to-end pipeline tests.
pub const PATTERN: &str = r#"Woven(
    name: "tiny plain",
    weave: Plain,
    warp: (spacing: PerCm(20.0), width: 0.4, thickness: 0.2),
    weft: (spacing: PerCm(20.0), width: 0.4, thickness: 0.2),
    output: (resolution: 32, supersampling: 1),
)"#;
