//! The headline numbers of a report summary, printed by `report`, `demo`
//! and `reproduce`.

use std::path::Path;

use discdiag_report::Summary;

/// Prints the headline numbers of a summary.
pub fn print(s: &Summary, out: &Path) {
    let v = |x: &Option<discdiag_report::summary::Value>| {
        x.map_or("—".into(), |v| format!("{:.4e} ± {:.1e}", v.value, v.err))
    };
    println!(
        "{}: {} snapshot(s), N = {}, t = {:.4} .. {:.4}",
        s.run.name, s.run.snapshots, s.run.n, s.run.t_first, s.run.t_last
    );
    for a in &s.alpha_2d {
        let x = a
            .value
            .zip(a.err)
            .map_or("—".into(), |(x, e)| format!("{x:.4e} ± {e:.1e}"));
        let flag = a
            .note
            .as_deref()
            .map_or(String::new(), |n| format!(" ({n})"));
        println!("  alpha_2D(R = {}) = {x}{flag}", a.R);
    }
    println!("  mean alpha_2D = {}", v(&s.alpha_2d_mean));
    println!(
        "  alpha_RS = {}, Re_T = {}",
        v(&s.alpha_rs_mean),
        v(&s.re_t)
    );
    println!(
        "  Mdot_0 = {} Msun/yr, D_T/(c_s H) = {}, Ma_f = {}",
        v(&s.mdot0_msun_yr),
        v(&s.d_t_over_csh),
        v(&s.ma_f_mean)
    );
    for n in &s.notes {
        println!("  note: {n}");
    }
    println!(
        "wrote {} files to {} (open {})",
        s.outputs.len() + 1,
        out.display(),
        out.join("index.html").display()
    );
}
