//! The on-the-fly multiple-tau correlator (Ramirez, Sukumaran, Vorselaars and Likhtman, J.
//! Chem. Phys. 133, 154103 (2010); RHEOLOGY-NOTES "Analyses"): the time autocorrelations
//! <A(t) A(0)> of several channels (the stress components of a Green-Kubo G(t)) at lags from one
//! sample to ~10^7, in O(levels x points) memory and O(points) work a sample on average.
//!
//! Level 0 holds the last `points` (p) samples and correlates lags 0..p-1 exactly. Each level
//! l >= 1 works on block averages of m^l samples (a block closes every m^l samples) and keeps
//! the lags (p/m .. p-1) m^l, so the lag grid is dense at short times and logarithmic beyond:
//! p = 16, m = 2 and 20 levels reach 15 x 2^19 = 7,864,320 samples (LAMMPS's `ave/correlate/
//! long` defaults). Averaging blocks biases an exponential C(t) = exp(-t/tau) at lag J B by
//! [sinh(B x)/(B sinh x)]^2, x = dt/(2 tau): at most 7.1e-4 of C(0) for p = 16, m = 2.
//!
//! The state is plain numbers ([`Correlator::state`], [`Correlator::restored`]), so a
//! checkpointed run continues bit for bit.

/// The default points per level and averaging factor (p = 16, m = 2) and level count (20).
pub const POINTS: usize = 16;
pub const AVERAGING: usize = 2;
pub const LEVELS: usize = 20;
/// The most channels a correlator takes (a block's mean is passed up on the stack).
pub const MAX_CHANNELS: usize = 16;

/// A multiple-tau autocorrelator of `channels` series sampled together.
#[derive(Clone, Debug, PartialEq)]
pub struct Correlator {
    channels: usize,
    points: usize,
    averaging: usize,
    levels: usize,
    /// Per level, the last `points` values of each channel, newest first:
    /// `shift[(level * points + j) * channels + c]`; `filled[level]` of them are valid.
    shift: Vec<f64>,
    filled: Vec<usize>,
    /// Sums of A(t) A(t - lag) per level, lag index and channel, and how many products each
    /// holds (the same for every channel).
    sum: Vec<f64>,
    count: Vec<u64>,
    /// The open block of each level: the sum of its samples so far and how many.
    block: Vec<f64>,
    in_block: Vec<usize>,
    /// Samples taken at level 0, and the sum of each channel (for its mean).
    samples: u64,
    total: Vec<f64>,
}

/// What a correlator has measured: lags (in samples) and, per lag, the mean product of each
/// channel, with how many products it averages.
#[derive(Clone, Debug, PartialEq)]
pub struct Correlation {
    pub lags: Vec<u64>,
    /// `values[k][c]`: <A_c(t) A_c(t - lags[k])>.
    pub values: Vec<Vec<f64>>,
    pub counts: Vec<u64>,
    /// The mean of each channel over every sample.
    pub means: Vec<f64>,
}

impl Correlator {
    /// A correlator of `channels` series with `points` per level (even, >= 2), blocks of
    /// `averaging` (>= 2, dividing `points`) and `levels` (>= 1).
    pub fn new(channels: usize, points: usize, averaging: usize, levels: usize) -> Self {
        assert!(
            (1..=MAX_CHANNELS).contains(&channels) && levels >= 1,
            "1 to {MAX_CHANNELS} channels and at least one level"
        );
        assert!(
            averaging >= 2 && points >= averaging && points.is_multiple_of(averaging),
            "points ({points}) must be a multiple of the averaging factor ({averaging}) >= 2"
        );
        Correlator {
            channels,
            points,
            averaging,
            levels,
            shift: vec![0.0; levels * points * channels],
            filled: vec![0; levels],
            sum: vec![0.0; levels * points * channels],
            count: vec![0; levels * points],
            block: vec![0.0; levels * channels],
            in_block: vec![0; levels],
            samples: 0,
            total: vec![0.0; channels],
        }
    }

    /// The usual correlator: p = 16, m = 2, 20 levels (lags up to 7,864,320 samples).
    pub fn standard(channels: usize) -> Self {
        Correlator::new(channels, POINTS, AVERAGING, LEVELS)
    }

    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Samples taken so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// The bytes its state occupies.
    pub fn bytes(&self) -> usize {
        8 * (self.shift.len()
            + self.sum.len()
            + self.count.len()
            + self.block.len()
            + self.total.len()
            + 2 * self.levels)
    }

