//! The memory and work budget: these sizes that come from the user are
//! checked against a limit while the input is validated (exit code 2,
//! naming the field or flag, the value and the limit), before anything of
//! that size is allocated. The README lists them under *Limits*.
//! (Wall mesh vertices, `contact.facets` and link counts are not bounded
//! here yet.)
//!
//! | limit | what |
//! |---|---|
//! | [`MAX_SAMPLES`] | samples one run records (`1 + repeat × Σ cycle samples`), checked by `check`, `run`, `compare` and every sweep run |
//! | [`MAX_BACKBONE_POINTS`] | `fk --samples K` × sections |
//! | [`MAX_RUNS`] | runs of a sweep (`--seeds` × variants), and the plan of a `sweep.json` read by `sweep-merge` |

/// Most samples one run records, the initial state included.
pub const MAX_SAMPLES: usize = 200_000;

/// Most backbone points `kresling fk --samples K` prints (K × sections).
pub const MAX_BACKBONE_POINTS: usize = 100_000;

/// Most runs of one sweep (`--seeds` × the product of the `--vary` value
/// counts).
pub const MAX_RUNS: u64 = 1_000_000;

/// `n` with thousands separators (`1,000,000`), for messages.
pub fn thousands(n: u128) -> String {
    let s = n.to_string();
    let mut out = String::with_capacity(s.len() + s.len() / 3);
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::thousands;

    #[test]
    fn thousands_groups_digits() {
        assert_eq!(thousands(0), "0");
        assert_eq!(thousands(999), "999");
        assert_eq!(thousands(1000), "1,000");
        assert_eq!(thousands(250_000), "250,000");
        assert_eq!(
            thousands(18_446_744_073_709_551_616),
            "18,446,744,073,709,551,616"
        );
    }
}
