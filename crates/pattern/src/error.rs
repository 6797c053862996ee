//! Errors of the pattern front ends: every problem names the file, and where it can, the line,
//! column and field, with the offending source line underneath.

use std::fmt;

/// One problem found in an input file.
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostic {
    /// The file the problem is in.
    pub file: String,
    /// 1-based line and column, when known.
    pub line: Option<usize>,
    pub col: Option<usize>,
    /// The field (`warp.plies`) or section (`[TIEUP]`) concerned, when known.
    pub field: Option<String>,
    /// What is wrong and what was expected.
    pub message: String,
    /// The source line, for display under the message.
    pub source_line: Option<String>,
}

impl Diagnostic {
    pub fn new(file: impl Into<String>, message: impl Into<String>) -> Self {
        Diagnostic {
            file: file.into(),
            line: None,
            col: None,
            field: None,
            message: message.into(),
            source_line: None,
        }
    }

    /// Attaches a 1-based position and the source line it falls on.
    pub fn at(mut self, src: &str, line: usize, col: usize) -> Self {
        self.line = Some(line);
        self.col = Some(col);
        self.source_line = src.lines().nth(line.saturating_sub(1)).map(str::to_owned);
        self
    }

    pub fn field(mut self, field: impl Into<String>) -> Self {
        let f = field.into();
        if !f.is_empty() && f != "." {
            self.field = Some(f);
        }
        self
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
            if let Some(c) = self.col {
                write!(f, ":{c}")?;
            }
        }
        write!(f, ": ")?;
        if let Some(field) = &self.field {
            write!(f, "{field}: ")?;
        }
        write!(f, "{}", self.message)?;
        if let (Some(src), Some(col)) = (&self.source_line, self.col) {
            let col = col.max(1);
            let lead: String = src
                .chars()
                .take(col - 1)
                .map(|c| if c == '\t' { '\t' } else { ' ' })
                .collect();
            write!(f, "\n    | {src}\n    | {lead}^")?;
        }
        Ok(())
    }
}

/// Everything that can go wrong reading a pattern: one or more diagnostics.
#[derive(Debug, Clone, PartialEq)]
pub struct PatternError {
    pub diagnostics: Vec<Diagnostic>,
}

impl PatternError {
    pub fn one(d: Diagnostic) -> Self {
        PatternError {
            diagnostics: vec![d],
        }
    }
}

impl From<Diagnostic> for PatternError {
    fn from(d: Diagnostic) -> Self {
        PatternError::one(d)
    }
}

impl fmt::Display for PatternError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, d) in self.diagnostics.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{d}")?;
        }
        Ok(())
    }
}

impl std::error::Error for PatternError {}
