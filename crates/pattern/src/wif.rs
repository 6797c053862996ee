//! WIF front end: the Weaving Information File (versions 1.1 and 1.2) that weaving software
//! exports.
//!
//! A WIF file is INI-like text (`;` comments, case-insensitive section and key names):
//!
//! ```text
//! [WIF]
//! Version=1.2
//! [WEAVING]
//! Shafts=2
//! Treadles=2
//! Rising Shed=yes
//! [WARP]
//! Threads=2
//! Units=Centimeters
//! Spacing=0.0185
//! Thickness=0.0213
//! Color=1
//! [COLOR PALETTE]
//! Range=0,255
//! [COLOR TABLE]
//! 1=0,102,0
//! [THREADING]
//! 1=1
//! 2=2
//! [TIEUP]
//! 1=2
//! 2=1
//! [TREADLING]
//! 1=1
//! 2=2
//! ```
//!
//! What is read: `[WEAVING]` (shafts, treadles, rising or sinking shed), `[WARP]`/`[WEFT]`
//! (thread count, default colour, spacing, thickness and their units: `Centimeters`, `Inches` or
//! `Decipoints`, the WIF default), `[THREADING]` (warp thread → shafts), `[TIEUP]` (treadle →
//! shafts), `[TREADLING]` (pick → treadles) or `[LIFTPLAN]` (pick → shafts), `[COLOR PALETTE]`'s
//! `Range`, `[COLOR TABLE]`, `[WARP COLORS]`/`[WEFT COLORS]`, `[WARP SPACING]`/`[WEFT SPACING]`
//! and `[WARP THICKNESS]`/`[WEFT THICKNESS]`. Other sections are ignored.
//!
//! Following WIF 1.1: `;` starts a comment anywhere on a line (also after a value, as the
//! WIF-Format reference files write `1=1,2 ;a 2-2 twill`); a blank value (`4=`) is an omitted
//! one, so the default applies; `0` in `[THREADING]`, `[TIEUP]`, `[TREADLING]` and `[LIFTPLAN]` (alone
//! or in a list, `4=0,1,4`) means no shaft or treadle; when a draft has both a tie-up with
//! treadling and a lift plan, the tie-up and treadling are used. A treadling without a tie-up
//! (and without a lift plan) cannot be woven and is an error naming `[TIEUP]`.
//!
//! Accepted beyond the specification, each with a warning (printed by `clothc compile` and kept
//! in the bundle's manifest, where `clothc inspect` shows it), because real programs write it
//! and its meaning is unambiguous:
//! - tie-up rows for treadles past `Treadles=` (Fiberworks ties tabby treadles 5–6 of a
//!   4-treadle draft and never presses them): the treadle count is taken from the tie-up; only
//!   a pick that presses a treadle both lack is an error;
//! - `Units=Millimeters`;
//! - `Spacing=0` / `Thickness=0` (allowed by the specification, but no length): "not given",
//!   the defaults apply;
//! - text that is not UTF-8 is read as ISO-8859-1 (Latin-1, titles and notes written on
//!   Windows).
//!
//! Without a warning: a UTF-8 byte-order mark is skipped, LF, CRLF and CR-only (old Mac) line
//! ends all work, values' surrounding spaces are ignored.
//!
//! **Repeats.** A draft often holds several repeats of its pattern, plus a thread or two that
//! balance the edges (a 641 × 641 Mac WeaveIt draft of a 32 × 32 repeat). Along each thread set
//! the reader finds the smallest period of the threading (picks: the lifts) together with the
//! colours, spacing and thickness ([`WifDraft::repeat`]); where the draft holds that period at
//! least twice, one period is the tile (with a warning saying so). A draft that does not repeat
//! is its own tile, up to the compiler's size check (`MAX_THREADS` threads per set,
//! `MAX_CROSSINGS` crossings, 4096 and 262 144: it bounds the compile's memory and time); beyond
//! it the error names the thread counts and the limit, and suggests a crop that fits. A RON
//! pattern crops a draft with `threads: (warp: (first, last), weft: (first, last))`, numbered
//! from 1 as the draft numbers them ([`WifDraft::crop`], with a warning); the crop comes before
//! the search for a repeat.
//!
//! Messages name the file, section and line, and quote values visibly ([`shown`]: `blank
//! value`, `U+FEFF` for an invisible character, long values cut).
//!
//! Interlacement: warp thread `j` is up on pick `i` when one of its shafts is lifted on that pick
//! (rising shed), or when none of them is lowered (sinking shed). A thread with no shaft is never
//! moved: it lies under every pick in a rising shed and over every pick in a sinking shed.
//! Warp thread 1 is the leftmost column (u = 0) and pick 1 the bottom row (v = 0) of the tile.
//! WIF colours are display (sRGB) values; they are decoded to linear albedos.

