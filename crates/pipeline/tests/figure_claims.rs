//! The paper's claims, measured on the figure pipelines of `pipelines/` at reduced settings
//! (`clothc_pipeline::claims`, docs/figures.md): 8 spp (the lamp of claim 3 at 32), two
//! seeds, claims 1 and 2 at 256², claims 3–5 at the figures' own 512², the knit maps at 512².
//! One test per claim; the renders are shared (made once, by whichever test comes first).
//! Three more tests break the model on purpose and check that the claims it carries are
//! then lost.

use clothc_pipeline::claims::{check, Claim, ClaimsOptions, Sabotage, FAILS};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

fn options(work: &Path) -> ClaimsOptions {
    let mut o = ClaimsOptions::new(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../pipelines"));
    o.spp = 8;
    o.size = Some(256);
    o.knit_maps = Some(512);
    o.work = Some(work.join("renders"));
    o.cache = Some(work.join("cache"));
    o
}

/// The work directory shared by this file's tests (one cache, so each fabric compiles
/// once), kept between runs under Cargo's target directory.
fn work() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("figure-claims")
}

/// The checks run one at a time (each renders on every core, and they share the cache).
fn run(o: &ClaimsOptions) -> Vec<Claim> {
    static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());
    let _g = ONE_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let c = check(o).unwrap_or_else(|e| panic!("the claims check failed: {e}"));
    for c in &c {
        println!("{c}");
    }
    c
}

fn claims() -> &'static [Claim] {
    static CLAIMS: OnceLock<Vec<Claim>> = OnceLock::new();
    CLAIMS.get_or_init(|| run(&options(&work())))
}

fn assert_holds(n: u8) {
    let c = claims()
        .iter()
        .find(|c| c.number == n)
        .unwrap_or_else(|| panic!("claim {n} was not measured"));
    assert!(c.holds, "the figures no longer show it:\n{c}");
}

#[test]
fn claim_1_cross_highlight_through_the_shade() {
    assert_holds(1);
}

#[test]
fn claim_2_colour_bleeds_onto_the_base() {
    assert_holds(2);
}

/// Above Irawan and Jin on the lamp (rendered at `WEAVE_MIN_SPP` for it), nearest the
/// explicit reference on the raking swatch, and the grazing parts nearest theirs.
#[test]
fn claim_3_weave_more_visible_than_irawan_and_jin() {
    assert_holds(3);
}

#[test]
fn claim_4_sadeghi_shows_the_least_detail() {
    assert_holds(4);
}

#[test]
fn claim_5_three_ply_highlights_broken_up() {
    assert_holds(5);
}

/// The claims `claims` measured with the model broken by `s`; each must be lost.
fn assert_lost(s: Sabotage, claims: &[u8]) -> Vec<Claim> {
    let mut o = options(&work());
    o.sabotage = Some(s);
    o.claims = claims.to_vec();
    let c = run(&o);
    assert_eq!(c.len(), claims.len());
    for c in &c {
        assert!(!c.holds, "still holds with {s:?}:\n{c}");
    }
    c
}

/// Whether the line of `c`'s figures that starts with `part` is marked as failing.
fn part_fails(c: &Claim, part: &str) -> bool {
    let line = c
        .figures
        .lines()
        .find(|l| l.starts_with(part))
        .unwrap_or_else(|| panic!("claim {} has no {part:?} line:\n{c}", c.number));
    line.ends_with(FAILS)
}

/// Without transmission (`k_ts = k_td = 0`) the cross and the colour bleeding go.
#[test]
fn claims_1_and_2_fail_without_transmission() {
    assert_lost(Sabotage::NoTransmission, &[1, 2]);
}

/// Without shadowing (`V ≡ 1`, `A_G ≡ 1`) our weave contrast on the raking swatch overshoots
/// the explicit reference's, and the grazing parts lose their brightening against it: both
/// parts of claim 3 fail, each on its own.
#[test]
fn claim_3_fails_without_shadowing() {
    let c = assert_lost(Sabotage::NoShadowing, &[3]);
    assert!(part_fails(&c[0], "off the reference:"), "{}", c[0]);
    assert!(part_fails(&c[0], "grazing:"), "{}", c[0]);
}

/// With the 3-ply yarn knitted as one ply, claim 5 fails.
#[test]
fn claim_5_fails_with_one_ply() {
    assert_lost(Sabotage::OnePly, &[5]);
}
