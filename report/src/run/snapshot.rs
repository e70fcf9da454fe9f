//! Simulator states as snapshots, and back (for restarts).
//!
//! Every physical and numerical parameter of the run goes into
//! [`Meta::parameters`] by serde: `RunParameters` is serialised field by
//! field, numbers as text in Rust's shortest round-trip form, so that a
//! state rebuilt from a written snapshot is bit-identical to the one
//! written.

use std::collections::BTreeMap;
use std::fmt::Display;
use std::path::Path;
use std::str::FromStr;

use discdiag_analysis::meta::{Meta, SourceFormat, Units};
use discdiag_analysis::{Columns, Snapshot};
use discdiag_sim::State;
use discdiag_sim::density::DensityParams;
use discdiag_sim::eos::{LocallyIsothermal, RadiusGeometry};
use discdiag_sim::forces::Star;
use discdiag_sim::neighbours::PeriodicBox;
use discdiag_sim::scene::SceneError;
use discdiag_sim::state::{Params, Particles, StepMode, TimestepParams};
use discdiag_sim::viscosity::{ArtificialViscosity, AvKind};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::error::{Error, Result};

/// The paper's code units (Sect. 2.1.3): R0 = 100 au, M_star = 1 Msun,
/// G = 1, so the time unit is sqrt(R0^3 / (G Msun)).
pub fn paper_units() -> Units {
    let udist = 1.496e15;
    let umass = 1.9891e33;
    let g_cgs = 6.674_30e-8;
    Units {
        udist,
        umass,
        utime: (udist.powi(3) / (g_cgs * umass)).sqrt(),
    }
}

/// What makes the snapshots of a run one series, beside the simulator's
/// state: which run it is and how its outputs follow one another.
#[derive(Clone, Debug, PartialEq)]
pub struct RunHeader {
    /// The scene (`disc`, `sod`, `ring`).
    pub scene: String,
    /// The run's id, made when it starts and kept across restarts.
    pub run_id: String,
    /// Seed of the initial conditions, for the scenes that draw them.
    pub seed: Option<u64>,
    /// Time between outputs: output k is at k dt_out (or at `tmax`).
    pub dt_out: f64,
    /// End time.
    pub tmax: f64,
    /// Units of the snapshots (the paper's for the disc and ring scenes,
    /// those of the snapshot a run started from).
    pub units: Option<Units>,
    /// The snapshot the run started from (`simulate --from`), if any.
    pub from: Option<String>,
    /// Orbits at `R_0` of relaxation before `t = 0` (`--relax`), if any.
    pub relax_orbits: Option<f64>,
}

/// A periodic axis, `lo,hi` in the parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Interval(f64, f64);

impl Display for Interval {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{},{}", self.0, self.1)
    }
}

impl FromStr for Interval {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let bad = || format!("{s:?} is not lo,hi");
        let (lo, hi) = s.split_once(',').ok_or_else(bad)?;
        Ok(Interval(
            lo.parse().map_err(|_| bad())?,
            hi.parse().map_err(|_| bad())?,
        ))
    }
}

/// A number (or `lo,hi`) stored as its text.
mod text {
    use super::*;

    pub fn serialize<T: Display, S: Serializer>(
        v: &T,
        s: S,
    ) -> std::result::Result<S::Ok, S::Error> {
        s.collect_str(v)
    }

    pub fn deserialize<'de, T, D>(d: D) -> std::result::Result<T, D::Error>
    where
        T: FromStr<Err: Display>,
        D: Deserializer<'de>,
    {
        let s = String::deserialize(d)?;
        s.parse()
            .map_err(|e| serde::de::Error::custom(format!("{s:?}: {e}")))
    }
}

/// An optional number stored as its text, absent when `None`.
mod text_opt {
    use super::*;

    pub fn serialize<T: Display, S: Serializer>(
        v: &Option<T>,
        s: S,
    ) -> std::result::Result<S::Ok, S::Error> {
        match v {
            Some(v) => s.collect_str(v),
            None => s.serialize_none(),
        }
    }

    pub fn deserialize<'de, T, D>(d: D) -> std::result::Result<Option<T>, D::Error>
    where
        T: FromStr<Err: Display>,
        D: Deserializer<'de>,
    {
        text::deserialize(d).map(Some)
    }
}

