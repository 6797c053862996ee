//! Bundle round trips and the errors a damaged or foreign bundle gives.

use std::fs;
use std::path::Path;

use clothc_bundle::*;

fn maps(n: u32) -> Maps {
    let len = (n * n) as usize;
    let mut front = SideMaps::new(len);
    let mut back = SideMaps::new(len);
    back.normal.iter_mut().for_each(|v| *v = [0.0, 0.0, -1.0]);
    for k in 0..len {
        front.height[k] = k as f32 * 1e-3;
        front.id[k] = (k % 3) as u32;
        front.coverage[k] = if front.id[k] == 0 { 0.0 } else { 1.0 };
        front.k_rd[k] = [0.1, 0.2, 0.3];
        back.height[k] = -(k as f32) * 1e-3;
        back.ply[k] = (k % 2) as u32;
    }
    Maps {
        resolution: n,
        tile_mm: [1.0, 2.0],
        front,
        back,
    }
}

fn manifest(n: u32) -> Manifest {
    Manifest {
        format_version: FORMAT_VERSION,
        stage: Stage::Compile,
        tool_version: "test".into(),
        hash: input_hash(&[b"x"]),
        name: "t".into(),
        source: SourceFile {
            name: "t.ron".into(),
            text: "Woven()".into(),
        },
        draft: None,
        resolution: n,
        supersampling: 1,
        tile_mm: [1.0, 2.0],
        interlacement: vec!["X.".into(), ".X".into()],
        yarns: vec![
            YarnRecord {
                id: 1,
                kind: "warp".into(),
                thread: 0,
                name: "warp".into(),
                width_mm: 0.5,
                thickness_mm: 0.25,
                plies: 1,
                ply_twist_deg: 0.0,
                effective_ply_twist_deg: 0.0,
                ply_direction: "S".into(),
                fiber_twist_deg: 0.0,
                fiber_direction: "Z".into(),
                appearance: AppearanceRecord {
                    k_rs: [0.3; 3],
                    k_rd: [0.5; 3],
                    k_ts: [0.2; 3],
                    k_td: [0.4; 3],
                    sigma: 0.3,
                    thickness: 2.0,
                    w: 0.5,
                },
            };
            2
        ],
        parts: map_parts(),
        warnings: Vec::new(),
    }
}

fn write(dir: &Path, n: u32) {
    write_map_bundle(dir, &manifest(n), &maps(n)).unwrap();
}

#[test]
fn round_trip_is_exact_and_bytes_are_repeatable() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("a.bundle");
    write(&d, 8);
    let (m, mp) = read_map_bundle(&d).unwrap();
    assert_eq!(m, manifest(8));
    assert_eq!(mp, maps(8));
    let d2 = t.path().join("b.bundle");
    write(&d2, 8);
    assert_eq!(
        fs::read(d.join("maps.exr")).unwrap(),
        fs::read(d2.join("maps.exr")).unwrap()
    );
    // Rewriting in place replaces the old bundle and leaves no temporary directory.
    write(&d, 8);
    let names: Vec<String> = fs::read_dir(t.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
}

fn err(dir: &Path) -> String {
    read_map_bundle(dir).unwrap_err().to_string()
}

#[test]
fn missing_and_foreign_bundles_say_so() {
    let t = tempfile::tempdir().unwrap();
    assert!(err(&t.path().join("nope.bundle")).contains("not a clothc bundle: no such directory"));
    let f = t.path().join("file.bundle");
    fs::write(&f, "x").unwrap();
    assert!(err(&f).contains("it is a file"));
    let d = t.path().join("d.bundle");
    write(&d, 4);
    fs::write(d.join("maps.exr"), b"P6 4 4 255 not an exr").unwrap();
    let e = err(&d);
    assert!(
        e.contains("maps.exr") && e.contains("not an OpenEXR file"),
        "{e}"
    );
}

#[test]
fn truncated_exr_says_so() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("d.bundle");
    write(&d, 16);
    let bytes = fs::read(d.join("maps.exr")).unwrap();
    fs::write(d.join("maps.exr"), &bytes[..bytes.len() / 2]).unwrap();
    let e = err(&d);
    assert!(e.contains("truncated or corrupt"), "{e}");
}

#[test]
fn newer_and_older_format_versions_are_refused_with_advice() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("d.bundle");
    write(&d, 4);
    let text = fs::read_to_string(d.join("manifest.ron")).unwrap();
    fs::write(
        d.join("manifest.ron"),
        text.replace("format_version: 1,", "format_version: 9,"),
    )
    .unwrap();
    let e = err(&d);
    assert!(e.contains("format version 9 is newer"), "{e}");
    fs::write(
        d.join("manifest.ron"),
        text.replace("format_version: 1,", "format_version: 0,"),
    )
    .unwrap();
    assert!(err(&d).contains("older"), "{}", err(&d));
}

