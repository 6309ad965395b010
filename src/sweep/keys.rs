//! The parameter keys of sweep files, metrics.csv and instance CSV lists: one name per field of
//! an instance, named as in [`crate::params`] (`plant.l`, `envelope.rho_inf`, `law.k1`, ...), plus
//! the presets `case`, `law` and `und`.

use crate::error::InvalidValue;
use crate::params::{Instance, Law};

/// Numeric parameter keys, in the column order of `metrics.csv`.
pub const NUMERIC_KEYS: [&str; 21] = [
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
];

/// The unit of every parameter column of `metrics.csv` (`DIR/run.toml`'s `[units]`).
pub const UNITS: [(&str, &str); 25] = [
    ("case", "1 or 2"),
    ("und", "true/false"),
    ("law", "ppc/pid"),
    ("plant.l", "m"),
    ("plant.r", "m"),
    ("plant.ei", "N m^2"),
    ("plant.rho_m", "kg/m"),
    ("plant.ih", "kg m^2"),
    ("envelope.rho_0", "rad"),
    ("envelope.rho_inf", "rad"),
    ("envelope.beta", "1/s"),
    ("envelope.theta_d", "rad"),
    ("law.k1", "N m/rad"),
    ("law.k2", "N m rad"),
    ("law.k3", "N m s/rad"),
    ("law.k4", "N s/m"),
    ("law.kp", "N m/rad"),
    ("law.kd", "N m s/rad"),
    ("law.ki", "N m/(rad s)"),
    ("und.noise_sine_amp", "rad"),
    ("und.noise_sine_freq", "rad/s"),
    ("und.noise_random_std", "rad"),
    ("und.noise_random_interval_s", "s"),
    ("und.torque_delay_s", "s"),
    ("und.noise_seed", "integer"),
];

/// Integer keys.
pub const INTEGER_KEYS: [&str; 1] = ["und.noise_seed"];

/// Preset keys: `case` (1 or 2: the paper's gains), `law` (`ppc` or `pid`), `und` (true: the
/// paper's UND plant, noise and delay).
pub const PRESET_KEYS: [&str; 3] = ["case", "law", "und"];

/// Whether `key` names something an instance can be given.
pub fn is_known(key: &str) -> bool {
    NUMERIC_KEYS.contains(&key) || INTEGER_KEYS.contains(&key) || PRESET_KEYS.contains(&key)
}

/// One value a key can take.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Number(f64),
    Integer(i64),
    Text(String),
    Bool(bool),
    /// A factor on the value the instance has so far (a relative draw: `1 + u`).
    Scale(f64),
}

