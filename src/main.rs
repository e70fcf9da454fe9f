//! The `discdiag` command line: one file per subcommand, thin wiring only
//! (flags parsed, a library called, results printed); the shared flag
//! groups, progress bars and printing have modules of their own, and no
//! subcommand module imports another's.

mod alpha_cont;
mod alpha_rs;
mod anisotropy;
mod compare;
mod convert;
mod demo;
mod diffusion;
mod fit_alpha;
mod fit_args;
mod flags;
mod global_args;
mod info;
mod input;
mod mach;
mod mach_fluct;
mod mdot;
mod pdf;
mod profile;
mod progress;
mod ranks;
mod render;
mod report;
mod reproduce;
mod reynolds;
mod ring_args;
mod scatter;
mod sigma;
mod simulate;
mod spectrum;
mod summary;
mod turbulence_args;
mod vertical;
mod vr_map;

use std::process::ExitCode;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

use crate::ranks::Ranks;

/// Diagnostics for 3D SPH simulations of protoplanetary discs
/// (Arena & Gonzalez 2013, MNRAS 433, 98).
#[derive(Parser)]
#[command(name = "discdiag", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Describe snapshot files: format, particle counts, time, columns, units.
    Info(info::Args),
    /// Convert a snapshot to native HDF5 (.h5), Parquet (.parquet) or Arrow IPC (.arrow).
    Convert(convert::Args),
    /// Run the SPH simulator on a scene (disc, sod, ring) and write snapshots.
    Simulate(simulate::Args),
    /// Surface density Sigma(R) (Eq. 14) and its local slope p(R).
    Sigma(sigma::Args),
    /// Vertical density profile rho(R, z) and the Gaussian scale height H (Eq. 9).
    Vertical(vertical::Args),
    /// Azimuthally averaged radial velocity map <v_R>(R, z) (Fig. 3).
    VrMap(vr_map::Args),
    /// Midplane Mach number Ma(R) = |v|/c_s.
    Mach(mach::Args),
    /// Mass accretion rate Mdot(R) and R_t, or the central rate Mdot_0(t).
    Mdot(mdot::Args),
    /// Effective viscosity alpha_2D from the v_R(z) profile (App. B).
    FitAlpha(fit_alpha::Args),
    /// Continuum viscosity of the artificial viscosity alpha_cont(R) (Eqs. 7, 8).
    AlphaCont(alpha_cont::Args),
    /// Effective Reynolds number Re = Ma / alpha_2D (Eq. 16).
    Reynolds(reynolds::Args),
    /// Reynolds-stress viscosity alpha_RS(R, z) (Eq. 18) and Re_T (Eq. 19).
    AlphaRs(alpha_rs::Args),
    /// Mach number of the velocity fluctuations Ma_f (Eq. 22).
    MachFluct(mach_fluct::Args),
    /// Anisotropy vector of the velocity fluctuations (Eq. 23).
    Anisotropy(anisotropy::Args),
    /// Radial profile or R-z map of any column or expression.
    Profile(profile::Args),
    /// Image of a snapshot: column density, line-of-sight mean or SPH slice of any quantity.
    Render(render::Args),
    /// Power spectra of the velocity fluctuations on a ring (Eq. 24, App. A3).
    Spectrum(spectrum::Args),
    /// PDF of ln(rho/⟨rho⟩) or a_theta on a ring, S, K and the log-normal model (Eqs. 25-27).
    Pdf(pdf::Args),
    /// Turbulent diffusion coefficient D_T(t) by particle id (Eqs. 20-21).
    Diffusion(diffusion::Args),
    /// The embedded default: simulate the paper's disc at small N, then report on it.
    Demo(demo::Args),
    /// Every diagnostic on a snapshot series: tables, figures, summary.json, index.html.
    Report(report::Args),
    /// Compare reports: the paper's Figs. 5, 9, 10, 11, 16, 18, 19, 25 and Table 3 from their summary.json.
    Compare(compare::Args),
    /// Run a simulation set of the paper (Tables 1-2), report on each run, then compare them (figures, Table 3).
    Reproduce(reproduce::Args),
}

