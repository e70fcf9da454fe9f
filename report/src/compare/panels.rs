//! The one layout of the paper's comparison figures: a headline number of
//! each run against the AV alpha at one resolution (the N most runs have,
//! as the paper's left panels hold its N = 2e5 runs), one series per (AV
//! kind, beta), and against the resolution N on a log axis, one series per
//! (AV kind, alpha, beta). Every comparison figure but Fig. 11 is a stack
//! of such rows.

use std::cmp::Ordering;

use discdiag_analysis::plot::{Figure, Panel, Series, XyPanel};

use super::runs::{Got, av_label, number};
use crate::summary::Summary;

/// A headline number to plot: its axis label and how to read it from a
/// summary.
pub struct Quantity<'a> {
    /// Axis label: the symbol, where it is taken, and its units.
    pub label: String,
    /// Draw the line y = 0 (quantities whose sign matters).
    pub zero_line: bool,
    /// The value and error bar of a run.
    pub get: Box<dyn Fn(&Summary) -> Got + 'a>,
}

impl<'a> Quantity<'a> {
    /// A quantity without a zero line.
    pub fn new(label: impl Into<String>, get: impl Fn(&Summary) -> Got + 'a) -> Self {
        Quantity {
            label: label.into(),
            zero_line: false,
            get: Box::new(get),
        }
    }

    /// The same quantity with the line y = 0 drawn.
    pub fn with_zero_line(mut self) -> Self {
        self.zero_line = true;
        self
    }
}

/// A point: x, y and the error bar of y.
pub type Point = (f64, f64, f64);

/// What a series groups runs by; `None` parts are left out of the label.
#[derive(Clone, Debug, PartialEq)]
pub struct Key {
    /// AV kind, as the summary spells it.
    pub av: Option<String>,
    /// AV alpha (only in the series of the panel against N).
    pub alpha: Option<f64>,
    /// AV beta.
    pub beta: Option<f64>,
}

impl Key {
    /// The legend label, e.g. `MG83, α = 1, β = 5`.
    pub fn label(&self) -> String {
        let mut parts = vec![av_label(self.av.as_deref())];
        if let Some(a) = self.alpha {
            parts.push(format!("α = {}", number(a)));
        }
        if let Some(b) = self.beta {
            parts.push(format!("β = {}", number(b)));
        }
        parts.join(", ")
    }

    fn order(&self, o: &Key) -> Ordering {
        let f = |a: Option<f64>, b: Option<f64>| {
            a.unwrap_or(f64::NEG_INFINITY)
                .total_cmp(&b.unwrap_or(f64::NEG_INFINITY))
        };
        self.av
            .cmp(&o.av)
            .then(f(self.alpha, o.alpha))
            .then(f(self.beta, o.beta))
    }
}

/// Series of points grouped by key, one colour each, sorted by key and,
/// within a series, by x: markers with error bars carrying the legend
/// entry, with `join`, joined by a line of the same colour when there are
/// two points or more.
pub fn grouped(points: Vec<(Key, Point)>, join: bool) -> Vec<Series> {
    let mut groups: Vec<(Key, Vec<Point>)> = Vec::new();
    for (key, p) in points {
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, pts)) => pts.push(p),
            None => groups.push((key, vec![p])),
        }
    }
    groups.sort_by(|a, b| a.0.order(&b.0));
    groups
        .into_iter()
        .enumerate()
        .flat_map(|(colour, (key, mut points))| {
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
            let line = (join && points.len() > 1).then(|| Series {
                label: String::new(),
                points: points.clone(),
                line: true,
                colour,
            });
            line.into_iter().chain([Series {
                label: key.label(),
                points,
                line: false,
                colour,
            }])
        })
        .collect()
}

/// The two panels of `q`: against the AV alpha (runs that record it, at
/// the N most of them have; ties go to the smaller N) and against N. Runs without the value are left out with a note naming
/// `fig`; `None` when no run has it.
fn row(fig: &str, runs: &[Summary], q: &Quantity, notes: &mut Vec<String>) -> Option<[Panel; 2]> {
    let have: Vec<(&Summary, (f64, f64))> = runs
        .iter()
        .filter_map(|s| match (q.get)(s) {
            Ok(v) => Some((s, v)),
            Err(why) => {
                notes.push(format!(
                    "{fig}: run {} left out of {}: {why}",
                    s.run.name, q.label
                ));
                None
            }
        })
        .collect();
    if have.is_empty() {
        notes.push(format!("{fig}: no run has {}, panel row skipped", q.label));
        return None;
    }
    let ns: Vec<u64> = have
        .iter()
        .filter(|(s, _)| s.run.alpha.is_some())
        .map(|(s, _)| s.run.n)
        .collect();
    let n_ref = ns
        .iter()
        .copied()
        .max_by_key(|&n| (ns.iter().filter(|&&m| m == n).count(), std::cmp::Reverse(n)));
    let against_alpha = have
        .iter()
        .filter(|(s, _)| Some(s.run.n) == n_ref)
        .filter_map(|(s, (y, e))| {
            let key = Key {
                av: s.run.av.clone(),
                alpha: None,
                beta: s.run.beta,
            };
            s.run.alpha.map(|a| (key, (a, *y, *e)))
        })
        .collect();
    let against_n = have
        .iter()
        .map(|(s, (y, e))| {
            let key = Key {
                av: s.run.av.clone(),
                alpha: s.run.alpha,
                beta: s.run.beta,
            };
            (key, (s.run.n as f64, *y, *e))
        })
        .collect();
    let title = match n_ref {
        Some(n) => format!("Effect of the AV parameters, N = {n}"),
        None => "Effect of the AV parameters (no run records α)".into(),
    };
    let mut a = XyPanel::linear(&title, "AV α", &q.label, grouped(against_alpha, true));
    let mut n = XyPanel::linear(
        "Effect of resolution",
        "N (particles)",
        &q.label,
        grouped(against_n, true),
    );
    n.log_x = true;
    a.zero_line = q.zero_line;
    n.zero_line = q.zero_line;
    Some([Panel::Xy(a), Panel::Xy(n)])
}

/// A figure of one row of `row` panels per quantity (rows without data
/// left out); `None`, with a note, when no quantity has data.
pub fn figure(
    fig: &str,
    runs: &[Summary],
    quantities: &[Quantity],
    notes: &mut Vec<String>,
) -> Option<Figure> {
    let panels: Vec<Panel> = quantities
        .iter()
        .filter_map(|q| row(fig, runs, q, notes))
        .flatten()
        .collect();
    if panels.is_empty() {
        notes.push(format!("{fig} skipped: no run has any of its numbers"));
        return None;
    }
    let rows = panels.len() / 2;
    Some(Figure {
        panels,
        rows,
        cols: 2,
        size: (1400, 440 * rows as u32),
    })
}
