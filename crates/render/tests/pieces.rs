//! A render split into pieces — by sample range, by window, and both — merges into the very
//! bytes of the single-process render (issue 20), and a merge refuses pieces that do not tile
//! the render exactly once.

use clothc_render::piece::{merge, Piece, Window};
use clothc_render::{render, RenderOptions, Scene};
use std::path::Path;

// A point light, a translucent and a diffuse surface and an environment: paths of several bounces,
// so the sums hold many different values.
const SCENE: &str = r#"Scene(
    camera: (from: (0, 1, 4), to: (0, 0.3, 0), fov: 40, fov_axis: X),
    film: (width: 37, height: 23, spp: 28, variance: true),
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

fn scene() -> Scene {
    match Scene::from_str(SCENE, Path::new("pieces.ron")) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    }
}

fn part(s: &Scene, samples: Option<(u32, u32)>, window: Option<Window>, threads: usize) -> Piece {
    let out = render(
        s,
        &RenderOptions {
            threads,
            samples,
            window,
            ..Default::default()
        },
    )
    .unwrap();
    out.piece("k")
}

fn merged_bytes(pieces: Vec<Piece>) -> Vec<u8> {
    let named: Vec<(String, Piece)> = pieces
        .into_iter()
        .enumerate()
        .map(|(i, p)| (format!("piece {i}"), p))
        .collect();
    merge(&named).unwrap().film.exr_bytes(true).unwrap()
}

