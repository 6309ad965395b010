//! Parameter overrides on the command line, derived from the parameter registry: one flag per
//! numeric and integer row of [`PARAMS`], named by the row's `flag`, its help text built from the
//! row's label and the presets' values. A new registry row gives a new flag with no other edit.

use clap::{Arg, ArgAction, ArgMatches, Command};
use flexsweep::error::{Error, Result};
use flexsweep::params::{Instance, LawKind};
use flexsweep::sweep::registry::{ParamDef, ParamKind, PARAMS};

/// Overrides of registry parameters given on the command line: (registry key, value) for each flag
/// given, in registry order. With `PLANT_ONLY`, only the plant's rows have flags (`modes`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParamOverrides<const PLANT_ONLY: bool = false> {
    /// (registry key, value) for each flag given, in registry order.
    pub values: Vec<(&'static str, f64)>,
}

/// Overrides of the plant's parameters only.
pub type PlantOverrides = ParamOverrides<true>;

impl<const PLANT_ONLY: bool> ParamOverrides<PLANT_ONLY> {
    /// The registry rows that have a flag here.
    pub fn rows() -> impl Iterator<Item = &'static ParamDef> {
        PARAMS
            .iter()
            .filter(|d| d.kind != ParamKind::Preset && (!PLANT_ONLY || d.key.starts_with("plant.")))
    }

    /// Sets every overridden parameter on `inst`; a gain of the other law is refused, naming its
    /// flag and the law it belongs to.
    pub fn apply(&self, inst: &mut Instance) -> Result<()> {
        for &(key, x) in &self.values {
            let d = flexsweep::sweep::registry::param(key).expect("overrides hold registry keys");
            if !(d.set)(inst, x) {
                let owner = d.law.map_or("?", LawKind::name);
                return Err(Error::Invalid(format!(
                    "--{} is a gain of --law {owner}, but this instance uses --law {}",
                    d.flag,
                    inst.law.name()
                )));
            }
        }
        Ok(())
    }
}

/// The laws whose instances have the row's parameter (every law, or the one a gain belongs to).
fn laws_of(d: &ParamDef) -> Vec<LawKind> {
    LawKind::ALL
        .into_iter()
        .filter(|&law| d.law.is_none_or(|l| l == law))
        .collect()
}

/// The help text of a row's flag: its label, and its value in the presets it has one in (the
/// paper's cases 1 and 2, without and with UND: `--und` or `--plant und`).
fn help(d: &ParamDef) -> String {
    let value = |case: u32, und: bool| {
        LawKind::ALL
            .into_iter()
            .find_map(|law| (d.get)(&Instance::paper_law(case, law, und)?))
    };
    let laws = laws_of(d);
    let v = [
        [value(1, false), value(1, true)],
        [value(2, false), value(2, true)],
    ];
    let fmt = |x: Option<f64>| x.map_or("-".to_string(), |x| x.to_string());
    let by_case = v[0] != v[1];
    let by_und = v[0][0] != v[0][1] || v[1][0] != v[1][1];
    let preset = match (by_case, by_und) {
        (false, false) => format!("preset {}", fmt(v[0][0])),
        (false, true) => format!("preset {}, UND {}", fmt(v[0][0]), fmt(v[0][1])),
        (true, false) => format!("case 1: {}, case 2: {}", fmt(v[0][0]), fmt(v[1][0])),
        (true, true) => format!(
            "case 1: {} (UND {}), case 2: {} (UND {})",
            fmt(v[0][0]),
            fmt(v[0][1]),
            fmt(v[1][0]),
            fmt(v[1][1])
        ),
    };
    let law = if laws.len() == 1 {
        format!("--law {}; ", laws[0])
    } else {
        String::new()
    };
    format!("{} [{law}{preset}]", d.label)
}

/// The `--help` section of a row's flag, by the group its key belongs to.
fn heading(key: &str) -> &'static str {
    match key.split('.').next() {
        Some("plant") => "Plant",
        Some("envelope") => "Envelope",
        Some("law") => "Gains",
        _ => "Uncertainty: angle noise and torque delay",
    }
}

fn arg(d: &'static ParamDef) -> Arg {
    let a = Arg::new(d.flag)
        .long(d.flag)
        .action(ArgAction::Set)
        .help_heading(heading(d.key))
        .help(help(d));
    match d.kind {
        // The seed is a u32, as the noise streams take it.
        ParamKind::Integer => a.value_name("INT").value_parser(clap::value_parser!(u32)),
        _ => a
            .value_name("X")
            .allow_negative_numbers(true)
            .value_parser(clap::value_parser!(f64)),
    }
}

impl<const PLANT_ONLY: bool> clap::Args for ParamOverrides<PLANT_ONLY> {
    fn augment_args(cmd: Command) -> Command {
        Self::rows().fold(cmd, |cmd, d| cmd.arg(arg(d)))
    }
    fn augment_args_for_update(cmd: Command) -> Command {
        Self::augment_args(cmd)
    }
}