/// The run parameters of a snapshot, by the names of its
/// [`Meta::parameters`]; `output` is the index of the snapshot (its
/// `snap_KKKKK.h5`). Snapshots of older versions lack the id, seed,
/// cadence and output index.
#[derive(Debug, Serialize, Deserialize)]
struct RunParameters {
    scene: String,
    run_id: Option<String>,
    #[serde(default, with = "text_opt")]
    seed: Option<u64>,
    #[serde(default, with = "text_opt")]
    dt_out: Option<f64>,
    #[serde(default, with = "text_opt")]
    tmax: Option<f64>,
    #[serde(default, with = "text_opt")]
    output: Option<u64>,
    #[serde(default)]
    from: Option<String>,
    #[serde(default, with = "text_opt")]
    relax_orbits: Option<f64>,
    #[serde(with = "text")]
    eos_cs0: f64,
    #[serde(with = "text")]
    eos_q: f64,
    #[serde(with = "text")]
    eos_r0: f64,
    #[serde(with = "text")]
    eos_r_min: f64,
    eos_geometry: RadiusGeometry,
    av_kind: AvKind,
    #[serde(with = "text")]
    av_alpha: f64,
    #[serde(with = "text")]
    av_beta: f64,
    #[serde(default, with = "text_opt")]
    star_mass: Option<f64>,
    #[serde(default, with = "text_opt")]
    star_softening: Option<f64>,
    #[serde(default, with = "text_opt")]
    accretion_radius: Option<f64>,
    #[serde(with = "text")]
    eta: f64,
    #[serde(with = "text")]
    density_tolerance: f64,
    #[serde(with = "text")]
    density_max_iterations: usize,
    #[serde(with = "text")]
    courant: f64,
    #[serde(with = "text")]
    force: f64,
    #[serde(with = "text")]
    dt_max: f64,
    step_mode: StepMode,
    #[serde(default, with = "text_opt")]
    periodic_x: Option<Interval>,
    #[serde(default, with = "text_opt")]
    periodic_y: Option<Interval>,
    #[serde(default, with = "text_opt")]
    periodic_z: Option<Interval>,
}

impl RunParameters {
    fn new(p: &Params, run: &RunHeader, output: u64) -> RunParameters {
        let axis = |k| p.boundary.bounds(k).map(|(lo, hi)| Interval(lo, hi));
        RunParameters {
            scene: run.scene.clone(),
            run_id: Some(run.run_id.clone()),
            seed: run.seed,
            dt_out: Some(run.dt_out),
            tmax: Some(run.tmax),
            output: Some(output),
            from: run.from.clone(),
            relax_orbits: run.relax_orbits,
            eos_cs0: p.eos.cs0(),
            eos_q: p.eos.q(),
            eos_r0: p.eos.r0(),
            eos_r_min: p.eos.r_min(),
            eos_geometry: p.eos.geometry(),
            av_kind: p.viscosity.kind(),
            av_alpha: p.viscosity.alpha(),
            av_beta: p.viscosity.beta(),
            star_mass: p.star.as_ref().map(Star::mass),
            star_softening: p.star.as_ref().map(Star::epsilon),
            accretion_radius: p.accretion_radius,
            eta: p.density.eta,
            density_tolerance: p.density.tolerance,
            density_max_iterations: p.density.max_iterations,
            courant: p.timestep.courant,
            force: p.timestep.force,
            dt_max: p.timestep.dt_max,
            step_mode: p.timestep.mode,
            periodic_x: axis(0),
            periodic_y: axis(1),
            periodic_z: axis(2),
        }
    }

    /// The simulator's parameters.
    fn params(&self) -> std::result::Result<Params, SceneError> {
        let star = match (self.star_mass, self.star_softening) {
            (Some(m), Some(e)) => Some(Star::new(m, e)?),
            _ => None,
        };
        let bounds = [self.periodic_x, self.periodic_y, self.periodic_z]
            .map(|b| b.map(|Interval(lo, hi)| (lo, hi)));
        Ok(Params {
            eos: LocallyIsothermal::new(
                self.eos_cs0,
                self.eos_q,
                self.eos_r0,
                self.eos_geometry,
                self.eos_r_min,
            )?,
            viscosity: ArtificialViscosity::new(self.av_kind, self.av_alpha, self.av_beta)?,
            star,
            accretion_radius: self.accretion_radius,
            density: DensityParams {
                eta: self.eta,
                tolerance: self.density_tolerance,
                max_iterations: self.density_max_iterations,
            },
            timestep: TimestepParams {
                courant: self.courant,
                force: self.force,
                dt_max: self.dt_max,
                mode: self.step_mode,
            },
            boundary: PeriodicBox::new(bounds)?,
        })
    }

