//! JSON files read with every error located: the file, and the path of the field inside it.

use std::path::Path;

use serde::de::DeserializeOwned;

use crate::FormatError;

/// The text of the file at `path`.
///
/// # Errors
/// A [`FormatError`] naming the file when it cannot be read.
pub fn read_text(path: &Path) -> Result<String, FormatError> {
    std::fs::read_to_string(path).map_err(|e| FormatError {
        location: path.display().to_string(),
        message: format!("cannot read the file: {e}"),
    })
}

/// `text` (the file `name`) as a `T`; errors name the field by its path (`cameras[1].R`),
/// syntax errors the file.
///
/// # Errors
/// Text that is not valid JSON, or a field of the wrong type, missing or unknown.
pub fn parse<T: DeserializeOwned>(name: &str, text: &str) -> Result<T, FormatError> {
    let deserializer = &mut serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(deserializer).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        if inner.is_syntax() || inner.is_eof() {
            FormatError { location: name.to_string(), message: format!("not valid JSON: {inner}") }
        } else {
            FormatError {
                location: if path == "." { name.to_string() } else { format!("{name}: {path}") },
                message: inner.to_string(),
            }
        }
    })
}
