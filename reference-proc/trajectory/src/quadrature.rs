//! Gauss-Legendre quadrature, used where a path's position has no closed form (the sine's
//! arc length, the corner blends' Fresnel-like integrals).

/// Nodes and weights of the 8-point Gauss-Legendre rule on [-1, 1].
const NODES: [f64; 4] = [
    0.183_434_642_495_649_8,
    0.525_532_409_916_329,
    0.796_666_477_413_626_7,
    0.960_289_856_497_536_3,
];
const WEIGHTS: [f64; 4] = [
    0.362_683_783_378_362,
    0.313_706_645_877_887_3,
    0.222_381_034_453_374_5,
    0.101_228_536_290_376_3,
];

/// Integral of `f` over [a, b] with one 8-point Gauss-Legendre panel: exact for
/// polynomials of degree 15, and to round-off for the smooth, short panels used here.
pub fn gauss_legendre<F: Fn(f64) -> [f64; 2]>(f: F, a: f64, b: f64) -> [f64; 2] {
    let half = 0.5 * (b - a);
    let mid = 0.5 * (a + b);
    let mut sum = [0.0, 0.0];
    for (x, w) in NODES.iter().zip(WEIGHTS.iter()) {
        for node in [mid - half * x, mid + half * x] {
            let v = f(node);
            sum[0] += w * v[0];
            sum[1] += w * v[1];
        }
    }
    [sum[0] * half, sum[1] * half]
}

/// Running integral of `f` from `a` over `panels` equal panels of width `h`: entry i is
/// the integral over [a, a + i h].
pub fn cumulative<F: Fn(f64) -> [f64; 2]>(f: &F, a: f64, h: f64, panels: usize) -> Vec<[f64; 2]> {
    let mut table = Vec::with_capacity(panels + 1);
    let mut acc = [0.0, 0.0];
    table.push(acc);
    for i in 0..panels {
        let lo = a + i as f64 * h;
        let part = gauss_legendre(f, lo, lo + h);
        acc = [acc[0] + part[0], acc[1] + part[1]];
        table.push(acc);
    }
    table
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrates_smooth_functions_to_round_off() {
        let i = gauss_legendre(|x| [x.cos(), x.powi(15)], 0.0, 1.0);
        assert!((i[0] - 1f64.sin()).abs() < 1e-15);
        assert!((i[1] - 1.0 / 16.0).abs() < 1e-15);
        let t = cumulative(&|x: f64| [x.exp(), 1.0], 0.0, 0.25, 8);
        assert!((t[8][0] - (2f64.exp() - 1.0)).abs() < 1e-13);
        assert!((t[8][1] - 2.0).abs() < 1e-15);
    }
}
