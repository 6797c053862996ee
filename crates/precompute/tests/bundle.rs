//! Precompute bundles on disk: round trip, golden outputs, bad input.
//!
//! Golden outputs live in `tests/golden/precompute/` (repo root): `plain.pre` (plain weave,
//! 32² texels, 16 azimuths, A_G 8 × 16, exact) and `sheer-plain.pre` (sheer plain weave,
//! same size, ASG only), each beside its input `NAME.bundle` (compiled when blessed, so the
//! goldens do not move when the rasteriser does). They are compared with tolerances: `visible`, `F`, `A` and the
//! horizons to 1e-4 absolute; the lobes by their values `V_asg` on a 6 × 16 direction grid to
//! 2e-3 absolute (the lobe axes of nearly isotropic lobes are ill-conditioned, their values
//! are not). Bless (rewrite them after an intended change):
//!
//! ```text
//! CLOTHC_BLESS=1 cargo test -p clothc-precompute --release --test bundle
//! ```

mod common;

use std::path::{Path, PathBuf};

use clothc_precompute::bundle::{
    manifest_for, read_precompute, read_precompute_manifest, write_precompute,
};
use clothc_precompute::{precompute, Precomputed, Settings, Sides};
use common::*;

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/golden/precompute")
}

fn bless() -> bool {
    std::env::var("CLOTHC_BLESS").is_ok_and(|v| v == "1")
}

fn small(exact: bool) -> Settings {
    Settings {
        azimuths: 16,
        ag_theta: 8,
        ag_phi: 16,
        ag_texels: 256,
        exact,
        ..Settings::default()
    }
}

#[test]
fn round_trip_is_lossless() {
    let (m, maps) = compiled("twill-2-2.ron", 32);
    let pre = precompute(&maps, &small(true), &|_| {}).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let dest = dir.path().join("t.pre");
    let manifest = manifest_for(&m, &pre);
    write_precompute(&dest, &manifest, &pre).unwrap();
    let (m2, pre2) = read_precompute(&dest).unwrap();
    assert_eq!(m2, manifest);
    let side = |p: &Precomputed, name: &str| p.side(name).unwrap().clone();
    let (f, f2) = (side(&pre, "front"), side(&pre2, "front"));
    let (b, b2) = (side(&pre, "back"), side(&pre2, "back"));
    assert_eq!(f2.asg, f.asg);
    assert_eq!(b2.visible, b.visible);
    assert_eq!(f2.ag, f.ag);
    assert_eq!(b2.ag_exact, b.ag_exact);
    assert_eq!(f2.horizons, f.horizons);
    assert_eq!(pre2.settings, pre.settings);
    // Same data, same bytes.
    let dest2 = dir.path().join("u.pre");
    write_precompute(&dest2, &manifest, &pre2).unwrap();
    assert_eq!(
        std::fs::read(dest.join("precompute.exr")).unwrap(),
        std::fs::read(dest2.join("precompute.exr")).unwrap()
    );
}

