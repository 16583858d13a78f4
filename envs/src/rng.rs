//! numpy's `SeedSequence` and `PCG64`, bit for bit, so that a seed means the
//! same start here as in Gymnasium.
//!
//! Gymnasium seeds an env with `np.random.Generator(np.random.PCG64(
//! np.random.SeedSequence(seed)))` (`gymnasium.utils.seeding.np_random`).
//! The algorithms, as numpy implements them:
//!
//! * **SeedSequence** (`numpy/random/bit_generator.pyx`): the seed is split
//!   into 32-bit words, least significant first; a pool of 4 words is filled
//!   by `hashmix` (multiplier `0x931e8875`, start `0x43b0d7e5`), every pool
//!   word is mixed with every other (`mix`: `0xca01f9dd·x − 0x4973f715·y`,
//!   xorshift 16), and `generate_state` cycles through the pool with a
//!   second hash (start `0x8b51f9dd`, multiplier `0x58f38ded`).
//! * **PCG64** (`numpy/random/src/pcg64`): a 128-bit LCG (multiplier
//!   `0x2360ed051fc65da44385df649fccf645`) with the XSL-RR output function;
//!   seeded from four `generate_state` words as `state = w0·2⁶⁴ + w1`,
//!   `inc = w2·2⁶⁴ + w3` through PCG's `srandom`.
//! * **Generator.random / uniform**: `next_double = (next_u64 >> 11) · 2⁻⁵³`
//!   and `uniform(low, high) = low + (high − low) · next_double`.
//!
//! MinAtar draws from the legacy `np.random.RandomState(seed)` instead, so
//! [`Mt19937`] is that generator: Matsumoto & Nishimura's MT19937 with
//! `init_genrand` seeding for a 32-bit seed (`init_by_array` for a key),
//! `random_sample() = ((u32 >> 5)·2²⁶ + (u32 >> 6)) · 2⁻⁵³` and
//! `randint(low, high)` by masked rejection on 32-bit outputs
//! (`numpy/random/src/distributions/distributions.c`,
//! `buffered_bounded_masked_uint32`; no draw at all when `high − low = 1`).

const POOL_SIZE: usize = 4;
const INIT_A: u32 = 0x43b0_d7e5;
const MULT_A: u32 = 0x931e_8875;
const INIT_B: u32 = 0x8b51_f9dd;
const MULT_B: u32 = 0x58f3_8ded;
const MIX_MULT_L: u32 = 0xca01_f9dd;
const MIX_MULT_R: u32 = 0x4973_f715;
const XSHIFT: u32 = 16;

fn hashmix(value: u32, hash_const: &mut u32) -> u32 {
    let mut value = value ^ *hash_const;
    *hash_const = hash_const.wrapping_mul(MULT_A);
    value = value.wrapping_mul(*hash_const);
    value ^ (value >> XSHIFT)
}

fn mix(x: u32, y: u32) -> u32 {
    let result = MIX_MULT_L
        .wrapping_mul(x)
        .wrapping_sub(MIX_MULT_R.wrapping_mul(y));
    result ^ (result >> XSHIFT)
}

/// numpy's `SeedSequence` (pool size 4, no spawn key).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SeedSequence {
    pool: [u32; POOL_SIZE],
}

impl SeedSequence {
    /// `SeedSequence(seed)` for a non-negative integer seed.
    pub fn new(seed: u64) -> SeedSequence {
        let low = seed as u32;
        let high = (seed >> 32) as u32;
        if high == 0 {
            SeedSequence::from_entropy_words(&[low])
        } else {
            SeedSequence::from_entropy_words(&[low, high])
        }
    }

