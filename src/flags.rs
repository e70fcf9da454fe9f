//! The flags of the library parameters that errors name: a library error
//! says in the domain's words what is missing or wrong and carries the
//! [`Param`]; the command line adds the flags that give it.

use std::path::Path;

use discdiag_analysis::Param;

/// The flags that set `param`.
fn flags(param: Param) -> &'static [&'static str] {
    match param {
        Param::Format => &["--format"],
        Param::AsciiColumns => &["--ascii-columns"],
        Param::Centre => &["--centre"],
        Param::Eos => &["--cs0", "--q"],
        Param::Cs0 => &["--cs0"],
        Param::Q => &["--q"],
        Param::EosRadius => &["--eos-radius"],
        Param::Av => &["--av"],
        Param::Alpha => &["--alpha"],
        Param::Beta => &["--beta"],
        Param::Viscosity => &["--av", "--alpha", "--beta"],
        Param::AnnulusWidth => &["--dR"],
        Param::Bins => &["--bins"],
        Param::Cells => &["--nr", "--nz", "--min-n"],
        Param::ZmidInH => &["--zmid-in-H"],
        Param::MaxRelErr => &["--max-rel-err"],
        Param::MinChi2P => &["--min-chi2-p"],
        Param::FitSlope => &["--fit-slope"],
        Param::FitRadii => &["--R"],
        Param::FitNz => &["--fit-nz"],
        Param::RingR => &["--ring-R"],
        Param::RingZ => &["--ring-z"],
        Param::RingPoints => &["--ring-points"],
        Param::K1 => &["--k1"],
        Param::GridNr => &["--grid-nr"],
        Param::GridNz => &["--grid-nz"],
        Param::DtR => &["--dt-R"],
        Param::Tmin => &["--tmin"],
        Param::Each => &["--each"],
        Param::MixedRuns => &["--mixed-runs"],
        Param::Physical => &["--physical"],
        Param::Scene => &["--scene"],
        Param::N => &["--n"],
        Param::Seed => &["--seed"],
        Param::Tmax => &["--tmax"],
        Param::DtOut => &["--dt-out"],
        Param::Threads => &["--threads"],
        Param::Relax => &["--relax"],
        Param::StarMass => &["--star-mass"],
        Param::AccretionRadius => &["--accretion-radius"],
        Param::Replace => &["--replace"],
        Param::GlobalDt => &["--global-dt"],
        Param::Name => &["--name"],
    }
}

/// The parameter a library error in the chain of `e` names, if any.
fn named(e: &anyhow::Error) -> Option<Param> {
    e.chain().find_map(|cause| {
        cause
            .downcast_ref::<discdiag_analysis::Error>()
            .and_then(discdiag_analysis::Error::named_param)
            .or_else(|| {
                cause
                    .downcast_ref::<discdiag_report::Error>()
                    .and_then(discdiag_report::Error::named_param)
            })
    })
}

/// What follows the message of `e`: the flags of the parameter it names
/// that the command has (`has`, by long name with its dashes) in
/// parentheses, e.g. ` (--cs0, --q)`; empty when it names none, or none
/// of the command's (a command that sets the parameter itself, as
/// `reproduce` sets each run's N, says how in the message).
pub fn hint(e: &anyhow::Error, has: impl Fn(&str) -> bool) -> String {
    let given: Vec<&str> = named(e).map_or(Vec::new(), |p| {
        flags(p).iter().copied().filter(|f| has(f)).collect()
    });
    if given.is_empty() {
        String::new()
    } else {
        format!(" ({})", given.join(", "))
    }
}

/// The library error `e` about the file `path`: its message is the file's
/// name, then `e`'s, and `e` stays in the chain of causes, where [`hint`]
/// finds the parameter it names.
pub fn in_file<E>(path: &Path, e: E) -> anyhow::Error
where
    E: std::error::Error + Send + Sync + 'static,
{
    anyhow::Error::new(e).context(path.display().to_string())
}

#[cfg(test)]
mod tests {
    use clap::CommandFactory;

    use super::*;

    /// The long flags of subcommand `name` of the real command line.
    fn longs(name: &str) -> Vec<String> {
        let cli = crate::Cli::command();
        let sub = cli.find_subcommand(name).expect("subcommand");
        sub.get_arguments()
            .filter_map(|a| a.get_long())
            .map(|l| format!("--{l}"))
            .collect()
    }

    fn hint_in(param: Param, command: &str) -> String {
        let e = anyhow::Error::new(discdiag_analysis::Error::param(param, "bad"));
        let has = longs(command);
        hint(&e, |f| has.iter().any(|l| l == f))
    }

    #[test]
    fn hints_name_only_the_flags_the_command_has() {
        assert_eq!(hint_in(Param::Format, "sigma"), " (--format)");
        assert_eq!(hint_in(Param::Format, "simulate"), " (--format)");
        assert_eq!(hint_in(Param::Eos, "vertical"), " (--cs0, --q)");
        assert_eq!(
            hint_in(Param::Viscosity, "report"),
            " (--av, --alpha, --beta)"
        );
        // reproduce sets every run's N and length itself: no flag to name.
        assert_eq!(hint_in(Param::N, "reproduce"), "");
        assert_eq!(hint_in(Param::DtOut, "reproduce"), "");
        assert_eq!(hint_in(Param::N, "simulate"), " (--n)");
        // Of the cell flags, mach-fluct has those of its grid.
        let cells = hint_in(Param::Cells, "mach-fluct");
        assert!(cells.contains("--nr") && cells.contains("--nz"), "{cells}");
    }
}
