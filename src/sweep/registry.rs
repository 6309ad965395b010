//! The parameter registry: one row per parameter column of `metrics.csv` (and key of sweep files
//! and instance lists), holding everything the rest of the program says about a parameter.
//! Derived from it: [`super::keys::NUMERIC_KEYS`], [`super::keys::INTEGER_KEYS`], the units of
//! `run.toml` ([`super::keys::UNITS`]), [`super::keys::get`] and [`super::keys::set`] (so the
//! columns of `metrics.csv` and every sweep-file, search-file and instance-list key), and the plot
//! labels and title symbols (`crate::plot::labels::parameter`, `crate::plot::labels::symbol`),
//! the command line's override flags (`ParamOverrides` in the binary's `commands/cli`), and each law's gain keys
//! ([`gains_of`], [`gain_keys`]: the rows tagged with their [`crate::params::LawKind`]).

use crate::params::{Instance, LawKind};

/// What kind of value a parameter takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParamKind {
    /// A preset (`case`, `law`, `und`): it chooses the starting instance; no accessors.
    Preset,
    /// A number (a field of the instance).
    Number,
    /// An integer (the noise seed).
    Integer,
}

/// One parameter.
#[derive(Clone, Copy)]
pub struct ParamDef {
    /// Key, named as in [`crate::params`] (`plant.l`, `law.k1`, ...).
    pub key: &'static str,
    /// Command-line flag, `--{flag}`: of `simulate` (and of `modes`, for the plant), named like
    /// the field (the seed: `--seed`). Users' scripts depend on these names.
    pub flag: &'static str,
    /// What kind of value it takes (preset, number or integer).
    pub kind: ParamKind,
    /// Unit in `run.toml`'s `[units]`.
    pub unit: &'static str,
    /// Axis label of plots, with its unit.
    pub label: &'static str,
    /// Short symbol for titles (`β`, `k1`).
    pub symbol: &'static str,
    /// The law this row is a gain of (None: every instance has it, or a preset).
    pub law: Option<LawKind>,
    /// The value of an instance (None: a gain of the other law; always None for presets).
    pub get: fn(&Instance) -> Option<f64>,
    /// Sets the value; false when the instance has no such field (a gain of the other law). For
    /// the integer key, `x` is an integer already checked to fit. Never called for presets.
    pub set: fn(&mut Instance, f64) -> bool,
}