    /// `SeedSequence(entropy)` where `entropy` is already split into 32-bit
    /// words, least significant first.
    pub fn from_entropy_words(entropy: &[u32]) -> SeedSequence {
        let mut pool = [0u32; POOL_SIZE];
        let mut hash_const = INIT_A;
        for (i, word) in pool.iter_mut().enumerate() {
            *word = hashmix(entropy.get(i).copied().unwrap_or(0), &mut hash_const);
        }
        for i_src in 0..POOL_SIZE {
            for i_dst in 0..POOL_SIZE {
                if i_src != i_dst {
                    let hashed = hashmix(pool[i_src], &mut hash_const);
                    pool[i_dst] = mix(pool[i_dst], hashed);
                }
            }
        }
        for &word in entropy.iter().skip(POOL_SIZE) {
            for pool_word in pool.iter_mut() {
                let hashed = hashmix(word, &mut hash_const);
                *pool_word = mix(*pool_word, hashed);
            }
        }
        SeedSequence { pool }
    }

    /// `generate_state(n_words, np.uint32)`.
    pub fn generate_state_u32(&self, n_words: usize) -> Vec<u32> {
        let mut hash_const = INIT_B;
        (0..n_words)
            .map(|i| {
                let mut value = self.pool[i % POOL_SIZE] ^ hash_const;
                hash_const = hash_const.wrapping_mul(MULT_B);
                value = value.wrapping_mul(hash_const);
                value ^ (value >> XSHIFT)
            })
            .collect()
    }

    /// `generate_state(n_words, np.uint64)`: pairs of 32-bit words, the
    /// first of each pair as the low half.
    pub fn generate_state_u64(&self, n_words: usize) -> Vec<u64> {
        self.generate_state_u32(2 * n_words)
            .chunks_exact(2)
            .map(|pair| u64::from(pair[0]) | (u64::from(pair[1]) << 32))
            .collect()
    }
}

const PCG_MULTIPLIER: u128 = 0x2360_ed05_1fc6_5da4_4385_df64_9fcc_f645;

/// numpy's `PCG64` bit generator (PCG XSL-RR 128/64) with the
/// `Generator.random`/`uniform` conversions.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Pcg64 {
    state: u128,
    inc: u128,
}

impl Pcg64 {
    /// `PCG64(SeedSequence(seed))`, i.e. `np.random.default_rng(seed)`.
    pub fn seed(seed: u64) -> Pcg64 {
        Pcg64::from_seed_sequence(&SeedSequence::new(seed))
    }

    /// `PCG64(seed_sequence)`.
    pub fn from_seed_sequence(seed_sequence: &SeedSequence) -> Pcg64 {
        let words = seed_sequence.generate_state_u64(4);
        let init_state = (u128::from(words[0]) << 64) | u128::from(words[1]);
        let init_seq = (u128::from(words[2]) << 64) | u128::from(words[3]);
        let mut rng = Pcg64 {
            state: 0,
            inc: (init_seq << 1) | 1,
        };
        rng.advance_lcg();
        rng.state = rng.state.wrapping_add(init_state);
        rng.advance_lcg();
        rng
    }

    /// A generator seeded from system entropy (128 bits, as
    /// `SeedSequence(None)`), for envs reset without ever being seeded.
    pub fn from_system_entropy() -> Pcg64 {
        use std::collections::hash_map::RandomState;
        use std::hash::{BuildHasher, Hasher};
        let mut words = [0u32; 4];
        for (i, pair) in words.chunks_exact_mut(2).enumerate() {
            let mut hasher = RandomState::new().build_hasher();
            hasher.write_usize(i);
            if let Ok(elapsed) = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH)
            {
                hasher.write_u128(elapsed.as_nanos());
            }
            let value = hasher.finish();
            pair[0] = value as u32;
            pair[1] = (value >> 32) as u32;
        }
        Pcg64::from_seed_sequence(&SeedSequence::from_entropy_words(&words))
    }

    /// A generator in the given raw state (numpy's `bit_generator.state`
    /// `state` and `inc`).
    pub fn from_raw_state(state: u128, inc: u128) -> Pcg64 {
        Pcg64 { state, inc }
    }

    /// The raw `(state, inc)` pair, as numpy's `bit_generator.state` shows it.
    pub fn raw_state(&self) -> (u128, u128) {
        (self.state, self.inc)
    }

    fn advance_lcg(&mut self) {
        self.state = self
            .state
            .wrapping_mul(PCG_MULTIPLIER)
            .wrapping_add(self.inc);
    }

    /// The next raw 64-bit output (`bit_generator.random_raw()`).
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.advance_lcg();
        let state = self.state;
        let xored = ((state >> 64) as u64) ^ (state as u64);
        xored.rotate_right((state >> 122) as u32)
    }

    /// A double in `[0, 1)`: `(next_u64 >> 11) · 2⁻⁵³` (`Generator.random()`).
    #[inline]
    pub fn next_double(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0)
    }

    /// `Generator.uniform(low, high)`: `low + (high − low) · next_double`.
    #[inline]
    pub fn uniform(&mut self, low: f64, high: f64) -> f64 {
        low + (high - low) * self.next_double()
    }

    /// An integer in `0..n` (0 when `n` is 0), by Lemire's multiply-shift
    /// with rejection on the 64-bit output (unbiased; not numpy's `integers`).
    pub fn below(&mut self, n: u64) -> u64 {
        let n = n.max(1);
        let threshold = n.wrapping_neg() % n;
        loop {
            let product = u128::from(self.next_u64()) * u128::from(n);
            if (product as u64) >= threshold {
                return (product >> 64) as u64;
            }
        }
    }
}

