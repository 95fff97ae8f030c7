//! Counter-based random streams. Every draw is a pure function of (seed, purpose, step,
//! item): a 64-bit key is hashed from these and starts a SplitMix64 counter, whose draws
//! feed a ziggurat normal sampler. Results are therefore independent of the thread count
//! and of the order in which modes or particles are visited, and any step can be
//! regenerated on its own (what checkpoints need).

/// What a stream is used for; separates the streams of one seed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Purpose {
    /// Thermal noise of the fluid modes.
    FluidNoise = 1,
    /// Initial structures (random dimers and the like).
    Builder = 2,
    /// Test and validation sampling.
    Validation = 3,
}

/// The 64-bit finaliser of MurmurHash3 / SplitMix64: a bijection with full avalanche.
#[inline]
fn fmix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A keyed family of random streams.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Streams {
    seed: u64,
}

impl Streams {
    pub fn new(seed: u64) -> Self {
        Streams { seed }
    }
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The seed of replica `k` of a run with this seed: replica 0 keeps the seed, the others
    /// get hashed seeds, so replicas are independent and each is reproducible on its own.
    pub fn replica_seed(&self, k: u64) -> u64 {
        if k == 0 {
            self.seed
        } else {
            fmix(fmix(self.seed ^ 0x7265_706c_6963_6100) ^ k.wrapping_mul(0x9e37_79b9_7f4a_7c15))
        }
    }

    /// The key of one (purpose, step): hash it once per step, then key items cheaply
    /// with [`Streams::item_key`].
    #[inline]
    pub fn step_key(&self, purpose: Purpose, step: u64) -> u64 {
        let mut h = fmix(self.seed ^ 0x5e1a_0000_0000_0000);
        h = fmix(h ^ (purpose as u64).wrapping_mul(GAMMA));
        fmix(h ^ step.wrapping_mul(0xd1b5_4a32_d192_ed03))
    }

    /// The key of `item` under a step key.
    #[inline]
    pub fn item_key(step_key: u64, item: u64) -> u64 {
        fmix(step_key ^ item.wrapping_mul(0x8cb9_2ba7_2f3d_8dd7))
    }

    /// The generator for one (purpose, step, item) triple.
    #[inline]
    pub fn rng(&self, purpose: Purpose, step: u64, item: u64) -> Draws {
        Draws::from_key(Self::item_key(self.step_key(purpose, step), item))
    }
}

/// The SplitMix64 increment (the golden ratio in 64 bits, odd).
const GAMMA: u64 = 0x9e37_79b9_7f4a_7c15;

/// A sequence of draws from one key: SplitMix64 (Steele, Lea, Flood 2014), whose n-th
/// output is fmix(key + n GAMMA), so a stream is a counter and sub-streams are offsets of
/// it (see [`Draws::sub`]). Normals come from a 256-layer ziggurat (Marsaglia and Tsang
/// 2000, with Doornik's symmetric variant): one 64-bit draw per normal on the fast path
/// (98.8 % of draws), written out here, monomorphic and inlined, because the fluid noise
/// draws two normals per stored mode and step and this is the inner loop of the solve.
#[derive(Clone, Debug)]
pub struct Draws {
    state: u64,
}

impl Draws {
    /// The stream of `key` (a hashed key: see [`Streams::rng`], [`Streams::step_key`]).
    #[inline]
    pub fn from_key(key: u64) -> Self {
        Draws { state: key }
    }

    /// Sub-stream `j` of `key`: the counter started 2^40 j draws further on. Sub-streams of
    /// one key are disjoint as long as each takes fewer than 2^40 draws.
    #[inline]
    pub fn sub(key: u64, j: u64) -> Self {
        Draws {
            state: key.wrapping_add((j << 40).wrapping_mul(GAMMA)),
        }
    }

