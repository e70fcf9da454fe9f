//! Scatter over time in printed lines: the standard deviation of a
//! statistic over the snapshots, which one snapshot does not have (a
//! printed `± 0` would read as an exact value).

/// `mean ± std` (each formatted already) of a statistic over `n`
/// snapshots; the mean alone for one.
pub fn pm(mean: String, std: String, n: usize) -> String {
    if n > 1 {
        format!("{mean} ± {std}")
    } else {
        mean
    }
}

/// The words ending a line of statistics over `n` snapshots: for one, that
/// its values have no scatter over time.
pub fn note(n: usize) -> &'static str {
    if n > 1 {
        ""
    } else {
        " (one snapshot: no scatter over time)"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_snapshot_prints_no_scatter() {
        assert_eq!(pm("1.0".into(), "0.1".into(), 2), "1.0 ± 0.1");
        assert_eq!(pm("1.0".into(), "0.0".into(), 1), "1.0");
        assert!(note(1).contains("no scatter") && note(3).is_empty());
    }
}
