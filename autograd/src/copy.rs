//! Copying values between buffers without glibc's `memcpy` for mid-sized
//! copies.
//!
//! glibc copies from 2 KiB up with `rep movsb`, which on some CPUs and VMs
//! is slow for these sizes: on the 2-core AMD EPYC VM of docs/benchmarks.md
//! (2026-12-22) a 4–64 KiB `memcpy` ran at 3 GB/s and a loop of 256-bit
//! moves at 75 GB/s in cache; binding a small MLP's 18 KiB of parameters
//! onto a tape took 7 µs of an 8 µs batch-1 action. Parameters,
//! activations and gradients are copied in that size range all the time
//! (binding a network, reshapes, replay batches), so [`copy_values`]
//! copies them with its own loop.

/// From this many bytes, [`copy_values`] copies with its own loop (about
/// 75 GB/s in cache on that VM with AVX, 25 GB/s without); below it
/// `memcpy` does not take `rep movsb` and is as fast.
const OWN_LOOP_MIN_BYTES: usize = 2048;

/// `dst.copy_from_slice(src)`, at the speed of a vector loop for every
/// length. Panics if the lengths differ, as `copy_from_slice` does.
pub fn copy_values<T: Copy>(dst: &mut [T], src: &[T]) {
    assert_eq!(dst.len(), src.len(), "copy_values: lengths differ");
    let bytes = std::mem::size_of_val(dst);
    if bytes < OWN_LOOP_MIN_BYTES {
        dst.copy_from_slice(src);
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU supports AVX (checked on the line above); both
        // slices span `bytes` bytes and do not overlap (one is borrowed
        // mutably), and T is Copy, so copying its bytes copies the values.
        unsafe { copy_bytes_avx(dst.as_mut_ptr().cast(), src.as_ptr().cast(), bytes) };
        return;
    }
    let mut d = dst.chunks_exact_mut(8);
    let mut s = src.chunks_exact(8);
    for (d, s) in (&mut d).zip(&mut s) {
        // SAFETY: both chunks hold exactly 8 elements of T, and an array
        // [T; 8] has T's alignment, so the pointers are valid and aligned
        // for one [T; 8]. The volatile write keeps LLVM from turning the
        // loop back into a call to `memcpy`.
        unsafe {
            let piece = std::ptr::read(s.as_ptr().cast::<[T; 8]>());
            std::ptr::write_volatile(d.as_mut_ptr().cast::<[T; 8]>(), piece);
        }
    }
    d.into_remainder().copy_from_slice(s.remainder());
}

/// Copies `bytes` bytes from `src` to `dst` in 128-byte steps of unaligned
/// 256-bit moves (about 75 GB/s in cache on that VM), then the tail.
///
/// # Safety
/// The CPU has AVX; `src` and `dst` are valid for `bytes` bytes and do not
/// overlap.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn copy_bytes_avx(dst: *mut u8, src: *const u8, bytes: usize) {
    use std::arch::x86_64::{__m256i, _mm256_loadu_si256, _mm256_storeu_si256};
    let whole = bytes / 128 * 128;
    let mut at = 0;
    while at < whole {
        // SAFETY: at + 128 <= bytes, within both buffers (the caller's
        // promise); the loads and stores are the unaligned kind.
        unsafe {
            let (s, d) = (src.add(at).cast::<__m256i>(), dst.add(at).cast::<__m256i>());
            let (a, b) = (_mm256_loadu_si256(s), _mm256_loadu_si256(s.add(1)));
            let (c, e) = (_mm256_loadu_si256(s.add(2)), _mm256_loadu_si256(s.add(3)));
            _mm256_storeu_si256(d, a);
            _mm256_storeu_si256(d.add(1), b);
            _mm256_storeu_si256(d.add(2), c);
            _mm256_storeu_si256(d.add(3), e);
        }
        at += 128;
    }
    // SAFETY: the tail, under 128 bytes, is within both buffers.
    unsafe { std::ptr::copy_nonoverlapping(src.add(whole), dst.add(whole), bytes - whole) };
}

#[cfg(test)]
mod tests {
    use super::copy_values;

    #[test]
    fn copies_every_length_exactly() {
        for n in [0, 1, 7, 8, 9, 511, 512, 513, 1000, 4099] {
            let src: Vec<f32> = (0..n).map(|i| i as f32 * 0.5 - 3.0).collect();
            let mut dst = vec![f32::NAN; n];
            copy_values(&mut dst, &src);
            assert_eq!(dst, src, "length {n}");
        }
    }

    #[test]
    #[should_panic(expected = "lengths differ")]
    fn refuses_different_lengths() {
        copy_values(&mut [0.0f64; 300], &[1.0; 299]);
    }
}
