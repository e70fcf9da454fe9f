//! The initial state of a run started from the particles of any snapshot
//! discdiag reads (`discdiag simulate --from`): a Phantom dump, a GADGET
//! or SWIFT file, a discdiag snapshot.
//!
//! The physics of the run (viscosity, equation of state, star, accretion
//! radius) is taken from the snapshot's header where it records it and
//! from the request, which overrides the header. What neither gives is
//! refused with an error naming the parameter. The particles keep
//! their positions, velocities, masses and smoothing lengths exactly;
//! what the simulator needs and the file lacks is derived: ids count from
//! 1 (Phantom's `iorig`), density, `Omega` and accelerations come from the
//! simulator's first density and force pass.

use std::path::Path;

use discdiag_analysis::grid::{Off, gas_off_origin};
use discdiag_analysis::meta::{Meta, Units};
use discdiag_analysis::{Param, Snapshot};
use discdiag_sim::State;
use discdiag_sim::density::DensityParams;
use discdiag_sim::eos::{EosError, LocallyIsothermal, RadiusGeometry};
use discdiag_sim::forces::{STAR_EPSILON, Star};
use discdiag_sim::neighbours::PeriodicBox;
use discdiag_sim::scene::{SceneError, SceneKind};
use discdiag_sim::state::{Params, Particles, StepMode, TimestepParams};
use discdiag_sim::viscosity::{ArtificialViscosity, AvKind};

use super::snapshot::{from_snapshot, paper_units, vectors};
use crate::error::{Error, Result};

/// The physics a run from a snapshot may set by flag, over the header.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Physics {
    /// Star mass `G M_*` (`--star-mass`; 0: no star).
    pub star_mass: Option<f64>,
    /// Accretion radius (`--accretion-radius`; 0: no accretion).
    pub accretion_radius: Option<f64>,
    /// Sound speed at `R_0 = 1`, Eq. 12 (`--cs0`).
    pub cs0: Option<f64>,
    /// Temperature exponent `q`, Eq. 11 (`--q`).
    pub q: Option<f64>,
    /// The radius in `c_s(R)` (`--eos-radius`).
    pub eos_radius: Option<RadiusGeometry>,
}

impl Physics {
    /// The first parameter given, if any, with what it is.
    pub fn given(&self) -> Option<(Param, &'static str)> {
        [
            (self.star_mass.is_some(), Param::StarMass, "the star mass"),
            (
                self.accretion_radius.is_some(),
                Param::AccretionRadius,
                "the accretion radius",
            ),
            (self.cs0.is_some(), Param::Cs0, "the sound speed c_s0"),
            (self.q.is_some(), Param::Q, "the exponent q"),
            (
                self.eos_radius.is_some(),
                Param::EosRadius,
                "the radius of the EOS",
            ),
        ]
        .into_iter()
        .find(|(given, _, _)| *given)
        .map(|(_, param, what)| (param, what))
    }
}

/// The viscosity flags of a request.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AvFlags {
    /// `--av`.
    pub kind: Option<AvKind>,
    /// `--alpha`.
    pub alpha: Option<f64>,
    /// `--beta`.
    pub beta: Option<f64>,
}

/// A run's starting point read from a snapshot.
pub struct Origin {
    /// The state at `t = 0`.
    pub state: State,
    /// The scene the snapshot's run was (a discdiag snapshot), if any.
    pub scene: Option<SceneKind>,
    /// The snapshot's units, if it records them.
    pub units: Option<Units>,
}