    #[inline]
    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GAMMA);
        fmix(self.state)
    }

    /// A uniform variate in [0, 1) with 53 random bits.
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A uniform variate in (0, 1].
    #[inline]
    fn uniform_open0(&mut self) -> f64 {
        ((self.next_u64() >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A standard normal variate.
    #[inline]
    pub fn normal(&mut self) -> f64 {
        let z = ziggurat();
        loop {
            let bits = self.next_u64();
            let i = (bits & 0xff) as usize;
            // symmetric uniform in (-1, 1) from the 52 high bits
            let u = ((bits >> 12) as f64 + 0.5) * (2.0 / (1u64 << 52) as f64) - 1.0;
            let x = u * z.x[i];
            if x.abs() < z.x[i + 1] {
                return x;
            }
            if let Some(x) = self.normal_slow(z, i, x, u) {
                return x;
            }
        }
    }

    /// The ziggurat's rare cases: the base strip's tail beyond R, or the wedge of layer i.
    #[cold]
    #[inline(never)]
    fn normal_slow(&mut self, z: &Ziggurat, i: usize, x: f64, u: f64) -> Option<f64> {
        if i == 0 {
            // Marsaglia's tail method: x > R with density proportional to exp(-x^2/2)
            loop {
                let a = self.uniform_open0().ln() / ZIG_R;
                let b = self.uniform_open0().ln();
                if -2.0 * b >= a * a {
                    return Some(if u < 0.0 { a - ZIG_R } else { ZIG_R - a });
                }
            }
        }
        let y = z.f[i + 1] + (z.f[i] - z.f[i + 1]) * self.uniform();
        (y < (-0.5 * x * x).exp()).then_some(x)
    }
}

/// Right edge of the base layer and the area of every layer of the 256-layer normal
/// ziggurat (Marsaglia and Tsang 2000, Table 1).
const ZIG_R: f64 = 3.654_152_885_361_009;
const ZIG_V: f64 = 0.004_928_673_233_99;

/// Layer edges x[0] > x[1] = R > ... > x[256] = 0 and f[i] = exp(-x[i]^2/2); x[0] = V/f(R)
/// is the width of the base layer's rectangle of area V.
struct Ziggurat {
    x: [f64; 257],
    f: [f64; 257],
}

fn ziggurat() -> &'static Ziggurat {
    static Z: std::sync::OnceLock<Ziggurat> = std::sync::OnceLock::new();
    Z.get_or_init(|| {
        let pdf = |x: f64| (-0.5 * x * x).exp();
        let mut x = [0.0; 257];
        x[0] = ZIG_V / pdf(ZIG_R);
        x[1] = ZIG_R;
        for i in 2..256 {
            x[i] = (-2.0 * (ZIG_V / x[i - 1] + pdf(x[i - 1])).ln()).sqrt();
        }
        x[256] = 0.0;
        let f = x.map(pdf);
        Ziggurat { x, f }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The layers close: the top layer's rectangle reaches height 1 (f(0)), so every layer
    /// has area V and the recurrence from R is consistent with the table of Marsaglia and
    /// Tsang.
    #[test]
    fn ziggurat_layers_close_at_the_top() {
        let z = ziggurat();
        let top = z.f[255] + ZIG_V / z.x[255];
        assert!((top - 1.0).abs() < 1e-9, "{top}");
        assert!(z.x.windows(2).all(|w| w[0] > w[1]));
    }

    /// 1e6 normals from many keys: the Kolmogorov-Smirnov distance to the normal CDF below
    /// its 0.1 % critical value 1.95/sqrt(n); mean, variance, kurtosis within 5 standard
    /// errors (1/sqrt(n), sqrt(2/n), sqrt(96/n)); the fraction beyond the ziggurat's base
    /// R = 3.654 (the tail algorithm) within 5 binomial standard errors of 2 Q(R).
    #[test]
    fn normals_follow_the_normal_law_including_the_tail() {
        let s = Streams::new(7);
        let n = 1_000_000usize;
        let mut v: Vec<f64> = Vec::with_capacity(n);
        for item in 0..(n / 100) as u64 {
            let mut r = s.rng(Purpose::Validation, 3, item);
            v.extend((0..100).map(|_| r.normal()));
        }
        let nf = n as f64;
        let m = v.iter().sum::<f64>() / nf;
        let m2 = v.iter().map(|x| x * x).sum::<f64>() / nf;
        let m4 = v.iter().map(|x| x.powi(4)).sum::<f64>() / nf;
        assert!(m.abs() < 5.0 / nf.sqrt(), "{m}");
        assert!((m2 - 1.0).abs() < 5.0 * (2.0 / nf).sqrt(), "{m2}");
        assert!((m4 - 3.0).abs() < 5.0 * (96.0 / nf).sqrt(), "{m4}");
        let q_r = 0.5 * erfc(ZIG_R / std::f64::consts::SQRT_2);
        let tail = v.iter().filter(|x| x.abs() > ZIG_R).count() as f64 / nf;
        let p = 2.0 * q_r;
        assert!((tail - p).abs() < 5.0 * (p / nf).sqrt(), "{tail} vs {p}");
        v.sort_by(|a, b| a.total_cmp(b));
        let d = v
            .iter()
            .enumerate()
            .map(|(i, &x)| {
                let c = 0.5 * erfc(-x / std::f64::consts::SQRT_2);
                (c - i as f64 / nf)
                    .abs()
                    .max((c - (i + 1) as f64 / nf).abs())
            })
            .fold(0.0, f64::max);
        assert!(d < 1.95 / nf.sqrt(), "KS distance {d}");
    }

    /// erfc by its continued fraction / series (|error| < 1e-12 on the range used here).
    fn erfc(x: f64) -> f64 {
        if x < 0.0 {
            return 2.0 - erfc(-x);
        }
        if x < 2.5 {
            // erf series: 2/sqrt(pi) sum (-1)^n x^(2n+1) / (n! (2n+1))
            let (mut term, mut sum, mut k) = (x, x, 0.0);
            while term.abs() > 1e-17 * sum.abs() {
                k += 1.0;
                term *= -x * x / k;
                sum += term / (2.0 * k + 1.0);
            }
            return 1.0 - 2.0 / std::f64::consts::PI.sqrt() * sum;
        }
        // Lentz continued fraction for erfc
        let mut f = x;
        let (mut c, mut d) = (x, 0.0);
        for k in 1..200 {
            let a = k as f64 / 2.0;
            d = 1.0 / (x + a * d);
            c = x + a / c;
            let delta = c * d;
            f *= delta;
            if (delta - 1.0).abs() < 1e-16 {
                break;
            }
        }
        (-x * x).exp() / (f * std::f64::consts::PI.sqrt())
    }

    #[test]
    fn erfc_matches_known_values() {
        assert!((erfc(0.5) - 0.479_500_122_186_953_5).abs() < 1e-13);
        assert!((erfc(3.0) - 2.209_049_699_858_544e-5).abs() < 1e-17);
        assert!((erfc(-1.0) - 1.842_700_792_949_715).abs() < 1e-13);
    }

    /// Mean and variance of 2e5 normals within 5 standard errors
    /// (se(mean) = 1/sqrt(n), se(var) = sqrt(2/n)); neighbouring keys uncorrelated.
    #[test]
    fn normals_have_unit_variance_and_keys_are_independent() {
        let s = Streams::new(42);
        let n = 200_000;
        let (mut m, mut v, mut c) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let a = s.rng(Purpose::FluidNoise, 7, i).normal();
            let b = s.rng(Purpose::FluidNoise, 7, i + 1).normal();
            m += a;
            v += a * a;
            c += a * b;
        }
        let nf = n as f64;
        assert!((m / nf).abs() < 5.0 / nf.sqrt());
        assert!((v / nf - 1.0).abs() < 5.0 * (2.0 / nf).sqrt());
        assert!((c / nf).abs() < 5.0 / nf.sqrt());
        // same key, same numbers
        assert_eq!(
            s.rng(Purpose::Builder, 1, 2).normal(),
            s.rng(Purpose::Builder, 1, 2).normal()
        );
    }
}