#[test]
fn one_side_is_that_side_of_both_and_round_trips() {
    let (m, maps) = compiled("twill-2-2.ron", 32);
    let both = precompute(&maps, &small(true), &|_| {}).unwrap();
    let dir = tempfile::tempdir().unwrap();
    for (sides, name) in [(Sides::Front, "front"), (Sides::Back, "back")] {
        let s = Settings {
            sides,
            ..small(true)
        };
        let units = std::sync::atomic::AtomicU64::new(0);
        let one = precompute(&maps, &s, &|k| {
            units.fetch_add(k, std::sync::atomic::Ordering::Relaxed);
        })
        .unwrap();
        // Half the work, the same numbers for the side it covers, nothing for the other.
        assert_eq!(units.into_inner(), s.work_units(32));
        assert_eq!(2 * s.work_units(32), small(true).work_units(32));
        assert_eq!(one.side(name), both.side(name), "{name}");
        assert_eq!(one.sides().map(|(n, _)| n).collect::<Vec<_>>(), [name]);
        let manifest = manifest_for(&m, &one);
        assert_ne!(manifest.hash, manifest_for(&m, &both).hash, "{name}");
        assert!(manifest.parts.iter().all(|p| p.name.starts_with(name)));
        assert_eq!(manifest.parts.len(), 4, "{:?}", manifest.parts);
        let dest = dir.path().join(format!("{name}.pre"));
        write_precompute(&dest, &manifest, &one).unwrap();
        let (m2, back) = read_precompute(&dest).unwrap();
        assert_eq!(m2, manifest);
        assert_eq!(back, one);
    }
    // The hash of both sides is the one earlier versions wrote (the default is left out).
    let canon = format!(
        "precompute v{}; tool {}; azimuths 16; ag 8x16; ag_texels 256; exact true",
        clothc_precompute::bundle::ALGORITHM_VERSION,
        env!("CARGO_PKG_VERSION")
    );
    assert_eq!(
        manifest_for(&m, &both).hash,
        clothc_bundle::input_hash(&[m.hash.as_bytes(), canon.as_bytes()])
    );
}

fn compare(name: &str, got: &Precomputed, want: &Precomputed) {
    let n = got.resolution as usize;
    assert_eq!(
        (got.resolution, got.settings),
        (want.resolution, want.settings),
        "{name}: settings"
    );
    let close = |what: &str, a: &[f32], b: &[f32], tol: f32| {
        assert_eq!(a.len(), b.len(), "{name}: {what} sizes");
        if let Some((k, (x, y))) = a
            .iter()
            .zip(b)
            .enumerate()
            .find(|(_, (x, y))| (*x - *y).abs() > tol)
        {
            panic!("{name}: {what}[{k}] = {x}, golden {y} (tolerance {tol}); if intended: CLOTHC_BLESS=1 cargo test -p clothc-precompute --release --test bundle");
        }
    };
    for (side, g, w, sign) in [
        ("front", &got.front, &want.front, 1.0f32),
        ("back", &got.back, &want.back, -1.0),
    ] {
        assert_eq!(g.is_some(), w.is_some(), "{name}: {side} computed");
        let (Some(g), Some(w)) = (g, w) else { continue };
        close(&format!("{side}.visible"), &g.visible, &w.visible, 1e-4);
        close(&format!("{side}.F"), &g.ag.f, &w.ag.f, 1e-4);
        close(&format!("{side}.A"), &g.ag.a, &w.ag.a, 1e-4);
        if let (Some(a), Some(b)) = (&g.ag_exact, &w.ag_exact) {
            close(&format!("{side}.F exact"), &a.f, &b.f, 1e-4);
            close(&format!("{side}.A exact"), &a.a, &b.a, 1e-4);
        }
        if let (Some(a), Some(b)) = (&g.horizons, &w.horizons) {
            close(&format!("{side}.horizon"), &a.sin_elev, &b.sin_elev, 1e-4);
        }
        for t in 0..n * n {
            for i in 0..6 {
                for j in 0..16 {
                    let (th, ph) = (
                        (i as f32 + 0.5) * 15f32.to_radians(),
                        j as f32 * 22.5f32.to_radians(),
                    );
                    let d = [th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos() * sign];
                    let (a, b) = (g.asg[t].eval(d, sign), w.asg[t].eval(d, sign));
                    assert!((a - b).abs() <= 2e-3, "{name}: {side} lobe at texel {t}, θ {th} φ {ph}: {a} vs golden {b}; if intended: CLOTHC_BLESS=1 cargo test -p clothc-precompute --release --test bundle");
                }
            }
        }
    }
}

