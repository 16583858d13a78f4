//! What a learner's checkpoint holds, listed once by the learner
//! ([`Learner::persist`](crate::Learner::persist)) and written and read by
//! the trainer alone.
//!
//! A learner names its fields; it never writes them:
//!
//! * **networks** — parameter stores and their optimizers, as f32 tensors
//!   in the checkpoint (safetensors, what `drl eval` and other tools read);
//! * **tables** — the f64 tables of the tabular agents, in the checkpoint
//!   too;
//! * **state** — everything else a resumed run needs to continue as if it
//!   had not stopped (generators, n-step windows, partial rollouts, the
//!   episode in progress): plain serde data, encoded with postcard into
//!   the run-state file beside the checkpoint ([`crate::run_state`]);
//! * **replays** — replay buffers, serde data as well, in a file of their
//!   own that is left out above [`crate::run_state::REPLAY_SAVE_LIMIT`].
//!
//! Restoring goes through the same list, so what is saved and what is
//! loaded cannot drift apart, and a capability that adds state (a
//! recurrent hidden state, an action mask) adds one line to one list.

use crate::error::{Result, RlError};
use drl_nn::checkpoint::PartMut;
use drl_nn::{Optimizer, ParamStore};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::any::Any;

/// A value kept in a run state or replay file: anything serde writes and
/// reads (a blanket impl covers every such type), as postcard bytes.
/// Restoring has two steps, so that a checkpoint is read whole before
/// anything changes: [`Persistent::decode`], then [`Persistent::assign`].
pub trait Persistent {
    /// The length of [`Persistent::to_bytes`]'s result, without building it.
    fn encoded_len(&self) -> Result<usize>;
    /// The value's bytes.
    fn to_bytes(&self) -> Result<Vec<u8>>;
    /// A value of this type from `bytes`; this one is unchanged.
    fn decode(&self, bytes: &[u8]) -> Result<Decoded>;
    /// Replaces this value by one [`Persistent::decode`] made.
    fn assign(&mut self, value: Decoded) -> Result<()>;
}

/// A value [`Persistent::decode`] made, waiting to be assigned.
pub struct Decoded(Box<dyn Any>);

fn state_error(what: &str, e: impl std::fmt::Display) -> RlError {
    RlError::Config {
        key: "drl.run_state".into(),
        message: format!("the saved run state does not {what}: {e}"),
    }
}

impl<T: Serialize + DeserializeOwned + 'static> Persistent for T {
    fn encoded_len(&self) -> Result<usize> {
        postcard::serialize_with_flavor(self, postcard::ser_flavors::Size::default())
            .map_err(|e| state_error("encode", e))
    }

    fn to_bytes(&self) -> Result<Vec<u8>> {
        postcard::to_allocvec(self).map_err(|e| state_error("encode", e))
    }

    fn decode(&self, bytes: &[u8]) -> Result<Decoded> {
        let value: T = postcard::from_bytes(bytes).map_err(|e| state_error("decode", e))?;
        Ok(Decoded(Box::new(value)))
    }

    fn assign(&mut self, value: Decoded) -> Result<()> {
        *self = *value
            .0
            .downcast::<T>()
            .map_err(|_| state_error("fit", "a value of another type"))?;
        Ok(())
    }
}

/// One named f64 table of a learner, row-major in `shape`.
pub struct Table<'a> {
    /// Its tensor's name in the checkpoint.
    pub name: &'static str,
    /// Its shape there.
    pub shape: Vec<usize>,
    /// Its values (replaced whole on a load).
    pub values: &'a mut Vec<f64>,
}

/// Everything of a learner a checkpoint holds (see the module doc).
#[derive(Default)]
pub struct Persist<'a> {
    /// Networks and their optimizers, each under its prefix.
    pub networks: Vec<PartMut<'a, f32>>,
    /// Tables learned in f64.
    pub tables: Vec<Table<'a>>,
    /// The run state, in order.
    pub state: Vec<&'a mut dyn Persistent>,
    /// Replay buffers, in order.
    pub replays: Vec<&'a mut dyn Persistent>,
}

