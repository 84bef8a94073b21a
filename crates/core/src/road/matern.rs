//! The Matérn coherence `2^(1-ν) / Γ(ν) · ξ^ν K_ν(ξ)` of an isotropic random road, and the
//! special functions behind it: `ln Γ` and the modified Bessel function `K_ν`.
//!
//! `K_ν(ξ)` is computed as in Temme (J. Comput. Phys. 19, 1975) and Steed's continued
//! fraction (the scheme of Press et al., Numerical Recipes, section 6.7): for the order
//! `μ = ν - round(ν)` in `[-1/2, 1/2)`, Temme's series below `ξ = 2` and the continued
//! fraction `CF2` from 2 on give `K_μ` and `K_{μ+1}`, and the upward recurrence
//! `K_{μ+i+1} = 2 (μ + i) / ξ · K_{μ+i} + K_{μ+i-1}` (stable for `K`) reaches `ν`. Some
//! twenty terms per call, to a relative 1e-15 or so, where the integral
//! `∫ exp(-ξ (cosh t - 1)) cosh(ν t) dt` summed by the trapezoidal rule took a hundred
//! `exp` and `cosh`. What depends on `ν` alone (`ln Γ(ν)`, Temme's `Γ` terms) is computed
//! once per road ([`Matern::new`]).

/// Euler's constant `γ`.
const EULER: f64 = 0.577_215_664_901_532_9;

/// `ζ(n) - 1` for `n = 2 ..= 30` (values of `scipy.special.zetac`); past 30 the terms of
/// `ln Γ(1 + x)` below are under 1e-20 for `|x| <= 1/2`.
#[allow(clippy::excessive_precision)]
const ZETA_MINUS_ONE: [f64; 29] = [
    0.6449340668482264,
    0.2020569031595943,
    0.08232323371113819,
    0.03692775514336993,
    0.01734306198444914,
    0.008349277381922827,
    0.00407735619794434,
    0.0020083928260822143,
    0.0009945751278180853,
    0.0004941886041194645,
    0.0002460865533080483,
    0.00012271334757848915,
    6.124813505870483e-05,
    3.058823630702049e-05,
    1.528225940865187e-05,
    7.637197637899763e-06,
    3.81729326499984e-06,
    1.908212716553939e-06,
    9.539620338727962e-07,
    4.769329867878064e-07,
    2.38450502727733e-07,
    1.1921992596531106e-07,
    5.960818905125948e-08,
    2.980350351465228e-08,
    1.4901554828365043e-08,
    7.45071178983543e-09,
    3.725334024788457e-09,
    1.862659723513049e-09,
    9.313274324196682e-10,
];

/// Relative size at which the series and the continued fraction stop.
const EPS: f64 = 1e-17;

/// Most terms of Temme's series or the continued fraction (both converge in a few dozen).
const MAX_TERMS: usize = 10_000;

/// `2^(1-ν) / Γ(ν) ξ^ν K_ν(ξ)`: 1 at `ξ = 0`, decreasing to 0.
pub(super) fn matern(xi: f64, nu: f64) -> f64 {
    Matern::new(nu).at(xi)
}

/// The Matérn function of one order `ν > 0`, with what depends on `ν` alone computed once.
#[derive(Debug, Clone, Copy)]
pub(super) struct Matern {
    nu: f64,
    /// `ln Γ(ν)`.
    lg: f64,
    k: BesselK,
}

impl Matern {
    /// For the order `nu > 0`.
    pub(super) fn new(nu: f64) -> Self {
        Self {
            nu,
            lg: ln_gamma(nu),
            k: BesselK::new(nu),
        }
    }