#[test]
fn golden_outputs() {
    for (pattern, name, exact) in [
        ("plain.ron", "plain", true),
        ("sheer-plain.ron", "sheer-plain", false),
    ] {
        // The input maps are kept beside the output, so that the golden tests this stage only
        // (not the rasteriser); blessing recompiles them.
        let input = golden_dir().join(format!("{name}.bundle"));
        let dest = golden_dir().join(format!("{name}.pre"));
        if bless() {
            let (m, maps) = compiled(pattern, 32);
            clothc_bundle::write_map_bundle(&input, &m, &maps).unwrap();
            let pre = precompute(&maps, &small(exact), &|_| {}).unwrap();
            write_precompute(&dest, &manifest_for(&m, &pre), &pre).unwrap();
            eprintln!("blessed {} from {}", dest.display(), input.display());
            continue;
        }
        let again = "(re-create it with CLOTHC_BLESS=1 cargo test -p clothc-precompute --release --test bundle)";
        let (_, maps) =
            clothc_bundle::read_map_bundle(&input).unwrap_or_else(|e| panic!("{e}\n{again}"));
        let pre = precompute(&maps, &small(exact), &|_| {}).unwrap();
        let (_, want) = read_precompute(&dest).unwrap_or_else(|e| panic!("{e}\n{again}"));
        compare(&format!("{name}.pre"), &pre, &want);
    }
}

fn err_text<T: std::fmt::Debug>(r: Result<T, clothc_bundle::BundleError>) -> String {
    r.expect_err("should fail").to_string()
}

#[test]
fn bad_precompute_bundles_say_what_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope.pre");
    assert!(err_text(read_precompute(&missing))
        .ends_with("nope.pre: not a clothc bundle: no such directory"));

    let (m, maps) = compiled("sheer-plain.ron", 16);
    let pre = precompute(&maps, &small(false), &|_| {}).unwrap();
    let good = dir.path().join("good.pre");
    write_precompute(&good, &manifest_for(&m, &pre), &pre).unwrap();
    let text = std::fs::read_to_string(good.join("manifest.ron")).unwrap();

    // A newer format version.
    let newer = dir.path().join("newer.pre");
    std::fs::create_dir(&newer).unwrap();
    std::fs::write(
        newer.join("manifest.ron"),
        text.replacen("format_version: 1", "format_version: 99", 1),
    )
    .unwrap();
    let e = err_text(read_precompute(&newer));
    assert!(
        e.contains("bundle format version 99 is newer than this clothc reads (up to 1)"),
        "{e}"
    );

    // A compiled bundle where a precompute bundle is expected.
    let compiled_dir = dir.path().join("x.bundle");
    clothc_bundle::write_map_bundle(&compiled_dir, &m, &maps).unwrap();
    let e = err_text(read_precompute(&compiled_dir));
    assert!(
        e.contains("this is a Compile bundle, but a precompute bundle was expected"),
        "{e}"
    );

    // A foreign file in place of precompute.exr.
    let foreign = dir.path().join("foreign.pre");
    std::fs::create_dir(&foreign).unwrap();
    std::fs::write(foreign.join("manifest.ron"), &text).unwrap();
    std::fs::write(foreign.join("precompute.exr"), b"PNG not an exr").unwrap();
    let e = err_text(read_precompute(&foreign));
    assert!(
        e.contains("not an OpenEXR file (wrong magic number)"),
        "{e}"
    );

    // A truncated EXR.
    let bytes = std::fs::read(good.join("precompute.exr")).unwrap();
    std::fs::write(foreign.join("precompute.exr"), &bytes[..bytes.len() / 2]).unwrap();
    let e = err_text(read_precompute(&foreign));
    assert!(e.contains("truncated or corrupt"), "{e}");

    // A corrupt dataWindow: refused from the header, before any pixel is decoded (the
    // reader used to allocate what it said and abort).
    let key = b"dataWindow\0box2i\0";
    let mut bytes = bytes.clone();
    let at = bytes
        .windows(key.len())
        .position(|w| w == key)
        .expect("a dataWindow attribute")
        + key.len()
        + 12;
    bytes[at..at + 4].copy_from_slice(&(1i32 << 28).to_le_bytes());
    std::fs::write(foreign.join("precompute.exr"), &bytes).unwrap();
    let e = err_text(read_precompute(&foreign));
    assert!(
        e.contains("precompute.exr") && e.contains("(its dataWindow), more than the"),
        "{e}"
    );

    // Nonsensical table sizes in a manifest.
    std::fs::write(
        foreign.join("manifest.ron"),
        text.replacen("ag_size: (8, 16)", "ag_size: (0, 16)", 1),
    )
    .unwrap();
    let e = err_text(read_precompute_manifest(&foreign).and_then(|_| read_precompute(&foreign)));
    assert!(e.contains("ag-size θ cells = 0: must be 1 to 1024"), "{e}");
}

