//! `kresling render DIR`: redraw a run's (or a comparison's) images from
//! its output folder, without simulating.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Output folder of `kresling run` or `kresling compare`.
    dir: PathBuf,
}

/// Map a render error: problems with the folder's files are bad input.
pub fn err(e: kresling::render::RenderError) -> anyhow::Error {
    if e.is_bad_input() {
        let msg = super::message(&anyhow::Error::from(e));
        super::BadInput(msg).into()
    } else {
        e.into()
    }
}

pub fn run(a: RenderArgs) -> anyhow::Result<ExitCode> {
    if !a.dir.is_dir() {
        return Err(super::BadInput(format!(
            "render {}: no such folder (give the output folder of a `kresling run` or `compare`)",
            a.dir.display()
        ))
        .into());
    }
    let files = kresling::render::render_dir(&a.dir).map_err(err)?;
    println!("{} file(s) rendered in {}", files.len(), a.dir.display());
    Ok(ExitCode::SUCCESS)
}
