//! The paper's simulations as data: Table 1 (the 27 runs S1-S27 with their
//! artificial viscosity and particle number), Table 2 (the five sets A-E
//! they are grouped in), Table 3 (alpha_cont and alpha_2D at R = 1 of the
//! eight runs with beta = 0 of Fig. 11), and the scales at which
//! `discdiag reproduce` runs them.
//!
//! Every run is the reference disc of Sect. 2.2; runs differ only in the AV
//! kind, its alpha and beta, and N. The paper follows each disc to t = 100
//! code units (15.9 orbits at R = 1, Sect. 2.2). The [`Scale::Small`] scale
//! divides every N by [`SMALL_DIVISOR`] (so the ratios between runs, and the
//! factor 20 in N that set D spans, are kept) and stops after
//! [`SMALL_ORBITS`] orbits at R = 1; [`Scale::Medium`] runs N /
//! [`SMALL_DIVISOR`] to [`MEDIUM_TMAX`], and [`Scale::Ci`] is a test's size.
//! Every scale writes [`SNAPSHOTS_PER_ORBIT`] snapshots per orbit.

use std::f64::consts::TAU;
use std::fmt;
use std::str::FromStr;

use discdiag_sim::viscosity::AvKind;
use discdiag_sim::viscosity::AvKind::{Mg83, Mu96};

use crate::error::{Error, Result};

/// One simulation of Table 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperRun {
    /// Name, `S1` to `S27`.
    pub name: &'static str,
    /// AV alpha.
    pub alpha: f64,
    /// AV beta (0 for every Mu96 run).
    pub beta: f64,
    /// SPH particles of the disc in the paper.
    pub n: usize,
    /// AV kind: MG83 (Eqs. 4-5) or Mu96 (Eq. 6).
    pub av: AvKind,
    /// The sets of Table 2 the run belongs to, as in Table 1's last column
    /// (`"A,C"`).
    pub sets: &'static str,
}

impl PaperRun {
    /// The AV kind as Table 1 writes it (`MG83`, `Mu96`).
    pub fn av_name(&self) -> &'static str {
        match self.av {
            AvKind::Mg83 => "MG83",
            AvKind::Mu96 => "Mu96",
        }
    }

    /// Whether the run belongs to the set `s` of Table 2
    /// (case-insensitive).
    pub fn in_set(&self, s: char) -> bool {
        let s = s.to_ascii_uppercase();
        self.sets.split(',').any(|x| x.chars().eq([s]))
    }

    /// The particle number of the run with N divided by `divisor` (at
    /// least 1), rounded down.
    pub fn n_over(&self, divisor: usize) -> usize {
        self.n / divisor.max(1)
    }
}

const fn run(
    name: &'static str,
    alpha: f64,
    beta: f64,
    n: usize,
    av: AvKind,
    sets: &'static str,
) -> PaperRun {
    PaperRun {
        name,
        alpha,
        beta,
        n,
        av,
        sets,
    }
}