    /// The parameters as name = text (absent options left out).
    fn to_map(&self) -> Result<BTreeMap<String, String>> {
        let value = serde_json::to_value(self).map_err(|e| Error::Request(e.to_string()))?;
        let serde_json::Value::Object(fields) = value else {
            return Err(Error::Request("run parameters are not a map".into()));
        };
        Ok(fields
            .into_iter()
            .filter_map(|(k, v)| match v {
                serde_json::Value::String(s) => Some((k, s)),
                _ => None,
            })
            .collect())
    }

    /// The parameters of a snapshot's header, or what is wrong with them.
    fn from_map(m: &BTreeMap<String, String>) -> std::result::Result<Self, String> {
        let fields = m
            .iter()
            .map(|(k, v)| (k.clone(), serde_json::Value::String(v.clone())))
            .collect();
        serde_json::from_value(serde_json::Value::Object(fields)).map_err(|e| e.to_string())
    }
}

/// The snapshot of a simulator state, output `output` of `run`.
pub fn to_snapshot(s: &State, run: &RunHeader, output: u64, provenance: &str) -> Result<Snapshot> {
    let p = &s.particles;
    let triple = |v: &[[f64; 3]]| [0, 1, 2].map(|k| v.iter().map(|a| a[k]).collect::<Vec<f64>>());
    let [x, y, z] = triple(&p.pos);
    let columns = Columns {
        id: Some(p.id.clone()),
        x,
        y,
        z,
        v: Some(triple(&p.vel)),
        m: p.mass.clone(),
        h: p.h.clone(),
        rho: Some(p.rho.clone()),
        a: Some(triple(&p.acc)),
        itype: None,
    };
    let par = &s.params;
    let meta = Meta {
        time: s.time,
        units: run.units,
        g: 1.0,
        m_star: par.star.as_ref().map(Star::mass),
        eos: Some(par.eos),
        av: Some(par.viscosity.into()),
        hfact: Some(par.density.eta),
        accreted: s.accreted,
        sinks: Vec::new(),
        source_format: SourceFormat::Memory,
        provenance: provenance.to_string(),
        parameters: RunParameters::new(par, run, output).to_map()?,
    };
    Ok(Snapshot::from_columns(columns, meta)?)
}

/// What a snapshot written by [`to_snapshot`] holds of its run: the state,
/// and the run's header as far as the snapshot records it (snapshots of
/// older versions lack the id, seed, cadence and output index).
pub struct Restart {
    /// The scene.
    pub scene: String,
    /// The run's id.
    pub run_id: Option<String>,
    /// Seed of the initial conditions.
    pub seed: Option<u64>,
    /// Time between outputs.
    pub dt_out: Option<f64>,
    /// End time the run was asked for.
    pub tmax: Option<f64>,
    /// Index of this snapshot among the run's outputs.
    pub output: Option<u64>,
    /// Units of the run's snapshots.
    pub units: Option<Units>,
    /// The snapshot the run started from.
    pub from: Option<String>,
    /// Orbits of relaxation before `t = 0`.
    pub relax_orbits: Option<f64>,
    /// The simulator state, bit-identical to the one written.
    pub state: State,
}

/// The rows of three float columns of `snap` (positions, velocities) as
/// the simulator's vectors.
pub(super) fn vectors(
    snap: &Snapshot,
    [a, b, c]: [&str; 3],
) -> discdiag_analysis::Result<Vec<[f64; 3]>> {
    let (a, b, c) = (snap.f64s(a)?, snap.f64s(b)?, snap.f64s(c)?);
    Ok(a.iter()
        .zip(b)
        .zip(c)
        .map(|((x, y), z)| [*x, *y, *z])
        .collect())
}

