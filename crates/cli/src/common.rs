//! Helpers shared by subcommands.

use std::path::Path;

use anyhow::{Context, Result};

/// A built-in case name (e.g. `vasc01`) or a path to a case JSON file.
pub fn load_case(name_or_path: &str) -> Result<anatomy::Case> {
    let looks_like_path = name_or_path.contains(std::path::MAIN_SEPARATOR)
        || name_or_path.contains('/')
        || name_or_path.ends_with(".json");
    if looks_like_path || Path::new(name_or_path).exists() {
        return anatomy::Case::load(name_or_path)
            .with_context(|| format!("loading case file {name_or_path}"));
    }
    Ok(anatomy::builtin_case(name_or_path)?)
}