/// The state of a run from the particles of `snap` (read from `path`),
/// with the physics of its header overridden by `physics` and `av`, in
/// `mode`.
pub fn origin(
    path: &Path,
    snap: &Snapshot,
    physics: &Physics,
    av: AvFlags,
    mode: StepMode,
) -> Result<Origin> {
    let meta = &snap.meta;
    // A discdiag snapshot records every parameter of its run.
    let own = from_snapshot(path, snap).ok();
    let base = own.as_ref().map(|r| r.state.params);
    let viscosity = viscosity(path, meta, base.as_ref(), av)?;
    let eos = eos(path, meta, base.as_ref(), physics)?;
    let star = star(path, meta, base.as_ref(), physics)?;
    if star.is_some() {
        centred_on_star(path, snap)?;
    }
    let accretion_radius = accretion_radius(path, meta, base.as_ref(), physics)?;
    let d = DensityParams::default();
    let params = Params {
        eos,
        viscosity,
        star,
        accretion_radius,
        density: base.map_or(
            DensityParams {
                eta: meta.hfact.unwrap_or(d.eta),
                ..d
            },
            |b| b.density,
        ),
        timestep: TimestepParams {
            mode,
            ..base.map_or(TimestepParams::default(), |b| b.timestep)
        },
        boundary: base.map_or(PeriodicBox::default(), |b| b.boundary),
    };
    const VELOCITIES: [&str; 3] = ["vx", "vy", "vz"];
    if let Some(c) = VELOCITIES.into_iter().find(|c| snap.f64s(c).is_err()) {
        return Err(input(
            path,
            format!("no velocity column {c} (a small dump?): a run needs the velocities"),
        ));
    }
    let f = |c: &str| snap.f64s(c).map(<[f64]>::to_vec);
    let ids = match snap.ids() {
        Ok(ids) => ids.to_vec(),
        Err(_) => (1..=snap.len() as u64).collect(),
    };
    let particles = Particles::new(
        ids,
        vectors(snap, ["x", "y", "z"])?,
        vectors(snap, VELOCITIES)?,
        f("m")?,
        f("h")?,
    )
    .map_err(|e| input(path, format!("initial state: {e}")))?;
    let mut state = State::new(particles, 0.0, params)
        .map_err(|e| input(path, format!("initial state: {e}")))?;
    state.accreted = meta.accreted;
    Ok(Origin {
        state,
        scene: own.and_then(|r| r.scene.parse().ok()),
        units: meta.units,
    })
}

/// An error about the snapshot `path` a run starts from.
fn input(path: &Path, what: String) -> Error {
    Error::Input {
        path: path.to_path_buf(),
        what,
    }
}

/// The viscosity: the flags over the header's scheme; a value neither
/// gives is the scheme's default (the paper's, Sect. 2.1.1).
fn viscosity(
    path: &Path,
    meta: &Meta,
    base: Option<&Params>,
    av: AvFlags,
) -> Result<ArtificialViscosity> {
    let header = base.map(|b| b.viscosity);
    let recorded = meta.av.as_ref();
    let kind = match (av.kind, header) {
        (Some(k), _) => k,
        (None, Some(h)) => h.kind(),
        (None, None) => match recorded.and_then(|v| v.scheme()) {
            Some(k) => k,
            None => {
                let header = match recorded {
                    Some(v) => format!(
                        "the header's artificial viscosity `{}` is not one the simulator implements",
                        v.kind
                    ),
                    None => "the header records no artificial viscosity".into(),
                };
                return Err(Error::param_at(
                    path,
                    Param::Av,
                    format!("{header}: give its scheme, mg83 or mu96"),
                ));
            }
        },
    };
    let alpha = av.alpha.or(header
        .is_none()
        .then(|| recorded.map(|v| v.alpha))
        .flatten());
    let beta = av.beta.or(header
        .is_none()
        .then(|| recorded.and_then(|v| v.beta))
        .flatten());
    ArtificialViscosity::with_defaults(kind, alpha, beta, header.as_ref())
        .map_err(|e| input(path, SceneError::from(e).to_string()))
}

/// The equation of state (Eq. 12): each of `c_s0`, `q` and the radius from
/// its flag, else the header's.
fn eos(
    path: &Path,
    meta: &Meta,
    base: Option<&Params>,
    physics: &Physics,
) -> Result<LocallyIsothermal> {
    let header = base.map(|b| b.eos).or(meta.eos);
    let missing = |param: Param, what: &str| {
        Error::param_at(
            path,
            param,
            format!("the header records no equation of state: give {what}"),
        )
    };
    let cs0 = physics
        .cs0
        .or(header.map(|e| e.cs0()))
        .ok_or_else(|| missing(Param::Cs0, "the sound speed c_s0 at R = 1 of Eq. 12"))?;
    let q = physics
        .q
        .or(header.map(|e| e.q()))
        .ok_or_else(|| missing(Param::Q, "the temperature exponent q of Eq. 11"))?;
    let radius = physics
        .eos_radius
        .or(header.map(|e| e.geometry()))
        .ok_or_else(|| missing(Param::EosRadius, "its radius, cylindrical or spherical"))?;
    let built = match header {
        Some(h) => LocallyIsothermal::new(cs0, q, h.r0(), radius, h.r_min()),
        None => LocallyIsothermal::unfloored(cs0, q, radius),
    };
    built.map_err(|e| {
        let param = match &e {
            EosError::Invalid(p) if p.name == "cs0" => Param::Cs0,
            EosError::Invalid(p) if p.name == "q" => Param::Q,
            _ => Param::Eos,
        };
        Error::param_at(path, param, SceneError::from(e).to_string())
    })
}

