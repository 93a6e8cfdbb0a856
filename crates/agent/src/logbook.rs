//! The run folder's CSV files: `metrics.csv` (one row per evaluation) and `progress.csv` (one
//! row per phase once learning has started), appended as the run goes and cut back to the
//! checkpoint on resume.
//!
//! `metrics.csv` holds `exploration_steps,updates,wall_s`, then every field of
//! [`env::MetricsSummary`] under its JSON name (`MetricsSummary::FIELDS`), written as
//! `serde_json` writes it: the row of an evaluation reads exactly as `endonav eval --json`'s
//! `overall` of the same episodes.

use std::fs;
use std::io::Write;
use std::path::Path;

use env::MetricsSummary;

use crate::error::AgentError;
use crate::rollout::Finished;
use crate::sac::UpdateStats;

/// The columns `metrics.csv` writes before the summary's fields.
const METRICS_LEAD: [&str; 3] = ["exploration_steps", "updates", "wall_s"];

/// Header of `metrics.csv`.
pub(crate) fn metrics_header() -> String {
    METRICS_LEAD
        .iter()
        .chain(MetricsSummary::FIELDS.iter())
        .copied()
        .collect::<Vec<_>>()
        .join(",")
}

/// One `metrics.csv` row.
pub(crate) fn metrics_row(steps: u64, updates: u64, wall_s: f64, e: &MetricsSummary) -> String {
    format!(
        "{steps},{updates},{wall_s:.1},{}",
        e.field_values().join(",")
    )
}

/// Header of `progress.csv` (`/`-namespaced names as in CleanRL).
pub(crate) const PROGRESS_HEADER: &str =
    "exploration_steps,updates,wall_s,loss/q1,loss/q2,loss/policy,alpha,\
policy/entropy,q/mean,episode/return,episode/success,episode/length";

/// One `progress.csv` row: the phase's last update and the training episodes it collected
/// (empty cells when none finished); `steps` counts the phase's steps.
pub(crate) fn progress_row(
    steps: u64,
    updates: u64,
    wall_s: f64,
    s: &UpdateStats,
    eps: &[Finished],
) -> String {
    let n = eps.len().max(1) as f64;
    let (ret, succ, len) = if eps.is_empty() {
        (String::new(), String::new(), String::new())
    } else {
        (
            format!("{}", eps.iter().map(|f| f.ret).sum::<f64>() / n),
            format!(
                "{}",
                eps.iter().filter(|f| f.metrics.success).count() as f64 / n
            ),
            format!(
                "{}",
                eps.iter().map(|f| f.episode.len()).sum::<usize>() as f64 / n
            ),
        )
    };
    format!(
        "{steps},{updates},{wall_s:.1},{},{},{},{},{},{},{ret},{succ},{len}",
        s.q1_loss, s.q2_loss, s.actor_loss, s.alpha, s.entropy, s.q_mean
    )
}

/// Appends `line` to the CSV file at `path`, writing `header` first if the file is new.
pub(crate) fn append_line(path: &Path, header: &str, line: &str) -> Result<(), AgentError> {
    let new = !path.exists();
    let mut f = fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(|e| AgentError::io(path, e))?;
    if new {
        writeln!(f, "{header}").map_err(|e| AgentError::io(path, e))?;
    }
    writeln!(f, "{line}").map_err(|e| AgentError::io(path, e))
}

/// Drops rows of a CSV file whose first column (exploration steps) exceeds `steps`, so that
/// a resumed run does not repeat rows written after its checkpoint, and a partial last row
/// (a process killed mid-append: fewer cells than the header, or no final newline). The
/// file is rewritten crash-safely.
pub(crate) fn truncate_rows(path: &Path, steps: u64) -> Result<(), AgentError> {
    let Ok(text) = fs::read_to_string(path) else {
        return Ok(());
    };
    let complete = match text.rfind('\n') {
        Some(i) => &text[..=i],
        None => "",
    };
    let mut lines = complete.lines();
    let Some(header) = lines.next() else {
        return crate::fsutil::write_atomic(path, b"");
    };
    let cells = header.split(',').count();
    let mut kept = vec![header];
    kept.extend(lines.filter(|l| {
        l.split(',').count() == cells
            && l.split(',')
                .next()
                .and_then(|s| s.parse::<u64>().ok())
                .is_some_and(|s| s <= steps)
    }));
    crate::fsutil::write_atomic(path, (kept.join("\n") + "\n").as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_row_has_a_cell_per_header_column() {
        let s = env::summarise(&[env::EpisodeMetrics {
            success: true,
            steps: 3,
            procedure_time_s: Some(0.4),
            mean_tip_force_n: 0.25,
            ..Default::default()
        }]);
        let header = metrics_header();
        let row = metrics_row(100, 7, 1.25, &s);
        assert_eq!(header.split(',').count(), row.split(',').count());
        assert!(header.starts_with("exploration_steps,updates,wall_s,episodes,success_rate"));
        // no failures: the path ratio is the paper's 100 % and its SD 0
        let cell = |name: &str| {
            let i = header.split(',').position(|h| h == name).unwrap();
            row.split(',').nth(i).unwrap().to_string()
        };
        assert_eq!(cell("path_ratio"), "1.0");
        assert_eq!(cell("procedure_time_s"), "0.4");
        assert_eq!(cell("mean_tip_force_n"), "0.25");
    }

    #[test]
    fn truncation_keeps_the_header_and_rows_up_to_the_checkpoint() {
        let d = std::env::temp_dir().join(format!("endonav-logbook-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        let p = d.join("m.csv");
        for s in [100, 200, 300] {
            append_line(&p, "exploration_steps,x", &format!("{s},1")).unwrap();
        }
        truncate_rows(&p, 200).unwrap();
        assert_eq!(
            fs::read_to_string(&p).unwrap(),
            "exploration_steps,x\n100,1\n200,1\n"
        );
        fs::remove_dir_all(d).unwrap();
    }
}
