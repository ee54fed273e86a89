//! Subcommands.

mod check;
mod compare;
mod fk;
mod render;
mod run;
mod sweep;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// A bad flag or flag value found after clap's own checks (exit code 2).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

/// Check an output folder before any work is done, so that a bad `--out`
/// is bad input (exit 2) and not a failure after the whole simulation: it
/// must be a folder or creatable as one (no file in its place or on its
/// path), and writable. Creates it.
pub fn writable_out(dir: &std::path::Path) -> Result<(), BadInput> {
    let shown = dir.display();
    if dir.exists() && !dir.is_dir() {
        return Err(BadInput(format!(
            "--out {shown}: a file of that name exists; the output must be a folder"
        )));
    }
    if let Some(file) = dir.ancestors().skip(1).find(|a| a.is_file()) {
        return Err(BadInput(format!(
            "--out {shown}: {} is a file, so no folder can be made under it",
            file.display()
        )));
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| BadInput(format!("--out {shown}: cannot create the folder: {e}")))?;
    let probe = dir.join(format!(".kresling-write-test.{}", std::process::id()));
    std::fs::write(&probe, b"")
        .map_err(|e| BadInput(format!("--out {shown}: cannot write there: {e}")))?;
    // best effort: the probe is empty and hidden
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// A clap value parser for a whole-number flag (`--seeds`, `--samples`, …):
/// its message states the rule, and clap's names the flag. The flags that
/// take one also accept a leading `-` (`allow_negative_numbers`), so that
/// `--seeds -1` gets this message instead of clap's "unexpected argument".
pub fn whole_u64(s: &str) -> Result<u64, String> {
    s.trim()
        .parse::<u64>()
        .map_err(|_| format!("must be a whole number from 0 to {}", u64::MAX))
}

/// [`whole_u64`] for a `usize` flag.
pub fn whole_usize(s: &str) -> Result<usize, String> {
    s.trim()
        .parse::<usize>()
        .map_err(|_| format!("must be a whole number from 0 to {}", usize::MAX))
}

/// The message of an error and its causes, joined by ": ", leaving out a
/// cause whose text is already in the message (an error type that prints
/// its source, e.g. "writing F: Not a directory (os error 20)", would
/// otherwise print the OS error twice).
pub fn message(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if out.is_empty() {
            out = text;
        } else if !text.is_empty() && !out.contains(&text) {
            out.push_str(": ");
            out.push_str(&text);
        }
    }
    out
}

/// `--estimators LIST`: every name must be an estimator's (exit 2 naming
/// the flag, not the scene file, otherwise).
pub(crate) fn check_estimators(list: &[String]) -> Result<(), BadInput> {
    let known: Vec<&str> = kresling::estimation::config::Kind::ALL
        .iter()
        .map(|k| k.name())
        .collect();
    let bad: Vec<String> = list
        .iter()
        .filter(|n| !known.contains(&n.as_str()))
        .map(|b| format!("{b:?}"))
        .collect();
    if bad.is_empty() {
        Ok(())
    } else {
        Err(BadInput(format!(
            "--estimators: {} not an estimator (one of {})",
            bad.join(", "),
            known.join(", ")
        )))
    }
}

/// Exit code for an error: 2 for bad input, 1 otherwise.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    let bad = e
        .chain()
        .any(|c| c.is::<BadInput>() || c.is::<kresling::InputError>());
    if bad { 2 } else { 1 }
}

/// Simulator for tendon-driven Kresling-origami continuum robots climbing
/// inside pipes. Units are SI (m, rad, s); quaternions are [w, x, y, z];
/// roll/pitch/yaw are ZYX.
#[derive(Debug, Parser)]
#[command(name = "kresling", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Forward kinematics of a robot model for given tendon lengths.
    Fk(fk::FkArgs),
    /// Validate a robot model, IMU model or scene file and report every problem (exit 0 or 2).
    Check(check::CheckArgs),
    /// Run a scene: gait, contact, outputs.
    Run(run::RunArgs),
    /// Run a scene with both contact models and compare them.
    Compare(compare::CompareArgs),
    /// Redraw the images and report of a run or compare output folder.
    Render(render::RenderArgs),
    /// Monte Carlo sweep: many seeded, varied runs of a scene in parallel,
    /// with statistics and plots (sweep.csv, sweep.json, plots/).
    Sweep(sweep::SweepArgs),
    /// Merge sweep folders (e.g. one per --shard) into one.
    SweepMerge(sweep::MergeArgs),
}

/// Run the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Fk(a) => fk::run(a),
        Command::Check(a) => check::run(a),
        Command::Run(a) => run::run(a),
        Command::Compare(a) => compare::compare(a),
        Command::Render(a) => render::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::SweepMerge(a) => sweep::merge(a),
    }
}