const MT_N: usize = 624;
const MT_M: usize = 397;
const MT_MATRIX_A: u32 = 0x9908_b0df;
const MT_UPPER_MASK: u32 = 0x8000_0000;
const MT_LOWER_MASK: u32 = 0x7fff_ffff;

/// The legacy `np.random.RandomState` generator: MT19937 with numpy's
/// `rand`/`random_sample` and `randint` conversions, bit for bit.
#[derive(Clone)]
pub struct Mt19937 {
    state: Box<[u32; MT_N]>,
    index: usize,
}

impl std::fmt::Debug for Mt19937 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mt19937")
            .field("index", &self.index)
            .finish_non_exhaustive()
    }
}

impl Mt19937 {
    /// `np.random.RandomState(seed)` for a 32-bit seed (`init_genrand`).
    pub fn seed(seed: u32) -> Mt19937 {
        let mut state = Box::new([0u32; MT_N]);
        state[0] = seed;
        for i in 1..MT_N {
            let previous = state[i - 1];
            state[i] = 1_812_433_253u32
                .wrapping_mul(previous ^ (previous >> 30))
                .wrapping_add(i as u32);
        }
        Mt19937 { state, index: MT_N }
    }

    /// `np.random.RandomState(seed)` for any `u64` seed: `init_genrand` when
    /// the seed fits 32 bits (numpy's only accepted integers), otherwise
    /// `init_by_array` on its two 32-bit words, low first (what numpy does
    /// for `RandomState([low, high])`).
    pub fn seed_u64(seed: u64) -> Mt19937 {
        match u32::try_from(seed) {
            Ok(seed) => Mt19937::seed(seed),
            Err(_) => Mt19937::from_key(&[seed as u32, (seed >> 32) as u32]),
        }
    }

    /// MT19937's `init_by_array(key)` (numpy's array seeds, and CPython's
    /// `random.seed(n)` with the 32-bit words of `n`, low first).
    pub fn from_key(key: &[u32]) -> Mt19937 {
        let mut rng = Mt19937::seed(19_650_218);
        let state = &mut rng.state;
        let key_len = key.len().max(1);
        let (mut i, mut j) = (1usize, 0usize);
        for _ in 0..MT_N.max(key_len) {
            let previous = state[i - 1];
            let word = key.get(j).copied().unwrap_or(0);
            state[i] = (state[i] ^ (previous ^ (previous >> 30)).wrapping_mul(1_664_525))
                .wrapping_add(word)
                .wrapping_add(j as u32);
            i += 1;
            j += 1;
            if i >= MT_N {
                state[0] = state[MT_N - 1];
                i = 1;
            }
            if j >= key_len {
                j = 0;
            }
        }
        for _ in 0..MT_N - 1 {
            let previous = state[i - 1];
            state[i] = (state[i] ^ (previous ^ (previous >> 30)).wrapping_mul(1_566_083_941))
                .wrapping_sub(i as u32);
            i += 1;
            if i >= MT_N {
                state[0] = state[MT_N - 1];
                i = 1;
            }
        }
        state[0] = 0x8000_0000;
        rng.index = MT_N;
        rng
    }