    /// The function at `xi >= 0`, in `[0, 1]`.
    pub(super) fn at(&self, xi: f64) -> f64 {
        if xi <= 0.0 {
            return 1.0;
        }
        if xi > 700.0 {
            return 0.0;
        }
        let nu = self.nu;
        // ln of 2^(1-ν) ξ^ν K_ν(ξ) / Γ(ν), with the scaled e^ξ K_ν(ξ) for range.
        let ln = (1.0 - nu) * std::f64::consts::LN_2 + nu * xi.ln() - xi + self.k.scaled(xi).ln()
            - self.lg;
        ln.exp().clamp(0.0, 1.0)
    }
}

/// `K_ν` of one order `ν >= 0`: the order split as `μ + nl`, and Temme's `Γ` terms of `μ`.
#[derive(Debug, Clone, Copy)]
struct BesselK {
    /// `μ = ν - nl`, in `[-1/2, 1/2)`.
    mu: f64,
    /// `nl = round(ν)` (halves up).
    nl: usize,
    /// `π μ / sin(π μ)`.
    fact: f64,
    /// `(1/Γ(1-μ) - 1/Γ(1+μ)) / (2μ)` (`-γ` at `μ = 0`).
    gam1: f64,
    /// `(1/Γ(1-μ) + 1/Γ(1+μ)) / 2`.
    gam2: f64,
    /// `1/Γ(1+μ)`.
    gampl: f64,
    /// `1/Γ(1-μ)`.
    gammi: f64,
}

impl BesselK {
    fn new(nu: f64) -> Self {
        let nl = (nu + 0.5).floor().max(0.0) as usize;
        let mu = nu - nl as f64;
        let pimu = std::f64::consts::PI * mu;
        let fact = if pimu.abs() < 1e-300 {
            1.0
        } else {
            pimu / pimu.sin()
        };
        // ln Γ(1 + x) = Le(x) + Lo(x), even and odd parts, from
        // ln Γ(1 + x) = -ln(1 + x) + x (1 - γ) + Σ_{n>=2} (-1)^n (ζ(n) - 1) x^n / n:
        // no cancellation in gam1 = e^-Le sinh(Lo) / x however small μ.
        let x = mu;
        let (mut le, mut lo_x) = (-0.5 * (-x * x).ln_1p(), 1.0 - EULER - atanh_x(x));
        let mut pow = x; // x^(n-1)
        for (i, z) in ZETA_MINUS_ONE.iter().enumerate() {
            let n = i + 2;
            let term_x = z * pow / n as f64; // (ζ(n) - 1) x^(n-1) / n
            if n % 2 == 0 {
                le += term_x * x;
            } else {
                lo_x -= term_x;
            }
            pow *= x;
        }
        let lo = lo_x * x;
        let e = (-le).exp();
        let sinhc = if lo == 0.0 { 1.0 } else { lo.sinh() / lo };
        let gam1 = e * sinhc * lo_x;
        let gam2 = e * lo.cosh();
        Self {
            mu,
            nl,
            fact,
            gam1,
            gam2,
            gampl: (-le - lo).exp(),
            gammi: (-le + lo).exp(),
        }
    }