impl Value {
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
pub fn preset_instance(case: &Value, law: &Value, und: &Value) -> Result<Instance, (&'static str, String)> {
    let case_n = match case {
        Value::Integer(c @ 1..=2) => *c as u32,
        v => return Err(("case", format!("expected 1 or 2 (the paper's gain cases), found {}", v.describe()))),
    };
    let law_s = match law {
        Value::Text(s) if s == "ppc" || s == "pid" => s.as_str(),
        v => return Err(("law", format!("expected \"ppc\" or \"pid\", found {}", v.describe()))),
    };
    let und_b = match und {
        Value::Bool(b) => *b,
        v => return Err(("und", format!("expected true or false, found {}", v.describe()))),
    };
    Ok(Instance::paper(case_n, law_s, und_b).expect("presets checked"))
}

/// Sets one numeric or integer key on an instance. Gains of the other law are refused.
pub fn set(inst: &mut Instance, key: &str, value: &Value) -> Result<(), InvalidValue> {
    set_value(inst, key, value).map_err(InvalidValue)
}

fn set_value(inst: &mut Instance, key: &str, value: &Value) -> Result<(), String> {
    if INTEGER_KEYS.contains(&key) {
        return match value {
            Value::Integer(i) if (0..=u32::MAX as i64).contains(i) => {
                inst.und.noise.seed = *i as u32;
                Ok(())
            }
            v => Err(format!("expected an integer in 0..=4294967295, found {}", v.describe())),
        };
    }
    let x = match value {
        // Relative to the value so far (the preset, [base] or an axis): a gain of the other law has none.
        Value::Scale(f) => get(inst, key).ok_or_else(|| format!("`{key}` has no value on a `{}` instance to draw around", inst.law.name()))? * f,
        _ => value.number().ok_or_else(|| format!("expected a number, found {}", value.describe()))?,
    };
    let law_name = inst.law.name();
    // law.k1..law.k4 belong to the proposed law, law.kp/kd/ki to PID.
    let ppc_gain = key.len() == 6 && key.starts_with("law.k") && key.as_bytes()[5].is_ascii_digit();
    let wrong_law = || format!("`{key}` is a gain of the {} law, but this instance uses `{law_name}`", if ppc_gain { "proposed (ppc)" } else { "PID" });
    match key {
        "plant.l" => inst.plant.l = x,
        "plant.r" => inst.plant.r = x,
        "plant.ei" => inst.plant.ei = x,
        "plant.rho_m" => inst.plant.rho_m = x,
        "plant.ih" => inst.plant.ih = x,
        "envelope.rho_0" => inst.envelope.rho_0 = x,
        "envelope.rho_inf" => inst.envelope.rho_inf = x,
        "envelope.beta" => inst.envelope.beta = x,
        "envelope.theta_d" => inst.envelope.theta_d = x,
        "law.k1" | "law.k2" | "law.k3" | "law.k4" => match &mut inst.law {
            Law::Ppc(g) => match key {
                "law.k1" => g.k1 = x,
                "law.k2" => g.k2 = x,
                "law.k3" => g.k3 = x,
                _ => g.k4 = x,
            },
            Law::Pid(_) => return Err(wrong_law()),
        },
        "law.kp" | "law.kd" | "law.ki" => match &mut inst.law {
            Law::Pid(g) => match key {
                "law.kp" => g.kp = x,
                "law.kd" => g.kd = x,
                _ => g.ki = x,
            },
            Law::Ppc(_) => return Err(wrong_law()),
        },
        "und.noise_sine_amp" => inst.und.noise.sine_amp = x,
        "und.noise_sine_freq" => inst.und.noise.sine_freq = x,
        "und.noise_random_std" => inst.und.noise.random_std = x,
        "und.noise_random_interval_s" => inst.und.noise.random_interval_s = x,
        "und.torque_delay_s" => inst.und.torque_delay_s = x,
        other => return Err(format!("unknown parameter `{other}`")),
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
    match key {
        "plant.l" => Some(inst.plant.l),
        "plant.r" => Some(inst.plant.r),
        "plant.ei" => Some(inst.plant.ei),
        "plant.rho_m" => Some(inst.plant.rho_m),
        "plant.ih" => Some(inst.plant.ih),
        "envelope.rho_0" => Some(inst.envelope.rho_0),
        "envelope.rho_inf" => Some(inst.envelope.rho_inf),
        "envelope.beta" => Some(inst.envelope.beta),
        "envelope.theta_d" => Some(inst.envelope.theta_d),
        "law.k1" | "law.k2" | "law.k3" | "law.k4" => match inst.law {
            Law::Ppc(g) => Some(match key {
                "law.k1" => g.k1,
                "law.k2" => g.k2,
                "law.k3" => g.k3,
                _ => g.k4,
            }),
            Law::Pid(_) => None,
        },
        "law.kp" | "law.kd" | "law.ki" => match inst.law {
            Law::Pid(g) => Some(match key {
                "law.kp" => g.kp,
                "law.kd" => g.kd,
                _ => g.ki,
            }),
            Law::Ppc(_) => None,
        },
        "und.noise_sine_amp" => Some(inst.und.noise.sine_amp),
        "und.noise_sine_freq" => Some(inst.und.noise.sine_freq),
        "und.noise_random_std" => Some(inst.und.noise.random_std),
        "und.noise_random_interval_s" => Some(inst.und.noise.random_interval_s),
        "und.torque_delay_s" => Some(inst.und.torque_delay_s),
        _ => None,
    }
}

/// Header of [`columns`].
pub fn column_names() -> Vec<&'static str> {
    let mut v = vec!["law"];
    v.extend(NUMERIC_KEYS);
    v.extend(INTEGER_KEYS);
    v
}