/// Table 1 of Arena & Gonzalez 2013: every simulation of the paper, in its
/// order.
pub const RUNS: [PaperRun; 27] = [
    run("S1", 0.1, 0.0, 200_000, Mg83, "A,C"),
    run("S2", 0.1, 0.2, 200_000, Mg83, "A"),
    run("S3", 0.1, 0.5, 200_000, Mg83, "A"),
    run("S4", 0.1, 2.0, 200_000, Mg83, "A"),
    run("S5", 0.1, 10.0, 200_000, Mg83, "A"),
    run("S6", 1.0, 0.0, 200_000, Mg83, "A,C"),
    run("S7", 1.0, 2.0, 200_000, Mg83, "A,D"),
    run("S8", 1.0, 5.0, 200_000, Mg83, "A,D"),
    run("S9", 1.0, 10.0, 200_000, Mg83, "A"),
    run("S10", 2.0, 0.0, 200_000, Mg83, "A,E"),
    run("S11", 2.0, 4.0, 200_000, Mg83, "A"),
    run("S12", 2.0, 10.0, 200_000, Mg83, "A"),
    run("S13", 5.0, 0.0, 200_000, Mg83, "A"),
    run("S14", 5.0, 2.0, 200_000, Mg83, "A"),
    run("S15", 5.0, 10.0, 200_000, Mg83, "A"),
    run("S16", 0.1, 0.0, 200_000, Mu96, "B,C"),
    run("S17", 1.0, 0.0, 200_000, Mu96, "B,C,D"),
    run("S18", 2.0, 0.0, 200_000, Mu96, "B"),
    run("S19", 1.0, 2.0, 50_000, Mg83, "D"),
    run("S20", 1.0, 2.0, 1_000_000, Mg83, "D,C"),
    run("S21", 1.0, 5.0, 50_000, Mg83, "D"),
    run("S22", 1.0, 5.0, 100_000, Mg83, "D"),
    run("S23", 1.0, 5.0, 500_000, Mg83, "D"),
    run("S24", 1.0, 5.0, 1_000_000, Mg83, "D"),
    run("S25", 1.0, 0.0, 1_000_000, Mu96, "D,C,E"),
    run("S26", 5.0, 0.0, 1_000_000, Mu96, "E"),
    run("S27", 5.0, 0.0, 200_000, Mu96, "E"),
];

/// Table 2 of the paper: each set and what it studies.
pub const SETS: [(char, &str); 5] = [
    ('A', "changing α and β in MG83 artificial viscosity"),
    ('B', "changing α in Mu96 artificial viscosity"),
    ('C', "changing the artificial viscosity model (MG83, Mu96)"),
    ('D', "changing N"),
    ('E', "testing the α_cont-α relations (Eqs. 7 and 8)"),
];

/// The description of set `s` in Table 2 (case-insensitive), when there is
/// such a set.
pub fn describe(s: char) -> Option<&'static str> {
    let s = s.to_ascii_uppercase();
    SETS.iter().find(|(c, _)| *c == s).map(|(_, d)| *d)
}

/// The runs of set `s` of Table 2 (case-insensitive), in Table 1's order;
/// an unknown set is an error naming the sets there are.
pub fn set(s: char) -> Result<Vec<&'static PaperRun>> {
    if describe(s).is_none() {
        return Err(unknown_set(&s.to_string()));
    }
    Ok(RUNS.iter().filter(|r| r.in_set(s)).collect())
}

fn unknown_set(s: &str) -> Error {
    Error::Request(format!(
        "unknown simulation set '{s}': Table 2 of the paper has sets A, B, C, D and E, and `table3` is the six N = 2e5 runs of Table 3"
    ))
}

/// One row of Table 3 of the paper: alpha_cont (Eqs. 7-8) and alpha_2D
/// (App. B) with the error of its fit, both at R = 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Table3Row {
    /// The run, as in Table 1.
    pub name: &'static str,
    /// alpha_cont at R = 1 (the paper gives no error).
    pub alpha_cont: f64,
    /// alpha_2D at R = 1.
    pub alpha_2d: f64,
    /// The error of alpha_2D "produced by the fitting procedure".
    pub alpha_2d_err: f64,
}

const fn t3(name: &'static str, alpha_cont: f64, alpha_2d: f64, alpha_2d_err: f64) -> Table3Row {
    Table3Row {
        name,
        alpha_cont,
        alpha_2d,
        alpha_2d_err,
    }
}

/// Table 3 of Arena & Gonzalez 2013 (MNRAS 433, 98), as printed: the
/// eight points of its Fig. 11.
pub const TABLE3: [Table3Row; 8] = [
    t3("S6", 0.0301, 0.0490, 0.0063),
    t3("S10", 0.0597, 0.0668, 0.0040),
    t3("S13", 0.1476, 0.1453, 0.0023),
    t3("S17", 0.0601, 0.0759, 0.0043),
    t3("S18", 0.1204, 0.1249, 0.0033),
    t3("S27", 0.3009, 0.2949, 0.0075),
    t3("S25", 0.0372, 0.0500, 0.0013),
    t3("S26", 0.1852, 0.1776, 0.0009),
];