impl<'a> Persist<'a> {
    /// Nothing yet.
    pub fn new() -> Persist<'a> {
        Persist::default()
    }

    /// Adds a network (and its optimizer; `None` for a target network).
    pub fn network(
        mut self,
        prefix: &'a str,
        store: &'a mut ParamStore<f32>,
        optimizer: Option<&'a mut dyn Optimizer<f32>>,
    ) -> Persist<'a> {
        self.networks.push(PartMut {
            prefix,
            store,
            optimizer,
        });
        self
    }

    /// Adds an f64 table of `shape`.
    pub fn table(
        mut self,
        name: &'static str,
        shape: &[usize],
        values: &'a mut Vec<f64>,
    ) -> Persist<'a> {
        self.tables.push(Table {
            name,
            shape: shape.to_vec(),
            values,
        });
        self
    }

    /// Adds a value to the run state.
    pub fn state(mut self, value: &'a mut dyn Persistent) -> Persist<'a> {
        self.state.push(value);
        self
    }

    /// Adds several values to the run state, in order.
    pub fn states<const N: usize>(mut self, values: [&'a mut dyn Persistent; N]) -> Persist<'a> {
        self.state.extend(values);
        self
    }

    /// Adds a replay buffer.
    pub fn replay(mut self, buffer: &'a mut dyn Persistent) -> Persist<'a> {
        self.replays.push(buffer);
        self
    }

    /// Appends everything `inner` (a wrapped learner's list) holds.
    pub fn with(mut self, inner: Persist<'a>) -> Persist<'a> {
        self.networks.extend(inner.networks);
        self.tables.extend(inner.tables);
        self.state.extend(inner.state);
        self.replays.extend(inner.replays);
        self
    }

    /// The run state's values, each as its bytes.
    pub fn state_bytes(&self) -> Result<Vec<Vec<u8>>> {
        self.state.iter().map(|v| v.to_bytes()).collect()
    }

    /// Decodes what [`Persist::state_bytes`] wrote, changing nothing.
    pub fn decode_state(&self, saved: &[Vec<u8>]) -> Result<Vec<Decoded>> {
        decode_all(&self.state, saved, "run state")
    }

    /// Decodes saved replay buffers, changing nothing.
    pub fn decode_replays(&self, saved: &[Vec<u8>]) -> Result<Vec<Decoded>> {
        decode_all(&self.replays, saved, "replay buffers")
    }

    /// Takes the values [`Persist::decode_state`] made.
    pub fn assign_state(&mut self, values: Vec<Decoded>) -> Result<()> {
        self.state
            .iter_mut()
            .zip(values)
            .try_for_each(|(v, d)| v.assign(d))
    }

    /// Takes the buffers [`Persist::decode_replays`] made.
    pub fn assign_replays(&mut self, values: Vec<Decoded>) -> Result<()> {
        self.replays
            .iter_mut()
            .zip(values)
            .try_for_each(|(v, d)| v.assign(d))
    }
}

fn decode_all(
    values: &[&mut dyn Persistent],
    saved: &[Vec<u8>],
    what: &str,
) -> Result<Vec<Decoded>> {
    if values.len() != saved.len() {
        return Err(RlError::Config {
            key: "drl.run_state".into(),
            message: format!(
                "the saved {what} hold {} values, this learner keeps {}: they are another learner's",
                saved.len(),
                values.len()
            ),
        });
    }
    values
        .iter()
        .zip(saved)
        .map(|(v, bytes)| v.decode(bytes))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_state_round_trips_and_a_mismatched_one_changes_nothing() {
        let (mut a, mut b) = (vec![1.5f32, -2.0], (7u64, Some(3usize)));
        let saved = Persist::new()
            .states([&mut a, &mut b])
            .state_bytes()
            .unwrap();
        let (mut a2, mut b2) = (Vec::<f32>::new(), (0u64, None::<usize>));
        let mut persist = Persist::new().state(&mut a2).state(&mut b2);
        let decoded = persist.decode_state(&saved).unwrap();
        persist.assign_state(decoded).unwrap();
        assert_eq!((a2, b2), (a.clone(), b));

        // The second value does not decode as a string: nothing is assigned.
        let mut first = vec![9.0f32];
        let mut wrong = String::from("kept");
        let persist = Persist::new().state(&mut first).state(&mut wrong);
        assert!(persist
            .decode_state(&[a.to_bytes().unwrap(), vec![0xff, 0xff, 0xff]])
            .is_err());
        assert_eq!((first, wrong.as_str()), (vec![9.0], "kept"));

        // Another learner's list is refused by its length.
        let mut one = 0u8;
        assert!(Persist::new().state(&mut one).decode_state(&saved).is_err());
    }
}
