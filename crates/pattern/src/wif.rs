//! WIF front end: the Weaving Information File (versions 1.1 and 1.2) that weaving software
//! exports.
//!
//! A WIF file is INI-like text (CRLF or LF line ends, `;` comments, case-insensitive section and
//! key names):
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
}

struct Section<'a> {
    line: usize,
    entries: Vec<(usize, String, &'a str)>,
}

struct Reader<'a> {
    file: &'a str,
    src: &'a str,
    sections: BTreeMap<String, Section<'a>>,
}

impl<'a> Reader<'a> {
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
                self.err(section, line, format!("{written}={v}: expected a number"))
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
                        "`{k}` is not a thread, treadle or colour number (expected an integer ≥ 1)"
                    ),
                )
            })?;
            out.push((*line, idx, *v));
        }
        Ok(out)
    }

    fn list(&self, section: &str, line: usize, v: &str) -> Result<Vec<usize>, Diagnostic> {
        v.split(',')
            .map(str::trim)
            .filter(|t| !t.is_empty())
            .map(|t| {
                t.parse::<usize>().ok().filter(|&n| n >= 1).ok_or_else(|| {
                    self.err(
                        section,
                        line,
                        format!("`{t}` is not a shaft or treadle number (expected integers ≥ 1 separated by commas)"),
                    )
                })
            })
            .collect()
    }
}

