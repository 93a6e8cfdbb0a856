//! Experiments: a grid of training runs (rewards × seeds) from one spec, their folders, and
//! the analysis behind the report (Table 2/3 rows, spread across seeds, paired and Welch
//! t-tests, ANOVA, learning curves), all on the same evaluation episodes as the baselines.
//!
//! - [`ExperimentSpec`] (`spec.rs`): the TOML spec, resolved and validated up front.
//! - [`ExperimentDir`] (`grid.rs`): the experiment folder — run folders as `endonav train`
//!   writes them, finished markers, per-episode evaluations of best models and baselines.
//! - [`analyse`] (`analysis.rs`): the numbers a report shows.
//!
//! The training itself is [`crate::Trainer`], run by the CLI exactly as `endonav train`
//! runs it (same progress, checkpoints and `--resume`).

mod analysis;
mod grid;
mod spec;

pub use analysis::{
    analyse, compare_experiments, spread, Analysis, Consistency, Curve, Metric, PairedTest, Row,
    Verdict, ALPHA,
};
pub use grid::{
    best_row, learning_curve, BestRow, EpisodeEvals, EpisodeRecord, ExperimentDir, Finished,
    RunStatus, SPEC_FILE,
};
pub use spec::{default_baselines, EvalSplit, ExperimentSpec, RunId, TrainSplit};
