//! `clothc render SCENE --samples A..B --tile X,Y,W,H` and `clothc merge` from the command
//! line: the merged image and preview are byte-identical to `clothc render SCENE`'s, and bad
//! pieces are refused with a message naming them, writing nothing.

mod cli;

use cli::{clothc, fails, ok};
use std::path::Path;

const SCENE: &str = r#"Scene(
    camera: (from: (0, 1, 4), to: (0, 0.3, 0), fov: 40, fov_axis: X),
    film: (width: 40, height: 30, spp: 20, variance: true, exposure: 1),
    materials: {
        "m": Diffuse(albedo: Rgb(0.6, 0.5, 0.4)),
        "t": DiffuseTransmitter(reflectance: Rgb(0.3, 0.4, 0.5), transmittance: Rgb(0.4, 0.3, 0.2)),
    },
    shapes: [
        (shape: Sphere(radius: 0.6), material: "t", transform: [Translate((-0.5, 0.6, 0))]),
        (shape: Rectangle(width: 6, height: 6), material: "m", transform: [RotateX(-90)]),
    ],
    lights: [ Point(position: (1, 3, 2), intensity: (8, 8, 8)), Constant(radiance: (0.3, 0.35, 0.4)) ],
)"#;

const R: &[&str] = &["--no-progress", "--threads", "2"];

fn render(dir: &Path, extra: &[&str]) -> String {
    let mut a = vec!["render", "s.ron"];
    a.extend_from_slice(R);
    a.extend_from_slice(extra);
    ok(clothc(dir, &a))
}

#[test]
fn pieces_by_samples_and_tiles_merge_to_the_single_render_bytes() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    std::fs::write(d.join("s.ron"), SCENE).unwrap();
    render(d, &["-o", "whole.exr"]);
    render(d, &["--samples", "0..8", "-o", "p/a.exr"]);
    render(
        d,
        &["--samples", "8..20", "--tile", "0,0,40,17", "-o", "p/b.exr"],
    );
    render(
        d,
        &[
            "--samples",
            "8..20",
            "--tile",
            "0,17,25,13",
            "-o",
            "p/c.exr",
        ],
    );
    let out = render(d, &["--samples", "8..20", "--tile", "25,17,15,13"]);
    assert!(out.contains("s.piece-8-20-25-17-15-13.exr"), "{out}");
    let m = ok(clothc(
        d,
        &[
            "merge",
            "p/c.exr",
            "out/s.piece-8-20-25-17-15-13.exr",
            "p/a.exr",
            "p/b.exr",
            "-o",
            "merged.exr",
        ],
    ));
    assert!(m.contains("merged 4 pieces into 40x30 at 20 spp"), "{m}");
    for f in ["exr", "png"] {
        let (a, b) = (
            std::fs::read(d.join(format!("whole.{f}"))).unwrap(),
            std::fs::read(d.join(format!("merged.{f}"))).unwrap(),
        );
        assert!(a == b, "the merged {f} differs from the single render's");
    }
    // A whole render written as one piece merges to the same image too.
    render(d, &["--piece", "-o", "p/one.exr"]);
    ok(clothc(d, &["merge", "p/one.exr", "-o", "one.exr"]));
    assert!(
        std::fs::read(d.join("one.exr")).unwrap() == std::fs::read(d.join("whole.exr")).unwrap()
    );
}

#[test]
fn bad_pieces_are_refused_naming_them_and_nothing_is_written() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    std::fs::write(d.join("s.ron"), SCENE).unwrap();
    std::fs::write(
        d.join("s2.ron"),
        SCENE.replace("0.6, 0.5, 0.4", "0.6, 0.5, 0.5"),
    )
    .unwrap();
    render(d, &["--samples", "0..16", "-o", "a.exr"]);
    render(d, &["--samples", "16..20", "-o", "b.exr"]);
    render(d, &["--samples", "8..20", "-o", "c.exr"]);
    ok(clothc(
        d,
        &[
            "render",
            "s2.ron",
            "--no-progress",
            "--samples",
            "16..20",
            "-o",
            "other.exr",
        ],
    ));
    render(
        d,
        &["--samples", "16..24", "--spp", "24", "-o", "spp24.exr"],
    );
    let merge = |args: &[&str]| {
        let mut a = vec!["merge"];
        a.extend_from_slice(args);
        a.extend_from_slice(&["-o", "m.exr"]);
        fails(clothc(d, &a))
    };
    let e = merge(&["a.exr"]);
    assert!(e.contains("gap") && e.contains("samples 16..20"), "{e}");
    let e = merge(&["a.exr", "c.exr"]);
    assert!(
        e.contains("a.exr and c.exr overlap") && e.contains("8..16"),
        "{e}"
    );
    let e = merge(&["a.exr", "other.exr"]);
    assert!(
        e.contains("a.exr and other.exr are not pieces of the same render"),
        "{e}"
    );
    let e = merge(&["a.exr", "spp24.exr"]);
    assert!(e.contains("not pieces of the same render"), "{e}");
    let bytes = std::fs::read(d.join("b.exr")).unwrap();
    std::fs::write(d.join("short.exr"), &bytes[..bytes.len() / 2]).unwrap();
    let e = merge(&["a.exr", "short.exr"]);
    assert!(e.contains("short.exr") && e.contains("truncated"), "{e}");
    let e = merge(&["a.exr", "missing.exr"]);
    assert!(e.contains("missing.exr"), "{e}");
    assert!(!d.join("m.exr").exists() && !d.join("m.png").exists());
    // Bad options name themselves.
    let e = fails(clothc(d, &["render", "s.ron", "--samples", "5..3"]));
    assert!(e.contains("--samples") && e.contains("A < B"), "{e}");
    let e = fails(clothc(
        d,
        &["render", "s.ron", "--no-progress", "--samples", "0..24"],
    ));
    assert!(e.contains("samples") && e.contains("0..20"), "{e}");
    let e = fails(clothc(
        d,
        &["render", "s.ron", "--no-progress", "--samples", "0..12"],
    ));
    assert!(e.contains("multiple of 8"), "{e}");
    let e = fails(clothc(d, &["render", "s.ron", "--tile", "1,2,3"]));
    assert!(e.contains("--tile") && e.contains("X,Y,W,H"), "{e}");
    let e = fails(clothc(
        d,
        &["render", "s.ron", "--no-progress", "--tile", "30,0,20,5"],
    ));
    assert!(e.contains("outside the 40×30 image"), "{e}");
}
