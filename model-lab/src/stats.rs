//! Small statistics the lab needs: autocorrelation and the effective sample
//! size of autocorrelated data, the Ljung-Box whiteness test, correlation.

/// Mean of `x` (0 for an empty slice).
pub fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        0.0
    } else {
        x.iter().sum::<f64>() / x.len() as f64
    }
}

/// Sample autocorrelation of `x` at `lag`.
pub fn autocorrelation(x: &[f64], lag: usize) -> f64 {
    let n = x.len();
    if n <= lag + 1 {
        return 0.0;
    }
    let m = mean(x);
    let var: f64 = x.iter().map(|v| (v - m).powi(2)).sum();
    if var <= 0.0 {
        return 0.0;
    }
    x.iter().zip(&x[lag..]).map(|(a, b)| (a - m) * (b - m)).sum::<f64>() / var
}

/// Effective number of independent samples among `n` with lag-1
/// autocorrelation `rho` (AR(1) approximation), at least 1.
pub fn effective_n(n: usize, rho: f64) -> f64 {
    let rho = rho.clamp(0.0, 0.999);
    (n as f64 * (1.0 - rho) / (1.0 + rho)).max(1.0)
}

/// Standard normal upper tail probability P(Z > z).
pub fn normal_upper_tail(z: f64) -> f64 {
    0.5 * erfc(z / std::f64::consts::SQRT_2)
}

/// Complementary error function (Numerical Recipes' erfcc, |error| < 1.2e-7).
fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -z * z - 1.26551223
        + t * (1.00002368
            + t * (0.37409196
                + t * (0.09678418
                    + t * (-0.18628806
                        + t * (0.27886807
                            + t * (-1.13520398 + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277))))))));
    let r = t * poly.exp();
    if x >= 0.0 {
        r
    } else {
        2.0 - r
    }
}

/// Ljung-Box statistic Q over lags 1..=`lags` and its p-value (chi-square
/// with `lags` degrees of freedom, Wilson-Hilferty approximation).
pub fn ljung_box(x: &[f64], lags: usize) -> (f64, f64) {
    let n = x.len() as f64;
    let q = n * (n + 2.0) * (1..=lags).map(|k| autocorrelation(x, k).powi(2) / (n - k as f64)).sum::<f64>();
    let k = lags as f64;
    let z = ((q / k).cbrt() - (1.0 - 2.0 / (9.0 * k))) / (2.0 / (9.0 * k)).sqrt();
    (q, normal_upper_tail(z))
}

/// Pearson correlation of `input[i]` with `residual[i + lag]` over the overlap, without copying.
pub fn lagged_correlation(input: &[f64], residual: &[f64], lag: isize) -> f64 {
    let n = input.len().min(residual.len()) as isize;
    let (from, to) = ((-lag).max(0), (n - lag).min(n));
    let (mut sx, mut sy, mut sxx, mut syy, mut sxy, mut count) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for i in from..to {
        let (x, y) = (input[i as usize], residual[(i + lag) as usize]);
        sx += x;
        sy += y;
        sxx += x * x;
        syy += y * y;
        sxy += x * y;
        count += 1.0;
    }
    if count < 2.0 {
        return 0.0;
    }
    let cov = sxy - sx * sy / count;
    let (vx, vy) = (sxx - sx * sx / count, syy - sy * sy / count);
    if vx <= 0.0 || vy <= 0.0 {
        0.0
    } else {
        cov / (vx * vy).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn textbook_values() {
        assert!((normal_upper_tail(1.959964) - 0.025).abs() < 1e-6);
        let alternating: Vec<f64> = (0..100).map(|k| if k % 2 == 0 { 1.0 } else { -1.0 }).collect();
        assert!((autocorrelation(&alternating, 1) + 0.99).abs() < 0.011);
        assert_eq!(effective_n(100, 0.0), 100.0);
        assert!((effective_n(100, 0.5) - 100.0 / 3.0).abs() < 1e-9);
        assert!((lagged_correlation(&[1.0, 2.0, 3.0], &[2.0, 4.0, 6.5], 0) - 0.9986).abs() < 1e-3);
        // y follows x one sample later: perfect correlation at lag 1.
        assert!((lagged_correlation(&[1.0, 3.0, 2.0, 5.0], &[0.0, 1.0, 3.0, 2.0, 5.0], 1) - 1.0).abs() < 1e-12);
        // A strongly autocorrelated series fails whiteness; its p-value is tiny.
        let smooth: Vec<f64> = (0..500).map(|k| (k as f64 * 0.05).sin()).collect();
        assert!(ljung_box(&smooth, 10).1 < 1e-6);
    }
}