    /// A generator seeded from system entropy, for envs reset without ever
    /// being seeded.
    pub fn from_system_entropy() -> Mt19937 {
        let (state, _) = Pcg64::from_system_entropy().raw_state();
        Mt19937::from_key(&[
            state as u32,
            (state >> 32) as u32,
            (state >> 64) as u32,
            (state >> 96) as u32,
        ])
    }

    /// A generator in the given raw state, as `RandomState.set_state(
    /// ("MT19937", key, position))` (without the Gaussian cache, which the
    /// games never fill); None if `position` exceeds 624.
    pub fn from_raw_state(key: &[u32; MT_N], position: usize) -> Option<Mt19937> {
        (position <= MT_N).then(|| Mt19937 {
            state: Box::new(*key),
            index: position,
        })
    }

    /// The 624-word key of `RandomState.get_state()`.
    pub fn key(&self) -> &[u32; MT_N] {
        &self.state
    }

    /// The position in the key of `RandomState.get_state()`: how many of
    /// its words the generator has used (624: a twist comes next).
    pub fn position(&self) -> usize {
        self.index
    }

    fn twist(&mut self) {
        let state = &mut self.state;
        for i in 0..MT_N {
            let y = (state[i] & MT_UPPER_MASK) | (state[(i + 1) % MT_N] & MT_LOWER_MASK);
            let mut next = state[(i + MT_M) % MT_N] ^ (y >> 1);
            if y & 1 == 1 {
                next ^= MT_MATRIX_A;
            }
            state[i] = next;
        }
        self.index = 0;
    }

    /// The next tempered 32-bit output (`genrand_int32`).
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        if self.index >= MT_N {
            self.twist();
        }
        let mut y = self.state[self.index];
        self.index += 1;
        y ^= y >> 11;
        y ^= (y << 7) & 0x9d2c_5680;
        y ^= (y << 15) & 0xefc6_0000;
        y ^ (y >> 18)
    }

    /// A double in `[0, 1)` from two outputs (`RandomState.rand()`).
    #[inline]
    pub fn random_sample(&mut self) -> f64 {
        let a = f64::from(self.next_u32() >> 5);
        let b = f64::from(self.next_u32() >> 6);
        (a * 67_108_864.0 + b) / 9_007_199_254_740_992.0
    }

    /// `RandomState.randint(low, high)`: an integer in `low..high` by masked
    /// rejection; `low` when the range holds one value (no draw).
    ///
    /// # Panics
    /// If `high <= low` or the range exceeds 32 bits (numpy raises there too;
    /// the games only ask for small ranges).
    pub fn randint(&mut self, low: i64, high: i64) -> i64 {
        assert!(high > low, "randint needs low < high, got {low}..{high}");
        let range = u64::try_from(high - low - 1).expect("positive range");
        assert!(range <= u64::from(u32::MAX), "randint range beyond 32 bits");
        if range == 0 {
            return low;
        }
        let range = range as u32;
        let mask = u32::MAX >> range.leading_zeros();
        loop {
            let value = self.next_u32() & mask;
            if value <= range {
                return low + i64::from(value);
            }
        }
    }
}

/// An env's generator with Gymnasium's seeding rules
/// (`gymnasium.Env.reset(seed=...)`).
#[derive(Debug, Clone, Default)]
pub struct EnvRng {
    rng: Option<Pcg64>,
}

impl EnvRng {
    /// The generator to draw a reset from: reseeded when `seed` is given,
    /// the current one otherwise (seeded from system entropy the first time).
    pub fn for_reset(&mut self, seed: Option<u64>) -> &mut Pcg64 {
        match seed {
            Some(seed) => self.rng.insert(Pcg64::seed(seed)),
            None => self.rng.get_or_insert_with(Pcg64::from_system_entropy),
        }
    }

    /// The generator, seeded from system entropy if it never was.
    pub fn generator(&mut self) -> &mut Pcg64 {
        self.for_reset(None)
    }