/// Every parameter, in the order of `run.toml`'s `[units]`: the presets, then the numeric keys in
/// the column order of `metrics.csv`, then the integer key, then rows added since (appended, so
/// every older row keeps its place; their numeric columns follow the older numeric ones in
/// `metrics.csv`, before the seed's, see [`super::keys::columns`]).
pub const PARAMS: &[ParamDef] = &[
    ParamDef {
        key: "case",
        flag: "case",
        kind: ParamKind::Preset,
        unit: "1 or 2",
        label: "paper gain case (1, 2)",
        symbol: "case",
        law: None,
        get: |_| None,
        set: |_, _| false,
    },
    ParamDef {
        key: "und",
        flag: "und",
        kind: ParamKind::Preset,
        unit: "true/false",
        label: "paper UND (0 off, 1 on)",
        symbol: "und",
        law: None,
        get: |_| None,
        set: |_, _| false,
    },
    ParamDef {
        key: "law",
        flag: "law",
        kind: ParamKind::Preset,
        unit: "ppc/pid",
        label: "law",
        symbol: "law",
        law: None,
        get: |_| None,
        set: |_, _| false,
    },
    ParamDef {
        key: "plant.l",
        flag: "l",
        kind: ParamKind::Number,
        unit: "m",
        label: "beam length l (m)",
        symbol: "l",
        law: None,
        get: |i| Some(i.plant.l),
        set: |i, x| {
            i.plant.l = x;
            true
        },
    },
    ParamDef {
        key: "plant.r",
        flag: "r",
        kind: ParamKind::Number,
        unit: "m",
        label: "hub radius r (m)",
        symbol: "r",
        law: None,
        get: |i| Some(i.plant.r),
        set: |i, x| {
            i.plant.r = x;
            true
        },
    },
    ParamDef {
        key: "plant.ei",
        flag: "ei",
        kind: ParamKind::Number,
        unit: "N m^2",
        label: "flexural rigidity EI (N m²)",
        symbol: "EI",
        law: None,
        get: |i| Some(i.plant.ei),
        set: |i, x| {
            i.plant.ei = x;
            true
        },
    },
    ParamDef {
        key: "plant.rho_m",
        flag: "rho-m",
        kind: ParamKind::Number,
        unit: "kg/m",
        label: "beam mass per length ρ_m (kg/m)",
        symbol: "ρ_m",
        law: None,
        get: |i| Some(i.plant.rho_m),
        set: |i, x| {
            i.plant.rho_m = x;
            true
        },
    },
    ParamDef {
        key: "plant.ih",
        flag: "ih",
        kind: ParamKind::Number,
        unit: "kg m^2",
        label: "hub inertia I_h (kg m²)",
        symbol: "I_h",
        law: None,
        get: |i| Some(i.plant.ih),
        set: |i, x| {
            i.plant.ih = x;
            true
        },
    },
    ParamDef {
        key: "envelope.rho_0",
        flag: "rho-0",
        kind: ParamKind::Number,
        unit: "rad",
        label: "initial envelope width ρ₀ (rad)",
        symbol: "ρ₀",
        law: None,
        get: |i| Some(i.envelope.rho_0),
        set: |i, x| {
            i.envelope.rho_0 = x;
            true
        },
    },
    ParamDef {
        key: "envelope.rho_inf",
        flag: "rho-inf",
        kind: ParamKind::Number,
        unit: "rad",
        label: "final envelope width ρ∞ (rad)",
        symbol: "ρ∞",
        law: None,
        get: |i| Some(i.envelope.rho_inf),
        set: |i, x| {
            i.envelope.rho_inf = x;
            true
        },
    },
    ParamDef {
        key: "envelope.beta",
        flag: "beta",
        kind: ParamKind::Number,
        unit: "1/s",
        label: "envelope decay rate β (1/s)",
        symbol: "β",
        law: None,
        get: |i| Some(i.envelope.beta),
        set: |i, x| {
            i.envelope.beta = x;
            true
        },
    },
    ParamDef {
        key: "envelope.theta_d",
        flag: "theta-d",
        kind: ParamKind::Number,
        unit: "rad",
        label: "desired angle θ_d (rad)",
        symbol: "θ_d",
        law: None,
        get: |i| Some(i.envelope.theta_d),
        set: |i, x| {
            i.envelope.theta_d = x;
            true
        },
    },
    ParamDef {
        key: "law.k1",
        flag: "k1",
        kind: ParamKind::Number,
        unit: "N m/rad",
        label: "k1 (N m/rad)",
        symbol: "k1",
        law: Some(LawKind::Ppc),
        get: |i| i.law.gain("law.k1"),
        set: |i, x| i.law.set_gain("law.k1", x),
    },
    ParamDef {
        key: "law.k2",
        flag: "k2",
        kind: ParamKind::Number,
        unit: "N m rad",
        label: "k2 (N m rad)",
        symbol: "k2",
        law: Some(LawKind::Ppc),
        get: |i| i.law.gain("law.k2"),
        set: |i, x| i.law.set_gain("law.k2", x),
    },
    ParamDef {
        key: "law.k3",
        flag: "k3",
        kind: ParamKind::Number,
        unit: "N m s/rad",
        label: "k3 (N m s/rad)",
        symbol: "k3",
        law: Some(LawKind::Ppc),
        get: |i| i.law.gain("law.k3"),
        set: |i, x| i.law.set_gain("law.k3", x),
    },
    ParamDef {
        key: "law.k4",
        flag: "k4",
        kind: ParamKind::Number,
        unit: "N s/m",
        label: "k4 (N s/m)",
        symbol: "k4",
        law: Some(LawKind::Ppc),
        get: |i| i.law.gain("law.k4"),
        set: |i, x| i.law.set_gain("law.k4", x),
    },
    ParamDef {
        key: "law.kp",
        flag: "kp",
        kind: ParamKind::Number,
        unit: "N m/rad",
        label: "kp (N m/rad)",
        symbol: "kp",
        law: Some(LawKind::Pid),
        get: |i| i.law.gain("law.kp"),
        set: |i, x| i.law.set_gain("law.kp", x),
    },
    ParamDef {
        key: "law.kd",
        flag: "kd",
        kind: ParamKind::Number,
        unit: "N m s/rad",
        label: "kd (N m s/rad)",
        symbol: "kd",
        law: Some(LawKind::Pid),
        get: |i| i.law.gain("law.kd"),
        set: |i, x| i.law.set_gain("law.kd", x),
    },
    ParamDef {
        key: "law.ki",
        flag: "ki",
        kind: ParamKind::Number,
        unit: "N m/(rad s)",
        label: "ki (N m/(rad s))",
        symbol: "ki",
        law: Some(LawKind::Pid),
        get: |i| i.law.gain("law.ki"),
        set: |i, x| i.law.set_gain("law.ki", x),
    },
    ParamDef {
        key: "und.noise_sine_amp",
        flag: "noise-sine-amp",
        kind: ParamKind::Number,
        unit: "rad",
        label: "noise sine amplitude (rad)",
        symbol: "noise amplitude",
        law: None,
        get: |i| Some(i.und.noise.sine_amp),
        set: |i, x| {
            i.und.noise.sine_amp = x;
            true
        },
    },
    ParamDef {
        key: "und.noise_sine_freq",
        flag: "noise-sine-freq",
        kind: ParamKind::Number,
        unit: "rad/s",
        label: "noise sine frequency (rad/s)",
        symbol: "noise_sine_freq",
        law: None,
        get: |i| Some(i.und.noise.sine_freq),
        set: |i, x| {
            i.und.noise.sine_freq = x;
            true
        },
    },
    ParamDef {
        key: "und.noise_random_std",
        flag: "noise-random-std",
        kind: ParamKind::Number,
        unit: "rad",
        label: "random noise std (rad)",
        symbol: "noise std",
        law: None,
        get: |i| Some(i.und.noise.random_std),
        set: |i, x| {
            i.und.noise.random_std = x;
            true
        },
    },
    ParamDef {
        key: "und.noise_random_interval_s",
        flag: "noise-random-interval-s",
        kind: ParamKind::Number,
        unit: "s",
        label: "random noise knot spacing (s)",
        symbol: "noise_random_interval_s",
        law: None,
        get: |i| Some(i.und.noise.random_interval_s),
        set: |i, x| {
            i.und.noise.random_interval_s = x;
            true
        },
    },
    ParamDef {
        key: "und.torque_delay_s",
        flag: "torque-delay-s",
        kind: ParamKind::Number,
        unit: "s",
        label: "torque delay (s)",
        symbol: "delay",
        law: None,
        get: |i| Some(i.und.torque_delay_s),
        set: |i, x| {
            i.und.torque_delay_s = x;
            true
        },
    },
    ParamDef {
        key: "und.noise_seed",
        flag: "seed",
        kind: ParamKind::Integer,
        unit: "integer",
        label: "noise seed",
        symbol: "noise_seed",
        law: None,
        get: |i| Some(i.und.noise.seed as f64),
        set: |i, x| {
            i.und.noise.seed = x as u32;
            true
        },
    },
    ParamDef {
        key: "plant.zeta",
        flag: "zeta",
        kind: ParamKind::Number,
        unit: "1",
        label: "modal damping ratio zeta",
        symbol: "zeta",
        law: None,
        get: |i| Some(i.plant.zeta),
        set: |i, x| {
            i.plant.zeta = x;
            true
        },
    },
    ParamDef {
        key: "act.tau_max_nm",
        flag: "tau-max-nm",
        kind: ParamKind::Number,
        unit: "N m",
        label: "actuator torque limit (N m; inf: none)",
        symbol: "tau_max",
        law: None,
        // No limit (`inf`, the default) is an empty cell: metrics.csv holds finite numbers only.
        get: |i| i.act.tau_max_nm.is_finite().then_some(i.act.tau_max_nm),
        set: |i, x| {
            i.act.tau_max_nm = x;
            true
        },
    },
    ParamDef {
        key: "act.tau_rate_max_nm_s",
        flag: "tau-rate-max-nm-s",
        kind: ParamKind::Number,
        unit: "N m/s",
        label: "actuator torque slew-rate limit (N m/s; inf: none)",
        symbol: "tau_rate_max",
        law: None,
        get: |i| {
            let r = i.act.tau_rate_max_nm_s;
            r.is_finite().then_some(r)
        },
        set: |i, x| {
            i.act.tau_rate_max_nm_s = x;
            true
        },
    },
    // Rows added after the ones above, so that the columns before them keep their order.
    ParamDef {
        key: "und.rate_bias",
        flag: "rate-bias",
        kind: ParamKind::Number,
        unit: "rad/s",
        label: "rate sensor bias (rad/s)",
        symbol: "rate bias",
        law: None,
        get: |i| Some(i.und.rate_bias),
        set: |i, x| {
            i.und.rate_bias = x;
            true
        },
    },
    ParamDef {
        key: "und.rate_noise_std",
        flag: "rate-noise-std",
        kind: ParamKind::Number,
        unit: "rad/s",
        label: "rate noise std (rad/s)",
        symbol: "rate noise std",
        law: None,
        get: |i| Some(i.und.rate_noise_std),
        set: |i, x| {
            i.und.rate_noise_std = x;
            true
        },
    },
    ParamDef {
        key: "act.f_max_n",
        flag: "f-max-n",
        kind: ParamKind::Number,
        unit: "N",
        label: "tip-force limit (N; inf: none)",
        symbol: "f_max",
        law: None,
        get: |i| i.act.f_max_n.is_finite().then_some(i.act.f_max_n),
        set: |i, x| {
            i.act.f_max_n = x;
            true
        },
    },
    ParamDef {
        key: "control.sample_period_s",
        flag: "sample-period-s",
        kind: ParamKind::Number,
        unit: "s",
        label: "controller sample period (s; 0: continuous)",
        symbol: "T_s",
        law: None,
        get: |i| Some(i.control.sample_period_s),
        set: |i, x| {
            i.control.sample_period_s = x;
            true
        },
    },
];

