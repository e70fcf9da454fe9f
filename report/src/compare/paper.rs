//! The compared runs against the paper's own Table 3 and Fig. 11, when
//! they are the paper's runs: a run is one when its name is that of a row
//! of Table 3 and its AV kind, alpha and beta are those Table 1 gives the
//! run (so a run merely named `S6` is not taken for the paper's).
//!
//! Each run's alpha_cont and alpha_2D at R = 1 are those of its window
//! (`window.json`: the mean of the single-snapshot values over the last
//! snapshots, with their scatter, [`crate::run::window`]) when it has one,
//! else its report's (the fit of the snapshots the report averaged, with
//! its jackknife error). The difference from the paper is in units of the
//! combined error: sqrt(ours^2 + paper's^2) for alpha_2D, ours alone for
//! alpha_cont, of which the paper gives no error.

use discdiag_analysis::global::alpha::Form;
use discdiag_analysis::plot::{Figure, Panel, Series, XyPanel, dashed};

use super::Plot;
use super::runs::{at, av_label, number};
use super::tables::RunTable;
use crate::run::window::{TABLE3_R, Window};
use crate::summary::{Summary, Value};
use crate::table1::{self, RUNS, TABLE3, Table3Row};

/// The comparison with the paper's Table 3.
#[derive(Clone, Debug, PartialEq)]
pub struct PaperTable3 {
    /// One row per compared run that is one of Table 3's.
    pub table: RunTable,
    /// Every row of the paper's Table 3 beside ours, as a Markdown table.
    pub markdown: String,
    /// Fig. 11 with the paper's eight points and ours.
    pub figure: Plot,
}

/// Whether `s` is the paper's run of Table 3 row `row`: Table 1's AV kind,
/// alpha and beta.
fn is_papers(s: &Summary, row: &Table3Row) -> bool {
    RUNS.iter().any(|r| {
        r.name == row.name
            && s.run
                .av
                .as_deref()
                .is_some_and(|a| a.eq_ignore_ascii_case(&r.av.to_string()))
            && s.run.alpha == Some(r.alpha)
            && s.run.beta == Some(r.beta)
    })
}

/// Our numbers of one run at R = 1.
struct Ours<'a> {
    index: usize,
    summary: &'a Summary,
    window: Option<&'a Window>,
    paper: &'static Table3Row,
    alpha_cont: Option<Value>,
    alpha_2d: Option<Value>,
}

impl Ours<'_> {
    /// Difference from the paper's alpha_cont in units of our error.
    fn dev_cont(&self) -> Option<f64> {
        let v = self.alpha_cont?;
        (v.err > 0.0).then(|| (v.value - self.paper.alpha_cont) / v.err)
    }

    /// Difference from the paper's alpha_2D in units of the combined error.
    fn dev_2d(&self) -> Option<f64> {
        let v = self.alpha_2d?;
        let e = v.err.hypot(self.paper.alpha_2d_err);
        (e > 0.0).then(|| (v.value - self.paper.alpha_2d) / e)
    }

    /// How the numbers were made.
    fn method(&self) -> String {
        match self.window {
            Some(w) if self.alpha_2d.is_some() => {
                let n = w.snapshots.iter().filter(|s| s.alpha_2d.is_some()).count();
                let (t0, t1) = (
                    w.snapshots.first().map_or(0.0, |s| s.t),
                    w.snapshots.last().map_or(0.0, |s| s.t),
                );
                format!(
                    "mean of {n} single-snapshot fits, t = {t0:.1}-{t1:.1}, {}",
                    model(w.form)
                )
            }
            _ => format!(
                "report's fit of its {} snapshots, t <= {:.1}, {}",
                self.summary.run.snapshots,
                self.summary.run.t_last,
                model(self.summary.alpha_2d_form)
            ),
        }
    }
}

/// The model of an alpha_2D fit, as the table says it.
fn model(form: Form) -> &'static str {
    match form {
        Form::Derived => "TL02 Eq. 11 with the EOS's c_s",
        Form::Paper => "Eq. 15 with c_s0 = H(R0) Ω(R0) of the ρ(z) fit (App. B)",
    }
}

fn value_of(got: super::runs::Got) -> Option<Value> {
    got.ok().map(|(value, err)| Value { value, err })
}

