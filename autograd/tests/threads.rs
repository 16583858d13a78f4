//! The thread count changes how fast gradients come, never their bits:
//! products large enough to be split (forward) or run side by side
//! (backward) give the same numbers in a one-thread pool as in larger ones,
//! so a seeded training run gives the same numbers at any `--threads`.

use drl_autograd::{Tape, Tensor, JOIN_MIN_MACS, PARALLEL_MIN_FLOPS};

/// Values in [−1, 1) from a xorshift stream.
fn filled(dims: &[usize], seed: u64) -> Tensor<f32> {
    let mut s = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
    let n = dims.iter().product();
    let data = (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 40) as f32 / (1u64 << 23) as f32 - 1.0
        })
        .collect();
    Tensor::from_vec(dims, data).unwrap()
}

/// Runs `f` on a thread of a new pool of `threads` threads.
fn on_threads<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

/// A two-layer tanh net's loss and every gradient (input, weights, biases,
/// and a plain matmul's operands), in a pool of `threads` threads.
fn gradients(threads: usize, batch: usize, width: usize) -> Vec<Vec<f32>> {
    on_threads(threads, || {
        let mut tape = Tape::<f32>::new();
        let x = tape.param(&filled(&[batch, width], 1));
        let w1 = tape.param(&filled(&[width, width], 2));
        let b1 = tape.param(&filled(&[width], 3));
        let w2 = tape.param(&filled(&[width, width], 4));
        let h = tape.linear(x, w1, Some(b1)).unwrap();
        let h = tape.tanh(h).unwrap();
        let y = tape.matmul(h, w2).unwrap();
        let y = tape.mul(y, y).unwrap();
        let loss = tape.sum_all(y).unwrap();
        tape.backward(loss).unwrap();
        let mut out = vec![tape.value(loss).unwrap().data().to_vec()];
        for v in [x, w1, b1, w2] {
            out.push(tape.grad(v).unwrap().to_vec());
        }
        out
    })
}

/// Two convolutions (the second's input wants a gradient, so both of its
/// backward products run) and their gradients, in a pool of `threads`.
fn conv_gradients(threads: usize) -> Vec<Vec<f32>> {
    on_threads(threads, || {
        let mut tape = Tape::<f32>::new();
        let x = tape.param(&filled(&[16, 4, 20, 20], 5));
        let w1 = tape.param(&filled(&[32, 4, 4, 4], 6));
        let w2 = tape.param(&filled(&[32, 32, 3, 3], 7));
        let h = tape.conv2d(x, w1, None, [2, 2], [0, 0]).unwrap();
        let h = tape.tanh(h).unwrap();
        let y = tape.conv2d(h, w2, None, [1, 1], [0, 0]).unwrap();
        let y = tape.mul(y, y).unwrap();
        let loss = tape.sum_all(y).unwrap();
        tape.backward(loss).unwrap();
        [x, w1, w2]
            .iter()
            .map(|&v| tape.grad(v).unwrap().to_vec())
            .collect()
    })
}

fn assert_same_bits(one: &[Vec<f32>], many: &[Vec<f32>], threads: usize) {
    for (i, (a, b)) in one.iter().zip(many).enumerate() {
        let same = a.iter().zip(b).all(|(p, q)| p.to_bits() == q.to_bits());
        assert!(same, "output {i} differs between 1 and {threads} threads");
    }
}

#[test]
fn wide_layers_give_the_same_bits_on_one_two_and_three_threads() {
    let (batch, width) = (256, 288);
    // The shapes exercise both paths: each backward product is past the
    // side-by-side threshold and the forward products past faer's split.
    assert!(batch * width * width >= JOIN_MIN_MACS.max(PARALLEL_MIN_FLOPS));
    let one = gradients(1, batch, width);
    assert!(one[1..].iter().all(|g| g.iter().any(|&v| v != 0.0)));
    for threads in [2, 3] {
        assert_same_bits(&one, &gradients(threads, batch, width), threads);
    }
}

#[test]
fn convolutions_give_the_same_bits_on_one_two_and_three_threads() {
    // The second convolution's products: 32 filters × 288 taps × 16·7·7
    // positions, past the side-by-side threshold.
    const { assert!(32 * 288 * 16 * 49 >= JOIN_MIN_MACS) };
    let one = conv_gradients(1);
    assert!(one.iter().all(|g| g.iter().any(|&v| v != 0.0)));
    for threads in [2, 3] {
        assert_same_bits(&one, &conv_gradients(threads), threads);
    }
}