#[test]
fn bad_inputs_to_the_stage_say_what_is_wrong() {
    let mut maps = flat(8, [1.0, 1.0], 0.0);
    maps.back.height[19] = f32::NAN;
    let e = precompute(&maps, &Settings::default(), &|_| {})
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "the maps cannot be precomputed: back.height at texel (3, 2) is NaN"
    );
    let maps = flat(8, [1.0, 1.0], 0.0);
    for (s, want) in [
        (
            Settings {
                azimuths: 6,
                ..Settings::default()
            },
            "azimuths = 6: must be a multiple of 4 from 4 to 1024",
        ),
        (
            Settings {
                ag_theta: 0,
                ..Settings::default()
            },
            "ag-size θ cells = 0: must be 1 to 1024",
        ),
        (
            Settings {
                ag_phi: 100000,
                ..Settings::default()
            },
            "ag-size φ cells = 100000: must be 1 to 4096",
        ),
        (
            Settings {
                ag_texels: 0,
                ..Settings::default()
            },
            "ag-texels = 0: must be 1 to 16384",
        ),
    ] {
        assert_eq!(
            precompute(&maps, &s, &|_| {}).unwrap_err().to_string(),
            want
        );
    }
}

#[test]
fn preview_sheet_of_a_golden_bundle() {
    let (m, pre) = read_precompute(&golden_dir().join("plain.pre")).unwrap();
    let img = clothc_precompute::preview::preview_sheet(&pre, &m.input.name, 64);
    assert!(img.width() > 5 * 64 && img.height() > 2 * 64);
    // Set CLOTHC_PREVIEW_PNG=path to look at it.
    if let Ok(p) = std::env::var("CLOTHC_PREVIEW_PNG") {
        clothc_preview::save_png(&img, Path::new(&p)).unwrap();
    }
}

#[test]
fn side_records_must_name_the_sides_held() {
    let dir = tempfile::tempdir().unwrap();
    let (m, maps) = compiled("sheer-plain.ron", 16);
    let s = Settings {
        sides: Sides::Front,
        ..small(false)
    };
    let pre = precompute(&maps, &s, &|_| {}).unwrap();
    let good = dir.path().join("good.pre");
    write_precompute(&good, &manifest_for(&m, &pre), &pre).unwrap();
    let text = std::fs::read_to_string(good.join("manifest.ron")).unwrap();
    let edited = |name: &str, text: String| {
        let d = dir.path().join(name);
        std::fs::create_dir(&d).unwrap();
        std::fs::copy(good.join("precompute.exr"), d.join("precompute.exr")).unwrap();
        std::fs::write(d.join("manifest.ron"), text).unwrap();
        err_text(read_precompute(&d))
    };
    let e = edited(
        "odd.pre",
        text.replacen("side: \"front\"", "side: \"middle\"", 1),
    );
    assert!(
        e.contains("side record \"middle\": expected \"front\" or \"back\""),
        "{e}"
    );
    // Claiming the back too: its parts are not in the file.
    let e = edited(
        "claims.pre",
        text.replacen("side: \"front\"", "side: \"back\"", 1),
    );
    assert!(e.contains("part list"), "{e}");
}
