//! What every fuzz test file of the workspace shares: its scratch folders, its targets' usual
//! budget and regression corpus, its report folder, and the syntax checks of the text formats.

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::harness::{cases_from_env, check, corpus, Report, Target};

/// One test crate's places: `const SUITE: fuzzkit::Suite = fuzzkit::Suite { crate_name:
/// "env", manifest_dir: env!("CARGO_MANIFEST_DIR"), tmp_dir: env!("CARGO_TARGET_TMPDIR") };`
pub struct Suite {
    /// Short crate name, in scratch folder names.
    pub crate_name: &'static str,
    /// The crate's folder: the regression corpus is `<manifest_dir>/tests/data/fuzz`.
    pub manifest_dir: &'static str,
    /// Cargo's temporary folder for integration tests (scratch, failures, reports).
    pub tmp_dir: &'static str,
}

impl Suite {
    /// An emptied folder `<tmp_dir>/fuzz-<crate>-<name>`.
    pub fn scratch(&self, name: &str) -> PathBuf {
        let d = Path::new(self.tmp_dir).join(format!("fuzz-{}-{name}", self.crate_name));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("creating a scratch folder under CARGO_TARGET_TMPDIR");
        d
    }

    /// A target with the suite's budget: `cases` cases (or `ENDONAV_FUZZ_CASES`), 512 MiB of
    /// heap per input, failures in `<tmp_dir>/fuzz-failures`, the regression corpus replayed
    /// first; errors must contain `error_must_name` (empty: no requirement).
    pub fn target(
        &self,
        name: &'static str,
        seeds: Vec<Vec<u8>>,
        cases: usize,
        error_must_name: &str,
        time_limit: Duration,
    ) -> Target {
        Target {
            name,
            seeds,
            corpus: corpus(&Path::new(self.manifest_dir).join("tests/data/fuzz"), name),
            cases: cases_from_env(cases),
            time_limit,
            memory_limit_bytes: 512 << 20,
            error_must_name: error_must_name.into(),
            failure_dir: Path::new(self.tmp_dir).join("fuzz-failures"),
        }
    }

    /// [`check`] with the report written to `<tmp_dir>/fuzz-report` (what `.ci/run` prints).
    pub fn check(&self, report: &Report, name: &str) {
        check(report, name, &Path::new(self.tmp_dir).join("fuzz-report"));
    }
}

/// Syntax layer of JSON: parses as any value.
pub fn is_json(b: &[u8]) -> bool {
    serde_json::from_slice::<serde_json::Value>(b).is_ok()
}

/// Syntax layer of TOML: UTF-8 that parses as a table.
pub fn is_toml(b: &[u8]) -> bool {
    std::str::from_utf8(b).is_ok_and(|s| s.parse::<toml::Table>().is_ok())
}