/// The row of Table 3 of the run `name`, when the table has it.
pub fn table3_row(name: &str) -> Option<&'static Table3Row> {
    TABLE3.iter().find(|r| r.name == name)
}

/// The runs of Table 3 with N = 2e5 (S25 and S26 have N = 1e6), the set
/// `table3` of `discdiag reproduce`.
pub fn table3_runs() -> Vec<&'static PaperRun> {
    RUNS.iter()
        .filter(|r| r.n == 200_000 && table3_row(r.name).is_some())
        .collect()
}

/// A set of the paper's runs that `discdiag reproduce` runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SetName {
    /// A set of Table 2 (upper case).
    Table2(char),
    /// The runs of Table 3 with N = 2e5 ([`table3_runs`]).
    Table3,
}

impl SetName {
    /// The runs of the set, in Table 1's order.
    pub fn runs(self) -> Vec<&'static PaperRun> {
        match self {
            SetName::Table2(c) => RUNS.iter().filter(|r| r.in_set(c)).collect(),
            SetName::Table3 => table3_runs(),
        }
    }

    /// What the set is for.
    pub fn describe(self) -> &'static str {
        match self {
            SetName::Table2(c) => describe(c).unwrap_or_default(),
            SetName::Table3 => "α_2D against α_cont at R = 1 (Table 3, Fig. 11), the N = 2e5 runs",
        }
    }

    /// The default output directory's name: `set_<S>` or `table3`.
    pub fn dir_name(self) -> String {
        match self {
            SetName::Table2(c) => format!("set_{c}"),
            SetName::Table3 => "table3".into(),
        }
    }
}

impl FromStr for SetName {
    type Err = Error;
    fn from_str(s: &str) -> Result<SetName> {
        if s.eq_ignore_ascii_case("table3") {
            return Ok(SetName::Table3);
        }
        let mut chars = s.chars();
        match (chars.next(), chars.next()) {
            (Some(c), None) if describe(c).is_some() => Ok(SetName::Table2(c.to_ascii_uppercase())),
            _ => Err(unknown_set(s)),
        }
    }
}

impl fmt::Display for SetName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SetName::Table2(c) => write!(f, "{c}"),
            SetName::Table3 => f.write_str("table3"),
        }
    }
}

/// The divisor of N at the small scale: a 2e5-particle run of the paper
/// becomes the 2e4-particle disc of `discdiag demo` (about 45 s for
/// [`SMALL_ORBITS`] orbits on 2 cores), and set D spans 5e3 to 1e5.
pub const SMALL_DIVISOR: usize = 10;

/// Length of a small-scale run, in orbits at R = 1 (the paper's is 15.9).
pub const SMALL_ORBITS: f64 = 3.0;

/// The paper's end time, code units (Sect. 2.2: 15.9 orbits at R = 1).
pub const PAPER_TMAX: f64 = 100.0;

/// End time of a medium-scale run, code units (4.8 orbits at R = 1).
pub const MEDIUM_TMAX: f64 = 30.0;

/// The divisor of N at the CI scale: the 2e5-particle runs have 2000.
pub const CI_DIVISOR: usize = 100;

/// Length of a CI-scale run, in orbits at R = 1: snapshots at t = 0 and
/// two more, a quarter orbit apart.
pub const CI_ORBITS: f64 = 0.5;

/// Snapshots per orbit at R = 1, at every scale.
pub const SNAPSHOTS_PER_ORBIT: u32 = 4;