#[test]
fn any_split_merges_to_the_single_process_bytes() {
    let s = scene();
    let whole = render(
        &s,
        &RenderOptions {
            threads: 2,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(whole.is_whole());
    let want = whole.film.exr_bytes(true).unwrap();
    let w = |x, y, w, h| Some(Window { x, y, w, h });
    let splits: Vec<(&str, Vec<Piece>)> = vec![
        (
            "by samples",
            vec![
                part(&s, Some((0, 8)), None, 1),
                part(&s, Some((8, 16)), None, 2),
                part(&s, Some((16, 28)), None, 2),
            ],
        ),
        (
            "by windows (not on the 16-pixel tile grid)",
            vec![
                part(&s, None, w(0, 0, 20, 9), 2),
                part(&s, None, w(20, 0, 17, 9), 1),
                part(&s, None, w(0, 9, 37, 14), 2),
            ],
        ),
        (
            "both, merged out of order",
            vec![
                part(&s, Some((16, 28)), w(0, 0, 37, 11), 2),
                part(&s, Some((0, 28)), w(0, 11, 37, 12), 1),
                part(&s, Some((0, 16)), w(0, 0, 37, 11), 2),
            ],
        ),
    ];
    for (what, pieces) in splits {
        assert!(
            merged_bytes(pieces) == want,
            "{what}: the merged image differs"
        );
    }
}

#[test]
fn pieces_round_trip_through_their_files() {
    let s = scene();
    let dir = tempfile::tempdir().unwrap();
    let p = part(
        &s,
        Some((8, 24)),
        Some(Window {
            x: 3,
            y: 4,
            w: 30,
            h: 11,
        }),
        2,
    );
    let path = dir.path().join("a.exr");
    p.write(&path).unwrap();
    let back = Piece::read(&path).unwrap();
    assert_eq!(back.header, p.header);
    assert!(back.pixels == p.pixels);
}

#[test]
fn a_merge_refuses_pieces_that_do_not_tile_the_render() {
    let s = scene();
    let a = part(&s, Some((0, 16)), None, 2);
    let b = part(&s, Some((16, 28)), None, 2);
    let named = |v: Vec<(&str, &Piece)>| -> Vec<(String, Piece)> {
        v.into_iter()
            .map(|(n, p)| (n.to_string(), p.clone()))
            .collect()
    };
    let err = |v| merge(&named(v)).unwrap_err();

    let e = err(vec![("a.exr", &a)]);
    assert!(e.contains("gap") && e.contains("samples 16..28"), "{e}");
    let e = err(vec![("a.exr", &a), ("b.exr", &b), ("a2.exr", &a)]);
    assert!(
        e.contains("a.exr and a2.exr overlap") && e.contains("0..16"),
        "{e}"
    );
    let c = part(&s, Some((8, 28)), None, 2);
    let e = err(vec![("a.exr", &a), ("c.exr", &c)]);
    assert!(e.contains("overlap") && e.contains("8..16"), "{e}");
    // A window missing.
    let t = part(
        &s,
        Some((0, 28)),
        Some(Window {
            x: 0,
            y: 0,
            w: 37,
            h: 20,
        }),
        2,
    );
    let e = err(vec![("t.exr", &t)]);
    assert!(e.contains("pixel (0, 20)") && e.contains("0..28"), "{e}");
    // Another scene, other settings, another tool.
    let mut other = b.clone();
    other.header.key = "other".into();
    let e = err(vec![("a.exr", &a), ("other.exr", &other)]);
    assert!(
        e.contains("a.exr and other.exr are not pieces of the same render")
            && e.contains("content keys"),
        "{e}"
    );
    let mut other = b.clone();
    other.header.spp = 24;
    assert!(err(vec![("a.exr", &a), ("o.exr", &other)]).contains("different settings"));
    let mut other = b.clone();
    other.header.tool = "clothc 0.0.1".into();
    assert!(err(vec![("a.exr", &a), ("o.exr", &other)]).contains("written by"));
    assert!(merge(&[]).unwrap_err().contains("no pieces"));
}

#[test]
fn bad_piece_files_are_refused_with_the_reason() {
    let s = scene();
    let dir = tempfile::tempdir().unwrap();
    let p = part(&s, Some((0, 8)), None, 2);
    let path = dir.path().join("p.exr");
    p.write(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    // Truncated.
    let t = dir.path().join("t.exr");
    std::fs::write(&t, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let e = Piece::read(&t).unwrap_err();
    assert!(e.contains("truncated"), "{e}");
    // An image, not a piece.
    let img = dir.path().join("img.exr");
    let out = render(
        &s,
        &RenderOptions {
            threads: 1,
            ..Default::default()
        },
    )
    .unwrap();
    out.film.write_exr(&img, false).unwrap();
    let e = Piece::read(&img).unwrap_err();
    assert!(e.contains("not a clothc render piece"), "{e}");
    // Not an EXR at all.
    let txt = dir.path().join("x.exr");
    std::fs::write(&txt, "hello").unwrap();
    assert!(Piece::read(&txt)
        .unwrap_err()
        .contains("not a clothc render piece"));
    // A missing file names itself.
    let e = Piece::read(&dir.path().join("none.exr")).unwrap_err();
    assert!(e.contains("none.exr"), "{e}");
}

#[test]
fn bad_ranges_and_windows_are_errors_naming_the_option() {
    let s = scene();
    let go = |samples, window| {
        render(
            &s,
            &RenderOptions {
                threads: 1,
                samples,
                window,
                ..Default::default()
            },
        )
        .unwrap_err()
        .to_string()
    };
    let e = go(Some((8, 40)), None);
    assert!(e.contains("samples") && e.contains("0..28"), "{e}");
    let e = go(Some((8, 8)), None);
    assert!(e.contains("samples"), "{e}");
    // Off the blocks of 8: the sums would not merge exactly.
    let e = go(Some((3, 8)), None);
    assert!(e.contains("multiple of 8"), "{e}");
    let e = go(Some((0, 12)), None);
    assert!(e.contains("multiple of 8"), "{e}");
    let e = go(
        None,
        Some(Window {
            x: 30,
            y: 0,
            w: 10,
            h: 5,
        }),
    );
    assert!(
        e.contains("tile") && e.contains("outside the 37×23 image"),
        "{e}"
    );
    let e = go(
        None,
        Some(Window {
            x: 0,
            y: 0,
            w: 0,
            h: 5,
        }),
    );
    assert!(e.contains("empty"), "{e}");
}
