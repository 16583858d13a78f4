//! Copying values between buffers without glibc's `memcpy` for mid-sized
//! copies.
//!
//! glibc copies from 2 KiB up with `rep movsb`, which on some CPUs and VMs
//! is slow for these sizes: on the 2-core AMD EPYC VM of docs/benchmarks.md
//! (2026-12-22) a 4–64 KiB `memcpy` ran at 3 GB/s, a plain vector loop at
//! 23 GB/s, and binding a small MLP's 18 KiB of parameters onto a tape took
//! 7 µs of an 8 µs batch-1 action. Parameters, activations and gradients
//! are copied in that size range all the time (binding a network, reshapes,
//! bias rows), so [`copy_values`] copies them in 8-element pieces itself.

/// From this many bytes, [`copy_values`] copies with its own loop (about
/// 25 GB/s on that VM); below it `memcpy` is faster (50–80 GB/s there for
/// 256–1 024 bytes) and does not take `rep movsb`.
const OWN_LOOP_MIN_BYTES: usize = 2048;

/// `dst.copy_from_slice(src)`, at the speed of a vector loop for every
/// length. Panics if the lengths differ, as `copy_from_slice` does.
pub fn copy_values<T: Copy>(dst: &mut [T], src: &[T]) {
    assert_eq!(dst.len(), src.len(), "copy_values: lengths differ");
    if std::mem::size_of_val(dst) < OWN_LOOP_MIN_BYTES {
        dst.copy_from_slice(src);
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
