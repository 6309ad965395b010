//! The instance table of a sweep, by random access: instance `id` is built from the file's
//! sections when it is asked for (`[base]`, its axis point, its random sample, its CSV row), never
//! held as a whole. A sweep of 10^8 instances so holds only its CSV rows and, for a Latin
//! hypercube, one permutation per drawn dimension (4 bytes per sample each).
//!
//! Ids nest as `sweeps/README.md` says: axis points (product: the last axis fastest; zip: one
//! value of every axis per point), then random samples, then CSV rows:
//! `id = (point * samples + sample) * rows + row`.

use super::keys::Value;
use super::sample::Draws;
use super::spec::{Combine, Ctx, Preset, SweepError};
use crate::params::Instance;

/// The expanded instance table, computed per instance (see the module doc).
#[derive(Debug, Clone)]
pub struct InstanceTable {
    /// `[base]`: (key, value), applied first.
    pub(super) base: Vec<(String, Value)>,
    /// `[axes]`: (key, values), in file order.
    pub(super) axes: Vec<(String, Vec<Value>)>,
    pub(super) combine: Combine,
    /// `[random]`: the drawn keys, whether each is relative (`rel_uniform`), and the draws.
    pub(super) random_keys: Vec<String>,
    pub(super) relative: Vec<bool>,
    pub(super) draws: Option<(Draws, usize)>,
    /// `[instances]`: the CSV columns and rows.
    pub(super) csv_keys: Vec<String>,
    pub(super) csv_rows: Vec<Vec<Value>>,
    /// The sweep seed (every instance's default noise seed).
    pub(super) seed: u64,
    /// Whether `case` / `und` are columns of `metrics.csv` (the file sets them).
    pub(super) preset_columns: Vec<&'static str>,
}

impl InstanceTable {
    /// Axis points.
    fn points(&self) -> Option<usize> {
        super::spec::axes_total(&self.axes, self.combine)
    }
    fn samples(&self) -> usize {
        self.draws.as_ref().map_or(1, |(_, n)| *n)
    }
    fn rows(&self) -> usize {
        self.csv_rows.len().max(1)
    }

    /// Instances in the table, `None` when the count overflows.
    pub fn checked_len(&self) -> Option<usize> {
        self.points()?
            .checked_mul(self.samples())?
            .checked_mul(self.rows())
    }

    /// Instances in the table (the parser refused tables whose count overflows).
    pub fn len(&self) -> usize {
        self.checked_len().expect("the parser bounds the table")
    }

    /// Whether the table has no instances.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The assignment of instance `id`, in application order: (section, key, value).
    fn assignment(&self, id: usize) -> Vec<(&str, &str, Value)> {
        let (rows, samples) = (self.rows(), self.samples());
        let (c, r, mut point) = (id % rows, (id / rows) % samples, id / rows / samples);
        let mut assign: Vec<(&str, &str, Value)> = Vec::with_capacity(
            self.base.len() + self.axes.len() + self.random_keys.len() + self.csv_keys.len(),
        );
        for (k, v) in &self.base {
            assign.push(("base", k, v.clone()));
        }
        // Product: the mixed-radix digits of the point, the last axis fastest.
        let mut index = vec![point; self.axes.len()];
        if self.combine == Combine::Product {
            for (a, (_, vals)) in self.axes.iter().enumerate().rev() {
                index[a] = point % vals.len();
                point /= vals.len();
            }
        }
        for (a, (k, vals)) in self.axes.iter().enumerate() {
            assign.push(("axes", k, vals[index[a]].clone()));
        }
        if let Some((draws, _)) = &self.draws {
            for ((k, x), rel) in self
                .random_keys
                .iter()
                .zip(draws.row(r))
                .zip(&self.relative)
            {
                assign.push((
                    "random",
                    k,
                    if *rel {
                        Value::Scale(1.0 + x)
                    } else {
                        Value::Number(x)
                    },
                ));
            }
        }
        if !self.csv_rows.is_empty() {
            for (k, v) in self.csv_keys.iter().zip(&self.csv_rows[c]) {
                assign.push(("instances", k, v.clone()));
            }
        }
        assign
    }

    /// Instance `id`, built and validated; errors name the file, line and key through `cx`.
    pub(super) fn try_instance(&self, cx: &Ctx, id: usize) -> Result<Instance, SweepError> {
        super::spec::build_instance(cx, &self.assignment(id), id, self.seed)
    }

    /// Instance `id < len()` (every instance was validated when the file was read).
    pub fn instance(&self, id: usize) -> Instance {
        let cx = Ctx {
            file: String::new(),
            text: "",
        };
        self.try_instance(&cx, id)
            .expect("every instance of the table was validated when the sweep was read")
    }

    /// The paper preset instance `id` was built from (the last `case` and `und` assigned;
    /// defaults 1 and false).
    pub fn preset(&self, id: usize) -> Preset {
        let assign = self.assignment(id);
        let last = |key: &str| {
            assign
                .iter()
                .rev()
                .find(|(_, k, _)| *k == key)
                .map(|(_, _, v)| v.clone())
        };
        let case = match last("case") {
            Some(Value::Integer(c)) => c as u8,
            _ => 1,
        };
        let und = matches!(last("und"), Some(Value::Bool(true)));
        Preset { case, und }
    }

    /// The values of the preset columns for instance `id`, as written to `metrics.csv`.
    pub fn preset_fields(&self, id: usize) -> Vec<String> {
        if self.preset_columns.is_empty() {
            return Vec::new();
        }
        let p = self.preset(id);
        self.preset_columns
            .iter()
            .map(|c| {
                if *c == "case" {
                    p.case.to_string()
                } else {
                    p.und.to_string()
                }
            })
            .collect()
    }

    /// Bytes the table holds whatever its length: the CSV rows' values and the Latin-hypercube
    /// permutations (an estimate: values at their in-memory size).
    pub fn held_bytes(&self) -> u64 {
        let csv = self.csv_rows.len() * self.csv_keys.len() * std::mem::size_of::<Value>();
        let lhs = self
            .draws
            .as_ref()
            .map_or(0, |(d, n)| d.bytes_per_sample() * n);
        (csv + lhs) as u64
    }
}

/// The instances `ids` of `table`, built in parallel (rows in the order of `ids`).
pub fn instances_of(table: &InstanceTable, ids: &[usize]) -> Vec<Instance> {
    use rayon::prelude::*;
    ids.par_iter()
        .with_min_len(256)
        .map(|&id| table.instance(id))
        .collect()
}
