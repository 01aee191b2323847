//! Zero-phase low-pass filtering and differentiation of sampled signals.
//!
//! Samples at non-uniform times are first interpolated linearly onto the uniform grid
//! t_k = t_0 + k Δt, Δt = (t_end − t_0)/(n − 1) (uniform input is kept as it is). The filter is a
//! 4th-order Butterworth low-pass at the cutoff f_c (two biquads from the bilinear transform
//! with pre-warping, Q = 0.5412 and 1.3066) run forward and then backward over the signal
//! (`filtfilt`): zero phase, magnitude 1/(1 + (f/f_c)⁸), so a component at f_c/3 keeps
//! 99.98 % of its amplitude. Each end is padded with the odd reflection of 3 f_s/f_c samples
//! and the filter starts in the steady state of the first padded value, so that ends carry no
//! start-up transient. Rates and accelerations are the central differences of the filtered
//! signal, (y_{k+1} − y_{k−1})/(2Δt) and (y_{k+1} − 2y_k + y_{k−1})/Δt² (one-sided at the
//! ends).
//!
//! White noise passed through this filter is correlated over about 1/f_c:
//! [`noise_correlation`] gives its autocorrelation, which the standard deviations of the
//! identified parameters account for.
//!
//! The default cutoff ([`default_cutoff`]) is 4 times the frequency below which 99.9 % of the
//! power of the detrended, Hann-windowed signals lies, clamped to [0.2 Hz, f_s/8].

/// Second-order section in transposed direct form II.
#[derive(Debug, Clone, Copy)]
struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
}

impl Biquad {
    fn low_pass(k: f64, q: f64) -> Biquad {
        let norm = 1.0 / (1.0 + k / q + k * k);
        let b0 = k * k * norm;
        Biquad {
            b: [b0, 2.0 * b0, b0],
            a: [2.0 * (k * k - 1.0) * norm, (1.0 - k / q + k * k) * norm],
        }
    }

    /// Filters `x` in place starting from the steady state of input x[0].
    fn run(&self, x: &mut [f64]) {
        let Some(&u0) = x.first() else { return };
        let [b0, b1, b2] = self.b;
        let [a1, a2] = self.a;
        // Steady state for a constant input u0 (unit DC gain: y = u0).
        let mut z2 = (b2 - a2) * u0;
        let mut z1 = (b1 - a1) * u0 + z2;
        for v in x.iter_mut() {
            let u = *v;
            let y = b0 * u + z1;
            z1 = b1 * u - a1 * y + z2;
            z2 = b2 * u - a2 * y;
            *v = y;
        }
    }
}

/// Zero-phase 4th-order Butterworth low-pass of `x` sampled at `fs` (Hz) with cutoff `fc`
/// (Hz, < fs/2), as described in the module documentation.
pub fn filtfilt(x: &[f64], fs: f64, fc: f64) -> Vec<f64> {
    let n = x.len();
    if n < 3 {
        return x.to_vec();
    }
    let k = (std::f64::consts::PI * fc / fs).tan();
    let sections = [
        Biquad::low_pass(k, 0.541_196_100_146_197),
        Biquad::low_pass(k, 1.306_562_964_876_376_6),
    ];
    let pad = ((3.0 * fs / fc).ceil() as usize).min(n - 1);
    let mut y = Vec::with_capacity(n + 2 * pad);
    for j in (1..=pad).rev() {
        y.push(2.0 * x[0] - x[j]);
    }
    y.extend_from_slice(x);
    for j in 1..=pad {
        y.push(2.0 * x[n - 1] - x[n - 1 - j]);
    }
    for s in &sections {
        s.run(&mut y);
    }
    y.reverse();
    for s in &sections {
        s.run(&mut y);
    }
    y.reverse();
    y[pad..pad + n].to_vec()
}

/// The autocorrelation ρ(j·`step`), j = 0, 1, ..., of white noise sampled at `fs` (Hz) after
/// [`filtfilt`] at `fc` (Hz): ρ(l) = Σ_t g_t g_{t+l} / Σ_t g_t², g the filter's impulse
/// response (that of a unit impulse far from the ends), so ρ(0) = 1. Lags run up to 8/f_c
/// (where the impulse response has decayed below 1e-7 of its peak); beyond, ρ is taken as 0.
pub fn noise_correlation(fs: f64, fc: f64, step: usize) -> Vec<f64> {
    let step = step.max(1);
    let reach = (8.0 * fs / fc).ceil() as usize;
    // The impulse sits `reach` + the padding of filtfilt away from both ends.
    let half = reach + (3.0 * fs / fc).ceil() as usize + 1;
    let mut impulse = vec![0.0; 2 * half + 1];
    impulse[half] = 1.0;
    let g = filtfilt(&impulse, fs, fc);
    let energy: f64 = g.iter().map(|v| v * v).sum();
    (0..=reach / step)
        .map(|j| {
            let l = j * step;
            g.iter().zip(&g[l..]).map(|(a, b)| a * b).sum::<f64>() / energy
        })
        .collect()
}

