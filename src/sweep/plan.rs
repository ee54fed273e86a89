//! The run list of a sweep: seeds × varied values, each run with a stable
//! index, and the `--shard K/N` slices.
//!
//! Run `i` has seed number `i / V` and variant `i % V` (V variants), so
//! the runs go seed by seed over every variant: a sweep stopped early has
//! every variant with about the same number of seeds. A variant's values
//! count in mixed radix with the last `--vary` fastest. Shard `K/N` holds
//! the runs with `i mod N = K − 1`, whatever the number of jobs.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::spec::Vary;
use crate::config::limits::{MAX_RUNS, thousands};

/// The seeds of a sweep: `first, first + 1, …, first + count − 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Seeds {
    /// First seed.
    pub first: u64,
    /// How many.
    pub count: u64,
}

/// Everything that defines a sweep's runs. Two sweeps with equal plans
/// (apart from the scene file's spelling) produce the same rows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Scene name.
    pub scene: String,
    /// The scene file as given.
    pub scene_file: String,
    /// FNV-1a 64 of the scene and robot model files' bytes (hex): a scene
    /// edited between shards or before `--resume` is caught.
    pub inputs_hash: String,
    /// Contact model override (`analytic` / `physics`), or the scene's.
    pub contact: String,
    /// Seeds.
    pub seeds: Seeds,
    /// Varied fields, in flag order.
    pub vary: Vec<Vary>,
}

/// One run of the plan.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Stable index in `0..plan.runs()`.
    pub index: u64,
    /// Seed.
    pub seed: u64,
    /// Variant number in `0..plan.variants()`.
    pub variant: u64,
    /// One value per varied field.
    pub values: Vec<f64>,
}

impl Plan {
    /// Number of variants (1 without `--vary`), saturating at `u64::MAX`
    /// (a plan that [`Self::problem`] accepts never gets there).
    pub fn variants(&self) -> u64 {
        self.vary
            .iter()
            .fold(1u64, |n, v| n.saturating_mul(v.values.len() as u64))
    }

    /// Number of runs, saturating at `u64::MAX` like [`Self::variants`].
    pub fn runs(&self) -> u64 {
        self.variants().saturating_mul(self.seeds.count)
    }

    /// What makes this plan unusable, if anything: a `--vary` without
    /// values, no seeds, or more than [`MAX_RUNS`] runs (counted without
    /// overflow).
    pub fn problem(&self) -> Option<String> {
        if let Some(v) = self.vary.iter().find(|v| v.values.is_empty()) {
            return Some(format!(
                "--vary {}: has no values (a varied field needs at least one)",
                v.field
            ));
        }
        if self.seeds.count == 0 {
            return Some("--seeds 0: must be at least 1".into());
        }
        let mut runs: u128 = self.seeds.count as u128;
        for v in &self.vary {
            runs = runs.saturating_mul(v.values.len() as u128);
        }
        (runs > MAX_RUNS as u128).then(|| {
            let counts: Vec<String> = self
                .vary
                .iter()
                .map(|v| format!("{} ({} values)", v.field, v.values.len()))
                .collect();
            format!(
                "--seeds {} × --vary {}: {} runs, over the limit of {} runs per sweep",
                self.seeds.count,
                if counts.is_empty() {
                    "(none)".to_string()
                } else {
                    counts.join(" × ")
                },
                thousands(runs),
                thousands(MAX_RUNS as u128)
            )
        })
    }

    /// The values of variant `v`.
    pub fn variant_values(&self, mut v: u64) -> Vec<f64> {
        let mut out = vec![0.0; self.vary.len()];
        for (slot, vary) in out.iter_mut().zip(&self.vary).rev() {
            let n = vary.values.len() as u64;
            *slot = vary.values[(v % n) as usize];
            v /= n;
        }
        out
    }

    /// Run `index`.
    pub fn run(&self, index: u64) -> RunSpec {
        let variants = self.variants();
        let variant = index % variants;
        RunSpec {
            index,
            seed: self.seeds.first + index / variants,
            variant,
            values: self.variant_values(variant),
        }
    }

    /// Same sweep: equal apart from the spelling of the scene file path.
    pub fn same_sweep(&self, other: &Plan) -> bool {
        Plan {
            scene_file: String::new(),
            ..self.clone()
        } == Plan {
            scene_file: String::new(),
            ..other.clone()
        }
    }

