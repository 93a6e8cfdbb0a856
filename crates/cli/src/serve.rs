//! `endonav serve`: the browser viewer (crates/viewer) on this machine — watch controllers
//! live, replay recorded episodes, tele-operate both devices by keyboard and record
//! demonstrations. Usage, keys and security: docs/viewer.md.

use std::net::IpAddr;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Context, Result};

use crate::common::{expand_case_names, read_task};

/// Arguments of `endonav serve`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The case selected when the page opens: a built-in name or a case file (added to the
    /// picker when it is not among `--cases`).
    #[arg(long, default_value = "vasc01")]
    pub case: String,
    /// The cases the picker offers, comma-separated: built-in names (`hard` = hard01…hard20)
    /// or case files. Default: the task file's cases, else vasc01…vasc12.
    #[arg(long, value_delimiter = ',')]
    pub cases: Vec<String>,
    /// Task file (TOML with `EnvParams` fields, physics in a `[physics]` table): speeds,
    /// control rate, step limit, reward, device mechanics of every episode.
    #[arg(long)]
    pub task: Option<PathBuf>,
    /// Address to listen on. Anything but a loopback address needs `--allow-remote`.
    #[arg(long, default_value = "127.0.0.1")]
    pub bind: IpAddr,
    /// Port (0 picks a free one).
    #[arg(long, default_value_t = viewer::DEFAULT_PORT)]
    pub port: u16,
    /// Serve beyond this machine: anyone who can reach the port can then drive the
    /// simulator, read the runs folder and write demonstrations (prefer an SSH tunnel).
    #[arg(long)]
    pub allow_remote: bool,
    /// The folder the page may read: checkpoints, `eval --episodes-out` files,
    /// demonstration sets (nothing outside it and the record folder is read).
    #[arg(long, default_value = "runs")]
    pub runs: PathBuf,
    /// Where keyboard demonstrations are written (one new set per page session).
    /// Default: `<runs>/keyboard-demos`.
    #[arg(long)]
    pub record: Option<PathBuf>,
}

/// Start the server and serve until Ctrl-C.
pub fn run(a: Args) -> Result<ExitCode> {
    let mut task = read_task(a.task.as_deref())?;
    let mut cases = if !a.cases.is_empty() {
        expand_case_names(&a.cases)
    } else if a.task.is_some() {
        task.cases.clone()
    } else {
        anatomy::BUILTIN_NAMES
            .iter()
            .map(|s| s.to_string())
            .collect()
    };
    let initial = match cases.iter().position(|c| *c == a.case) {
        Some(i) => i,
        None => {
            cases.push(a.case.clone());
            cases.len() - 1
        }
    };
    task.cases = cases.clone();
    if !a.runs.is_dir() {
        std::fs::create_dir_all(&a.runs)
            .with_context(|| format!("creating the runs folder {}", a.runs.display()))?;
    }
    let record = a.record.unwrap_or_else(|| a.runs.join("keyboard-demos"));
    let mut cfg = viewer::ViewerConfig::new(task, &a.runs);
    cfg.bind = a.bind;
    cfg.port = a.port;
    cfg.allow_remote = a.allow_remote;
    cfg.cases = cases;
    cfg.initial_case = initial;
    cfg.record_dir = record;
    if cfg.is_remote() {
        if !a.allow_remote {
            bail!(
                "--bind {}: not a loopback address; the page would serve anyone who can reach \
                 the port. Use an SSH tunnel (docs/viewer.md) or pass --allow-remote",
                a.bind
            );
        }
        eprintln!(
            "warning: serving on {} beyond this machine (--allow-remote): anyone who can reach \
             port {} can drive the simulator, read {} and write demonstrations into {}; there \
             is no authentication",
            a.bind,
            a.port,
            cfg.runs_dir.display(),
            cfg.record_dir.display()
        );
    }
    let (runs, rec) = (cfg.runs_dir.clone(), cfg.record_dir.clone());
    let server = viewer::start(cfg).context("starting the viewer")?;
    println!("endonav viewer: open {} in a browser", server.url());
    println!(
        "  reading {} · recording keyboard demonstrations into {} · Ctrl-C stops",
        runs.display(),
        rec.display()
    );
    let (tx, rx) = std::sync::mpsc::channel();
    ctrlc::set_handler(move || {
        let _ = tx.send(());
    })
    .context("installing the Ctrl-C handler")?;
    let _ = rx.recv();
    println!("stopping");
    server.stop();
    Ok(ExitCode::SUCCESS)
}
