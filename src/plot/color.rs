//! Colours: a qualitative palette for series, and the colour maps of heat maps.

use plotters::style::RGBColor;

/// Blue, the first series colour of [`PALETTE`].
pub const BLUE: RGBColor = RGBColor(31, 119, 180);
/// Orange, the second series colour.
pub const ORANGE: RGBColor = RGBColor(230, 120, 10);
/// Green, the third series colour.
pub const GREEN: RGBColor = RGBColor(44, 160, 44);
/// Red, kept out of [`PALETTE`] for highlights (the envelope band, Pareto fronts, markers).
pub const RED: RGBColor = RGBColor(214, 39, 40);
/// Purple, the fourth series colour.
pub const PURPLE: RGBColor = RGBColor(148, 103, 189);
/// Brown, the fifth series colour.
pub const BROWN: RGBColor = RGBColor(140, 86, 75);
/// Gray, the sixth series colour; also for de-emphasised marks.
pub const GRAY: RGBColor = RGBColor(110, 110, 110);
/// Black, for text, ticks, frames and reference lines.
pub const BLACK: RGBColor = RGBColor(0, 0, 0);
/// Fill of a heat-map cell without a value.
pub const MISSING: RGBColor = RGBColor(215, 215, 215);

/// Series colours in order.
pub const PALETTE: [RGBColor; 6] = [BLUE, ORANGE, GREEN, PURPLE, BROWN, GRAY];

/// Viridis (perceptually uniform, sequential), sampled at 9 points.
const VIRIDIS: [(u8, u8, u8); 9] = [
    (68, 1, 84),
    (71, 45, 123),
    (59, 82, 139),
    (44, 114, 142),
    (33, 145, 140),
    (40, 174, 128),
    (94, 201, 98),
    (173, 220, 48),
    (253, 231, 37),
];

/// Red-white-blue (diverging, white at the middle), sampled at 9 points: blue for negative.
const DIVERGING: [(u8, u8, u8); 9] = [
    (33, 64, 154),
    (51, 117, 186),
    (120, 172, 211),
    (196, 222, 236),
    (247, 247, 247),
    (252, 208, 186),
    (240, 140, 105),
    (200, 60, 50),
    (128, 10, 30),
];

fn interpolate(table: &[(u8, u8, u8)], t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (table.len() - 1) as f64;
    let i = (x.floor() as usize).min(table.len() - 2);
    let f = x - i as f64;
    let mix = |a: u8, b: u8| (a as f64 + f * (b as f64 - a as f64)).round() as u8;
    let (a, b) = (table[i], table[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Viridis at `t` in [0, 1] (clamped).
pub fn viridis(t: f64) -> RGBColor {
    interpolate(&VIRIDIS, t)
}

/// Diverging map at `t` in [0, 1] (clamped): 0 blue, 0.5 white, 1 red.
pub fn diverging(t: f64) -> RGBColor {
    interpolate(&DIVERGING, t)
}

/// Black or white, whichever reads better on `c`.
pub fn text_on(c: RGBColor) -> RGBColor {
    let lum = 0.299 * c.0 as f64 + 0.587 * c.1 as f64 + 0.114 * c.2 as f64;
    if lum > 140.0 {
        BLACK
    } else {
        RGBColor(255, 255, 255)
    }
}