/// The run stored in the snapshot `path` written by [`to_snapshot`].
pub fn from_snapshot(path: &Path, snap: &Snapshot) -> Result<Restart> {
    let input = |what: String| Error::Input {
        path: path.to_path_buf(),
        what,
    };
    let r = RunParameters::from_map(&snap.meta.parameters).map_err(|e| {
        input(format!(
            "run parameters: {e}: not a snapshot of `discdiag simulate`"
        ))
    })?;
    let params = r
        .params()
        .map_err(|e| input(format!("run parameters: {e}")))?;
    let f = |c: &str| snap.f64s(c).map(<[f64]>::to_vec);
    let particles = Particles::new(
        snap.ids()?.to_vec(),
        vectors(snap, ["x", "y", "z"])?,
        vectors(snap, ["vx", "vy", "vz"])?,
        f("m")?,
        f("h")?,
    )
    .map_err(|e| input(format!("restart state: {e}")))?;
    let mut state = State::new(particles, snap.meta.time, params)
        .map_err(|e| input(format!("restart state: {e}")))?;
    state.accreted = snap.meta.accreted;
    Ok(Restart {
        scene: r.scene,
        run_id: r.run_id,
        seed: r.seed,
        dt_out: r.dt_out,
        tmax: r.tmax,
        output: r.output,
        units: snap.meta.units,
        from: r.from,
        relax_orbits: r.relax_orbits,
        state,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use discdiag_sim::scene::sod::SodParams;

    /// The parameters of the default sod tube, output 3, as `discdiag
    /// simulate` has always written them (names and text).
    fn sod_as_written() -> BTreeMap<String, String> {
        [
            ("scene", "sod"),
            ("run_id", "0123456789abcdef"),
            ("dt_out", "0.05"),
            ("tmax", "0.15"),
            ("output", "3"),
            ("eos_cs0", "1"),
            ("eos_q", "0"),
            ("eos_r0", "1"),
            ("eos_r_min", "1"),
            ("eos_geometry", "cylindrical"),
            ("av_kind", "mg83"),
            ("av_alpha", "1"),
            ("av_beta", "2"),
            ("eta", "1.14"),
            ("density_tolerance", "0.0001"),
            ("density_max_iterations", "100"),
            ("courant", "0.3"),
            ("force", "0.25"),
            ("dt_max", "inf"),
            ("step_mode", "block"),
            ("periodic_y", "0,0.1"),
            ("periodic_z", "0,0.1"),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
    }

    fn header() -> RunHeader {
        RunHeader {
            scene: "sod".into(),
            run_id: "0123456789abcdef".into(),
            seed: None,
            dt_out: 0.05,
            tmax: 0.15,
            units: None,
            from: None,
            relax_orbits: None,
        }
    }

    #[test]
    fn parameters_are_written_as_before_and_read_back_exactly() {
        let state = SodParams::default().build().unwrap();
        let written = RunParameters::new(&state.params, &header(), 3)
            .to_map()
            .unwrap();
        assert_eq!(written, sod_as_written());
        let read = RunParameters::from_map(&sod_as_written()).unwrap();
        assert_eq!(read.params().unwrap(), state.params);
        assert_eq!(
            (read.run_id.as_deref(), read.seed, read.output),
            (Some("0123456789abcdef"), None, Some(3))
        );
        assert_eq!(written.get(Meta::RUN_ID), Some(&header().run_id));
    }

    #[test]
    fn older_and_foreign_parameters_are_told_apart() {
        // Snapshots of older versions lack the id, cadence and output index.
        let mut old = sod_as_written();
        for k in ["run_id", "dt_out", "tmax", "output"] {
            old.remove(k);
        }
        let r = RunParameters::from_map(&old).unwrap();
        assert_eq!(
            (r.run_id, r.dt_out, r.tmax, r.output),
            (None, None, None, None)
        );
        let mut bad = sod_as_written();
        bad.insert("eta".into(), "fast".into());
        assert!(
            RunParameters::from_map(&bad)
                .unwrap_err()
                .contains("\"fast\"")
        );
        bad.remove("eta");
        assert!(RunParameters::from_map(&bad).unwrap_err().contains("eta"));
        let mut axis = sod_as_written();
        axis.insert("periodic_x".into(), "0".into());
        assert!(
            RunParameters::from_map(&axis)
                .unwrap_err()
                .contains("lo,hi")
        );
    }
}
