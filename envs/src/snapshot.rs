//! The byte format of env snapshots ([`Env::snapshot`](crate::Env::snapshot)).
//!
//! A snapshot is
//!
//! ```text
//! "drl\x01"  kind length (u8)  kind (UTF-8)  version (u16)  payload  FNV-1a-64 of all before (u64)
//! ```
//!
//! with every number little-endian and floats stored as their bit
//! patterns, so a decoded value is the encoded one bit for bit. The kind
//! names the env (`"CartPole"`, `"TimeLimit"`, …) and the version its
//! payload layout, so that bytes of another env or an older layout are
//! refused by name instead of being misread; the checksum catches
//! truncated or damaged bytes before any field is read. A wrapper's payload
//! is its own fields followed by the wrapped env's whole snapshot.

use crate::error::EnvError;
use crate::rng::{EnvRng, Mt19937, Pcg64};

const MAGIC: &[u8; 4] = b"drl\x01";
const CHECKSUM_LEN: usize = 8;

/// FNV-1a, 64 bits: enough to catch accidental damage, which is all the
/// checksum is for (a snapshot is not a security boundary).
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |hash, &byte| {
        (hash ^ u64::from(byte)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// `BadSnapshot` with the env kind in front of the message.
pub fn bad(kind: &str, message: impl std::fmt::Display) -> EnvError {
    EnvError::BadSnapshot(format!("{kind} snapshot: {message}"))
}

/// Builds one snapshot.
pub struct Encoder {
    bytes: Vec<u8>,
}

impl Encoder {
    /// A snapshot of env `kind` in payload layout `version`.
    pub fn new(kind: &str, version: u16) -> Encoder {
        debug_assert!(kind.len() <= usize::from(u8::MAX));
        let mut bytes = Vec::with_capacity(64);
        bytes.extend_from_slice(MAGIC);
        bytes.push(kind.len() as u8);
        bytes.extend_from_slice(kind.as_bytes());
        bytes.extend_from_slice(&version.to_le_bytes());
        Encoder { bytes }
    }

    /// Appends u8 value(s), bit for bit.
    pub fn u8(&mut self, value: u8) -> &mut Encoder {
        self.bytes.push(value);
        self
    }

    /// Appends bool value(s), bit for bit.
    pub fn bool(&mut self, value: bool) -> &mut Encoder {
        self.u8(u8::from(value))
    }

    /// Appends u32 value(s), bit for bit.
    pub fn u32(&mut self, value: u32) -> &mut Encoder {
        self.bytes.extend_from_slice(&value.to_le_bytes());
        self
    }

    /// Appends i32 value(s), bit for bit.
    pub fn i32(&mut self, value: i32) -> &mut Encoder {
        self.bytes.extend_from_slice(&value.to_le_bytes());
        self
    }

    /// Appends u64 value(s), bit for bit.
    pub fn u64(&mut self, value: u64) -> &mut Encoder {
        self.bytes.extend_from_slice(&value.to_le_bytes());
        self
    }

    /// Appends usize value(s), bit for bit.
    pub fn usize(&mut self, value: usize) -> &mut Encoder {
        self.u64(value as u64)
    }

    /// Appends u128 value(s), bit for bit.
    pub fn u128(&mut self, value: u128) -> &mut Encoder {
        self.bytes.extend_from_slice(&value.to_le_bytes());
        self
    }

    /// Appends f32 value(s), bit for bit.
    pub fn f32(&mut self, value: f32) -> &mut Encoder {
        self.u32(value.to_bits())
    }

    /// Appends f64 value(s), bit for bit.
    pub fn f64(&mut self, value: f64) -> &mut Encoder {
        self.u64(value.to_bits())
    }

    /// The values without a length (a fixed-size state).
    pub fn f64_array(&mut self, values: &[f64]) -> &mut Encoder {
        values.iter().for_each(|&v| {
            self.f64(v);
        });
        self
    }

    /// A flag, then the value if there is one.
    pub fn opt_u64(&mut self, value: Option<u64>) -> &mut Encoder {
        match value {
            Some(value) => self.bool(true).u64(value),
            None => self.bool(false),
        }
    }

    /// A length, then the values.
    pub fn f32s(&mut self, values: &[f32]) -> &mut Encoder {
        self.usize(values.len());
        values.iter().for_each(|&v| {
            self.f32(v);
        });
        self
    }

    /// A length, then the values.
    pub fn f64s(&mut self, values: &[f64]) -> &mut Encoder {
        self.usize(values.len());
        values.iter().for_each(|&v| {
            self.f64(v);
        });
        self
    }

    /// A length, then the values, one byte each.
    pub fn bools(&mut self, values: &[bool]) -> &mut Encoder {
        self.usize(values.len());
        values.iter().for_each(|&v| {
            self.bool(v);
        });
        self
    }

    /// A length, then the bytes (a nested snapshot, for one).
    pub fn bytes(&mut self, bytes: &[u8]) -> &mut Encoder {
        self.usize(bytes.len());
        self.bytes.extend_from_slice(bytes);
        self
    }

    /// An env's generator: whether it has one, then `state` and `inc`.
    pub fn env_rng(&mut self, rng: &EnvRng) -> &mut Encoder {
        match rng.current() {
            Some(generator) => self.bool(true).pcg64(generator),
            None => self.bool(false),
        }
    }

    /// Appends pcg64 value(s), bit for bit.
    pub fn pcg64(&mut self, rng: &Pcg64) -> &mut Encoder {
        let (state, inc) = rng.raw_state();
        self.u128(state).u128(inc)
    }

    /// `RandomState.get_state()`'s key and position.
    pub fn mt19937(&mut self, rng: &Mt19937) -> &mut Encoder {
        rng.key().iter().for_each(|&word| {
            self.u32(word);
        });
        self.usize(rng.position())
    }

    /// The snapshot, its checksum appended; `inner`, the wrapped env's
    /// snapshot, goes between the fields and the checksum.
    pub fn finish_with(mut self, inner: &[u8]) -> Vec<u8> {
        self.bytes.extend_from_slice(inner);
        let checksum = fnv1a(&self.bytes);
        self.bytes.extend_from_slice(&checksum.to_le_bytes());
        self.bytes
    }

    /// The snapshot, its checksum appended.
    pub fn finish(self) -> Vec<u8> {
        self.finish_with(&[])
    }
}

/// Reads one snapshot; every read fails cleanly on running out of bytes.
pub struct Decoder<'a> {
    kind: &'static str,
    payload: &'a [u8],
}

impl<'a> Decoder<'a> {
    /// Checks the checksum, the kind and the version, and gives a decoder
    /// over the payload.
    pub fn new(bytes: &'a [u8], kind: &'static str, version: u16) -> Result<Decoder<'a>, EnvError> {
        let header = MAGIC.len() + 1;
        if bytes.len() < header + CHECKSUM_LEN || &bytes[..MAGIC.len()] != MAGIC {
            return Err(bad(
                kind,
                format!(
                    "{} bytes that are not an env snapshot (too short or no drl snapshot header)",
                    bytes.len()
                ),
            ));
        }
        let (body, checksum) = bytes.split_at(bytes.len() - CHECKSUM_LEN);
        let checksum = u64::from_le_bytes(checksum.try_into().expect("8 bytes"));
        if fnv1a(body) != checksum {
            return Err(bad(
                kind,
                "checksum mismatch: the bytes are truncated or damaged",
            ));
        }
        let kind_len = usize::from(body[MAGIC.len()]);
        let rest = &body[header..];
        if rest.len() < kind_len + 2 {
            return Err(bad(kind, "header is cut short"));
        }
        let (found_kind, rest) = rest.split_at(kind_len);
        if found_kind != kind.as_bytes() {
            return Err(bad(
                kind,
                format!(
                    "the bytes are a snapshot of {:?}, not of {kind:?}",
                    String::from_utf8_lossy(found_kind)
                ),
            ));
        }
        let (found_version, payload) = rest.split_at(2);
        let found_version = u16::from_le_bytes([found_version[0], found_version[1]]);
        if found_version != version {
            return Err(bad(
                kind,
                format!("format version {found_version}, this build reads version {version}"),
            ));
        }
        Ok(Decoder { kind, payload })
    }

    /// A `BadSnapshot` error naming this decoder's env kind.
    pub fn error(&self, message: impl std::fmt::Display) -> EnvError {
        bad(self.kind, message)
    }

    fn take<const N: usize>(&mut self, what: &str) -> Result<[u8; N], EnvError> {
        if self.payload.len() < N {
            return Err(self.error(format!("ends before {what}")));
        }
        let (head, rest) = self.payload.split_at(N);
        self.payload = rest;
        Ok(head.try_into().expect("N bytes"))
    }

    /// Reads the next u8 value(s); `what` names it in errors.
    pub fn u8(&mut self, what: &str) -> Result<u8, EnvError> {
        Ok(self.take::<1>(what)?[0])
    }

    /// Reads the next bool value(s); `what` names it in errors.
    pub fn bool(&mut self, what: &str) -> Result<bool, EnvError> {
        match self.u8(what)? {
            0 => Ok(false),
            1 => Ok(true),
            other => Err(self.error(format!("{what} is the byte {other}, not a bool"))),
        }
    }

    /// Reads the next u32 value(s); `what` names it in errors.
    pub fn u32(&mut self, what: &str) -> Result<u32, EnvError> {
        Ok(u32::from_le_bytes(self.take(what)?))
    }

    /// Reads the next i32 value(s); `what` names it in errors.
    pub fn i32(&mut self, what: &str) -> Result<i32, EnvError> {
        Ok(i32::from_le_bytes(self.take(what)?))
    }

    /// An `i32` that must lie in `low..=high` (a grid coordinate, say),
    /// so that restored bytes cannot make a later step index out of bounds.
    pub fn i32_in(&mut self, low: i32, high: i32, what: &str) -> Result<i32, EnvError> {
        let value = self.i32(what)?;
        if (low..=high).contains(&value) {
            Ok(value)
        } else {
            Err(self.error(format!("{what} is {value}, outside {low}..={high}")))
        }
    }

    /// Reads the next u64 value(s); `what` names it in errors.
    pub fn u64(&mut self, what: &str) -> Result<u64, EnvError> {
        Ok(u64::from_le_bytes(self.take(what)?))
    }

    /// Reads the next usize value(s); `what` names it in errors.
    pub fn usize(&mut self, what: &str) -> Result<usize, EnvError> {
        let value = self.u64(what)?;
        usize::try_from(value).map_err(|_| self.error(format!("{what} {value} exceeds usize")))
    }

    /// Reads the next u128 value(s); `what` names it in errors.
    pub fn u128(&mut self, what: &str) -> Result<u128, EnvError> {
        Ok(u128::from_le_bytes(self.take(what)?))
    }

    /// Reads the next f32 value(s); `what` names it in errors.
    pub fn f32(&mut self, what: &str) -> Result<f32, EnvError> {
        Ok(f32::from_bits(self.u32(what)?))
    }

    /// Reads the next f64 value(s); `what` names it in errors.
    pub fn f64(&mut self, what: &str) -> Result<f64, EnvError> {
        Ok(f64::from_bits(self.u64(what)?))
    }

    /// `N` values written by [`Encoder::f64_array`].
    pub fn f64_array<const N: usize>(&mut self, what: &str) -> Result<[f64; N], EnvError> {
        let mut values = [0.0; N];
        for value in &mut values {
            *value = self.f64(what)?;
        }
        Ok(values)
    }

    /// A value written by [`Encoder::opt_u64`].
    pub fn opt_u64(&mut self, what: &str) -> Result<Option<u64>, EnvError> {
        Ok(if self.bool(what)? {
            Some(self.u64(what)?)
        } else {
            None
        })
    }

    /// A length that must be `expected` (None: any length that the
    /// remaining bytes can hold at `item_size` bytes an item).
    fn len(
        &mut self,
        expected: Option<usize>,
        item_size: usize,
        what: &str,
    ) -> Result<usize, EnvError> {
        let len = self.usize(what)?;
        if let Some(expected) = expected {
            if len != expected {
                return Err(self.error(format!("{what} has length {len}, expected {expected}")));
            }
        }
        // Checked before allocating, so a damaged length cannot ask for
        // more memory than the snapshot's own size.
        if len.saturating_mul(item_size) > self.payload.len() {
            return Err(self.error(format!("ends inside {what} ({len} items)")));
        }
        Ok(len)
    }

    /// A sequence length written before items of `item_size` bytes each.
    pub fn count(&mut self, item_size: usize, what: &str) -> Result<usize, EnvError> {
        self.len(None, item_size, what)
    }

    /// `len` values written by [`Encoder::f32s`] (None: any length).
    pub fn f32s(&mut self, len: Option<usize>, what: &str) -> Result<Vec<f32>, EnvError> {
        let len = self.len(len, 4, what)?;
        (0..len).map(|_| self.f32(what)).collect()
    }

    /// `len` values written by [`Encoder::f64s`] (None: any length).
    pub fn f64s(&mut self, len: Option<usize>, what: &str) -> Result<Vec<f64>, EnvError> {
        let len = self.len(len, 8, what)?;
        (0..len).map(|_| self.f64(what)).collect()
    }

    /// `len` values written by [`Encoder::bools`] (None: any length).
    pub fn bools(&mut self, len: Option<usize>, what: &str) -> Result<Vec<bool>, EnvError> {
        let len = self.len(len, 1, what)?;
        (0..len).map(|_| self.bool(what)).collect()
    }

    /// The bytes written by [`Encoder::bytes`].
    pub fn bytes(&mut self, what: &str) -> Result<&'a [u8], EnvError> {
        let len = self.len(None, 1, what)?;
        let (head, rest) = self.payload.split_at(len);
        self.payload = rest;
        Ok(head)
    }

    /// An env generator written by [`Encoder::env_rng`].
    pub fn env_rng(&mut self) -> Result<EnvRng, EnvError> {
        Ok(EnvRng::with_generator(if self.bool("generator flag")? {
            Some(self.pcg64()?)
        } else {
            None
        }))
    }

    /// Reads the next pcg64 value(s); `what` names it in errors.
    pub fn pcg64(&mut self) -> Result<Pcg64, EnvError> {
        let state = self.u128("generator state")?;
        let inc = self.u128("generator increment")?;
        // numpy's increments are always odd (`(seq << 1) | 1`).
        if inc & 1 == 0 {
            return Err(self.error("PCG64 increment is even, which numpy never makes"));
        }
        Ok(Pcg64::from_raw_state(state, inc))
    }

    /// A generator written by [`Encoder::mt19937`].
    pub fn mt19937(&mut self) -> Result<Mt19937, EnvError> {
        let mut key = [0u32; 624];
        for word in &mut key {
            *word = self.u32("MT19937 key")?;
        }
        let position = self.usize("MT19937 position")?;
        Mt19937::from_raw_state(&key, position)
            .ok_or_else(|| self.error(format!("MT19937 position {position} is beyond 624")))
    }

    /// Everything not read yet: a wrapper's inner snapshot.
    pub fn rest(&mut self) -> &'a [u8] {
        std::mem::take(&mut self.payload)
    }

    /// Whether every byte has been read: a field appended in a later
    /// version of a layout is absent from files an earlier one wrote.
    pub fn at_end(&self) -> bool {
        self.payload.is_empty()
    }

    /// Fails if bytes are left over (the layout does not match this env's).
    pub fn finish(self) -> Result<(), EnvError> {
        if self.payload.is_empty() {
            Ok(())
        } else {
            Err(self.error(format!(
                "{} bytes left over after the last field",
                self.payload.len()
            )))
        }
    }
}

