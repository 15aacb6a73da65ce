//! Typed errors of the library: bad input (exit code 2) and failed checks (exit code 1).
//!
//! Every input error names the file, the field (or line) and what was expected, so that a user
//! can fix the input without reading the source. The command line maps [`InputError`] and any
//! other error to exit code 2 and [`CheckFailed`] to exit code 1.

use std::fmt;
use std::path::{Path, PathBuf};

/// Bad input: which file, which field or line, and what was expected.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InputError {
    /// The file that holds the bad input.
    pub file: PathBuf,
    /// The field (a dotted path such as `placement.min_spacing_m`) or a line (`line 12`).
    pub field: String,
    /// What is wrong and what was expected.
    pub reason: String,
}

impl InputError {
    /// A new input error.
    pub fn new(file: impl AsRef<Path>, field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self { file: file.as_ref().to_path_buf(), field: field.into(), reason: reason.into() }
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.field.is_empty() {
            write!(f, "{}: {}", self.file.display(), self.reason)
        } else {
            write!(f, "{}: {}: {}", self.file.display(), self.field, self.reason)
        }
    }
}

impl std::error::Error for InputError {}

/// A check or a gate that ran and failed (exit code 1), with the reason.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CheckFailed(pub String);

impl fmt::Display for CheckFailed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for CheckFailed {}

/// Reads a whole text file; a missing or unreadable file is an [`InputError`] naming it.
pub fn read_text(path: &Path) -> Result<String, InputError> {
    std::fs::read_to_string(path).map_err(|e| InputError::new(path, "", format!("cannot read the file: {e}")))
}

/// Parses TOML into `T`, reporting the dotted path of the offending field and its line.
pub fn parse_toml<T: serde::de::DeserializeOwned>(path: &Path, text: &str) -> Result<T, InputError> {
    let de = toml::Deserializer::parse(text).map_err(|e| toml_error(path, text, &e, String::new()))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let field = e.path().to_string();
        let inner = e.into_inner();
        toml_error(path, text, &inner, if field == "." { String::new() } else { field })
    })
}

fn toml_error(path: &Path, text: &str, e: &toml::de::Error, field: String) -> InputError {
    let line = e.span().map(|span| text[..span.start.min(text.len())].matches('\n').count() + 1);
    let message = e.message().trim().to_string();
    let field = match (field.is_empty(), line) {
        (false, Some(line)) => format!("{field} (line {line})"),
        (false, None) => field,
        (true, Some(line)) => format!("line {line}"),
        (true, None) => String::new(),
    };
    InputError::new(path, field, message)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Inner {
        size_m: f64,
    }

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Outer {
        name: String,
        table: Inner,
    }

    #[test]
    fn unknown_field_names_the_path_and_line() {
        let text = "name = \"x\"\n[table]\nsize_m = 1.0\ncolour = 3\n";
        let err = parse_toml::<Outer>(Path::new("s.toml"), text).unwrap_err();
        assert!(err.field.starts_with("table"), "{err}");
        assert!(err.field.contains("line 4"), "{err}");
        assert!(err.reason.contains("colour"), "{err}");
    }

    #[test]
    fn wrong_type_names_the_field() {
        let text = "name = \"x\"\n[table]\nsize_m = \"big\"\n";
        let err = parse_toml::<Outer>(Path::new("s.toml"), text).unwrap_err();
        assert!(err.field.starts_with("table.size_m"), "{err}");
    }

    #[test]
    fn syntax_error_names_the_line() {
        let text = "name = \"x\"\n[table\n";
        let err = parse_toml::<Outer>(Path::new("s.toml"), text).unwrap_err();
        assert!(err.field.contains("line 2"), "{err}");
    }
}