use std::collections::BTreeMap;

use crate::error::Diagnostic;
use crate::weave::Interlacement;

/// The most threads per set, shafts or treadles a draft may have.
pub const MAX_WIF_COUNT: usize = 4096;

/// The threads of one set (warp or weft) as the draft gives them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WifThreads {
    /// Number of threads.
    pub count: usize,
    /// Linear RGB colour per thread, when the draft gives one.
    pub colors: Vec<Option<[f32; 3]>>,
    /// Centre-to-centre spacing per thread in mm, when given.
    pub spacing_mm: Vec<Option<f32>>,
    /// Yarn thickness (diameter) per thread in mm, when given.
    pub thickness_mm: Vec<Option<f32>>,
}

/// A parsed draft.
#[derive(Debug, Clone, PartialEq)]
pub struct WifDraft {
    pub shafts: usize,
    pub treadles: usize,
    pub rising_shed: bool,
    pub warp: WifThreads,
    pub weft: WifThreads,
    /// Shafts per warp thread (empty: the thread has no shaft).
    pub threading: Vec<Vec<usize>>,
    /// Shafts tied to each treadle (index 0 = treadle 1).
    pub tieup: Vec<Vec<usize>>,
    /// Shafts lifted on each pick (from the lift plan, or treadling × tie-up).
    pub lifts: Vec<Vec<usize>>,
    /// Treadles pressed on each pick (empty when the picks come from the lift plan).
    pub treadling: Vec<Vec<usize>>,
    /// What the reader accepted beyond the specification, or assumed (see the module docs),
    /// one sentence each, naming the section and line.
    pub warnings: Vec<String>,
}

/// `v` as a message quotes it: in backticks, `blank value` when empty, invisible and control
/// characters as `U+XXXX`, cut after 60 characters.
pub fn shown(v: &str) -> String {
    if v.trim().is_empty() {
        return "blank value".into();
    }
    let mut out = String::from("`");
    for (n, c) in v.chars().enumerate() {
        if n == 60 {
            out.push('…');
            break;
        }
        let invisible = c.is_control()
            || matches!(
                c,
                '\u{feff}' | '\u{200b}'..='\u{200f}' | '\u{2028}' | '\u{2029}' | '\u{00a0}'
            );
        if invisible {
            out.push_str(&format!("U+{:04X}", c as u32));
        } else {
            out.push(c);
        }
    }
    out.push('`');
    out
}

/// WIF text from a file's bytes: UTF-8, or, for text that is not UTF-8, ISO-8859-1 (Latin-1,
/// what Windows weaving programs write in titles and notes), with a warning. (The byte-order
/// mark and line ends are [`parse_wif`]'s.)
pub fn decode(bytes: &[u8]) -> (String, Option<String>) {
    match std::str::from_utf8(bytes) {
        Ok(t) => (t.to_owned(), None),
        Err(e) => (
            bytes.iter().map(|&b| b as char).collect(),
            Some(format!(
                "the file is not UTF-8 (byte {} is not valid UTF-8); read as ISO-8859-1 (Latin-1)",
                e.valid_up_to() + 1
            )),
        ),
    }
}

/// CRLF and lone CR (old Mac files) → LF.
fn normalize_line_ends(s: &str) -> String {
    if !s.contains('\r') {
        return s.to_owned();
    }
    s.replace("\r\n", "\n").replace('\r', "\n")
}

struct Section<'a> {
    line: usize,
    entries: Vec<(usize, String, &'a str)>,
}

struct Reader<'a> {
    file: &'a str,
    src: &'a str,
    sections: BTreeMap<String, Section<'a>>,
    warnings: std::cell::RefCell<Vec<String>>,
}