/// How large the reproduced runs are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scale {
    /// Table 1's N divided by [`SMALL_DIVISOR`], run for [`SMALL_ORBITS`]
    /// orbits at R = 1: minutes per set of 2e5-particle runs on 2 cores
    /// instead of hours to days; resolution (h ∝ N^-1/3) is coarser by
    /// 10^1/3 = 2.15 and the time averages cover 3 orbits instead of 15.9.
    Small,
    /// Table 1's N divided by [`SMALL_DIVISOR`] to t = [`MEDIUM_TMAX`]:
    /// a first look at the set in under an hour on 2 cores, with a window
    /// of the last snapshots as long as the paper-scale one.
    Medium,
    /// Table 1's N to the paper's t = 100 ([`PAPER_TMAX`]).
    Paper,
    /// Table 1's N divided by [`CI_DIVISOR`] for [`CI_ORBITS`] orbits: a
    /// set end to end in a test, its numbers meaningless.
    Ci,
}

impl Scale {
    /// The divisor of every run's N.
    pub fn divisor(self) -> usize {
        match self {
            Scale::Small | Scale::Medium => SMALL_DIVISOR,
            Scale::Paper => 1,
            Scale::Ci => CI_DIVISOR,
        }
    }

    /// The end time of every run, code units.
    pub fn tmax(self) -> f64 {
        match self {
            Scale::Small => TAU * SMALL_ORBITS,
            Scale::Medium => MEDIUM_TMAX,
            Scale::Paper => PAPER_TMAX,
            Scale::Ci => TAU * CI_ORBITS,
        }
    }
}

/// The time between snapshots, code units ([`SNAPSHOTS_PER_ORBIT`] per
/// orbit at R = 1).
pub fn dt_out() -> f64 {
    TAU / f64::from(SNAPSHOTS_PER_ORBIT)
}

impl FromStr for Scale {
    type Err = Error;
    fn from_str(s: &str) -> Result<Scale> {
        match s.to_ascii_lowercase().as_str() {
            "small" => Ok(Scale::Small),
            "medium" => Ok(Scale::Medium),
            "paper" => Ok(Scale::Paper),
            "ci" => Ok(Scale::Ci),
            _ => Err(Error::Request(format!(
                "unknown scale {s:?} (expected \"small\", \"medium\", \"paper\" or \"ci\")"
            ))),
        }
    }
}