#[test]
fn malformed_manifest_names_line_and_column() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("d.bundle");
    write(&d, 4);
    let text = fs::read_to_string(d.join("manifest.ron")).unwrap();
    fs::write(
        d.join("manifest.ron"),
        text.replace("resolution: 4,", "resolution: four,"),
    )
    .unwrap();
    let e = err(&d);
    assert!(e.contains("malformed manifest at line"), "{e}");
}

#[test]
fn size_mismatch_missing_part_and_bad_values_are_reported() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("d.bundle");
    // Maps of 8 texels under a manifest that says 4.
    write_map_bundle(&d, &manifest(4), &maps(8)).unwrap();
    let e = err(&d);
    assert!(
        e.contains("declares 8×8 pixels (its dataWindow), more than the 4×4 expected"),
        "{e}"
    );

    let mut bad = maps(4);
    bad.front.height[5] = f32::NAN;
    write_map_bundle(&d, &manifest(4), &bad).unwrap();
    let e = err(&d);
    assert!(
        e.contains("front.height") && e.contains("non-finite") && e.contains("texel (1, 1)"),
        "{e}"
    );

    let mut bad = maps(4);
    bad.back.normal[2] = [0.0, 0.0, -2.0];
    write_map_bundle(&d, &manifest(4), &bad).unwrap();
    assert!(err(&d).contains("back.normal"), "{}", err(&d));

    let mut bad = maps(4);
    bad.front.id[0] = 7;
    write_map_bundle(&d, &manifest(4), &bad).unwrap();
    assert!(err(&d).contains("id 7"), "{}", err(&d));
}

#[test]
fn failed_write_leaves_nothing_behind() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("d.bundle");
    let r = write_dir_atomically(&d, |tmp| {
        fs::write(tmp.join("half"), "x").unwrap();
        Err(BundleError::Io {
            path: "x".into(),
            message: "interrupted".into(),
        })
    });
    assert!(r.is_err());
    assert_eq!(
        fs::read_dir(t.path()).unwrap().count(),
        0,
        "no partial bundle or temp dir"
    );
    // An existing bundle survives a failed rewrite.
    write(&d, 4);
    let _ = write_dir_atomically(&d, |_| {
        Err(BundleError::Io {
            path: "x".into(),
            message: "boom".into(),
        })
    });
    assert!(read_map_bundle(&d).is_ok());
}

#[test]
fn leftovers_of_interrupted_writes_are_cleaned_up() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("d.bundle");
    // A process that no longer exists left its temporary directory behind.
    let stale = t.path().join(".d.bundle.tmp-4000000000");
    fs::create_dir(&stale).unwrap();
    fs::write(stale.join("maps.exr"), "half").unwrap();
    write(&d, 4);
    assert!(!stale.exists(), "stale temporary directory removed");
    assert!(read_map_bundle(&d).is_ok());
}

#[test]
fn an_ordinary_directory_or_file_is_never_replaced() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("notes");
    fs::create_dir_all(d.join("sub")).unwrap();
    fs::write(d.join("sub/precious.txt"), "keep me").unwrap();
    let e = write_map_bundle(&d, &manifest(4), &maps(4))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("is not a clothc bundle") && e.contains("refusing to replace"),
        "{e}"
    );
    assert_eq!(
        fs::read_to_string(d.join("sub/precious.txt")).unwrap(),
        "keep me"
    );
    let f = t.path().join("file.bundle");
    fs::write(&f, "x").unwrap();
    let e = write_map_bundle(&f, &manifest(4), &maps(4))
        .unwrap_err()
        .to_string();
    assert!(e.contains("is a file"), "{e}");
    assert_eq!(fs::read_to_string(&f).unwrap(), "x");
    let names: Vec<_> = fs::read_dir(t.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 2, "nothing else was created: {names:?}");
}

#[test]
fn mip_levels_count_the_halvings() {
    assert_eq!(Maps::max_level(8), 3);
    assert_eq!(Maps::max_level(1024), 10);
    assert_eq!(Maps::max_level(6), 1, "6 → 3 cannot be halved again");
    assert_eq!(Maps::max_level(96), 5);
    assert_eq!(Maps::max_level(1), 0);
    assert_eq!(Maps::max_level(0), 0);
}