impl<'a> Reader<'a> {
    fn warn(&self, section: &str, line: usize, msg: String) {
        self.warnings
            .borrow_mut()
            .push(format!("{}:{line}: [{section}]: {msg}", self.file));
    }

    fn err(&self, section: &str, line: usize, msg: String) -> Diagnostic {
        Diagnostic::new(self.file, msg)
            .field(format!("[{section}]"))
            .at(self.src, line, 1)
    }

    fn section(&self, name: &str) -> Option<&Section<'a>> {
        self.sections.get(name)
    }

    fn value(&self, section: &str, key: &str) -> Option<(usize, &'a str)> {
        let s = self.section(section)?;
        s.entries
            .iter()
            .find(|(_, k, _)| k == key)
            .map(|(l, _, v)| (*l, *v))
    }

    fn number<T: std::str::FromStr>(
        &self,
        section: &str,
        key: &str,
    ) -> Result<Option<T>, Diagnostic> {
        match self.value(section, key) {
            None => Ok(None),
            Some((line, v)) => v.trim().parse::<T>().map(Some).map_err(|_| {
                let written = self
                    .src
                    .lines()
                    .nth(line - 1)
                    .unwrap_or("")
                    .split('=')
                    .next()
                    .unwrap_or(key)
                    .trim();
                self.err(
                    section,
                    line,
                    format!("{written}={}: expected a number", shown(v)),
                )
            }),
        }
    }

    /// `index=list` entries of a section, indices 1-based.
    fn indexed(&self, section: &str) -> Result<Vec<(usize, usize, &'a str)>, Diagnostic> {
        let Some(s) = self.section(section) else {
            return Ok(Vec::new());
        };
        let mut out = Vec::new();
        for (line, k, v) in &s.entries {
            let idx: usize = k.parse().ok().filter(|&i| i >= 1).ok_or_else(|| {
                self.err(
                    section,
                    *line,
                    format!(
                        "{} is not a thread, treadle or colour number (expected an integer ≥ 1)",
                        shown(k)
                    ),
                )
            })?;
            out.push((*line, idx, *v));
        }
        Ok(out)
    }

    /// A comma-separated list of shaft or treadle numbers; `0` means none (WIF 1.1), so it
    /// is dropped, as are empty items.
    fn list(&self, section: &str, line: usize, v: &str) -> Result<Vec<usize>, Diagnostic> {
        let mut out = Vec::new();
        for t in v.split(',').map(str::trim).filter(|t| !t.is_empty()) {
            let n = t.parse::<usize>().map_err(|_| {
                self.err(
                    section,
                    line,
                    format!(
                        "{} is not a shaft or treadle number (expected integers ≥ 0 separated by commas; 0 means none)",
                        shown(t)
                    ),
                )
            })?;
            if n > MAX_WIF_COUNT {
                return Err(self.err(
                    section,
                    line,
                    format!("{n} is out of range: at most {MAX_WIF_COUNT} shafts or treadles"),
                ));
            }
            if n >= 1 && !out.contains(&n) {
                out.push(n);
            }
        }
        Ok(out)
    }
}

/// Parses a WIF file's bytes ([`decode`], then [`parse_wif`]) and reduces the draft to its
/// repeat. `file` is used in messages.
pub fn parse_wif_bytes(bytes: &[u8], file: &str) -> Result<(String, WifDraft), Diagnostic> {
    let (text, d) = parse_wif_bytes_whole(bytes, file)?;
    Ok((text, d.reduce_to_repeat(file)))
}

/// [`parse_wif_bytes`] without the reduction to a repeat (for a crop, which comes first).
pub fn parse_wif_bytes_whole(bytes: &[u8], file: &str) -> Result<(String, WifDraft), Diagnostic> {
    let (text, warning) = decode(bytes);
    let mut d = parse_wif_whole(&text, file)?;
    if let Some(w) = warning {
        d.warnings.insert(0, format!("{file}: {w}"));
    }
    Ok((text, d))
}

/// Parses WIF text (LF, CRLF or CR line ends; a leading byte-order mark is skipped) and reduces
/// the draft to its repeat. `file` is used in messages.
pub fn parse_wif(src: &str, file: &str) -> Result<WifDraft, Diagnostic> {
    Ok(parse_wif_whole(src, file)?.reduce_to_repeat(file))
}