fn main() -> ExitCode {
    // A reader that stops early (`discdiag sigma F | head`) closes the
    // pipe: end quietly by SIGPIPE, as Unix tools do, instead of a panic in
    // the next print (Rust ignores SIGPIPE by default).
    // SAFETY: sets the default disposition of one signal, before any other
    // thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let mut cmd = Cli::command();
    let parsed = cmd
        .try_get_matches_from_mut(std::env::args_os())
        .and_then(|m| Cli::from_arg_matches(&m).map(|cli| (m, cli)));
    let (matches, cli) = match parsed {
        Ok(p) => p,
        Err(e) => return usage_error(e),
    };
    // The long flags of the subcommand run, which error hints may name.
    let longs: Vec<String> = matches
        .subcommand_name()
        .and_then(|name| cmd.find_subcommand(name))
        .map(|sub| {
            sub.get_arguments()
                .filter_map(|a| a.get_long())
                .map(|l| format!("--{l}"))
                .collect()
        })
        .unwrap_or_default();
    remove_partials_on_interrupt();
    let result = match cli.command {
        Command::Info(a) => info::run(a),
        Command::Convert(a) => convert::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Sigma(a) => Ranks::run(|r| sigma::run(&a, r)),
        Command::Vertical(a) => Ranks::run(|r| vertical::run(&a, r)),
        Command::VrMap(a) => Ranks::run(|r| vr_map::run(&a, r)),
        Command::Mach(a) => Ranks::run(|r| mach::run(&a, r)),
        Command::Mdot(a) => Ranks::run(|r| mdot::run(&a, r)),
        Command::FitAlpha(a) => Ranks::run(|r| fit_alpha::run(&a, r)),
        Command::AlphaCont(a) => Ranks::run(|r| alpha_cont::run(&a, r)),
        Command::Reynolds(a) => reynolds::run(a),
        Command::AlphaRs(a) => Ranks::run(|r| alpha_rs::run(&a, r)),
        Command::MachFluct(a) => Ranks::run(|r| mach_fluct::run(&a, r)),
        Command::Anisotropy(a) => Ranks::run(|r| anisotropy::run(&a, r)),
        Command::Profile(a) => profile::run(a),
        Command::Render(a) => render::run(a),
        Command::Spectrum(a) => Ranks::run(|r| spectrum::run(&a, r)),
        Command::Pdf(a) => pdf::run(a),
        Command::Diffusion(a) => diffusion::run(a),
        Command::Report(a) => report::run(a),
        Command::Demo(a) => demo::run(a),
        Command::Compare(a) => compare::run(a),
        Command::Reproduce(a) => reproduce::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let has = |flag: &str| longs.iter().any(|l| l == flag);
            eprintln!("error: {}{}", one_line(&e), flags::hint(&e, has));
            ExitCode::from(2)
        }
    }
}

/// A command line that does not parse: help and version are printed as
/// clap prints them; any other error is one line, clap's first (e.g.
/// `error: unexpected argument '--bogus' found`) with what it lists,
/// exit code 2.
fn usage_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    match e.kind() {
        ErrorKind::DisplayHelp
        | ErrorKind::DisplayVersion
        | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => e.exit(),
        _ => {
            // The first paragraph: the message and what it lists below it
            // (the missing arguments), on one line.
            let text = e.to_string();
            let first: Vec<&str> = text
                .lines()
                .take_while(|l| !l.trim().is_empty())
                .map(str::trim)
                .collect();
            eprintln!("{} (see --help)", first.join(" "));
            ExitCode::from(2)
        }
    }
}

/// On SIGINT or SIGTERM, removes the partial outputs in flight (temporary
/// files and report directories not yet renamed into place), then lets the
/// signal end the process as it would have (no exit handlers run while
/// other threads may be inside the HDF5 library).
fn remove_partials_on_interrupt() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    match signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) {
        Ok(mut signals) => {
            std::thread::spawn(move || {
                if let Some(sig) = signals.forever().next() {
                    discdiag_analysis::cleanup::remove_in_flight();
                    let _ = signal_hook::low_level::emulate_default_handler(sig);
                    std::process::exit(128 + sig);
                }
            });
        }
        Err(e) => eprintln!(
            "warning: no SIGINT/SIGTERM handler ({e}): an interrupted write leaves its temporary file"
        ),
    }
}

/// The error and its causes on one line, each cause said once (library
/// errors already name their cause in their own message).
fn one_line(e: &anyhow::Error) -> String {
    let mut msg = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !msg.contains(&c) {
            msg.push_str(": ");
            msg.push_str(&c);
        }
    }
    msg
}
