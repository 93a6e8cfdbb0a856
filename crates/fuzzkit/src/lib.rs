//! Fuzzing on stable Rust for endonav's readers: structure-aware mutants of valid files, run
//! through a reader with three properties checked per input.
//!
//! Model: a [`Target`] is a reader (bytes in, `Ok` or an error message out), a few valid seed
//! files, and an independent syntax check (e.g. "is this JSON at all"). Each case mutates a
//! seed (field by field: numbers replaced by extremes, NaN, inf or a value of the wrong type;
//! strings replaced; lines dropped, doubled or swapped; truncation, bit flips, machine words
//! set to huge counts; deep nesting; splices of two seeds) or is random bytes. The syntax
//! check tells how many mutants got past the syntax layer, so a report shows that the
//! harness exercised the readers' logic and not only their first byte check.
//!
//! Invariants checked for every input: no panic ([`std::panic::catch_unwind`]), done within
//! the target's time limit (the reader runs on a worker thread that the harness waits for
//! with a timeout), heap growth within the target's memory limit (measured by
//! [`CountingAlloc`], which a test binary installs as its global allocator), and an error
//! message that names the file it was read from.
//!
//! Determinism: case `i` of a target is a pure function of (base seed, target name, `i`), so
//! a failure is reproduced by its index (`ENDONAV_FUZZ_ONLY=i`); failing inputs are also
//! written to the target's failure directory.

mod alloc;
mod harness;
mod mutate;
mod suite;

pub use alloc::CountingAlloc;
pub use harness::{cases_from_env, check, corpus, input, run, Failure, Report, Target};
pub use mutate::{mutant, Mutant};
pub use suite::{is_json, is_toml, Suite};