/// [`parse_wif`] without the reduction to a repeat.
pub fn parse_wif_whole(src: &str, file: &str) -> Result<WifDraft, Diagnostic> {
    let owned;
    let src = if src.contains('\r') || src.starts_with('\u{feff}') {
        owned = normalize_line_ends(src.strip_prefix('\u{feff}').unwrap_or(src));
        owned.as_str()
    } else {
        src
    };
    let mut sections: BTreeMap<String, Section> = BTreeMap::new();
    let mut current: Option<String> = None;
    for (n, raw) in src.lines().enumerate() {
        let line_no = n + 1;
        // `;` starts a comment anywhere on a line (WIF 1.1 and its reference files).
        let line = raw.split(';').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        if let Some(rest) = line.strip_prefix('[') {
            let Some(name) = rest.strip_suffix(']') else {
                return Err(Diagnostic::new(
                    file,
                    format!(
                        "section header {} is missing its closing `]` (or has text after it)",
                        shown(line)
                    ),
                )
                .at(src, line_no, 1));
            };
            let name = name.trim().to_ascii_uppercase();
            sections.entry(name.clone()).or_insert(Section {
                line: line_no,
                entries: Vec::new(),
            });
            current = Some(name);
            continue;
        }
        let Some(sec) = &current else {
            return Err(Diagnostic::new(
                file,
                format!(
                    "{} stands before any [SECTION] header: is this a WIF file?",
                    shown(line)
                ),
            )
            .at(src, line_no, 1));
        };
        let Some((k, v)) = line.split_once('=') else {
            return Err(
                Diagnostic::new(file, format!("{}: expected `key=value`", shown(line)))
                    .field(format!("[{sec}]"))
                    .at(src, line_no, 1),
            );
        };
        let v = v.trim();
        if v.is_empty() {
            // A blank value is an omitted one (WIF 1.1): the default applies.
            continue;
        }
        sections
            .get_mut(sec)
            .expect("current section exists")
            .entries
            .push((line_no, k.trim().to_ascii_uppercase(), v));
    }
    let r = Reader {
        file,
        src,
        sections,
        warnings: Default::default(),
    };
    if r.section("WIF").is_none() {
        return Err(Diagnostic::new(
            file,
            "no [WIF] section: this is not a Weaving Information File",
        ));
    }
    let weaving = r.section("WEAVING").ok_or_else(|| {
        Diagnostic::new(
            file,
            "the [WEAVING] section is missing (it gives shafts and treadles)",
        )
    })?;
    let shafts: usize = r
        .number("WEAVING", "SHAFTS")?
        .ok_or_else(|| r.err("WEAVING", weaving.line, "`Shafts` is missing".into()))?;
    let treadles: usize = r.number("WEAVING", "TREADLES")?.unwrap_or(0);
    for (key, n) in [("SHAFTS", shafts), ("TREADLES", treadles)] {
        if n > MAX_WIF_COUNT {
            let line = r.value("WEAVING", key).map_or(weaving.line, |v| v.0);
            return Err(r.err(
                "WEAVING",
                line,
                format!(
                    "{} = {n} is out of range: at most {MAX_WIF_COUNT} are supported",
                    key.to_ascii_lowercase()
                ),
            ));
        }
    }
    let rising_shed = match r.value("WEAVING", "RISING SHED") {
        None => true,
        Some((line, v)) => parse_bool(v).ok_or_else(|| {
            r.err(
                "WEAVING",
                line,
                format!("Rising Shed={v}: expected yes or no"),
            )
        })?,
    };

    let palette_range = match r.value("COLOR PALETTE", "RANGE") {
        None => (0.0, 255.0),
        Some((line, v)) => {
            let parts: Vec<f32> = v.split(',').filter_map(|t| t.trim().parse().ok()).collect();
            match parts[..] {
                [lo, hi] if hi > lo && lo.is_finite() && hi.is_finite() => (lo, hi),
                _ => {
                    return Err(r.err(
                        "COLOR PALETTE",
                        line,
                        format!("Range={v}: expected `min,max` with max > min"),
                    ))
                }
            }
        }
    };
    let mut color_table: BTreeMap<usize, [f32; 3]> = BTreeMap::new();
    for (line, idx, v) in r.indexed("COLOR TABLE")? {
        let c: Vec<f32> = v.split(',').filter_map(|t| t.trim().parse().ok()).collect();
        if c.len() != 3 {
            return Err(r.err(
                "COLOR TABLE",
                line,
                format!("{idx}={v}: expected three numbers `r,g,b`"),
            ));
        }
        if c.iter().any(|x| !x.is_finite()) {
            return Err(r.err(
                "COLOR TABLE",
                line,
                format!("{idx}={v}: colour components must be finite numbers"),
            ));
        }
        let (lo, hi) = palette_range;
        let lin = |x: f32| srgb_to_linear(((x - lo) / (hi - lo)).clamp(0.0, 1.0));
        color_table.insert(idx, [lin(c[0]), lin(c[1]), lin(c[2])]);
    }

    let threading_entries = r.indexed("THREADING")?;
    let mut warp = read_threads(&r, "WARP", &color_table, &threading_entries)?;
    let mut threading = vec![Vec::new(); warp.count];
    for (line, idx, v) in &threading_entries {
        let list = r.list("THREADING", *line, v)?;
        if let Some(&s) = list.iter().find(|&&s| s > shafts) {
            return Err(r.err(
                "THREADING",
                *line,
                format!("thread {idx} is on shaft {s}, but the draft has {shafts} shafts"),
            ));
        }
        threading[idx - 1] = list;
    }

    let tieup_entries = r.indexed("TIEUP")?;
    let tied_max = tieup_entries.iter().map(|e| e.1).max().unwrap_or(0);
    if tied_max > MAX_WIF_COUNT {
        let line = tieup_entries
            .iter()
            .find(|e| e.1 == tied_max)
            .map_or(1, |e| e.0);
        return Err(r.err(
            "TIEUP",
            line,
            format!("treadle {tied_max} is out of range: at most {MAX_WIF_COUNT} are supported"),
        ));
    }
    if tied_max > treadles {
        // Fiberworks ties tabby treadles beyond `Treadles=` and never presses them.
        let line = tieup_entries
            .iter()
            .find(|e| e.1 == tied_max)
            .map_or(1, |e| e.0);
        r.warn(
            "TIEUP",
            line,
            format!(
                "treadle {tied_max} is tied up, but [WEAVING] declares Treadles={treadles}; \
                 taking {tied_max} treadles from the tie-up"
            ),
        );
    }
    let treadles = treadles.max(tied_max);
    let mut tieup = vec![Vec::new(); treadles];
    for (line, idx, v) in tieup_entries {
        let list = r.list("TIEUP", line, v)?;
        if let Some(&s) = list.iter().find(|&&s| s > shafts) {
            return Err(r.err(
                "TIEUP",
                line,
                format!("treadle {idx} is tied to shaft {s}, but the draft has {shafts} shafts"),
            ));
        }
        tieup[idx - 1] = list;
    }

    // Tie-up and treadling win over a lift plan (WIF 1.1 readers take them when both exist).
    let (has_treadling, has_tieup, has_liftplan) = (
        r.section("TREADLING").is_some(),
        r.section("TIEUP").is_some(),
        r.section("LIFTPLAN").is_some(),
    );
    let (plan_name, plan) = if has_treadling && has_tieup {
        ("TREADLING", r.indexed("TREADLING")?)
    } else if has_liftplan {
        ("LIFTPLAN", r.indexed("LIFTPLAN")?)
    } else if has_treadling {
        let line = r.section("TREADLING").map_or(1, |s| s.line);
        return Err(Diagnostic::new(
            file,
            "the draft has [TREADLING] but no [TIEUP] (and no [LIFTPLAN]): the treadles are \
             tied to no shafts, so it cannot be woven as written; add the [TIEUP] section",
        )
        .field("[TIEUP]")
        .at(src, line, 1));
    } else {
        return Err(Diagnostic::new(
            file,
            "the draft has neither [TREADLING] nor [LIFTPLAN]: the picks are not defined",
        ));
    };
    let mut weft = read_threads(&r, "WEFT", &color_table, &plan)?;
    let mut lifts = vec![Vec::new(); weft.count];
    let mut treadling = vec![
        Vec::new();
        if plan_name == "TREADLING" {
            weft.count
        } else {
            0
        }
    ];
    for (line, idx, v) in &plan {
        let list = r.list(plan_name, *line, v)?;
        let shafts_up: Vec<usize> = if plan_name == "LIFTPLAN" {
            if let Some(&s) = list.iter().find(|&&s| s > shafts) {
                return Err(r.err(
                    plan_name,
                    *line,
                    format!("pick {idx} lifts shaft {s}, but the draft has {shafts} shafts"),
                ));
            }
            list
        } else {
            let mut up = Vec::new();
            treadling[idx - 1] = list.clone();
            for t in list {
                let tied = tieup.get(t - 1).ok_or_else(|| {
                    r.err(
                        plan_name,
                        *line,
                        format!(
                            "pick {idx} uses treadle {t}, but the draft has {treadles} treadles"
                        ),
                    )
                })?;
                up.extend_from_slice(tied);
            }
            up.sort_unstable();
            up.dedup();
            up
        };
        lifts[idx - 1] = shafts_up;
    }
    if warp.count == 0 || weft.count == 0 {
        return Err(Diagnostic::new(
            file,
            format!(
                "the draft has {} warp threads and {} picks: both must be at least 1",
                warp.count, weft.count
            ),
        ));
    }
    warp.colors.resize(warp.count, None);
    weft.colors.resize(weft.count, None);
    let d = WifDraft {
        shafts,
        treadles,
        rising_shed,
        warp,
        weft,
        threading,
        tieup,
        lifts,
        treadling,
        warnings: r.warnings.into_inner(),
    };
    Ok(d)
}

