//! The cases a task runs on: loading them (one rule for every front end), indexing them once,
//! and naming them uniquely in reports.
//!
//! Why one loader: `endonav eval`, `train`, `simulate`, the anatomy commands and Python all
//! accept "a built-in name or a case file" and must agree on which it is. Why keys: a case
//! file carries its own `name`, and two files may carry the same one (every case made by
//! `endonav anatomy generate` before it named cases after their files was "generated");
//! a report keyed by name would silently merge them. [`case_keys`] gives each case of a set
//! a unique key: its name where that is unique, `name#k` otherwise (k = 1, 2, … in the
//! order of the set), and reports record each key's name and source.

use std::path::Path;
use std::sync::Arc;

use anatomy::Case;
use serde::{Deserialize, Serialize};

use crate::course::Centerlines;
use crate::error::Result;

/// One case, indexed for the env's geometric queries.
#[derive(Clone, Debug)]
pub struct CaseData {
    /// The case.
    pub case: Case,
    /// Its centerline index (also the lumen the simulator sees).
    pub centerlines: Centerlines,
    /// The carotid siphon's span on each branch (the per-step failure-class test).
    pub siphon: crate::episode::SiphonSpans,
}

impl CaseData {
    /// Index a case.
    pub fn new(case: Case) -> Result<Self> {
        case.validate()?;
        let centerlines = Centerlines::new(&case)?;
        let siphon = crate::episode::SiphonSpans::new(&case.tree);
        Ok(CaseData {
            case,
            centerlines,
            siphon,
        })
    }
}

/// Whether `name_or_path` names a case file rather than a built-in case: it contains a path
/// separator, ends with `.json`, or is an existing file.
pub fn is_case_path(name_or_path: &str) -> bool {
    name_or_path.contains(std::path::MAIN_SEPARATOR)
        || name_or_path.contains('/')
        || name_or_path.ends_with(".json")
        || Path::new(name_or_path).is_file()
}

/// A built-in case name (`vasc01` …) or a path to a case JSON file (see [`is_case_path`]).
/// A path that does not exist is an error naming the file, never a built-in lookup; an
/// unknown name is an error listing the built-in cases.
pub fn load_case(name_or_path: &str) -> Result<Case> {
    if is_case_path(name_or_path) {
        return Ok(Case::load(name_or_path)?);
    }
    Ok(anatomy::builtin_case(name_or_path)?)
}

/// Report keys for cases with these names, in order: the name where it is unique, else
/// `name#k` (k = 1, 2, … counting that name's cases in order), skipping any `name#k` that is
/// itself another case's name. The keys are unique.
pub fn case_keys<S: AsRef<str>>(names: &[S]) -> Vec<String> {
    let names: Vec<&str> = names.iter().map(AsRef::as_ref).collect();
    let count = |n: &str| names.iter().filter(|m| **m == n).count();
    let mut taken: std::collections::HashSet<String> = names
        .iter()
        .filter(|n| count(n) == 1)
        .map(|n| n.to_string())
        .collect();
    let mut next: std::collections::HashMap<&str, usize> = Default::default();
    names
        .iter()
        .map(|&n| {
            if count(n) == 1 {
                return n.to_string();
            }
            let k = next.entry(n).or_insert(0);
            loop {
                *k += 1;
                let key = format!("{n}#{k}");
                if taken.insert(key.clone()) {
                    return key;
                }
            }
        })
        .collect()
}

/// What a report records about one case: its key, its name and where it came from.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct CaseEntry {
    /// The unique key the report's per-case tables use ([`case_keys`]).
    pub key: String,
    /// The case's own name (from its file, or the built-in name).
    pub name: String,
    /// As given (a built-in name or a file path, as in `EnvParams::cases`).
    pub source: String,
}

/// The cases an env samples from, shared read-only between environments.
#[derive(Clone, Debug)]
pub struct CaseSet {
    sources: Vec<String>,
    keys: Vec<String>,
    cases: Vec<Arc<CaseData>>,
}

impl CaseSet {
    /// Load every case named in `sources` (built-in names or file paths, [`load_case`]).
    pub fn load(sources: &[String]) -> Result<Self> {
        let cases = sources
            .iter()
            .map(|s| load_case(s))
            .collect::<Result<Vec<_>>>()?;
        let mut set = CaseSet::from_cases(cases)?;
        set.sources = sources.to_vec();
        Ok(set)
    }

    /// Use cases already in memory; their sources are their names.
    pub fn from_cases(cases: Vec<Case>) -> Result<Self> {
        let sources: Vec<String> = cases.iter().map(|c| c.name.clone()).collect();
        let keys = case_keys(&sources);
        let cases = cases
            .into_iter()
            .map(|c| CaseData::new(c).map(Arc::new))
            .collect::<Result<Vec<_>>>()?;
        Ok(CaseSet {
            sources,
            keys,
            cases,
        })
    }

    /// Number of cases.
    pub fn len(&self) -> usize {
        self.cases.len()
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.cases.is_empty()
    }

    /// Case `i`.
    pub fn get(&self, i: usize) -> Option<&CaseData> {
        self.cases.get(i).map(|c| c.as_ref())
    }

    /// Case `i`, shared.
    pub fn get_arc(&self, i: usize) -> Option<&Arc<CaseData>> {
        self.cases.get(i)
    }

    /// Where each case came from (as in `EnvParams::cases`).
    pub fn sources(&self) -> &[String] {
        &self.sources
    }

    /// Each case's unique report key ([`case_keys`] of the case names).
    pub fn keys(&self) -> &[String] {
        &self.keys
    }

    /// Case `i`'s report key.
    pub fn key(&self, i: usize) -> Option<&str> {
        self.keys.get(i).map(String::as_str)
    }

    /// Key, name and source of every case, in order (what reports record).
    pub fn entries(&self) -> Vec<CaseEntry> {
        self.cases
            .iter()
            .zip(&self.keys)
            .zip(&self.sources)
            .map(|((c, key), source)| CaseEntry {
                key: key.clone(),
                name: c.case.name.clone(),
                source: source.clone(),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_names_when_unique_and_numbered_otherwise() {
        assert_eq!(case_keys(&["vasc01", "vasc07"]), vec!["vasc01", "vasc07"]);
        assert_eq!(
            case_keys(&["generated", "vasc01", "generated", "generated"]),
            vec!["generated#1", "vasc01", "generated#2", "generated#3"]
        );
        // A disambiguated key never takes another case's name.
        assert_eq!(case_keys(&["a", "a#1", "a"]), vec!["a#2", "a#1", "a#3"]);
        let keys = case_keys(&["x", "x", "x#2", "x#1"]);
        let unique: std::collections::HashSet<_> = keys.iter().collect();
        assert_eq!(unique.len(), keys.len(), "{keys:?}");
    }

    #[test]
    fn path_like_sources_are_files_and_names_are_builtins() {
        assert!(is_case_path("cases/hard1.json"));
        assert!(is_case_path("hard1.json"));
        assert!(!is_case_path("vasc01"));
        let e = load_case("no/such/case.json").unwrap_err().to_string();
        assert!(e.contains("no/such/case.json"), "{e}");
        let e = load_case("vasc99").unwrap_err().to_string();
        assert!(e.contains("vasc01"), "lists the built-ins: {e}");
        assert_eq!(load_case("vasc02").unwrap().name, "vasc02");
    }
}
