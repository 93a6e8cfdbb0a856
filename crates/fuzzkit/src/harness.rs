//! Runs a reader over a target's cases on a worker thread and checks the invariants.

use std::collections::BTreeMap;
use std::fmt;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::mpsc;
use std::sync::Arc;
use std::time::{Duration, Instant};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::alloc;
use crate::mutate::{mutant, Mutant};

/// A reader under test and its budget.
pub struct Target {
    /// Short name ("slicer", "vtp", "env-toml"), used in reports and failure files.
    pub name: &'static str,
    /// Valid inputs to mutate (at least one; more formats or variants are better).
    pub seeds: Vec<Vec<u8>>,
    /// Inputs replayed before the generated cases, unchanged: the regression corpus (inputs
    /// that once failed, kept as files next to the tests). Their case numbers are
    /// `u64::MAX - index`.
    pub corpus: Vec<Vec<u8>>,
    /// Number of generated cases.
    pub cases: usize,
    /// Longest a single input may take.
    pub time_limit: Duration,
    /// Largest heap growth a single input may cause (and largest single allocation), bytes.
    pub memory_limit_bytes: usize,
    /// A string every error message must contain (the file name the reader was given), or
    /// empty for none.
    pub error_must_name: String,
    /// Where failing inputs are written (`<dir>/<name>-<case>.bin`).
    pub failure_dir: PathBuf,
}

/// What a target's run found.
#[derive(Debug, Default)]
pub struct Report {
    /// Cases run.
    pub cases: usize,
    /// Inputs the reader accepted.
    pub accepted: usize,
    /// Inputs it rejected with an error.
    pub rejected: usize,
    /// Seeds the reader rejected (they should all be valid), with its message.
    pub bad_seeds: Vec<String>,
    /// Inputs the independent syntax check accepted: these reached the reader's logic.
    pub syntax_valid: usize,
    /// Slowest input.
    pub slowest: Duration,
    /// Largest heap growth of one input, bytes (0 without [`crate::CountingAlloc`]).
    pub peak_bytes: usize,
    /// Cases per mutation operator.
    pub ops: BTreeMap<&'static str, usize>,
    /// Invariant violations (the run goes on after a panic, stops after a hang).
    pub failures: Vec<Failure>,
}

/// One violated invariant.
#[derive(Debug)]
pub struct Failure {
    /// The case index (`ENDONAV_FUZZ_ONLY=<case>` regenerates it).
    pub case: u64,
    /// What went wrong.
    pub what: String,
    /// The input, as written to the failure directory.
    pub input: PathBuf,
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} cases: {} accepted, {} rejected, {} past the syntax layer; slowest {:.1} ms, \
             peak {:.1} MiB; failures {}",
            self.cases,
            self.accepted,
            self.rejected,
            self.syntax_valid,
            self.slowest.as_secs_f64() * 1e3,
            self.peak_bytes as f64 / (1024.0 * 1024.0),
            self.failures.len()
        )
    }
}