/// Our numbers of every compared run that is one of Table 3's.
fn ours<'a>(runs: &'a [Summary], windows: &[Option<&'a Window>]) -> Vec<Ours<'a>> {
    runs.iter()
        .enumerate()
        .filter_map(|(index, s)| {
            let paper = table1::table3_row(&s.run.name).filter(|row| is_papers(s, row))?;
            let window = windows.get(index).copied().flatten();
            let from_window = window.filter(|w| w.R == TABLE3_R);
            Some(Ours {
                index,
                summary: s,
                window: from_window,
                paper,
                alpha_cont: from_window
                    .and_then(|w| w.alpha_cont)
                    .or_else(|| value_of(at(&s.alpha_cont, TABLE3_R))),
                alpha_2d: from_window
                    .and_then(|w| w.alpha_2d)
                    .or_else(|| value_of(at(&s.alpha_2d, TABLE3_R))),
            })
        })
        .collect()
}

/// The comparison with the paper's Table 3, or `None` when no run is one
/// of the paper's Table 3 runs.
pub fn table3(runs: &[Summary], windows: &[Option<&Window>]) -> Option<PaperTable3> {
    let ours = ours(runs, windows);
    if ours.is_empty() {
        return None;
    }
    let rows: Vec<(usize, &Summary)> = ours.iter().map(|o| (o.index, o.summary)).collect();
    let mut t = RunTable::over(&rows);
    let col = |t: &mut RunTable, name: &str, f: &dyn Fn(&Ours) -> Option<f64>| {
        t.push(name, ours.iter().map(f).collect());
    };
    col(&mut t, "alpha", &|o| o.summary.run.alpha);
    col(&mut t, "beta", &|o| o.summary.run.beta);
    col(&mut t, "R", &|_| Some(TABLE3_R));
    col(&mut t, "paper_alpha_cont", &|o| Some(o.paper.alpha_cont));
    col(&mut t, "alpha_cont", &|o| o.alpha_cont.map(|v| v.value));
    col(&mut t, "alpha_cont_err", &|o| o.alpha_cont.map(|v| v.err));
    col(&mut t, "alpha_cont_dev", &|o| o.dev_cont());
    col(&mut t, "paper_alpha_2d", &|o| Some(o.paper.alpha_2d));
    col(&mut t, "paper_alpha_2d_err", &|o| {
        Some(o.paper.alpha_2d_err)
    });
    col(&mut t, "alpha_2d", &|o| o.alpha_2d.map(|v| v.value));
    col(&mut t, "alpha_2d_err", &|o| o.alpha_2d.map(|v| v.err));
    col(&mut t, "alpha_2d_dev", &|o| o.dev_2d());
    col(&mut t, "window_snapshots", &|o| {
        o.window.map(|w| w.snapshots.len() as f64)
    });
    col(&mut t, "mdot0_msun_yr", &|o| {
        o.summary.mdot0_msun_yr.map(|v| v.value)
    });
    col(&mut t, "alpha_rs_mean", &|o| {
        o.summary.alpha_rs_mean.map(|v| v.value)
    });
    col(&mut t, "simulate_s", &|o| {
        o.window.and_then(|w| w.wall.as_ref()).map(|w| w.simulate_s)
    });
    Some(PaperTable3 {
        table: t,
        markdown: markdown(&ours),
        figure: fig11(&ours),
    })
}

fn fixed(v: Option<f64>, digits: usize) -> String {
    v.map_or("—".into(), |v| format!("{v:.digits$}"))
}

/// A value and its error to four decimals, or to the error's second
/// significant digit when that is finer (an error of 1.5e-5 is not
/// shown as 0.0000).
fn pm(v: Option<Value>) -> String {
    v.map_or("—".into(), |v| {
        let digits = if v.err > 0.0 && v.err.is_finite() {
            (1 - v.err.log10().floor() as i32).clamp(4, 12) as usize
        } else {
            4
        };
        format!("{:.digits$} ± {:.digits$}", v.value, v.err)
    })
}

fn sci(v: Option<Value>) -> String {
    v.map_or("—".into(), |v| format!("{:.2e} ± {:.1e}", v.value, v.err))
}

/// Every row of the paper's Table 3 with ours beside it ("not run" where
/// the comparison has no such run).
fn markdown(ours: &[Ours]) -> String {
    let mut s = String::from(
        "| run | AV, α | N (ours) | α_cont paper | α_cont ours | Δ/σ | α_2D paper | α_2D ours | Δ/σ | ours from | Ṁ₀ ours [M☉/yr] | ⟨α_RS⟩ ours, R ∈ [1, 2.5] | simulation wall |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for row in &TABLE3 {
        let run = RUNS.iter().find(|r| r.name == row.name);
        let av = run.map_or(String::new(), |r| {
            format!("{}, {}", r.av_name(), number(r.alpha))
        });
        let paper_2d = format!("{:.4} ± {:.4}", row.alpha_2d, row.alpha_2d_err);
        match ours.iter().find(|o| o.paper.name == row.name) {
            Some(o) => {
                let wall = o
                    .window
                    .and_then(|w| w.wall.as_ref())
                    .map_or("—".into(), |w| format!("{:.0} s", w.simulate_s));
                s += &format!(
                    "| {} | {av} | {} | {:.4} | {} | {} | {paper_2d} | {} | {} | {} | {} | {} | {wall} |\n",
                    row.name,
                    o.summary.run.n,
                    row.alpha_cont,
                    pm(o.alpha_cont),
                    fixed(o.dev_cont(), 1),
                    pm(o.alpha_2d),
                    fixed(o.dev_2d(), 1),
                    o.method(),
                    sci(o.summary.mdot0_msun_yr),
                    sci(o.summary.alpha_rs_mean),
                );
            }
            None => {
                s += &format!(
                    "| {} | {av} | not run | {:.4} | — | — | {paper_2d} | — | — | — | — | — | — |\n",
                    row.name, row.alpha_cont
                );
            }
        }
    }
    s
}

/// Fig. 11 with the paper's points: alpha_2D against alpha_cont at R = 1,
/// ours (with the error bars of alpha_2D) and the paper's Table 3, one
/// colour per (source, AV kind), log axes, and the dotted identity line.
fn fig11(ours: &[Ours]) -> Plot {
    let mut series = Vec::new();
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    let mut colour = 0;
    for kind in ["mg83", "mu96"] {
        let paper: Vec<(f64, f64, f64)> = TABLE3
            .iter()
            .filter(|row| {
                RUNS.iter()
                    .any(|r| r.name == row.name && r.av.to_string().eq_ignore_ascii_case(kind))
            })
            .map(|row| (row.alpha_cont, row.alpha_2d, row.alpha_2d_err))
            .collect();
        let of_kind: Vec<&Ours> = ours
            .iter()
            .filter(|o| {
                o.summary
                    .run
                    .av
                    .as_deref()
                    .is_some_and(|a| a.eq_ignore_ascii_case(kind))
            })
            .collect();
        let mine: Vec<(f64, f64, f64)> = of_kind
            .iter()
            .filter_map(|o| Some((o.alpha_cont?.value, o.alpha_2d?.value, o.alpha_2d?.err)))
            .filter(|(x, y, _)| *x > 0.0 && *y > 0.0)
            .collect();
        let mut ns: Vec<u64> = of_kind.iter().map(|o| o.summary.run.n).collect();
        ns.dedup();
        let this_work = match ns.as_slice() {
            [n] => format!("this work (N = {n})"),
            _ => "this work".into(),
        };
        for (pts, who) in [(paper, "paper (Table 3)".to_string()), (mine, this_work)] {
            if pts.is_empty() {
                colour += 1;
                continue;
            }
            for (x, y, _) in &pts {
                lo = lo.min(x.min(*y));
                hi = hi.max(x.max(*y));
            }
            series.push(Series {
                label: format!("{who}, {}", av_label(Some(kind))),
                points: pts,
                line: false,
                colour,
            });
            colour += 1;
        }
    }
    let (lo, hi) = (lo / 1.3, hi * 1.3);
    let diagonal: Vec<(f64, f64)> = (0..=60)
        .map(|i| {
            let x = lo * (hi / lo).powf(f64::from(i) / 60.0);
            (x, x)
        })
        .collect();
    series.extend(dashed(&diagonal, "identity α_2D = α_cont", colour));
    let mut p = XyPanel::linear(
        "α_2D against α_cont at R = 1: this work and the paper's Table 3",
        "α_cont at R = 1 (Eqs. 7-8)",
        "α_2D at R = 1 (App. B)",
        series,
    );
    p.log_x = true;
    p.log_y = true;
    Plot {
        stem: "fig11_paper".into(),
        caption: "Fig. 11 against the paper: α_2D against α_cont at R = 1, this work (error bars: the scatter of the single-snapshot fits, or the report's fit error) and the eight points of the paper's Table 3, with the dotted identity line".into(),
        figure: Figure {
            panels: vec![Panel::Xy(p)],
            rows: 1,
            cols: 1,
            size: (900, 700),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_error_is_shown_to_its_second_significant_digit() {
        let v = |value, err| Some(Value { value, err });
        assert_eq!(pm(v(0.031231, 2.4e-5)), "0.031231 ± 0.000024");
        assert_eq!(pm(v(0.0446, 0.0137)), "0.0446 ± 0.0137");
        assert_eq!(pm(v(0.158187, 1.44e-4)), "0.15819 ± 0.00014");
        assert_eq!(pm(v(0.3, 0.0)), "0.3000 ± 0.0000");
        assert_eq!(pm(None), "—");
    }
}