/// Fails unless a configuration value stored in a snapshot equals this
/// env's: the future of an env made with other settings is another one.
pub fn check_same<T: PartialEq + std::fmt::Debug>(
    decoder: &Decoder<'_>,
    what: &str,
    stored: T,
    current: T,
) -> Result<(), EnvError> {
    if stored == current {
        Ok(())
    } else {
        Err(decoder.error(format!(
            "taken with {what} {stored:?}, this env has {current:?}"
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Vec<u8> {
        let mut encoder = Encoder::new("Test", 3);
        encoder
            .u8(7)
            .bool(true)
            .i32(-5)
            .u64(u64::MAX)
            .f32(-0.0)
            .f64(f64::NAN)
            .f32s(&[1.5, f32::INFINITY])
            .bytes(b"abc");
        encoder.finish()
    }

    #[test]
    fn values_round_trip_bit_for_bit() {
        let bytes = sample();
        let mut d = Decoder::new(&bytes, "Test", 3).unwrap();
        assert_eq!(d.u8("a").unwrap(), 7);
        assert!(d.bool("b").unwrap());
        assert_eq!(d.i32("c").unwrap(), -5);
        assert_eq!(d.u64("d").unwrap(), u64::MAX);
        assert_eq!(d.f32("e").unwrap().to_bits(), (-0.0f32).to_bits());
        assert_eq!(d.f64("f").unwrap().to_bits(), f64::NAN.to_bits());
        assert_eq!(d.f32s(Some(2), "g").unwrap(), [1.5, f32::INFINITY]);
        assert_eq!(d.bytes("h").unwrap(), b"abc");
        d.finish().unwrap();
    }

    #[test]
    fn truncation_damage_kind_and_version_are_refused() {
        let bytes = sample();
        for len in 0..bytes.len() {
            assert!(matches!(
                Decoder::new(&bytes[..len], "Test", 3),
                Err(EnvError::BadSnapshot(_))
            ));
        }
        let mut damaged = bytes.clone();
        damaged[12] ^= 1;
        let message = Decoder::new(&damaged, "Test", 3).err().unwrap().to_string();
        assert!(message.contains("checksum"), "{message}");
        let message = Decoder::new(&bytes, "Other", 3).err().unwrap().to_string();
        assert!(message.contains("\"Test\""), "{message}");
        let message = Decoder::new(&bytes, "Test", 4).err().unwrap().to_string();
        assert!(message.contains("version 3"), "{message}");
    }

    #[test]
    fn reads_past_the_end_and_leftovers_are_errors() {
        let bytes = Encoder::new("Test", 1).finish();
        let mut d = Decoder::new(&bytes, "Test", 1).unwrap();
        assert!(d.u64("x").is_err());
        let mut encoder = Encoder::new("Test", 1);
        encoder.usize(1 << 40);
        let bytes = encoder.finish();
        let mut d = Decoder::new(&bytes, "Test", 1).unwrap();
        assert!(d.f64s(None, "huge").is_err());
        let mut encoder = Encoder::new("Test", 1);
        encoder.u8(0);
        let bytes = encoder.finish();
        assert!(Decoder::new(&bytes, "Test", 1).unwrap().finish().is_err());
    }
}