impl WifDraft {
    /// Reduces the draft to its smallest repeat ([`WifDraft::repeat`]) where it holds one at
    /// least twice, with a warning saying so. `file` is used in the warning.
    pub fn reduce_to_repeat(mut self, file: &str) -> Self {
        let d = &mut self;
        let (pw, pp) = d.repeat();
        if (pw, pp) == (d.warp.count, d.weft.count) {
            return self;
        }
        let mut parts = Vec::new();
        if pw < d.warp.count {
            parts.push(format!(
                "its {} warp threads repeat every {pw}",
                d.warp.count
            ));
        }
        if pp < d.weft.count {
            parts.push(format!("its {} picks repeat every {pp}", d.weft.count));
        }
        d.warnings.push(format!(
            "{file}: {} (threading, treadling, colours and spacing alike): compiled as one \
             repeat of {pw} × {pp} threads",
            parts.join(" and ")
        ));
        d.keep_first(pw, pp);
        self
    }

    /// Keeps warp threads `warp.0..=warp.1` and picks `weft.0..=weft.1`, numbered from 1 as the
    /// draft numbers them (the caller checks the ranges against the counts), with a warning.
    pub fn crop(&mut self, warp: (usize, usize), weft: (usize, usize), file: &str) {
        let (w0, w1) = (warp.0 - 1, warp.1);
        let (p0, p1) = (weft.0 - 1, weft.1);
        self.warnings.push(format!(
            "{file}: cropped to warp threads {}–{} and picks {}–{} of its {} × {} (the pattern's \
             `threads`)",
            warp.0, warp.1, weft.0, weft.1, self.warp.count, self.weft.count
        ));
        fn part<T: Clone>(v: &mut Vec<T>, a: usize, b: usize) {
            let end = b.min(v.len());
            *v = v[a.min(end)..end].to_vec();
        }
        let keep = |t: &mut WifThreads, a: usize, b: usize| {
            t.count = b.saturating_sub(a);
            part(&mut t.colors, a, b);
            part(&mut t.spacing_mm, a, b);
            part(&mut t.thickness_mm, a, b);
        };
        keep(&mut self.warp, w0, w1);
        keep(&mut self.weft, p0, p1);
        part(&mut self.threading, w0, w1);
        part(&mut self.lifts, p0, p1);
        // (Empty when the picks come from a lift plan; `part` keeps it so.)
        part(&mut self.treadling, p0, p1);
    }
}