/// The gain keys of `law` (its tagged rows), in registry order.
pub fn gains_of(law: LawKind) -> impl Iterator<Item = &'static str> {
    PARAMS
        .iter()
        .filter(move |d| d.law == Some(law))
        .map(|d| d.key)
}

/// The gain keys of every law, in registry order (the laws in [`LawKind::ALL`] order).
pub fn gain_keys() -> impl Iterator<Item = &'static str> {
    LawKind::ALL.into_iter().flat_map(gains_of)
}

/// The registry row of parameter `key`.
pub fn param(key: &str) -> Option<&'static ParamDef> {
    PARAMS.iter().find(|d| d.key == key)
}

/// Number of rows of `kind`.
pub const fn count(kind: ParamKind) -> usize {
    let (mut i, mut n) = (0, 0);
    while i < PARAMS.len() {
        n += same_kind(PARAMS[i].kind, kind) as usize;
        i += 1;
    }
    n
}

/// The keys of the rows of `kind`, in registry order (`N` = [`count`]`(kind)`).
pub const fn keys_of<const N: usize>(kind: ParamKind) -> [&'static str; N] {
    let mut out = [""; N];
    let (mut i, mut n) = (0, 0);
    while i < PARAMS.len() {
        if same_kind(PARAMS[i].kind, kind) {
            out[n] = PARAMS[i].key;
            n += 1;
        }
        i += 1;
    }
    out
}