    /// The generator as it is, None if it was never seeded (no draw, no
    /// seeding: for taking a snapshot).
    pub fn current(&self) -> Option<&Pcg64> {
        self.rng.as_ref()
    }

    /// An env generator holding `rng` (None: never seeded), as restored
    /// from a snapshot.
    pub fn with_generator(rng: Option<Pcg64>) -> EnvRng {
        EnvRng { rng }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seed_zero_matches_numpy_default_rng() {
        // np.random.default_rng(0).bit_generator.state and .random()
        let mut rng = Pcg64::seed(0);
        assert_eq!(
            rng.raw_state(),
            (
                35_399_562_948_360_463_058_890_781_895_381_311_971,
                87_136_372_517_582_989_555_478_159_403_783_844_777
            )
        );
        assert_eq!(rng.next_u64(), 11_749_869_230_777_074_271);
        assert_eq!(rng.next_double(), 0.2697867137638703);
    }

    #[test]
    fn large_seeds_use_two_entropy_words() {
        assert_ne!(SeedSequence::new(1 << 32), SeedSequence::new(0));
        assert_eq!(SeedSequence::new(7), SeedSequence::from_entropy_words(&[7]));
        assert_eq!(
            SeedSequence::new((3 << 32) | 7),
            SeedSequence::from_entropy_words(&[7, 3])
        );
    }

    #[test]
    fn below_stays_in_range() {
        let mut rng = Pcg64::seed(1);
        assert!((0..1000).all(|_| rng.below(5) < 5));
    }

    #[test]
    fn mt19937_matches_numpy_random_state() {
        // np.random.RandomState(s).randint(2**32, dtype=np.uint32) for s = 0, 1, 2
        // (the first words recorded in tests/data/parity/minatar_breakout.jsonl)
        let mut rng = Mt19937::seed(0);
        let words: Vec<u32> = (0..4).map(|_| rng.next_u32()).collect();
        assert_eq!(
            words,
            [2_357_136_044, 2_546_248_239, 3_071_714_933, 3_626_093_760]
        );
        assert_eq!(Mt19937::seed(1).next_u32(), 1_791_095_845);
        assert_eq!(Mt19937::seed(2).next_u32(), 1_872_583_848);
        // np.random.RandomState(0).rand() and the reference init_by_array output
        assert_eq!(Mt19937::seed(0).random_sample(), 0.5488135039273248);
        assert_eq!(
            Mt19937::from_key(&[0x123, 0x234, 0x345, 0x456]).next_u32(),
            1_067_595_299
        );
    }

    #[test]
    fn randint_rejects_above_the_range_and_skips_singletons() {
        let mut rng = Mt19937::seed(5);
        assert!((0..1000).all(|_| (1..6).contains(&rng.randint(1, 6))));
        let mut a = Mt19937::seed(9);
        let mut b = Mt19937::seed(9);
        assert_eq!(a.randint(3, 4), 3);
        assert_eq!(a.next_u32(), b.next_u32());
    }

    #[test]
    fn raw_states_round_trip_mid_stream() {
        let mut mt = Mt19937::seed(17);
        for _ in 0..700 {
            mt.next_u32();
        }
        let mut copy = Mt19937::from_raw_state(mt.key(), mt.position()).unwrap();
        assert!((0..2000).all(|_| copy.next_u32() == mt.next_u32()));
        assert!(Mt19937::from_raw_state(mt.key(), 625).is_none());
        let mut env_rng = EnvRng::default();
        assert!(env_rng.current().is_none());
        env_rng.for_reset(Some(5)).next_u64();
        let mut copy = EnvRng::with_generator(env_rng.current().cloned());
        assert_eq!(copy.generator().next_u64(), env_rng.generator().next_u64());
    }

    #[test]
    fn unseeded_reset_continues_the_generator() {
        let mut env_rng = EnvRng::default();
        let first = env_rng.for_reset(Some(3)).next_u64();
        let second = env_rng.for_reset(None).next_u64();
        let mut reference = Pcg64::seed(3);
        assert_eq!(first, reference.next_u64());
        assert_eq!(second, reference.next_u64());
    }
}
