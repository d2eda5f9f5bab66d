//! Flutter derivatives and the aerodynamic transfer matrix they define.

use num_complex::Complex64;

/// The 16 non-dimensional flutter derivatives at one reduced frequency.
///
/// `h[0]` is H1*, …, `h[7]` is H8*; `a[0]` is A1*, …, `a[7]` is A8*.
/// Deck: 1–4 (Eq 9.2). Trailing flap: 5, 6. Leading flap: 7, 8 (Eq 9.6).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FlutterDerivatives {
    /// H1*..H8* (lift).
    pub h: [f64; 8],
    /// A1*..A8* (moment).
    pub a: [f64; 8],
}

/// Anything that gives flutter derivatives as a function of K = Bω/U (full width B).
pub trait DerivativeSet: Send + Sync {
    /// The 16 derivatives at reduced frequency `k` (K = Bω/U, –).
    fn at(&self, k: f64) -> FlutterDerivatives;
}

/// Generalized motion columns of the transfer matrix: h/B, α, α_t, α_l.
pub const N_MOTION: usize = 4;

/// The aerodynamic transfer matrix Q(iK) for harmonic motion at reduced frequency K.
///
/// Rows: lift / (q B) and moment / (q B²) per unit span, with q = ½ρU².
/// Columns: h/B, α, α_t (trailing flap), α_l (leading flap).
/// From Eq 9.2 and 9.6 with ḣ = iωh: Q[L][h] = K²(H4* + iH1*), Q[L][α] = K²(H3* + iH2*),
/// Q[L][α_t] = K²(H6* + iH5*), Q[L][α_l] = K²(H8* + iH7*), and the same with A* for M.
pub fn transfer_matrix(fd: &FlutterDerivatives, k: f64) -> [[Complex64; N_MOTION]; 2] {
    let k2 = k * k;
    let row = |d: &[f64; 8]| {
        [
            Complex64::new(k2 * d[3], k2 * d[0]),
            Complex64::new(k2 * d[2], k2 * d[1]),
            Complex64::new(k2 * d[5], k2 * d[4]),
            Complex64::new(k2 * d[7], k2 * d[6]),
        ]
    };
    [row(&fd.h), row(&fd.a)]
}
