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
    fn unseeded_reset_continues_the_generator() {
        let mut env_rng = EnvRng::default();
        let first = env_rng.for_reset(Some(3)).next_u64();
        let second = env_rng.for_reset(None).next_u64();
        let mut reference = Pcg64::seed(3);
        assert_eq!(first, reference.next_u64());
        assert_eq!(second, reference.next_u64());
    }
}
