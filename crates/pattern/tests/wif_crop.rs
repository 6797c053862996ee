//! Drafts larger than one tile: refused with what to do, and cropped with a pattern's
//! `threads`. The draft is made here (8 shafts, 8 treadles, pseudo-random threading and
//! treadling, so it has no shorter repeat), and the expected drawdown is computed from the
//! generated threading × tie-up × treadling, not by the reader. And files too large to read.

use std::path::Path;

const WARPS: usize = 600;
const PICKS: usize = 500;

struct Draft {
    threading: Vec<usize>,
    tieup: Vec<Vec<usize>>,
    treadling: Vec<usize>,
}

fn draft() -> Draft {
    let mut state = 0x2545_f491_u32;
    let mut next = |n: usize| {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        1 + (state as usize) % n
    };
    Draft {
        threading: (0..WARPS).map(|_| next(8)).collect(),
        tieup: (1..=8)
            .map(|t| vec![t, t % 8 + 1, (t + 2) % 8 + 1])
            .collect(),
        treadling: (0..PICKS).map(|_| next(8)).collect(),
    }
}

fn wif_text(d: &Draft) -> String {
    let mut s = String::from(
        "[WIF]\nVersion=1.1\nDate=December 18, 2026\nDevelopers=clothc tests\nSource Program=test\n\n\
         [CONTENTS]\nWEAVING=true\nWARP=true\nWEFT=true\nTHREADING=true\nTIEUP=true\nTREADLING=true\n\n\
         [WEAVING]\nRising Shed=true\nTreadles=8\nShafts=8\n\n",
    );
    s += &format!("[WARP]\nUnits=centimeters\nThreads={WARPS}\nSpacing=0.05\nThickness=0.05\n\n");
    s += &format!("[WEFT]\nUnits=centimeters\nThreads={PICKS}\nSpacing=0.05\nThickness=0.05\n\n");
    s += "[THREADING]\n";
    for (k, t) in d.threading.iter().enumerate() {
        s += &format!("{}={t}\n", k + 1);
    }
    s += "\n[TIEUP]\n";
    for (k, t) in d.tieup.iter().enumerate() {
        let list: Vec<String> = t.iter().map(|x| x.to_string()).collect();
        s += &format!("{}={}\n", k + 1, list.join(","));
    }
    s += "\n[TREADLING]\n";
    for (k, t) in d.treadling.iter().enumerate() {
        s += &format!("{}={t}\n", k + 1);
    }
    s
}

/// Warp thread `j` (from 0) is up on pick `i`.
fn up(d: &Draft, i: usize, j: usize) -> bool {
    d.tieup[d.treadling[i] - 1].contains(&d.threading[j])
}

fn setup() -> (tempfile::TempDir, Draft) {
    let dir = tempfile::tempdir().unwrap();
    let d = draft();
    std::fs::write(dir.path().join("big.wif"), wif_text(&d)).unwrap();
    (dir, d)
}

fn lower(text: &str, base: &Path) -> Result<clothc_pattern::Fabric, String> {
    let loaded = clothc_pattern::load_str(text, "big.ron", base).map_err(|e| e.to_string())?;
    loaded.lower().map_err(|e| e.to_string())
}

#[test]
fn a_draft_over_the_size_check_is_refused_with_a_crop_to_use() {
    let (dir, _) = setup();
    let e = clothc_pattern::load(&dir.path().join("big.wif"))
        .unwrap()
        .lower()
        .unwrap_err()
        .to_string();
    // 600 × 500 = 300 000 crossings > 262 144; the crop keeps all 600 warp threads and
    // 262 144 / 600 = 436 picks.
    assert!(e.contains("600 warp threads × 500 picks"), "{e}");
    assert!(
        e.contains("4096 threads per set and 262144 crossings"),
        "{e}"
    );
    assert!(
        e.contains("threads: (warp: (1, 600), weft: (1, 436))"),
        "{e}"
    );
    // And the suggested crop compiles.
    let text = r#"Woven(weave: Wif("big.wif"), threads: (warp: (1, 600), weft: (1, 436)))"#;
    let f = lower(text, dir.path()).unwrap();
    assert_eq!(f.interlacement_rows.len(), 436);
    assert_eq!(f.interlacement_rows[0].chars().count(), 600);
}

#[test]
fn a_crop_keeps_exactly_the_threads_it_names() {
    let (dir, d) = setup();
    let text = r#"Woven(
        weave: Wif("big.wif"),
        threads: (warp: (101, 400), weft: (51, 350)),
    )"#;
    let loaded = clothc_pattern::load_str(text, "big.ron", dir.path()).unwrap();
    let m = loaded.draft.as_ref().unwrap().1.interlacement();
    assert_eq!((m.warps(), m.picks()), (300, 300));
    for i in 0..300 {
        for j in 0..300 {
            assert_eq!(
                m.up(i, j),
                up(&d, 50 + i, 100 + j),
                "pick {} thread {}",
                51 + i,
                101 + j
            );
        }
    }
    assert!(
        loaded.warnings().iter().any(
            |w| w.contains("cropped to warp threads 101–400 and picks 51–350 of its 600 × 500")
        ),
        "{:?}",
        loaded.warnings()
    );
    // One set alone may be cropped.
    let text = r#"Woven(weave: Wif("big.wif"), threads: (weft: (1, 200)))"#;
    let loaded = clothc_pattern::load_str(text, "big.ron", dir.path()).unwrap();
    let m = loaded.draft.as_ref().unwrap().1.interlacement();
    assert_eq!((m.warps(), m.picks()), (600, 200));
    assert!(lower(text, dir.path()).is_ok());
}