    /// Takes one sample of every channel (`values.len() == channels`). No allocation.
    pub fn add(&mut self, values: &[f64]) {
        assert_eq!(values.len(), self.channels, "one value per channel");
        self.samples += 1;
        for (t, v) in self.total.iter_mut().zip(values) {
            *t += v;
        }
        self.insert(0, values);
    }

    /// Pushes a value of every channel into `level` (a sample at level 0, a closed block
    /// above), correlates it with the values held, and feeds the level's open block.
    fn insert(&mut self, level: usize, values: &[f64]) {
        let (p, nc) = (self.points, self.channels);
        let base = level * p * nc;
        // newest first: shift the register by one and put the value in front
        let shift = &mut self.shift[base..base + p * nc];
        shift.copy_within(0..(p - 1) * nc, nc);
        shift[..nc].copy_from_slice(values);
        self.filled[level] = (self.filled[level] + 1).min(p);
        // level 0 correlates every lag; the others only those the lower levels do not
        let first = if level == 0 { 0 } else { p / self.averaging };
        for j in first..self.filled[level] {
            let row = base + j * nc;
            for c in 0..nc {
                self.sum[row + c] += values[c] * shift[j * nc + c];
            }
            self.count[level * p + j] += 1;
        }
        // the open block of this level closes every `averaging` values: its mean goes up
        if level + 1 < self.levels {
            let b = level * nc;
            for c in 0..nc {
                self.block[b + c] += values[c];
            }
            self.in_block[level] += 1;
            if self.in_block[level] == self.averaging {
                let m = self.averaging as f64;
                let mut mean = [0.0f64; MAX_CHANNELS];
                for c in 0..nc {
                    mean[c] = self.block[b + c] / m;
                    self.block[b + c] = 0.0;
                }
                self.in_block[level] = 0;
                self.insert(level + 1, &mean[..nc]);
            }
        }
    }

    /// Every lag the correlator can measure (in samples), ascending: 0..p-1, then
    /// (p/m..p-1) m^l for each level l >= 1.
    pub fn lag_grid(&self) -> Vec<u64> {
        let mut lags: Vec<u64> = (0..self.points as u64).collect();
        let mut block = 1u64;
        for _ in 1..self.levels {
            block *= self.averaging as u64;
            lags.extend((self.points / self.averaging..self.points).map(|j| j as u64 * block));
        }
        lags
    }

    /// The correlation measured so far, at every lag with at least one product.
    pub fn correlation(&self) -> Correlation {
        let (p, nc) = (self.points, self.channels);
        let mut out = Correlation {
            lags: Vec::new(),
            values: Vec::new(),
            counts: Vec::new(),
            means: self
                .total
                .iter()
                .map(|t| t / (self.samples.max(1) as f64))
                .collect(),
        };
        let mut block = 1u64;
        for level in 0..self.levels {
            let first = if level == 0 { 0 } else { p / self.averaging };
            for j in first..p {
                let n = self.count[level * p + j];
                if n == 0 {
                    continue;
                }
                let row = (level * p + j) * nc;
                out.lags.push(j as u64 * block);
                out.values
                    .push((0..nc).map(|c| self.sum[row + c] / n as f64).collect());
                out.counts.push(n);
            }
            block *= self.averaging as u64;
        }
        out
    }

    /// The state as numbers: the shape (channels, points, averaging, levels), then every
    /// register, sum and count (counts and fills as exact integers in f64 bit patterns).
    pub fn state(&self) -> Vec<u64> {
        let mut s = vec![
            self.channels as u64,
            self.points as u64,
            self.averaging as u64,
            self.levels as u64,
            self.samples,
        ];
        let bits = |v: &[f64], s: &mut Vec<u64>| s.extend(v.iter().map(|x| x.to_bits()));
        bits(&self.shift, &mut s);
        s.extend(self.filled.iter().map(|&f| f as u64));
        bits(&self.sum, &mut s);
        s.extend_from_slice(&self.count);
        bits(&self.block, &mut s);
        s.extend(self.in_block.iter().map(|&f| f as u64));
        bits(&self.total, &mut s);
        s
    }

