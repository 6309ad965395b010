//! Checks on written figures shared by tests/paper.rs and tests/plot.rs: PNG size from the IHDR
//! header, that a PNG has a drawing in it, that an SVG is a real drawing of the stated size.

#![allow(dead_code)]

use std::path::Path;

/// Width and height from the PNG's IHDR chunk (after the check of the signature).
pub fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(b.len() > 24, "{}: too short for a PNG", path.display());
    assert_eq!(
        &b[..8],
        b"\x89PNG\r\n\x1a\n",
        "{}: not a PNG",
        path.display()
    );
    assert_eq!(
        &b[12..16],
        b"IHDR",
        "{}: first chunk is not IHDR",
        path.display()
    );
    let be = |k: usize| u32::from_be_bytes([b[k], b[k + 1], b[k + 2], b[k + 3]]);
    (be(16), be(20))
}

/// Asserts `path` is a PNG of `size` with a drawing in it: decodes, at least 8 distinct colours,
/// ink (non-white) on 1-85 % of the pixels, and text-sized detail (dark pixels) somewhere.
pub fn assert_png(path: &Path, size: (u32, u32)) {
    assert_eq!(png_size(path), size, "{}: size", path.display());
    let img = image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8();
    assert_eq!(img.dimensions(), size);
    let mut colours = std::collections::HashSet::new();
    let (mut ink, mut dark) = (0usize, 0usize);
    for p in img.pixels() {
        colours.insert(p.0);
        if p.0 != [255, 255, 255] {
            ink += 1;
        }
        if p.0.iter().all(|&c| c < 80) {
            dark += 1;
        }
    }
    let n = (size.0 * size.1) as f64;
    assert!(
        colours.len() >= 8,
        "{}: only {} colours",
        path.display(),
        colours.len()
    );
    let frac = ink as f64 / n;
    assert!(
        (0.01..0.85).contains(&frac),
        "{}: ink on {:.1} % of the pixels",
        path.display(),
        100.0 * frac
    );
    assert!(
        dark > 500,
        "{}: no text or axes ({dark} dark pixels)",
        path.display()
    );
}

/// Asserts `path` is an SVG of `size` with at least `min_bytes` and every string of `texts`.
pub fn assert_svg(path: &Path, size: (u32, u32), min_bytes: usize, texts: &[&str]) -> String {
    let s = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(s.starts_with("<svg"), "{}: not an SVG", path.display());
    assert!(
        s.contains(&format!("width=\"{}\" height=\"{}\"", size.0, size.1)),
        "{}: size is not {size:?}",
        path.display()
    );
    assert!(
        s.len() >= min_bytes,
        "{}: {} bytes, expected at least {min_bytes}",
        path.display(),
        s.len()
    );
    assert!(
        s.trim_end().ends_with("</svg>"),
        "{}: truncated",
        path.display()
    );
    for t in texts {
        assert!(s.contains(t), "{}: lacks `{t}`", path.display());
    }
    s
}

/// A CSV file as a header and rows of fields.
pub fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let header = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(String::from).collect())
        .collect();
    (header, rows)
}