impl fmt::Display for Scale {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Scale::Small => "small",
            Scale::Medium => "medium",
            Scale::Paper => "paper",
            Scale::Ci => "ci",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(s: char) -> Vec<&'static str> {
        set(s).unwrap().iter().map(|r| r.name).collect()
    }

    #[test]
    fn table1_has_27_runs_named_in_order() {
        assert_eq!(RUNS.len(), 27);
        for (i, r) in RUNS.iter().enumerate() {
            assert_eq!(r.name, format!("S{}", i + 1));
            assert!(
                r.sets
                    .split(',')
                    .all(|s| describe(s.chars().next().unwrap()).is_some())
            );
            // Mu96 has no beta term (Eq. 6).
            assert!(r.av == Mg83 || r.beta == 0.0, "{}", r.name);
        }
    }

    #[test]
    fn set_memberships_match_the_paper() {
        let a: Vec<String> = (1..=15).map(|i| format!("S{i}")).collect();
        assert_eq!(names('A'), a);
        assert_eq!(names('B'), ["S16", "S17", "S18"]);
        assert_eq!(names('C'), ["S1", "S6", "S16", "S17", "S20", "S25"]);
        assert_eq!(
            names('D'),
            [
                "S7", "S8", "S17", "S19", "S20", "S21", "S22", "S23", "S24", "S25"
            ]
        );
        assert_eq!(names('E'), ["S10", "S25", "S26", "S27"]);
        assert_eq!(names('e'), names('E'));
        let memberships: usize = SETS.iter().map(|(s, _)| names(*s).len()).sum();
        let listed: usize = RUNS.iter().map(|r| r.sets.split(',').count()).sum();
        assert_eq!(memberships, listed);
    }

    #[test]
    fn runs_have_the_papers_parameters() {
        let get = |name: &str| RUNS.iter().find(|r| r.name == name).unwrap();
        assert_eq!(get("S20").n, 1_000_000);
        assert_eq!(get("S19").n, 50_000);
        assert_eq!(get("S23").n, 500_000);
        let s17 = get("S17");
        assert_eq!((s17.av, s17.alpha, s17.beta), (Mu96, 1.0, 0.0));
        assert_eq!(s17.av_name(), "Mu96");
        let s5 = get("S5");
        assert_eq!((s5.av, s5.alpha, s5.beta), (Mg83, 0.1, 10.0));
        assert_eq!(s5.av_name(), "MG83");
    }

    #[test]
    fn unknown_set_is_a_clear_error() {
        let e = set('F').unwrap_err().to_string();
        assert!(e.contains("'F'") && e.contains("A, B, C, D and E"), "{e}");
        assert!(describe('F').is_none());
    }

    #[test]
    fn small_scale_divides_n_by_ten_and_keeps_the_ratios() {
        assert_eq!(Scale::Small.divisor(), SMALL_DIVISOR);
        assert_eq!(Scale::Paper.divisor(), 1);
        for r in &RUNS {
            assert_eq!(r.n_over(Scale::Small.divisor()) * SMALL_DIVISOR, r.n);
            assert_eq!(r.n_over(Scale::Paper.divisor()), r.n);
        }
        let d: Vec<usize> = set('D')
            .unwrap()
            .iter()
            .map(|r| r.n_over(Scale::Small.divisor()))
            .collect();
        assert_eq!(d.iter().min(), Some(&5_000));
        assert_eq!(d.iter().max(), Some(&100_000));
        assert_eq!(RUNS[0].n_over(0), RUNS[0].n);
    }

    #[test]
    fn table3_set_is_the_six_beta_zero_runs_of_n_2e5() {
        let set: SetName = "Table3".parse().unwrap();
        let runs = set.runs();
        let names: Vec<&str> = runs.iter().map(|r| r.name).collect();
        assert_eq!(names, ["S6", "S10", "S13", "S17", "S18", "S27"]);
        let kinds: Vec<(AvKind, f64)> = runs.iter().map(|r| (r.av, r.alpha)).collect();
        assert_eq!(
            kinds,
            [
                (Mg83, 1.0),
                (Mg83, 2.0),
                (Mg83, 5.0),
                (Mu96, 1.0),
                (Mu96, 2.0),
                (Mu96, 5.0)
            ]
        );
        assert!(runs.iter().all(|r| r.beta == 0.0 && r.n == 200_000));
        // Fig. 11's other two points are the N = 1e6 runs.
        let rest: Vec<&str> = TABLE3
            .iter()
            .filter(|t| !names.contains(&t.name))
            .map(|t| t.name)
            .collect();
        assert_eq!(rest, ["S25", "S26"]);
        assert_eq!("e".parse::<SetName>().unwrap(), SetName::Table2('E'));
        assert_eq!(SetName::Table2('E').runs(), set_runs('E'));
        let e = "F".parse::<SetName>().unwrap_err().to_string();
        assert!(e.contains("'F'") && e.contains("A, B, C, D and E"), "{e}");
        assert!("AB".parse::<SetName>().is_err());
    }

    fn set_runs(s: char) -> Vec<&'static PaperRun> {
        set(s).unwrap()
    }

    #[test]
    fn run_length_and_cadence() {
        assert!((Scale::Small.tmax() / TAU - SMALL_ORBITS).abs() < 1e-12);
        assert_eq!(Scale::Paper.tmax(), 100.0);
        assert!((Scale::Paper.tmax() / TAU - 15.9).abs() < 0.02);
        assert!((dt_out() - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert_eq!("Paper".parse::<Scale>().unwrap(), Scale::Paper);
        assert_eq!(Scale::Small.to_string(), "small");
        assert!("huge".parse::<Scale>().is_err());
        assert_eq!(Scale::Medium.tmax(), 30.0);
        assert_eq!(Scale::Medium.divisor(), 10);
        assert_eq!(Scale::Ci.divisor(), 100);
        assert!((Scale::Ci.tmax() - 0.5 * TAU).abs() < 1e-12);
    }
}
