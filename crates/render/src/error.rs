//! Errors. Every error a user can cause names the scene file and, where it
//! applies, the line and column (syntax) or the field path (meaning), and says
//! what was expected.

use std::path::PathBuf;

/// Everything that can go wrong loading a scene or writing its image.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The RON text does not parse or does not match the schema.
    #[error("{}:{line}:{col}: {msg}", file.display())]
    Syntax {
        file: PathBuf,
        line: usize,
        col: usize,
        msg: String,
    },

    /// The scene parses but a value is wrong (`field` is a path such as `shapes[2].material`).
    #[error("{}: {field}: {msg}", file.display())]
    Invalid {
        file: PathBuf,
        field: String,
        msg: String,
    },

    /// A file the scene refers to (mesh, texture, environment map) cannot be read.
    #[error("{}: {field}: cannot load {}: {msg}", file.display(), path.display())]
    Asset {
        file: PathBuf,
        field: String,
        path: PathBuf,
        msg: String,
    },

    /// Reading the scene file itself failed.
    #[error("cannot read scene {}: {io}", path.display())]
    ReadScene { path: PathBuf, io: std::io::Error },

    /// Writing an output image failed.
    #[error("cannot write {}: {msg}", path.display())]
    Output { path: PathBuf, msg: String },

    /// A render option (not from a scene file) is out of range.
    #[error("invalid render option {option}: {msg}")]
    Option { option: &'static str, msg: String },
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
