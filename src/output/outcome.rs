//! How a run climbed: progress along the pipe, each cycle's outcome, and
//! the run's status and success (`summary.json` → `outcome`; the cycles go
//! to `cycles.csv`, [`crate::output::tables::cycles_csv`]).
//!
//! * **Progress** is the bottom disk's advance along the pipe's centreline
//!   (arc length of its closest centreline point, [`progress_of`]; without a
//!   centreline, along the height axis), from the first to the last sample.
//!   A cycle's progress is the same advance from the cycle's first sample
//!   (the previous cycle's last) to its last: the cycles' progress adds up
//!   to the run's.
//! * **Cycle end** ([`CycleEnd`]): `completed` (reached its last sample),
//!   `halted` (a new contact ended it), `stalled` (halted within
//!   `stall_samples` samples of its start: the gait made no stroke), `fell`
//!   (the dynamic model detected a fall in it).
//! * **Run status** ([`RunStatus`]): `fell` if the robot fell; else
//!   `stalled` if its progress is ≤ 0 or more than half of its cycles
//!   stalled; else `climbed`.
//! * **Success**: not fallen and progress ≥ `success_fraction` × the
//!   reference progress (`[outcome] reference_progress`; by default, in
//!   the kinematic models the progress of the same scene run open loop
//!   without actuator noise, in the dynamic model the ideal non-slipping
//!   inchworm's, `kinematic_progress`: success is then an efficiency of
//!   at least `success_fraction`).

use nalgebra::{Isometry3, Point3};
use serde::Serialize;

use crate::config::scene::Scene;
use crate::locomotion::record::Run;

/// How a cycle ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CycleEnd {
    /// It reached its last sample.
    Completed,
    /// A new contact halted it.
    Halted,
    /// A contact halted it within `stall_samples` samples of its start.
    Stalled,
    /// The robot fell during it (dynamic model).
    Fell,
}

impl CycleEnd {
    /// Name in `cycles.csv`.
    pub fn name(self) -> &'static str {
        match self {
            CycleEnd::Completed => "completed",
            CycleEnd::Halted => "halted",
            CycleEnd::Stalled => "stalled",
            CycleEnd::Fell => "fell",
        }
    }
}

/// One cycle's report (a row of `cycles.csv`).
#[derive(Debug, Clone, PartialEq)]
pub struct CycleReport {
    /// Cycle (1-based).
    pub cycle: usize,
    /// Its first sample (the previous cycle's last; 0 for the first).
    pub first_sample: usize,
    /// Its last sample.
    pub last_sample: usize,
    /// Gait samples it took (`last_sample − first_sample`).
    pub samples: usize,
    /// The bottom disk's advance along the centreline during it (m).
    pub progress: f64,
    /// How it ended.
    pub end: CycleEnd,
}

/// How the run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RunStatus {
    /// It climbed (see the module docs).
    Climbed,
    /// It made no progress, or most of its cycles stalled.
    Stalled,
    /// It fell (dynamic model).
    Fell,
}

/// The run's outcome (`summary.json` → `outcome`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Outcome {
    /// `climbed`, `stalled` or `fell`.
    pub status: RunStatus,
    /// The bottom disk's progress along the centreline (m).
    pub progress: f64,
    /// `progress / cycles` (m; 0 without cycles).
    pub progress_per_cycle: f64,
    /// Cycles that stalled.
    pub stalled_cycles: usize,
    /// The progress that success is measured against (m).
    pub reference_progress: f64,
    /// The fraction of it that success needs.
    pub success_fraction: f64,
    /// Not fallen, and `progress ≥ success_fraction × reference_progress`
    /// (false when the reference is ≤ 0: a gait that does not climb).
    pub success: bool,
}

/// Where `p` is along the pipe: the arc length of its closest centreline
/// point, or without a centreline its height along the scene's height axis
/// (m).
pub fn axial(scene: &Scene, p: &Isometry3<f64>) -> f64 {
    let q = Point3::from(p.translation.vector);
    match scene.pipe.as_ref().and_then(|p| p.geometry.as_ref()) {
        Some(g) => g.axial_coordinate(&q),
        None => {
            let (o, a) = scene.height_frame();
            (q - o).dot(&a)
        }
    }
}

/// The bottom disk's progress along the centreline over the run (m).
pub fn progress_of(scene: &Scene, run: &Run) -> f64 {
    match (run.samples.first(), run.samples.last()) {
        (Some(a), Some(b)) => axial(scene, &b.bottom) - axial(scene, &a.bottom),
        _ => 0.0,
    }
}

/// Every cycle's report.
pub fn cycles(scene: &Scene, run: &Run) -> Vec<CycleReport> {
    let fall = run.dynamics.as_ref().and_then(|d| d.fall_sample);
    let at = |i: usize| run.samples.get(i).map_or(0.0, |s| axial(scene, &s.bottom));
    let mut first = 0;
    run.cycles
        .iter()
        .map(|c| {
            let last = c.last_sample.max(first);
            let samples = last - first;
            let end = if fall.is_some_and(|f| f > first && f <= last) {
                CycleEnd::Fell
            } else if c.halted && samples <= scene.outcome.stall_samples {
                CycleEnd::Stalled
            } else if c.halted {
                CycleEnd::Halted
            } else {
                CycleEnd::Completed
            };
            let r = CycleReport {
                cycle: c.cycle,
                first_sample: first,
                last_sample: last,
                samples,
                progress: at(last) - at(first),
                end,
            };
            first = last;
            r
        })
        .collect()
}

/// The run's outcome from its cycles, against `reference` progress (m).
pub fn outcome(scene: &Scene, run: &Run, cycles: &[CycleReport], reference: f64) -> Outcome {
    let progress = progress_of(scene, run);
    let fell = run.dynamics.as_ref().is_some_and(|d| d.fell);
    let stalled_cycles = cycles.iter().filter(|c| c.end == CycleEnd::Stalled).count();
    let status = if fell {
        RunStatus::Fell
    } else if progress <= 0.0 || 2 * stalled_cycles > cycles.len() {
        RunStatus::Stalled
    } else {
        RunStatus::Climbed
    };
    let f = scene.outcome.success_fraction;
    Outcome {
        status,
        progress,
        progress_per_cycle: if cycles.is_empty() {
            0.0
        } else {
            progress / cycles.len() as f64
        },
        stalled_cycles,
        reference_progress: reference,
        success_fraction: f,
        success: !fell && reference > 0.0 && progress >= f * reference,
    }
}
