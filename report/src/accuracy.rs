//! `report --accuracy`: the error of the analysis against its run time.
//! The headline numbers of the last snapshot are measured again at other
//! analysis resolutions — ring points 256/512/1024/2048 (spectral slopes,
//! S and K), the R-(z/H) grid coarse/default/fine (alpha_RS, Re_T, Ma_f,
//! delta), the z bins of the alpha_2D fit 10/20/40 (alpha_2D, Re_eff) — and
//! each is compared with its value at the report's own setting, with the
//! wall time the setting took.

use std::path::Path;
use std::time::Instant;

use discdiag_analysis::Snapshot;
use discdiag_analysis::global::{Diagnostic, Table, reynolds};
use discdiag_analysis::plot::{Figure, Panel, Series, XyPanel};
use serde::Serialize;

use crate::averages::{Averages, Products, averages};
use crate::headlines::summary;
use crate::params::Params;
use crate::progress::Progress;
use crate::series::{self, Global};
use crate::summary::Run;

/// One headline number at one setting.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Row {
    /// What was varied: `ring points`, `R-z grid`, `fit z bins`.
    pub group: String,
    /// The setting (`512`, `15x6`, ...).
    pub setting: String,
    /// Whether this is the report's own setting (the reference).
    pub reference: bool,
    /// Wall seconds of the diagnostics at this setting.
    pub wall_s: f64,
    /// The headline number (see [`crate::summary::Summary::headlines`]).
    pub quantity: String,
    /// Its value at this setting.
    pub value: f64,
    /// Its value at the reference setting.
    pub reference_value: f64,
    /// (value - reference) / |reference|.
    pub change: f64,
}

/// The accuracy table of one snapshot.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Accuracy {
    /// The snapshot measured.
    pub snapshot: String,
    /// One row per setting and headline number.
    pub rows: Vec<Row>,
}

impl Diagnostic for Accuracy {
    fn table(&self) -> Table {
        let r = &self.rows;
        Table::default()
            .str("group", r.iter().map(|x| x.group.clone()).collect())
            .str("setting", r.iter().map(|x| x.setting.clone()).collect())
            .u64(
                "reference",
                r.iter().map(|x| u64::from(x.reference)).collect(),
            )
            .f64("wall_s", r.iter().map(|x| x.wall_s).collect())
            .str("quantity", r.iter().map(|x| x.quantity.clone()).collect())
            .f64("value", r.iter().map(|x| x.value).collect())
            .f64(
                "reference_value",
                r.iter().map(|x| x.reference_value).collect(),
            )
            .f64("change", r.iter().map(|x| x.change).collect())
    }
}

/// What one group varies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Group {
    Ring,
    Grid,
    Fit,
}

impl Group {
    fn name(self) -> &'static str {
        match self {
            Group::Ring => "ring points",
            Group::Grid => "R-z grid",
            Group::Fit => "fit z bins",
        }
    }
}

/// The settings of each group: a label and the parameters.
fn settings(p: &Params) -> Vec<(Group, String, bool, Params)> {
    let mut out = Vec::new();
    // The report's own setting is always one of them: the reference.
    let with_own = |mut v: Vec<usize>, own: usize| {
        if !v.contains(&own) {
            v.push(own);
            v.sort_unstable();
        }
        v
    };
    for n in with_own(vec![256, 512, 1024, 2048], p.ring.points) {
        let mut q = p.clone();
        q.ring.points = n;
        out.push((Group::Ring, n.to_string(), n == p.ring.points, q));
    }
    for (nr, nz) in [
        (p.grid_nr / 2, p.grid_nz / 2),
        (p.grid_nr, p.grid_nz),
        (2 * p.grid_nr, 2 * p.grid_nz),
    ] {
        let mut q = p.clone();
        q.grid_nr = nr.max(1);
        q.grid_nz = nz.max(1);
        let reference = nr == p.grid_nr && nz == p.grid_nz;
        out.push((Group::Grid, format!("{nr}x{nz}"), reference, q));
    }
    for nz in with_own(vec![10, 20, 40], p.fit_nz) {
        let mut q = p.clone();
        q.fit_nz = nz;
        out.push((Group::Fit, nz.to_string(), nz == p.fit_nz, q));
    }
    out
}