/// Central-difference first and second derivatives of `y` on a grid of step `dt` (s).
pub fn derivatives(y: &[f64], dt: f64) -> (Vec<f64>, Vec<f64>) {
    let n = y.len();
    let mut d1 = vec![0.0; n];
    let mut d2 = vec![0.0; n];
    if n < 3 {
        return (d1, d2);
    }
    for k in 1..n - 1 {
        d1[k] = (y[k + 1] - y[k - 1]) / (2.0 * dt);
        d2[k] = (y[k + 1] - 2.0 * y[k] + y[k - 1]) / (dt * dt);
    }
    d1[0] = (-3.0 * y[0] + 4.0 * y[1] - y[2]) / (2.0 * dt);
    d1[n - 1] = (3.0 * y[n - 1] - 4.0 * y[n - 2] + y[n - 3]) / (2.0 * dt);
    d2[0] = d2[1];
    d2[n - 1] = d2[n - 2];
    (d1, d2)
}

/// Whether the times are uniform to 1e-9 of the mean step.
pub fn is_uniform(t: &[f64]) -> bool {
    if t.len() < 3 {
        return true;
    }
    let dt = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    t.iter()
        .enumerate()
        .all(|(k, &tk)| (tk - (t[0] + dt * k as f64)).abs() <= 1e-9 * dt)
}

/// `x` sampled at increasing times `t`, linearly interpolated onto the uniform grid of
/// `t.len()` points from t[0] to t[last].
pub fn resample_uniform(t: &[f64], x: &[f64]) -> Vec<f64> {
    let n = t.len();
    if is_uniform(t) {
        return x.to_vec();
    }
    let dt = (t[n - 1] - t[0]) / (n - 1) as f64;
    let mut out = Vec::with_capacity(n);
    let mut j = 0;
    for k in 0..n {
        let tk = t[0] + dt * k as f64;
        while j + 2 < n && t[j + 1] < tk {
            j += 1;
        }
        let s = ((tk - t[j]) / (t[j + 1] - t[j])).clamp(0.0, 1.0);
        out.push(x[j] + s * (x[j + 1] - x[j]));
    }
    out
}

/// The default cutoff (Hz) of signals sampled at `fs` (Hz): 4 × the frequency below which
/// 99.9 % of their summed power lies after removing the line through each one's end points,
/// clamped to [0.2 Hz, fs/8] (never above fs/8).
pub fn default_cutoff(signals: &[&[f64]], fs: f64) -> f64 {
    let n = signals.first().map_or(0, |s| s.len());
    if n < 8 {
        return fs / 8.0;
    }
    let m = n.next_power_of_two();
    let mut power = vec![0.0; m / 2 + 1];
    for s in signals {
        let (a, b) = (s[0], s[n - 1]);
        let mut re: Vec<f64> = (0..m)
            .map(|k| {
                if k < n {
                    // Detrended, with a Hann window against leakage.
                    let hann =
                        0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / (n - 1) as f64).cos();
                    (s[k] - (a + (b - a) * k as f64 / (n - 1) as f64)) * hann
                } else {
                    0.0
                }
            })
            .collect();
        let mut im = vec![0.0; m];
        fft(&mut re, &mut im);
        for (k, p) in power.iter_mut().enumerate() {
            *p += re[k] * re[k] + im[k] * im[k];
        }
    }
    let total: f64 = power.iter().sum();
    let mut acc = 0.0;
    let mut f999 = fs / 2.0;
    for (k, p) in power.iter().enumerate() {
        acc += p;
        if acc >= 0.999 * total {
            f999 = k as f64 * fs / m as f64;
            break;
        }
    }
    (4.0 * f999).max(0.2).min(fs / 8.0)
}