/// Refuses particles whose centre of mass lies away from the star at the
/// origin (a GADGET or SWIFT box holds its disc about the box's centre):
/// farther than a tenth of their rms distance from that centre.
fn centred_on_star(path: &Path, snap: &Snapshot) -> Result<()> {
    if let Some(Off { com, off, spread }) = gas_off_origin(snap)? {
        return Err(input(
            path,
            format!(
                "the particles' centre of mass is at ({:.4}, {:.4}, {:.4}), {off:.4} from the star at the origin against their rms spread {spread:.4} about it: the simulator's star is fixed at the origin, so move the particles to centre them on it (as a box-centred GADGET or SWIFT disc needs)",
                com[0], com[1], com[2]
            ),
        ));
    }
    Ok(())
}

/// The star: `--star-mass` (0: none), else the header's `M_*` (a sink at
/// the origin counts as the star). Its softening is the simulator's
/// ([`STAR_EPSILON`] h, Eq. 1) unless the snapshot's run recorded one.
fn star(
    path: &Path,
    meta: &Meta,
    base: Option<&Params>,
    physics: &Physics,
) -> Result<Option<Star>> {
    if meta.sinks.len() > 1 {
        return Err(input(
            path,
            format!(
                "{} sink particles: the simulator has one star, fixed at the origin",
                meta.sinks.len()
            ),
        ));
    }
    if let Some(s) = meta.sinks.first() {
        let off = s.pos.iter().map(|c| c * c).sum::<f64>().sqrt();
        if off > 1e-12 {
            return Err(input(
                path,
                format!(
                    "the sink is at distance {off} from the origin: the simulator's star is fixed there"
                ),
            ));
        }
    }
    let mass = match physics
        .star_mass
        .or(base.map(|b| b.star.map_or(0.0, |s| s.mass())))
    {
        Some(m) => m,
        None => meta.m_star.ok_or_else(|| {
            Error::param_at(
                path,
                Param::StarMass,
                "the header records no star mass: give it, or 0 for none",
            )
        })?,
    };
    if mass == 0.0 {
        return Ok(None);
    }
    let epsilon = base
        .and_then(|b| b.star)
        .map_or(STAR_EPSILON, |s| s.epsilon());
    Star::new(mass, epsilon).map(Some).map_err(|e| {
        Error::param_at(
            path,
            Param::StarMass,
            format!("the star mass {mass}: {}", SceneError::from(e)),
        )
    })
}

/// The accretion radius: `--accretion-radius` (0: none), else the
/// snapshot's run's, else the sink's accretion radius.
fn accretion_radius(
    path: &Path,
    meta: &Meta,
    base: Option<&Params>,
    physics: &Physics,
) -> Result<Option<f64>> {
    let r = physics
        .accretion_radius
        .or(base.map(|b| b.accretion_radius.unwrap_or(0.0)))
        .or(meta.sinks.first().map(|s| s.h_acc))
        .ok_or_else(|| {
            Error::param_at(
                path,
                Param::AccretionRadius,
                "the header records no accretion radius: give it, or 0 for none",
            )
        })?;
    if !(r >= 0.0 && r.is_finite()) {
        return Err(Error::param_at(
            path,
            Param::AccretionRadius,
            format!("the accretion radius {r} must be a radius, or 0 for none"),
        ));
    }
    Ok((r > 0.0).then_some(r))
}

/// The units of a run's snapshots: the ones it started from, else the
/// paper's for the disc and ring scenes.
pub fn units(scene: SceneKind, from: Option<Units>) -> Option<Units> {
    from.or_else(|| matches!(scene, SceneKind::Disc | SceneKind::Ring).then(paper_units))
}
