//! Helpers shared by the end-to-end tests of the `discdiag` binary.
// Each test file uses its own subset of these helpers.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

/// A file of the repository's `fixtures/`.
pub fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(rel)
}

/// Runs the binary.
pub fn discdiag(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_discdiag"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// Asserts a successful run and returns its standard output.
pub fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Asserts a failed run: exit code 2 and one stderr line, starting with
/// `error: `, that contains `needle`; returns the line.
pub fn assert_clear_error(out: &Output, needle: &str) -> String {
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(err.lines().count(), 1, "not one line: {err}");
    assert!(err.starts_with("error: ") && err.contains(needle), "{err}");
    err
}

/// A CSV file of numbers: the header and the rows.
pub fn csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (head, rows)
}

/// A JSON file.
pub fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// A CSV file split into its numeric columns (header and rows) and its
/// label columns (the run names and AV kinds of the compare tables), by
/// name.
/// A CSV file split by [`labelled_csv`].
pub struct Csv {
    /// Names of the numeric columns.
    pub head: Vec<String>,
    /// Rows of the numeric columns.
    pub rows: Vec<Vec<f64>>,
    /// The label columns by name.
    pub labels: BTreeMap<String, Vec<String>>,
}

pub fn labelled_csv(path: &Path) -> Csv {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let cells: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let numeric: Vec<bool> = (0..head.len())
        .map(|j| cells.iter().all(|r| r[j].parse::<f64>().is_ok()))
        .collect();
    let labels = (0..head.len())
        .filter(|&j| !numeric[j])
        .map(|j| {
            (
                head[j].to_string(),
                cells.iter().map(|r| r[j].to_string()).collect(),
            )
        })
        .collect();
    let keep = |j: &usize| numeric[*j];
    let names = (0..head.len())
        .filter(keep)
        .map(|j| head[j].to_string())
        .collect();
    let rows = cells
        .iter()
        .map(|r| {
            (0..head.len())
                .filter(keep)
                .map(|j| r[j].parse().unwrap())
                .collect()
        })
        .collect();
    Csv {
        head: names,
        rows,
        labels,
    }
}