/// The smallest `p` with `same(i, i mod p)` for every `i < n` (the sequence repeats every `p`
/// items; `n` need not be a multiple of it), by the prefix function (linear time).
fn smallest_period(n: usize, same: impl Fn(usize, usize) -> bool) -> usize {
    if n == 0 {
        return 0;
    }
    let mut pi = vec![0usize; n];
    for i in 1..n {
        let mut k = pi[i - 1];
        while k > 0 && !same(i, k) {
            k = pi[k - 1];
        }
        if same(i, k) {
            k += 1;
        }
        pi[i] = k;
    }
    n - pi[n - 1]
}

impl WifDraft {
    /// The smallest repeat `(warp threads, picks)` of the draft: the shortest periods of the
    /// warp's threading, colours, spacing and thickness together, and of the picks' lifts and
    /// the weft's colours, spacing and thickness together (by the prefix function, in linear
    /// time). A period counts only where the draft holds it at least twice; otherwise the
    /// draft is its own repeat along that set.
    pub fn repeat(&self) -> (usize, usize) {
        let t = |s: &WifThreads, a: usize, b: usize| {
            s.colors.get(a) == s.colors.get(b)
                && s.spacing_mm.get(a) == s.spacing_mm.get(b)
                && s.thickness_mm.get(a) == s.thickness_mm.get(b)
        };
        let warps = smallest_period(self.warp.count, |a, b| {
            self.threading[a] == self.threading[b] && t(&self.warp, a, b)
        });
        let picks = smallest_period(self.weft.count, |a, b| {
            self.lifts[a] == self.lifts[b] && t(&self.weft, a, b)
        });
        let at_least_twice = |p: usize, n: usize| if 2 * p <= n { p } else { n };
        (
            at_least_twice(warps, self.warp.count),
            at_least_twice(picks, self.weft.count),
        )
    }