#[test]
fn crops_outside_the_draft_or_without_one_are_refused_where_they_are_written() {
    let (dir, _) = setup();
    for (crop, want) in [
        ("warp: (0, 10)", "threads.warp = (0, 10) is out of range"),
        ("warp: (20, 10)", "threads.warp = (20, 10) is out of range"),
        ("weft: (1, 501)", "threads.weft = (1, 501) is out of range"),
    ] {
        let text = format!("Woven(\n    weave: Wif(\"big.wif\"),\n    threads: ({crop}),\n)");
        let e = lower(&text, dir.path()).unwrap_err();
        assert!(e.contains(want), "{e}");
        assert!(e.contains("1 ≤ first ≤ last ≤"), "{e}");
        assert!(
            e.contains("big.ron:3:"),
            "located at the line of `threads`: {e}"
        );
    }
    let e = lower("Woven(weave: Plain, threads: (warp: (1, 2)))", dir.path()).unwrap_err();
    assert!(e.contains("`threads` crops a WIF draft"), "{e}");
    assert!(e.contains("big.ron:1:"), "{e}");
}

/// A crop is taken before the search for a repeat: a cropped real draft still compiles as its
/// repeat.
#[test]
fn a_cropped_draft_is_still_reduced_to_its_repeat() {
    let real = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/wif/real");
    let text = r#"Woven(weave: Wif("fiberworks_chiu_twill_plain_crlf.wif"), threads: (warp: (1, 96), weft: (1, 96)))"#;
    let loaded = clothc_pattern::load_str(text, "crop.ron", &real).unwrap();
    let d = &loaded.draft.as_ref().unwrap().1;
    let whole = clothc_pattern::load(&real.join("fiberworks_chiu_twill_plain_crlf.wif")).unwrap();
    let w = &whole.draft.as_ref().unwrap().1;
    assert!(d.warp.count <= 96 && d.weft.count <= 96);
    let (a, b) = (d.interlacement(), w.interlacement());
    for i in 0..96 {
        for j in 0..96 {
            assert_eq!(
                a.up(i % a.picks(), j % a.warps()),
                b.up(i % b.picks(), j % b.warps()),
                "pick {} thread {}",
                i + 1,
                j + 1
            );
        }
    }
}

/// A path to something endless (a device) or huge is read only up to the documented limit,
/// then refused with the file named (before, `/dev/zero` as a draft read 2 GB first).
#[cfg(unix)]
#[test]
fn an_endless_file_is_refused_at_the_size_limit() {
    let mb = clothc_pattern::MAX_PATTERN_FILE_BYTES >> 20;
    let e = clothc_pattern::load(Path::new("/dev/zero"))
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(e.contains("/dev/zero"), "{e}");
    assert!(e.contains(&format!("larger than the {mb} MiB")), "{e}");
    let dir = tempfile::tempdir().unwrap();
    let e = clothc_pattern::load_str(r#"Woven(weave: Wif("/dev/zero"))"#, "p.ron", dir.path())
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(e.contains(&format!("larger than the {mb} MiB")), "{e}");
    assert!(
        e.contains("the draft `/dev/zero` is referenced here"),
        "{e}"
    );
}

/// A draft whose weft section lost its `Units=` line reads the weft's spacing as decipoints:
/// the tile is 150 × 0.53 mm. Repeated 16× for near-square texels it would need 46 M
/// centreline points (about 9 GB at compile), and the crossings check, made before the
/// repeat, passes it. It is refused before anything is repeated, and the error says what
/// to look for.
#[test]
fn a_tile_whose_repeats_would_pass_the_point_bound_is_refused_before_repeating() {
    let (dir, d) = setup();
    let text = wif_text(&d).replacen("[WEFT]\nUnits=centimeters\n", "[WEFT]\n", 1);
    assert!(!text.contains("[WEFT]\nUnits"));
    std::fs::write(dir.path().join("nounits.wif"), text).unwrap();
    let ron = r#"Woven(weave: Wif("nounits.wif"), threads: (warp: (1, 300), weft: (1, 300)))"#;
    let e = lower(ron, dir.path()).unwrap_err();
    assert!(e.contains("repeated 16× along its shorter side"), "{e}");
    assert!(
        e.contains(&clothc_pattern::fabric::MAX_TILE_POINTS.to_string()),
        "{e}"
    );
    assert!(e.contains("Units="), "{e}");
}

/// Near the bound, the ply twist gets fewer repeats (a coarser realised twist) rather than
/// an error or a tile over the bound.
#[test]
fn the_ply_twist_repeats_stay_within_the_point_bound() {
    let (dir, _) = setup();
    let ron = r#"Woven(
        weave: Wif("big.wif"),
        threads: (warp: (1, 400), weft: (1, 400)),
        warp: (plies: 3, ply_twist: 17.0),
        weft: (plies: 3, ply_twist: 17.0),
    )"#;
    let f = lower(ron, dir.path()).unwrap();
    let unrepeated = 2 * 400 * 400 * 16;
    assert!(f.points() >= unrepeated, "{}", f.points());
    assert!(
        f.points() <= clothc_pattern::fabric::MAX_TILE_POINTS,
        "{} points",
        f.points()
    );
}