/// Parses WIF text. `file` is used in messages.
pub fn parse_wif(src: &str, file: &str) -> Result<WifDraft, Diagnostic> {
    let mut sections: BTreeMap<String, Section> = BTreeMap::new();
    let mut current: Option<String> = None;
    for (n, raw) in src.lines().enumerate() {
        let line_no = n + 1;
        let line = raw.trim_end_matches('\r').trim();
        if line.is_empty() || line.starts_with(';') {
            continue;
        }
        if let Some(rest) = line.strip_prefix('[') {
            let Some(name) = rest.strip_suffix(']') else {
                return Err(Diagnostic::new(
                    file,
                    format!("section header `{line}` is missing its closing `]`"),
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
                format!("`{line}` stands before any [SECTION] header: is this a WIF file?"),
            )
            .at(src, line_no, 1));
        };
        let Some((k, v)) = line.split_once('=') else {
            return Err(
                Diagnostic::new(file, format!("`{line}`: expected `key=value`"))
                    .field(format!("[{sec}]"))
                    .at(src, line_no, 1),
            );
        };
        let v = v.split(';').next().unwrap_or("").trim();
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

    let mut tieup = vec![Vec::new(); treadles];
    for (line, idx, v) in r.indexed("TIEUP")? {
        if idx > treadles {
            return Err(r.err(
                "TIEUP",
                line,
                format!("treadle {idx} is tied up, but the draft has {treadles} treadles"),
            ));
        }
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

    let (plan_name, plan) = if r.section("LIFTPLAN").is_some() {
        ("LIFTPLAN", r.indexed("LIFTPLAN")?)
    } else if r.section("TREADLING").is_some() {
        ("TREADLING", r.indexed("TREADLING")?)
    } else {
        return Err(Diagnostic::new(
            file,
            "the draft has neither [TREADLING] nor [LIFTPLAN]: the picks are not defined",
        ));
    };
    let mut weft = read_threads(&r, "WEFT", &color_table, &plan)?;
    let mut lifts = vec![Vec::new(); weft.count];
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
    Ok(WifDraft {
        shafts,
        treadles,
        rising_shed,
        warp,
        weft,
        threading,
        tieup,
        lifts,
    })
}

impl WifDraft {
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
        Some((line, u)) => match u.to_ascii_lowercase().as_str() {
            "centimeters" | "centimetres" => 10.0,
            "inches" => 25.4,
            "decipoints" => 25.4 / 720.0,
            _ => {
                return Err(r.err(
                    set,
                    line,
                    format!("Units={u}: expected Centimeters, Inches or Decipoints"),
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
            .map_err(|_| r.err(sec, line, format!("`{idx}` is not a colour number")))?;
        colors
            .get(&i)
            .copied()
            .ok_or_else(|| r.err(sec, line, format!("colour {i} is not in the [COLOR TABLE]")))
    };
    let default_color = match r.value(set, "COLOR") {
        Some((line, v)) => Some(lookup(line, set, v)?),
        None => None,
    };
    // A length in the draft's units → mm, which must be positive and at most 100 mm.
    let positive = |sec: &str, key: &str, line: usize, v: &str| -> Result<f32, Diagnostic> {
        let x = v
            .trim()
            .parse::<f32>()
            .ok()
            .filter(|x| x.is_finite() && *x > 0.0)
            .ok_or_else(|| r.err(sec, line, format!("{key}={v}: expected a positive number")))?;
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
        Ok(mm)
    };
    let default_spacing = match r.value(set, "SPACING") {
        Some((line, v)) => Some(positive(set, "Spacing", line, v)?),
        None => None,
    };
    let default_thickness = match r.value(set, "THICKNESS") {
        Some((line, v)) => Some(positive(set, "Thickness", line, v)?),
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
        t.spacing_mm[idx - 1] = Some(positive(&format!("{set} SPACING"), "spacing", line, v)?);
    }
    for (line, idx, v) in per_thread(format!("{set} THICKNESS"))? {
        t.thickness_mm[idx - 1] =
            Some(positive(&format!("{set} THICKNESS"), "thickness", line, v)?);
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
mod tests {
    use super::*;

    const PLAIN: &str = "[WIF]\nVersion=1.1\n[WEAVING]\nShafts=2\nTreadles=2\nRising Shed=yes\n\
        [WARP]\nThreads=2\nUnits=Centimeters\nSpacing=0.05\nThickness=0.04\n\
        [WEFT]\nThreads=2\n[TIEUP]\n1=1\n2=2\n[THREADING]\n1=1\n2=2\n[TREADLING]\n1=1\n2=2\n";

    #[test]
    fn plain_draft_gives_plain_weave() {
        let d = parse_wif(PLAIN, "p.wif").unwrap();
        assert_eq!(d.interlacement(), Interlacement::plain());
        assert_eq!(d.warp.spacing_mm[0], Some(0.5));
        assert!((d.warp.thickness_mm[1].unwrap() - 0.4).abs() < 1e-6);
    }

    #[test]
    fn crlf_and_sinking_shed() {
        let src = PLAIN
            .replace("Rising Shed=yes", "Rising Shed=no")
            .replace('\n', "\r\n");
        let d = parse_wif(&src, "p.wif").unwrap();
        let m = d.interlacement();
        assert!(!m.up(0, 0) && m.up(0, 1));
    }

    #[test]
    fn thread_without_shaft_and_liftplan() {
        let src = "[WIF]\n[WEAVING]\nShafts=2\n[WARP]\nThreads=3\n[WEFT]\nThreads=2\n\
                   [THREADING]\n1=1\n3=2\n[LIFTPLAN]\n1=1,2\n2=2\n";
        let d = parse_wif(src, "l.wif").unwrap();
        let m = d.interlacement();
        assert!(m.up(0, 0) && !m.up(0, 1) && m.up(0, 2));
        assert!(!m.up(1, 0) && !m.up(1, 1) && m.up(1, 2));
    }

    #[test]
    fn errors_name_section_and_line() {
        let src = PLAIN.replace("2=2\n[THREADING]", "2=9\n[THREADING]");
        let e = parse_wif(&src, "bad.wif").unwrap_err().to_string();
        assert!(e.starts_with("bad.wif:16:"), "{e}");
        assert!(e.contains("[TIEUP]"), "{e}");
        assert!(e.contains("shaft 9"), "{e}");
        let e = parse_wif("hello\n", "x.wif").unwrap_err().to_string();
        assert!(e.contains("before any [SECTION]"), "{e}");
        let e = parse_wif(&PLAIN.replace("[TREADLING]\n1=1\n2=2\n", ""), "n.wif")
            .unwrap_err()
            .to_string();
        assert!(e.contains("neither [TREADLING] nor [LIFTPLAN]"), "{e}");
    }
}
