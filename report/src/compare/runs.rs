//! Reading numbers out of summaries: values with their error bars or the
//! reason they are missing, the fit radii the runs share, and labels.

use crate::summary::{AtRadius, Summary, Value};

/// A value of one run and its error bar, or why the run has none.
pub type Got = std::result::Result<(f64, f64), String>;

/// A number for labels and column names in shortest round-trip form
/// (`1`, `0.1`, `2.5`).
pub fn number(x: f64) -> String {
    x.to_string()
}

/// The AV kind as the paper writes it (`MG83`, `Mu96`).
pub fn av_label(av: Option<&str>) -> String {
    match av {
        Some(k) if k.eq_ignore_ascii_case("mg83") => "MG83".into(),
        Some(k) if k.eq_ignore_ascii_case("mu96") => "Mu96".into(),
        Some(k) => k.to_string(),
        None => "AV unrecorded".into(),
    }
}

/// Whether two fit radii are the same radius (they come from JSON, so
/// equal up to rounding).
pub fn same_radius(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

/// A time-averaged or fitted value with its error bar, or `null`.
pub fn value(v: Option<Value>) -> Got {
    v.map(|v| (v.value, v.err))
        .ok_or_else(|| "null".to_string())
}

/// The entry at radius `r` of a per-radius list.
pub fn entry(list: &[AtRadius], r: f64) -> Option<&AtRadius> {
    list.iter().find(|a| same_radius(a.R, r))
}

/// The value at radius `r` of a per-radius list (a missing error bar is
/// drawn as none), or why there is none.
pub fn at(list: &[AtRadius], r: f64) -> Got {
    let a = entry(list, r).ok_or_else(|| format!("no value at R = {}", number(r)))?;
    match a.value {
        Some(v) => Ok((v, a.err.unwrap_or(0.0))),
        None => Err(match &a.note {
            Some(n) => format!("null at R = {} ({n})", number(r)),
            None => format!("null at R = {}", number(r)),
        }),
    }
}

/// Every radius that some run's `list` has, in increasing order.
pub fn radii<'a>(
    runs: impl IntoIterator<Item = &'a Summary>,
    list: impl Fn(&'a Summary) -> &'a [AtRadius],
) -> Vec<f64> {
    let mut rs: Vec<f64> = Vec::new();
    for a in runs.into_iter().flat_map(|s| list(s).iter()) {
        if !rs.iter().any(|&r| same_radius(r, a.R)) {
            rs.push(a.R);
        }
    }
    rs.sort_by(f64::total_cmp);
    rs
}

/// The radius of Table 3 and Fig. 11: `requested` when given, else R = 1
/// when every run has both alpha_2D and alpha_cont there, else the first
/// such radius; `None` when the runs share none.
pub fn common_radius(runs: &[Summary], requested: Option<f64>) -> Option<f64> {
    if requested.is_some() {
        return requested;
    }
    let everywhere = |r: f64| {
        runs.iter()
            .all(|s| entry(&s.alpha_2d, r).is_some() && entry(&s.alpha_cont, r).is_some())
    };
    let candidates = radii(runs, |s| &s.alpha_2d);
    if everywhere(1.0) {
        return Some(1.0);
    }
    candidates.into_iter().find(|&r| everywhere(r))
}