/// The headline numbers of the group's diagnostics on `snap` at `q`, and
/// the wall seconds they took.
fn measure(snap: &Snapshot, path: &Path, g: Group, q: &Params) -> (Vec<(String, f64)>, f64) {
    let t = Instant::now();
    let mut notes = Vec::new();
    let mut products = Products::default();
    let mut global = Global::unmeasured(snap, path);
    match g {
        Group::Ring => {
            let (s, l, a) = series::ring_products(snap, q);
            products.spectra = s.ok().map(|s| vec![s]);
            products.lnrho = l.ok().map(|s| vec![s]);
            products.a_theta = a.ok().map(|s| vec![s]);
        }
        Group::Grid => {
            let (f, r) = series::mean_fields(snap, &series::step_frame(snap, q), q);
            products.fields = f.ok().map(|f| vec![f]);
            products.ranges = r.ok().map(|f| vec![f]);
        }
        Group::Fit => {
            (global.alpha, global.fit_failures) = series::fits(q, &series::alpha_samples(snap, q));
            let mach = reynolds::mach_at(snap, &q.fit_radii, &q.reynolds());
            global.reynolds = series::reynolds_of(&mach.map_err(|e| e.to_string()), &global.alpha);
        }
    }
    let avg: Averages = averages(products, q, &mut notes);
    let run = Run {
        name: String::new(),
        n: snap.len() as u64,
        av: None,
        alpha: None,
        beta: None,
        snapshots: 1,
        t_first: snap.meta.time,
        t_last: snap.meta.time,
        format: String::new(),
        skipped: Vec::new(),
    };
    let s = summary(run, &avg, None, None, &global, q, None, notes);
    let wall = t.elapsed().as_secs_f64();
    let wanted: &[&str] = match g {
        Group::Ring => &["slope_", "S_", "K_"],
        Group::Grid => &["alpha_rs", "re_t", "ma_f", "delta_"],
        Group::Fit => &["alpha_2d", "re_eff"],
    };
    let h = s
        .headlines()
        .into_iter()
        .filter(|(n, _)| wanted.iter().any(|w| n.starts_with(w)))
        .collect();
    (h, wall)
}

/// Measures every setting on `snap` (at the parameters `p` of the report).
pub fn accuracy(snap: &Snapshot, path: &Path, p: &Params, progress: &dyn Progress) -> Accuracy {
    let all = settings(p);
    progress.stage("accuracy", all.len() as u64);
    let measured: Vec<_> = all
        .into_iter()
        .map(|(g, label, reference, q)| {
            let (h, wall) = measure(snap, path, g, &q);
            progress.step();
            (g, label, reference, h, wall)
        })
        .collect();
    let mut rows = Vec::new();
    for (g, label, reference, h, wall) in &measured {
        let Some((_, _, _, refs, _)) = measured.iter().find(|m| m.0 == *g && m.2) else {
            continue;
        };
        for (quantity, value) in h {
            let Some(&(_, r)) = refs.iter().find(|(n, _)| n == quantity) else {
                continue;
            };
            if r == 0.0 {
                continue;
            }
            rows.push(Row {
                group: g.name().into(),
                setting: label.clone(),
                reference: *reference,
                wall_s: *wall,
                quantity: quantity.clone(),
                value: *value,
                reference_value: r,
                change: (value - r) / r.abs(),
            });
        }
    }
    Accuracy {
        snapshot: path.display().to_string(),
        rows,
    }
}

/// The error against run time: for each setting, the largest relative
/// change of its group's headline numbers against the wall time it took,
/// one line per group (log-log; the reference setting, change 0, is left
/// out).
pub fn figure(a: &Accuracy) -> Figure {
    let series = [Group::Ring, Group::Grid, Group::Fit]
        .iter()
        .enumerate()
        .map(|(i, g)| {
            let mut pts: Vec<(f64, f64, f64)> = Vec::new();
            for r in a
                .rows
                .iter()
                .filter(|r| r.group == g.name() && !r.reference)
            {
                match pts.iter_mut().find(|p| p.0 == r.wall_s) {
                    Some(p) => p.1 = p.1.max(r.change.abs()),
                    None => pts.push((r.wall_s, r.change.abs(), 0.0)),
                }
            }
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            Series {
                label: g.name().into(),
                points: pts,
                line: false,
                colour: i,
            }
        })
        .collect();
    Figure {
        panels: vec![Panel::Xy(XyPanel {
            title: "analysis error against run time (last snapshot)".into(),
            x_desc: "wall time of the setting [s]".into(),
            y_desc: "largest |relative change| of a headline number".into(),
            log_x: true,
            log_y: true,
            zero_line: false,
            x_marks: Vec::new(),
            series,
        })],
        rows: 1,
        cols: 1,
        size: (800, 600),
    }
}