/// `ENDONAV_FUZZ_CASES` when set (a longer local run), else `default`.
pub fn cases_from_env(default: usize) -> usize {
    std::env::var("ENDONAV_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn case_rng(name: &str, case: u64) -> ChaCha8Rng {
    let base: u64 = std::env::var("ENDONAV_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0x5eed);
    let h = name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, c| {
        (h ^ c as u64).wrapping_mul(0x100_0000_01b3)
    });
    ChaCha8Rng::seed_from_u64(base ^ h ^ case.wrapping_mul(0x9e37_79b9_7f4a_7c15))
}

/// The input of case `case` of `target` (what `run` feeds the reader), to save a failing
/// case as a regression fixture.
pub fn input(target: &Target, case: u64) -> Vec<u8> {
    mutant(&mut case_rng(target.name, case), &target.seeds).bytes
}

enum Outcome {
    Ok,
    Err(String),
    Panic(String),
}

/// Runs `read` on every case of `target`; `syntax_ok` is the independent syntax check.
/// `ENDONAV_FUZZ_ONLY=<case>` runs one case (to reproduce a failure).
pub fn run<R, S>(target: &Target, read: R, syntax_ok: S) -> Report
where
    R: Fn(&[u8]) -> Result<(), String> + Send + Sync + 'static,
    S: Fn(&[u8]) -> bool,
{
    let read = Arc::new(read);
    let mut report = Report::default();
    let (to_worker, inbox) = mpsc::channel::<(u64, Vec<u8>)>();
    let (to_harness, results) = mpsc::channel::<(Outcome, Duration, usize)>();
    let (name, limit) = (target.name, target.memory_limit_bytes);
    let worker_read = Arc::clone(&read);
    std::thread::spawn(move || {
        for (case, bytes) in inbox {
            let start_current = alloc::current();
            alloc::begin_case(name, case, limit);
            let t0 = Instant::now();
            let r = catch_unwind(AssertUnwindSafe(|| worker_read(&bytes)));
            let dt = t0.elapsed();
            let peak = alloc::end_case(start_current);
            let outcome = match r {
                Ok(Ok(())) => Outcome::Ok,
                Ok(Err(e)) => Outcome::Err(e),
                Err(p) => Outcome::Panic(
                    p.downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| p.downcast_ref::<String>().cloned())
                        .unwrap_or_else(|| "non-string panic payload".into()),
                ),
            };
            drop(bytes);
            if to_harness.send((outcome, dt, peak)).is_err() {
                break;
            }
        }
    });

    for (i, seed) in target.seeds.iter().enumerate() {
        match catch_unwind(AssertUnwindSafe(|| read(seed))) {
            Ok(Ok(())) => {}
            Ok(Err(e)) => report.bad_seeds.push(format!("seed {i}: {e}")),
            Err(_) => report.bad_seeds.push(format!("seed {i}: panicked")),
        }
    }
    let only: Option<u64> = std::env::var("ENDONAV_FUZZ_ONLY")
        .ok()
        .and_then(|v| v.parse().ok());
    let cases: Vec<u64> = match only {
        Some(c) => vec![c],
        None => (0..target.cases as u64).collect(),
    };
    let replayed = target.corpus.iter().enumerate().map(|(i, b)| {
        let m = Mutant {
            bytes: b.clone(),
            ops: vec!["corpus"],
        };
        (u64::MAX - i as u64, m)
    });
    let generated = cases.into_iter().map(|case| {
        (
            case,
            mutant(&mut case_rng(target.name, case), &target.seeds),
        )
    });
    let corpus_too = only.is_none();
    for (case, m) in replayed.filter(|_| corpus_too).chain(generated) {
        for op in &m.ops {
            *report.ops.entry(op).or_default() += 1;
        }
        if syntax_ok(&m.bytes) {
            report.syntax_valid += 1;
        }
        let fail = |what: String, bytes: &[u8]| {
            let _ = std::fs::create_dir_all(&target.failure_dir);
            let input = target
                .failure_dir
                .join(format!("{}-{case}.bin", target.name));
            let _ = std::fs::write(&input, bytes);
            Failure { case, what, input }
        };
        let keep = m.bytes.clone();
        if to_worker.send((case, m.bytes)).is_err() {
            report
                .failures
                .push(fail("the worker thread died".into(), &keep));
            break;
        }
        report.cases += 1;
        match results.recv_timeout(target.time_limit) {
            Err(_) => {
                report.failures.push(fail(
                    format!("no answer within {:?} (hang?)", target.time_limit),
                    &keep,
                ));
                break;
            }
            Ok((outcome, dt, peak)) => {
                report.slowest = report.slowest.max(dt);
                report.peak_bytes = report.peak_bytes.max(peak);
                if dt > target.time_limit {
                    report.failures.push(fail(
                        format!("took {dt:?} (limit {:?})", target.time_limit),
                        &keep,
                    ));
                }
                if peak > target.memory_limit_bytes {
                    report.failures.push(fail(
                        format!(
                            "heap grew by {peak} bytes on a {}-byte input (limit {})",
                            keep.len(),
                            target.memory_limit_bytes
                        ),
                        &keep,
                    ));
                }
                match outcome {
                    Outcome::Ok => report.accepted += 1,
                    Outcome::Err(e) => {
                        report.rejected += 1;
                        if !target.error_must_name.is_empty()
                            && !e.contains(&target.error_must_name)
                        {
                            report
                                .failures
                                .push(fail(format!("error does not name the file: {e}"), &keep));
                        }
                    }
                    Outcome::Panic(msg) => {
                        report.failures.push(fail(format!("panic: {msg}"), &keep))
                    }
                }
            }
        }
    }
    report
}

/// Prints `report`, writes it to `<report_dir>/<name>.txt` (CI prints that folder after the
/// tests) and panics on a failure, on a reader that rejected nothing (is it reading?), or on
/// fewer than 10 % of mutants past the syntax layer (is the harness only testing the lexer?).
pub fn check(report: &Report, name: &str, report_dir: &std::path::Path) {
    let mut text = format!("fuzz {name}: {report}\n  operators: {:?}\n", report.ops);
    for f in &report.failures {
        text.push_str(&format!(
            "  case {}: {} (input: {})\n",
            f.case,
            f.what,
            f.input.display()
        ));
    }
    print!("{text}");
    let _ = std::fs::create_dir_all(report_dir);
    let _ = std::fs::write(report_dir.join(format!("{name}.txt")), &text);
    assert!(
        report.failures.is_empty(),
        "{name}: {} failures (above)",
        report.failures.len()
    );
    assert!(
        report.bad_seeds.is_empty(),
        "{name}: invalid seeds: {:?}",
        report.bad_seeds
    );
    assert!(
        report.rejected > 0,
        "{name}: no mutant was rejected: is the reader reading?"
    );
    assert!(
        report.syntax_valid * 10 >= report.cases,
        "{name}: only {} of {} mutants passed the syntax layer",
        report.syntax_valid,
        report.cases
    );
}

/// The regression corpus of a target: every file in `dir` whose name starts with
/// `<name>_` (e.g. `tests/data/fuzz/vtp_zlib_block_declares_1gib.vtp`), sorted by name.
pub fn corpus(dir: &std::path::Path, name: &str) -> Vec<Vec<u8>> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|f| f.to_str())
                .is_some_and(|f| f.starts_with(&format!("{name}_")))
        })
        .collect();
    files.sort();
    files.iter().filter_map(|p| std::fs::read(p).ok()).collect()
}
