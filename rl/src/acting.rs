//! The one inference cache every learner acts through: a network's
//! parameters stay bound on an inference tape up to a mark until they
//! change, so acting copies no weights per step — each action is a rewind
//! to the mark and a forward pass with no graph recorded.

use drl_autograd::{Tape, TapeMark};
use drl_nn::{Bound, ParamStore};

/// An inference tape with a store's parameters bound once.
pub struct ActingCache {
    tape: Tape<f32>,
    mark: Option<TapeMark>,
    bound: Bound,
}

impl Default for ActingCache {
    fn default() -> Self {
        ActingCache::new()
    }
}

impl ActingCache {
    /// An empty cache on an inference tape.
    pub fn new() -> ActingCache {
        ActingCache {
            tape: Tape::inference(),
            mark: None,
            bound: Bound::new(),
        }
    }

    /// The parameters changed (an optimizer step, a load): bind them again
    /// at the next [`ActingCache::begin`].
    pub fn invalidate(&mut self) {
        self.mark = None;
    }

    /// The tape rewound to just after `store`'s parameters (bound on first
    /// use after an invalidation), and where they are bound.
    pub fn begin(&mut self, store: &ParamStore<f32>) -> (&mut Tape<f32>, &Bound) {
        match self.mark {
            Some(mark) => self.tape.rewind(mark),
            None => {
                self.tape.reset();
                store.bind_into(&mut self.tape, &mut self.bound);
                self.mark = Some(self.tape.mark());
            }
        }
        (&mut self.tape, &self.bound)
    }

    /// The tape as the last [`ActingCache::begin`] left it, to read values.
    pub fn tape(&self) -> &Tape<f32> {
        &self.tape
    }
}