    /// Keeps the first `warps` warp threads and `picks` picks (one repeat).
    fn keep_first(&mut self, warps: usize, picks: usize) {
        let cut = |t: &mut WifThreads, n: usize| {
            t.count = n;
            t.colors.truncate(n);
            t.spacing_mm.truncate(n);
            t.thickness_mm.truncate(n);
        };
        cut(&mut self.warp, warps);
        cut(&mut self.weft, picks);
        self.threading.truncate(warps);
        self.lifts.truncate(picks);
        self.treadling.truncate(picks);
    }

    /// The interlacement the threading, tie-up and treadling (or lift plan) define.
    pub fn interlacement(&self) -> Interlacement {
        Interlacement::from_fn(self.weft.count, self.warp.count, |i, j| {
            let on = &self.threading[j];
            let lifted = on.iter().any(|s| self.lifts[i].contains(s));
            if self.rising_shed {
                lifted
            } else {
                // Sinking shed: the listed shafts go down; the others stay up.
                on.is_empty() || !lifted
            }
        })
    }
}

fn read_threads(
    r: &Reader,
    set: &str,
    colors: &BTreeMap<usize, [f32; 3]>,
    entries: &[(usize, usize, &str)],
) -> Result<WifThreads, Diagnostic> {
    let declared: Option<usize> = r.number(set, "THREADS")?;
    let max_listed = entries.iter().map(|e| e.1).max().unwrap_or(0);
    let count = declared.unwrap_or(max_listed);
    if count > MAX_WIF_COUNT || max_listed > MAX_WIF_COUNT {
        let line = r.value(set, "THREADS").map_or(1, |v| v.0);
        return Err(r.err(
            set,
            line,
            format!(
                "{} threads are out of range: a draft may have at most {MAX_WIF_COUNT} per set",
                count.max(max_listed)
            ),
        ));
    }
    if max_listed > count {
        let line = entries
            .iter()
            .find(|e| e.1 == max_listed)
            .map_or(1, |e| e.0);
        let sec = if set == "WARP" {
            "THREADING"
        } else {
            "TREADLING or LIFTPLAN"
        };
        return Err(Diagnostic::new(
            r.file,
            format!("thread {max_listed} is listed, but [{set}] declares Threads={count}"),
        )
        .field(format!("[{sec}]"))
        .at(r.src, line, 1));
    }
    let scale = match r.value(set, "UNITS") {
        None => 25.4 / 720.0,
        Some((line, u)) => match u.trim().to_ascii_lowercase().as_str() {
            "centimeters" | "centimetres" => 10.0,
            "inches" => 25.4,
            "decipoints" => 25.4 / 720.0,
            "millimeters" | "millimetres" => {
                r.warn(
                    set,
                    line,
                    format!(
                        "Units={} is not a WIF 1.1 unit (Decipoints, Inches, Centimeters); read as millimetres",
                        u.trim()
                    ),
                );
                1.0
            }
            _ => {
                return Err(r.err(
                    set,
                    line,
                    format!(
                        "Units={}: expected Centimeters, Inches or Decipoints",
                        shown(u)
                    ),
                ))
            }
        },
    };
    let lookup = |line: usize, sec: &str, idx: &str| -> Result<[f32; 3], Diagnostic> {
        let i: usize = idx
            .trim()
            .split(',')
            .next()
            .unwrap_or("")
            .trim()
            .parse()
            .map_err(|_| r.err(sec, line, format!("{} is not a colour number", shown(idx))))?;
        colors
            .get(&i)
            .copied()
            .ok_or_else(|| r.err(sec, line, format!("colour {i} is not in the [COLOR TABLE]")))
    };
    let default_color = match r.value(set, "COLOR") {
        Some((line, v)) => Some(lookup(line, set, v)?),
        None => None,
    };
    // A length in the draft's units → mm, which must be positive and at most 100 mm; 0 (which
    // the specification allows) means "not given" (`None`, with a warning).
    let positive =
        |sec: &str, key: &str, line: usize, v: &str| -> Result<Option<f32>, Diagnostic> {
            let x = v
                .trim()
                .parse::<f32>()
                .ok()
                .filter(|x| x.is_finite() && *x >= 0.0)
                .ok_or_else(|| {
                    r.err(
                        sec,
                        line,
                        format!("{key}={}: expected a positive number", shown(v)),
                    )
                })?;
            if x == 0.0 {
                r.warn(
                    sec,
                    line,
                    format!(
                        "{key}=0: no {} given; the default applies",
                        key.to_ascii_lowercase()
                    ),
                );
                return Ok(None);
            }
            let mm = x * scale;
            if !(mm.is_finite() && mm <= 100.0) {
                return Err(r.err(
                    sec,
                    line,
                    format!(
                        "{key}={v} is {mm} mm: out of range, a thread's {} must be at most 100 mm",
                        key.to_ascii_lowercase()
                    ),
                ));
            }
            Ok(Some(mm))
        };
    let default_spacing = match r.value(set, "SPACING") {
        Some((line, v)) => positive(set, "Spacing", line, v)?,
        None => None,
    };
    let default_thickness = match r.value(set, "THICKNESS") {
        Some((line, v)) => positive(set, "Thickness", line, v)?,
        None => None,
    };
    let mut t = WifThreads {
        count,
        colors: vec![default_color; count],
        spacing_mm: vec![default_spacing; count],
        thickness_mm: vec![default_thickness; count],
    };
    let per_thread = |sec: String| -> Result<Vec<(usize, usize, &str)>, Diagnostic> {
        let e = r.indexed(&sec)?;
        if let Some(bad) = e.iter().find(|e| e.1 > count) {
            return Err(r.err(
                &sec,
                bad.0,
                format!(
                    "thread {} is listed, but [{set}] has {count} threads",
                    bad.1
                ),
            ));
        }
        Ok(e)
    };
    for (line, idx, v) in per_thread(format!("{set} COLORS"))? {
        t.colors[idx - 1] = Some(lookup(line, &format!("{set} COLORS"), v)?);
    }
    for (line, idx, v) in per_thread(format!("{set} SPACING"))? {
        if let Some(mm) = positive(&format!("{set} SPACING"), "Spacing", line, v)? {
            t.spacing_mm[idx - 1] = Some(mm);
        }
    }
    for (line, idx, v) in per_thread(format!("{set} THICKNESS"))? {
        if let Some(mm) = positive(&format!("{set} THICKNESS"), "Thickness", line, v)? {
            t.thickness_mm[idx - 1] = Some(mm);
        }
    }
    Ok(t)
}

fn parse_bool(v: &str) -> Option<bool> {
    match v.trim().to_ascii_lowercase().as_str() {
        "yes" | "true" | "on" | "1" => Some(true),
        "no" | "false" | "off" | "0" => Some(false),
        _ => None,
    }
}

/// sRGB transfer function, display value → linear.
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

#[cfg(test)]
#[path = "wif_tests.rs"]
mod tests;
