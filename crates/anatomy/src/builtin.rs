//! The twelve built-in cases (to be written).

use crate::case::Case;
use crate::error::{AnatomyError, Result};

/// Names of the built-in cases, in order (`vasc01` … `vasc12`).
pub const BUILTIN_NAMES: [&str; 12] = [
    "vasc01", "vasc02", "vasc03", "vasc04", "vasc05", "vasc06", "vasc07", "vasc08", "vasc09",
    "vasc10", "vasc11", "vasc12",
];

/// Build a built-in case by name.
pub fn builtin_case(name: &str) -> Result<Case> {
    Err(AnatomyError::Unknown {
        kind: "case",
        name: name.to_string(),
        hint: format!(": built-in cases are {}", BUILTIN_NAMES.join(", ")),
    })
}
