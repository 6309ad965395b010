//! The parameter keys of sweep files, metrics.csv and instance CSV lists: one name per field of
//! an instance, named as in [`crate::params`] (`plant.l`, `envelope.rho_inf`, `law.k1`, ...), plus
//! the presets `case`, `law` and `und`.

use super::registry::{self, param, ParamKind, PARAMS};
use crate::error::InvalidValue;
use crate::params::{Instance, LawKind};

/// Numeric parameter keys, in the column order of `metrics.csv` (the `Number` rows of
/// [`PARAMS`]).
pub const NUMERIC_KEYS: [&str; registry::count(ParamKind::Number)] =
    registry::keys_of(ParamKind::Number);

/// The unit of every parameter column of `metrics.csv` (`DIR/run.toml`'s `[units]`), in
/// [`PARAMS`] order.
pub const UNITS: [(&str, &str); PARAMS.len()] = {
    let mut out = [("", ""); PARAMS.len()];
    let mut i = 0;
    while i < PARAMS.len() {
        out[i] = (PARAMS[i].key, PARAMS[i].unit);
        i += 1;
    }
    out
};

/// Integer keys (the `Integer` rows of [`PARAMS`]).
pub const INTEGER_KEYS: [&str; registry::count(ParamKind::Integer)] =
    registry::keys_of(ParamKind::Integer);

/// Preset keys: `case` (1 or 2: the paper's gains), `law` (`ppc` or `pid`), `und` (true: the
/// paper's UND plant, noise and delay). The `Preset` rows of [`PARAMS`], in the order error
/// messages list them (a test checks they are the same keys).
pub const PRESET_KEYS: [&str; 3] = ["case", "law", "und"];

/// Whether `key` names something an instance can be given.
pub fn is_known(key: &str) -> bool {
    NUMERIC_KEYS.contains(&key) || INTEGER_KEYS.contains(&key) || PRESET_KEYS.contains(&key)
}

/// One value a key can take.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A real number.
    Number(f64),
    /// An integer (integer keys and `case`; numeric keys take it as a number).
    Integer(i64),
    /// A string (`law`: `ppc` or `pid`).
    Text(String),
    /// A boolean (`und`).
    Bool(bool),
    /// A factor on the value the instance has so far (a relative draw: `1 + u`).
    Scale(f64),
}

impl Value {
    /// As a TOML value, for files flexsweep writes (`best.toml`, `worst.toml`): numbers exactly.
    pub fn to_toml(&self) -> toml::Value {
        match self {
            Value::Number(x) | Value::Scale(x) => toml::Value::Float(*x),
            Value::Integer(i) => toml::Value::Integer(*i),
            Value::Text(t) => toml::Value::String(t.clone()),
            Value::Bool(b) => toml::Value::Boolean(*b),
        }
    }

    /// The value as error messages quote it (`1.0`, `"ppc"`, `x 1.1` for a scale).
    pub fn describe(&self) -> String {
        match self {
            // `{x:?}` keeps the point: `case = 1.0` reads "found 1.0", not "found 1".
            Value::Number(x) => format!("{x:?}"),
            Value::Integer(x) => format!("{x}"),
            Value::Text(s) => format!("\"{s}\""),
            Value::Bool(b) => format!("{b}"),
            Value::Scale(f) => format!("x {f}"),
        }
    }
    fn number(&self) -> Option<f64> {
        match self {
            Value::Number(x) => Some(*x),
            Value::Integer(i) => Some(*i as f64),
            _ => None,
        }
    }
}

/// Applies preset keys (`case`, `law`, `und`) of one instance's assignment: returns the starting
/// instance. Errors say what was expected.
pub fn preset_instance(
    case: &Value,
    law: &Value,
    und: &Value,
) -> Result<Instance, (&'static str, String)> {
    let case_n = match case {
        Value::Integer(c @ 1..=2) => *c as u32,
        v => {
            return Err((
                "case",
                format!(
                    "expected 1 or 2 (the paper's gain cases), found {}",
                    v.describe()
                ),
            ))
        }
    };
    let law_k = match law {
        Value::Text(s) => s.parse::<LawKind>().map_err(|e| ("law", e.0))?,
        v => {
            return Err((
                "law",
                format!("expected {}, found {}", LawKind::expected(), v.describe()),
            ))
        }
    };
    let und_b = match und {
        Value::Bool(b) => *b,
        v => {
            return Err((
                "und",
                format!("expected true or false, found {}", v.describe()),
            ))
        }
    };
    Ok(Instance::paper_law(case_n, law_k, und_b).expect("presets checked"))
}

/// Sets one numeric or integer key on an instance. Gains of the other law are refused.
pub fn set(inst: &mut Instance, key: &str, value: &Value) -> Result<(), InvalidValue> {
    set_value(inst, key, value).map_err(InvalidValue)
}

fn set_value(inst: &mut Instance, key: &str, value: &Value) -> Result<(), String> {
    let def = param(key).filter(|d| d.kind != ParamKind::Preset);
    if let Some(d) = def.filter(|d| d.kind == ParamKind::Integer) {
        return match value {
            Value::Integer(i) if (0..=u32::MAX as i64).contains(i) => {
                (d.set)(inst, *i as f64);
                Ok(())
            }
            v => Err(format!(
                "expected an integer in 0..=4294967295, found {}",
                v.describe()
            )),
        };
    }
    let x = match value {
        // Relative to the value so far (the preset, [base] or an axis): a gain of the other law has none.
        Value::Scale(f) => {
            get(inst, key).ok_or_else(|| {
                format!(
                    "`{key}` has no value on a `{}` instance to draw around",
                    inst.law.name()
                )
            })? * f
        }
        _ => value
            .number()
            .ok_or_else(|| format!("expected a number, found {}", value.describe()))?,
    };
    let Some(d) = def else {
        return Err(format!("unknown parameter `{key}`"));
    };
    if !(d.set)(inst, x) {
        // law.k1..law.k4 belong to the proposed law, law.kp/kd/ki to PID.
        let ppc_gain =
            key.len() == 6 && key.starts_with("law.k") && key.as_bytes()[5].is_ascii_digit();
        return Err(format!(
            "`{key}` is a gain of the {} law, but this instance uses `{}`",
            if ppc_gain { "proposed (ppc)" } else { "PID" },
            inst.law.name()
        ));
    }
    Ok(())
}

/// The parameter columns of `metrics.csv`: the law, then every numeric key (empty for gains of the
/// other law), then the noise seed. Values in Rust's shortest round-trip form (exact).
pub fn columns(inst: &Instance) -> Vec<String> {
    let mut out = vec![inst.law.name().to_string()];
    for key in NUMERIC_KEYS {
        out.push(get(inst, key).map(|x| format!("{x}")).unwrap_or_default());
    }
    out.push(inst.und.noise.seed.to_string());
    out
}

/// The value of numeric parameter `key` of an instance (None for a gain of the other law).
pub fn get(inst: &Instance, key: &str) -> Option<f64> {
    param(key)
        .filter(|d| d.kind == ParamKind::Number)
        .and_then(|d| (d.get)(inst))
}

/// Header of [`columns`].
pub fn column_names() -> Vec<&'static str> {
    let mut v = vec!["law"];
    v.extend(NUMERIC_KEYS);
    v.extend(INTEGER_KEYS);
    v
}
