//! The error against run time of the scenes with a known answer: the sod
//! tube against the exact isothermal Riemann solution and the viscous ring
//! against the continuum-limit viscosity (Eq. 7), at several resolutions.

use std::path::Path;
use std::time::Instant;

use discdiag_analysis::plot::{self, Figure, Panel, Series, XyPanel};
use discdiag_sim::Simulation;
use discdiag_sim::scene::SceneKind;
use discdiag_sim::scene::ring::measure_viscosity;
use discdiag_sim::scene::sod::l1_density_error;

use super::simulate::{Request, write_text};
use crate::error::{Error, Result};
use crate::progress::Progress;

/// The table of a convergence study, by which a replacing study knows an
/// earlier one.
pub const FILE: &str = "convergence.csv";

/// The scenes with a known answer, against which a study measures the
/// error.
#[derive(Clone, Copy, Debug)]
pub enum Known {
    /// The isothermal shock tube.
    Sod,
    /// The viscous ring.
    Ring,
}

impl Known {
    /// The known answer of `scene`, or why it has none.
    pub fn of(scene: SceneKind) -> Result<Known> {
        match scene {
            SceneKind::Sod => Ok(Known::Sod),
            SceneKind::Ring => Ok(Known::Ring),
            SceneKind::Disc => Err(Error::Request(
                "--convergence is for the sod and ring scenes, which have a known answer".into(),
            )),
        }
    }
}

/// Error against run time over several resolutions, into `dir`: the table
/// [`FILE`] and its figure (PNG and SVG); each resolution is noted on
/// `progress` as it ends.
pub fn study(r: &Request, scene: Known, dir: &Path, progress: &dyn Progress) -> Result<()> {
    let mut lines = Vec::new();
    let mut points = Vec::new();
    let (header, y_desc) = match scene {
        Known::Sod => {
            for n in
                r.n.map_or(vec![420, 840, 1680, 3360], |n| vec![n / 4, n / 2, n])
            {
                let p = r.sod(Some(n))?;
                let start = Instant::now();
                let mut sim = Simulation::new(p.build()?)?;
                sim.advance_to(r.tmax(), |_| {})?;
                let wall = start.elapsed().as_secs_f64();
                // Away from the free ends of the tube, whose disturbances travel at c_s.
                let l1 = l1_density_error(sim.state(), &p.exact()?, -0.3, 0.4)?;
                progress.note(&format!(
                    "sod: N = {:6}  {wall:8.2} s  L1 = {l1:.4}",
                    sim.state().particles.len()
                ));
                lines.push(format!("{},{wall:.3},{l1}", sim.state().particles.len()));
                points.push((wall, l1, 0.0));
            }
            ("n,wall_s,l1", "L1 density error")
        }
        Known::Ring => {
            for n in
                r.n.map_or(vec![4000, 8000, 16000], |n| vec![n / 4, n / 2, n])
            {
                let p = r.ring(Some(n))?;
                let start = Instant::now();
                let mut sim = Simulation::new(p.build()?)?;
                sim.advance_to(r.dt_out(), |_| {})?;
                let first = sim.state().clone();
                sim.advance_to(r.tmax(), |_| {})?;
                let wall = start.elapsed().as_secs_f64();
                let m = measure_viscosity(&first, sim.state(), p.r0)?;
                let err = (m.nu_measured / m.nu_predicted - 1.0).abs();
                progress.note(&format!(
                    "ring: N = {n:6}  {wall:8.2} s  nu = {:.3e}  nu_pred = {:.3e}  |nu/nu_pred - 1| = {err:.3}",
                    m.nu_measured, m.nu_predicted
                ));
                lines.push(format!(
                    "{n},{wall:.3},{},{},{err}",
                    m.nu_measured, m.nu_predicted
                ));
                points.push((wall, err, 0.0));
            }
            ("n,wall_s,nu,nu_pred,nu_err", "|nu / nu_pred - 1|")
        }
    };
    write_text(
        &dir.join(FILE),
        &format!("{header}\n{}\n", lines.join("\n")),
    )?;
    let figure = Figure {
        panels: vec![Panel::Xy(XyPanel {
            title: format!("{}: error against run time", r.scene()),
            x_desc: "wall time [s]".into(),
            y_desc: y_desc.into(),
            log_x: true,
            log_y: true,
            zero_line: false,
            x_marks: Vec::new(),
            series: vec![Series {
                label: "increasing N".into(),
                points,
                line: true,
                colour: 0,
            }],
        })],
        rows: 1,
        cols: 1,
        size: (800, 600),
    };
    for ext in ["png", "svg"] {
        plot::save(&dir.join(format!("convergence.{ext}")), &figure)?;
    }
    Ok(())
}
