//! Episodes as animated GIFs: one drawn state a frame, on the fixed palette
//! of [`super::palette::gif_palette`].

use super::palette::{gif_palette, Quantizer};
use super::{Canvas, Scene};
use std::borrow::Cow;
use std::fmt;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// Writing a GIF failed.
#[derive(Debug)]
pub struct GifError(pub String);

impl fmt::Display for GifError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "gif: {}", self.0)
    }
}

impl std::error::Error for GifError {}

/// Writes an episode, one env state per frame, to an animated GIF that loops.
///
/// Frames go to a partial file beside the GIF, renamed onto it by
/// [`GifRecorder::finish`]; a recorder dropped unfinished (an error, a full
/// disk) removes it, so a GIF is whole or absent.
pub struct GifRecorder {
    path: PathBuf,
    partial: PathBuf,
    finished: bool,
    scene: Scene,
    canvas: Canvas,
    quantizer: Quantizer,
    indexed: Vec<u8>,
    /// Taken by [`GifRecorder::finish`].
    encoder: Option<gif::Encoder<BufWriter<File>>>,
    frames: usize,
}

impl GifRecorder {
    /// Creates the file and writes the GIF header.
    pub fn create(path: &Path, scene: Scene) -> Result<GifRecorder, GifError> {
        let (w, h) = scene.size();
        let name = path.file_name().unwrap_or_default().to_string_lossy();
        let partial = path.with_file_name(format!(".{name}.partial"));
        let file =
            File::create(&partial).map_err(|e| GifError(format!("{}: {e}", path.display())))?;
        let palette: Vec<u8> = gif_palette().iter().flatten().copied().collect();
        let mut encoder = gif::Encoder::new(BufWriter::new(file), w as u16, h as u16, &palette)
            .map_err(|e| GifError(e.to_string()))?;
        encoder
            .set_repeat(gif::Repeat::Infinite)
            .map_err(|e| GifError(e.to_string()))?;
        Ok(GifRecorder {
            path: path.to_path_buf(),
            partial,
            finished: false,
            scene,
            canvas: Canvas::new(w, h),
            quantizer: Quantizer::new(),
            indexed: Vec::with_capacity(w * h),
            encoder: Some(encoder),
            frames: 0,
        })
    }

    /// Draws `state` and appends it as a frame (see [`Scene::draw`] for `progress`).
    pub fn push(&mut self, state: &[f64], progress: Option<f64>) -> Result<(), GifError> {
        self.push_captioned(state, progress, None)
    }

    /// [`GifRecorder::push`] with a caption in the frame's top-left corner
    /// (the step, the return so far, the action).
    pub fn push_captioned(
        &mut self,
        state: &[f64],
        progress: Option<f64>,
        caption: Option<&str>,
    ) -> Result<(), GifError> {
        self.scene.draw(state, progress, &mut self.canvas);
        if let Some(text) = caption {
            self.canvas.caption(text);
        }
        self.quantizer
            .quantize(self.canvas.rgba(), &mut self.indexed);
        let frame = gif::Frame {
            width: self.canvas.width() as u16,
            height: self.canvas.height() as u16,
            delay: self.scene.frame_delay(),
            buffer: Cow::Borrowed(&self.indexed),
            ..gif::Frame::default()
        };
        self.encoder
            .as_mut()
            .ok_or_else(|| GifError("the recording is finished".into()))?
            .write_frame(&frame)
            .map_err(|e| GifError(e.to_string()))?;
        self.frames += 1;
        Ok(())
    }

    /// Frames written so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Writes the trailer, closes the file and moves it onto the GIF's path.
    pub fn finish(mut self) -> Result<(), GifError> {
        let path = self.path.clone();
        let failed = |e: &dyn fmt::Display| GifError(format!("{}: {e}", path.display()));
        let encoder = self
            .encoder
            .take()
            .ok_or_else(|| failed(&"the recording is finished"))?;
        let file = encoder
            .into_inner()
            .map_err(|e| failed(&e))?
            .into_inner()
            .map_err(|e| failed(e.error()))?;
        file.sync_all().map_err(|e| failed(&e))?;
        std::fs::rename(&self.partial, &self.path).map_err(|e| failed(&e))?;
        self.finished = true;
        Ok(())
    }
}

impl Drop for GifRecorder {
    fn drop(&mut self) {
        if !self.finished {
            let _ = std::fs::remove_file(&self.partial);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unfinished_gif_leaves_no_file() {
        let dir = std::env::temp_dir().join(format!("drl-gif-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("episode.gif");
        let mut rec = GifRecorder::create(&path, Scene::Acrobot).unwrap();
        rec.push(&[0.3, 0.1, 0.0, 0.0], None).unwrap();
        drop(rec);
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            0,
            "no GIF, no partial file"
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_gif_holds_every_frame_with_its_blended_edges() {
        let path = std::env::temp_dir().join(format!("drl-draw-{}.gif", std::process::id()));
        let mut rec = GifRecorder::create(&path, Scene::Acrobot).unwrap();
        for i in 0..5 {
            rec.push(&[i as f64 * 0.3, 0.1, 0.0, 0.0], Some(i as f64 / 5.0))
                .unwrap();
        }
        assert_eq!(rec.frames(), 5);
        rec.finish().unwrap();
        let mut options = gif::DecodeOptions::new();
        options.set_color_output(gif::ColorOutput::Indexed);
        let mut decoder = options.read_info(File::open(&path).unwrap()).unwrap();
        assert_eq!(
            (decoder.width() as usize, decoder.height() as usize),
            Scene::Acrobot.size()
        );
        let mut frames = 0;
        let mut blends = 0;
        while let Some(frame) = decoder.read_next_frame().unwrap() {
            frames += 1;
            blends += frame
                .buffer
                .iter()
                .filter(|&&i| usize::from(i) >= super::super::PALETTE.len())
                .count();
        }
        assert_eq!(frames, 5);
        assert!(blends > 100, "anti-aliased edges use the blend colours");
        std::fs::remove_file(&path).ok();
    }
}
