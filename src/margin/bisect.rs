//! Bracketing and bisection on the box scale s.
//!
//! From s = 1 the scale doubles while the oracle finds no violation (up to `s_max`) or halves
//! while it finds one (down to [`S_MIN`]); the bracket [s_lo, s_hi] is then halved until
//! s_hi - s_lo <= tolerance x s_hi. s_lo is the largest scale at which nothing was found, s_hi
//! the smallest at which a violation was.

use crate::error::Result;

/// Smallest scale tried: below it the margin is reported as "below S_MIN".
pub const S_MIN: f64 = 1.0 / 64.0;
/// Most oracle calls of one bracket (a safeguard; 2 % of s from [1, 2] takes about 8).
const MAX_LEVELS: usize = 40;

/// The oracle's answer at one scale.
#[derive(Debug, Clone)]
pub struct Level {
    /// The scale.
    pub s: f64,
    /// Whether a violation of the condition was found.
    pub fails: bool,
    /// The worst objective found (+inf: diverged).
    pub worst: f64,
    /// Where, in the axes' units of this scale's box.
    pub point: Vec<f64>,
    /// Where, normalised to this scale's box.
    pub u: Vec<f64>,
    /// Instance-runs spent at this scale.
    pub runs: usize,
}

/// A margin: the scales tried and the bracket they give.
#[derive(Debug, Clone)]
pub struct Bracket {
    /// Largest scale with no violation found (0 when none passed down to [`S_MIN`]).
    pub s_lo: f64,
    /// Smallest scale with a violation (none: nothing found up to `s_max`).
    pub s_hi: Option<f64>,
    /// Every scale tried, in order.
    pub levels: Vec<Level>,
}

impl Bracket {
    /// The level at s_hi (the witness of the margin), if any.
    pub fn witness(&self) -> Option<&Level> {
        let h = self.s_hi?;
        self.levels.iter().find(|l| l.fails && l.s == h)
    }
    /// The level at s_lo, if any passed.
    pub fn passed(&self) -> Option<&Level> {
        self.levels.iter().find(|l| !l.fails && l.s == self.s_lo)
    }
    /// Instance-runs of all its levels.
    pub fn runs(&self) -> usize {
        self.levels.iter().map(|l| l.runs).sum()
    }
}

/// Brackets and bisects the margin with `oracle(s, levels so far)`.
pub fn bracket(
    s_max: f64,
    tolerance: f64,
    mut oracle: impl FnMut(f64, &[Level]) -> Result<Level>,
) -> Result<Bracket> {
    let mut b = Bracket {
        s_lo: 0.0,
        s_hi: None,
        levels: Vec::new(),
    };
    let mut s = 1.0_f64.min(s_max);
    // Bracketing: double while passing, halve while failing.
    while b.levels.len() < MAX_LEVELS {
        let l = oracle(s, &b.levels)?;
        let fails = l.fails;
        b.levels.push(l);
        if fails {
            b.s_hi = Some(s);
            if b.s_lo > 0.0 || s <= S_MIN {
                break;
            }
            s = (s / 2.0).max(S_MIN);
        } else {
            b.s_lo = s;
            if b.s_hi.is_some() || s >= s_max {
                break;
            }
            s = (2.0 * s).min(s_max);
        }
    }
    // Bisection (not below S_MIN: a margin that small is reported as such).
    while let Some(hi) = b.s_hi {
        if hi - b.s_lo <= tolerance * hi || hi <= S_MIN || b.levels.len() >= MAX_LEVELS {
            break;
        }
        let m = 0.5 * (b.s_lo + hi);
        let l = oracle(m, &b.levels)?;
        if l.fails {
            b.s_hi = Some(m);
        } else {
            b.s_lo = m;
        }
        b.levels.push(l);
    }
    Ok(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(margin: f64) -> impl FnMut(f64, &[Level]) -> Result<Level> {
        move |s, _| {
            Ok(Level {
                s,
                fails: s > margin,
                worst: s / margin,
                point: vec![],
                u: vec![],
                runs: 1,
            })
        }
    }

    #[test]
    fn bracket_holds_a_margin_above_one_to_the_tolerance() {
        let b = bracket(4.0, 0.02, at(2.37)).unwrap();
        let hi = b.s_hi.unwrap();
        assert!(b.s_lo <= 2.37 && hi > 2.37, "{} {hi}", b.s_lo);
        assert!(hi - b.s_lo <= 0.02 * hi);
    }

    #[test]
    fn bracket_holds_a_margin_below_one() {
        let b = bracket(4.0, 0.01, at(0.3)).unwrap();
        let hi = b.s_hi.unwrap();
        assert!(b.s_lo <= 0.3 && hi > 0.3 && hi - b.s_lo <= 0.01 * hi);
    }

    #[test]
    fn no_violation_up_to_s_max_leaves_no_upper_end() {
        let b = bracket(4.0, 0.02, at(10.0)).unwrap();
        assert_eq!((b.s_lo, b.s_hi), (4.0, None));
        assert_eq!(b.levels.len(), 3, "1, 2, 4");
    }

    #[test]
    fn a_failing_nominal_stops_at_s_min() {
        let b = bracket(4.0, 0.02, at(-1.0)).unwrap();
        assert_eq!((b.s_lo, b.s_hi), (0.0, Some(S_MIN)));
    }
}
