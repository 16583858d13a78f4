//! Pictures of env states and GIF animations of episodes.
//!
//! The env crate stays free of drawing code: a [`Scene`] draws an env's
//! physical state (what `Env::state()` returns, Gymnasium's
//! `env.unwrapped.state`) with the geometry the env exports, after the
//! pictures of Gymnasium's `render_mode="rgb_array"`, onto an anti-aliased
//! [`Canvas`] (tiny-skia), and a [`GifRecorder`] writes the frames of an
//! episode to an animated GIF on a fixed 256-colour palette that holds the
//! edges' blends.
//!
//! - [`palette`]: the named colours and the GIF palette with its quantizer;
//! - [`canvas`]: shapes and text, anti-aliased;
//! - [`scene`]: what each env looks like;
//! - [`recorder`]: frames to a GIF.

pub mod canvas;
pub mod palette;
pub mod recorder;
pub mod scene;

pub use canvas::Canvas;
pub use palette::{BACKGROUND, PALETTE};
pub use recorder::{GifError, GifRecorder};
pub use scene::{NotDrawable, Scene};
