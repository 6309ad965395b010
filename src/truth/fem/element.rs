//! Closed-form Hermite element matrices (mass, stiffness, hub moment) of one beam element.

/// Closed-form Hermite element matrices of an element of length `h` (unit density and rigidity),
/// local dofs `[w_a, w_x,a, w_b, w_x,b]`.
pub(super) fn element_mass(h: f64) -> [[f64; 4]; 4] {
    let c = h / 420.0;
    [
        [156.0 * c, 22.0 * h * c, 54.0 * c, -13.0 * h * c],
        [
            22.0 * h * c,
            4.0 * h * h * c,
            13.0 * h * c,
            -3.0 * h * h * c,
        ],
        [54.0 * c, 13.0 * h * c, 156.0 * c, -22.0 * h * c],
        [
            -13.0 * h * c,
            -3.0 * h * h * c,
            -22.0 * h * c,
            4.0 * h * h * c,
        ],
    ]
}

/// `int_elem N''^T N'' dx` for an element of length `h`.
pub(super) fn element_stiffness(h: f64) -> [[f64; 4]; 4] {
    let c = 1.0 / (h * h * h);
    [
        [12.0 * c, 6.0 * h * c, -12.0 * c, 6.0 * h * c],
        [6.0 * h * c, 4.0 * h * h * c, -6.0 * h * c, 2.0 * h * h * c],
        [-12.0 * c, -6.0 * h * c, 12.0 * c, -6.0 * h * c],
        [6.0 * h * c, 2.0 * h * h * c, -6.0 * h * c, 4.0 * h * h * c],
    ]
}

/// `int_elem (x + r) N dx` for an element `[xa, xa + h]`: with `x = xa + h xi`,
/// `h int_0^1 (xa + r + h xi) N(xi) dxi`, using `int N = [1/2, h/12, 1/2, -h/12]` and
/// `int xi N = [3/20, h/30, 7/20, -h/20]`.
pub(super) fn element_moment(xa: f64, r: f64, h: f64) -> [f64; 4] {
    let i0 = [0.5, h / 12.0, 0.5, -h / 12.0];
    let i1 = [3.0 / 20.0, h / 30.0, 7.0 / 20.0, -h / 20.0];
    let mut out = [0.0; 4];
    for i in 0..4 {
        out[i] = h * ((xa + r) * i0[i] + h * i1[i]);
    }
    out
}