    /// `e^x K_ν(x)`, `x > 0`.
    fn scaled(&self, x: f64) -> f64 {
        let mu = self.mu;
        let mu2 = mu * mu;
        let (mut k_mu, mut k_1) = if x < 2.0 {
            // Temme's series for K_μ and K_{μ+1}.
            let x2 = 0.5 * x;
            let d = -x2.ln();
            let e = mu * d;
            let fact2 = if e == 0.0 { 1.0 } else { e.sinh() / e };
            let mut ff = self.fact * (self.gam1 * e.cosh() + self.gam2 * fact2 * d);
            let mut sum = ff;
            let ee = e.exp();
            let mut p = 0.5 * ee / self.gampl;
            let mut q = 0.5 / (ee * self.gammi);
            let mut c = 1.0;
            let dd = x2 * x2;
            let mut sum1 = p;
            for i in 1..MAX_TERMS {
                let fi = i as f64;
                ff = (fi * ff + p + q) / (fi * fi - mu2);
                c *= dd / fi;
                p /= fi - mu;
                q /= fi + mu;
                let del = c * ff;
                sum += del;
                sum1 += c * (p - fi * ff);
                if del.abs() < sum.abs() * EPS {
                    break;
                }
            }
            let scale = x.exp();
            (sum * scale, sum1 * (2.0 / x) * scale)
        } else {
            // Steed's continued fraction CF2, already scaled by e^x.
            let mut b = 2.0 * (1.0 + x);
            let mut d = 1.0 / b;
            let mut delh = d;
            let mut h = d;
            let (mut q1, mut q2) = (0.0, 1.0);
            let a1 = 0.25 - mu2;
            let mut q = a1;
            let mut c = a1;
            let mut a = -a1;
            let mut s = 1.0 + q * delh;
            for i in 2..MAX_TERMS {
                let fi = i as f64;
                a -= 2.0 * (fi - 1.0);
                c = -a * c / fi;
                let qnew = (q1 - b * q2) / a;
                q1 = q2;
                q2 = qnew;
                q += c * qnew;
                b += 2.0;
                d = 1.0 / (b + a * d);
                delh *= b * d - 1.0;
                h += delh;
                let dels = q * delh;
                s += dels;
                if (dels / s).abs() < EPS {
                    break;
                }
            }
            let h = a1 * h;
            let k_mu = (std::f64::consts::PI / (2.0 * x)).sqrt() / s;
            (k_mu, k_mu * (mu + x + 0.5 - h) / x)
        };
        for i in 1..=self.nl {
            let next = (mu + i as f64) * (2.0 / x) * k_1 + k_mu;
            k_mu = k_1;
            k_1 = next;
        }
        k_mu
    }
}

/// `atanh(x) / x`, 1 at 0.
fn atanh_x(x: f64) -> f64 {
    if x == 0.0 { 1.0 } else { x.atanh() / x }
}

/// Trapezoidal sum with step `h` of `f(t)` over `t = t0 + i h`, both ways from `t0` until the
/// terms fall below `1e-18` of the sum. For the analytic, double-exponentially decaying
/// integrands here its error is of order `exp(-π² / h)`.
fn trapezoid(f: impl Fn(f64) -> f64, t0: f64, h: f64, lower: Option<f64>) -> f64 {
    let mut sum = 0.0;
    let mut i = 0i64;
    loop {
        let t = t0 + i as f64 * h;
        let v = f(t);
        sum += v;
        i += 1;
        if v <= 1e-18 * sum && i > 8 {
            break;
        }
    }
    match lower {
        Some(lo) => sum -= 0.5 * f(lo),
        None => {
            let mut i = -1i64;
            loop {
                let v = f(t0 + i as f64 * h);
                sum += v;
                i -= 1;
                if v <= 1e-18 * sum && i < -8 {
                    break;
                }
            }
        }
    }
    sum * h
}

