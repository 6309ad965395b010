//! The control laws: one table, [`laws!`] below, declares each law's kind, name, gains (with their
//! units and the paper's values) and the ranges its random gains are drawn from. The kind
//! ([`LawKind`]), the law with its gains ([`Law`]), the gains' structs, the presets, the
//! validation and the random draws are generated from it, so that adding a law is one entry here,
//! its gain rows in the sweep registry and its law function (its affine form for the kernels,
//! [`crate::kernels::shared::control::AffineLaw`], and the truth tier's own law): see
//! `docs/extending.md`.

use super::{non_negative, within, InvalidValue, ParamError, MAX_GAIN};
use crate::sampling::SplitMix64;

/// Which random gains [`LawKind::random_gains`] draws.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GainRanges {
    /// The conformance check's (`flexsweep conform`): wide, to exercise every branch.
    Conformance,
    /// Like the sweeps' (tests, examples, the convergence tables): gains a user would try.
    SweepLike,
}

/// Counts the identifiers given (the length of [`LawKind::ALL`]).
macro_rules! count {
    () => { 0usize };
    ($head:ident $($tail:ident)*) => { 1usize + count!($($tail)*) };
}

/// The laws' table. Each entry: the law's doc, `Kind = "name"`, the doc and name of its gains'
/// struct, then each gain: its doc, its field, its values in the paper's cases 1 and 2, and the
/// uniform ranges of its conformance and sweep-like draws (drawn in the order written).
macro_rules! laws {
    ($(
        $(#[doc = $doc:literal])*
        $kind:ident = $name:literal,
        $(#[doc = $gains_doc:literal])*
        $gains:ident {
            $(
                $(#[doc = $gain_doc:literal])*
                $gain:ident: case [$case1:expr, $case2:expr],
                    conform [$c_lo:expr, $c_hi:expr], sweep [$s_lo:expr, $s_hi:expr];
            )+
        }
    )+) => {
        /// The kind of a control law, without its gains. Every list of laws is derived from
        /// [`LawKind::ALL`]: the command line's `--law` values, the sweep files' and instance
        /// lists' `law` values (and the messages that list them), each law's gain keys (the
        /// registry rows tagged with their law in the sweep registry) and the random laws of the
        /// conformance draws.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum LawKind {
            $($(#[doc = $doc])* $kind,)+
        }

        $(
            $(#[doc = $gains_doc])*
            #[derive(Debug, Clone, Copy, PartialEq)]
            pub struct $gains {
                $($(#[doc = $gain_doc])* pub $gain: f64,)+
            }
        )+

        /// The control law of one instance with its gains.
        #[derive(Debug, Clone, Copy, PartialEq)]
        pub enum Law {
            $($(#[doc = $doc])* $kind($gains),)+
        }

        impl LawKind {
            /// Every law, in the order they are listed (the first is the default).
            pub const ALL: [LawKind; count!($($kind)+)] = [$(LawKind::$kind),+];

            /// The name in files and on the command line.
            pub const fn name(self) -> &'static str {
                match self {
                    $(LawKind::$kind => $name,)+
                }
            }

            /// The paper's gains of this law for `case` (1 or 2).
            pub fn preset(self, case: u32) -> Option<Law> {
                let column = match case {
                    1 => 0,
                    2 => 1,
                    _ => return None,
                };
                Some(match self {
                    $(LawKind::$kind => Law::$kind($gains {
                        $($gain: [$case1, $case2][column],)+
                    }),)+
                })
            }

            /// Random gains of this law, each uniform over its range in `ranges`, drawn in the
            /// order the table lists them.
            pub fn random_gains(self, rng: &mut SplitMix64, ranges: GainRanges) -> Law {
                let conform = ranges == GainRanges::Conformance;
                match self {
                    $(LawKind::$kind => Law::$kind($gains {
                        $($gain: if conform {
                            rng.uniform($c_lo, $c_hi)
                        } else {
                            rng.uniform($s_lo, $s_hi)
                        },)+
                    }),)+
                }
            }
        }

        impl Law {
            /// The law's kind.
            pub fn kind(&self) -> LawKind {
                match self {
                    $(Law::$kind(_) => LawKind::$kind,)+
                }
            }

            /// The gain `key` (`law.k1`, ...), or None when this law has no such gain.
            pub fn gain(&self, key: &str) -> Option<f64> {
                match self {
                    $(Law::$kind(g) => {
                        $(if key == concat!("law.", stringify!($gain)) {
                            return Some(g.$gain);
                        })+
                    })+
                }
                None
            }

            /// Sets the gain `key` to `x`; false when this law has no such gain.
            pub fn set_gain(&mut self, key: &str, x: f64) -> bool {
                match self {
                    $(Law::$kind(g) => {
                        $(if key == concat!("law.", stringify!($gain)) {
                            g.$gain = x;
                            return true;
                        })+
                    })+
                }
                false
            }

            /// Every gain as (its key, its value), in the table's order.
            pub fn gains(&self) -> Vec<(&'static str, f64)> {
                match self {
                    $(Law::$kind(g) => vec![$((concat!("law.", stringify!($gain)), g.$gain)),+],)+
                }
            }
        }
    };
}

laws! {
    /// The proposed prescribed-performance boundary controller, `ppc` (the default).
    Ppc = "ppc",
    /// Gains of the proposed boundary controller (paper eqs. 41-42):
    /// `tau = -k1 e - k2 rho eps / (rho^2 - e^2) - k3 e_t`, `f = -k4 z_t(l, t)`.
    PpcGains {
        /// Proportional gain `k1`, N m/rad.
        k1: case [20.0, 25.0], conform [5.0, 40.0], sweep [10.0, 40.0];
        /// Barrier gain `k2`, N m rad (multiplies `rho eps / (rho^2 - e^2)`, which has units 1/rad).
        k2: case [0.1, 0.1], conform [0.01, 0.5], sweep [0.05, 0.3];
        /// Rate gain `k3`, N m s/rad.
        k3: case [250.0, 400.0], conform [100.0, 600.0], sweep [150.0, 500.0];
        /// Tip velocity feedback `k4`, N s/m.
        k4: case [1.0, 1.0], conform [0.0, 5.0], sweep [0.3, 3.0];
    }
    /// The PID baseline, `pid`: hub torque only, no tip force.
    Pid = "pid",
    /// Gains of the PID baseline: `tau = -kp e - kd e_t - ki int_0^t e dt`, `f = 0`.
    PidGains {
        /// Proportional gain `kp`, N m/rad.
        kp: case [25.0, 25.0], conform [5.0, 40.0], sweep [15.0, 40.0];
        /// Derivative gain `kd`, N m s/rad.
        kd: case [115.0, 750.0], conform [50.0, 800.0], sweep [80.0, 800.0];
        /// Integral gain `ki`, N m/(rad s).
        ki: case [0.5, 1.0], conform [0.0, 2.0], sweep [0.2, 1.5];
    }
}

impl Default for LawKind {
    /// The first law of the table, the proposed controller.
    fn default() -> Self {
        Self::ALL[0]
    }
}

impl LawKind {
    /// The names, quoted as in TOML, for messages: `"ppc" or "pid"`.
    pub fn expected() -> String {
        let quoted: Vec<String> = Self::ALL
            .iter()
            .map(|k| format!("\"{}\"", k.name()))
            .collect();
        match quoted.split_last() {
            Some((last, [])) => last.clone(),
            Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
            None => String::new(),
        }
    }

    /// One law drawn uniformly from [`LawKind::ALL`] with one draw of `rng` (for two laws, the
    /// first where `rng.chance(0.5)`).
    pub fn random(rng: &mut SplitMix64) -> Self {
        let n = Self::ALL.len();
        Self::ALL[((rng.unit() * n as f64) as usize).min(n - 1)]
    }
}

impl std::fmt::Display for LawKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for LawKind {
    type Err = InvalidValue;

    /// A law by its name; else `expected "ppc" or "pid", found "{s}"`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| InvalidValue(format!("expected {}, found \"{s}\"", Self::expected())))
    }
}

impl Law {
    /// The paper's gains for `case` (1 or 2) and the law named `law` (a [`LawKind`]'s name).
    pub fn preset(case: u32, law: &str) -> Option<Self> {
        law.parse::<LawKind>().ok()?.preset(case)
    }

    /// The law's name: its kind's ([`LawKind::name`]).
    pub fn name(&self) -> &'static str {
        self.kind().name()
    }

    /// Valid gains: each finite, in 0..=[`MAX_GAIN`].
    pub fn validate(&self) -> Result<(), ParamError> {
        for (f, v) in self.gains() {
            non_negative(f, v)?;
            within(f, v, 0.0, MAX_GAIN)?;
        }
        Ok(())
    }
}

impl Default for Law {
    fn default() -> Self {
        LawKind::default().preset(1).unwrap()
    }
}