#[test]
fn parts_nobody_reads_may_be_left_out() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("d.bundle");
    // In file order.
    let omit: Vec<String> = ["front.height", "front.ply", "back.ply", "back.k_rs"]
        .map(String::from)
        .to_vec();
    let mut m = manifest(4);
    m.parts = map_parts_without(&omit).unwrap();
    assert_eq!(m.parts.len(), map_parts().len() - 4);
    write_map_bundle(&d, &m, &maps(4)).unwrap();
    let (m2, mp) = read_map_bundle(&d).unwrap();
    assert_eq!(m2, m);
    assert_eq!(m2.omitted_parts(), omit);
    assert!(m2.has_part("front.normal") && !m2.has_part("back.k_rs"));
    // The parts written come back exactly; the others hold the all-gap defaults.
    let (full, blank) = (maps(4), SideMaps::new(16));
    assert_eq!(mp.front.k_rd, full.front.k_rd);
    assert_eq!(mp.back.height, full.back.height);
    assert_eq!(mp.front.height, blank.height);
    assert_eq!(mp.back.ply, blank.ply);
    assert_eq!(mp.back.k_rs, blank.k_rs);
    // Smaller than the full file.
    let f = t.path().join("f.bundle");
    write(&f, 4);
    assert!(
        fs::metadata(d.join("maps.exr")).unwrap().len()
            < fs::metadata(f.join("maps.exr")).unwrap().len()
    );

    // Required parts and unknown names cannot be left out.
    let e = map_parts_without(&["back.coverage".into()]).unwrap_err();
    assert_eq!(e, "back.coverage is required and cannot be left out");
    let e = map_parts_without(&["front.colour".into()]).unwrap_err();
    assert_eq!(e, "\"front.colour\" is not a part of a compiled bundle");

    // A manifest without a required part, or with its parts out of order, is refused.
    let text = fs::read_to_string(f.join("manifest.ron")).unwrap();
    let cut = |text: &str, part: &str| {
        let at = text.find(&format!("name: \"{part}\"")).unwrap();
        let start = text[..at].rfind('(').unwrap();
        let end = at + text[at..].find(')').unwrap() + 1;
        let end = end + text[end..].find(['(', ']']).unwrap();
        format!("{}{}", &text[..start], &text[end..])
    };
    fs::write(f.join("manifest.ron"), cut(&text, "front.id")).unwrap();
    assert!(err(&f).contains("part list"), "{}", err(&f));
    // A listed part missing from the file.
    fs::write(f.join("manifest.ron"), &text).unwrap();
    fs::copy(d.join("maps.exr"), f.join("maps.exr")).unwrap();
    assert!(err(&f).contains("front.height"), "{}", err(&f));
}

/// `bytes` (an OpenEXR file) with every header's `dataWindow` widened to `xmax`.
fn widen_data_windows(bytes: &[u8], xmax: i32) -> Vec<u8> {
    let key = b"dataWindow\0box2i\0";
    let mut out = bytes.to_vec();
    let mut found = 0;
    for i in 0..out.len().saturating_sub(key.len() + 20) {
        if &out[i..i + key.len()] == key {
            // size (4 bytes), then xmin, ymin, xmax, ymax.
            let at = i + key.len() + 4 + 8;
            out[at..at + 4].copy_from_slice(&xmax.to_le_bytes());
            found += 1;
        }
    }
    assert!(found > 0, "no dataWindow attribute");
    out
}

/// A corrupt `dataWindow` (a part claiming 2²⁸ pixels a row) is refused from the header,
/// before the pixels are read: the reader used to try to allocate 64 GB and abort.
#[test]
fn a_corrupt_data_window_is_refused_before_any_pixel_is_read() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("d.bundle");
    write(&d, 16);
    let bytes = fs::read(d.join("maps.exr")).unwrap();
    fs::write(d.join("maps.exr"), widen_data_windows(&bytes, 1 << 28)).unwrap();
    let e = err(&d);
    assert!(
        e.contains("maps.exr") && e.contains("dataWindow") && e.contains("more than the 16×16"),
        "{e}"
    );
    // A resolution out of range in the manifest is named before anything is allocated.
    write(&d, 16);
    let m = fs::read_to_string(d.join("manifest.ron")).unwrap();
    fs::write(
        d.join("manifest.ron"),
        m.replacen("resolution: 16,", "resolution: 4000000000,", 1),
    )
    .unwrap();
    let e = err(&d);
    assert!(
        e.contains("resolution 4000000000 is out of range: it must be in [1, 16384]"),
        "{e}"
    );
}

/// Writing the bundle already in place, byte for byte (a second run on the same cache writing
/// the same entry), keeps the one in place, untouched: a reader of it never finds it
/// missing. Different maps under the same manifest, or a different manifest, replace it.
#[test]
fn the_same_bundle_written_again_keeps_the_one_in_place() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("d.bundle");
    write(&d, 4);
    // The directory's identity: a replacement is a new directory.
    use std::os::unix::fs::MetadataExt;
    let ino = |p: &Path| fs::metadata(p).unwrap().ino();
    let first = ino(&d);
    write(&d, 4);
    assert_eq!(
        ino(&d),
        first,
        "the same bytes must keep the bundle in place"
    );
    let mut other = maps(4);
    other.front.height[3] = 0.25;
    write_map_bundle(&d, &manifest(4), &other).unwrap();
    assert_ne!(ino(&d), first, "different maps must replace it");
    assert_eq!(read_map_bundle(&d).unwrap().1.front.height[3], 0.25);
    write(&d, 8);
    assert!(
        !d.join("marker").exists(),
        "a different bundle must replace it"
    );
    assert_eq!(read_manifest(&d).unwrap().resolution, 8);
    let left: Vec<_> = fs::read_dir(t.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n != "d.bundle")
        .collect();
    assert!(left.is_empty(), "{left:?}");
}