const fn same_kind(a: ParamKind, b: ParamKind) -> bool {
    a as u8 == b as u8
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::keys;

    /// The lists derived from the registry agree with it, and the accessors with each other.
    #[test]
    fn derived_lists_agree_with_the_registry() {
        let pinned = [
            "plant.l",
            "plant.r",
            "plant.ei",
            "plant.rho_m",
            "plant.ih",
            "envelope.rho_0",
            "envelope.rho_inf",
            "envelope.beta",
            "envelope.theta_d",
            "law.k1",
            "law.k2",
            "law.k3",
            "law.k4",
            "law.kp",
            "law.kd",
            "law.ki",
            "und.noise_sine_amp",
            "und.noise_sine_freq",
            "und.noise_random_std",
            "und.noise_random_interval_s",
            "und.torque_delay_s",
            // Issue 25's rows, after the older ones.
            "plant.zeta",
            "act.tau_max_nm",
            "act.tau_rate_max_nm_s",
            "und.rate_bias",
            "und.rate_noise_std",
            "act.f_max_n",
            "control.sample_period_s",
        ];
        assert_eq!(
            keys::NUMERIC_KEYS[..pinned.len()],
            pinned,
            "existing columns keep their order"
        );
        assert_eq!(keys::INTEGER_KEYS, ["und.noise_seed"]);
        let presets: Vec<&str> = PARAMS
            .iter()
            .filter(|d| d.kind == ParamKind::Preset)
            .map(|d| d.key)
            .collect();
        let mut listed = keys::PRESET_KEYS.to_vec();
        listed.sort_unstable();
        let mut sorted = presets.clone();
        sorted.sort_unstable();
        assert_eq!(listed, sorted, "PRESET_KEYS names the preset rows");
        assert_eq!(keys::UNITS.len(), PARAMS.len());
        let names: Vec<&str> = LawKind::ALL.iter().map(|k| k.name()).collect();
        assert_eq!(
            param("law").unwrap().unit,
            names.join("/"),
            "the law row's unit"
        );
        assert!(PARAMS
            .iter()
            .all(|d| d.law.is_none() || d.key.starts_with("law.")));
        for (i, d) in PARAMS.iter().enumerate() {
            assert!(
                PARAMS[..i].iter().all(|e| e.key != d.key),
                "`{}` twice",
                d.key
            );
            assert_eq!(keys::UNITS[i], (d.key, d.unit));
            assert_eq!(crate::plot::labels::parameter(d.key), d.label);
            assert_eq!(crate::plot::labels::symbol(d.key), d.symbol);
            assert!(keys::is_known(d.key));
        }
    }

    /// get and set agree on every numeric key of every law; the other laws' gains are refused.
    #[test]
    fn every_row_reads_and_writes_its_field_for_every_law() {
        // A row tagged with a law is a gain of that law only; an untagged one every law has.
        for law in LawKind::ALL {
            let mut inst = Instance::paper_law(1, law, false).unwrap();
            for (k, d) in PARAMS
                .iter()
                .filter(|d| d.kind == ParamKind::Number)
                .enumerate()
            {
                let x = 1.25 + k as f64;
                let has = d.law.is_none_or(|l| l == law);
                // An absent actuator limit (`inf`) has no value, and is settable.
                let absent = d.key.starts_with("act.");
                assert_eq!((d.get)(&inst).is_some() || absent, has, "{law} {}", d.key);
                assert_eq!(
                    keys::set(&mut inst, d.key, &keys::Value::Number(x)).is_ok(),
                    has,
                    "{law} {}",
                    d.key
                );
                if has {
                    assert_eq!(keys::get(&inst, d.key), Some(x), "{law} {}", d.key);
                }
            }
            // A law's gains (the laws' table, `params::laws`) are exactly its gain rows, in order:
            // a new law, or a new gain, fails here until both are written.
            let table: Vec<&str> = inst.law.gains().into_iter().map(|(k, _)| k).collect();
            let rows: Vec<&str> = gains_of(law).collect();
            assert_eq!(
                table, rows,
                "{law}: the table's gains vs the registry's gain rows"
            );
            keys::set(&mut inst, "und.noise_seed", &keys::Value::Integer(77)).unwrap();
            assert_eq!(inst.und.noise.seed, 77);
            assert_eq!(keys::columns(&inst).len(), keys::column_names().len());
        }
    }
}