impl<const PLANT_ONLY: bool> clap::FromArgMatches for ParamOverrides<PLANT_ONLY> {
    fn from_arg_matches(m: &ArgMatches) -> std::result::Result<Self, clap::Error> {
        let mut s = Self::default();
        s.update_from_arg_matches(m)?;
        Ok(s)
    }
    fn update_from_arg_matches(&mut self, m: &ArgMatches) -> std::result::Result<(), clap::Error> {
        for d in Self::rows() {
            let x = match d.kind {
                ParamKind::Integer => m.get_one::<u32>(d.flag).map(|&i| i as f64),
                _ => m.get_one::<f64>(d.flag).copied(),
            };
            if let Some(x) = x {
                self.values.retain(|(k, _)| *k != d.key);
                self.values.push((d.key, x));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::{Args, FromArgMatches};

    fn parse<const P: bool>(args: &[&str]) -> std::result::Result<ParamOverrides<P>, clap::Error> {
        let cmd = ParamOverrides::<P>::augment_args(Command::new("t").no_binary_name(true));
        ParamOverrides::<P>::from_arg_matches(&cmd.try_get_matches_from(args)?)
    }

    /// The flags users' scripts use (README's command table, tests/cli.rs), pinned: a registry edit
    /// that renames one fails here.
    #[test]
    fn flag_names_are_kept() {
        let flags: Vec<&str> = ParamOverrides::<false>::rows().map(|d| d.flag).collect();
        let pinned = [
            "l",
            "r",
            "ei",
            "rho-m",
            "ih",
            "rho-0",
            "rho-inf",
            "beta",
            "theta-d",
            "k1",
            "k2",
            "k3",
            "k4",
            "kp",
            "kd",
            "ki",
            "noise-sine-amp",
            "noise-sine-freq",
            "noise-random-std",
            "noise-random-interval-s",
            "torque-delay-s",
            "seed",
        ];
        assert_eq!(flags[..pinned.len()], pinned, "existing flags are kept");
        // Rows added later (issue 25) come after the old ones.
        assert_eq!(
            flags[pinned.len()..],
            [
                "zeta",
                "tau-max-nm",
                "tau-rate-max-nm-s",
                "rate-bias",
                "rate-noise-std",
                "f-max-n",
                "sample-period-s"
            ],
            "rows added since follow the old ones"
        );
        let plant: Vec<&str> = PlantOverrides::rows().map(|d| d.flag).collect();
        assert_eq!(plant, ["l", "r", "ei", "rho-m", "ih", "zeta"]);
    }

    /// Every numeric and integer registry row has its flag, with the row's label in its help, and
    /// `--<flag> <value>` sets exactly that parameter, for each law the parameter belongs to.
    #[test]
    fn each_flag_sets_exactly_its_parameter() {
        let cmd = ParamOverrides::<false>::augment_args(Command::new("t"));
        let rows: Vec<&ParamDef> = PARAMS
            .iter()
            .filter(|d| d.kind != ParamKind::Preset)
            .collect();
        assert_eq!(ParamOverrides::<false>::rows().count(), rows.len());
        for d in rows {
            let a = cmd
                .get_arguments()
                .find(|a| a.get_long() == Some(d.flag))
                .unwrap_or_else(|| panic!("`{}` has no flag --{}", d.key, d.flag));
            let help = a.get_help().map(|h| h.to_string()).unwrap_or_default();
            assert!(
                help.starts_with(d.label),
                "--{} help `{help}` lacks the label `{}`",
                d.flag,
                d.label
            );
            for law in LawKind::ALL {
                let base = Instance::paper_law(1, law, false).unwrap();
                // An absent actuator limit has no value (`inf`); another law's gain is skipped.
                let v0 = match (d.get)(&base) {
                    Some(v) => v,
                    None if d.key.starts_with("act.") => f64::INFINITY,
                    None => continue,
                };
                // A value unlike the preset's and inside every validation range (the noise, delay
                // and seed presets are 0 or 1).
                let x = if d.kind == ParamKind::Integer {
                    v0 + 76.0
                } else if v0 == 0.0 {
                    0.001
                } else if v0.is_infinite() {
                    // An absent actuator limit.
                    10.0
                } else {
                    v0 * 0.9
                };
                let value = if d.kind == ParamKind::Integer {
                    format!("{}", x as u32)
                } else {
                    format!("{x}")
                };
                let flag = format!("--{}", d.flag);
                let o = parse::<false>(&[flag.as_str(), value.as_str()]).unwrap();
                assert_eq!(o.values, [(d.key, x)], "{flag} {value}");
                let mut got = base;
                o.apply(&mut got).unwrap();
                let mut want = base;
                assert!((d.set)(&mut want, x));
                assert_eq!(
                    got, want,
                    "--{} {value} sets `{}` and nothing else",
                    d.flag, d.key
                );
                assert_ne!(got, base, "--{} {value} changes the instance", d.flag);
                got.validate()
                    .unwrap_or_else(|e| panic!("--{} {value}: {e}", d.flag));
            }
        }
    }

    #[test]
    fn negative_values_parse_and_the_other_law_is_refused() {
        assert_eq!(
            parse::<false>(&["--theta-d", "-0.3"]).unwrap().values,
            [("envelope.theta_d", -0.3)]
        );
        assert!(
            parse::<false>(&["--seed", "-1"]).is_err(),
            "the seed is a u32"
        );
        assert!(
            parse::<true>(&["--k1", "3"]).is_err(),
            "modes takes the plant only"
        );
        let o = parse::<false>(&["--kp", "3"]).unwrap();
        let err = o
            .apply(&mut Instance::paper(1, "ppc", false).unwrap())
            .unwrap_err()
            .to_string();
        assert!(err.contains("--kp") && err.contains("--law pid"), "{err}");
    }
}
