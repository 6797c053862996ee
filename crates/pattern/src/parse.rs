//! RON front end: text → [`PatternSpec`], with errors that carry file, line, column and field.

use ron::extensions::Extensions;

use crate::error::{Diagnostic, PatternError};
use crate::spec::PatternSpec;

/// Parses a pattern file's text. `file` is only used in messages.
pub fn parse_pattern(src: &str, file: &str) -> Result<PatternSpec, PatternError> {
    let opts = ron::Options::default()
        .with_default_extension(Extensions::UNWRAP_VARIANT_NEWTYPES | Extensions::IMPLICIT_SOME);
    let mut de = ron::Deserializer::from_str_with_options(src, &opts).map_err(|e| {
        Diagnostic::new(file, lower_first(&e.code.to_string())).at(
            src,
            e.span.start.line,
            e.span.start.col,
        )
    })?;
    let spec: PatternSpec = match serde_path_to_error::deserialize(&mut de) {
        Ok(s) => s,
        Err(e) => {
            let path = e.path().to_string();
            let path = path
                .strip_prefix("Woven")
                .or_else(|| path.strip_prefix("Knit"))
                .unwrap_or(&path)
                .trim_start_matches('.')
                .to_string();
            let inner = e.into_inner();
            let spanned = de.span_error(inner);
            let msg = describe(&spanned.code);
            return Err(Diagnostic::new(file, msg)
                .field(path)
                .at(src, spanned.span.start.line, spanned.span.start.col)
                .into());
        }
    };
    if let Err(e) = de.end() {
        let spanned = de.span_error(e);
        return Err(Diagnostic::new(
            file,
            format!(
                "unexpected text after the pattern ({})",
                lower_first(&spanned.code.to_string())
            ),
        )
        .at(src, spanned.span.start.line, spanned.span.start.col)
        .into());
    }
    Ok(spec)
}

fn describe(code: &ron::Error) -> String {
    match code {
        ron::Error::Message(m) => m.clone(),
        ron::Error::NoSuchEnumVariant {
            expected, found, ..
        } => format!(
            "unknown variant `{found}`, expected one of {}",
            list(expected)
        ),
        ron::Error::NoSuchStructField {
            expected, found, ..
        } => format!(
            "unknown field `{found}`, expected one of {}",
            list(expected)
        ),
        other => lower_first(&other.to_string()),
    }
}

fn list(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn lower_first(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_lowercase().collect::<String>() + c.as_str(),
        None => String::new(),
    }
}

/// Best-effort position (1-based line, column) of a field given by its path, e.g.
/// `["warp", "width"]`, for problems found after parsing. Returns `None` if not found.
pub fn locate_field(src: &str, path: &[&str]) -> Option<(usize, usize)> {
    let mut from = 0usize;
    let mut found = None;
    for key in path {
        let (idx, _) = find_key(&src[from..], key)?;
        from += idx;
        found = Some(from);
        from += key.len();
    }
    let at = found?;
    let line = src[..at].matches('\n').count() + 1;
    let line_start = src[..at].rfind('\n').map_or(0, |i| i + 1);
    let col = src[line_start..at].chars().count() + 1;
    Some((line, col))
}

/// Finds `key` followed by optional white space and `:` at an identifier boundary, outside
/// comments.
fn find_key(s: &str, key: &str) -> Option<(usize, usize)> {
    // Bytes, not chars: the text may hold any UTF-8, and ASCII keys never match inside a
    // multi-byte character.
    let bytes = s.as_bytes();
    let k = key.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i..].starts_with(b"//") {
            i += bytes[i..]
                .iter()
                .position(|&b| b == b'\n')
                .unwrap_or(bytes.len() - i);
            continue;
        }
        if bytes[i..].starts_with(k) {
            let before_ok = i == 0 || !is_ident(bytes[i - 1]);
            let rest = &bytes[i + k.len()..];
            let after_ok = rest.first().is_none_or(|&b| !is_ident(b));
            // Map keys are quoted strings: `"name": …`.
            let rest = rest.strip_prefix(b"\"").unwrap_or(rest);
            let colon = rest.iter().find(|b| !b.is_ascii_whitespace()) == Some(&b':');
            if before_ok && after_ok && colon {
                return Some((i, k.len()));
            }
        }
        i += 1;
    }
    None
}

fn is_ident(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_'
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_line_file_parses_with_defaults() {
        let s = parse_pattern("Woven(\n  weave: Twill(over: 2, under: 1),\n)\n", "t.ron").unwrap();
        let PatternSpec::Woven(w) = s else {
            panic!("woven")
        };
        assert_eq!(w.warp.plies, 3);
        assert_eq!(w.output.resolution, 1024);
    }

    #[test]
    fn unknown_field_names_line_column_and_choices() {
        let src = "Woven(\n  warp: (plys: 3),\n)\n";
        let e = parse_pattern(src, "p.ron").unwrap_err().to_string();
        assert!(e.starts_with("p.ron:2:"), "{e}");
        assert!(e.contains("unknown field `plys`"), "{e}");
        assert!(e.contains("`plies`"), "{e}");
        assert!(e.contains("warp"), "{e}");
    }

    #[test]
    fn out_of_range_names_field_value_and_range() {
        let src = "Woven(\n  weft: (\n    plies: 0,\n  ),\n)\n";
        let e = parse_pattern(src, "p.ron").unwrap_err().to_string();
        assert!(e.starts_with("p.ron:3:"), "{e}");
        assert!(e.contains("weft.plies"), "{e}");
        assert!(e.contains("0 is out of range"), "{e}");
        assert!(e.contains("[1, 8]"), "{e}");
    }

    #[test]
    fn wrong_type_says_what_was_expected() {
        let src = "Woven(warp: (plies: \"three\"))";
        let e = parse_pattern(src, "p.ron").unwrap_err().to_string();
        assert!(e.contains("warp.plies"), "{e}");
        assert!(e.to_lowercase().contains("expected"), "{e}");
    }

    #[test]
    fn locate_field_follows_the_path() {
        let src = "Woven(\n  warp: (width: 1.0),\n  weft: (\n    width: 2.0),\n)";
        assert_eq!(locate_field(src, &["weft", "width"]), Some((4, 5)));
        assert_eq!(locate_field(src, &["warp", "width"]), Some((2, 10)));
        assert_eq!(locate_field(src, &["nope"]), None);
        let utf = "Woven(name: \"Über – ü\", // ünïcode\n  warp: (width: 1.0))";
        assert_eq!(locate_field(utf, &["warp", "width"]), Some((2, 10)));
    }
}