    /// The correlator a [`Correlator::state`] describes, or why the numbers are none.
    pub fn restored(state: &[u64]) -> Result<Self, String> {
        let head = |i: usize| state.get(i).map(|&v| v as usize);
        let (Some(nc), Some(p), Some(m), Some(levels)) = (head(0), head(1), head(2), head(3))
        else {
            return Err("the correlator's state is truncated".into());
        };
        if nc == 0
            || nc > MAX_CHANNELS
            || levels == 0
            || levels > 64
            || m < 2
            || p < m
            || p % m != 0
            || p > 1024
        {
            return Err(format!(
                "the correlator's shape ({nc} channels, {p} points, averaging {m}, {levels} \
                 levels) is not one selm writes"
            ));
        }
        let mut c = Correlator::new(nc, p, m, levels);
        let want =
            5 + c.shift.len() + levels + c.sum.len() + c.count.len() + c.block.len() + levels + nc;
        if state.len() != want {
            return Err(format!(
                "the correlator's state has {} numbers, not the {want} of its shape",
                state.len()
            ));
        }
        c.samples = state[4];
        let mut at = 5;
        let mut take = |n: usize| {
            let s = &state[at..at + n];
            at += n;
            s
        };
        let floats = |s: &[u64]| s.iter().map(|&b| f64::from_bits(b)).collect::<Vec<f64>>();
        c.shift = floats(take(c.shift.len()));
        c.filled = take(levels).iter().map(|&v| (v as usize).min(p)).collect();
        c.sum = floats(take(c.sum.len()));
        c.count = take(c.count.len()).to_vec();
        c.block = floats(take(c.block.len()));
        c.in_block = take(levels)
            .iter()
            .map(|&v| (v as usize).min(m - 1))
            .collect();
        c.total = floats(take(nc));
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Gaussian AR(1) samples x_{n+1} = a x_n + sqrt(1 - a^2) xi (unit variance, C(k) = a^k),
    /// from a fixed xorshift stream and Box-Muller.
    fn ar1(a: f64, n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        let mut uniform = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let mut x = 0.0;
        let b = (1.0 - a * a).sqrt();
        (0..n)
            .map(|_| {
                let g = (-2.0 * uniform().ln()).sqrt() * (std::f64::consts::TAU * uniform()).cos();
                x = a * x + b * g;
                x
            })
            .collect()
    }

    /// Mean of x[t] x[t - lag] over every pair of a series.
    fn brute(x: &[f64], lag: usize) -> (f64, u64) {
        let n = x.len() - lag;
        (
            (lag..x.len()).map(|t| x[t] * x[t - lag]).sum::<f64>() / n as f64,
            n as u64,
        )
    }

    /// Level 0 is the exact correlation of the samples; level l is the exact correlation of
    /// the series of closed blocks of m^l samples (to round-off): the algorithm, lag by lag.
    #[test]
    fn every_lag_is_the_exact_correlation_of_its_blocks() {
        let x = ar1(0.9, 1000, 3);
        let y: Vec<f64> = x.iter().map(|v| 2.0 - v).collect();
        let mut c = Correlator::new(2, 8, 2, 4);
        for (a, b) in x.iter().zip(&y) {
            c.add(&[*a, *b]);
        }
        let r = c.correlation();
        let mut checked = 0;
        for (k, &lag) in r.lags.iter().enumerate() {
            // the level whose lags these are: block size B, lag J B
            let level = if lag < 8 {
                0
            } else {
                (lag / 8).ilog2() as usize + 1
            };
            let bsize = 1usize << level;
            for (ch, series) in [&x, &y].iter().enumerate() {
                let blocks: Vec<f64> = series
                    .chunks_exact(bsize)
                    .map(|b| b.iter().sum::<f64>() / bsize as f64)
                    .collect();
                let (want, n) = brute(&blocks, lag as usize / bsize);
                assert_eq!(r.counts[k], n, "lag {lag}");
                assert!(
                    (r.values[k][ch] - want).abs() <= 1e-12 * want.abs().max(1.0),
                    "lag {lag} channel {ch}: {} vs {want}",
                    r.values[k][ch]
                );
                checked += 1;
            }
        }
        // lags 0..7, then 8..14 step 2, 16..28 step 4, 32..56 step 8: 8 + 3 x 4
        assert_eq!(r.lags.len(), 20, "{:?}", r.lags);
        assert_eq!(r.lags, c.lag_grid());
        assert_eq!(checked, 40);
        assert!((r.means[1] - (2.0 - r.means[0])).abs() < 1e-12);
    }

    /// An AR(1) series of 2^21 samples with tau = 50 samples (a = exp(-1/50)): every lag of
    /// the standard correlator agrees with the exact expectation of its blocked estimate,
    /// (1/B^2) sum over the two blocks of a^|J B + i - k| (the block-average bias included),
    /// within 5 standard errors. The error of a mean of n products of a process with
    /// correlation time tau is about sqrt((1 + C(lag)^2) (1 + 2 tau') / n) with tau' the
    /// integrated time of the products (<= tau here): 5 sigma over ~150 lags leaves a false
    /// alarm below 1e-4.
    #[test]
    fn an_exponential_correlation_comes_out_with_its_block_bias() {
        let tau = 50.0f64;
        let a = (-1.0 / tau).exp();
        let n = 1 << 21;
        let x = ar1(a, n, 11);
        let mut c = Correlator::standard(1);
        for v in &x {
            c.add(&[*v]);
        }
        let r = c.correlation();
        let mut worst_bias = 0.0f64;
        for (k, &lag) in r.lags.iter().enumerate() {
            let level = if lag < 16 {
                0
            } else {
                (lag / 16).ilog2() as usize + 1
            };
            // sum over i, k of a^|L + i - k| = sum over d of (B - |d|) a^|L + d|
            let b = 1i64 << level;
            let lag_i = lag as i64;
            let want = (-(b - 1)..b)
                .map(|d| (b - d.abs()) as f64 * a.powi((lag_i + d).unsigned_abs() as i32))
                .sum::<f64>()
                / (b * b) as f64;
            if lag > 0 {
                worst_bias = worst_bias.max((a.powi(lag as i32) - want).abs());
            }
            let se = ((1.0 + want * want) * (1.0 + 2.0 * tau) / r.counts[k] as f64).sqrt();
            assert!(
                (r.values[k][0] - want).abs() < 5.0 * se,
                "lag {lag}: {} vs {want} (se {se})",
                r.values[k][0]
            );
        }
        assert!(r.lags.len() > 100 && *r.lags.last().unwrap() >= 1 << 16);
        // the bias the notes state, at most 7.06e-4 of C(0) for p = 16, m = 2 over all tau:
        // here (tau = 50 samples) the largest is 6.59e-4, at level 4, J = 8
        assert!((6.5e-4..7.1e-4).contains(&worst_bias), "{worst_bias}");
    }

    /// A run stopped, its state written and read back, and continued gives the uninterrupted
    /// correlator bit for bit; bad states are refused; the standard one is small.
    #[test]
    fn the_state_round_trips_bit_for_bit() {
        let x = ar1(0.95, 5000, 5);
        let mut whole = Correlator::standard(3);
        let mut first = Correlator::standard(3);
        for (i, v) in x.iter().enumerate() {
            let s = [*v, -v, v * v];
            whole.add(&s);
            if i < 2777 {
                first.add(&s);
            }
        }
        let mut resumed = Correlator::restored(&first.state()).unwrap();
        assert_eq!(resumed, first);
        for v in &x[2777..] {
            resumed.add(&[*v, -v, v * v]);
        }
        assert_eq!(resumed.state(), whole.state());
        assert_eq!(resumed.correlation(), whole.correlation());
        let mut bad = first.state();
        bad.pop();
        assert!(Correlator::restored(&bad).unwrap_err().contains("numbers"));
        assert!(Correlator::restored(&[3, 15, 2, 20]).is_err());
        assert!(Correlator::restored(&[]).is_err());
        // 20 levels of 16 points: 7,864,320 samples of lag in ~10 kB a channel
        let one = Correlator::standard(1);
        assert!(one.bytes() < 10_500, "{}", one.bytes());
        let mut c = Correlator::standard(1);
        for _ in 0..(1 << 23) {
            c.add(&[1.0]);
        }
        assert_eq!(*c.correlation().lags.last().unwrap(), 15 << 19);
    }
}