    /// Runs of a shard (all runs without one), in index order.
    pub fn shard_runs(&self, shard: Option<Shard>) -> impl Iterator<Item = u64> {
        let s = shard.unwrap_or(Shard { k: 1, n: 1 });
        (s.k - 1..self.runs()).step_by(s.n as usize)
    }

    /// Number of runs in a shard.
    pub fn shard_len(&self, shard: Option<Shard>) -> u64 {
        let s = shard.unwrap_or(Shard { k: 1, n: 1 });
        let n = self.runs();
        if n < s.k { 0 } else { (n - s.k) / s.n + 1 }
    }
}

/// `--shard K/N`: the K-th of N slices (1 ≤ K ≤ N).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// Slice number, from 1.
    pub k: u64,
    /// Number of slices.
    pub n: u64,
}

impl Shard {
    /// Whether run `index` is in this shard.
    pub fn holds(&self, index: u64) -> bool {
        index % self.n == self.k - 1
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

impl FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || format!("--shard {s:?}: expected K/N with 1 ≤ K ≤ N, e.g. 2/8");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let k: u64 = k.trim().parse().map_err(|_| bad())?;
        let n: u64 = n.trim().parse().map_err(|_| bad())?;
        if k == 0 || n == 0 || k > n || n > u32::MAX as u64 {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }
}

/// FNV-1a, 64 bits: a stable fingerprint of input files.
pub fn fnv1a64(parts: &[&[u8]]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in parts {
        for b in *p {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
        // separate the parts
        h ^= 0xff;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(count: u64, vary: Vec<Vec<f64>>) -> Plan {
        Plan {
            scene: "s".into(),
            scene_file: "s.toml".into(),
            inputs_hash: String::new(),
            contact: "analytic".into(),
            seeds: Seeds { first: 10, count },
            vary: vary
                .into_iter()
                .enumerate()
                .map(|(i, values)| Vary {
                    field: format!("f{i}"),
                    values,
                    integer: false,
                })
                .collect(),
        }
    }

    #[test]
    fn indices_cover_seeds_times_variants() {
        let p = plan(3, vec![vec![1.0, 2.0], vec![5.0, 6.0, 7.0]]);
        assert_eq!(p.variants(), 6);
        assert_eq!(p.runs(), 18);
        let r = p.run(0);
        assert_eq!((r.seed, r.values.clone()), (10, vec![1.0, 5.0]));
        let r = p.run(1);
        assert_eq!((r.seed, r.values.clone()), (10, vec![1.0, 6.0]));
        let r = p.run(5);
        assert_eq!((r.seed, r.values.clone()), (10, vec![2.0, 7.0]));
        let r = p.run(6);
        assert_eq!((r.seed, r.values.clone()), (11, vec![1.0, 5.0]));
        let mut seen = std::collections::BTreeSet::new();
        for i in 0..p.runs() {
            let r = p.run(i);
            assert!(seen.insert((r.seed, r.variant)));
        }
        assert_eq!(plan(4, vec![]).runs(), 4);
        assert_eq!(plan(4, vec![]).run(3).seed, 13);
    }

    #[test]
    fn shards_partition_the_runs() {
        let p = plan(7, vec![vec![1.0, 2.0]]);
        let mut all: Vec<u64> = Vec::new();
        for k in 1..=3 {
            let s = Shard { k, n: 3 };
            let runs: Vec<u64> = p.shard_runs(Some(s)).collect();
            assert_eq!(runs.len() as u64, p.shard_len(Some(s)));
            assert!(runs.iter().all(|i| s.holds(*i)));
            all.extend(runs);
        }
        all.sort();
        assert_eq!(all, (0..14).collect::<Vec<_>>());
        let s = Shard { k: 5, n: 5 };
        assert_eq!(plan(1, vec![]).shard_len(Some(s)), 0);
        assert_eq!(plan(1, vec![]).shard_runs(Some(s)).count(), 0);
        assert!("0/3".parse::<Shard>().is_err());
        assert!("4/3".parse::<Shard>().is_err());
        assert_eq!("2/3".parse::<Shard>(), Ok(Shard { k: 2, n: 3 }));
    }
}