/// `ln Γ(ν) = ln ∫ exp(ν s - e^s) ds`, `ν > 0` (the substitution `t = e^s` in Euler's
/// integral), around the integrand's peak at `s = ln ν`.
pub(super) fn ln_gamma(nu: f64) -> f64 {
    let peak = nu.ln();
    // Factor out the peak value exp(ν ln ν - ν) for range.
    let scale = nu * peak - nu;
    let h = 0.05 / nu.sqrt().max(1.0);
    trapezoid(|s: f64| (nu * s - s.exp() - scale).exp(), peak, h, None).ln() + scale
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The integral `e^ξ K_ν(ξ) = ∫_0^∞ exp(-ξ (cosh t - 1)) cosh(ν t) dt` by the
    /// trapezoidal rule: how the coherence was computed before, the reference here.
    fn k_scaled_by_quadrature(nu: f64, xi: f64) -> f64 {
        let h = (0.5 / xi.sqrt()).min(0.1);
        trapezoid(
            |t: f64| (-xi * (t.cosh() - 1.0)).exp() * (nu * t).cosh(),
            0.0,
            h,
            Some(0.0),
        )
    }

    #[test]
    fn bessel_k_matches_scipy_and_the_quadrature() {
        // scipy.special.kve(ν, ξ) (scipy 1.17.1).
        let want = [
            (0.05, 0.001, 7.18984061227875),
            (0.05, 1.0, 1.145509392458043),
            (0.05, 1.999, 0.842196732565992),
            (0.05, 2.0, 0.8420044717321793),
            (0.05, 650.0, 0.04914967390012739),
            (0.5, 0.1, 3.963327297606011),
            (1.0, 0.001, 1000.9967345590684),
            (1.0, 0.1, 10.890182683049698),
            (1.0, 1.0, 1.636153486263258),
            (1.0, 1.999, 1.0338018208600286),
            (1.0, 2.0, 1.0334768470686888),
            (1.0, 7.5, 0.4796689337910206),
            (1.0, 60.0, 0.16280823094404429),
            (1.25, 0.1, 21.023099278916458),
            (1.25, 1.999, 1.1586348319725284),
            (1.25, 2.0, 1.158216424355124),
            (2.5, 1.0, 8.773198961208502),
            (2.5, 7.5, 0.6651116292143389),
            (5.0, 0.001, 3.84384168040005e+17),
            (5.0, 1.999, 69.80745121798762),
            (5.0, 2.0, 69.68655087607677),
            (5.0, 650.0, 0.050103165850266224),
        ];
        for (nu, xi, k) in want {
            let got = BesselK::new(nu).scaled(xi);
            assert!((got / k - 1.0).abs() < 1e-13, "K_{nu}({xi}): {got} vs {k}");
        }
        // Half orders in closed form: e^ξ K_{1/2}(ξ) = sqrt(π / (2ξ)).
        for xi in [0.01, 0.7, 1.99, 2.0, 3.3, 100.0] {
            let want = (std::f64::consts::PI / (2.0 * xi)).sqrt();
            let got = BesselK::new(0.5).scaled(xi);
            assert!((got / want - 1.0).abs() < 1e-14, "{xi}: {got} vs {want}");
        }
        // Against the quadrature it replaces, over the orders of waviness 0.1 to 10 and the
        // ξ of a road's harmonics.
        let mut worst = 0.0f64;
        for nu in [
            0.05,
            0.3,
            0.5,
            0.75,
            1.0,
            1.0 + 1e-9,
            1.5,
            2.2,
            3.0,
            4.5,
            5.0,
        ] {
            let k = BesselK::new(nu);
            for i in 0..60 {
                let xi = 1e-3 * 1.2f64.powi(i);
                let (a, b) = (k.scaled(xi), k_scaled_by_quadrature(nu, xi));
                worst = worst.max((a / b - 1.0).abs());
            }
        }
        assert!(worst < 1e-12, "{worst:e}");
    }

    #[test]
    fn temme_gamma_terms_match_ln_gamma() {
        for mu in [-0.5, -0.31, -1e-6, 0.0, 1e-8, 0.2, 0.4999] {
            let k = BesselK::new(mu + 3.0);
            assert_eq!(k.nl, 3);
            assert!((k.mu - mu).abs() < 1e-15);
            let gp = (-ln_gamma(1.0 + mu)).exp();
            let gm = (-ln_gamma(1.0 - mu)).exp();
            assert!((k.gampl / gp - 1.0).abs() < 1e-12, "{mu}");
            assert!((k.gammi / gm - 1.0).abs() < 1e-12, "{mu}");
            assert!((k.gam2 - 0.5 * (gm + gp)).abs() < 1e-12, "{mu}");
            if mu.abs() > 0.1 {
                assert!((k.gam1 - (gm - gp) / (2.0 * mu)).abs() < 1e-12, "{mu}");
            }
        }
        assert!((BesselK::new(1.0).gam1 + EULER).abs() < 1e-16);
    }
}