/// In-place radix-2 complex FFT (length a power of two).
fn fft(re: &mut [f64], im: &mut [f64]) {
    let n = re.len();
    let mut j = 0;
    for i in 1..n {
        let mut bit = n >> 1;
        while j & bit != 0 {
            j ^= bit;
            bit >>= 1;
        }
        j |= bit;
        if i < j {
            re.swap(i, j);
            im.swap(i, j);
        }
    }
    let mut len = 2;
    while len <= n {
        let ang = -2.0 * std::f64::consts::PI / len as f64;
        for start in (0..n).step_by(len) {
            for k in 0..len / 2 {
                let (s, c) = (ang * k as f64).sin_cos();
                let (a, b) = (start + k, start + k + len / 2);
                let tr = re[b] * c - im[b] * s;
                let ti = re[b] * s + im[b] * c;
                re[b] = re[a] - tr;
                im[b] = im[a] - ti;
                re[a] += tr;
                im[a] += ti;
            }
        }
        len <<= 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slow_sine_passes_with_its_derivatives_and_noise_is_removed() {
        let fs = 1000.0;
        let n = 10_000;
        let w = 2.0 * std::f64::consts::PI * 0.5;
        let t: Vec<f64> = (0..n).map(|k| k as f64 / fs).collect();
        // A 0.5 Hz sine plus a 100 Hz ripple; filtered at 5 Hz.
        let x: Vec<f64> = t
            .iter()
            .map(|&t| (w * t).sin() + 1e-3 * (2.0 * std::f64::consts::PI * 100.0 * t).sin())
            .collect();
        let y = filtfilt(&x, fs, 5.0);
        let (d1, d2) = derivatives(&y, 1.0 / fs);
        let inner = 500..n - 500;
        for k in inner {
            let tk = t[k];
            assert!((y[k] - (w * tk).sin()).abs() < 2e-6, "{k}: {}", y[k]);
            assert!((d1[k] - w * (w * tk).cos()).abs() < 2e-5 * w);
            assert!((d2[k] + w * w * (w * tk).sin()).abs() < 2e-4 * w * w);
        }
        // Zero phase and no start-up transient at the ends of a ramp-free signal.
        assert!((y[0] - x[0]).abs() < 2e-3 && (y[n - 1] - x[n - 1]).abs() < 2e-3);
    }

    /// ρ of [`noise_correlation`] against the Wiener–Khinchin integral of the filter's power
    /// response: filtfilt has magnitude |H|² = 1/(1 + (tan(πf/f_s)/tan(πf_c/f_s))⁸) (the
    /// bilinear Butterworth), so filtered white noise has spectrum |H|⁴ and
    /// ρ(l) = ∫ |H|⁴ cos(2πfl/f_s) df / ∫ |H|⁴ df over [0, f_s/2].
    #[test]
    fn the_noise_correlation_is_that_of_the_filters_power_spectrum() {
        for (fs, fc, step) in [(500.0, 2.2, 90), (1000.0, 25.0, 7), (400.0, 1.0, 1)] {
            let rho = noise_correlation(fs, fc, step);
            assert!((rho[0] - 1.0).abs() < 1e-15);
            let kc = (std::f64::consts::PI * fc / fs).tan();
            let m = 400_000;
            let df = 0.5 * fs / m as f64;
            let spectrum = |f: f64| {
                let h2 = 1.0 / (1.0 + ((std::f64::consts::PI * f / fs).tan() / kc).powi(8));
                h2 * h2
            };
            // Midpoint rule (the integrand is smooth and periodic in f with period f_s).
            let integral = |lag: f64| -> f64 {
                (0..m)
                    .map(|k| {
                        let f = (k as f64 + 0.5) * df;
                        spectrum(f) * (2.0 * std::f64::consts::PI * f * lag / fs).cos()
                    })
                    .sum::<f64>()
            };
            let norm = integral(0.0);
            for (j, r) in rho.iter().enumerate().take(6) {
                let exact = integral((j * step) as f64) / norm;
                assert!(
                    (r - exact).abs() < 1e-6,
                    "{fs} {fc} lag {}: {r} vs {exact}",
                    j * step
                );
            }
            // At the decimation of the identification (2.5 f_c) neighbours keep a
            // correlation of about 0.33 and the next ones −0.16; it has died out by 8/f_c.
            if step == (fs / (2.5 * fc)).floor() as usize {
                assert!(
                    (0.3..0.36).contains(&rho[1]) && (-0.2..-0.12).contains(&rho[2]),
                    "{rho:?}"
                );
            }
            assert!(rho.last().unwrap().abs() < 1e-6, "{rho:?}");
        }
    }

    #[test]
    fn the_default_cutoff_follows_the_signal() {
        let fs = 500.0;
        let x: Vec<f64> = (0..5000)
            .map(|k| (2.0 * std::f64::consts::PI * 1.5 * k as f64 / fs).sin())
            .collect();
        let fc = default_cutoff(&[&x], fs);
        assert!(fc > 4.0 * 1.4 && fc < 4.0 * 1.7, "{fc}");
    }

    #[test]
    fn resampling_interpolates_between_samples() {
        let t = [0.0, 0.1, 0.35, 0.6, 1.0];
        let x: Vec<f64> = t.iter().map(|t| 2.0 * t + 1.0).collect();
        let y = resample_uniform(&t, &x);
        for (k, v) in y.iter().enumerate() {
            assert!((v - (2.0 * 0.25 * k as f64 + 1.0)).abs() < 1e-12);
        }
    }
}
