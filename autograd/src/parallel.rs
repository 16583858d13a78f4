//! When two independent pieces of work run side by side on the rayon pool.
//!
//! The backward rules of a product (the input's gradient and the weight's)
//! and an agent's independent passes (DQN's targets beside its online
//! forward pass) can run on two threads. A hand-off costs about 15 µs on a
//! small VM, and more when a worker has gone to sleep, so only work that
//! is large enough goes to a second thread. Each piece still runs whole on
//! one thread into its own buffers, so the numbers are the same bits at
//! any thread count.

/// From this many multiply-adds in each of two pieces of work, they run
/// side by side; below it, one after the other. On the 256-wide layers of
/// SAC and TD3 and the MinAtar network's hidden layer, side by side beats
/// faer splitting each product over both threads (benches/autograd.rs,
/// group `wide_layer_backward`); at 2¹⁹ (a batch of 64 through a 128 → 64
/// layer) it still takes a Double-DQN update from 103 to 75 µs.
pub const JOIN_MIN_MACS: usize = 1 << 19;

/// Whether work of `macs` multiply-adds (the smaller of the two pieces) is
/// worth a second thread of the current rayon pool: it is large enough, the
/// pool has a second thread, and the caller is one of the pool's threads.
///
/// A join from a pool thread leaves the second piece for another to take
/// and runs it itself if none does; a join from outside the pool hands both
/// pieces over and waits, which cost more than these products save (the
/// MinAtar update took 28 % longer that way). So run training inside the
/// pool, as `drl train` does: `pool.install(|| …)` or `rayon::scope`.
pub fn worth_a_thread(macs: usize) -> bool {
    macs >= JOIN_MIN_MACS
        && rayon::current_num_threads() > 1
        && rayon::current_thread_index().is_some()
}

/// Runs `a` and `b`, side by side on the current rayon pool when
/// [`worth_a_thread`]`(macs)`, else `a` then `b`.
pub fn side_by_side<A, B, RA, RB>(macs: usize, a: A, b: B) -> (RA, RB)
where
    A: FnOnce() -> RA + Send,
    B: FnOnce() -> RB + Send,
    RA: Send,
    RB: Send,
{
    if worth_a_thread(macs) {
        rayon::join(a, b)
    } else {
        (a(), b())
    }
}
